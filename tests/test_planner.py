import dataclasses
import json

import numpy as np
import pytest

from voxgrasp.core.ranking import AntipodalConfig

from tests.conftest import dense_box
from voxgrasp.core.scoring.objective import ObjectiveConfig, objective
from voxgrasp.perception.objects import make_object
from voxgrasp.core.planner import PlanConfig, plan
from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR


@pytest.fixture(scope="module")
def box_plan():
    return plan(make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR), top=5)


def test_grasps_are_ranked_and_complete(box_plan):
    g = box_plan.grasps
    assert [x.rank for x in g] == [1, 2, 3, 4, 5]
    assert all(a.F <= b.F for a, b in zip(g, g[1:]))
    best = g[0]
    assert best.F == pytest.approx(1.0 * best.terms["F1"] + 0.1 * best.terms["F2"])
    assert 0 < best.width <= 0.08
    R = best.hand2obj[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    # both contacts lie on the closing axis side of the hand, finger 1 first
    assert (best.contact2 - best.contact1) @ best.closing > 0


def test_counts_add_up(box_plan):
    r = box_plan
    assert r.n_feasible + sum(r.rejected.values()) == r.n_candidates == r.model.n_surface * 36


def test_json_has_everything(box_plan):
    d = json.loads(json.dumps(box_plan.to_dict()))
    g = d["grasps"][0]
    for key in ("rank", "F", "terms", "s1_m2", "s2_m2", "width_m", "contact1_m", "contact2_m", "hand2obj", "approach", "closing"):
        assert key in g
    assert d["model"]["surface_voxels"] == box_plan.model.n_surface
    assert d["candidates"]["evaluated"] == box_plan.n_candidates
    assert set(d["timings_s"]) >= {"voxelize", "search", "score", "total"}
    assert d["config"]["hand"]["max_opening"] == 0.08 and d["voxgrasp"]


def test_object_wider_than_the_hand_says_why():
    cube = dense_box((0.1, 0.1, 0.1), 100_000, np.random.default_rng(0), centre=(0, 0, 0.05))
    r = plan(cube)
    assert r.grasps == () and r.n_feasible == 0
    why = r.why_none()
    assert "wider than the 80 mm opening" in why and "too_wide" in why
    assert max(r.rejected, key=r.rejected.get) == "too_wide"


def test_plans_are_deterministic():
    a = plan(make_object("bottle", seed=4, shape_error=PAPER_SHAPE_ERROR))
    b = plan(make_object("bottle", seed=4, shape_error=PAPER_SHAPE_ERROR))
    np.testing.assert_array_equal(a.F, b.F)
    assert [g.p1 for g in a.grasps] == [g.p1 for g in b.grasps]


def test_zero_weight_terms_are_left_out():
    F = objective({"F1": np.array([1.0, 2.0]), "F2": np.array([np.inf, 1.0])}, ObjectiveConfig(w2=0.0))
    np.testing.assert_array_equal(F, [1.0, 2.0])


def test_heavier_balance_weight_moves_the_hollow_box_grasp_to_the_centre():
    # with w2 large, balance dominates and the grasp returns over the hollow (the paper's trade-off)
    cfg = PlanConfig(objective=ObjectiveConfig(w2=10.0))
    r = plan(make_object("hollow_box", seed=0), cfg, top=1)
    assert abs(r.grasps[0].hand2obj[1, 3]) < 0.006


def test_top_grasps_are_distinct(box_plan):
    g = box_plan.grasps
    for i, a in enumerate(g):
        for b in g[:i]:
            same_place = np.linalg.norm(a.hand2obj[:3, 3] - b.hand2obj[:3, 3]) <= box_plan.model.voxel_size
            same_axes = a.approach @ b.approach > np.cos(np.deg2rad(15)) and abs(a.closing @ b.closing) > np.cos(np.deg2rad(15))
            assert not (same_place and same_axes)
    every = plan(box_plan.model, top=5, distinct=False)
    assert every.grasps[0].F == g[0].F and len(every.grasps) == 5


def test_achievable_s0_changes_nothing_where_a_full_pad_contact_exists(box_plan):
    # the paper's box has faces larger than the pad: S0 is the pad-based one either way
    cfg = PlanConfig(objective=ObjectiveConfig(s0_mode="achievable"))
    r = plan(make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR), cfg, top=5)
    np.testing.assert_array_equal(r.F, box_plan.F)


def test_achievable_s0_counts_the_best_contact_of_a_thin_object_as_enough():
    # a 12 mm tall bar: no pad contact can exceed 12 x 30 mm, far under the pad-based S0 (80 % of 60 x 30 mm)
    rng = np.random.default_rng(0)
    bar = dense_box((0.02, 0.16, 0.012), 60_000, rng, centre=(0, 0, 0.006))
    from voxgrasp.core.search import SearchConfig

    # (no desk clearance: with these pad shifts the fingertips reach no lower than 5 mm below P1, and a desk
    # clearance would leave this bar no grasp; this test is about S0)
    search = SearchConfig(pad_shifts=(0.0, 0.0125, 0.025), desk_clearance=0.0)
    paper = plan(bar, PlanConfig(search=search), top=3)
    ach = plan(bar, PlanConfig(search=search, objective=ObjectiveConfig(s0_mode="achievable")), top=3)
    smax = np.nanmax(np.where(np.isfinite(paper.F), np.minimum(paper.candidates.s1, paper.candidates.s2), np.nan))
    assert smax < 0.8 * 0.060 * 0.030
    assert min(g.terms["F1"] for g in paper.grasps) > 1.0  # every contact "small" by the paper's S0
    assert ach.grasps[0].terms["F1"] == 1.0  # the largest contact is "enough"
    ok = np.isfinite(paper.terms["F1"])
    assert (ach.terms["F1"][ok] <= paper.terms["F1"][ok]).all()  # a smaller S0 never raises F1
    # the balance now counts: the top grasps stay nearer the bar's middle (its centre of mass)
    spread = lambda r: max(abs(g.hand2obj[1, 3]) for g in r.grasps)  # noqa: E731
    assert spread(ach) < spread(paper)


def test_continuous_f1_takes_the_bonus_off_the_single_largest_contact_of_a_thin_object():
    # with the achievable S0 on a 12 mm bar only the largest contact has F1 = 1 (eq. 2 jumps from e to 1 there);
    # the continuous form divides every other F1 by e, so in the log form those grasps gain exactly w1 on it
    rng = np.random.default_rng(0)
    bar = dense_box((0.02, 0.16, 0.012), 60_000, rng, centre=(0, 0, 0.006))
    from voxgrasp.core.search import SearchConfig

    # (no desk clearance: with these pad shifts the fingertips reach no lower than 5 mm below P1, and a desk
    # clearance would leave this bar no grasp; this test is about S0)
    search = SearchConfig(pad_shifts=(0.0, 0.0125, 0.025), desk_clearance=0.0)
    obj = dict(s0_mode="achievable", form="log")
    jump = plan(bar, PlanConfig(search=search, objective=ObjectiveConfig(**obj)), top=3)
    cont = plan(bar, PlanConfig(search=search, objective=ObjectiveConfig(**obj, f1_at_cap="continuous")), top=3)
    ok = np.isfinite(jump.F)
    full = ok & (jump.terms["F1"] == 1.0)
    assert 0 < full.sum() < 0.05 * ok.sum()  # the largest contact: a few candidates
    np.testing.assert_allclose(cont.terms["F1"][full], 1.0)
    np.testing.assert_allclose(cont.terms["F1"][ok & ~full], jump.terms["F1"][ok & ~full] / np.e)
    np.testing.assert_allclose(cont.F[ok & ~full], jump.F[ok & ~full] - 1.0)
    np.testing.assert_allclose(cont.F[full], jump.F[full])


def test_continuous_f1_at_cap_changes_nothing_where_a_full_pad_contact_exists(box_plan):
    # the paper's box: S0 is the pad-based threshold, eq. 2's jump ("enough contact") is kept
    cfg = PlanConfig(objective=ObjectiveConfig(s0_mode="achievable", f1_at_cap="continuous"))
    r = plan(make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR), cfg, top=5)
    np.testing.assert_array_equal(r.F, box_plan.F)


def test_f5_is_left_out_by_default_and_pulls_the_grasp_axis_to_the_centre_of_mass(box_plan):
    assert "F5" not in box_plan.terms and all("F5" not in g.terms for g in box_plan.grasps)
    cloud = make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR)
    cfg = PlanConfig(objective=ObjectiveConfig(form="log", w1=1.0, w2=1.0, w5=2.0))
    r = plan(cloud, cfg, top=5)
    base = plan(cloud, PlanConfig(objective=ObjectiveConfig(form="log", w1=1.0, w2=1.0)), top=5)
    ok = np.isfinite(r.F)
    np.testing.assert_array_equal(ok, np.isfinite(base.F))  # F5 is finite wherever the candidate is
    np.testing.assert_allclose(r.F[ok], base.F[ok] + 2.0 * np.log(r.terms["F5"][ok]))
    assert all(g.terms["F5"] >= 1.0 for g in r.grasps)
    from voxgrasp.core.scoring.gravity_balance import centre_of_mass

    com = centre_of_mass(r.model)
    dist = lambda g: np.linalg.norm(np.cross(g.contact2 - g.contact1, com - g.contact1)) / np.linalg.norm(g.contact2 - g.contact1)  # noqa: E731
    assert dist(r.grasps[0]) <= dist(base.grasps[0]) + 1e-9
    assert r.grasps[0].terms["F5"] == pytest.approx(1.0 + dist(r.grasps[0]) / 0.01)


def test_f6_is_left_out_by_default_and_adds_its_log_with_its_weight(box_plan):
    from voxgrasp.core.scoring.gravity_balance import centre_of_mass
    from voxgrasp.core.scoring.torsion import f6_torsion, prior_mass

    assert "F6" not in box_plan.terms and all("F6" not in g.terms for g in box_plan.grasps)
    cloud = make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR)
    obj = ObjectiveConfig(form="log", w1=1.0, w2=1.0)
    r = plan(cloud, PlanConfig(objective=dataclasses.replace(obj, w6=2.0, density=800.0)), top=5)
    base = plan(cloud, PlanConfig(objective=obj), top=5)
    ok = np.isfinite(r.F)
    np.testing.assert_array_equal(ok, np.isfinite(base.F))
    np.testing.assert_allclose(r.F[ok], base.F[ok] + 2.0 * np.log(r.terms["F6"][ok]))
    g = r.grasps[0]
    mass = prior_mass(r.model, 800.0)
    assert mass == pytest.approx(800.0 * r.model.solid.sum() * 0.005**3)
    want = f6_torsion(g.contact1[None], g.contact2[None], [g.s1], [g.s2], centre_of_mass(r.model), mass, friction=0.5,
                      squeeze_force=10.0, vertical_tolerance=np.deg2rad(10.0))[0]
    assert g.terms["F6"] == pytest.approx(want)


def test_bad_f1_at_cap():
    from voxgrasp.core.errors import VoxgraspError

    with pytest.raises(VoxgraspError, match="f1_at_cap"):
        ObjectiveConfig(f1_at_cap="smooth")


def test_bad_s0_mode():
    from voxgrasp.core.errors import VoxgraspError

    with pytest.raises(VoxgraspError, match="s0_mode"):
        ObjectiveConfig(s0_mode="object")


@pytest.mark.parametrize("n", [2, 3])
def test_antipodal_top_reorders_only_the_n_best(n):
    cloud = make_object("bottle", seed=1, shape_error=PAPER_SHAPE_ERROR)
    base = plan(cloud, top=6)
    r = plan(cloud, PlanConfig(stages=(AntipodalConfig(top=n),)), top=6)
    key = lambda g: (g.p1, round(g.xi, 9), round(g.hand2obj[2, 3], 9))  # noqa: E731
    assert [x.rank for x in r.grasps] == list(range(1, 7))
    # the same N grasps first, ordered by their worse pad's normal deviation; the rest as F ranks them
    assert sorted(map(key, r.grasps[:n])) == sorted(map(key, base.grasps[:n]))
    assert [key(g) for g in r.grasps[n:]] == [key(g) for g in base.grasps[n:]]
    dev = [g.normal_deviation for g in r.grasps[:n]]
    assert dev == sorted(dev)
    assert [g.normal_deviation for g in base.grasps[:n]] != dev  # F alone ranks them otherwise here
    # every grasp reports its deviation, in [0, pi], and the JSON carries it
    assert all(0.0 <= g.normal_deviation <= np.pi for g in base.grasps)
    assert "contact_normal_deviation_rad" in json.loads(json.dumps(r.to_dict()))["grasps"][0]


def test_a_box_face_grasp_has_parallel_contact_normals():
    # (no desk clearance: the face grasp of this 60 mm box is the 60 mm pad from the desk up)
    from voxgrasp.core.search import SearchConfig

    r = plan(dense_box((0.05, 0.04, 0.06), 100_000, np.random.default_rng(0), centre=(0, 0, 0.03)),
             PlanConfig(search=SearchConfig(desk_clearance=0.0)), top=1)
    assert np.degrees(r.grasps[0].normal_deviation) < 1.0


def test_bad_antipodal_top():
    from voxgrasp.core.errors import VoxgraspError

    for bad in (-1, 2.5, True):
        with pytest.raises(VoxgraspError, match="antipodal.top"):
            AntipodalConfig(top=bad)
