"""The candidate search's entry point: the surface voxels, rotations and cell lists prepared for the numba kernel
(:mod:`voxgrasp.core.search.kernel`, whose module docstring says how a candidate is evaluated), and its outputs
gathered into :class:`~voxgrasp.core.search.candidates.Candidates`."""

from __future__ import annotations

import time

import numpy as np

from voxgrasp.core.hand import HandConfig
from voxgrasp.core.search.candidates import Candidates
from voxgrasp.core.search.config import SearchConfig, effective_pad_shifts
from voxgrasp.core.search.geometry import cell_lists, clearance_cells, closing_basis, group_axes, level_normals
from voxgrasp.core.search.kernel import _search_kernel
from voxgrasp.core.search.records import CellLists, KernelOutputs, KernelParams, SurfaceArrays
from voxgrasp.core.voxel_model import VoxelModel

__all__ = ["search_candidates"]


def search_candidates(model: VoxelModel, hand: HandConfig = HandConfig(), config: SearchConfig = SearchConfig()) -> Candidates:
    """Evaluate every (P1, ξ) candidate of a voxel model.

    Parameters
    ----------
    model : VoxelModel
    hand : HandConfig
    config : SearchConfig

    Returns
    -------
    Candidates
        Reasons, widths, contact areas and centres, and hand poses for all M × K candidates.
    """
    t0 = time.perf_counter()
    v = model.voxel_size
    K = config.n_rotations
    centres = np.ascontiguousarray(model.surface_points if config.positions == "means" else model.surface_centres, dtype=np.float64)
    normals = np.ascontiguousarray(level_normals(model.surface_normals, config.level_deg), dtype=np.float64)
    M = len(centres)
    ok_normal = np.linalg.norm(normals, axis=1) > 0.5
    safe = np.where(ok_normal[:, None], normals, np.array([0.0, 0.0, 1.0]))
    labels, axes = group_axes(safe, config.axis_bin_deg)
    order = np.argsort(labels, kind="stable")
    group_ptr = np.concatenate([[0], np.cumsum(np.bincount(labels, minlength=len(axes)))]).astype(np.int64)
    ge, gu, gw = closing_basis(axes)
    consistency = np.where(ok_normal, model.normal_consistency, 0.0)
    support_z = float(centres[:, 2].min()) if config.support_z is None else float(config.support_z)
    margin = -1.0 if config.surface_clearance is None else float(config.surface_clearance + config.surface_inflation(v)) + 1e-6
    grow = max(margin + v, 0.0)  # the surface-clearance test's cells reach beyond the hand's boxes by its margin + a cell
    r_lat = np.hypot(hand.pad_length / 2 + max(effective_pad_shifts(config, hand.pad_length, v)) + hand.palm_depth + hand.approach_distance + grow,
                     max(hand.palm_width, hand.pad_width) / 2 + grow)
    H = int(np.ceil(r_lat / v)) + 1
    # every voxel projects within r_cells of the centroid: the column map spans that, plus H each side
    centroid = centres.mean(axis=0)
    r_cells = int(np.ceil(np.linalg.norm(centres - centroid, axis=1).max() / v)) + 2
    map_side = 2 * (r_cells + H) + 3
    shifts = effective_pad_shifts(config, hand.pad_length, v)
    rot_xi, rot_shift, slot_ptr, slot_rot, fp_ptr, fp_i, fp_j, fp_w, pm_ptr, pm_i, pm_j = cell_lists(hand, float(v), K, H, shifts)
    sg_ptr, sg_i, sg_j, sg_palm = (clearance_cells(hand, float(v), K, H, shifts, margin) if margin >= 0 else
                                   (np.zeros(len(rot_xi) + 1, np.int64),) + (np.zeros(0, np.int64),) * 3)
    R = len(rot_xi)
    reason = np.zeros((M, R), np.int8)
    width = np.full((M, R), np.nan)
    s1 = np.zeros((M, R))
    s2 = np.zeros((M, R))
    c1 = np.full((M, R, 3), np.nan)
    c2 = np.full((M, R, 3), np.nan)
    origin = np.full((M, R, 3), np.nan)
    clearance = np.full((M, R), np.nan)
    desk_gap = np.full((M, R), np.nan)
    surface = SurfaceArrays(
        centres, normals, consistency, group_ptr, order.astype(np.int64),
        np.ascontiguousarray(ge), np.ascontiguousarray(gu), np.ascontiguousarray(gw),
        float(centroid[0]), float(centroid[1]), float(centroid[2]), int(r_cells),
    )
    cells = CellLists(
        int(H), int(R), rot_xi, rot_shift, slot_ptr, slot_rot,
        fp_ptr, fp_i.astype(np.float64), fp_j.astype(np.float64), fp_w, fp_i * map_side + fp_j, pm_ptr, pm_i * map_side + pm_j,
        int(map_side), sg_ptr, sg_i * map_side + sg_j, sg_palm,
    )
    params = KernelParams(
        float(v), float(hand.pad_length), float(hand.pad_width), float(hand.max_opening), float(hand.finger_thickness),
        float(hand.palm_depth), float(hand.palm_width), float(hand.approach_clearance),
        float(min(config.min_clearance * v, hand.approach_clearance)), float(hand.approach_distance),
        float(config.contact_depth * v), float(np.cos(np.deg2rad(config.normal_tolerance_deg))), float(config.min_contact_area),
        float(config.min_normal_consistency), float(support_z + config.desk_clearance), float(support_z),
        -1.0 if config.surface_clearance is None else float(config.surface_clearance), float(config.surface_inflation(v)),
    )
    _search_kernel(surface, cells, params, KernelOutputs(reason, width, s1, s2, c1, c2, origin, clearance, desk_gap))
    axes = np.stack([ge, gu, gw], axis=1)[labels]
    return Candidates(reason, width, s1, s2, c1, c2, axes, origin, rot_xi, rot_shift, support_z, time.perf_counter() - t0, clearance,
                      desk_gap, np.full((M, R), np.nan))  # (the search decides the clearance, surface_gaps measures)
