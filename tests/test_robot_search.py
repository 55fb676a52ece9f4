"""The full search of eq. 1 with the robot: F3/F4 in the plan, Fig. 6 behaviour, the room map, bad input."""

import dataclasses
import json
import math

import numpy as np
import pytest

from voxgrasp import make_object
from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, example_room_path
from voxgrasp.cli.main import main
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.robot.manipulability import F3Config
from voxgrasp.core.scoring.objective import ObjectiveConfig
from voxgrasp.core.planner import PlanConfig, plan
from voxgrasp.robot.model import load_robot
from voxgrasp.robot.search import RobotSearchConfig, object_pose
from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR


@pytest.fixture(scope="module")
def box():
    return make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR)


def _plan(cloud, top=3, w4=0.1, **robot):
    return plan(cloud, PlanConfig(objective=ObjectiveConfig(w4=w4), stages=(RobotSearchConfig(**robot),)), top=top)


def test_paper_v_b_setup_box_200mm_in_front(box):
    r = _plan(box, name="katana", f3=F3Config(mode="exists"), object_pose=(0.2, 0.0, 0.0, 0.0))
    g = r.grasps[0]
    assert g.terms["F3"] == 0.0 and g.terms["F4"] == 0.0
    assert g.F == pytest.approx(g.terms["F1"] + 0.1 * g.terms["F2"])
    # the IK solution really puts the hand on the grasp (within the approximate tolerances)
    robot = load_robot("katana")
    T = robot.hand_pose(g.placement.q)
    want = object_pose(0.2, 0, 0, 0) @ g.hand2obj
    assert np.linalg.norm(T[:3, 3] - want[:3, 3]) <= 3e-3
    assert T[:3, 0] @ want[:3, 0] >= math.cos(0.26)
    assert np.all(g.placement.q >= robot.lower) and np.all(g.placement.q <= robot.upper)
    assert r.robot["ik_solves"] >= 1


def test_the_robot_terms_add_to_the_grasps_own_f_in_the_log_form(box):
    # F = w1 ln F1 + w2 ln F2 + w5 ln F5 (the grasp's own F) + w3 F3 + w4 F4, not the raw w1 F1 + w2 F2
    obj = ObjectiveConfig(form="log", w1=1.0, w2=1.0, w5=3.0, axis_scale=0.04, w4=0.1)
    r = plan(box, PlanConfig(objective=obj, stages=(RobotSearchConfig(name="katana", f3=F3Config(mode="exists"),
                                                                      object_pose=(0.2, 0.0, 0.0, 0.0)),)), top=3)
    assert r.grasps
    for g in r.grasps:
        t = g.terms
        want = math.log(t["F1"]) + math.log(t["F2"]) + 3.0 * math.log(t["F5"]) + 0.05 * t["F3"] + 0.1 * t["F4"]
        assert g.F == pytest.approx(want)


def test_fig6_placements_give_different_grasps():
    """Fig. 6 / 10: the bottle at different places before the fixed arm: approaches differ by > 30 degrees."""
    bottle = make_object("bottle", seed=0, shape_error=PAPER_SHAPE_ERROR)
    approaches = []
    for xy in [(0.40, 0.0), (0.0, 0.40)]:
        r = _plan(bottle, top=1, name="katana", f3=F3Config(mode="exists"), object_pose=(*xy, 0.0, 0.0))
        assert r.grasps, r.why_none()
        approaches.append(r.grasps[0].approach)
    assert math.degrees(math.acos(np.clip(approaches[0] @ approaches[1], -1, 1))) > 30


def test_out_of_reach_everywhere_is_reported(box):
    r = _plan(box, name="katana", f3=F3Config(mode="exists"), object_pose=(1.5, 0.0, 0.0, 0.0))
    assert not r.grasps
    assert "no grasp is reachable" in r.why_none() and "beyond the arm's reach" in r.why_none()


def test_mobile_base_paper_f3_and_straight_f4(box):
    r = _plan(box, name="katana-mobile", object_pose=(1.2, 0.4, 0.0, 0.3), start=(0.0, 0.0, 0.0))
    g = r.grasps[0]
    pl = g.placement
    assert np.isfinite(pl.F3) and pl.F3 > 0
    # empty map: F4 is the straight distance from the start to the chosen base pose
    assert pl.F4 == pytest.approx(np.hypot(*pl.base[:2]), rel=1e-9)
    assert g.F == pytest.approx(g.terms["F1"] + 0.1 * g.terms["F2"] + 0.05 * pl.F3 + 0.1 * pl.F4)
    robot = load_robot("katana-mobile")
    J = robot.jacobian(pl.q)
    assert J.shape == (6, 8)
    assert pl.F3 == pytest.approx(1 / math.sqrt(np.linalg.det(J @ J.T)))
    np.testing.assert_allclose(pl.q[:3], pl.base)
    # ranking: F ascending
    assert [x.F for x in r.grasps] == sorted(x.F for x in r.grasps)


def test_moving_the_robot_and_object_together_changes_nothing(box):
    a = _plan(box, top=1, name="katana-mobile", object_pose=(1.0, 0.0, 0.0, 0.0), start=(0.0, 0.0, 0.0))
    b = _plan(box, top=1, name="katana-mobile", object_pose=(3.0, -2.0, 0.0, 0.0), start=(2.0, -2.0, 0.0))
    ga, gb = a.grasps[0], b.grasps[0]
    np.testing.assert_allclose(ga.hand2obj, gb.hand2obj, atol=1e-9)
    assert ga.F == pytest.approx(gb.F, abs=1e-6)
    np.testing.assert_allclose(ga.placement.base[:2] - [0.0, 0.0], gb.placement.base[:2] - [2.0, -2.0], atol=1e-6)


def test_f4_on_the_room_map_changes_the_base_pose(box):
    common = dict(name="katana-mobile", start=EXAMPLE_ROOM_START, object_pose=EXAMPLE_ROOM_OBJECT)
    on_map = _plan(box, top=1, map=example_room_path(), **common).grasps[0].placement
    no_f4 = _plan(box, top=1, w4=0.0, map=example_room_path(), **common).grasps[0].placement
    empty = _plan(box, top=1, **common).grasps[0].placement
    oy = EXAMPLE_ROOM_OBJECT[1]
    assert on_map.base[1] < oy  # round the partition: the desk's south side is nearer by path
    assert empty.base[1] > oy  # as the crow flies the north side is nearer
    assert not np.allclose(on_map.base, no_f4.base)
    assert on_map.path is not None and on_map.path[:, 1].min() < 1.5  # the path goes round the wall's end
    assert on_map.F4 > np.hypot(*(on_map.base[:2] - EXAMPLE_ROOM_START[:2]))


def test_start_inside_an_obstacle(box):
    with pytest.raises(VoxgraspError, match="inside an obstacle"):
        _plan(box, name="katana-mobile", map=example_room_path(), start=(2.6, 3.0, 0.0), object_pose=EXAMPLE_ROOM_OBJECT)


def test_paper_f3_on_the_fixed_arm_is_refused(box):
    with pytest.raises(VoxgraspError, match="at least 6 joints"):
        _plan(box, name="katana", f3=F3Config(mode="paper"))


def test_lift_variant_runs_on_the_fixed_arm(box):
    r = _plan(box, top=1, name="katana", f3=F3Config(mode="lift"))
    assert r.grasps and 0 < r.grasps[0].terms["F3"] < math.inf


def test_cli_plan_with_robot_json(tmp_path, capsys):
    out = tmp_path / "g.json"
    rc = main(["plan", "--object", "box", "--robot", "katana-mobile", "--map", example_room_path(),
               "--start", "1,4,0", "--object-pose", "4.1,2.5,0,0", "--top", "2", "--out", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())
    g = data["grasps"][0]
    for key in ("base_pose", "q_rad_or_m", "F3", "F4", "ik_position_error_m", "ik_orientation_error_rad", "base_path_m"):
        assert key in g["robot"]
    assert data["robot"]["ik_solves"] >= 1
    assert set(g["terms"]) == {"F1", "F2", "F3", "F4", "F5", "F6"}  # the default preset weighs F5 and F6 (w5 = w6 = 3)
    assert data["config"]["search"]["surface_clearance"] == 0.002


@pytest.mark.parametrize("argv,match", [
    (["--robot", "nosuch"], "not a preset"),
    (["--map", "x.yaml"], "needs --robot"),
    (["--robot", "katana", "--object-pose", "1,2"], "--object-pose takes 4"),
    (["--robot", "katana", "--object-pose", "1.5,0,0,0"], "no grasp is reachable"),
    (["--robot", "katana-mobile", "--map", "/nonexistent/map.yaml"], "no such map"),
    (["--robot", "katana-mobile", "--map", "@ROOM", "--start", "2.6,3,0", "--object-pose", "4.1,2.5,0,0"], "inside an obstacle"),
])
def test_cli_bad_robot_input(tmp_path, capsys, argv, match):
    argv = [a.replace("@ROOM", example_room_path()) for a in argv]
    out = tmp_path / "g.json"
    rc = main(["plan", "--object", "box", "--out", str(out)] + argv)
    assert rc == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
    assert not out.exists()


def test_no_base_pose_can_reach_the_object(box):
    with pytest.raises(VoxgraspError, match="no base pose around the object"):
        _plan(box, name="katana-mobile", map=example_room_path(), start=EXAMPLE_ROOM_START, object_pose=(9.0, 9.0, 0.0, 0.0))


def test_base_poses_include_the_shoulder_pressed_against_the_desk():
    """The fixed rings (0.15 m + 0.1 m steps from the grasp) stand 0.16 m off the desk's south edge behind a grasp
    0.19 m from it; the poses with the shoulder as near as the footprint allows (0.10 m: disc 0.25 m, shoulder
    0.15 m ahead of its centre) must be among the candidates, since the Katana's short reach over the desk
    (its shoulder 5 cm above the top) often has no other pose (docs/pick-eval: 4 of 15 failed picks plan so)."""
    from voxgrasp.robot.base_motion import example_room_path
    from voxgrasp.robot.search import _bases

    from voxgrasp.robot.base_motion import BaseConfig

    cfg = RobotSearchConfig(name="katana-mobile", map=example_room_path(), start=(1.0, 4.0, 0.0),
                            object_pose=(4.2, 2.44, 0.0, 0.0), base=BaseConfig(flush=True))
    robot = load_robot(cfg.robot_config())
    hand = np.eye(4)
    hand[:3, 0] = (0.0, 1.0, 0.0)   # approach along +y, horizontal: from the south edge (y = 2.25)
    hand[:3, 1] = (-1.0, 0.0, 0.0)
    hand[:3, 3] = (4.2, 2.44, 0.03)
    etas, f4, field_, ring = _bases(robot, cfg, object_pose(*cfg.object_pose), hand[None])
    sh = np.array([robot.shoulder(e)[:2] for e in etas])
    behind = (np.abs(sh[:, 0] - 4.2) < 1e-6) & (sh[:, 1] < 2.25)   # on the line behind the approach
    gap = 2.25 - sh[behind, 1]
    assert gap.min() >= 0.10 - 1e-9
    assert gap.min() < 0.115   # flush with the desk, within one 1 cm step
    assert np.isfinite(f4).all() and len(ring) == len(etas)
    # without BaseConfig.flush (the default), only the fixed rings: none nearer than 0.15 m
    etas0, *_ = _bases(robot, dataclasses.replace(cfg, base=BaseConfig()), object_pose(*cfg.object_pose), hand[None])
    sh0 = np.array([robot.shoulder(e)[:2] for e in etas0])
    behind0 = (np.abs(sh0[:, 0] - 4.2) < 1e-6) & (sh0[:, 1] < 2.25)
    assert (2.25 - sh0[behind0, 1]).min() > 0.15
