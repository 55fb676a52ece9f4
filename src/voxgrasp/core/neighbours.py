"""Exact k-nearest-neighbour covariances on a uniform grid (for normal estimation).

Why not a KD-tree.  ``scipy.spatial.cKDTree.query(k=16)`` takes about 5 µs per
point on this project's machines (1,000,000 points: 5–10 s on one core, about
half that on two), which alone is several times the budget for turning a
million raw points into a voxel model.  Scanned clouds are nearly uniform at
the scale of a neighbourhood, so a grid whose cells hold about as many points
as a neighbourhood finds the same neighbours at a fraction of the cost.

Method
------
Points are bucketed into cubic cells of edge ``h`` and sorted by cell (x
major, z minor); a table over the (x, y) columns gives each column's cells,
so the cells of a 3 × 3 × 3 block are 9 contiguous runs of the sorted array.
A point in cell ``c`` is at least ``reach`` (its distance to the faces of the
block ``c - 1 … c + 1``, or infinity across the grid's border) from every
point outside that block.  Per cell, the block's points are copied once; each
of the cell's points keeps those nearer than ``reach`` and than the previous
point's k-th neighbour distance plus the step between the two (by the
triangle inequality at least k points lie that near) and selects the k
nearest of them.  When fewer than k are kept the neighbourhood reaches out of
the block (sparse regions, outliers), and shells of cells are scanned outward
instead until the k-th neighbour is nearer than the scanned block's faces.
The result is exact for any ``h``; ``h`` only sets the speed, and is chosen
from a strided sample of the cloud so that a point shares its cell with about
``0.3 k`` others.

Each neighbourhood is reduced at once to its covariance (six numbers), so no
``(N, k)`` index array is ever formed.  The kernel runs in numba with the GIL
released; ``workers`` threads share the cells.

This module imports numba at import time; import it only where normals are
estimated.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

__all__ = ["knn_covariances", "resolve_workers", "grid_cell_size"]

_MAX_CELLS_PER_AXIS = 1 << 20  # keeps the linear cell key inside int64


def resolve_workers(workers: int) -> int:
    """Threads to use: ``workers`` if positive, all usable cores for ``-1``.

    Raises
    ------
    ValueError
        For 0 or values below -1 (callers turn it into a ``VoxgraspError``).
    """
    if workers == -1:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # pragma: no cover - not Linux
            return max(1, os.cpu_count() or 1)
    if workers >= 1:
        return int(workers)
    raise ValueError(f"workers must be -1 (all cores) or a positive integer, got {workers}")


def grid_cell_size(points: np.ndarray, k: int, *, per_cell: float = 0.3, sample: int = 65_536, bounds=None) -> float:
    """Cell edge (metres) at which a cell holds about ``per_cell * k`` points.

    Measured on a strided sample of at most ``sample`` points: the mean number
    of *other* points sharing a point's cell, scaled by the sampling stride,
    grows as ``h**d`` (``d`` = 2 on a surface, 3 in a volume); ``d`` is
    measured between two trial sizes and the size solved for.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        Metres.
    k : int
        Neighbourhood size.
    bounds : (lo, hi), optional
        The points' per-axis minimum and maximum, if known (:func:`_bounds`).

    Returns
    -------
    h : float
        Positive, and at least ``extent / 2**20`` so that cell keys fit in
        int64.  Any value gives exact neighbours; this one makes them fast.
    """
    n = len(points)
    if n == 0:
        raise ValueError("no points")
    lo, hi = bounds if bounds is not None else _bounds(np.ascontiguousarray(points, dtype=np.float64))
    extent = float((hi - lo).max())
    if extent <= 0.0:
        return 1.0  # all points coincide: one cell
    h_min = extent / (_MAX_CELLS_PER_AXIS - 2)
    stride = max(1, n // sample)
    sub = points[::stride]
    target = per_cell * k

    def others(h: float) -> float:
        cell = np.floor((sub - lo) / h).astype(np.int64)
        dims = cell.max(axis=0) + 1
        key = np.sort((cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2])
        counts = np.diff(np.flatnonzero(np.r_[True, key[1:] != key[:-1], True]))
        return (float((counts.astype(np.float64) ** 2).sum()) / len(sub) - 1.0) * stride

    h = max(extent / np.sqrt(n), h_min)  # the spacing of n points on a square of side `extent`
    o = others(h)
    for _ in range(60):  # find a trial size where the count is measurable (not all cells singletons)
        if o > 0.0 or h >= extent:
            break
        h *= 2.0
        o = others(h)
    for _ in range(3):
        if o <= 0.0:
            break
        h2 = h * 2.0 if o < target else h / 2.0
        o2 = others(max(h2, h_min))
        if o2 <= 0.0 or o2 == o:
            d = 2.0
        else:
            d = float(np.clip(np.log(o2 / o) / np.log(h2 / h), 1.0, 3.0))
        h_new = h * (target / o) ** (1.0 / d)
        if abs(np.log(h_new / h)) < 0.1:
            h = h_new
            break
        h = max(h_new, h_min)
        o = others(h)
    return float(min(max(h, h_min), extent))


@numba.njit(cache=True, nogil=True)
def _bounds(points):
    """Per-axis minimum and maximum of (N, 3) points in one pass (numpy's axis-0 reductions stride over rows)."""
    lo = points[0].copy()
    hi = points[0].copy()
    for i in range(1, points.shape[0]):
        for a in range(3):
            x = points[i, a]
            if x < lo[a]:
                lo[a] = x
            if x > hi[a]:
                hi[a] = x
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _cell_keys(points, lo, h):
    """Each point's cell ``floor((p - lo) / h)`` (clipped to the last cell) as one int64 key, x major, and the dims."""
    n = points.shape[0]
    cell = np.empty((n, 3), np.int64)
    dims = np.zeros(3, np.int64)
    for i in range(n):
        for a in range(3):
            c = np.int64(np.floor((points[i, a] - lo[a]) / h))
            cell[i, a] = c
            if c + 1 > dims[a]:
                dims[a] = c + 1
    key = np.empty(n, np.int64)
    for i in range(n):
        cx = min(cell[i, 0], dims[0] - 1)
        cy = min(cell[i, 1], dims[1] - 1)
        cz = min(cell[i, 2], dims[2] - 1)
        key[i] = (cx * dims[1] + cy) * dims[2] + cz
    return key, dims


@numba.njit(cache=True, nogil=True)
def _stable_argsort(key):
    """``np.argsort(key, kind="stable")`` of non-negative int64 keys: a least-significant-digit radix sort, 16 bits
    a pass, as many passes as the largest key needs (two for a million cells; numpy sorts int64 by comparison)."""
    n = key.shape[0]
    order = np.arange(n)
    if n == 0:
        return order
    top = key.max()
    tmp = np.empty(n, np.int64)
    count = np.empty(65537, np.int64)
    shift = 0
    while shift == 0 or (shift < 64 and (top >> shift) > 0):
        count[:] = 0
        for i in range(n):
            count[((key[order[i]] >> shift) & 0xFFFF) + 1] += 1
        for d in range(65536):
            count[d + 1] += count[d]
        for i in range(n):
            j = order[i]
            d = (key[j] >> shift) & 0xFFFF
            tmp[count[d]] = j
            count[d] += 1
        order, tmp = tmp, order
        shift += 16
    return order


@numba.njit(cache=True, nogil=True)
def _take_rows(a, order):
    """``a[order]`` for an (N, C) array (numpy's row gather is several times slower on 3-column rows)."""
    out = np.empty((order.shape[0], a.shape[1]), a.dtype)
    for j in range(order.shape[0]):
        for c in range(a.shape[1]):
            out[j, c] = a[order[j], c]
    return out


@numba.njit(cache=True, nogil=True)
def _put_rows(a, order):
    """``out[order] = a`` for an (N, C) array."""
    out = np.empty_like(a)
    for j in range(order.shape[0]):
        for c in range(a.shape[1]):
            out[order[j], c] = a[j, c]
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _lower_bound(a, lo, hi, x):
    """First index i in ``[lo, hi)`` with ``a[i] >= x`` (``a`` sorted; ``hi`` if none)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, nogil=True, inline="always")
def _gap(q, a, b):
    """Distance from ``q`` to the interval ``[a, b]`` (0 inside)."""
    if q < a:
        return a - q
    if q > b:
        return q - b
    return 0.0


@numba.njit(cache=True, nogil=True)
def _scan_column(ps, zkeys, cell_start, col_lo, col_hi, z0, z1, zmin, h, gxy2, qx, qy, qz, k, cap2, nbest, bestd, besti):
    """Offer the points of one column's cells ``z0 … z1`` to the k-best lists; return the new count.

    Only points closer than ``sqrt(cap2)`` (and than the current k-th
    neighbour) are kept; cells whose box is farther are skipped.
    """
    u = _lower_bound(zkeys, col_lo, col_hi, z0)
    while u < col_hi and zkeys[u] <= z1:
        gz = _gap(qz, zmin + zkeys[u] * h, zmin + (zkeys[u] + 1) * h)
        limit = bestd[k - 1] if nbest == k else cap2
        if gxy2 + gz * gz >= limit:
            u += 1
            continue
        for j in range(cell_start[u], cell_start[u + 1]):
            ex = ps[j, 0] - qx
            ey = ps[j, 1] - qy
            ez = ps[j, 2] - qz
            d = ex * ex + ey * ey + ez * ez
            if nbest < k:
                if d >= cap2:
                    continue
                m = nbest
                nbest += 1
            elif d < bestd[k - 1]:
                m = k - 1
            else:
                continue
            while m > 0 and bestd[m - 1] > d:
                bestd[m] = bestd[m - 1]
                besti[m] = besti[m - 1]
                m -= 1
            bestd[m] = d
            besti[m] = j
        u += 1
    return nbest


@numba.njit(cache=True, nogil=True)
def _select(a, idx, n, k):
    """Reorder ``a[:n]`` (and ``idx`` alike) so that ``a[:k]`` are its k smallest; return the k-th smallest.

    Wirth's selection: expected O(n).
    """
    t = k - 1
    lo = 0
    hi = n - 1
    while lo < hi:
        x = a[t]
        i = lo
        j = hi
        while True:
            while a[i] < x:
                i += 1
            while x < a[j]:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                idx[i], idx[j] = idx[j], idx[i]
                i += 1
                j -= 1
            if i > j:
                break
        if j < t:
            lo = i
        if t < i:
            hi = j
    return a[t]


@numba.njit(cache=True, nogil=True)
def _shell_search(ps, zkeys, cell_start, col_start, dims, lo, h, cx, cy, cz, qx, qy, qz, k, bestd, besti):
    """The k nearest neighbours by scanning shells of cells outward; returns their count (k)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    nbest = 0
    r = 0
    while True:
        # the shell of cells at Chebyshev distance r from the query's cell
        for ix in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
            gx = _gap(qx, lo[0] + ix * h, lo[0] + (ix + 1) * h)
            for iy in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                gy = _gap(qy, lo[1] + iy * h, lo[1] + (iy + 1) * h)
                gxy2 = gx * gx + gy * gy
                if nbest == k and gxy2 >= bestd[k - 1]:
                    continue
                col = ix * ny + iy
                a = col_start[col]
                b = col_start[col + 1]
                if a == b:
                    continue
                if abs(ix - cx) == r or abs(iy - cy) == r:
                    nbest = _scan_column(ps, zkeys, cell_start, a, b, cz - r, cz + r, lo[2], h, gxy2,
                                         qx, qy, qz, k, np.inf, nbest, bestd, besti)
                else:  # inner column: only its two end cells are new
                    nbest = _scan_column(ps, zkeys, cell_start, a, b, cz - r, cz - r, lo[2], h, gxy2,
                                         qx, qy, qz, k, np.inf, nbest, bestd, besti)
                    nbest = _scan_column(ps, zkeys, cell_start, a, b, cz + r, cz + r, lo[2], h, gxy2,
                                         qx, qy, qz, k, np.inf, nbest, bestd, besti)
        # every point outside the block c - r ... c + r is at least `reach` away
        reach = np.inf
        if cx - r > 0:
            reach = min(reach, qx - (lo[0] + (cx - r) * h))
        if cx + r < nx - 1:
            reach = min(reach, lo[0] + (cx + r + 1) * h - qx)
        if cy - r > 0:
            reach = min(reach, qy - (lo[1] + (cy - r) * h))
        if cy + r < ny - 1:
            reach = min(reach, lo[1] + (cy + r + 1) * h - qy)
        if cz - r > 0:
            reach = min(reach, qz - (lo[2] + (cz - r) * h))
        if cz + r < nz - 1:
            reach = min(reach, lo[2] + (cz + r + 1) * h - qz)
        if reach == np.inf or (nbest == k and bestd[k - 1] <= reach * reach):
            return nbest
        r += 1


@numba.njit(cache=True, nogil=True)
def _covariances(ps, cell_xy, zkeys, cell_start, col_start, dims, lo, h, k, u0, u1, out):
    """Neighbourhood covariances of the points of cells ``u0 … u1 - 1`` (sorted order) into ``out``.

    Cells are numbered in sorted order; ``cell_xy[u]`` is cell u's column
    ``ix * Dy + iy``, ``zkeys[u]`` its ``iz``; ``col_start[c] … col_start[c + 1]``
    are the cells of column c.  ``out[j]`` = (xx, yy, zz, xy, xz, yz) of the k
    nearest neighbours of ``ps[j]`` (itself included) about their mean,
    summed (not divided by k).

    Per cell, the points of its 3 × 3 × 3 block are copied once into local
    buffers.  Each query of the cell keeps the block points nearer than both
    ``reach`` (the distance to the block's outside: every nearer point is in
    the block) and ``prev + |q - q_prev|`` (the previous query's k-th
    neighbour distance plus the step between them: by the triangle
    inequality at least k points lie that near), and selects the k nearest
    of those.  When fewer than k are kept, the neighbours reach outside the
    block and shells of cells are scanned outward instead.
    """
    bestd = np.empty(k)
    besti = np.empty(k, np.int64)
    room = 4096
    bx = np.empty(room)
    by = np.empty(room)
    bz = np.empty(room)
    bj = np.empty(room, np.int64)
    fd = np.empty(room)
    ft = np.empty(room, np.int64)
    nx, ny, nz = dims[0], dims[1], dims[2]
    px = py = pz = 0.0
    prev = -1.0  # k-th neighbour distance of the previous query (-1: none yet)
    for u in range(u0, u1):
        c = cell_xy[u]
        cx = c // ny
        cy = c % ny
        cz = zkeys[u]
        nb = 0  # the block's points, copied
        for ix in range(max(cx - 1, 0), min(cx + 1, nx - 1) + 1):
            for iy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
                col = ix * ny + iy
                a = col_start[col]
                b = col_start[col + 1]
                s0 = cell_start[_lower_bound(zkeys, a, b, cz - 1)]
                s1 = cell_start[_lower_bound(zkeys, a, b, cz + 2)]
                if nb + (s1 - s0) > room:
                    room = 2 * (nb + (s1 - s0))
                    bx2 = np.empty(room)
                    by2 = np.empty(room)
                    bz2 = np.empty(room)
                    bj2 = np.empty(room, np.int64)
                    bx2[:nb] = bx[:nb]
                    by2[:nb] = by[:nb]
                    bz2[:nb] = bz[:nb]
                    bj2[:nb] = bj[:nb]
                    bx, by, bz, bj = bx2, by2, bz2, bj2
                    fd = np.empty(room)
                    ft = np.empty(room, np.int64)
                for j in range(s0, s1):
                    bx[nb] = ps[j, 0]
                    by[nb] = ps[j, 1]
                    bz[nb] = ps[j, 2]
                    bj[nb] = j
                    nb += 1
        # the block's faces; a face on the grid's border has nothing beyond it
        x0 = lo[0] + (cx - 1) * h if cx - 1 > 0 else -np.inf
        x1 = lo[0] + (cx + 2) * h if cx + 1 < nx - 1 else np.inf
        y0 = lo[1] + (cy - 1) * h if cy - 1 > 0 else -np.inf
        y1 = lo[1] + (cy + 2) * h if cy + 1 < ny - 1 else np.inf
        z0 = lo[2] + (cz - 1) * h if cz - 1 > 0 else -np.inf
        z1 = lo[2] + (cz + 2) * h if cz + 1 < nz - 1 else np.inf
        for j in range(cell_start[u], cell_start[u + 1]):
            qx, qy, qz = ps[j, 0], ps[j, 1], ps[j, 2]
            reach = min(qx - x0, x1 - qx, qy - y0, y1 - qy, qz - z0, z1 - qz)
            t2 = reach * reach
            if prev >= 0.0:
                cap = prev + np.sqrt((qx - px) ** 2 + (qy - py) ** 2 + (qz - pz) ** 2)
                t2 = min(t2, cap * cap * (1.0 + 1e-9) + 1e-300)
            kept = 0
            for t in range(nb):
                ex = bx[t] - qx
                ey = by[t] - qy
                ez = bz[t] - qz
                d = ex * ex + ey * ey + ez * ez
                fd[kept] = d  # written always, kept only if near: no branch in the loop
                ft[kept] = t
                kept += 1 if d < t2 else 0
            if kept >= k:
                kth = _select(fd, ft, kept, k)
                for m in range(k):
                    besti[m] = bj[ft[m]]
                n_nb = k
            else:  # the k nearest reach outside the block
                n_nb = _shell_search(ps, zkeys, cell_start, col_start, dims, lo, h, cx, cy, cz, qx, qy, qz, k, bestd, besti)
                kth = bestd[n_nb - 1]
            px, py, pz = qx, qy, qz
            prev = np.sqrt(kth)
            mx = 0.0
            my = 0.0
            mz = 0.0
            for m in range(n_nb):
                i = besti[m]
                mx += ps[i, 0]
                my += ps[i, 1]
                mz += ps[i, 2]
            mx /= n_nb
            my /= n_nb
            mz /= n_nb
            sxx = 0.0
            syy = 0.0
            szz = 0.0
            sxy = 0.0
            sxz = 0.0
            syz = 0.0
            for m in range(n_nb):
                i = besti[m]
                ex = ps[i, 0] - mx
                ey = ps[i, 1] - my
                ez = ps[i, 2] - mz
                sxx += ex * ex
                syy += ey * ey
                szz += ez * ez
                sxy += ex * ey
                sxz += ex * ez
                syz += ey * ez
            out[j, 0] = sxx
            out[j, 1] = syy
            out[j, 2] = szz
            out[j, 3] = sxy
            out[j, 4] = sxz
            out[j, 5] = syz


def knn_covariances(points: np.ndarray, k: int, *, workers: int = -1, cell_size: float | None = None) -> np.ndarray:
    """Covariance of every point's k nearest neighbours (the point included).

    Parameters
    ----------
    points : ndarray, shape (N, 3), float64
        Metres; finite.
    k : int
        Neighbourhood size, ``1 <= k <= N``.
    workers : int, default -1
        Threads (-1: all usable cores).
    cell_size : float, optional
        Grid cell edge, metres (default :func:`grid_cell_size`); changes the
        speed only, never the result.

    Returns
    -------
    cov : ndarray, shape (N, 6)
        ``(xx, yy, zz, xy, xz, yz)`` of the neighbours' offsets from their mean,
        summed over the neighbours, m².
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    n = len(points)
    threads = resolve_workers(workers)
    lo, hi = _bounds(points)
    h = float(cell_size) if cell_size is not None else grid_cell_size(points, k, bounds=(lo, hi))
    span = hi - lo
    extent = float(span.max())
    # the column table has Dx * Dy entries: keep it within a few per point
    h = max(h, extent / (_MAX_CELLS_PER_AXIS - 2), float(np.sqrt(span[0] * span[1] / (4.0 * n + 1e6))), 1e-300)
    key, dims = _cell_keys(points, lo, h)
    order = _stable_argsort(key)
    skey = key[order]
    ps = _take_rows(points, order)
    first = np.flatnonzero(np.diff(skey)) + 1
    ukeys = np.concatenate([skey[:1], skey[first]])
    cell_start = np.concatenate([[0], first, [n]]).astype(np.int64)
    cell_xy = ukeys // dims[2]
    zkeys = ukeys - cell_xy * dims[2]
    col_start = np.searchsorted(cell_xy, np.arange(dims[0] * dims[1] + 1)).astype(np.int64)
    cov_sorted = np.empty((n, 6))
    m = len(ukeys)
    args = (ps, cell_xy, zkeys, cell_start, col_start, dims, lo, h, int(k))
    if threads == 1 or n < 20_000:
        _covariances(*args, 0, m, cov_sorted)
    else:
        # chunks of about equal point counts, several per thread for balance
        bounds = np.searchsorted(cell_start, np.linspace(0, n, 4 * threads + 1)[1:-1])
        edges = np.unique(np.concatenate([[0], bounds, [m]]))
        with ThreadPoolExecutor(threads) as pool:
            jobs = [pool.submit(_covariances, *args, int(a), int(b), cov_sorted) for a, b in zip(edges[:-1], edges[1:])]
            for job in jobs:
                job.result()
    return _put_rows(cov_sorted, order)
