"""F1, the contact-area term (paper eq. 2).

    F1 = 1              if S ≥ S0
         exp(S0 / S)    if 0 < S < S0
         ∞              if S = 0

S is the contact area of a grasp: the number of voxels the finger pads cover
times the voxel face area.  A grasp has two contacts, S1 (finger 1, on P1)
and S2 (finger 2, on the counter side); voxgrasp takes **S = min(S1, S2)**:
both pads press with the same force, so the grasp resists slip and twist only
as well as its smaller patch does, and a large patch on one side cannot make
up for a point contact on the other.

F6 (:func:`f6_tip_margin`, not the paper's; off unless its weight is set) is
about where a contact sits on the pad rather than how large it is: a patch
at the very fingertip is lost to a few millimetres of error in the model or
the hand's position.
"""

from __future__ import annotations

import numpy as np

from .errors import VoxgraspError

__all__ = ["f1_contact_area", "combine_contacts", "f6_tip_margin"]


def combine_contacts(s1: np.ndarray, s2: np.ndarray) -> np.ndarray:
    """The grasp's contact area from the two pads' areas: their minimum."""
    return np.minimum(s1, s2)


def f1_contact_area(s: np.ndarray, s0: float, *, continuous: bool = False) -> np.ndarray:
    """Eq. 2 of the paper.

    Parameters
    ----------
    s : array_like
        Contact area(s), m² (or any unit, the same as ``s0``).
    s0 : float
        Threshold area above which contact is "enough".
    continuous : bool
        ``False`` (the paper): F1 = exp(S0/S) below S0, 1 from S0 on — a jump from e to 1 at S0.
        ``True``: F1 = exp(S0/S − 1) below S0, which meets 1 at S0; the same order among the
        grasps below S0, without the jump.  Not the paper's; see
        :class:`~voxgrasp.objective.ObjectiveConfig` ``f1_at_cap``.

    Returns
    -------
    ndarray
        F1 ≥ 1, ``inf`` where ``s == 0``.
    """
    s = np.asarray(s, dtype=np.float64)
    offset = 1.0 if continuous else 0.0
    with np.errstate(divide="ignore", over="ignore"):
        out = np.where(s >= s0, 1.0, np.exp(s0 / np.where(s > 0, s, 1.0) - offset))
    return np.where(s > 0, out, np.inf)


def f6_tip_margin(c1: np.ndarray, c2: np.ndarray, origin: np.ndarray, approach: np.ndarray, *, pad_length: float,
                  margin: float) -> np.ndarray:
    """F6 = exp(max(0, 1 − m / margin)) for many grasps, m the contacts' distance from the fingertips.

    m is measured along the approach axis from the fingertip edge of the pads (``pad_length / 2``
    ahead of the hand's origin, which lies midway along the pads) back to the contact patch centre
    nearer that edge.  F6 is 1 where both patch centres sit at least ``margin`` inside the pads and
    rises to e for a patch centred on the fingertip edge; in the log form ``w6 ln F6`` is the hinge
    ``w6 · max(0, 1 − m / margin)``.  Why: a contact at the fingertip is held by the last millimetres
    of the pad, and an error of the model (the paper's shape error is 5–10 mm) or of the hand's
    position moves it off the pad; the pad shifts of :class:`~voxgrasp.grasp_search.SearchConfig` put
    P1 up to 2.5 mm from the fingertip, which objects lower than the pad need, but which on others
    competes with contacts further in.

    Parameters
    ----------
    c1, c2 : ndarray, shape (N, 3)
        Centres of the two contact patches, metres, object frame.
    origin : ndarray, shape (N, 3)
        Hand-frame origins (midway between the pads, midway along them), metres, object frame.
    approach : ndarray, shape (N, 3)
        Unit approach axes (hand x, towards the fingertips), object frame.
    pad_length : float
        Pad length along the approach, metres.
    margin : float
        Distance from the fingertip at which F6 reaches 1, metres (> 0).

    Returns
    -------
    ndarray, shape (N,)
        F6 in [1, e]; rigid motions of the whole scene leave it unchanged.
    """
    if not (margin > 0 and pad_length > 0):
        raise VoxgraspError(f"the F6 tip margin and the pad length must be positive lengths in metres, got {margin!r}, {pad_length!r}")
    o = np.asarray(origin, dtype=np.float64).reshape(-1, 3)
    a = np.asarray(approach, dtype=np.float64).reshape(-1, 3)
    ahead = np.maximum(((np.asarray(c1, dtype=np.float64).reshape(-1, 3) - o) * a).sum(axis=1),
                       ((np.asarray(c2, dtype=np.float64).reshape(-1, 3) - o) * a).sum(axis=1))
    m = np.clip(pad_length / 2 - ahead, 0.0, None)
    return np.exp(np.maximum(0.0, 1.0 - m / margin))
