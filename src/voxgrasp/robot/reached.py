"""The grasp the arm really makes: F1, F2 (and F5) re-evaluated at the reached hand pose FK(q).

A 5-DOF arm such as the Katana takes most 6-D hand poses only approximately
(its approach stays in the vertical plane of its pan joint), so the pose it
reaches differs from the one the grasp search asked for by up to the IK's
approximate tolerances.  This module scores the reached pose on the same
voxel model, the way the jaw would meet the object there:

* the pad footprint (``pad_length`` along the hand's approach x, ``pad_width``
  along its third axis z, centred on the hand origin) selects the surface
  voxels between the pads;
* the jaw closes symmetrically about the hand origin along its y axis; the
  first pad to touch pushes the object until the other touches, so the
  opening width is the extent ``y_max − y_min`` of those voxels, and it must not
  exceed ``max_opening`` (``too_wide``);
* pad 1 (at −y) touches the voxels within ``contact_depth`` of ``y_min`` whose
  normals face it within ``normal_tolerance`` (outward normal · (−y) ≥ cos tol),
  pad 2 those near ``y_max`` facing +y; S1, S2 are their counts times the
  voxel face area, and an empty pad is ``small_contact``;
* the jaw opens symmetrically about the hand origin just wide enough for the
  first pad to clear, plus ``clearance`` and half a voxel per finger (at most
  ``max_opening``);
  the fingers moving in from ``approach_distance`` back, and the palm, must not
  pass through solid voxels (``collision``), and no part of the hand may go
  below the support plane (``support``);
* F1 = eq. 2 of min(S1, S2), F2 = eq. 3 of the two patches' centres, F5 when
  its weight is positive; F = the objective over them.

Solid voxel centres count as inside a hand box when they lie deeper than half
a voxel in it (a voxel centre may lie up to half a voxel inside the real
surface), so a face flush with a pad is touched, not struck.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from voxgrasp.core.hand import HandConfig, hand_lowest_point
from voxgrasp.core.scoring.contact_area import combine_contacts, f1_contact_area
from voxgrasp.core.scoring.gravity_balance import centre_of_mass, f2_gravity_balance, f5_axis_distance, solid_columns
from voxgrasp.core.scoring.objective import ObjectiveConfig, objective
from voxgrasp.core.scoring.torsion import f6_torsion, prior_mass
from voxgrasp.core.voxel_model import VoxelModel

__all__ = ["PoseScore", "ReachedScoring", "score_pose", "pose_difference", "DROP_REASONS"]

#: Why a reached pose cannot be taken, by key.
DROP_REASONS = {
    "empty": "no surface voxel lies between the pads at the reached pose",
    "too_wide": "the object between the pads is wider than the maximum opening at the reached pose",
    "small_contact": "a pad touches no voxel facing it at the reached pose",
    "collision": "the fingers or palm pass through the object on the way in to the reached pose",
    "support": "the hand goes below the support plane (desk) at the reached pose",
    "unbalanced": "all of the object hangs on one side of the reached grasp axis (F2 = inf)",
    "off_target": "the reached hand pose is farther from the requested one than the stated tolerance",
}


@dataclass(frozen=True, eq=False)
class PoseScore:
    """The grasp terms at one hand pose.

    Attributes
    ----------
    reason : str
        ``""`` when the pose can be taken, else a key of :data:`DROP_REASONS`.
    F : float
        The grasp's own objective (w1 F1 + w2 F2 [+ w5 F5 + w6 F6], or the log form), inf when dropped.
    terms : dict of str to float
        F1, F2 (F5 with its weight positive).
    width : float
        Opening width at contact, m (nan when nothing is between the pads).
    s1, s2 : float
        Contact areas of pad 1 and pad 2, m².
    contact1, contact2 : ndarray (3,)
        Patch centres, m, object frame (nan when empty).
    opening : float
        How wide the jaw opens to move in at this pose (symmetric about the hand origin: the farther patch end
        plus the clearance on each side, at most the maximum opening), m (nan when not computed).
    """

    reason: str
    F: float
    terms: dict
    width: float
    s1: float
    s2: float
    contact1: np.ndarray
    contact2: np.ndarray
    opening: float = math.nan

    @property
    def feasible(self) -> bool:
        return not self.reason


@dataclass(frozen=True, eq=False)
class ReachedScoring:
    """What re-scoring a reached pose needs: the planner's voxel model and its settings.

    Attributes
    ----------
    model : VoxelModel
    hand : HandConfig
    objective : ObjectiveConfig
    contact_depth : float
        Voxel edges.
    normal_tolerance, vertical_tolerance : float
        rad.
    support_z : float or None
        The desk plane in the object frame, m.
    positions : str
        "centres" or "means".
    """

    model: VoxelModel
    hand: HandConfig = HandConfig()
    objective: ObjectiveConfig = ObjectiveConfig()
    contact_depth: float = 1.5
    normal_tolerance: float = math.radians(30.0)
    vertical_tolerance: float = math.radians(10.0)
    support_z: float | None = None
    positions: str = "centres"

    @classmethod
    def from_plan(cls, model: VoxelModel, config, support_z: float | None = None) -> "ReachedScoring":
        """From a :class:`~voxgrasp.core.planner.PlanConfig` (its hand, search and objective tables)."""
        sc = config.search
        return cls(model, config.hand, config.objective, sc.contact_depth, math.radians(sc.normal_tolerance_deg),
                   math.radians(sc.vertical_tolerance_deg), support_z, sc.positions)

    def score(self, hand2obj: np.ndarray, clearance: float | None = None) -> "PoseScore":
        """:func:`score_pose` with these settings."""
        return score_pose(self.model, hand2obj, self.hand, self.objective, contact_depth=self.contact_depth,
                          normal_tolerance=self.normal_tolerance, support_z=self.support_z, clearance=clearance,
                          vertical_tolerance=self.vertical_tolerance, positions=self.positions)


def pose_difference(requested: np.ndarray, reached: np.ndarray) -> tuple[float, float]:
    """Distance of the origins (m) and rotation angle between two 4×4 poses (rad, in [0, π])."""
    d = float(np.linalg.norm(reached[:3, 3] - requested[:3, 3]))
    M = requested[:3, :3].T @ reached[:3, :3]
    c = min(1.0, max(-1.0, (float(np.trace(M)) - 1.0) / 2.0))
    return d, float(math.acos(c))


def _in_box(q: np.ndarray, lo, hi, margin: float) -> bool:
    lo = np.asarray(lo) + margin
    hi = np.asarray(hi) - margin
    return bool(np.any(np.all((q > lo) & (q < hi), axis=1)))


def score_pose(model: VoxelModel, hand2obj: np.ndarray, hand: HandConfig = HandConfig(),
               objective_config: ObjectiveConfig = ObjectiveConfig(), *, contact_depth: float = 1.5,
               normal_tolerance: float = math.radians(30.0), support_z: float | None = None,
               clearance: float | None = None, vertical_tolerance: float = math.radians(10.0),
               s0: float | None = None, positions: str = "centres") -> PoseScore:
    """F1, F2 (F5) and F of the grasp the jaw makes at ``hand2obj`` on ``model``.

    Parameters
    ----------
    model : VoxelModel
    hand2obj : ndarray (4, 4)
        Hand pose in the object frame (x approach, y closing, origin between the pads).
    hand : HandConfig
    objective_config : ObjectiveConfig
    contact_depth : float
        In voxel edges (as :class:`voxgrasp.core.search.config.SearchConfig`).
    normal_tolerance : float
        rad.
    support_z : float, optional
        The desk plane in the object frame, m (default: the lowest surface voxel centre).
    clearance : float, optional
        How far each finger opens beyond the width as the hand moves in, m (default the hand's).
    vertical_tolerance : float
        rad, of F2.
    s0 : float, optional
        S0 of eq. 2, m² (default ``s0_fraction`` × pad area).
    positions : {"centres", "means"}
        Surface voxel positions used (as the search's).
    """
    v = model.voxel_size
    T = np.asarray(hand2obj, dtype=np.float64)
    R, o = T[:3, :3], T[:3, 3]
    pts = model.surface_points if positions == "means" else model.surface_centres
    q = (pts - o) @ R
    n = model.surface_normals @ R
    L, W, Tk = hand.pad_length, hand.pad_width, hand.finger_thickness
    nan3 = np.full(3, np.nan)
    drop = lambda why, width=math.nan, s1=0.0, s2=0.0: PoseScore(why, math.inf, {}, width, s1, s2, nan3, nan3)  # noqa: E731
    foot = (np.abs(q[:, 0]) <= L / 2) & (np.abs(q[:, 2]) <= W / 2) & (np.abs(q[:, 1]) <= hand.max_opening / 2 + Tk)
    if not foot.any():
        return drop("empty")
    y = q[foot, 1]
    ymin, ymax = float(y.min()), float(y.max())
    width = ymax - ymin
    if width > hand.max_opening + 1e-9:
        return drop("too_wide", width)
    depth = contact_depth * v
    cos_t = math.cos(normal_tolerance)
    ny = n[foot, 1]
    c1m = (y <= ymin + depth) & (-ny >= cos_t)
    c2m = (y >= ymax - depth) & (ny >= cos_t)
    s1, s2 = float(c1m.sum() * v * v), float(c2m.sum() * v * v)
    if not (c1m.any() and c2m.any()):
        return drop("small_contact", width, s1, s2)
    fp = pts[foot]
    c1, c2 = fp[c1m].mean(axis=0), fp[c2m].mean(axis=0)
    # the hand on its way in: the jaw opens symmetrically about the hand origin just wide enough for the object
    # between the pads plus `clearance` on each side (at most the maximum opening); the solid must not enter the
    # fingers' or the palm's path from `approach_distance` back
    c = hand.approach_clearance if clearance is None else float(clearance)
    reach = max(-ymin, ymax)  # half-opening at which the first pad touches
    if reach > hand.max_opening / 2 + 1e-9:
        return drop("too_wide", width, s1, s2)
    # a voxel centre may lie up to half a voxel inside the real surface: the jaw opens by that much more
    half = min(reach + c + 0.5 * v, hand.max_opening / 2)
    solid = (model.solid_centres() - o) @ R
    back = hand.approach_distance
    margin = 0.5 * v
    boxes = [
        ([-L / 2 - back, -W / 2, -half - Tk], [L / 2, W / 2, -half]),   # finger 1, swept in
        ([-L / 2 - back, -W / 2, half], [L / 2, W / 2, half + Tk]),     # finger 2
    ]
    ph = hand.max_opening / 2 + Tk
    boxes.append(([-L / 2 - hand.palm_depth - back, -hand.palm_width / 2, -ph],
                  [-L / 2, hand.palm_width / 2, ph]))                    # palm, swept in
    qs = solid[:, [0, 2, 1]]  # (x, z, y) to match the boxes' (approach, third, closing) order
    if any(_in_box(qs, lo, hi, margin) for lo, hi in boxes):
        return drop("collision", width, s1, s2)
    if support_z is None:
        support_z = float(model.surface_centres[:, 2].min()) if model.n_surface else 0.0
    if hand_lowest_point(T, 2 * reach, hand, clearance=half - reach) < support_z - 5e-4:
        return drop("support", width, s1, s2)
    s0 = objective_config.s0_fraction * hand.pad_area if s0 is None else float(s0)
    f1 = float(f1_contact_area(combine_contacts(np.array([s1]), np.array([s2])), s0)[0])
    f2 = float(f2_gravity_balance(c1[None], c2[None], solid_columns(model), vertical_tolerance=vertical_tolerance)[0])
    if not math.isfinite(f2):
        return drop("unbalanced", width, s1, s2)
    terms = {"F1": f1, "F2": f2}
    if objective_config.w5 > 0:
        terms["F5"] = float(f5_axis_distance(c1[None], c2[None], centre_of_mass(model),
                                             scale=objective_config.axis_scale)[0])
    if objective_config.w6 > 0:
        terms["F6"] = float(f6_torsion(c1[None], c2[None], np.array([s1]), np.array([s2]), centre_of_mass(model),
                                       prior_mass(model, objective_config.density), friction=objective_config.friction,
                                       squeeze_force=objective_config.squeeze_force, vertical_tolerance=vertical_tolerance)[0])
    F = float(objective({k: np.array([x]) for k, x in terms.items()}, objective_config)[0])
    return PoseScore("", F, terms, width, s1, s2, c1, c2, 2 * half)
