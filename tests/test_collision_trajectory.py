"""The Katana's link capsules and their contacts; pick trajectories within the URDF's limits."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from voxgrasp.robot.base_motion import OccupancyMap
from voxgrasp.robot.collision import (CapsuleConfig, Environment, arm_contacts, desk_under, link_capsules,
                                      segment_box_distance, segment_distance)
from voxgrasp.robot.footprint import Footprint
from voxgrasp.robot.model import load_robot
from voxgrasp.robot.trajectory import KATANA_CARRY, KATANA_HOME, TrajectoryConfig, limit_violations, pick_trajectory, time_path


@pytest.fixture(scope="module")
def mobile():
    return load_robot("katana-mobile")


def _q(robot, arm, base=(0.0, 0.0, 0.0)):
    return robot.configuration(np.array(base, float), np.array(arm, float))


vec = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array)


@settings(max_examples=80, deadline=None)
@given(vec, vec, vec, vec)
@example(np.array([0.0, 0.0, 5.287865867902867e-09]), np.zeros(3), np.zeros(3), np.zeros(3))  # a 5 nm segment
@example(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 5.287865867902867e-09]), np.array([1.0, 0.0, 0.0]))
def test_segment_distance_is_the_sampled_minimum(p1, q1, p2, q2):
    t = np.linspace(0, 1, 401)
    a = p1 + t[:, None] * (q1 - p1)
    b = p2 + t[:, None] * (q2 - p2)
    brute = np.linalg.norm(a[:, None] - b[None], axis=2).min()
    d = segment_distance(p1, q1, p2, q2)
    assert d <= brute + 1e-9
    assert d >= brute - 0.01  # the samples lie at most 2.5 mm apart along each segment (length <= 3.5)


@settings(max_examples=40, deadline=None)
@given(vec, vec)
def test_segment_box_distance_never_exceeds_the_truth(a, b):
    lo, hi = np.array([-0.2, -0.2, -0.2]), np.array([0.1, 0.3, 0.2])
    t = np.linspace(0, 1, 4001)[:, None]
    pts = a + t * (b - a)
    truth = np.linalg.norm(np.maximum(np.maximum(lo - pts, pts - hi), 0), axis=1).min()
    d = segment_box_distance(a, b, lo, hi)
    assert d <= truth + 1e-9 and d >= truth - 0.006


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5), st.floats(-2, 2), st.floats(-2, 2), st.floats(-3, 3))
def test_capsules_follow_the_reference_link_lengths(u, x, y, yaw):
    robot = load_robot("katana-mobile")
    arm = robot.lower[3:] + (np.array(u) + 1) / 2 * (robot.upper[3:] - robot.lower[3:])
    caps = link_capsules(robot, _q(robot, arm, (x, y, yaw)))
    assert [c.name for c in caps] == ["column", "upper_arm", "forearm", "wrist", "gripper"]
    lengths = [float(np.linalg.norm(c.b - c.a)) for c in caps]
    # katana-6m180.md: base height 0.2015 (the column starts one radius above the base link), 0.19, 0.139, 0.1523
    assert lengths[0] == pytest.approx(0.2015 - 0.070, abs=1e-9)
    assert lengths[1:4] == pytest.approx([0.19, 0.139, 0.1523], abs=1e-9)
    assert lengths[4] == pytest.approx(CapsuleConfig().gripper_end, abs=1e-9)
    # the gripper capsule points along the hand's approach
    a = robot.hand_pose(_q(robot, arm, (x, y, yaw)))[:3, 0]
    assert (caps[4].b - caps[4].a) @ a == pytest.approx(lengths[4], abs=1e-9)


def test_home_and_carry_touch_nothing(mobile):
    env = Environment(base_footprint=Footprint("disc", 0.25), base_top=-0.15)
    for arm in (KATANA_HOME, KATANA_CARRY, (0, 0, 0, 0, 0)):
        assert arm_contacts(mobile, _q(mobile, arm), env) == []


def test_arm_pointing_down_hits_the_desk(mobile):
    # desk top z = 0 in front of the base; the arm straight out is clear above it, reaching down is not
    env = Environment(desks=[(np.array([0.3, -0.5, -0.75]), np.array([1.3, 0.5, 0.0]))])
    assert arm_contacts(mobile, _q(mobile, (0, 0, 0, 0, 0)), env) == []
    hits = arm_contacts(mobile, _q(mobile, (0, -0.1, -0.8, 0, 0)), env)
    assert ("forearm", "desk") in hits or ("wrist", "desk") in hits


def test_folding_the_arm_into_itself_is_a_self_contact(mobile):
    # upper arm up, forearm folded back, the wrist bent down: the hand comes back onto the column
    hits = arm_contacts(mobile, _q(mobile, (0, 1.8, -2.0, 1.5, 0)), Environment())
    assert ("column", "wrist") in hits and ("upper_arm", "gripper") in hits


def test_a_wall_beside_the_arm_and_an_object_in_its_way(mobile):
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 26:] = True  # a wall from x = 0.3 m (2 m map at 5 cm cells, origin -1, -1)
    grid = OccupancyMap(occ, 0.05, np.array([-1.0, -1.0]))
    env = Environment(walls=grid, floor_z=-0.75, wall_height=1.5)
    hits = arm_contacts(mobile, _q(mobile, (0, 0, 0, 0, 0)), env)  # the arm reaches out to x = 0.69
    assert ("wrist", "wall") in hits and ("column", "wall") not in hits
    assert arm_contacts(mobile, _q(mobile, (math.pi / 2, 0, 0, 0, 0)), env) == []  # turned along the wall
    pts = np.array([[0.41, 0.0, 0.052]])  # a voxel on the forearm's axis
    env2 = Environment(object_points=pts, voxel_size=0.005)
    assert ("forearm", "object") in arm_contacts(mobile, _q(mobile, (0, 0, 0, 0, 0)), env2)


def test_desk_under_the_object_is_its_connected_region():
    occ = np.zeros((20, 20), dtype=bool)
    occ[5:8, 10:16] = True   # desk: x 1.0-1.6, y 0.5-0.8 at 0.1 m
    occ[:, 0] = True         # a wall
    grid = OccupancyMap(occ, 0.1, np.zeros(2))
    rect, cells = desk_under(grid, np.array([1.3, 0.65]))
    np.testing.assert_allclose(rect, [1.0, 1.6, 0.5, 0.8])
    assert cells.sum() == 18


def test_time_path_cosine_profile_reaches_the_velocity_limit_exactly():
    t, q = time_path(np.array([[0.0], [1.0]]), np.array([2.0]), 0.5, 1e-4)
    assert t[-1] == pytest.approx(math.pi / 2, rel=1e-9)  # peak pi/2 * 1 rad / T = 0.5 * 2 rad/s
    v = np.diff(q[:, 0]) / np.diff(t)
    assert v.max() == pytest.approx(1.0, rel=1e-3) and v.min() >= 0
    assert q[0, 0] == 0.0 and q[-1, 0] == pytest.approx(1.0)


@pytest.fixture(scope="module")
def grasp_q(mobile):
    """A grasp configuration: the hand 0.45 m ahead of the base centre, 4 cm above the desk-top level,
    approaching 66 degrees below the horizontal (joint 4 bent near its limit)."""
    return _q(mobile, (0.0, 1.25, -0.6, 1.75, 0.3))


def _rotation_deg(Ra, Rb) -> float:
    # the angle from the relative rotation's axis-angle vector (scipy), an independent formula
    from scipy.spatial.transform import Rotation

    return math.degrees(Rotation.from_matrix(Ra.T @ Rb).magnitude())


@pytest.mark.parametrize("carry_pose", ["hold", "level", "fixed"])
def test_pick_trajectory_stays_within_the_limits_and_passes_its_waypoints(mobile, grasp_q, carry_pose):
    cfg = TrajectoryConfig(dt=0.005)
    traj, why = pick_trajectory(mobile, grasp_q, 0.03, cfg, carry_pose=carry_pose)
    assert traj is not None, why
    assert limit_violations(mobile, traj) == []
    assert [s[0] for s in traj.stages] == ["reach", "approach", "lift", "carry"]
    # velocities within speed_fraction of the URDF limits (finite differences at dt)
    v = np.abs(np.diff(traj.q, axis=0)) / np.diff(traj.t)[:, None]
    vmax = np.asarray(mobile.model.velocityLimit)[3:]
    assert (v[:, 3:] <= cfg.speed_fraction * vmax * 1.001).all()
    assert np.all(np.diff(traj.t) > 0)
    # the base does not move while the arm works
    np.testing.assert_allclose(traj.q[:, :3], np.broadcast_to(grasp_q[:3], traj.q[:, :3].shape))
    # home first, carry last, the grasp configuration where the approach ends
    np.testing.assert_allclose(traj.q[0, 3:], KATANA_HOME, atol=1e-12)
    lifted = mobile.hand_pose(traj.waypoints["lift"])
    if carry_pose == "fixed":
        np.testing.assert_allclose(traj.q[-1, 3:], KATANA_CARRY, atol=1e-12)
    elif carry_pose == "hold":
        np.testing.assert_allclose(traj.q[-1], traj.waypoints["lift"], atol=1e-12)
    else:  # folded over the base (the carry's shoulder), the hand turned as lifted
        assert traj.q[-1, 4] == KATANA_CARRY[1]
        assert _rotation_deg(mobile.hand_pose(traj.q[-1])[:3, :3], lifted[:3, :3]) < 1e-5
    i_app = [s for s in traj.stages if s[0] == "approach"][0]
    np.testing.assert_allclose(traj.q[i_app[2]], grasp_q, atol=1e-12)
    # the approach and lift keep the hand near their straight lines
    grasp = mobile.hand_pose(grasp_q)
    a = grasp[:3, 0]
    for name, i0, i1 in traj.stages:
        if name not in ("approach", "lift"):
            continue
        axis = a if name == "approach" else np.array([0.0, 0.0, 1.0])
        for q in traj.q[i0 : i1 + 1 : 5]:
            p = mobile.hand_pose(q)[:3, 3] - grasp[:3, 3]
            off = np.linalg.norm(p - (p @ axis) * axis)
            assert off < 4e-3
    lift_end = mobile.hand_pose(traj.waypoints["lift"])[:3, 3]
    assert lift_end[2] - grasp[2, 3] == pytest.approx(cfg.lift_height, abs=3e-3)
    pre = mobile.hand_pose(traj.waypoints["pre_grasp"])[:3, 3]
    assert np.linalg.norm(pre - (grasp[:3, 3] - 0.03 * a)) < 3e-3
    d = traj.to_dict(every=10)
    assert d["stages"][0]["name"] == "reach" and len(d["q"][0]) == mobile.nq


@pytest.fixture(scope="module")
def room_plan():
    from voxgrasp import make_object
    from voxgrasp.core.planner import PlanConfig, plan

    cfg = PlanConfig()
    return plan(make_object("box", seed=0), cfg, top=24), cfg


def test_search_with_the_environment_keeps_only_clear_arms(room_plan):
    from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, example_room_path, read_map
    from voxgrasp.robot.collision import environment
    from voxgrasp.robot.search import RobotSearchConfig, object_pose, search_robot

    r, cfg = room_plan
    rc = RobotSearchConfig(name="katana-mobile", map=example_room_path(), start=EXAMPLE_ROOM_START,
                           object_pose=EXAMPLE_ROOM_OBJECT)
    obj2world = object_pose(*rc.object_pose)
    env = environment(read_map(rc.map), obj2world, desk_height=0.75, object_points=r.model.solid_centres(),
                      voxel_size=r.model.voxel_size, base_footprint=rc.base.footprint(), base_top=-0.15)
    rs = search_robot(list(r.grasps), rc, cfg.objective.weights(), top=5, environment=env)
    assert rs.placements
    for pl in rs.placements:
        assert arm_contacts(rs.robot, pl.q, env) == []
    # a desk slab under the whole neighbourhood: the arm's mount (0.15 m below the desk top) is inside it
    slab = environment(None, obj2world, desk_height=0.75, base_footprint=rc.base.footprint(), base_top=-0.15)
    none = search_robot(list(r.grasps), rc, cfg.objective.weights(), top=5, environment=slab)
    assert not none.placements
    assert none.stats["dropped_at_reached_pose"]["arm_collision"] >= 1
    assert none.stats["dropped_at_reached_pose"].get("arm_collision:column-desk", 0) >= 1


def test_the_open_jaw_meets_points_between_its_fingers_only_inside_them():
    from voxgrasp.core.hand import HandConfig
    from voxgrasp.robot.collision import hand_contacts

    hand = HandConfig()
    T = np.eye(4)
    T[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # approach down, closing along y
    T[:3, 3] = (0.0, 0.0, 0.10)
    # jaw open 60 mm: a point between the pads touches nothing, one inside finger 2 (y 30..38 mm) does
    between = Environment(object_points=np.array([[0.0, 0.02, 0.10]]))
    inside = Environment(object_points=np.array([[0.0, 0.034, 0.10]]))
    assert hand_contacts(T, 0.06, hand, between) == []
    assert hand_contacts(T, 0.06, hand, inside) == [("finger2", "object")]
    assert hand_contacts(T, 0.08, hand, inside) == []  # opened wider: clear
    # the fingertips reach down to z = 0.07: a desk top at 0.08 is touched, one at 0.06 is not
    desk = lambda top: Environment(desks=[(np.array([-1, -1, -1.0]), np.array([1, 1, top]))])  # noqa: E731
    assert ("finger1", "desk") in hand_contacts(T, 0.06, hand, desk(0.08))
    assert hand_contacts(T, 0.06, hand, desk(0.06)) == []


def test_the_reach_ends_in_a_straight_line_from_the_standoff(mobile):
    grasp_q = _q(mobile, (0.0, 0.9, -1.0, 1.2, 0.3))  # hand 0.49 m ahead, approach 74 degrees below the horizontal
    cfg = TrajectoryConfig(dt=0.005)
    traj, why = pick_trajectory(mobile, grasp_q, 0.03, cfg)
    assert traj is not None, why
    assert "standoff" in traj.waypoints
    s = mobile.hand_pose(traj.waypoints["standoff"])[:3, 3]
    p = mobile.hand_pose(traj.waypoints["pre_grasp"])[:3, 3]
    a = mobile.hand_pose(grasp_q)[:3, 0]
    np.testing.assert_allclose(s, p - cfg.standoff * a + [0, 0, cfg.standoff], atol=3e-3)
    reach = traj.stage("reach")
    k = int(np.argmin([np.linalg.norm(mobile.hand_pose(q)[:3, 3] - s) for q in reach]))
    u = (p - s) / np.linalg.norm(p - s)
    for q in reach[k::4]:
        h = mobile.hand_pose(q)[:3, 3] - s
        assert np.linalg.norm(h - (h @ u) * u) < 4e-3


def test_the_planner_stage_rescores_and_checks_the_arm_when_asked():
    from voxgrasp import PAPER_SHAPE_ERROR, make_object
    from voxgrasp.core.planner import PlanConfig, plan
    from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, example_room_path, read_map
    from voxgrasp.robot.collision import environment
    from voxgrasp.robot.search import RobotSearchConfig, object_pose

    rc = RobotSearchConfig(name="katana-mobile", map=example_room_path(), start=EXAMPLE_ROOM_START,
                           object_pose=EXAMPLE_ROOM_OBJECT, rescore=True, collisions=True)
    r = plan(make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR), PlanConfig(stages=(rc,)), top=3)
    assert r.grasps
    env = environment(read_map(rc.map), object_pose(*rc.object_pose), desk_height=rc.desk_height,
                      object_points=r.model.solid_centres(), voxel_size=r.model.voxel_size,
                      base_footprint=rc.base.footprint(), base_top=rc.robot_config().mount_xyz[2])
    robot = load_robot("katana-mobile")
    for g in r.grasps:
        pl = g.placement
        assert g.terms["F1"] == pl.grasp_terms["F1"] and g.terms["F2"] == pl.grasp_terms["F2"]
        np.testing.assert_allclose(robot.hand_pose(pl.q), object_pose(*rc.object_pose) @ g.hand2obj, atol=1e-9)
        assert arm_contacts(robot, pl.q, env) == []


@given(st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5))
@settings(max_examples=40, deadline=None)
def test_the_level_carry_turns_the_hand_as_lifted_or_is_none(mobile, u):
    from voxgrasp.robot.trajectory import orientation_keeping_carry

    # any lift configuration within the limits; the carry's shoulder and elbow from KATANA_CARRY
    lo, hi = mobile.lower[3:], mobile.upper[3:]
    q_lift = _q(mobile, tuple(lo + (np.asarray(u) + 1.0) / 2.0 * (hi - lo)))
    q_carry = _q(mobile, KATANA_CARRY)
    q = orientation_keeping_carry(mobile, q_lift, q_carry)
    # the Katana's third lift turns the other way about the common axis (URDF): the hand's pitch is
    # q2 + q3 - q4.  An oracle independent of the function: a pitch the carry's shoulder and the elbow's and
    # wrist's limits cannot make up has no level carry; any other has one
    pitch = q_lift[4] + q_lift[5] - q_lift[6]
    reachable = (lo[2] - hi[3] <= pitch - KATANA_CARRY[1] <= hi[2] - lo[3])
    assert (q is not None) == reachable
    if q is not None:
        assert (q >= mobile.lower - 1e-12).all() and (q <= mobile.upper + 1e-12).all()
        assert _rotation_deg(mobile.hand_pose(q)[:3, :3], mobile.hand_pose(q_lift)[:3, :3]) < 1e-5
        assert q[3] == q_lift[3] and q[7] == q_lift[7] and q[4] == KATANA_CARRY[1]


def test_an_unknown_carry_pose_is_refused():
    from voxgrasp.core.errors import VoxgraspError

    with pytest.raises(VoxgraspError, match="carry_poses"):
        TrajectoryConfig(carry_poses=("tucked",))


def test_a_held_object_meets_the_desk_walls_and_floor_only_beyond_half_a_voxel():
    from voxgrasp.robot.collision import held_contacts

    occ = np.zeros((20, 20), dtype=bool)
    occ[:, 15:] = True  # a wall from x = 0.5 m (cells of 0.05 m from x = -0.25)
    grid = OccupancyMap(occ, 0.05, np.array([-0.25, -0.5]))
    env = Environment(desks=[(np.array([0.0, -0.2, -0.75]), np.array([0.4, 0.2, 0.0]))], walls=grid,
                      floor_z=-0.75, wall_height=1.5, voxel_size=0.005)
    on_desk = np.array([[0.2, 0.0, 0.0025]])        # the lowest centres of an object resting on the desk
    assert held_contacts(on_desk, env) == []
    assert held_contacts(on_desk - [0, 0, 0.0049], env) == []          # less than half a voxel further in
    assert held_contacts(on_desk - [0, 0, 0.0051], env) == ["desk"]    # more than half a voxel inside the top
    beside = np.array([[-0.1, 0.0, -0.5]])          # off the desk, above the floor
    assert held_contacts(beside, env) == []
    assert held_contacts(beside - [0, 0, 0.26], env) == ["floor"]
    assert held_contacts(np.array([[0.55, 0.0, 0.3]]), env) == ["wall"]   # over an occupied cell, below its top
    assert held_contacts(np.array([[0.55, 0.0, 0.8]]), env) == []         # above the walls' top (0.75)
    assert held_contacts(np.array([[5.0, 0.0, 0.3]]), env) == ["wall"]    # off the map: unknown space
    assert held_contacts(np.zeros((0, 3)), env) == []
    # a centre the noisy model already puts inside the desk where it was grasped is left out; the others count
    deep = np.vstack([on_desk - [0, 0, 0.008], on_desk])
    assert held_contacts(deep, env) == ["desk"]
    assert held_contacts(deep, env, ignore=np.array([True, False])) == []
    assert held_contacts(deep - [0, 0, 0.006], env, ignore=np.array([True, False])) == ["desk"]
