"""The strict judge against analytic cases: Coulomb's threshold, the table, the palm, the swept approach, the close."""

import numpy as np
import pytest

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.sim.convex import ConvexParts, convex_parts
from voxgrasp.sim.judge import Judge, TrialConfig
from voxgrasp.sim.strict import GRIPPERS, Gripper, StrictConfig, StrictJudge

G = 9.81


def box(extents, centre_xy=(0.0, 0.0), bottom=0.0) -> ConvexParts:
    """A box resting with its bottom at z = ``bottom``."""
    import trimesh

    m = trimesh.creation.box(extents=extents)
    v = np.asarray(m.vertices) + [centre_xy[0], centre_xy[1], bottom + extents[2] / 2]
    return convex_parts(v, np.asarray(m.faces))


def top_grasp(z, x=0.0, y=0.0):
    """Straight down, closing along -x (the box's 30 mm side)."""
    T = np.eye(4)
    T[:3, 0] = [0, 0, -1]
    T[:3, 1] = [-1, 0, 0]
    T[:3, 2] = np.cross(T[:3, 0], T[:3, 1])
    T[:3, 3] = [x, y, z]
    return T


def side_grasp(x, z):
    """From -x towards +x, closing along +y, pads' width vertical: the pads' lower edges are at z - 15 mm."""
    T = np.eye(4)
    T[:3, 0] = [1, 0, 0]
    T[:3, 1] = [0, 1, 0]
    T[:3, 2] = [0, 0, 1]
    T[:3, 3] = [x, 0.0, z]
    return T


@pytest.fixture(scope="module")
def low_box():
    # 60 mm along the approach (x), 30 mm across the jaw (y), 50 mm tall
    return box((0.060, 0.030, 0.050))


ONE = dict(frictions=(0.8,), masses=(0.2,))


def test_coulomb_threshold(low_box):
    # two pads, each pressing F, friction mu: the box (m) holds when 2 mu F >= m g
    mass, mu = 0.3, 0.5
    theory = mass * G / (2 * mu)

    def holds(force):
        cfg = StrictConfig(gripper=Gripper(force, 0.1, "test"), frictions=(mu,), masses=(mass,), shake_time=0.0, vertical_time=0.0,
                           lift_time=2.0)  # a slow lift: 0.12 m/s² at most, so the static threshold is measured
        return StrictJudge(low_box, config=cfg).trial(side_grasp(-0.005, 0.025), 0.030).success

    lo, hi = 0.5 * theory, 2.0 * theory
    assert not holds(lo) and holds(hi)
    for _ in range(5):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    assert abs((lo + hi) / 2 - theory) <= 0.15 * theory


def test_the_verdict_needs_every_friction_and_mass(low_box):
    # 4 N per pad: 0.1 kg at mu 1.0 needs 0.49 N and holds; 0.6 kg at mu 0.5 needs 5.9 N and slips
    cfg = StrictConfig(gripper=Gripper(4.0, 0.1, "test"), frictions=(0.5, 1.0), masses=(0.1, 0.6))
    r = StrictJudge(low_box, config=cfg).trial(side_grasp(-0.005, 0.025), 0.030)
    assert r.held[(1.0, 0.1)] and not r.held[(0.5, 0.6)]
    assert not r.success and r.reason != "success" and 0 < r.held_fraction < 1


def test_fingers_one_millimetre_into_the_table_fail_and_two_above_hold(low_box):
    j = StrictJudge(low_box, config=StrictConfig(**ONE))
    # from above, closing across the 30 mm side: the fingertips are 30 mm below the grasp centre
    down = lambda z: top_grasp(z) @ _turn_closing()  # noqa: E731
    into = j.trial(down(0.030 - 0.001), 0.030)
    assert not into.success and into.reason == "table_collision"  # at the grasp pose, not at the pre-grasp pose
    assert into.min_desk_m == pytest.approx(-0.001, abs=1e-5)
    above = j.trial(down(0.030 + 0.002), 0.030)
    assert above.success, above.reasons
    assert above.min_desk_m == pytest.approx(0.002, abs=1e-5)
    # from the side, the pads' lower edges 1 mm into the table (already at the pre-grasp pose), then 2 mm above it
    side = j.trial(side_grasp(-0.005, 0.015 - 0.001), 0.030)
    assert not side.success and side.reason == "start_collision" and side.min_desk_m == pytest.approx(-0.001, abs=1e-5)
    assert j.trial(side_grasp(-0.005, 0.015 + 0.002), 0.030).success


def _turn_closing():
    """Turn the hand 90 degrees about its approach axis (closing along y of the object instead of x)."""
    T = np.eye(4)
    T[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
    return T


def test_the_default_sweep_holds_a_centred_grasp(low_box):
    r = StrictJudge(low_box).trial(side_grasp(-0.005, 0.025), 0.030)
    assert r.success and len(r.held) == 9 and r.held_fraction == 1.0


def test_a_palm_one_millimetre_inside_the_object_fails_on_the_way_in(low_box):
    # the palm's front face is at x - 30 mm; the box's face at -30 mm
    j = StrictJudge(low_box, config=StrictConfig(**ONE))
    r = j.trial(side_grasp(0.001, 0.025), 0.030)
    assert not r.success and r.reason == "object_collision"
    assert r.min_object_m == pytest.approx(-0.001, abs=1e-4)
    # the same grasp 2 mm further back is clear of the object (and holds)
    ok = j.trial(side_grasp(-0.002, 0.025), 0.030)
    assert ok.reason == "success" and ok.min_object_m > 0
    # the project's judge, which checks contact only at the pre-grasp pose, does not see the palm
    assert Judge(low_box).trial(side_grasp(0.001, 0.025), 0.030).reason != "start_collision"


def test_a_grasp_that_starts_in_collision_fails(low_box):
    j = StrictJudge(low_box, config=StrictConfig(**ONE))
    # the pre-grasp pose 30 mm back still has the palm 25 mm inside the box
    r = j.trial(side_grasp(0.035, 0.025), 0.030)
    assert not r.success and r.reason == "start_collision" and not r.held


def test_the_approach_is_visited_at_one_millimetre_steps(low_box, monkeypatch):
    j = StrictJudge(low_box, config=StrictConfig(**ONE))
    seen = []
    real = j._distances

    def record():
        seen.append(j.data.qpos[j._hand_q: j._hand_q + 3].copy())
        return real()

    monkeypatch.setattr(j, "_distances", record)
    T = side_grasp(-0.005, 0.025)
    assert j.sweep(T, 0.040)[0] is None
    seen = np.array(seen)
    np.testing.assert_allclose(seen[0], T[:3, 3] - 0.030 * T[:3, 0], atol=1e-12)  # the pre-grasp pose
    np.testing.assert_allclose(seen[-1], T[:3, 3], atol=1e-12)  # the grasp pose
    assert np.linalg.norm(np.diff(seen, axis=0), axis=1).max() <= 0.001 + 1e-12
    with pytest.raises(VoxgraspError, match="step"):
        StrictConfig(step=0.01)


def test_a_slow_close_still_reaches_the_object(low_box):
    # fully open (80 mm) on a 30 mm box at 2 cm/s: 1.25 s of travel, longer than the project judge's 0.3 s window
    slow = StrictConfig(gripper=Gripper(10.0, 0.02, "test"), **ONE)
    assert StrictJudge(low_box, config=slow).trial(side_grasp(-0.005, 0.025), None).success
    old = Judge(low_box, config=TrialConfig(close_speed=0.02)).trial(side_grasp(-0.005, 0.025), None)
    assert not old.success


def test_fingers_meeting_on_nothing_is_its_own_failure(low_box):
    r = StrictJudge(low_box, config=StrictConfig(**ONE)).trial(side_grasp(-0.005, 0.025) @ _shift_y(0.2), 0.030)
    assert not r.success and r.reason == "closed_empty"


def _shift_y(dy):
    T = np.eye(4)
    T[1, 3] = dy
    return T


def test_the_object_mass_replaces_the_sweep(low_box):
    j = StrictJudge(low_box, config=StrictConfig(frictions=(0.8,)), mass=0.414)
    assert j.masses == (0.414,)
    r = j.trial(side_grasp(-0.005, 0.025), 0.030)
    assert list(r.held) == [(0.8, 0.414)]
    assert j.model.body_mass[j._obj_body] == pytest.approx(0.414)
    with pytest.raises(VoxgraspError, match="mass"):
        StrictJudge(low_box, mass=-1.0)


def test_a_swept_mass_is_no_more_than_the_object_could_weigh(low_box):
    # a 20 mm cube (8 cm³) made of steel (7850 kg/m³) weighs 62.8 g: the 0.1, 0.3 and 0.6 kg of the sweep
    # would be 12.5, 37.5 and 75 g/cm³, objects that cannot exist, so each is judged at 62.8 g, once
    cube = box((0.020, 0.020, 0.020))
    steel = 7850.0 * 0.020**3
    j = StrictJudge(cube, config=StrictConfig(frictions=(0.5,)))
    assert j.mass_bound == pytest.approx(steel, rel=1e-9) and j.masses == (pytest.approx(steel, rel=1e-9),)
    r = j.trial(side_grasp(0.0, 0.017), 0.020)
    assert list(r.held) == [(0.5, j.masses[0])] and r.success, r.reasons
    assert j.model.body_mass[j._obj_body] == pytest.approx(steel, rel=1e-9)
    # a 40 mm cube (64 cm³, 502.4 g of steel): only the 0.6 kg condition is bounded
    big = StrictJudge(box((0.040, 0.040, 0.040)))
    assert big.masses == (0.1, 0.3, pytest.approx(7850.0 * 0.040**3, rel=1e-9))
    # the 90 cm³ box of the other tests (706.5 g of steel) keeps the whole sweep
    assert StrictJudge(low_box).masses == (0.1, 0.3, 0.6)
    # a published (measured) mass is never bounded; no bound when asked for none
    given = StrictJudge(cube, mass=0.2)
    assert given.masses == (0.2,) and given.mass_bound is None
    assert StrictJudge(cube, config=StrictConfig(max_density=None)).masses == (0.1, 0.3, 0.6)
    with pytest.raises(VoxgraspError, match="density"):
        StrictConfig(max_density=0.0)


def test_too_wide_and_bad_inputs(low_box):
    j = StrictJudge(low_box, config=StrictConfig(**ONE))
    assert j.trial(side_grasp(-0.005, 0.025), 0.09).reason == "too_wide"
    with pytest.raises(VoxgraspError, match="rigid"):
        j.trial(np.diag([2.0, 1, 1, 1]), 0.03)
    with pytest.raises(VoxgraspError, match="clearance"):
        j.trial(side_grasp(-0.005, 0.025), 0.03, clearance=-1.0)
    with pytest.raises(VoxgraspError):
        Gripper(0.0, 0.1, "x")
    assert set(GRIPPERS) >= {"paper", "katana"} and all(g.source for g in GRIPPERS.values())


def test_ycb_masses_are_published_values_in_kilograms():
    from voxgrasp.eval.masses import ycb_mass, ycb_masses
    from voxgrasp.eval.ycb import ycb_names

    table = ycb_masses()
    names = set(ycb_names())
    assert set(table) <= names and len(table) >= 45  # every row names a shipped mesh
    assert ycb_mass("003_cracker_box") == pytest.approx(0.411)  # Calli et al. 2015: 411 g
    assert ycb_mass("005_tomato_soup_can") == pytest.approx(0.349)
    assert ycb_mass("065-a_cups") is None  # a set: no single mass
    assert all(0.001 < m < 2.0 and src for m, src in table.values())


def test_the_harness_gives_the_strict_judge_the_published_mass(low_box):
    from voxgrasp.eval.evaluate import EvalConfig, make_judge
    from voxgrasp.eval.ycb import PlacedObject

    obj = PlacedObject("003_cracker_box", np.zeros((0, 3)), np.zeros((0, 3), int), low_box, np.eye(4))
    j = make_judge(obj, EvalConfig(judge="strict"))
    assert isinstance(j, StrictJudge) and j.masses == (pytest.approx(0.411),)
    unknown = make_judge(PlacedObject("some_mesh", obj.vertices, obj.faces, low_box, np.eye(4)), EvalConfig(judge="strict"))
    assert unknown.masses == (0.1, 0.3, 0.6)
    assert isinstance(make_judge(obj, EvalConfig()), Judge)
    with pytest.raises(VoxgraspError, match="judge"):
        EvalConfig(judge="lenient")


def test_the_holdable_mass_bound_is_necessary(low_box):
    cfg = StrictConfig(frictions=(0.5,))
    limit = cfg.max_holdable_mass()
    # 2 mu F / (g + peak vertical acceleration): the vertical shake's A (2 pi f)^2 exceeds the lift's h pi^2 / (2 t^2)
    assert limit == pytest.approx(2 * 0.5 * 10.0 / (9.81 + 0.015 * (4 * np.pi) ** 2))
    # a box 10 % heavier than the bound fails however well it is held (the centred grasp of the default sweep)
    assert not StrictJudge(low_box, config=cfg, mass=1.1 * limit).trial(side_grasp(-0.005, 0.025), 0.030).success
