"""Filling a voxel model's solid: the morphology of a boolean grid, compiled (numba).

The three operations :func:`voxgrasp.core.voxel_model.build_voxel_model` needs, each equal to its
``scipy.ndimage`` counterpart (tests/test_voxel_fill.py checks them against it on random grids), written here
so that planning does not import ``scipy.ndimage`` (about a tenth of a second of a plan process's start-up):

* :func:`close_cube` — ``binary_closing(grid, structure=ones((3, 3, 3)), iterations=n)``;
* :func:`outside_of` — ``label(~wall, face connectivity)``'s component holding the corner ``[0, 0, 0]``;
* :func:`grow_within` — ``binary_dilation(seed, face connectivity, iterations=n, mask=mask)``.

Cells beyond the grid count as empty (``border_value=0``), as in ``scipy.ndimage``.
"""

from __future__ import annotations

import numpy as np

from voxgrasp.core.jit import njit

__all__ = ["close_cube", "outside_of", "grow_within"]


@njit(cache=True, inline="always")
def _at(grid, axis, i, j, k, t):
    """``grid`` at index ``t`` along ``axis``, the other two indices those of (i, j, k)."""
    if axis == 0:
        return grid[t, j, k]
    if axis == 1:
        return grid[i, t, k]
    return grid[i, j, t]


@njit(cache=True)
def _run_filter(grid, axis, radius, take_max):
    """Max (dilation) or min (erosion) over ``radius`` cells each way along ``axis``; beyond the grid is False."""
    nx, ny, nz = grid.shape
    out = np.empty_like(grid)
    n_axis = grid.shape[axis]
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                c = i if axis == 0 else (j if axis == 1 else k)
                lo = c - radius
                hi = c + radius
                # dilation: any cell within the run (beyond the grid: False); erosion: every cell, the run inside the grid
                val = not take_max and lo >= 0 and hi <= n_axis - 1
                for t in range(max(lo, 0), min(hi, n_axis - 1) + 1):
                    if _at(grid, axis, i, j, k, t) == take_max:
                        val = take_max
                        break
                out[i, j, k] = val
    return out


def close_cube(grid: np.ndarray, iterations: int) -> np.ndarray:
    """Closing by the 3 × 3 × 3 cube, ``iterations`` times (a (2n + 1)-cube: separable), shape of ``grid``."""
    g = np.ascontiguousarray(grid, dtype=np.bool_)
    n = int(iterations)
    if n <= 0:
        return g.copy()
    for axis in range(3):
        g = _run_filter(g, axis, n, True)
    for axis in range(3):
        g = _run_filter(g, axis, n, False)
    return g


@njit(cache=True)
def _flood(wall):
    nx, ny, nz = wall.shape
    out = np.zeros(wall.shape, np.bool_)
    if wall[0, 0, 0]:
        return out
    stack = np.empty(nx * ny * nz, np.int64)
    top = 0
    stack[top] = 0
    top += 1
    out[0, 0, 0] = True
    while top > 0:
        top -= 1
        q = stack[top]
        i = q // (ny * nz)
        j = (q // nz) % ny
        k = q % nz
        for d in range(6):
            a, b, c = i, j, k
            if d == 0:
                a -= 1
            elif d == 1:
                a += 1
            elif d == 2:
                b -= 1
            elif d == 3:
                b += 1
            elif d == 4:
                c -= 1
            else:
                c += 1
            if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz and not wall[a, b, c] and not out[a, b, c]:
                out[a, b, c] = True
                stack[top] = (a * ny + b) * nz + c
                top += 1
    return out


def outside_of(wall: np.ndarray) -> np.ndarray:
    """The cells face-connected to the corner ``[0, 0, 0]`` through cells that are not ``wall`` (none if it is wall)."""
    return _flood(np.ascontiguousarray(wall, dtype=np.bool_))


@njit(cache=True)
def _grow(seed, mask, iterations):
    nx, ny, nz = seed.shape
    cur = seed.copy()
    nxt = seed.copy()
    for _ in range(iterations):
        changed = False
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    if cur[i, j, k] or not mask[i, j, k]:
                        continue
                    if ((i > 0 and cur[i - 1, j, k]) or (i < nx - 1 and cur[i + 1, j, k]) or (j > 0 and cur[i, j - 1, k])
                            or (j < ny - 1 and cur[i, j + 1, k]) or (k > 0 and cur[i, j, k - 1]) or (k < nz - 1 and cur[i, j, k + 1])):
                        nxt[i, j, k] = True
                        changed = True
        if not changed:
            break
        cur[:] = nxt
    return cur


def grow_within(seed: np.ndarray, mask: np.ndarray, iterations: int) -> np.ndarray:
    """``seed`` dilated by face steps ``iterations`` times, each step adding only cells of ``mask``."""
    return _grow(np.ascontiguousarray(seed, dtype=np.bool_), np.ascontiguousarray(mask, dtype=np.bool_), int(iterations))
