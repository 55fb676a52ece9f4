"""The closing frames and cell lists of the search: closing axes, their direction groups, the
levelled normals, and the footprint and palm-sweep cells of every hand rotation."""

from __future__ import annotations

import functools

import numpy as np

from voxgrasp.core.hand import HandConfig

__all__ = ["closing_basis", "level_normals", "group_axes", "cell_lists"]


def closing_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closing axis and the in-plane basis of rotation ξ = 0, per normal.

    Parameters
    ----------
    normals : ndarray, shape (M, 3)
        Outward unit normals at P1.

    Returns
    -------
    e : ndarray, shape (M, 3)
        Closing axis, ``-normal``.
    u : ndarray, shape (M, 3)
        Approach direction of ξ = 0: straight down (-z) projected onto the pad
        plane; the object-frame x axis projected, where the normal is vertical.
    w : ndarray, shape (M, 3)
        ``e × u``; the approach for rotation ξ is ``cos ξ u + sin ξ w``.
    """
    e = -np.asarray(normals, dtype=np.float64)
    down = np.array([0.0, 0.0, -1.0])
    g = down - (e @ down)[:, None] * e
    flat = np.linalg.norm(g, axis=1) < 1e-6
    if flat.any():
        x = np.array([1.0, 0.0, 0.0])
        g[flat] = x - (e[flat] @ x)[:, None] * e[flat]
    u = g / np.linalg.norm(g, axis=1, keepdims=True)
    w = np.cross(e, u)
    return e, u, w

@functools.lru_cache(maxsize=32)
def cell_lists(hand: HandConfig, v: float, K: int, H: int, shifts: tuple = (0.0,), sub: int = 8):
    """Rotations, their footprint slots and cell lists.

    Rotation ``r = i_shift * K + k`` turns the hand by ``2πk/K`` and moves the pad
    centre ``shifts[i_shift]`` back from P1 towards the palm.  Rotations whose pads
    cover the same rectangle (ξ and ξ + 180° when the pad is centred on P1) form
    one *slot* and share its column statistics.  Per slot: the footprint cells with
    their area weights; per rotation: the cells of the palm's sweep.

    Pure function of its (hashable) arguments, memoised.
    """
    L, W = hand.pad_length, hand.pad_width
    off = (np.arange(sub) + 0.5) / sub - 0.5
    oi, oj = (g.ravel() for g in np.meshgrid(off, off, indexing="ij"))
    hf = int(np.ceil((np.hypot(L, W) / 2 + max(shifts)) / v)) + 1  # the footprint lies within this many cells of P1
    fi = np.arange(-hf, hf + 1)
    FI, FJ = (g.ravel() for g in np.meshgrid(fi, fi, indexing="ij"))
    S = (FI[:, None] + oi[None]) * v  # sub-samples of every footprint cell
    T = (FJ[:, None] + oj[None]) * v
    idx = np.arange(-H, H + 1)
    I, J = (g.ravel() for g in np.meshgrid(idx, idx, indexing="ij"))
    rot_xi, rot_shift = [], []
    pm_ptr, pm_i, pm_j = [0], [], []
    for sh in shifts:
        for k in range(K):
            xi = 2 * np.pi * k / K
            c, s = np.cos(xi), np.sin(xi)
            rot_xi.append(xi)
            rot_shift.append(sh)
            ac = (I * c + J * s) * v + sh  # approach coordinate relative to the pad centre
            bc = (I * s - J * c) * v
            a_lo = -L / 2 - hand.palm_depth - hand.approach_distance
            palm = (ac < -L / 2 - 1e-12) & (ac >= a_lo) & (np.abs(bc) <= hand.palm_width / 2 + 1e-12)
            pm_i.append(I[palm]); pm_j.append(J[palm])
            pm_ptr.append(pm_ptr[-1] + int(palm.sum()))
    slots: list[list[int]] = []
    for si, sh in enumerate(shifts):
        if sh == 0.0 and K % 2 == 0:
            slots += [[si * K + k, si * K + k + K // 2] for k in range(K // 2)]
        else:
            slots += [[si * K + k] for k in range(K)]
    fp_ptr, fp_i, fp_j, fp_w = [0], [], [], []
    for members in slots:
        r = members[0]
        c, s = np.cos(rot_xi[r]), np.sin(rot_xi[r])
        alpha = S * c + T * s + rot_shift[r]
        beta = S * s - T * c
        weight = ((np.abs(alpha) <= L / 2 + 1e-12) & (np.abs(beta) <= W / 2 + 1e-12)).mean(axis=1)
        keep = weight > 0
        fp_i.append(FI[keep]); fp_j.append(FJ[keep]); fp_w.append(weight[keep])
        fp_ptr.append(fp_ptr[-1] + int(keep.sum()))
    cat = lambda xs, dt: np.ascontiguousarray(np.concatenate(xs), dtype=dt)  # noqa: E731
    slot_ptr = np.concatenate([[0], np.cumsum([len(m) for m in slots])]).astype(np.int64)
    out = (
        np.array(rot_xi, np.float64), np.array(rot_shift, np.float64), slot_ptr, np.array([r for m in slots for r in m], np.int64),
        np.array(fp_ptr, np.int64), cat(fp_i, np.int64), cat(fp_j, np.int64), cat(fp_w, np.float64),
        np.array(pm_ptr, np.int64), cat(pm_i, np.int64), cat(pm_j, np.int64),
    )
    for arr in out:
        arr.setflags(write=False)
    return out


def level_normals(normals: np.ndarray, max_deg: float) -> np.ndarray:
    """Drop the vertical component of the normals within ``max_deg`` of the horizontal plane.

    Parameters
    ----------
    normals : ndarray, shape (M, 3)
        Averaged surface normals (not necessarily unit: their length is kept).
    max_deg : float
        Degrees; 0 returns the normals unchanged.

    Returns
    -------
    ndarray, shape (M, 3)
    """
    n = np.array(normals, dtype=np.float64)
    if max_deg <= 0:
        return n
    h = np.hypot(n[:, 0], n[:, 1])
    sel = (h > 0) & (np.abs(n[:, 2]) <= np.tan(np.deg2rad(max_deg)) * h)
    length = np.linalg.norm(n[sel], axis=1)
    n[sel, :2] *= (length / h[sel])[:, None]
    n[sel, 2] = 0.0
    return n


def group_axes(normals: np.ndarray, bin_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Group surface voxels whose normals fall in the same direction bin.

    Bins are cells of a cube map: the dominant axis of the normal, its sign,
    and the two other components over the dominant one, rounded to steps of
    ``tan(bin_deg)`` (rounding, not flooring, keeps the bins symmetric under
    the object frame's 90° turns).

    Returns
    -------
    labels : ndarray, shape (M,), int
        Group of each voxel, numbered in order of first appearance.
    axes : ndarray, shape (G, 3)
        The mean normal of each group, normalised.
    """
    n = np.asarray(normals, float)
    dom = np.argmax(np.abs(n), axis=1)
    rows = np.arange(len(n))
    lead = n[rows, dom]
    q = np.tan(np.deg2rad(bin_deg)) if bin_deg > 0 else 0.0
    others = np.stack([n[rows, (dom + 1) % 3], n[rows, (dom + 2) % 3]], axis=1) / lead[:, None]
    if q > 0:
        bins = np.round(others / q).astype(np.int64)
    else:
        bins = np.arange(len(n))[:, None].repeat(2, axis=1)
    base = int(np.abs(bins).max()) * 2 + 1 if len(bins) else 1
    face = dom * 2 + (lead > 0)
    key = (face * base + (bins[:, 0] + base // 2)) * base + (bins[:, 1] + base // 2)
    _, first, labels = np.unique(key, return_index=True, return_inverse=True)
    # renumber groups in order of first appearance (deterministic, independent of key order)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    labels = rank[labels.ravel()]
    sums = np.stack([np.bincount(labels, weights=n[:, a], minlength=len(first)) for a in range(3)], axis=1)
    axes = sums / np.linalg.norm(sums, axis=1, keepdims=True)
    return labels, axes


@functools.lru_cache(maxsize=32)
def clearance_cells(hand: HandConfig, v: float, K: int, H: int, shifts: tuple, margin: float):
    """Per rotation, the cells whose surface voxels may lie within ``margin`` of the palm's or a finger's swept box.

    A voxel lies within half a cell of its cell's centre along each lateral axis, so every voxel within
    ``margin`` of a box's lateral footprint (the palm: approach coordinate from ``-L/2 - palm_depth -
    approach_distance`` to ``-L/2``, ``|b| <= palm_width/2``; a finger: from ``-L/2 - approach_distance`` to
    ``L/2``, ``|b| <= pad_width/2``) has its cell centre within ``margin`` plus half a cell diagonal of it, per
    axis; the cells kept are those, so a voxel outside them is farther than ``margin`` from every box and the
    surface-clearance test need not read it.  Rotations as :func:`cell_lists`; offsets in [-H, H] (the caller
    makes H large enough).  Returns ``(ptr, i, j, palm)``, int64, read-only; ``palm`` is 1 for the cells kept
    for the palm's box (the others' voxels are farther than ``margin`` from it: only the fingers' test reads them).
    A rotation's footprint cells (:func:`cell_lists`, its slot's) are left out unless kept for the palm: the pads
    close on the nearest and farthest voxel under the footprint, so its voxels all lie between the pad planes,
    where the fingers' test does not look.
    """
    L, W = hand.pad_length, hand.pad_width
    reach = margin + v * np.sqrt(0.5) + 1e-9
    idx = np.arange(-H, H + 1)
    I, J = (g.ravel() for g in np.meshgrid(idx, idx, indexing="ij"))
    _, _, slot_ptr, slot_rot, fp_ptr, fp_i, fp_j = cell_lists(hand, v, K, H, shifts)[:7]
    slot_of = np.empty(len(slot_rot), np.int64)
    for sl in range(len(slot_ptr) - 1):
        slot_of[slot_rot[slot_ptr[sl]:slot_ptr[sl + 1]]] = sl
    key = lambda i, j: (i + 4 * H) * (8 * H + 1) + (j + 4 * H)  # noqa: E731  (footprint offsets lie within [-4H, 4H])
    ptr, ci, cj, cp = [0], [], [], []
    for sh in shifts:
        for k in range(K):
            xi = 2 * np.pi * k / K
            c, s = np.cos(xi), np.sin(xi)
            ac = (I * c + J * s) * v + sh  # approach coordinate relative to the pad centre
            bc = np.abs(I * s - J * c) * v
            keep = (ac >= -L / 2 - hand.approach_distance - reach) & (ac <= L / 2 + reach) & (bc <= W / 2 + reach)
            palm = np.zeros_like(keep)
            if hand.palm_depth > 0:
                palm = ((ac >= -L / 2 - hand.palm_depth - hand.approach_distance - reach) & (ac <= -L / 2 + reach)
                        & (bc <= hand.palm_width / 2 + reach))
                keep |= palm
            sl = slot_of[len(ptr) - 1]
            footprint = key(fp_i[fp_ptr[sl]:fp_ptr[sl + 1]], fp_j[fp_ptr[sl]:fp_ptr[sl + 1]])
            keep &= palm | ~np.isin(key(I, J), footprint)
            ci.append(I[keep]); cj.append(J[keep]); cp.append(palm[keep])
            ptr.append(ptr[-1] + int(keep.sum()))
    out = (np.array(ptr, np.int64), np.ascontiguousarray(np.concatenate(ci), np.int64),
           np.ascontiguousarray(np.concatenate(cj), np.int64), np.ascontiguousarray(np.concatenate(cp), np.int64))
    for arr in out:
        arr.setflags(write=False)
    return out
