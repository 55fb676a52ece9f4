"""The mobile base's footprint on an occupancy map: exact clearance tests, and a map's scale checked against it.

An occupied map cell is the closed square it covers (``resolution`` on a side),
not a point at its centre.  The footprint is a disc (``radius``) or a
rectangle (``length`` along the base's x axis, ``width`` along its y axis),
centred on the base pose (x, y, yaw).  :func:`footprint_clear` tests the
footprint at exact poses against those squares: the distance from the disc
centre to every square must be at least the radius, and a rectangle must
be separated from every square along one of the four axes (both x, y of the
map and the rectangle's own two; the separating-axis theorem).  Cells outside
the map count as occupied.

:func:`blocked_cells` marks the cells of a (refined) grid whose *whole* area
keeps a disc clear: a cell is blocked when some point in it lies nearer than
the radius to an occupied square, computed as the dilation of the occupied
cells by the cells whose square-to-square distance is below the radius.  A
base centre anywhere in an unblocked cell is clear; this is what paths are
planned on (a rectangle travels as its circumscribed disc, so that it may
turn on the spot anywhere along its path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["Footprint", "footprint_clear", "blocked_cells", "refine_map", "check_map_scale"]


@dataclass(frozen=True)
class Footprint:
    """The base's outline seen from above.

    Attributes
    ----------
    shape : {"disc", "rectangle"}
    radius : float
        Disc radius, m.
    length, width : float
        Rectangle size along the base's x (forward) and y (left) axes, m.
    """

    shape: str = "disc"
    radius: float = 0.25
    length: float = 0.5
    width: float = 0.4

    def __post_init__(self) -> None:
        if self.shape not in ("disc", "rectangle"):
            raise VoxgraspError(f"base footprint must be 'disc' or 'rectangle', got {self.shape!r}")
        size = (self.radius,) if self.shape == "disc" else (self.length, self.width)
        if not all(math.isfinite(s) and s >= 0 for s in size):
            raise VoxgraspError("base footprint sizes must be non-negative lengths in metres")

    @property
    def circumradius(self) -> float:
        """Radius of the smallest disc about the base centre that holds the footprint, m."""
        return self.radius if self.shape == "disc" else 0.5 * math.hypot(self.length, self.width)

    @property
    def inradius(self) -> float:
        """Radius of the largest disc about the base centre inside the footprint, m."""
        return self.radius if self.shape == "disc" else 0.5 * min(self.length, self.width)


#: A footprint this close to an occupied square touches it, m (ties in floating point count as contacts).
TOUCH = 1e-9


def footprint_clear(grid, poses: np.ndarray, footprint: Footprint) -> np.ndarray:
    """Whether the footprint at each base pose keeps off every occupied square of ``grid``.

    Parameters
    ----------
    grid : OccupancyMap
    poses : ndarray (N, 3)
        x, y (m), yaw (rad).
    footprint : Footprint

    Returns
    -------
    ndarray of bool (N,)
        True where no occupied cell (nor the outside of the map) overlaps the footprint;
        touching (distance exactly 0) counts as clear.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    res = grid.resolution
    R = footprint.circumradius
    x0, x1, y0, y1 = grid.extent()
    h, w = grid.shape
    out = np.zeros(len(poses), dtype=bool)
    half = 0.5 * res
    for n, (px, py, yaw) in enumerate(poses):
        if px - R < x0 - 1e-12 or px + R > x1 + 1e-12 or py - R < y0 - 1e-12 or py + R > y1 + 1e-12:
            if footprint.shape == "disc" or not _rect_inside(px, py, yaw, footprint, (x0, x1, y0, y1)):
                continue
        c0 = max(0, int(math.floor((px - R - x0) / res)) - 1)
        c1 = min(w, int(math.floor((px + R - x0) / res)) + 2)
        r0 = max(0, int(math.floor((py - R - y0) / res)) - 1)
        r1 = min(h, int(math.floor((py + R - y0) / res)) + 2)
        rr, cc = np.nonzero(grid.occupied[r0:r1, c0:c1])
        if not len(rr):
            out[n] = True
            continue
        cx = x0 + (cc + c0 + 0.5) * res - px
        cy = y0 + (rr + r0 + 0.5) * res - py
        if footprint.shape == "disc":
            dx = np.maximum(np.abs(cx) - half, 0.0)
            dy = np.maximum(np.abs(cy) - half, 0.0)
            # touching counts as a contact (within TOUCH: a tie in floating point must not pass as clear)
            out[n] = bool(np.all(np.hypot(dx, dy) > footprint.radius + TOUCH))
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            hl, hw = 0.5 * footprint.length, 0.5 * footprint.width
            # separating axes: map x, map y (rectangle's extent there), rectangle u, v (square's extent there)
            sep = np.abs(cx) > hl * abs(c) + hw * abs(s) + half + TOUCH
            sep |= np.abs(cy) > hl * abs(s) + hw * abs(c) + half + TOUCH
            sq = half * (abs(c) + abs(s))
            sep |= np.abs(c * cx + s * cy) > hl + sq + TOUCH
            sep |= np.abs(-s * cx + c * cy) > hw + sq + TOUCH
            out[n] = bool(np.all(sep))
    return out


def _rect_inside(px, py, yaw, fp: Footprint, ext) -> bool:
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * fp.length, 0.5 * fp.width
    ex, ey = hl * abs(c) + hw * abs(s), hl * abs(s) + hw * abs(c)
    return ext[0] <= px - ex and px + ex <= ext[1] and ext[2] <= py - ey and py + ey <= ext[3]


def refine_map(grid, max_resolution: float):
    """The same occupancy on cells of at most ``max_resolution`` (each cell split into k × k equal cells)."""
    from voxgrasp.robot.base_motion import OccupancyMap

    k = max(1, int(math.ceil(grid.resolution / max_resolution - 1e-9)))
    if k == 1:
        return grid
    occ = np.repeat(np.repeat(grid.occupied, k, axis=0), k, axis=1)
    return OccupancyMap(occ, grid.resolution / k, np.asarray(grid.origin, dtype=np.float64).copy())


def blocked_cells(grid, radius: float) -> np.ndarray:
    """Cells of ``grid`` with some point nearer than ``radius`` to an occupied square (bool (H, W)).

    The nearest two points of cells offset by (di, dj) cells are ``res · √(max(|di| − 1, 0)² + max(|dj| − 1, 0)²)``
    apart; a cell is blocked when an occupied cell lies at such a distance below ``radius`` (the occupied
    cells themselves included).
    """
    res = grid.resolution
    n = int(math.ceil(radius / res)) + 1
    d = np.maximum(np.abs(np.arange(-n, n + 1)) - 1, 0) * res
    element = (d[:, None] ** 2 + d[None, :] ** 2) < radius ** 2
    element[n, n] = True
    # the outside of the map counts as occupied: pad it with a border of occupied cells
    occ = np.pad(grid.occupied, n, constant_values=True)
    H, W = grid.occupied.shape
    # each row of the element is one run |dj| <= w (d grows with |dj|): the dilation is, per row offset di, a
    # run of occupied cells in the row di away, counted from the padded rows' prefix sums (exact, no FFT)
    prefix = np.zeros((occ.shape[0], occ.shape[1] + 1), np.int32)
    np.cumsum(occ, axis=1, out=prefix[:, 1:])
    out = np.zeros((H, W), bool)
    for i in range(2 * n + 1):
        row = element[i]
        if not row.any():
            continue
        w = int(np.flatnonzero(row).max()) - n
        rows = prefix[i: i + H]  # padded row r + i holds the row di = i - n away from map row r
        # occupied cells among padded columns c + n - w ... c + n + w, for the map's columns c (slices, no gather)
        out |= (rows[:, n + w + 1: n + w + 1 + W] - rows[:, n - w: n - w + W]) > 0
    return out


def check_map_scale(grid, footprint: Footprint, path: str = "map") -> None:
    """Refuse a map whose scale contradicts the robot's size.

    Raises
    ------
    VoxgraspError
        The cells are coarser than the base (resolution above its inscribed radius: the map would
        be about ten times too coarse for a room), or the whole map is smaller than four base radii
        across (a map about ten times too fine).
    """
    r = footprint.inradius
    x0, x1, y0, y1 = grid.extent()
    if grid.resolution > r > 0:
        raise VoxgraspError(f"{path}: its {grid.resolution:g} m cells are coarser than the robot's base "
                            f"({r:g} m radius): is the map's resolution (m per cell) right?")
    if min(x1 - x0, y1 - y0) < 4 * footprint.circumradius:
        raise VoxgraspError(f"{path}: the map is {x1 - x0:.3g} x {y1 - y0:.3g} m, too small for a robot base of "
                            f"{footprint.circumradius:g} m radius: is the map's resolution (m per cell) right?")
