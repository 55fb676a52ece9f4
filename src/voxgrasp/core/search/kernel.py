"""Candidate search over every surface voxel and hand rotation (paper §IV.C).

For every surface voxel P1 (normal ``n``) and every rotation ξ of the hand
about ``n`` (step ``rotation_step``), finger 1's pad is laid on P1, parallel
to the surface, and the hand closes along ``-n`` until finger 2 meets the
counter side of the object.

How a candidate is evaluated
----------------------------
Work in P1's closing frame: depth ``d`` along the closing axis ``y = -n``
and the plane perpendicular to it, cut into cells of one voxel.  Every
surface voxel near P1 falls into one cell; each cell keeps its nearest
(``dmin``) and farthest (``dmax``) depth — the object's extent along the
closing axis in that column — and whether a voxel facing pad 1 (resp. pad 2)
lies within ``contact_depth`` of that end.

* The pad footprint for rotation ξ is the 60 × 30 mm rectangle centred on P1,
  its length along the approach axis; cells are weighted by the fraction of
  their area inside it (so an axis-aligned pad on a flat face covers exactly
  pad-area / voxel-area voxels).
* Pad 1 rests at ``d_front`` = the smallest ``dmin`` under the footprint; it
  must be P1's own plane (``d_front ≥ -contact_depth``), else finger 1 would
  touch the object elsewhere first (reason ``blocked``).
* Pad 2 stops at ``d_back`` = the largest ``dmax`` under the footprint; the
  opening width is ``d_back - d_front`` (surface voxel centres lie on the
  sampled surface).  A candidate both blocked and too wide is reported as
  blocked, unless P1's own column is already deeper than the opening (see
  the order of the tests below).
* Contact S1 (S2) is the footprint area of the cells whose near (far) end is
  within ``contact_depth`` of the pad and holds a voxel whose normal faces
  the pad within ``normal_tolerance``.  When fewer than half the touching
  cells face their pad, the candidate is rejected (``normals``).
* The hand (fingers, palm; :mod:`voxgrasp.core.hand`) moves in from
  ``approach_distance`` back along the approach axis.  It collides when a cell
  behind the pads, under the palm's cross-section, holds solid within the
  palm's span along the closing axis (``collision``); columns are taken as
  solid between their ``dmin`` and ``dmax``, which is conservative for
  concave columns.
* No part of the hand may go below the support plane (``support``) along its
  motion: at the pre-grasp pose and at the grasp pose with the fingers opened by
  the approach clearance, and closed at the grasp pose.  The lower finger of a
  tilted closing axis opens by less than the clearance where the desk is in the
  way (down to ``min_clearance``), as an engineer would open the jaw just enough
  there (``Candidates.clearance``).  "Below the support plane" means closer to it than
  ``desk_clearance``; ``Candidates.desk_gap`` reports the lowest point's height above it along the motion.
* Clearances: the palm and the fingers' backs stay at least ``surface_clearance`` outside the modelled
  surface (the surface positions inflated by ``SearchConfig.surface_inflation``: half a voxel for voxel
  centres, plus ``noise_margin``) along the approach (``surface_clearance``; the gap: ``surface_gap.py``).
  The hand's boxes move along their own approach axis, so each sweeps a box, and the test is exact on it
  (no steps): the palm's box, ``x`` from ``-L/2 - Pd - D_app`` to ``-L/2``, against every surface
  position; each finger's box opened by the grasp's clearance c, ``x`` from ``-L/2 - D_app`` to ``L/2``,
  ``|y|`` from ``width/2 + c`` to ``width/2 + c + T``, against the positions behind its pad's plane
  (``|y| > width/2 + c``: the half-space in front of the pad face, the object between the pads, is the
  contact tests' business, and so is the closing, which moves the pads onto the contacts).  The test reads
  only the voxels of the cells near the boxes (:func:`~voxgrasp.core.search.geometry.clearance_cells`: the
  others are farther than it asks); the gap itself is measured for returned grasps (``surface_gap.py``).

Closing axes, rotations and the exact definitions: :mod:`voxgrasp.core.search`; the kernel's inputs are prepared by
:func:`voxgrasp.core.search.candidate_search.search_candidates`.
"""

from __future__ import annotations

import numpy as np

from voxgrasp.core.jit import njit

__all__ = ["_search_kernel", "_surface_gap"]


# The passes over every surface voxel are separate functions: inside the large kernel LLVM did not
# vectorise them (the projection ran four times slower there).  They stay in this module: numba's
# cache of a function is invalidated by changes to its own file only, not to the files of the
# functions it calls.
_BIG = 1e30
_HALF = 0.5 + 1e-7  # cell = floor(coordinate / v + _HALF): a position exactly half-way falls alike here and in the reference


@njit(cache=True, inline="always", fastmath={"nsz", "arcp", "contract", "reassoc"})
def _below_support(cs, sn, shift_k, pz, uz, wz, ez, ax_lo, ax_hi, L, W, T, cd, max_open, D_app, clear, z_floor):
    """Whether the hand of rotation xi (cs, sn = cos xi, sin xi; pad centre ``shift_k`` back from P1) is below the support plane
    for every pad depth the axis column allows (d_front in [-cd, ax_lo], d_back in [ax_hi, ax_lo + max_open]):
    each finger's lowest point at its highest over those depths and over the clearances it may open by
    (0 to ``clear``), at the pre-grasp and the grasp pose."""
    az = cs * uz + sn * wz
    bz = sn * uz - cs * wz
    pcz = pz - shift_k * az  # height of the pad centre
    spread = L / 2 * abs(az) + W / 2 * abs(bz) + T / 2 * abs(ez)
    hf = (ax_lo if ez > 0 else -cd) - T / 2
    hb = (ax_lo + max_open if ez > 0 else ax_hi) + T / 2
    # a relaxation of the full test: each finger opened by whichever clearance in [0, clear] keeps it higher
    t1 = max(hf * ez, (hf - clear) * ez)
    t2 = max(hb * ez, (hb + clear) * ez)
    best = 1e30
    for shift in (0.0, -D_app):
        best = min(best, pcz + shift * az + t1 - spread, pcz + shift * az + t2 - spread)
    return best < z_floor - 1e-9


@njit(cache=True, inline="always", fastmath={"nsz", "arcp", "contract", "reassoc"})
def _gap2(q, s_all, t_all, d_all, v, cs, sn, ou, ow, oe, f_in, L, W, T, Pd, Pw, Ph, D_app):
    """Squared distance of surface position ``q`` to the palm's swept box and, behind a pad's plane, to that
    finger's (``_BIG`` when neither applies)."""
    best = _BIG
    su = s_all[q] * v - ou
    tw = t_all[q] * v - ow
    x = cs * su + sn * tw
    az = abs(sn * su - cs * tw)
    ay = abs(d_all[q] - oe)
    if Pd > 0.0:
        dx = max(max(-L / 2 - Pd - D_app - x, x + L / 2), 0.0)
        dy = max(ay - Ph, 0.0)
        dz = max(az - Pw / 2, 0.0)
        best = dx * dx + dy * dy + dz * dz
    if ay > f_in + 1e-9:
        dx = max(max(-L / 2 - D_app - x, x - L / 2), 0.0)
        dy = max(ay - f_in - T, 0.0)
        dz = max(az - W / 2, 0.0)
        best = min(best, dx * dx + dy * dy + dz * dz)
    return best


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _too_close(f0, f1, c0, g, sg_lin, sg_palm, col, head, stamp, nxt, s_all, t_all, d_all, v, cs, sn, ou, ow, oe, f_in,
               L, W, T, Pd, Pw, Ph, D_app, inflation, surf_clear):
    """Whether a voxel of the listed cells ``c0 + sg_lin[f0:f1]`` lies closer than ``surf_clear`` (plus the
    inflation) to the palm's or a finger's swept box (the module docstring, "Clearances").  It stops at the first
    such voxel, and it skips a cell from its column record alone where none of its voxels can be that close: its
    depths all lie beyond the boxes' by more than the reach, or (a cell the palm's box is out of reach of) all
    between the pad planes, where the fingers' test does not look; the reference search reads every voxel."""
    reach = surf_clear + inflation + 1e-9
    best = _BIG
    for f in range(f0, f1):
        c = c0 + sg_lin[f]
        if stamp[c] != g:
            continue
        lo = col[4 * c] - oe
        hi = col[4 * c + 1] - oe
        if lo > Ph + reach or hi < -Ph - reach or (sg_palm[f] == 0 and lo >= -f_in - 1e-9 and hi <= f_in + 1e-9):
            continue
        q = head[c]
        while q >= 0:
            best = min(best, _gap2(q, s_all, t_all, d_all, v, cs, sn, ou, ow, oe, f_in, L, W, T, Pd, Pw, Ph, D_app))
            q = nxt[q]
        if best < _BIG and np.sqrt(best) - inflation < surf_clear - 1e-9:
            return True
    return False


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _surface_gap(s_all, t_all, d_all, v, cs, sn, ou, ow, oe, width, cl, L, W, T, Pd, Pw, Ph, D_app):
    """The smallest distance from the surface positions to the palm's swept box and, for the positions behind
    a pad's plane, to that finger's swept box (the fingers opened by ``cl``), m; ``(ou, ow, oe)`` is the grasp
    centre's coordinates along the closing frame's u, w, e (the module docstring, "Clearances"); inf when no
    position is behind a pad's plane and the hand has no palm."""
    best = _BIG
    for q in range(s_all.shape[0]):
        best = min(best, _gap2(q, s_all, t_all, d_all, v, cs, sn, ou, ow, oe, width / 2 + cl, L, W, T, Pd, Pw, Ph, D_app))
    return np.inf if best >= _BIG else np.sqrt(best)


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _project(X, Y, Z, NX, NY, NZ, ex, ey, ez, ux, uy, uz, wx, wy, wz, inv_v, i0, j0, map_side, s_all, t_all, d_all, n_all, c_all):
    """Every surface voxel in the closing frame (e, u, w): lateral cell coordinates, depth, normal · -e, map cell."""
    for q in range(X.shape[0]):
        sq = (X[q] * ux + Y[q] * uy + Z[q] * uz) * inv_v
        tq = (X[q] * wx + Y[q] * wy + Z[q] * wz) * inv_v
        s_all[q] = sq
        t_all[q] = tq
        d_all[q] = X[q] * ex + Y[q] * ey + Z[q] * ez
        n_all[q] = -(NX[q] * ex + NY[q] * ey + NZ[q] * ez)
        # the cell offsets are positive, so truncation to int32 is the floor (and it vectorises)
        c_all[q] = np.int32(sq + _HALF - i0) * map_side + np.int32(tq + _HALF - j0)


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _fill_axis_columns(c_all, d_all, mark, g, axc):
    """Depth range of the columns marked with group ``g`` (axc[2c] = min, axc[2c+1] = max)."""
    for q in range(c_all.shape[0]):
        c = c_all[q]
        if mark[c] == g:
            axc[2 * c] = min(axc[2 * c], d_all[q])
            axc[2 * c + 1] = max(axc[2 * c + 1], d_all[q])


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _fill_columns(c_all, d_all, n_all, cos_tol, col):
    """Every surface voxel into its column record (dmin, dmax, fmin, bmax)."""
    for q in range(c_all.shape[0]):
        c4 = 4 * c_all[q]
        d = d_all[q]
        # branch-free (selects, not jumps: the voxel order makes these branches unpredictable)
        cosn = n_all[q]
        col[c4] = min(col[c4], d)
        col[c4 + 1] = max(col[c4 + 1], d)
        col[c4 + 2] = min(col[c4 + 2], d if cosn >= cos_tol else _BIG)
        col[c4 + 3] = max(col[c4 + 3], d if cosn <= -cos_tol else -_BIG)


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _clear_square(col, map_side, lo, n):
    """Empty the column records of the square of cells [lo, lo + n)², which holds every surface voxel's cell
    (contiguous stores: twice as fast as emptying the voxels' own cells, which are scattered)."""
    for i in range(lo, lo + n):
        base = 4 * (i * map_side + lo)
        for k in range(n):
            col[base + 4 * k] = _BIG
            col[base + 4 * k + 1] = -_BIG
            col[base + 4 * k + 2] = _BIG
            col[base + 4 * k + 3] = -_BIG


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def _search_kernel(surface, cells, params, out):
    """Fill ``out`` (:class:`KernelOutputs`) for every surface voxel and rotation (module docstring)."""
    centres, normals, consistency, group_ptr, group_members, ge, gu, gw, cx, cy, cz, r_cells = surface
    H, K, rot_xi, rot_shift, slot_ptr, slot_rot, fp_ptr, fp_i, fp_j, fp_w, fp_lin, pm_ptr, pm_lin, map_side, sg_ptr, sg_lin, sg_palm = cells
    (v, L, W, max_open, T, Pd, Pw, clear, clear_min, D_app, cd, cos_tol, min_area, min_consistency, z_floor,
     z_support, surf_clear, inflation) = params
    reason, width_out, s1_out, s2_out, c1_out, c2_out, origin_out, clear_out, desk_out = out
    M = centres.shape[0]
    ncell = map_side * map_side
    # one record of four per column (one cache line for a cell's reads; separate arrays were three times
    # slower to update): col[4c] = dmin, col[4c+1] = dmax, col[4c+2] = fmin (the nearest voxel facing pad 1),
    # col[4c+3] = bmax (the farthest facing pad 2).  Empty columns have dmin = +_BIG and dmax = -_BIG, so
    # min/max need no occupancy test
    col = np.empty(4 * ncell)
    for c in range(ncell):
        col[4 * c] = _BIG
        col[4 * c + 1] = -_BIG
        col[4 * c + 2] = _BIG
        col[4 * c + 3] = -_BIG
    # the members' axis columns alone (marked with their group): axc[2c] = min, axc[2c+1] = max
    axc = np.empty(2 * ncell)
    mark = np.full(ncell, -1, np.int64)
    s_all = np.empty(M)
    t_all = np.empty(M)
    d_all = np.empty(M)
    n_all = np.empty(M)
    X = np.ascontiguousarray(centres[:, 0])
    Y = np.ascontiguousarray(centres[:, 1])
    Z = np.ascontiguousarray(centres[:, 2])
    NX = np.ascontiguousarray(normals[:, 0])
    NY = np.ascontiguousarray(normals[:, 1])
    NZ = np.ascontiguousarray(normals[:, 2])
    c_all = np.empty(M, np.int32)
    # the surface-clearance test reads the voxels of listed cells: per cell a linked list, valid for group stamp[c]
    n_sg = ncell if surf_clear >= 0.0 else 0
    head, stamp, nxt, listed = np.empty(n_sg, np.int64), np.full(n_sg, -1, np.int64), np.empty(M, np.int64), -1
    inv_v = 1.0 / v
    Ph = max_open / 2 + T
    va = v * v
    n_slots = slot_ptr.shape[0] - 1
    max_fp = 0
    for sl in range(n_slots):
        max_fp = max(max_fp, fp_ptr[sl + 1] - fp_ptr[sl])
    b_lo = np.empty(max_fp)
    b_hi = np.empty(max_fp)
    b_f = np.empty(max_fp)
    b_b = np.empty(max_fp)
    G = group_ptr.shape[0] - 1
    rot_cos = np.empty(rot_xi.shape[0])
    rot_sin = np.empty(rot_xi.shape[0])
    for k in range(rot_xi.shape[0]):
        rot_cos[k] = np.cos(rot_xi[k])
        rot_sin[k] = np.sin(rot_xi[k])
    for g in range(G):
        ex, ey, ez = ge[g, 0], ge[g, 1], ge[g, 2]
        ux, uy, uz = gu[g, 0], gu[g, 1], gu[g, 2]
        wx, wy, wz = gw[g, 0], gw[g, 1], gw[g, 2]
        # pass 1: every surface voxel into the columns of this closing axis (the projection
        # loop has no branches and reads contiguous coordinate columns, so it vectorises)
        # cell (i0, j0) is map cell (0, 0): an integer number of cells, so the columns stay aligned on the
        # object frame's lattice; every voxel projects within r_cells of the centroid's cell
        i0 = np.floor((cx * ux + cy * uy + cz * uz) * inv_v) - (r_cells + H)
        j0 = np.floor((cx * wx + cy * wy + cz * wz) * inv_v) - (r_cells + H)
        _project(X, Y, Z, NX, NY, NZ, ex, ey, ez, ux, uy, uz, wx, wy, wz, inv_v, i0, j0, map_side,
                 s_all, t_all, d_all, n_all, c_all)
        # a group whose every candidate the axis columns alone reject (unreliable normal, axis column wider
        # than the opening, or the hand below the support plane for every rotation) needs no other columns:
        # its reasons are set here and the column pass is skipped (the same reasons as below)
        # the members' own (axis) columns, in one pass over the surface
        for m in range(group_ptr[g], group_ptr[g + 1]):
            cp = c_all[group_members[m]]
            mark[cp] = g
            axc[2 * cp] = _BIG
            axc[2 * cp + 1] = -_BIG
        _fill_axis_columns(c_all, d_all, mark, g, axc)
        needed = False
        for m in range(group_ptr[g], group_ptr[g + 1]):
            p = group_members[m]
            if consistency[p] < min_consistency:
                continue
            cp = c_all[p]
            lo = axc[2 * cp]
            hi = axc[2 * cp + 1]
            if hi - lo > max_open + 1e-9:
                continue
            dp = d_all[p]
            dt_ = (np.floor(s_all[p] + _HALF) - s_all[p]) * v
            dw_ = (np.floor(t_all[p] + _HALF) - t_all[p]) * v
            pz = centres[p, 2] + dt_ * uz + dw_ * wz
            for k in range(K):
                if not _below_support(rot_cos[k], rot_sin[k], rot_shift[k], pz, uz, wz, ez, lo - dp, hi - dp, L, W, T, cd,
                                      max_open, D_app, clear, z_floor):
                    needed = True
                    break
            if needed:
                break
        if not needed:
            for m in range(group_ptr[g], group_ptr[g + 1]):
                p = group_members[m]
                if consistency[p] < min_consistency:
                    code = 7
                else:
                    cp = c_all[p]
                    code = 2 if axc[2 * cp + 1] - axc[2 * cp] > max_open + 1e-9 else 6
                for k in range(K):
                    reason[p, k] = code
            continue
        _fill_columns(c_all, d_all, n_all, cos_tol, col)
        # a column has a voxel facing pad 1 at its near end when fmin <= dmin + cd,
        # and one facing pad 2 at its far end when bmax >= dmax - cd
        for m in range(group_ptr[g], group_ptr[g + 1]):
            p = group_members[m]
            if consistency[p] < min_consistency:
                for k in range(K):
                    reason[p, k] = 7
                continue
            ip = int(np.floor(s_all[p] + _HALF) - i0)
            jp = int(np.floor(t_all[p] + _HALF) - j0)
            dp = d_all[p]
            # the pad is centred on the centre of P1's column
            ds = (np.floor(s_all[p] + _HALF) - s_all[p]) * v
            dt = (np.floor(t_all[p] + _HALF) - t_all[p]) * v
            px = centres[p, 0] + ds * ux + dt * wx
            py = centres[p, 1] + ds * uy + dt * wy
            pz = centres[p, 2] + ds * uz + dt * wz
            c0 = ip * map_side + jp
            # the axis column alone is wider than the opening: every rotation is too wide
            if col[4 * c0 + 1] - col[4 * c0] > max_open + 1e-9:
                for k in range(K):
                    reason[p, k] = 2
                continue
            # bounds of the pad depths, from the axis column: d_front in [-cd, ax_lo], d_back in [ax_hi, ax_lo + max_open]
            ax_lo = col[4 * c0] - dp
            ax_hi = col[4 * c0 + 1] - dp
            for sl in range(n_slots):
                # the rotations of a slot share one footprint (xi and xi + 180 deg when the pad is
                # centred on P1); a rotation whose hand is below the support plane for every pad
                # depth the footprint could give is rejected before the footprint is read
                m0 = slot_ptr[sl]
                m1 = slot_ptr[sl + 1]
                sure = 0
                for mi in range(m0, m1):
                    k = slot_rot[mi]
                    if _below_support(rot_cos[k], rot_sin[k], rot_shift[k], pz, uz, wz, ez, ax_lo, ax_hi, L, W, T, cd, max_open,
                                      D_app, clear, z_floor):
                        sure += 1
                        reason[p, k] = 6
                if sure == m1 - m0:
                    continue
                # pad 1 rests on the nearest, pad 2 on the farthest voxel under the footprint
                # (a reduction without early exits: branch-free, and "blocked" takes precedence over "too wide")
                # (the footprint's column records are copied to contiguous buffers for the contact loop)
                d_front = _BIG
                d_back = -_BIG
                f0 = fp_ptr[sl]
                nf = fp_ptr[sl + 1] - f0
                for n in range(nf):
                    c4 = 4 * (c0 + fp_lin[f0 + n])
                    lo = col[c4]
                    hi = col[c4 + 1]
                    b_lo[n] = lo
                    b_hi[n] = hi
                    b_f[n] = col[c4 + 2]
                    b_b[n] = col[c4 + 3]
                    d_front = min(d_front, lo)
                    d_back = max(d_back, hi)
                d_front -= dp
                d_back -= dp
                early = 0
                if d_front < -cd - 1e-9:
                    early = 1
                elif d_back - d_front > max_open + 1e-9:
                    early = 2
                if early != 0:
                    for mi in range(m0, m1):
                        if reason[p, slot_rot[mi]] == 0:
                            reason[p, slot_rot[mi]] = early
                    continue
                width = d_back - d_front
                mid = 0.5 * (d_front + d_back)
                counted = False
                contact_reason = 0
                n1 = 0.0
                n2 = 0.0
                si1 = 0.0
                sj1 = 0.0
                si2 = 0.0
                sj2 = 0.0
                for mi in range(m0, m1):
                    k = slot_rot[mi]
                    if reason[p, k] != 0:
                        continue  # rejected by the early support bound
                    cs = rot_cos[k]
                    sn = rot_sin[k]
                    # support plane: lowest point of fingers and palm along the motion — the pre-grasp pose
                    # and the grasp pose with the fingers opened by the clearance c (the hand moves in open;
                    # with a tilted closing axis the lower finger is lowest at the grasp pose), and closed to
                    # the width.  Finger 1 moves by -c·ez as it opens, finger 2 by +c·ez: the lower one opens
                    # by as much as the desk allows, at most ``clear`` (both by the same c: one mechanism)
                    az = cs * uz + sn * wz
                    bz = sn * uz - cs * wz
                    psh = rot_shift[k]
                    pcz = pz - psh * az
                    aa = abs(az)
                    ab = abs(bz)
                    ae = abs(ez)
                    spread_f = L / 2 * aa + W / 2 * ab + T / 2 * ae
                    low = min(pcz + (d_front - T / 2) * ez - spread_f, pcz + (d_back + T / 2) * ez - spread_f)
                    # (and the jaw cannot open past its maximum: a grasp as wide as that has no clearance)
                    c_hi = min(clear, 0.5 * (max_open - width))
                    c_lo = 0.0
                    z1a = z2a = z1b = z2b = 0.0
                    for pose in range(2):
                        shift = -D_app if pose == 0 else 0.0
                        low = min(low, pcz + (shift - L / 2 - Pd / 2) * az + mid * ez - (Pd / 2 * aa + Pw / 2 * ab + Ph * ae))
                        z1 = pcz + shift * az + (d_front - T / 2) * ez - spread_f
                        z2 = pcz + shift * az + (d_back + T / 2) * ez - spread_f
                        if pose == 0:
                            z1a = z1
                            z2a = z2
                        else:
                            z1b = z1
                            z2b = z2
                        if ez > 1e-12:
                            c_hi = min(c_hi, (z1 - z_floor) / ez)
                            c_lo = max(c_lo, (z_floor - z2) / ez)
                        elif ez < -1e-12:
                            c_hi = min(c_hi, (z2 - z_floor) / -ez)
                            c_lo = max(c_lo, (z_floor - z1) / -ez)
                        else:
                            low = min(low, z1, z2)
                    if low < z_floor - 1e-9 or c_hi < max(c_lo, clear_min) - 1e-9:
                        reason[p, k] = 6
                        continue
                    if not counted:
                        # contact areas, once for both rotations
                        counted = True
                        n1all = 0.0
                        n2all = 0.0
                        # branch-free: weights times 0/1 tests
                        near = d_front + cd + dp
                        far = d_back - cd + dp
                        for n in range(nf):
                            f = f0 + n
                            wgt = fp_w[f]
                            lo = b_lo[n]
                            hi = b_hi[n]
                            t1 = wgt if lo <= near else 0.0
                            t2 = wgt if hi >= far else 0.0
                            n1all += t1
                            n2all += t2
                            f1 = t1 if b_f[n] <= lo + cd else 0.0
                            f2 = t2 if b_b[n] >= hi - cd else 0.0
                            n1 += f1
                            si1 += f1 * fp_i[f]
                            sj1 += f1 * fp_j[f]
                            n2 += f2
                            si2 += f2 * fp_i[f]
                            sj2 += f2 * fp_j[f]
                        if n1 < 0.5 * n1all or n2 < 0.5 * n2all:
                            contact_reason = 3
                        elif min(n1, n2) * va < min_area - 1e-15 or n1 == 0.0 or n2 == 0.0:
                            contact_reason = 4
                    if contact_reason != 0:
                        reason[p, k] = contact_reason
                        continue
                    # collision: columns behind the pads, under the palm's sweep, within its span
                    hit = False
                    lo_d = mid - Ph + dp
                    hi_d = mid + Ph + dp
                    for f in range(pm_ptr[k], pm_ptr[k + 1]):
                        c4 = 4 * (c0 + pm_lin[f])
                        if col[c4 + 1] >= lo_d and col[c4] <= hi_d:
                            hit = True
                            break
                    if hit:
                        reason[p, k] = 5
                        continue
                    cl = max(c_hi, 0.0)  # (c_hi may be a rounding under 0 where the closed finger touches the desk)
                    # the surface clearance: the palm's and the opened fingers' swept boxes against the voxels of the
                    # cells near them (the others are farther than the test asks; surface_gaps measures returned grasps)
                    if surf_clear >= 0.0:
                        if listed != g:
                            listed = g
                            for q in range(M):
                                c = c_all[q]
                                if stamp[c] != g:
                                    stamp[c] = g
                                    head[c] = -1
                                nxt[q] = head[c]
                                head[c] = q
                        ou, ow = np.floor(s_all[p] + _HALF) * v - psh * cs, np.floor(t_all[p] + _HALF) * v - psh * sn
                        if _too_close(sg_ptr[k], sg_ptr[k + 1], c0, g, sg_lin, sg_palm, col, head, stamp, nxt, s_all, t_all,
                                      d_all, v, cs, sn, ou, ow, dp + mid, width / 2 + cl, L, W, T, Pd, Pw, Ph, D_app, inflation,
                                      surf_clear):
                            reason[p, k] = 9
                            continue
                    reason[p, k] = 0
                    width_out[p, k] = width
                    clear_out[p, k] = cl
                    desk_out[p, k] = min(low, z1a - cl * ez, z2a + cl * ez, z1b - cl * ez, z2b + cl * ez) - z_support
                    s1_out[p, k] = n1 * va
                    s2_out[p, k] = n2 * va
                    a1 = si1 / n1 * v
                    b1 = sj1 / n1 * v
                    a2 = si2 / n2 * v
                    b2 = sj2 / n2 * v
                    c1_out[p, k, 0] = px + a1 * ux + b1 * wx + d_front * ex
                    c1_out[p, k, 1] = py + a1 * uy + b1 * wy + d_front * ey
                    c1_out[p, k, 2] = pz + a1 * uz + b1 * wz + d_front * ez
                    c2_out[p, k, 0] = px + a2 * ux + b2 * wx + d_back * ex
                    c2_out[p, k, 1] = py + a2 * uy + b2 * wy + d_back * ey
                    c2_out[p, k, 2] = pz + a2 * uz + b2 * wz + d_back * ez
                    o = d_front + width / 2
                    ax_ = cs * ux + sn * wx
                    ay_ = cs * uy + sn * wy
                    origin_out[p, k, 0] = px - psh * ax_ + o * ex
                    origin_out[p, k, 1] = py - psh * ay_ + o * ey
                    origin_out[p, k, 2] = pcz + o * ez

        # empty the columns this group used
        # (every voxel projects within r_cells - 2 of the centroid's cell, r_cells + H: rows and columns
        # H - 1 to H + 2 r_cells + 1 hold them all)
        _clear_square(col, map_side, H - 1, 2 * r_cells + 3)
