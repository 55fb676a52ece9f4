"""F6, gravity's torque about the grasp axis against the pads' torsional friction (not the paper's; an option).

A parallel jaw holds an object against turning about the grasp axis only by the friction of its two contact
patches.  Pressed with a normal force ``N`` each, a patch of radius ``a`` under uniform pressure resists a
torque of at most ``(2/3) μ N a`` about its normal (the classical result for a flat annular clutch of inner
radius 0); the two pads together ``τ_f = (2/3) μ N (a1 + a2)``, with ``a = √(S/π)`` the radius of a disc of
the patch's area ``S``.  Gravity's moment about the axis (the component along the pads' normal, which only
that friction resists; the other components the pads take by their pressure) is ``τ_g = m g h sin β``, ``h``
the horizontal distance of the centre of mass from the vertical plane through the axis (the net moment whose
two sides F2, eq. 3, compares as a ratio) and ``β`` the axis's angle from the vertical.  ::

    F6 = 1 + τ_g / τ_f

is 1 for an axis whose vertical plane holds the centre of mass (or a vertical axis: gravity has no moment
about it) and grows with the torque the pads must resist.  Unlike F2 and F5 it scales with the object's
weight: among grasps that F1, F2 and F5 rank alike on a heavy bottle, the one with the smallest lever wins,
while on a light object F6 stays near 1 and changes little.

The planner does not know the object's mass, the friction or the gripper's force; F6 uses stated priors
(:class:`~voxgrasp.core.scoring.objective.ObjectiveConfig`): the mass is ``density`` times the volumetric
model's solid volume (water's 1000 kg/m³ by default: a filled model overstates a hollow object's volume, so
this errs heavy), ``friction`` the lowest of the strict judge's range (0.5) and ``squeeze_force`` the
documented assumption of 10 N per pad (:mod:`voxgrasp.sim.strict`, ``GRIPPERS``).
"""

from __future__ import annotations

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["f6_torsion", "prior_mass"]

G = 9.81  # m/s²


def prior_mass(model, density: float) -> float:
    """F6's mass prior: ``density`` (kg/m³) times the solid volume of a :class:`~voxgrasp.core.voxel_model.VoxelModel`, kg."""
    return float(density) * float(np.count_nonzero(model.solid)) * float(model.voxel_size) ** 3


def f6_torsion(c1: np.ndarray, c2: np.ndarray, s1: np.ndarray, s2: np.ndarray, com: np.ndarray, mass: float, *,
               friction: float, squeeze_force: float, vertical_tolerance: float) -> np.ndarray:
    """F6 = 1 + m g h sin β / ((2/3) μ N (a1 + a2)) for many grasps (module docstring).

    Parameters
    ----------
    c1, c2 : ndarray, shape (n, 3)
        Centres of the two contact patches, m, object frame (z up); the grasp axis is the line through them.
    s1, s2 : ndarray, shape (n,)
        The patches' areas, m².
    com : ndarray, shape (3,)
        Centre of mass, m.
    mass : float
        The object's mass, kg (≥ 0).
    friction, squeeze_force : float
        Friction coefficient (> 0) and each pad's normal force, N (> 0).
    vertical_tolerance : float
        Axes closer than this to the vertical get F6 = 1 (gravity has no moment about them), radians.

    Returns
    -------
    ndarray, shape (n,)
        F6 ≥ 1; inf where the patches have no area but gravity has a moment; 1 where c1 = c2 (no axis).
    """
    if not (friction > 0 and squeeze_force > 0 and mass >= 0):
        raise VoxgraspError("F6 needs a positive friction and squeeze force (N) and a non-negative mass (kg)")
    c1 = np.asarray(c1, dtype=np.float64).reshape(-1, 3)
    c2 = np.asarray(c2, dtype=np.float64).reshape(-1, 3)
    axis = c2 - c1
    # gravity's moment about the unit axis a: |((com - c1) × (-m g z)) · a| = m g |(com - c1) · (z × a)|, and
    # |z × a| = sin β: the lever h sin β is the centre of mass's offset along z × axis over |axis|
    norm = np.linalg.norm(axis, axis=1)
    vertical = np.hypot(axis[:, 0], axis[:, 1]) <= np.sin(vertical_tolerance) * norm
    safe = np.where(vertical, 1.0, norm)
    lever = np.abs((com[1] - c1[:, 1]) * axis[:, 0] - (com[0] - c1[:, 0]) * axis[:, 1]) / safe
    radius = np.sqrt(np.maximum(np.asarray(s1, np.float64), 0) / np.pi) + np.sqrt(np.maximum(np.asarray(s2, np.float64), 0) / np.pi)
    capacity = (2.0 / 3.0) * friction * squeeze_force * radius
    torque = mass * G * lever
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(torque > 0, torque / capacity, 0.0)
    return np.where(vertical, 1.0, 1.0 + ratio)
