"""Normal estimation: exact k-NN covariances, the closed-form eigen-solve, orientation.

Oracles: a KD-tree + ``numpy.linalg.eigh`` reimplementation of the estimator
(the implementation voxgrasp used before the grid search), brute-force nearest
viewpoints, and analytic normals of planes and spheres.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.spatial import cKDTree

from voxgrasp.core.eigen3 import smallest_eigenvectors
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.neighbours import grid_cell_size, knn_covariances
from voxgrasp.core.normals import estimate_normals, orient_normals

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def reference_covariances(points, k):
    """The KD-tree estimator's covariances: (N, 3, 3), summed over the k nearest neighbours."""
    _, idx = cKDTree(points).query(points, k=k)
    nb = points[idx.reshape(len(points), k)]
    nb = nb - nb.mean(axis=1, keepdims=True)
    return np.einsum("nki,nkj->nij", nb, nb)


def reference_normals(points, k=16):
    """The KD-tree + eigh estimator (voxgrasp's former ``estimate_normals``)."""
    _, vecs = np.linalg.eigh(reference_covariances(points, min(max(k, 3), len(points))))
    return vecs[:, :, 0]


def as_matrices(cov6):
    xx, yy, zz, xy, xz, yz = np.asarray(cov6).T
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@st.composite
def clouds(draw):
    """Clouds that stress a grid: uniform, flat, thin, clustered with far outliers, duplicated points."""
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(3, 400))
    kind = draw(st.sampled_from(["cube", "plane", "line", "clusters", "duplicates"]))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from([1e-3, 0.1, 1.0]))
    if kind == "cube":
        p = rng.random((n, 3))
    elif kind == "plane":
        p = np.column_stack([rng.random(n), rng.random(n), np.zeros(n)]) @ random_rotation(rng).T
    elif kind == "line":
        p = np.outer(rng.random(n), rng.normal(size=3)) + 1e-6 * rng.normal(size=(n, 3))
    elif kind == "clusters":
        centres = rng.normal(size=(3, 3)) * 10.0
        p = centres[rng.integers(0, 3, n)] + 0.01 * rng.normal(size=(n, 3))
    else:
        p = np.repeat(rng.random((max(1, n // 4), 3)), 4, axis=0)[:n]
        p = p if len(p) >= 3 else rng.random((3, 3))
    return p * scale + rng.normal(size=3)


@SETTINGS
@given(clouds(), st.integers(1, 24), st.floats(0.05, 20.0))
def test_grid_covariances_equal_the_kd_tree_ones_for_any_cell_size(p, k, cell_factor):
    """Exact k-NN: the grid search finds the KD-tree's neighbourhoods whatever its cell size."""
    k = min(k, len(p))
    h = grid_cell_size(p, k) * cell_factor
    got = as_matrices(knn_covariances(p, k, workers=1, cell_size=h))
    ref = reference_covariances(p, k)
    # with distance ties the two searches may pick different (equally near) neighbours
    d, _ = cKDTree(p).query(p, k=min(k + 1, len(p)))
    tie = np.zeros(len(p), bool) if k == len(p) else np.isclose(d[:, k - 1], d[:, k], rtol=1e-9, atol=0)
    scale = max(np.abs(ref).max(), 1e-300)
    np.testing.assert_allclose(got[~tie], ref[~tie], rtol=0, atol=1e-9 * scale)


def test_threads_give_the_same_covariances(rng):
    """Same neighbourhoods; only the summation order may differ (where a chunk of cells starts)."""
    p = rng.random((30_000, 3))
    np.testing.assert_allclose(knn_covariances(p, 16, workers=1), knn_covariances(p, 16, workers=2), rtol=1e-12, atol=1e-18)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.floats(1e-6, 1.0), st.floats(1e-6, 1.0))
def test_closed_form_eigenvector_of_a_known_spectrum(seed, gap1, gap2):
    """R diag(l0 < l1 < l2) Rᵀ: the solver returns ±R[:, 0] to the accuracy the eigen-gap allows."""
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    l0 = rng.random() * 1e-3
    lam = np.array([l0, l0 + gap1, l0 + gap1 + gap2])
    A = (R * lam) @ R.T
    cov6 = np.array([[A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[0, 2], A[1, 2]]]) * rng.choice([1e-8, 1.0, 1e6])
    v = smallest_eigenvectors(cov6)[0]
    assert abs(np.linalg.norm(v) - 1) < 1e-12
    angle = np.arccos(min(1.0, abs(v @ R[:, 0])))
    assert angle <= 1e-12 / gap1 + 1e-7


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_closed_form_matches_eigh_on_random_covariances(seed):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(200, 3, 3)) * rng.random((200, 1, 3))
    A = X @ X.transpose(0, 2, 1)
    w, vecs = np.linalg.eigh(A)
    cov6 = np.column_stack([A[:, 0, 0], A[:, 1, 1], A[:, 2, 2], A[:, 0, 1], A[:, 0, 2], A[:, 1, 2]])
    v = smallest_eigenvectors(cov6)
    np.testing.assert_array_equal(smallest_eigenvectors(np.tile(cov6, (300, 1)), workers=2), np.tile(v, (300, 1)))
    ok = (w[:, 1] - w[:, 0]) > 1e-6 * w[:, 2]
    cos = np.abs(np.einsum("ij,ij->i", v, vecs[:, :, 0]))
    assert (cos[ok] > 1 - 1e-9).all()


def test_closed_form_degenerate_matrices_give_unit_vectors():
    cov6 = np.array([
        [0, 0, 0, 0, 0, 0],  # zero: any direction
        [1, 1, 1, 0, 0, 0],  # isotropic: any direction
        [1, 0, 0, 0, 0, 0],  # points on the x axis: any direction orthogonal to x
        [0, 2, 2, 0, 0, 2],  # rank one along (0, 1, 1)
    ], float)
    v = smallest_eigenvectors(cov6)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0)
    assert abs(v[2, 0]) < 1e-12
    assert abs(v[3] @ np.array([0, 1, 1]) / np.sqrt(2)) < 1e-12


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(20, 2000), st.integers(3, 30))
def test_normals_of_a_plane_are_its_normal(seed, n, k):
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    p = np.column_stack([rng.random(n), rng.random(n), np.zeros(n)]) @ R.T + rng.normal(size=3)
    got = estimate_normals(p, k=k, workers=1)
    np.testing.assert_allclose(np.abs(got @ R[:, 2]), 1.0, atol=1e-9)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 1.0))
def test_normals_of_a_sphere_are_radial(seed, radius):
    """On a densely sampled sphere a neighbourhood is a small cap, whose PCA normal is radial to O(cap angle²)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(20_000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    centre = rng.normal(size=3)
    n = estimate_normals(centre + radius * d, k=16, workers=1)
    cos = np.abs(np.einsum("ij,ij->i", n, d))
    # 16 of 20,000 points: a cap of half-angle ≈ 2·sqrt(16/20000) ≈ 0.057 rad; the PCA tilt is far below it
    assert np.median(cos) > 1 - 1e-4 and cos.min() > 0.99


@SETTINGS
@given(clouds(), st.integers(3, 24))
def test_same_normals_as_the_kd_tree_estimator(p, k):
    """The former estimator (KD-tree + eigh) as the oracle, wherever the normal is well defined."""
    if len(p) < 3:
        return
    got = estimate_normals(p, k=k, workers=1)
    ref = reference_normals(p, k)
    w = np.linalg.eigvalsh(reference_covariances(p, min(k, len(p))))
    defined = (w[:, 1] - w[:, 0]) > 1e-6 * np.maximum(w[:, 2], 1e-300)
    d, _ = cKDTree(p).query(p, k=min(k + 1, len(p)))
    if k < len(p):
        defined &= ~np.isclose(d[:, k - 1], d[:, k], rtol=1e-9, atol=0)
    cos = np.abs(np.einsum("ij,ij->i", got, ref))
    assert np.isfinite(got).all()
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0)
    assert (cos[defined] > 1 - 1e-6).all()


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(1, 50))
def test_orientation_towards_the_nearest_viewpoint(seed, n_views):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(500, 3))
    nrm = rng.normal(size=(500, 3))
    vp = rng.normal(size=(n_views, 3)) * 5
    out = orient_normals(p, nrm, viewpoints=vp)
    nearest = vp[np.argmin(((p[:, None, :] - vp[None]) ** 2).sum(-1), axis=1)]
    assert (np.einsum("ij,ij->i", out, nearest - p) >= 0).all()
    np.testing.assert_array_equal(np.abs(out), np.abs(nrm))


def test_bad_workers_and_viewpoints_are_reported():
    p = np.random.default_rng(0).random((50, 3))
    with pytest.raises(VoxgraspError, match="workers"):
        estimate_normals(p, workers=0)
    with pytest.raises(VoxgraspError, match="NaN"):
        estimate_normals(np.vstack([p, [[np.nan, 0, 0]]]))
    with pytest.raises(VoxgraspError, match="viewpoints"):
        orient_normals(p, p, viewpoints=np.zeros((0, 3)))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 2**62), max_size=300), st.sampled_from([1, 2**16, 2**40, 2**62]))
def test_the_radix_argsort_is_numpys_stable_argsort(values, cap):
    from voxgrasp.core.neighbours import _stable_argsort

    key = np.array([v % cap for v in values], dtype=np.int64)
    np.testing.assert_array_equal(_stable_argsort(key), np.argsort(key, kind="stable"))


def test_row_gather_and_scatter_are_numpys():
    from voxgrasp.core.neighbours import _bounds, _put_rows, _take_rows

    rng = np.random.default_rng(3)
    a = rng.normal(size=(500, 6))
    order = rng.permutation(500)
    np.testing.assert_array_equal(_take_rows(a, order), a[order])
    out = np.empty_like(a)
    out[order] = a
    np.testing.assert_array_equal(_put_rows(a, order), out)
    p = rng.normal(size=(400, 3))
    lo, hi = _bounds(p)
    np.testing.assert_array_equal(lo, p.min(axis=0))
    np.testing.assert_array_equal(hi, p.max(axis=0))
