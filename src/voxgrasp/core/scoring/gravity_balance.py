"""F2, the gravity-balance term (paper eq. 3).

The volumetric model is divided by the **vertical plane through the grasp
axis** — the line through the centres of the two contact patches; gravity is
``-z`` of the object frame.  ``m(u)`` and ``m(w)`` are the moments of the two
parts' weights about that axis (uniform density; the mass cancels in the
ratio)::

    m(u) = Σ_{voxels on side u} (x - C)·h,     h = unit(z × axis)

where ``(x - C)·h`` is each voxel's horizontal lever arm.  F2 is the larger
over the smaller — 1 for a perfectly balanced grasp — and ∞ when one side is
empty (the whole object hangs on one side of the axis).

Vertical axes.  When the grasp axis is within ``vertical_tolerance`` of the
vertical, gravity is (nearly) parallel to it and exerts no moment about it:
such a grasp cannot rotate about its own axis under gravity, so F2 = 1.
(Grasps with a vertical closing axis on an object resting on a desk are in
practice rejected earlier: one finger would be under the object.)

Because the plane is vertical, only the horizontal position of each voxel
matters: the solid is summed into vertical columns once, and each grasp
costs one pass over the columns.

F5, the centre of mass's distance from the grasp axis (not the paper's; an
option, weight ``w5`` of :class:`voxgrasp.core.scoring.objective.ObjectiveConfig`, 0 by
default).  F2 is a ratio of the two sides' moments: it says whether a grasp is
balanced, not how far the object's weight is from the axis it turns about,
and it ignores the height of the centre of mass (its plane is vertical).  A
jaw holds an object against turning about the grasp axis only by the friction
of its two contact patches, and the moments that turn it grow with the
distance ``d`` of the centre of mass from that axis in every direction: the
weight's ``m·g·d_horizontal`` when lifted, ``m·a·d`` under any acceleration
``a`` of the hand (lifting, shaking, the base moving).  ``F5 = 1 + d / L``
(``L`` = ``axis_scale``, a length) is 1 for an axis through the centre of
mass of the volumetric model and ≥ 1 elsewhere, like F1 and F2.
"""

from __future__ import annotations

import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.jit import njit
from voxgrasp.core.voxel_model import VoxelModel

__all__ = ["solid_columns", "f2_gravity_balance", "f2_reference", "centre_of_mass", "f5_axis_distance"]


def solid_columns(model: VoxelModel) -> tuple[np.ndarray, np.ndarray]:
    """The solid summed into vertical columns.

    Returns
    -------
    xy : ndarray, shape (C, 2)
        Horizontal centres of the columns, metres.
    weight : ndarray, shape (C,)
        Solid voxels in each column.
    """
    counts = model.solid.sum(axis=2)
    ij = np.argwhere(counts > 0)
    xy = (ij + model.origin_index[:2]) * model.voxel_size
    return xy.astype(np.float64), counts[tuple(ij.T)].astype(np.float64)


@njit(cache=True, fastmath=False)
def _f2_kernel(c1, c2, xy, weight, sin_vertical):
    n = c1.shape[0]
    out = np.empty(n)
    for g in range(n):
        ax = c2[g, 0] - c1[g, 0]
        ay = c2[g, 1] - c1[g, 1]
        az = c2[g, 2] - c1[g, 2]
        norm = np.sqrt(ax * ax + ay * ay + az * az)
        hx = -ay
        hy = ax
        hnorm = np.sqrt(hx * hx + hy * hy)
        if norm == 0.0 or hnorm <= sin_vertical * norm:
            out[g] = 1.0
            continue
        hx /= hnorm
        hy /= hnorm
        off = c1[g, 0] * hx + c1[g, 1] * hy
        mu = 0.0
        mw = 0.0
        for k in range(xy.shape[0]):
            arm = xy[k, 0] * hx + xy[k, 1] * hy - off
            # branch-free: each column adds to one side (the order of the sums is that of the columns)
            mu += weight[k] * max(arm, 0.0)
            mw += weight[k] * max(-arm, 0.0)
        if mu <= 0.0 or mw <= 0.0:
            out[g] = np.inf
        elif mu >= mw:
            out[g] = mu / mw
        else:
            out[g] = mw / mu
    return out


def f2_gravity_balance(
    c1: np.ndarray, c2: np.ndarray, columns: tuple[np.ndarray, np.ndarray], *, vertical_tolerance: float = np.deg2rad(10.0)
) -> np.ndarray:
    """F2 for many grasps.

    Parameters
    ----------
    c1, c2 : ndarray, shape (N, 3)
        Centres of the two contact patches, metres, object frame.
    columns : (xy, weight)
        From :func:`solid_columns`.
    vertical_tolerance : float
        Grasp axes closer than this to the vertical get F2 = 1, radians.

    Returns
    -------
    ndarray, shape (N,)
        F2 ≥ 1, ``inf`` where one side of the plane holds no solid.
    """
    xy, weight = columns
    c1 = np.ascontiguousarray(c1, dtype=np.float64).reshape(-1, 3)
    c2 = np.ascontiguousarray(c2, dtype=np.float64).reshape(-1, 3)
    return _f2_kernel(c1, c2, np.ascontiguousarray(xy), np.ascontiguousarray(weight), float(np.sin(vertical_tolerance)))


def f2_reference(solid_centres: np.ndarray, c1: np.ndarray, c2: np.ndarray, *, vertical_tolerance: float = np.deg2rad(10.0)) -> float:
    """F2 of one grasp, straight from the definition, over every solid voxel (slow; for tests)."""
    axis = np.asarray(c2, float) - np.asarray(c1, float)
    h = np.cross([0.0, 0.0, 1.0], axis)
    if np.linalg.norm(h) <= np.sin(vertical_tolerance) * np.linalg.norm(axis):
        return 1.0
    h /= np.linalg.norm(h)
    arm = (solid_centres - c1) @ h
    mu, mw = arm[arm > 0].sum(), -arm[arm <= 0].sum()
    if mu <= 0 or mw <= 0:
        return float("inf")
    return float(max(mu, mw) / min(mu, mw))


def centre_of_mass(model: VoxelModel) -> np.ndarray:
    """Centre of mass of the volumetric model (uniform density), metres, object frame, shape (3,).

    Raises
    ------
    VoxgraspError
        The model has no solid voxel.
    """
    centres = model.solid_centres()
    if not len(centres):
        raise VoxgraspError("the volumetric model is empty: no centre of mass")
    return centres.mean(axis=0)


def f5_axis_distance(c1: np.ndarray, c2: np.ndarray, com: np.ndarray, *, scale: float) -> np.ndarray:
    """F5 = 1 + d / scale for many grasps, d the distance of the centre of mass from the grasp axis.

    Parameters
    ----------
    c1, c2 : ndarray, shape (N, 3)
        Centres of the two contact patches, metres, object frame; the grasp axis is the line through them.
    com : ndarray, shape (3,)
        Centre of mass, metres (:func:`centre_of_mass`).
    scale : float
        The length L at which F5 = 2, metres (> 0).

    Returns
    -------
    ndarray, shape (N,)
        F5 ≥ 1 (1 for an axis through the centre of mass).  Where c1 = c2 (no axis), d is the
        distance from that point.
    """
    if not scale > 0:
        raise VoxgraspError(f"the F5 axis scale must be a positive length in metres, got {scale!r}")
    c1 = np.asarray(c1, dtype=np.float64).reshape(-1, 3)
    c2 = np.asarray(c2, dtype=np.float64).reshape(-1, 3)
    axis = c2 - c1
    norm = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.divide(axis, norm, out=np.zeros_like(axis), where=norm > 0)
    r = np.asarray(com, dtype=np.float64) - c1
    perp = r - (r * axis).sum(axis=1, keepdims=True) * axis
    return 1.0 + np.linalg.norm(perp, axis=1) / scale
