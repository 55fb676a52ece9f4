"""Surface gaps of chosen candidates: how far the palm and the finger backs stay outside the modelled surface.

The search computes a candidate's surface gap (:mod:`voxgrasp.core.search.kernel`, "Clearances") only when
``surface_clearance`` is a test: it costs one pass over every surface voxel per candidate, which doubled the
search on the paper's objects.  The grasps a plan returns still report their gap; this module computes it
for them, with the kernel's own function on the same closing-frame coordinates, so the figure is the one
the search would have given (tests/test_search_reference.py checks it against the reference search).
"""

from __future__ import annotations

import numpy as np

from voxgrasp.core.hand import HandConfig
from voxgrasp.core.search.candidates import Candidates
from voxgrasp.core.search.config import SearchConfig
from voxgrasp.core.search.kernel import _surface_gap
from voxgrasp.core.voxel_model import VoxelModel

__all__ = ["surface_gaps"]


def surface_gaps(model: VoxelModel, hand: HandConfig, config: SearchConfig, cand: Candidates, ps, ks) -> np.ndarray:
    """The surface gap of feasible candidates ``(ps[i], ks[i])``, m (inf where nothing lies behind a pad).

    Parameters
    ----------
    model : VoxelModel
        The model the candidates were searched on.
    hand, config : HandConfig, SearchConfig
        The search's hand and configuration.
    cand : Candidates
        The search's result.
    ps, ks : array_like of int, shape (n,)
        Surface voxel and rotation indices of feasible candidates.

    Returns
    -------
    ndarray, shape (n,)
        ``Candidates.surface_gap`` as the search defines it: the smallest distance of the palm's swept box and
        of each opened finger's swept box to the surface positions, less the surface inflation.
    """
    ps = np.atleast_1d(np.asarray(ps, dtype=np.int64))
    ks = np.atleast_1d(np.asarray(ks, dtype=np.int64))
    v = float(model.voxel_size)
    positions = np.asarray(model.surface_points if config.positions == "means" else model.surface_centres, dtype=np.float64)
    inflation = float(config.surface_inflation(v))
    T = hand.finger_thickness
    out = np.full(len(ps), np.nan)
    projected: dict[bytes, tuple] = {}
    for i, (p, k) in enumerate(zip(ps, ks)):
        if cand.reason[p, k] != 0:
            continue
        e, u, w = cand.axes[p, 0], cand.axes[p, 1], cand.axes[p, 2]
        key = cand.axes[p].tobytes()
        if key not in projected:  # voxels of one closing axis share the projection
            projected[key] = (np.ascontiguousarray(positions @ u / v), np.ascontiguousarray(positions @ w / v),
                              np.ascontiguousarray(positions @ e))
        s_all, t_all, d_all = projected[key]
        origin = cand.origin[p, k]
        out[i] = _surface_gap(s_all, t_all, d_all, v, float(np.cos(cand.xi[k])), float(np.sin(cand.xi[k])),
                              float(origin @ u), float(origin @ w), float(origin @ e), float(cand.width[p, k]),
                              float(cand.clearance[p, k]), hand.pad_length, hand.pad_width, T, hand.palm_depth,
                              hand.palm_width, hand.max_opening / 2 + T, hand.approach_distance) - inflation
    return out
