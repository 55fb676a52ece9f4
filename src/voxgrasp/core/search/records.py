"""The records the search kernel takes (a few NamedTuples rather than dozens of positional
parameters; numba compiles them as typed tuples)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["SurfaceArrays", "CellLists", "KernelParams", "KernelOutputs"]


class SurfaceArrays(NamedTuple):
    """The surface voxels of one search, grouped by closing axis (the kernel's input record).

    Attributes
    ----------
    centres, normals : ndarray, shape (M, 3)
        Positions (m) and averaged normals of the surface voxels, object frame.
    consistency : ndarray, shape (M,)
        Normal consistency (0 where the normal is unusable).
    group_ptr : ndarray, shape (G + 1,), int64
        Group ``g``'s members are ``group_members[group_ptr[g]:group_ptr[g + 1]]``.
    group_members : ndarray, shape (M,), int64
        Voxel indices ordered by group.
    ge, gu, gw : ndarray, shape (G, 3)
        Each group's closing axis and in-plane basis (:func:`voxgrasp.core.search.geometry.closing_basis`).
    cx, cy, cz : float
        Centroid of the surface voxels, m.
    r_cells : int
        Every voxel lies within this many cells of the centroid.
    """

    centres: np.ndarray
    normals: np.ndarray
    consistency: np.ndarray
    group_ptr: np.ndarray
    group_members: np.ndarray
    ge: np.ndarray
    gu: np.ndarray
    gw: np.ndarray
    cx: float
    cy: float
    cz: float
    r_cells: int


class CellLists(NamedTuple):
    """The rotations and their cells (:func:`voxgrasp.core.search.geometry.cell_lists`) on the column map.

    Attributes
    ----------
    H : int
        Half-side of the square of cells about P1 the hand may reach, cells.
    K : int
        Number of rotations (all pad shifts).
    rot_xi, rot_shift : ndarray, shape (K,)
        Each rotation's ξ (radians) and pad shift (m).
    slot_ptr, slot_rot : ndarray of int64
        Slots (rotations sharing a footprint) and their member rotations.
    fp_ptr, fp_i, fp_j, fp_w, fp_lin
        Per slot, its footprint cells: offsets (as floats), area weights, and linear map offsets.
    pm_ptr, pm_lin : ndarray of int64
        Per rotation, the linear map offsets of the palm's sweep.
    map_side : int
        Side of the square column map, cells.
    sg_ptr, sg_lin : ndarray of int64
        Per rotation, the linear map offsets of the cells the surface-clearance test reads
        (:func:`voxgrasp.core.search.geometry.clearance_cells`; empty when it is no test).
    sg_palm : ndarray of int64
        Per entry of ``sg_lin``, 1 where the palm's box may lie within the test's reach of the cell's voxels.
    """

    H: int
    K: int
    rot_xi: np.ndarray
    rot_shift: np.ndarray
    slot_ptr: np.ndarray
    slot_rot: np.ndarray
    fp_ptr: np.ndarray
    fp_i: np.ndarray
    fp_j: np.ndarray
    fp_w: np.ndarray
    fp_lin: np.ndarray
    pm_ptr: np.ndarray
    pm_lin: np.ndarray
    map_side: int
    sg_ptr: np.ndarray
    sg_lin: np.ndarray
    sg_palm: np.ndarray


class KernelParams(NamedTuple):
    """The hand's and the search's scalars, SI units (m, m², cosines).

    Attributes
    ----------
    v : float
        Voxel edge.
    L, W, max_open, T, Pd, Pw : float
        Pad length and width, maximum opening, finger thickness, palm depth and width.
    clear, clear_min : float
        The approach clearance and the least a finger near the desk may open by.
    D_app : float
        Approach distance.
    cd : float
        Contact depth.
    cos_tol : float
        Cosine of the normal tolerance.
    min_area : float
        Least contact area of either pad.
    min_consistency : float
        Least normal consistency of P1.
    z_floor : float
        Height the hand must stay above (support plane plus ``desk_clearance``).
    z_support : float
        Height of the support plane (the desk gaps are measured from it).
    surface_clearance : float
        Least gap between the palm or a finger's back and the modelled surface; negative: not tested.
    inflation : float
        How far the modelled surface lies beyond the surface positions (:meth:`SearchConfig.surface_inflation`).
    """

    v: float
    L: float
    W: float
    max_open: float
    T: float
    Pd: float
    Pw: float
    clear: float
    clear_min: float
    D_app: float
    cd: float
    cos_tol: float
    min_area: float
    min_consistency: float
    z_floor: float
    z_support: float
    surface_clearance: float
    inflation: float


class KernelOutputs(NamedTuple):
    """The arrays the kernel fills, shape (M, K) (vectors (M, K, 3)); see :class:`voxgrasp.core.search.Candidates`."""

    reason: np.ndarray
    width: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    origin: np.ndarray
    clearance: np.ndarray
    desk_gap: np.ndarray
