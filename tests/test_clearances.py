"""The search's clearances (SearchConfig.desk_clearance, surface_clearance, noise_margin) and the gaps it reports.

The oracles are the hand's geometry (voxgrasp.core.hand: its boxes at the end poses, and the approach sampled at
0.25 mm steps) and the search itself with the desk or the clearance moved by the reported gap.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.hand import HandConfig, hand_lowest_point
from voxgrasp.core.planner import PlanConfig, plan
from voxgrasp.core.search.surface_gap import surface_gaps
from voxgrasp.core.search import SearchConfig, search_candidates
from voxgrasp.core.voxel_model import VoxelConfig, build_voxel_model
from voxgrasp.perception.objects import make_object
from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR

HAND = HandConfig()
STEP = 0.00025  # the sampled approach's step, m


@pytest.fixture(scope="module")
def models():
    """The paper's box (clean, 5 mm voxels) and its bottle with the paper's noise (10 mm voxels)."""
    return (build_voxel_model(make_object("box", seed=0)),
            build_voxel_model(make_object("bottle", seed=1, shape_error=PAPER_SHAPE_ERROR), VoxelConfig(voxel_size=0.010)))


def _box_dist(p: np.ndarray, lo, hi) -> np.ndarray:
    """Distances of points (n, 3) to the box [lo, hi] (3-vectors)."""
    return np.linalg.norm(np.maximum(np.maximum(np.asarray(lo) - p, p - np.asarray(hi)), 0.0), axis=1)


def _sampled_surface_gap(points, hand2obj, width, c, hand, inflation):
    """The surface gap from the hand's own boxes, the approach sampled every STEP (an independent oracle)."""
    R, t = hand2obj[:3, :3], hand2obj[:3, 3]
    q = (points - t) @ R  # surface positions in the hand frame
    L, W, T, Pd, Pw = hand.pad_length, hand.pad_width, hand.finger_thickness, hand.palm_depth, hand.palm_width
    Ph = hand.max_opening / 2 + T
    best = np.inf
    for back in np.append(np.arange(0.0, hand.approach_distance, STEP), hand.approach_distance):
        best = min(best, _box_dist(q, [-L / 2 - Pd - back, -Ph, -Pw / 2], [-L / 2 - back, Ph, Pw / 2]).min())
        for sign in (1.0, -1.0):
            behind = sign * q[:, 1] > width / 2 + c + 1e-9
            if behind.any():
                y = sorted((sign * (width / 2 + c), sign * (width / 2 + c + T)))
                best = min(best, _box_dist(q[behind], [-L / 2 - back, y[0], -W / 2], [L / 2 - back, y[1], W / 2]).min())
    return best - inflation


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(which=st.integers(0, 1), desk=st.floats(0.0, 0.005), surface=st.floats(0.0, 0.004), noise=st.floats(0.0, 0.002),
       means=st.booleans())
def test_gaps_are_at_least_the_clearances_and_match_the_hand_geometry(models, which, desk, surface, noise, means):
    model = models[which]
    cfg = SearchConfig(rotation_step_deg=30.0, pad_shifts=(0.0, 0.02), desk_clearance=desk, surface_clearance=surface,
                       noise_margin=noise, positions="means" if means else "centres")
    cand = search_candidates(model, HAND, cfg)
    ps, ks = np.nonzero(cand.reason == 0)
    assert len(ps) > 0
    assert (cand.desk_gap[ps, ks] >= desk - 1e-9).all()
    gaps = surface_gaps(model, HAND, cfg, cand, ps, ks)  # (the search decides; surface_gaps measures)
    assert (gaps >= surface - 1e-9).all()
    pos = model.surface_points if means else model.surface_centres
    rng = np.random.default_rng(0)
    for i in rng.choice(len(ps), size=min(6, len(ps)), replace=False):
        p, k = ps[i], ks[i]
        T = cand.hand2obj(p, k)
        w, c = cand.width[p, k], cand.clearance[p, k]
        # the desk gap is the lowest corner of the hand's boxes over the motion, from the support plane
        assert cand.desk_gap[p, k] == pytest.approx(hand_lowest_point(T, w, HAND, clearance=c) - cand.support_z, abs=1e-9)
        # the surface gap is the swept one: sampling the approach finds no smaller gap, and one within a step of it
        sampled = _sampled_surface_gap(pos, T, w, c, HAND, cfg.surface_inflation(model.voxel_size))
        assert gaps[i] - 1e-9 <= sampled <= gaps[i] + STEP


def test_moving_the_desk_or_the_clearance_by_the_gap_rejects(models):
    model = models[0]
    cfg = SearchConfig(rotation_step_deg=30.0, pad_shifts=(0.0, 0.02), desk_clearance=0.001, surface_clearance=0.001, support_z=0.0)
    cand = search_candidates(model, HAND, cfg)
    ps, ks = np.nonzero(cand.reason == 0)
    assert len(ps) > 0
    # the candidates nearest the desk and nearest the surface, and a few others
    gaps = surface_gaps(model, HAND, cfg, cand, ps, ks)
    picks = {int(np.argmin(cand.desk_gap[ps, ks])), int(np.argmin(gaps))}
    picks |= set(np.random.default_rng(1).choice(len(ps), size=4, replace=False).tolist())
    for i in picks:
        p, k = ps[i], ks[i]
        raised = search_candidates(model, HAND, dataclasses.replace(cfg, support_z=float(cand.desk_gap[p, k]) + 0.001))
        # the planned motion is no longer clear of the desk: rejected, or planned with the fingers opened less
        assert raised.reason[p, k] != 0 or raised.clearance[p, k] < cand.clearance[p, k] - 1e-9
        stricter = search_candidates(model, HAND, dataclasses.replace(cfg, surface_clearance=float(gaps[i]) + 0.001))
        assert stricter.reason[p, k] == 9


def test_a_fixed_opening_makes_the_desk_gap_exact(models):
    # when the fingers may not open less (min_clearance = the approach clearance), raising the desk by the gap
    # less the desk clearance plus 1 mm (and so by the gap plus 1 mm) rejects the candidate, and raising it by
    # the gap less the clearance less 1 mm keeps it
    model = models[0]
    cfg = SearchConfig(rotation_step_deg=45.0, min_clearance=HAND.approach_clearance / model.voxel_size, support_z=0.0,
                       desk_clearance=0.002)
    cand = search_candidates(model, HAND, cfg)
    ps, ks = np.nonzero(cand.feasible)
    gaps = cand.desk_gap[ps, ks]
    for i in (int(np.argmin(gaps)), int(np.argmax(gaps))):
        p, k = ps[i], ks[i]
        spare = float(gaps[i]) - cfg.desk_clearance
        for up in (float(gaps[i]) + 0.001, spare + 0.001):
            assert search_candidates(model, HAND, dataclasses.replace(cfg, support_z=up)).reason[p, k] == 6
        assert search_candidates(model, HAND, dataclasses.replace(cfg, support_z=spare - 0.001)).reason[p, k] == 0


def test_plan_reports_the_gaps(models):
    cfg = PlanConfig(search=SearchConfig(desk_clearance=0.002, surface_clearance=0.001, support_z=0.0, pad_shifts=(0.0, 0.02)))
    res = plan(models[0], cfg, top=3)
    assert res.grasps
    for g in res.grasps:
        d = g.to_dict()
        assert d["desk_gap_m"] >= 0.002 - 1e-9 and d["surface_gap_m"] >= 0.001 - 1e-9
        assert g.desk_gap in res.candidates.desk_gap[g.p1]
        k = int(np.flatnonzero(np.isclose(res.candidates.xi, g.xi) & np.isclose(res.candidates.desk_gap[g.p1], g.desk_gap))[0])
        assert g.surface_gap == surface_gaps(res.model, cfg.hand, cfg.search, res.candidates, [g.p1], [k])[0]


@pytest.mark.parametrize("bad", [dict(desk_clearance=-0.001), dict(surface_clearance=-1.0), dict(noise_margin=float("nan")),
                                 dict(desk_clearance=5.0)])
def test_clearances_are_validated(bad):
    with pytest.raises(VoxgraspError):
        SearchConfig(**bad)
