"""The objective F (paper eq. 1): a weighted sum of the four terms, lowest is best.

    F = w1·F1 + w2·F2 + w3·F3 + w4·F4

F1 (contact area, :mod:`voxgrasp.core.scoring.contact_area`) and F2 (gravity balance,
:mod:`voxgrasp.core.scoring.gravity_balance`) are computed by the grasp search; F3
(manipulability) and F4 (base motion) come with the robot model and are 0
until then.  A term whose weight is 0 is left out, so an infinite value of an
unused term does not make F infinite.

Default weights.  The paper gives none.  F2 grows with the square of the
offset along a long object (the box: 1.4 at 5 mm off centre, 4 at 20 mm)
while F1 only leaves 1 when the contact shrinks; ``w2 = 0.1`` makes a full
contact worth more than a few millimetres of balance, which is what the
paper's Fig. 8 shows (the best grasp of the hollow box lies beside the
hollow, not over it), while the balance still decides among full contacts
(Fig. 7: the centre of the plain box).  ``s0_fraction = 0.8`` sets S0 to 80 % of the
pad area: the contact is "enough" when the pad is covered but for its rim
(the voxels along a box's edges have averaged normals that face neither
face, so a pad on a 60 mm face never counts the full 60 mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["ObjectiveConfig", "objective"]


@dataclass(frozen=True)
class ObjectiveConfig:
    """Weights of eq. 1 and the F1 threshold.

    Attributes
    ----------
    w1, w2, w3, w4 : float
        Weights of F1 (contact area), F2 (gravity balance), F3 (manipulability), F4 (base motion).
    w5 : float
        Weight of F5 = 1 + d / ``axis_scale``, d the distance of the centre of mass from the grasp
        axis (:func:`voxgrasp.core.scoring.gravity_balance.f5_axis_distance`).  0 (the default, the paper's eq. 1):
        F5 is not computed.  Not the paper's; an option.
    axis_scale : float
        F5's length scale L, metres (F5 = 2 at d = L).
    w6 : float
        Weight of F6 = 1 + m g h sin β / ((2/3) μ N (a1 + a2)), gravity's torque about the grasp axis against the
        pads' torsional friction (:mod:`voxgrasp.core.scoring.torsion`).  0 (the default): F6 is not computed.
        Not the paper's; an option.
    density : float
        F6's prior on the object's density, kg/m³: its mass is this times the volumetric model's solid volume.
    friction : float
        F6's prior on the friction coefficient between pads and object.
    squeeze_force : float
        F6's prior on each pad's normal force, N.
    s0_fraction : float
        S0 of eq. 2 as a fraction of the pad area.
    s0_mode : str
        ``"pad"`` (the paper): S0 = ``s0_fraction`` × pad area.  ``"achievable"``: the smaller of that
        and the largest contact any feasible candidate of this object has.  On an object thinner than the pad (a fork's handle, a clamp's jaw) no contact
        reaches the pad-based S0, F1 = exp(S0/S) then grows so steeply with a voxel more or less of
        contact that it alone decides, and the grasp lands far from the centre of mass; with the
        achievable S0 the best contacts the object offers count as enough and F2 ranks among them.
        Where a full pad contact exists (every paper object) the two are the same.  Not the paper's; an option.
    form : str
        ``"sum"``: eq. 1 as written.  ``"log"``: F1 and F2 (and F5) enter as ``w1 ln F1 + w2 ln F2``
        (F3, F4 as in eq. 1).  Both F1 and F2 are ≥ 1, so their logarithms are ≥ 0, and the
        order among grasps with full contact (F1 = 1) is that of F2, as in eq. 1.  Where the
        contact is small, eq. 2's exp(S0/S) grows so fast that no gravity balance can change the
        order in the sum; in the log form a badly balanced grasp (F2 = 100: ln 4.6) no longer
        wins over a balanced one with a slightly smaller contact.  Not the paper's; an option.
    f1_at_cap : str
        How F1 meets S0 where ``s0_mode = "achievable"`` has capped S0 at the largest contact (an object
        thinner than the pad).  ``"jump"``: eq. 2 as written, F1 = exp(S0/S) below S0 and 1 at S0 — so the
        single largest contact gets F1 = 1 and every other F1 ≥ e: in the log form a bonus of 1 (a factor
        e on F2) for a voxel more of contact than the next best, which puts the top grasp on a spoon's
        bowl or a bleach bottle's shoulder, far from the centre of mass, over balanced grasps with nearly
        the same contact.  ``"continuous"``: there F1 = exp(S0/S − 1), which meets 1 at the largest contact
        (the same order below it, without the jump).  Where S0 is the pad-based threshold (a full pad
        contact exists) eq. 2 is kept either way: there the jump is the paper's "enough contact", and
        Fig. 8 (the hollow box held beside its hollow) rests on it.  Not the paper's; an option.
    """

    w1: float = 1.0
    w2: float = 0.1
    w3: float = 0.05
    w4: float = 0.1
    s0_fraction: float = 0.8
    form: str = "sum"
    s0_mode: str = "pad"
    f1_at_cap: str = "jump"
    w5: float = 0.0
    axis_scale: float = 0.01
    w6: float = 0.0
    density: float = 1000.0
    friction: float = 0.5
    squeeze_force: float = 10.0

    def __post_init__(self) -> None:
        if min(self.w1, self.w2, self.w3, self.w4, self.w5, self.w6) < 0 or self.s0_fraction <= 0:
            raise VoxgraspError("objective weights must be non-negative and s0_fraction positive")
        if self.form not in ("sum", "log"):
            raise VoxgraspError(f"objective form must be 'sum' (the paper's eq. 1) or 'log', got {self.form!r}")
        if self.s0_mode not in ("pad", "achievable"):
            raise VoxgraspError(f"s0_mode must be 'pad' (the paper) or 'achievable', got {self.s0_mode!r}")
        if self.f1_at_cap not in ("jump", "continuous"):
            raise VoxgraspError(f"f1_at_cap must be 'jump' (eq. 2) or 'continuous', got {self.f1_at_cap!r}")
        if not 0 < self.axis_scale <= 1.0:
            raise VoxgraspError(f"axis_scale is a length in metres (0 < L <= 1), got {self.axis_scale!r}")
        if not (self.density > 0 and self.friction > 0 and self.squeeze_force > 0):
            raise VoxgraspError("F6's density (kg/m³), friction and squeeze force (N) must be positive")

    def weights(self) -> dict[str, float]:
        """Weight per registered term name (:data:`voxgrasp.core.scoring.terms.TERMS`)."""
        from voxgrasp.core.scoring.terms import TERMS

        return {name: float(getattr(self, term.weight)) for name, term in TERMS.items()}


def objective(terms: dict[str, np.ndarray], config: ObjectiveConfig) -> np.ndarray:
    """F = Σ w_i F_i over the terms given; terms with weight 0 are skipped.

    Parameters
    ----------
    terms : dict of str to ndarray
        ``"F1"`` … ``"F6"``, each of the same shape.
    config : ObjectiveConfig

    Returns
    -------
    ndarray
        F, same shape as the terms.
    """
    from voxgrasp.core.scoring.terms import TERMS

    w = config.weights()
    total = None
    for name, value in terms.items():
        if w[name] == 0:
            continue
        value = np.asarray(value, dtype=np.float64)
        if config.form == "log" and TERMS[name].log_form:
            with np.errstate(divide="ignore"):
                value = np.log(value)
        part = w[name] * value
        total = part if total is None else total + part
    if total is None:
        shape = np.shape(next(iter(terms.values())))
        return np.zeros(shape)
    return total
