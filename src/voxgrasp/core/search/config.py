"""Options of the candidate search and its rejection reasons."""

from __future__ import annotations

import math

from dataclasses import dataclass

from voxgrasp.core.errors import VoxgraspError

__all__ = ["SearchConfig", "REASONS", "REASON_KEYS", "effective_pad_shifts"]

#: Rejection reasons, by code.  0 is feasible.
REASONS: dict[int, str] = {
    0: "feasible",
    1: "blocked: finger 1 would touch the object before reaching P1",
    2: "too wide: the object is wider than the maximum opening along the closing axis",
    3: "normals: the contact voxels' normals do not face the pads",
    4: "small contact: a pad's contact area is below the minimum",
    5: "collision: the palm or fingers pass through the object on the way in",
    6: "support: part of the hand would come closer to the support plane than desk_clearance",
    7: "unreliable normal at P1 (normals in its voxel disagree)",
    8: "unbalanced: all of the object hangs on one side of the grasp axis (F2 = inf)",
    9: "surface clearance: the palm or a finger's back passes closer than surface_clearance to the modelled surface",
}
REASON_KEYS = {0: "feasible", 1: "blocked", 2: "too_wide", 3: "normals", 4: "small_contact", 5: "collision", 6: "support", 7: "unreliable_normal", 8: "unbalanced",
               9: "surface_clearance"}


@dataclass(frozen=True)
class SearchConfig:
    """Options of the candidate search.

    Attributes
    ----------
    rotation_step_deg : float
        Step of the hand rotation ξ about P1's normal, degrees (360 must be a multiple).
    contact_depth : float
        Voxels within this depth of a pad touch it, in voxel edges (default
        1.5: the outermost voxel layer and the next, with slack for a normal
        tilted by a few degrees across the pad — a noisy surface is two voxel
        layers thick).
    normal_tolerance_deg : float
        A contact voxel faces its pad when its normal is within this angle of
        the pad's normal, degrees.
    min_contact_area : float
        Smallest contact area of either pad, m².
    min_normal_consistency : float
        P1s whose averaged normal is shorter than this (0–1) are skipped.
    support_z : float or None
        Height of the support plane (desk), m; ``None``: the lowest surface position (see ``positions``; a
        voxel centre may lie up to half a voxel below the real desk, so give the desk where it is known).
    desk_clearance : float
        Every part of the hand (fingers, palm) stays at least this far above the support plane at every
        pose from the pre-grasp pose to the grasp pose, m (reason ``support``; the straight approach and
        the fingers' opening and closing are linear, so the lowest point is at one of the end poses, each
        finger opened by the grasp's clearance or closed; ``Candidates.desk_gap`` reports the distance).
        Default 2 mm: a grasp planned with no margin (today's fingertip on the desk plane) fails on a robot and
        under a judge that allows 0.2 mm of penetration; on the paper's six objects and six YCB objects
        (docs/clearances.md) 2 mm keeps 72–95 % of the feasible candidates (84 % on the YCB objects with
        ``examples/balanced.toml``'s search), and every object that had a grasp keeps one.  A 12 mm bar with pad shifts of 12.5 and 25 mm keeps none (the fingertips reach no lower
        than 5 mm below P1); ``examples/balanced.toml``'s 27.5 mm shift reaches 2.5 mm below it.
    surface_clearance : float or None
        The palm and the backs of the fingers stay at least this far outside the modelled surface at every
        pose of the approach, m (reason ``surface_clearance``; each grasp's ``surface_gap`` reports the
        distance).  ``None`` here: no such test (the paper's method, the ``paper`` preset; the cell-level
        ``collision`` test stays).  The ``default`` preset sets 2 mm, what a robot needs (docs/clearances.md:
        without it the best grasps put the palm up to 2.5 mm inside the inflated surface; 2 mm keeps 66–87 %
        of the candidates and every object that had a grasp) and what measured best under the strict judge
        (docs/evaluation/default-choice/).  The paper's Figs. 7 and 8 keep it off (with it a 60 mm pad on a
        60 mm box leaves the palm no room above the noisy top, and their argmins move).
        The check is exact on the swept volume (boxes moving along their own axis sweep boxes), finer than
        any step: the palm's box swept from the pre-grasp to the grasp pose, and each finger's box, opened by
        the grasp's clearance, swept the same way, against the surface points that lie behind the plane of
        that finger's pad (the pads' contact faces, and the object between the pads, are the contact tests'
        business; the fingers' closing at the grasp pose is the pads' motion).
    noise_margin : float
        How far the real surface may lie beyond a surface voxel's position because of the input's noise,
        m; added to the voxel's own half edge (positions ``"centres"``: the real surface may lie up to
        v/2 beyond a surface voxel's centre; ``"means"``: 0) to give the modelled surface's inflation.
    min_clearance : float
        Near the desk a finger may open by less than the hand's ``approach_clearance`` as the hand
        moves in, but by at least this much, in voxel edges (default 0: the lower finger may arrive
        in the plane of its contact, which the search's collision tests already keep clear).  0.5
        keeps the half voxel by which a surface voxel's centre may lie inside the real surface; on
        the YCB evaluation that cost more grasps (the mustard bottle lying down keeps none) than
        it saved from striking the object (README, Results).
    vertical_tolerance_deg : float
        Grasp axes this close to vertical get F2 = 1 (see :mod:`voxgrasp.core.scoring.gravity_balance`).
    pad_shifts : tuple of float
        Where the pad centre may sit, as distances back from P1 towards the palm,
        m.  ``(0,)`` (default) is the paper's pad centred on P1; e.g.
        ``(0, 0.015, 0.025)`` also tries P1 nearer the fingertips, which lets the
        hand hold low objects from above without its fingertips going into the desk.
        Each shift adds a set of rotations (``K`` per shift).  A shift beyond half the pad length less
        half a voxel is searched at that (the most that keeps P1's voxel under the pad), so one setting
        serves 5 and 10 mm voxels and shorter pads (:func:`effective_pad_shifts`).
    axis_bin_deg : float
        Closing axes are grouped in direction bins of about this size, degrees;
        the voxels of a group share one closing axis (their mean normal), so the
        columns are built once per group (0: one group per voxel, exact normals).
    level_deg : float
        Surface normals within this angle of the horizontal are levelled (their vertical component
        dropped) before the search, degrees (default 0: off, the paper's normals).  A voxel at the
        edge of a low object's side also holds points of its top face, and the shape error tilts
        normals by several degrees: closing along such a normal tilts the jaw, so its lower finger
        meets the desk, and ξ = 0 no longer comes straight down.  Levelled, side walls are closed
        on horizontally.  Contact normals are compared with the pads' in the levelled form too;
        the grasp's reported contact-normal deviation (:mod:`voxgrasp.core.scoring.contact_area`) uses the
        model's own normals.
    positions : {"centres", "means"}
        Where a surface voxel lies for the search: ``"centres"`` (default), the voxel centre, as in
        the paper; ``"means"``, the mean of its oriented points (``VoxelModel.surface_points``), so
        that pad depths, opening widths and the desk clearance are measured to a fraction of a
        voxel rather than to half a voxel.
    """

    rotation_step_deg: float = 10.0
    contact_depth: float = 1.5
    normal_tolerance_deg: float = 30.0
    min_contact_area: float = 1.0e-4
    min_normal_consistency: float = 0.5
    support_z: float | None = None
    desk_clearance: float = 0.002
    surface_clearance: float | None = None
    noise_margin: float = 0.0
    min_clearance: float = 0.0
    vertical_tolerance_deg: float = 10.0
    axis_bin_deg: float = 2.0
    pad_shifts: tuple = (0.0,)
    positions: str = "centres"
    level_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.positions not in ("centres", "means"):
            raise VoxgraspError(f"positions must be 'centres' or 'means', got {self.positions!r}")
        object.__setattr__(self, "pad_shifts", tuple(float(x) for x in self.pad_shifts))
        if not self.pad_shifts or self.pad_shifts[0] != 0.0 or min(self.pad_shifts) < 0:
            raise VoxgraspError("pad_shifts must start with 0 (the pad centred on P1) and be non-negative, in metres")
        # (a step so small that 360 / step overflows is no step: refused, not an OverflowError from round)
        k = 360.0 / self.rotation_step_deg if self.rotation_step_deg > 0 else 0.0
        if not (self.rotation_step_deg > 0 and math.isfinite(k) and abs(k - round(k)) < 1e-9):
            raise VoxgraspError(f"rotation step must divide 360 degrees, got {self.rotation_step_deg}")
        if not 0 < self.normal_tolerance_deg < 90:
            raise VoxgraspError("normal tolerance must be between 0 and 90 degrees")
        if not 0 <= self.level_deg < 90:  # also refuses NaN
            raise VoxgraspError(f"level_deg must be an angle in [0, 90) degrees, got {self.level_deg!r}")
        if not self.min_clearance >= 0:
            raise VoxgraspError("min_clearance must be non-negative, in voxel edges")
        for name in ("desk_clearance", "noise_margin"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and 0 <= x < 0.1):
                raise VoxgraspError(f"{name} must be a non-negative length under 0.1 m (metres), got {x!r}")
        sc = self.surface_clearance
        if sc is not None and not (isinstance(sc, (int, float)) and 0 <= sc < 0.1):
            raise VoxgraspError(f"surface_clearance must be None or a non-negative length under 0.1 m (metres), got {sc!r}")
        if self.contact_depth <= 0 or self.min_contact_area < 0:
            raise VoxgraspError("contact_depth must be positive and min_contact_area non-negative")

    @property
    def n_rotations(self) -> int:
        """Number of rotations ξ tried per surface voxel."""
        return int(round(360.0 / self.rotation_step_deg))

    def surface_inflation(self, voxel_size: float) -> float:
        """How far the modelled surface lies beyond the search's surface positions, m: half a voxel edge
        for ``positions = "centres"`` (0 for ``"means"``) plus ``noise_margin``."""
        return (0.5 * voxel_size if self.positions == "centres" else 0.0) + self.noise_margin


def effective_pad_shifts(config: SearchConfig, pad_length: float, voxel_size: float) -> tuple:
    """The pad shifts a search uses, m: each capped at ``(pad_length - voxel_size) / 2`` (the most that keeps P1's
    voxel under the pad), repeats dropped, order kept; so one setting serves 5 and 10 mm voxels and any pad."""
    cap = max((pad_length - voxel_size) / 2, 0.0)
    out: list[float] = []
    for shift in config.pad_shifts:
        shift = min(shift, cap)
        if shift not in out:
            out.append(shift)
    return tuple(out)
