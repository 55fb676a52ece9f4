"""Every (P1, ξ) candidate of a search, feasible or not, as arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxgrasp.core.search.config import REASON_KEYS

__all__ = ["Candidates"]


@dataclass(frozen=True, eq=False)
class Candidates:
    """Every (P1, ξ) candidate of a search, feasible or not.

    All arrays have shape (M, K): M surface voxels × K rotations (vectors add
    a trailing 3).

    Attributes
    ----------
    reason : ndarray of int8
        0 feasible, else a key of :data:`REASONS`.
    width : ndarray
        Opening width between the pad surfaces, m (NaN where not computed).
    s1, s2 : ndarray
        Contact areas of pad 1 and pad 2, m².
    c1, c2 : ndarray, shape (M, K, 3)
        Centres of the contact patches, m, object frame.
    axes : ndarray, shape (M, 3, 3)
        Per surface voxel, rows: the closing axis ``e`` and the in-plane
        basis ``u``, ``w`` of its direction bin (see :func:`closing_basis`).
    origin : ndarray, shape (M, K, 3)
        Grasp centres (hand-frame origins), m; NaN where infeasible.
    xi : ndarray, shape (K,)
        The rotation of each candidate column about P1's normal, radians.
    shift : ndarray, shape (K,)
        How far each column's pad centre is moved back from P1 towards the palm, m.
    support_z : float
        Support plane used, m.
    seconds : float
        Wall time of the search.
    clearance : ndarray
        How far each finger opens beyond ``width`` as the hand moves in, m (NaN where infeasible):
        the hand's ``approach_clearance``, or less where the lower finger would otherwise go below
        the support plane (down to ``SearchConfig.min_clearance``).
    desk_gap : ndarray
        The hand's lowest point above the support plane along the approach, m (NaN where infeasible).
    surface_gap : ndarray
        The palm's and the finger backs' least distance outside the modelled surface along the approach, m:
        NaN from the search (which decides ``SearchConfig.surface_clearance`` from the voxels near the hand
        only), filled by the reference search; :func:`voxgrasp.core.search.surface_gap.surface_gaps` measures
        it for chosen candidates, and the planner's grasps report it.
    """

    reason: np.ndarray
    width: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    axes: np.ndarray
    origin: np.ndarray
    xi: np.ndarray
    shift: np.ndarray
    support_z: float
    seconds: float
    clearance: np.ndarray
    desk_gap: np.ndarray
    surface_gap: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        """Boolean mask (M, K) of feasible candidates."""
        return self.reason == 0

    def hand2obj(self, p, k) -> np.ndarray:
        """Hand poses of candidates ``(p, k)`` (integers or index arrays), shape (..., 4, 4).

        Columns: approach, closing, third axis, origin (see :mod:`voxgrasp.core.hand`).
        """
        p, k = np.broadcast_arrays(np.asarray(p), np.asarray(k))
        e, u, w = self.axes[p, 0], self.axes[p, 1], self.axes[p, 2]
        xi = self.xi[k][..., None]
        a = np.cos(xi) * u + np.sin(xi) * w
        T = np.zeros(p.shape + (4, 4))
        T[..., :3, 0] = a
        T[..., :3, 1] = e
        T[..., :3, 2] = np.cross(a, e)
        T[..., :3, 3] = self.origin[p, k]
        T[..., 3, 3] = 1.0
        return T

    def counts_by_reason(self) -> dict[str, int]:
        """How many candidates ended with each reason (feasible included)."""
        codes, counts = np.unique(self.reason, return_counts=True)
        return {REASON_KEYS[int(c)]: int(n) for c, n in zip(codes, counts)}
