"""A slow, plain reference of the candidate search, for small objects: the kernel's test oracle.

Every candidate (P1, ξ) is evaluated on its own, in Python and numpy, from the definitions of
:mod:`voxgrasp.core.search.kernel` (its module docstring), without the kernel's devices (footprint
slots shared by ξ and ξ + 180°, a column map emptied and reused, bounds computed once per
direction group, branch-free reductions).  The geometry the search is defined on (levelled normals,
direction groups of closing axes, the closing basis) is taken from
:mod:`voxgrasp.core.search.geometry`.

The definitions, for a surface voxel P1 of closing frame (e, u, w) and a rotation ξ with pad shift σ
(approach ``a = cos ξ u + sin ξ w``, third axis ``b = sin ξ u - cos ξ w``):

* a voxel at x lies in cell ``(round(x·u / v), round(x·w / v))`` (halves rounded up) at depth
  ``x·e``; it faces pad 1 when its normal ``n`` has ``-n·e ≥ cos(tol)``, pad 2 when ``-n·e ≤ -cos(tol)``;
  a cell's column keeps ``dmin``, ``dmax``, ``fmin`` (the nearest voxel facing pad 1) and ``bmax``
  (the farthest facing pad 2); depths are measured from P1's;
* the pad is centred on the centre P of P1's cell (moved back by σ along ``-a``); a cell at offset
  (i, j) cells from P1's has the footprint weight: the fraction of an 8 × 8 grid of sample points
  at ``((i, j) + ((0..7) + 0.5) / 8 - 0.5) v`` lying in the pad rectangle ``|α| ≤ L/2``, ``|β| ≤ W/2``
  (α, β: the point's coordinates along a and b from the pad centre);
* the palm's sweep is the set of cells whose centre has ``-L/2 - Pd - D_app ≤ α < -L/2`` and
  ``|β| ≤ Pw/2``; the hand collides when one of their columns meets depths
  ``[mid - Ph, mid + Ph]``, ``Ph = max_open / 2 + T``;
* the hand's parts are boxes: each finger ``L × W × T`` (along a, b, e) behind its pad, the palm
  ``Pd × Pw × 2 Ph`` behind the pads, centred on the mid-plane; a box's lowest point is its centre's
  height less ``Σ half-extent · |axis_z|``.

Reasons are tested in this order; the first that fails is reported:

7. P1's normal is unreliable (consistency below the minimum);
2. P1's own column is deeper than the maximum opening (every ξ is too wide);
6. the hand is below the support plane for every pad depth P1's column allows (finger 1's pad at
   ``[-cd, dmin_P1]``, finger 2's at ``[dmax_P1, dmin_P1 + max_open]``) and every clearance in
   ``[0, approach_clearance]``: at one of the two poses, one finger is below the plane at all of them;
1. blocked (``d_front < -cd``); 2. too wide (``d_back - d_front > max_open``);
6. support at the candidate's own depths, with the largest clearance c (at most the hand's
   approach clearance and half the spare opening) that keeps both opened fingers above the plane at
   the pre-grasp and grasp poses, at least ``min_clearance``;
3. normals; 4. small contact; 5. collision;
9. surface clearance: in the hand frame (origin the grasp centre; x approach, y closing, z = x × y), the
   palm's swept box ``[-L/2 - Pd - D_app, -L/2] × [-Ph, Ph] × [-Pw/2, Pw/2]`` and, for the surface
   positions with ``|y| > width/2 + c + 1e-9`` (behind a pad's plane, the fingers opened by the grasp's
   clearance c), the finger's swept box ``[-L/2 - D_app, L/2] × [width/2 + c, width/2 + c + T] × [-W/2, W/2]``
   (mirrored in y for finger 1): the smallest Euclidean distance from a surface position to these boxes,
   less ``SearchConfig.surface_inflation``, is the surface gap; below ``surface_clearance`` fails.

The desk gap of a feasible candidate is its lowest box corner over the motion (the fingers closed at the
grasp pose, opened by c at both poses; the palm at both) less the support plane's height.

Comparisons carry the kernel's tolerances (1e-9 m on lengths, 1e-15 m² on areas, 1e-12 m on the
footprint's and palm's edges).
"""

from __future__ import annotations

import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.hand import HandConfig
from voxgrasp.core.search.candidates import Candidates
from voxgrasp.core.search.config import SearchConfig, effective_pad_shifts
from voxgrasp.core.search.geometry import closing_basis, group_axes, level_normals
from voxgrasp.core.voxel_model import VoxelModel

__all__ = ["reference_search", "MAX_SURFACE_VOXELS"]

#: The reference refuses models with more surface voxels than this (it is slow: seconds per hundred).
MAX_SURFACE_VOXELS = 400

_SUB = 8  # footprint sample points per cell edge


def _offsets(reach: int) -> np.ndarray:
    """Every cell offset (i, j) with ``|i|, |j| ≤ reach``, shape (n, 2)."""
    r = np.arange(-reach, reach + 1)
    return np.stack(np.meshgrid(r, r, indexing="ij"), axis=-1).reshape(-1, 2)


def _footprint(hand: HandConfig, v: float, xi: float, shift: float, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell offsets (n, 2) from P1's cell and their footprint weights (n,) for one rotation."""
    c, s = np.cos(xi), np.sin(xi)
    off = (np.arange(_SUB) + 0.5) / _SUB - 0.5
    cells = _offsets(reach)
    # the sample points of every cell, shape (n, SUB, SUB)
    S = (cells[:, 0, None, None] + off[None, :, None]) * v
    T = (cells[:, 1, None, None] + off[None, None, :]) * v
    alpha = S * c + T * s + shift
    beta = S * s - T * c
    inside = (np.abs(alpha) <= hand.pad_length / 2 + 1e-12) & (np.abs(beta) <= hand.pad_width / 2 + 1e-12)
    weight = inside.mean(axis=(1, 2))
    return cells[weight > 0], weight[weight > 0]


def _palm_cells(hand: HandConfig, v: float, xi: float, shift: float, reach: int) -> np.ndarray:
    """Cell offsets (n, 2) from P1's cell whose centres lie under the palm's sweep, for one rotation."""
    c, s = np.cos(xi), np.sin(xi)
    L = hand.pad_length
    cells = _offsets(reach)
    alpha = (cells[:, 0] * c + cells[:, 1] * s) * v + shift
    beta = (cells[:, 0] * s - cells[:, 1] * c) * v
    under = (alpha >= -L / 2 - hand.palm_depth - hand.approach_distance) & (alpha < -L / 2 - 1e-12) & (np.abs(beta) <= hand.palm_width / 2 + 1e-12)
    return cells[under]


def _box_low(centre_z: float, half: tuple, axes_z: tuple) -> float:
    """Lowest height of a box: centre height, half-extents and the z components of its axes."""
    return centre_z - (half[0] * abs(axes_z[0]) + half[1] * abs(axes_z[1]) + half[2] * abs(axes_z[2]))


def _box_dist2(x: np.ndarray, y: np.ndarray, z: np.ndarray, bx: tuple, by: tuple, bz: tuple) -> np.ndarray:
    """Squared distances of points (coordinates x, y, z) to the axis-aligned box ``bx × by × bz``."""
    gaps = [np.maximum(np.maximum(lo - c, c - hi), 0.0) for c, (lo, hi) in ((x, bx), (y, by), (z, bz))]
    return gaps[0] ** 2 + gaps[1] ** 2 + gaps[2] ** 2


def reference_search(model: VoxelModel, hand: HandConfig = HandConfig(), config: SearchConfig = SearchConfig()) -> Candidates:
    """Evaluate every (P1, ξ) candidate one at a time (module docstring), as :func:`search_candidates` does.

    Parameters
    ----------
    model : VoxelModel
        At most :data:`MAX_SURFACE_VOXELS` surface voxels.
    hand : HandConfig
    config : SearchConfig

    Returns
    -------
    Candidates
        The same fields as the kernel's (``seconds`` is this function's wall time, 0 here).
    """
    M = model.n_surface
    if M > MAX_SURFACE_VOXELS:
        raise VoxgraspError(f"the reference search is for small objects: {M} surface voxels, at most {MAX_SURFACE_VOXELS}")
    v = float(model.voxel_size)
    L, W, T = hand.pad_length, hand.pad_width, hand.finger_thickness
    Pd, Pw, D_app, max_open = hand.palm_depth, hand.palm_width, hand.approach_distance, hand.max_opening
    Ph = max_open / 2 + T
    clear = hand.approach_clearance
    clear_min = min(config.min_clearance * v, clear)
    cd = config.contact_depth * v
    cos_tol = np.cos(np.deg2rad(config.normal_tolerance_deg))
    # each shift at most (L - v) / 2, the most that keeps P1's voxel under the pad
    shifts = effective_pad_shifts(config, L, v)
    pos = np.asarray(model.surface_points if config.positions == "means" else model.surface_centres, float)
    normals = level_normals(model.surface_normals, config.level_deg)
    usable = np.linalg.norm(normals, axis=1) > 0.5
    labels, group_normal = group_axes(np.where(usable[:, None], normals, [0.0, 0.0, 1.0]), config.axis_bin_deg)
    ge, gu, gw = closing_basis(group_normal)
    consistency = np.where(usable, model.normal_consistency, 0.0)
    support_z = float(pos[:, 2].min()) if config.support_z is None else float(config.support_z)
    z_floor = support_z + config.desk_clearance
    inflation = config.surface_inflation(v)

    K = config.n_rotations
    rotations = [(2 * np.pi * k / K, sh) for sh in shifts for k in range(K)]
    reach = int(np.ceil((np.hypot(L, W) / 2 + max(shifts) + Pd + D_app + Pw) / v)) + 2
    footprints = [_footprint(hand, v, xi, sh, reach) for xi, sh in rotations]
    palms = [_palm_cells(hand, v, xi, sh, reach) for xi, sh in rotations]
    R = len(rotations)

    reason = np.zeros((M, R), np.int8)
    width = np.full((M, R), np.nan)
    s1 = np.zeros((M, R))
    s2 = np.zeros((M, R))
    c1 = np.full((M, R, 3), np.nan)
    c2 = np.full((M, R, 3), np.nan)
    origin = np.full((M, R, 3), np.nan)
    clearance = np.full((M, R), np.nan)
    desk_gap = np.full((M, R), np.nan)
    surface_gap = np.full((M, R), np.nan)

    for g in range(len(group_normal)):
        e, u, w = ge[g], gu[g], gw[g]
        # every surface voxel's column in this closing frame
        s = pos @ u / v
        t = pos @ w / v
        depth = pos @ e
        facing = -(normals @ e)
        ci = np.floor(s + 0.5 + 1e-7).astype(np.int64)  # halves rounded up, alike whatever the rounding (kernel: _HALF)
        cj = np.floor(t + 0.5 + 1e-7).astype(np.int64)
        columns: dict[tuple[int, int], list[float]] = {}
        for q in range(M):
            rec = columns.setdefault((int(ci[q]), int(cj[q])), [np.inf, -np.inf, np.inf, -np.inf])
            rec[0] = min(rec[0], depth[q])
            rec[1] = max(rec[1], depth[q])
            if facing[q] >= cos_tol:
                rec[2] = min(rec[2], depth[q])
            if facing[q] <= -cos_tol:
                rec[3] = max(rec[3], depth[q])
        empty = [np.inf, -np.inf, np.inf, -np.inf]

        for p in np.flatnonzero(labels == g):
            if consistency[p] < config.min_normal_consistency:
                reason[p] = 7
                continue
            cell_p = (int(ci[p]), int(cj[p]))
            dp = float(depth[p])
            own_lo, own_hi = columns[cell_p][0] - dp, columns[cell_p][1] - dp
            if own_hi - own_lo > max_open + 1e-9:
                reason[p] = 2
                continue
            P = pos[p] + (cell_p[0] - s[p]) * v * u + (cell_p[1] - t[p]) * v * w  # centre of P1's cell
            for r, (xi, sh) in enumerate(rotations):
                a = np.cos(xi) * u + np.sin(xi) * w
                b = np.sin(xi) * u - np.cos(xi) * w
                az, bz, ez = float(a[2]), float(b[2]), float(e[2])  # (Python floats: this loop is scalar)
                pad_z = float(P[2]) - sh * az
                finger = ((L / 2, W / 2, T / 2), (az, bz, ez))

                # below the support plane whatever the footprint gives: at one pose, one finger's highest
                # lowest point over its pad depths and clearances (linear in both: the corners) is below
                def highest_low(pose_dz, depths, sign):
                    return max(_box_low(pad_z + pose_dz + (d + sign * (T / 2 + cl)) * ez, *finger)
                               for d in depths for cl in (0.0, clear))
                sure = min(min(highest_low(dz, (-cd, own_lo), -1.0), highest_low(dz, (own_hi, own_lo + max_open), +1.0))
                           for dz in (0.0, -D_app * az)) < z_floor - 1e-9
                if sure:
                    reason[p, r] = 6
                    continue

                cells, wts = footprints[r]
                recs = np.array([columns.get((cell_p[0] + i, cell_p[1] + j), empty) for i, j in cells])
                present = np.isfinite(recs[:, 0])
                d_front = recs[present, 0].min() - dp
                d_back = recs[present, 1].max() - dp
                if d_front < -cd - 1e-9:
                    reason[p, r] = 1
                    continue
                if d_back - d_front > max_open + 1e-9:
                    reason[p, r] = 2
                    continue
                wd = d_back - d_front
                mid = (d_front + d_back) / 2

                # support along the motion, with the largest clearance the desk allows
                low = _box_low(pad_z + (d_front - T / 2) * ez, *finger)
                low = min(low, _box_low(pad_z + (d_back + T / 2) * ez, *finger))
                c_hi, c_lo = min(clear, (max_open - wd) / 2), 0.0
                opened = []  # per pose and finger: (lowest point closed, its change per metre of opening)
                for pose in (-D_app, 0.0):
                    palm_z = pad_z + pose * az + (-L / 2 - Pd / 2) * az + mid * ez
                    low = min(low, _box_low(palm_z, (Pd / 2, Pw / 2, Ph), (az, bz, ez)))
                    for d0, sign in ((d_front - T / 2, -1.0), (d_back + T / 2, +1.0)):
                        z0 = _box_low(pad_z + pose * az + d0 * ez, *finger)
                        slope = _box_low(pad_z + pose * az + (d0 + sign) * ez, *finger) - z0  # per metre of opening
                        opened.append((z0, slope))
                        if abs(ez) <= 1e-12:
                            low = min(low, z0)
                        elif slope > 0:
                            c_lo = max(c_lo, (z_floor - z0) / slope)
                        else:
                            c_hi = min(c_hi, (z_floor - z0) / slope)
                if low < z_floor - 1e-9 or c_hi < max(c_lo, clear_min) - 1e-9:
                    reason[p, r] = 6
                    continue

                # contacts
                lo, hi, fmin, bmax = recs[:, 0] - dp, recs[:, 1] - dp, recs[:, 2] - dp, recs[:, 3] - dp
                touch1 = present & (lo <= d_front + cd)
                touch2 = present & (hi >= d_back - cd)
                face1 = touch1 & (fmin <= lo + cd)
                face2 = touch2 & (bmax >= hi - cd)
                n1, n2 = wts[face1].sum(), wts[face2].sum()
                if n1 < 0.5 * wts[touch1].sum() or n2 < 0.5 * wts[touch2].sum():
                    reason[p, r] = 3
                    continue
                if min(n1, n2) * v * v < config.min_contact_area - 1e-15 or n1 == 0 or n2 == 0:
                    reason[p, r] = 4
                    continue

                # collision of the palm's sweep
                hit = False
                for i, j in palms[r]:
                    rec = columns.get((cell_p[0] + i, cell_p[1] + j))
                    if rec is not None and rec[1] - dp >= mid - Ph and rec[0] - dp <= mid + Ph:
                        hit = True
                        break
                if hit:
                    reason[p, r] = 5
                    continue

                # surface clearance: every surface position against the swept boxes, in the hand frame
                cl = max(c_hi, 0.0)
                origin_r = P - sh * a + mid * e
                rel = pos - origin_r
                hx, hy, hz = rel @ a, rel @ e, rel @ b
                d2 = []
                if Pd > 0:
                    d2.append(_box_dist2(hx, hy, hz, (-L / 2 - Pd - D_app, -L / 2), (-Ph, Ph), (-Pw / 2, Pw / 2)))
                for sign in (+1.0, -1.0):
                    behind = sign * hy > wd / 2 + cl + 1e-9
                    y_box = tuple(sorted((sign * (wd / 2 + cl), sign * (wd / 2 + cl + T))))
                    d2.append(np.where(behind, _box_dist2(hx, hy, hz, (-L / 2 - D_app, L / 2), y_box, (-W / 2, W / 2)), np.inf))
                gap = float(np.sqrt(np.min(np.concatenate(d2)))) - inflation
                if config.surface_clearance is not None and gap < config.surface_clearance - 1e-9:
                    reason[p, r] = 9
                    continue

                width[p, r] = wd
                clearance[p, r] = cl
                surface_gap[p, r] = gap
                desk_gap[p, r] = min([low] + [z0 + cl * slope for z0, slope in opened]) - support_z
                s1[p, r], s2[p, r] = n1 * v * v, n2 * v * v
                centre1 = (wts[face1, None] * cells[face1]).sum(axis=0) / n1 * v
                centre2 = (wts[face2, None] * cells[face2]).sum(axis=0) / n2 * v
                c1[p, r] = P + centre1[0] * u + centre1[1] * w + d_front * e
                c2[p, r] = P + centre2[0] * u + centre2[1] * w + d_back * e
                origin[p, r] = origin_r

    axes = np.stack([ge, gu, gw], axis=1)[labels]
    xi = np.array([x for x, _ in rotations])
    shift = np.array([sh for _, sh in rotations])
    return Candidates(reason, width, s1, s2, c1, c2, axes, origin, xi, shift, support_z, 0.0, clearance, desk_gap, surface_gap)
