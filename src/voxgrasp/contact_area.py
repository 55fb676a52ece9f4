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
"""

from __future__ import annotations

import numpy as np

__all__ = ["f1_contact_area", "combine_contacts"]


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
