"""The search kernel against the plain reference search (voxgrasp.core.search.reference), candidate by candidate."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.hand import HAND_PRESETS, HandConfig
from voxgrasp.core.oriented_points import OrientedPoints
from voxgrasp.core.search import REASON_KEYS, SearchConfig, search_candidates
from voxgrasp.core.search.reference import MAX_SURFACE_VOXELS, reference_search
from voxgrasp.core.search.surface_gap import surface_gaps
from voxgrasp.core.voxel_model import VoxelConfig, build_voxel_model
from voxgrasp.perception.objects import box, make_object, sphere
from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR, apply_shape_error

V10 = VoxelConfig(voxel_size=0.010)
PADS_ONLY = HandConfig(palm_depth=0.0, approach_distance=0.0)
SEEN: set[int] = set()  # reasons met over the cases, for the coverage test at the end


def _standing(cloud: OrientedPoints, rot: Rotation | None = None) -> OrientedPoints:
    """The cloud turned by ``rot`` about its centre, then set down on z = 0."""
    pts, nrm = cloud.points - cloud.points.mean(axis=0), np.array(cloud.normals)
    if rot is not None:
        pts, nrm = rot.apply(pts), rot.apply(nrm)
    return OrientedPoints(pts - [0.0, 0.0, pts[:, 2].min()], nrm)


def assert_same(model, hand=HandConfig(), config=SearchConfig()):
    """Every candidate's reason, and every feasible one's width, areas, centres, clearance and origin, agree."""
    k = search_candidates(model, hand, config)
    r = reference_search(model, hand, config)
    assert k.reason.shape == r.reason.shape
    bad = np.argwhere(k.reason != r.reason)
    if len(bad):
        p, c = bad[0]
        pytest.fail(f"{len(bad)} of {k.reason.size} reasons differ, e.g. voxel {p} rotation {c}: kernel "
                    f"{REASON_KEYS[int(k.reason[p, c])]}, reference {REASON_KEYS[int(r.reason[p, c])]}")
    np.testing.assert_array_equal(k.xi, r.xi)
    np.testing.assert_array_equal(k.shift, r.shift)
    assert k.support_z == r.support_z
    np.testing.assert_allclose(k.axes, r.axes, atol=1e-12)
    ok = k.reason == 0
    assert np.isnan(k.width[~ok]).all() and np.isnan(r.width[~ok]).all()
    np.testing.assert_allclose(k.width[ok], r.width[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(k.clearance[ok], r.clearance[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(k.desk_gap[ok], r.desk_gap[ok], rtol=0, atol=1e-9)
    # the search decides the surface clearance from the voxels near the hand only and leaves the gap itself to
    # surface_gaps, which must give the reference's for every feasible candidate
    assert np.isnan(k.surface_gap).all()
    ps, ks = np.nonzero(ok)
    np.testing.assert_allclose(surface_gaps(model, hand, config, k, ps, ks), r.surface_gap[ps, ks], rtol=0, atol=1e-9)
    assert np.isnan(k.desk_gap[~ok]).all() and np.isnan(k.surface_gap[~ok]).all()
    np.testing.assert_allclose(k.s1[ok], r.s1[ok], rtol=0, atol=1e-12)
    np.testing.assert_allclose(k.s2[ok], r.s2[ok], rtol=0, atol=1e-12)
    for f in ("c1", "c2", "origin"):
        np.testing.assert_allclose(getattr(k, f)[ok], getattr(r, f)[ok], rtol=0, atol=1e-9, err_msg=f)
    SEEN.update(int(x) for x in np.unique(k.reason))
    return k


@pytest.fixture(scope="module")
def small_box():
    return build_voxel_model(_standing(box(20_000, size=(0.04, 0.06, 0.05), rng=np.random.default_rng(0))), V10)


@pytest.fixture(scope="module")
def noisy_sphere():
    return build_voxel_model(make_object("sphere", seed=0, shape_error=PAPER_SHAPE_ERROR), V10)


@pytest.fixture(scope="module")
def tilted_box():
    rot = Rotation.from_euler("xyz", [17.0, 31.0, 8.0], degrees=True)
    cloud = _standing(box(20_000, size=(0.03, 0.05, 0.06), rng=np.random.default_rng(1)), rot)
    return build_voxel_model(apply_shape_error(cloud, PAPER_SHAPE_ERROR, rng=np.random.default_rng(2)), V10)


def test_box_default_hand(small_box):
    k = assert_same(small_box)
    assert (k.reason == 0).any()


def test_box_pads_only_large_minimum_area(small_box):
    k = assert_same(small_box, PADS_ONLY, SearchConfig(rotation_step_deg=30.0, min_contact_area=1.0e-3))
    assert (k.reason == 4).any()


def test_paper_box_with_shape_error_katana_hand():
    model = build_voxel_model(make_object("box", seed=0, shape_error=PAPER_SHAPE_ERROR), V10)
    assert_same(model, HAND_PRESETS["katana"], SearchConfig(rotation_step_deg=20.0))


def test_sphere_pad_shifts_levelled_means(noisy_sphere):
    cfg = SearchConfig(rotation_step_deg=20.0, pad_shifts=(0.0, 0.015), level_deg=10.0, positions="means")
    assert_same(noisy_sphere, HandConfig(), cfg)


def test_sphere_exact_normals_no_palm_min_clearance(noisy_sphere):
    cfg = SearchConfig(rotation_step_deg=30.0, axis_bin_deg=0.0, min_clearance=0.5, desk_clearance=0.002)
    assert_same(noisy_sphere, PADS_ONLY, cfg)


def test_tilted_box_with_shape_error(tilted_box):
    assert_same(tilted_box, HandConfig(), SearchConfig(rotation_step_deg=15.0, pad_shifts=(0.0, 0.02)))


def test_tilted_box_strict_contacts_raised_desk(tilted_box):
    # a strict normal tolerance and a larger minimum area reject on normals and small contact;
    # a desk above the lowest voxel rejects on support
    cfg = SearchConfig(rotation_step_deg=30.0, normal_tolerance_deg=12.0, min_contact_area=6e-4, support_z=0.012,
                       min_normal_consistency=0.9)
    assert_same(tilted_box, HandConfig(), cfg)


def test_clean_sphere_small_hand():
    model = build_voxel_model(_standing(sphere(20_000, diameter=0.07, rng=np.random.default_rng(3))), V10)
    hand = HandConfig(pad_length=0.04, pad_width=0.02, max_opening=0.06, palm_width=0.05)
    assert_same(model, hand, SearchConfig(rotation_step_deg=30.0, contact_depth=1.2))


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(size=st.tuples(*[st.floats(0.02, 0.07)] * 3), angles=st.tuples(*[st.floats(-180.0, 180.0)] * 3),
       seed=st.integers(0, 2**16))
def test_random_boxes(size, angles, seed):
    rot = Rotation.from_euler("xyz", angles, degrees=True)
    model = build_voxel_model(_standing(box(8_000, size=size, rng=np.random.default_rng(seed)), rot), V10)
    if model.n_surface > MAX_SURFACE_VOXELS:
        return
    assert_same(model, HandConfig(), SearchConfig(rotation_step_deg=45.0))


# cases where the clearances decide: a desk clearance rejects on support what the plain search keeps, a
# surface clearance rejects on surface_clearance (reason 9)
def test_box_clearances_decide(small_box):
    plain = assert_same(small_box, HandConfig(), SearchConfig(rotation_step_deg=30.0))
    cfg = SearchConfig(rotation_step_deg=30.0, desk_clearance=0.004, surface_clearance=0.002)
    k = assert_same(small_box, HandConfig(), cfg)
    assert ((plain.reason == 0) & (k.reason == 6)).any()
    assert ((plain.reason == 0) & (k.reason == 9)).any()
    assert (k.reason == 0).any()


def test_tilted_box_clearances_noise_margin_pad_shifts(tilted_box):
    cfg = SearchConfig(rotation_step_deg=30.0, pad_shifts=(0.0, 0.02), desk_clearance=0.002, surface_clearance=0.001,
                       noise_margin=0.001)
    k = assert_same(tilted_box, HandConfig(), cfg)
    assert (k.reason == 9).any()


def test_sphere_clearances_means_small_approach_clearance_low_desk(noisy_sphere):
    # the fingers open by less than the surface clearance's reach: their backs decide as well as the palm
    hand = HandConfig(approach_clearance=0.002)
    # (a desk far below: on the desk the 60 mm pads centred on P1 reach below it everywhere on this sphere)
    cfg = SearchConfig(rotation_step_deg=30.0, positions="means", surface_clearance=0.003, support_z=-0.1)
    k = assert_same(noisy_sphere, hand, cfg)
    assert (k.reason == 9).any()


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(size=st.tuples(*[st.floats(0.02, 0.07)] * 3), angles=st.tuples(*[st.floats(-180.0, 180.0)] * 3),
       seed=st.integers(0, 2**16), desk=st.floats(0.0, 0.006), surface=st.one_of(st.none(), st.floats(0.0, 0.006)),
       noise=st.floats(0.0, 0.003))
def test_random_boxes_clearances(size, angles, seed, desk, surface, noise):
    rot = Rotation.from_euler("xyz", angles, degrees=True)
    model = build_voxel_model(_standing(box(8_000, size=size, rng=np.random.default_rng(seed)), rot), V10)
    if model.n_surface > MAX_SURFACE_VOXELS:
        return
    cfg = SearchConfig(rotation_step_deg=45.0, desk_clearance=desk, surface_clearance=surface, noise_margin=noise)
    assert_same(model, HandConfig(), cfg)


def test_the_cases_meet_every_reason_of_the_search():
    # (runs last in this file: the cases above exercised every test of the search)
    assert {0, 1, 2, 3, 4, 5, 6, 7, 9} <= SEEN, sorted(SEEN)


def test_refuses_large_models():
    model = build_voxel_model(make_object("box", seed=0))  # 5 mm voxels: about 1,500 surface voxels
    assert model.n_surface > MAX_SURFACE_VOXELS
    with pytest.raises(VoxgraspError, match="small objects"):
        reference_search(model)


@pytest.mark.parametrize("size", [(0.0625, 0.03125, 0.0625), (0.07, 0.02, 0.04)])
@pytest.mark.parametrize("angles", [(0, 0, 30), (0, 0, 60), (90, 0, 30), (0, 45, 0), (0, 0, -30)])
@pytest.mark.parametrize("surface", [None, 0.002])
def test_boxes_at_angles_that_put_voxels_half_way_between_cells(size, angles, surface):
    # sin 30° = 1/2: lattice positions fall exactly half-way between two cells of the closing frame, where the kernel's
    # and the reference's rounding once chose different cells (Hypothesis found it); both now round halves up alike
    rot = Rotation.from_euler("xyz", angles, degrees=True)
    model = build_voxel_model(_standing(box(8_000, size=size, rng=np.random.default_rng(0)), rot), V10)
    assert_same(model, HandConfig(), SearchConfig(rotation_step_deg=45.0, desk_clearance=0.003, surface_clearance=surface))
