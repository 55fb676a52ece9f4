import numpy as np
import pytest

from tests.conftest import dense_box
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.search import REASON_KEYS, SearchConfig, closing_basis, search_candidates
from voxgrasp.core.hand import HandConfig
from voxgrasp.perception.objects import make_object
from voxgrasp.core.oriented_points import OrientedPoints
from voxgrasp.perception.scene import hand_lowest_point
from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR
from voxgrasp.core.voxel_model import VoxelConfig, build_voxel_model

V = 0.005


def _voxel_at(model, point):
    d = np.linalg.norm(model.surface_centres - point, axis=1)
    p = int(np.argmin(d))
    assert d[p] < 1e-9
    return p


def _reason(cand, p, k):
    return REASON_KEYS[int(cand.reason[p, k])]


@pytest.fixture(scope="module")
def big_box():
    # 40 mm thick (fits the hand), 200 x 200 mm faces: a pad in the middle of a face sees only that face
    rng = np.random.default_rng(0)
    c = dense_box((0.04, 0.2, 0.2), 400_000, rng, centre=(0, 0, 0.1))
    return build_voxel_model(c)


# a pad well inside a large face has the rest of the face behind it, where the palm would be:
# the contact oracles use a hand reduced to its two pads (no palm, no approach sweep)
PADS_ONLY = HandConfig(palm_depth=0.0, approach_distance=0.0)


def test_pad_on_a_flat_face_touches_pad_area_over_voxel_area(big_box):
    cand = search_candidates(big_box, PADS_ONLY)
    p = _voxel_at(big_box, np.array([0.02, 0.0, 0.1]))
    expected = 0.060 * 0.030 / V**2  # 72 voxels
    k_all = np.arange(cand.reason.shape[1])
    assert _reason(cand, p, 0) == "feasible"
    # axis-aligned: exactly the pad area; every rotation: within one row of the pad (12 voxels)
    assert cand.s1[p, 0] / V**2 == pytest.approx(expected, abs=1e-9)
    ok = cand.reason[p] == 0
    assert ok.sum() >= len(k_all) // 2
    assert (np.abs(cand.s1[p, ok] / V**2 - expected) <= 12).all()
    assert (np.abs(cand.s2[p, ok] / V**2 - expected) <= 12).all()
    assert cand.width[p, 0] == pytest.approx(0.04, abs=1e-9)


def test_full_hand_on_a_large_face_collides(big_box):
    cand = search_candidates(big_box)
    p = _voxel_at(big_box, np.array([0.02, 0.0, 0.1]))
    assert all(_reason(cand, p, k) == "collision" for k in range(cand.reason.shape[1]))


def test_hand_frame_is_right_handed_and_on_the_axis(big_box):
    cand = search_candidates(big_box, PADS_ONLY)
    p = _voxel_at(big_box, np.array([0.02, 0.0, 0.1]))
    T = cand.hand2obj(p, 0)
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(T[:3, 0], [0, 0, -1], atol=1e-12)  # rotation 0: straight down
    np.testing.assert_allclose(T[:3, 1], [-1, 0, 0], atol=1e-12)  # closing into the object
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.1], atol=1e-12)  # midway between the pads


def test_face_wider_than_the_opening_is_rejected_for_width():
    rng = np.random.default_rng(1)
    m = build_voxel_model(dense_box((0.1, 0.05, 0.06), 200_000, rng, centre=(0, 0, 0.03)))
    # (no desk clearance: the 60 mm pad centred on P1 spans this 60 mm box from the desk up)
    cand = search_candidates(m, config=SearchConfig(desk_clearance=0.0))
    p = _voxel_at(m, np.array([0.05, 0.0, 0.03]))
    assert all(_reason(cand, p, k) == "too_wide" for k in range(cand.reason.shape[1]))
    q = _voxel_at(m, np.array([0.0, 0.025, 0.03]))  # across the 50 mm side it fits
    assert (cand.reason[q] == 0).any()


def test_palm_collides_with_the_upper_cylinder():
    m = build_voxel_model(make_object("cylinders", seed=0))
    cand = search_candidates(m, config=SearchConfig(desk_clearance=0.0))  # (P1 at 30 mm: the pad reaches the desk)
    c = m.surface_centres
    side = np.flatnonzero((np.abs(c[:, 1]) < 1e-9) & (np.abs(c[:, 0] - 0.03) < 1e-9) & (np.abs(c[:, 2] - 0.03) < 1e-9))
    assert len(side) == 1
    assert _reason(cand, side[0], 0) == "collision"


def test_hand_never_below_the_support_plane():
    m = build_voxel_model(make_object("bottle", seed=0, shape_error=PAPER_SHAPE_ERROR))
    hand = HandConfig()
    cand = search_candidates(m, hand)
    ps, ks = np.nonzero(cand.feasible)
    assert len(ps) > 100
    floor = cand.support_z + SearchConfig().desk_clearance
    for p, k in zip(ps, ks):
        assert _lowest_along_motion(hand, cand.hand2obj(p, k), cand.width[p, k], cand.clearance[p, k]) >= floor - 1e-9


def _lowest_along_motion(hand, T, width, clearance):
    """The hand's lowest point at the pre-grasp pose (opened by the clearance), the grasp pose still
    opened (the hand moves in open: the lower finger of a tilted closing axis is lowest there),
    and the grasp pose closed to ``width`` (:func:`voxgrasp.perception.scene.hand_lowest_point`, the judge's hand)."""
    assert 0.0 <= clearance <= hand.approach_clearance
    return hand_lowest_point(T, width, hand, clearance=clearance)


def test_the_open_fingers_stay_above_the_support_at_the_grasp_pose():
    # a bar of radius 20 mm lying on the desk, held across its curved side with tilted closing axes: the
    # lower finger, still opened by the clearance when the hand arrives, is lowest at the grasp pose
    # (checking only the pre-grasp pose and the closed grasp let 248 of 1781 such grasps reach into the desk);
    # there the jaw opens by less than the clearance, as much as the desk allows
    rng = np.random.default_rng(0)
    n, r = 60_000, 0.02
    th, x = rng.uniform(0, 2 * np.pi, n), rng.uniform(-0.05, 0.05, n)
    normals = np.stack([np.zeros(n), np.cos(th), np.sin(th)], axis=1)
    bar = build_voxel_model(OrientedPoints(np.stack([x, r * np.cos(th), r + r * np.sin(th)], axis=1), normals))
    hand = HandConfig()
    cfg = SearchConfig(pad_shifts=(0.0, 0.0125, 0.025), support_z=0.0)
    cand = search_candidates(bar, hand, cfg)
    ps, rs = np.nonzero(cand.feasible)
    assert len(ps) > 500
    clear = cand.clearance[ps, rs]
    lows = np.array([_lowest_along_motion(hand, cand.hand2obj(p, k), cand.width[p, k], c) for p, k, c in zip(ps, rs, clear)])
    assert lows.min() >= cfg.desk_clearance - 1e-9
    # the clearance is cut only where the desk is in the way: with less of it the hand would clear the desk
    # by more than the rounding, and grasps far from the desk keep all of it
    cut = clear < hand.approach_clearance - 1e-9
    assert 0 < cut.sum() < len(clear)
    assert np.all(lows[cut] <= cfg.desk_clearance + 1e-6)
    assert np.all(np.isnan(cand.clearance[~cand.feasible]))
    # a least clearance of half a voxel: those that cannot open so far are dropped, the rest keep it
    half = search_candidates(bar, hand, SearchConfig(pad_shifts=(0.0, 0.0125, 0.025), support_z=0.0, min_clearance=0.5))
    assert half.feasible.sum() < len(ps)
    assert np.nanmin(half.clearance) >= 0.5 * bar.voxel_size - 1e-9
    np.testing.assert_array_equal(half.feasible, cand.feasible & (cand.clearance >= 0.5 * bar.voxel_size - 1e-9))


def test_support_plane_can_be_raised():
    m = build_voxel_model(make_object("box", seed=0))
    low = search_candidates(m)
    high = search_candidates(m, config=SearchConfig(support_z=0.02))
    assert high.feasible.sum() < low.feasible.sum()
    assert high.counts_by_reason()["support"] > low.counts_by_reason()["support"]


def test_rotation_zero_points_down():
    e, u, w = closing_basis(np.array([[1.0, 0, 0], [0, 0, 1.0], [0.6, 0, 0.8]]))
    np.testing.assert_allclose(u[0], [0, 0, -1])
    np.testing.assert_allclose(np.einsum("ij,ij->i", u, e), 0, atol=1e-12)
    np.testing.assert_allclose(np.cross(e, u), w)


def _best_f1(model):
    from voxgrasp.core.planner import plan

    r = plan(model, top=1)
    return r


def test_moving_and_turning_the_object_moves_the_grasps():
    cloud = make_object("hollow_box", seed=0)
    a = _best_f1(build_voxel_model(cloud))
    # translate by whole voxels and turn 90 degrees about z: the lattice maps onto itself
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [7 * V, -3 * V, 0.0]
    moved = cloud.transformed(T)
    b = _best_f1(build_voxel_model(moved))
    fa, fb = np.sort(a.F[np.isfinite(a.F)]), np.sort(b.F[np.isfinite(b.F)])
    # the same candidates up to floating-point ties at the thresholds
    assert abs(len(fa) - len(fb)) <= 0.005 * len(fa)
    matched = np.isclose(fa[:200, None], fb[None, :300], rtol=1e-9, atol=0).any(axis=1)
    assert matched.mean() >= 0.97
    ga, gb = a.grasps[0], b.grasps[0]
    assert gb.F == pytest.approx(ga.F, rel=1e-9)
    # the best grasp of the moved object is the moved image of a best grasp of the original
    images = (T @ a.candidates.hand2obj(*np.nonzero(np.isclose(a.F, ga.F, rtol=1e-9))))[:, :3, 3]
    assert np.min(np.linalg.norm(images - gb.hand2obj[:3, 3], axis=1)) < 1e-9


def test_search_is_deterministic():
    m = build_voxel_model(make_object("sphere", seed=3, shape_error=PAPER_SHAPE_ERROR))
    a, b = search_candidates(m), search_candidates(m)
    np.testing.assert_array_equal(a.reason, b.reason)
    np.testing.assert_array_equal(np.nan_to_num(a.s1), np.nan_to_num(b.s1))


def test_bad_search_config():
    from voxgrasp.core.errors import VoxgraspError

    with pytest.raises(VoxgraspError, match="divide 360"):
        SearchConfig(rotation_step_deg=7)
    with pytest.raises(VoxgraspError):
        SearchConfig(normal_tolerance_deg=95)
    with pytest.raises(VoxgraspError, match="min_clearance"):
        SearchConfig(min_clearance=float("nan"))
    for bad in (90.0, -1.0, float("nan")):
        with pytest.raises(VoxgraspError, match="level_deg"):
            SearchConfig(level_deg=bad)


def test_pad_shifts_let_the_hand_hold_a_low_object_from_above():
    rng = np.random.default_rng(2)
    low = build_voxel_model(dense_box((0.03, 0.12, 0.025), 100_000, rng, centre=(0, 0, 0.0125)))
    hand = HandConfig()
    plain = search_candidates(low, hand)
    shifted = search_candidates(low, hand, SearchConfig(pad_shifts=(0.0, 0.0125, 0.025)))
    K = plain.reason.shape[1]
    np.testing.assert_array_equal(shifted.reason[:, :K], plain.reason)  # shift 0 is the paper's search, unchanged
    assert shifted.feasible[:, K:].sum() > 0
    # every shifted grasp keeps the whole hand above the desk along its motion
    ps, rs = np.nonzero(shifted.feasible)
    for p, r in zip(ps[:300], rs[:300]):
        T = shifted.hand2obj(p, r)
        assert _lowest_along_motion(hand, T, shifted.width[p, r], shifted.clearance[p, r]) >= shifted.support_z - 1e-9
        # P1 is still under pad 1
        P1 = low.surface_centres[p]
        local = np.linalg.inv(T) @ np.append(P1, 1.0)
        assert abs(local[0]) <= hand.pad_length / 2 + 1e-9 and abs(local[2]) <= hand.pad_width / 2 + 1e-9


def test_bad_pad_shifts():
    from voxgrasp.core.errors import VoxgraspError

    with pytest.raises(VoxgraspError, match="start with 0"):
        SearchConfig(pad_shifts=(0.01,))
    m = build_voxel_model(make_object("sphere", seed=0))
    # a shift past the pad's end is searched at the most that keeps P1 under the pad (27.5 mm: 60 mm pad, 5 mm voxels)
    assert set(np.round(search_candidates(m, config=SearchConfig(pad_shifts=(0.0, 0.05))).shift, 6)) == {0.0, 0.0275}


def test_mean_positions_measure_the_width_to_a_fraction_of_a_voxel():
    # a 43 mm side, placed off the lattice: the voxel centres quantise the width to whole voxels
    # (40 or 45 mm here), the voxels' mean points measure it to a fraction of a millimetre
    rng = np.random.default_rng(2)
    m = build_voxel_model(dense_box((0.07, 0.043, 0.06), 200_000, rng, centre=(0.0013, 0.0031, 0.03)))
    for positions, lo, hi in (("means", 0.0, 0.5e-3), ("centres", 1.5e-3, 2.6e-3)):
        cand = search_candidates(m, config=SearchConfig(positions=positions))
        across = cand.feasible & (np.abs(cand.axes[:, 0, 1]) > 0.99)[:, None]  # closing along y
        err = np.abs(cand.width[across] - 0.043)
        assert across.sum() > 100
        assert lo <= np.median(err) <= hi, (positions, np.median(err))
    with pytest.raises(VoxgraspError, match="positions"):
        SearchConfig(positions="corners")


def test_the_jaw_never_opens_past_its_maximum_on_the_way_in():
    # a 78 mm side under the 80 mm opening: the clearance across it is what is left, 1 mm a finger
    # (the hand's 5 mm clearance elsewhere); no candidate opens past the maximum
    rng = np.random.default_rng(5)
    hand = HandConfig()
    m = build_voxel_model(dense_box((0.078, 0.05, 0.06), 200_000, rng, centre=(0.0, 0.0, 0.03)))
    cand = search_candidates(m, hand, SearchConfig(positions="means"))
    ok = cand.feasible
    assert np.all(cand.width[ok] + 2 * cand.clearance[ok] <= hand.max_opening + 1e-9)
    across = ok & (np.abs(cand.axes[:, 0, 0]) > 0.99)[:, None]  # closing along x, across the 78 mm
    assert across.sum() > 50
    np.testing.assert_allclose(cand.clearance[across], (hand.max_opening - cand.width[across]) / 2, atol=1e-9)
    assert np.all(cand.clearance[across] < 1.5e-3)
    other = ok & (np.abs(cand.axes[:, 0, 1]) > 0.99)[:, None]
    assert np.median(cand.clearance[other]) == pytest.approx(hand.approach_clearance)


def test_level_normals_drops_the_vertical_component_of_near_horizontal_normals_only():
    from voxgrasp.core.search import level_normals

    t = np.deg2rad
    n = np.array([[0.9 * np.cos(t(10)), 0, 0.9 * np.sin(t(10))],  # 10° up, length 0.9
                  [np.cos(t(20)), 0, -np.sin(t(20))],  # 20° down
                  [0, 0, 1.0], [0, 0, 0]])
    out = level_normals(n, 15.0)
    np.testing.assert_allclose(out[0], [0.9, 0, 0])  # levelled, length kept
    np.testing.assert_array_equal(out[1:], n[1:])  # beyond the angle, vertical, or empty: unchanged
    np.testing.assert_array_equal(level_normals(n, 0.0), n)
    np.testing.assert_allclose(level_normals(n, 25.0)[1], [1, 0, 0])


def test_levelled_side_walls_are_closed_on_horizontally_whatever_their_tilt():
    import dataclasses

    rng = np.random.default_rng(2)
    low = build_voxel_model(dense_box((0.03, 0.12, 0.025), 100_000, rng, centre=(0, 0, 0.0125)))
    n = low.surface_normals.copy()
    side = np.abs(n[:, 2]) < 1e-9
    assert side.sum() > 20
    # tilt the pure side walls' normals 8° upwards, as a voxel on an edge or the shape error would
    h = np.hypot(n[side, 0], n[side, 1])
    length = np.linalg.norm(n[side], axis=1)
    n[side, :2] *= (length * np.cos(np.deg2rad(8)) / h)[:, None]
    n[side, 2] = length * np.sin(np.deg2rad(8))
    tilted = dataclasses.replace(low, surface_normals=n)
    hand = HandConfig()
    base = dict(pad_shifts=(0.0, 0.0125, 0.025), support_z=0.0)
    lev = SearchConfig(level_deg=15.0, **base)
    a, b = search_candidates(tilted, hand, lev), search_candidates(low, hand, lev)
    np.testing.assert_array_equal(a.reason, b.reason)  # levelling undoes the tilt
    np.testing.assert_allclose(a.width, b.width, equal_nan=True)
    ps, ks = np.nonzero(a.feasible)
    on_side = side[ps]
    assert on_side.any()
    for p, k in zip(ps[on_side], ks[on_side]):
        assert abs(a.hand2obj(p, k)[2, 1]) < 1e-9  # a horizontal closing axis
    # tilted and not levelled, the jaw closes 8° off the horizontal: its lower finger meets the desk more often
    plain = search_candidates(tilted, hand, SearchConfig(**base))
    assert plain.feasible[side].sum() < a.feasible[side].sum()


def test_a_pad_shift_past_the_voxel_limit_is_searched_at_the_limit():
    # 27.5 mm is the most for 5 mm voxels; with 10 mm voxels the search takes 25 mm, the same as asking for it
    m = build_voxel_model(make_object("box", seed=0), VoxelConfig(voxel_size=0.01))
    capped = search_candidates(m, config=SearchConfig(pad_shifts=(0.0, 0.0275)))
    exact = search_candidates(m, config=SearchConfig(pad_shifts=(0.0, 0.025)))
    np.testing.assert_array_equal(capped.shift, exact.shift)
    np.testing.assert_array_equal(capped.reason, exact.reason)
    assert set(np.round(capped.shift, 6)) == {0.0, 0.025}
    # two shifts capped to one are searched once
    assert len(search_candidates(m, config=SearchConfig(pad_shifts=(0.0, 0.026, 0.0275))).xi) == len(exact.xi)
