"""The compiled grid morphology equals scipy.ndimage's (its oracle) on random grids."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from voxgrasp.core.voxel_fill import close_cube, grow_within, outside_of

FACE = ndimage.generate_binary_structure(3, 1)
CUBE = ndimage.generate_binary_structure(3, 3)

grids = st.tuples(st.integers(1, 9), st.integers(1, 9), st.integers(1, 9), st.floats(0.05, 0.7), st.integers(0, 2**31 - 1))


def _grid(spec):
    nx, ny, nz, density, seed = spec
    return np.random.default_rng(seed).random((nx, ny, nz)) < density


@settings(max_examples=150, deadline=None)
@given(spec=grids, n=st.integers(0, 3))
def test_closing_equals_ndimage(spec, n):
    g = _grid(spec)
    want = ndimage.binary_closing(g, structure=CUBE, iterations=n) if n else g
    np.testing.assert_array_equal(close_cube(g, n), want)


@settings(max_examples=150, deadline=None)
@given(spec=grids)
def test_outside_equals_the_corner_component_of_ndimage_label(spec):
    wall = _grid(spec)
    labels, _ = ndimage.label(~wall, structure=FACE)
    want = (labels == labels[0, 0, 0]) & ~wall[0, 0, 0]
    np.testing.assert_array_equal(outside_of(wall), want)


@settings(max_examples=150, deadline=None)
@given(spec=grids, mspec=grids, n=st.integers(1, 4))
def test_masked_growth_equals_ndimage(spec, mspec, n):
    seed = _grid(spec)
    mask = np.random.default_rng(mspec[4]).random(seed.shape) < mspec[3]
    want = ndimage.binary_dilation(seed, structure=FACE, iterations=n, mask=mask)
    np.testing.assert_array_equal(grow_within(seed, mask, n), want)


def test_a_sealed_shell_keeps_its_inside_and_a_hole_lets_the_flood_in():
    wall = np.zeros((7, 7, 7), bool)
    wall[1:6, 1:6, 1:6] = True
    wall[2:5, 2:5, 2:5] = False  # a hollow box, one voxel thick
    assert not outside_of(wall)[3, 3, 3]
    wall[1, 3, 3] = False  # a hole in one face
    assert outside_of(wall)[3, 3, 3]
