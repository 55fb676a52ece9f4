"""Partial views: what the voxel model assumes about the space the cameras did not see.

A cloud from one or a few depth views shows the object's front; its back is
*unknown*, not empty.  Planning on the front alone finds no grasp across the
object (finger 2 would have nothing to touch) and fills no solid (the flood
fill runs round an open shell).  voxgrasp treats unseen space as follows.

The carved solid (space carving)
--------------------------------
On the voxel lattice of the object frame (plane z = 0, +z up; see
:mod:`voxgrasp.perception.segmentation`), a voxel may belong to the object when

* it is above the desk (centre higher than half a voxel) and no higher than
  the highest observed point of the object,
* its centre lies inside the object's *footprint*: the convex hull, in the
  plane, of the observed points and of the same points moved
  ``occluded_extension`` (12 mm) away from each camera (plus half a voxel) —
  the far side of a bulging object (a fruit, a lying bottle) reaches beyond
  the outline the camera saw — and
* no camera saw through it.  A view sees through a voxel when none of the voxel's
  27 sample points (the centres of its 3 × 3 × 3 sub-cubes) lies less than
  ``free_margin`` in front of the surface measured at its own pixel, or
  behind it, and at least half of them were measured.  A pixel without a
  measurement neither carves nor keeps; a voxel holding an observed point is
  never carved.  (Each sample is tested along its own ray: a test of the
  voxel's centre against the nearest depth over the square of pixels round it
  could never carve the space just above the desk, where that square always
  holds desk nearer than the voxel — a skirt round every low object that
  blocked the pads.)

These voxels, kept where they connect to the observed surface, are the
**solid**: everything inside the object's footprint that was not observed
to be free.  It is the largest shape consistent with the views (under the
footprint assumption), so the real object lies inside it: grasps planned on
it keep the hand out of the real object wherever the footprint assumption
holds (objects no wider below than their visible outline; a top seen
from above).

Contact on unseen faces
-----------------------
The back surface is hypothesised as the boundary of the carved solid where no
observed point lies within ``seen_distance``; its normals are the outward
gradient of the (smoothed) solid.  Each such voxel gets ``points_per_voxel``
points at its centre, so it is a surface voxel of the model like an observed
one, and **contact on it counts like observed contact** (the counter finger
may touch the occluded back face).  Because the real back face lies at or
inside the hypothesised one, the closing finger meets the object at or after
the planned width — never a collision on the way in; the contact area there
is an estimate, which the physics judge checks
(:mod:`benchmarks.bench_scene` reports how often it holds).  The desk face
(the object's underside) is never hypothesised.

:func:`partial_view_model` returns an ordinary
:class:`~voxgrasp.core.voxel_model.VoxelModel` (the thin model from observed plus
hypothesised points, the solid the carved one), so the planner runs
unchanged: ``plan(model, PlanConfig(search=SearchConfig(support_z=0.0, ...)))``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, cKDTree

from voxgrasp.perception.depth import View
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.oriented_points import OrientedPoints
from voxgrasp.core.voxel_model import VoxelConfig, VoxelModel, build_voxel_model

__all__ = ["CompletionConfig", "Completion", "carve_solid", "complete_cloud", "partial_view_model"]


@dataclass(frozen=True)
class CompletionConfig:
    """Options of the partial-view completion.

    Attributes
    ----------
    seen_distance : float
        Boundary voxels with an observed point within this many voxel edges are
        observed surface, the others hypothesised.
    points_per_voxel : int
        Points given to each hypothesised voxel (at least the model's ``min_points``).
    footprint_margin : float
        The footprint hull is grown by this many voxel edges.
    normal_sigma : float
        Gaussian smoothing of the solid for the hypothesised normals, voxel edges.
    free_margin : float
        A sample point is seen in front of the surface when it lies more than this nearer than the depth
        measured at its pixel, metres (4 mm: three standard deviations of the depth noise of
        :class:`~voxgrasp.perception.fusion.DepthNoise` at 0.6 m, 1.3 mm).
    occluded_extension : float
        The footprint also covers the observed outline moved this far away from
        each camera (in the plane), metres: room for a far side that bulges
        beyond the visible outline (a sphere of radius r seen from elevation e
        hides ``r (1 - sin e)``: 12 mm for r = 40 mm at 45°).  What a camera
        saw to be free is carved away again.
    """

    seen_distance: float = 1.5
    points_per_voxel: int = 4
    footprint_margin: float = 0.5
    normal_sigma: float = 1.0
    occluded_extension: float = 0.012
    free_margin: float = 0.004


@dataclass(frozen=True, eq=False)
class Completion:
    """The observed cloud completed with a hypothesised back surface.

    Attributes
    ----------
    cloud : OrientedPoints
        Observed points first, then hypothesised ones (object frame).
    hypothesised : ndarray, shape (N,), bool
        Which points are hypothesised.
    solid_index : ndarray, shape (K, 3), int
        Lattice indices (centre = index · voxel) of the carved solid.
    voxel_size : float
    """

    cloud: OrientedPoints
    hypothesised: np.ndarray
    solid_index: np.ndarray
    voxel_size: float

    @property
    def n_hypothesised_voxels(self) -> int:
        """Hypothesised surface voxels."""
        return int(self.hypothesised.sum())


def _free_in_view(centres_world: np.ndarray, view: View, v: float, margin: float, chunk: int = 20_000) -> np.ndarray:
    """Voxels a view saw through (module notes): none of each voxel's 27 sample points at or behind the surface
    measured at its pixel (within ``margin``), and at least half of them measured in front of it."""
    cam = view.camera
    g = (np.arange(3) - 1) * (v / 3)
    offsets = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    free = np.zeros(len(centres_world), bool)
    for a in range(0, len(centres_world), chunk):
        pts = (centres_world[a:a + chunk, None, :] + offsets[None]).reshape(-1, 3)
        u, vv, z = cam.project(pts)
        ok = np.isfinite(u) & np.isfinite(vv) & (z > 1e-6)
        ui = np.where(ok, np.floor(np.where(ok, u, 0) + 0.5), -1)
        vi = np.where(ok, np.floor(np.where(ok, vv, 0) + 0.5), -1)
        ok &= (ui >= 0) & (ui < cam.width) & (vi >= 0) & (vi < cam.height)
        d = np.zeros(len(pts))
        d[ok] = view.depth[vi[ok].astype(np.int64), ui[ok].astype(np.int64)]
        measured = ok & (d > 0)
        ahead = measured & (z < d - margin)
        n = len(offsets)
        free[a:a + chunk] = ((measured & ~ahead).reshape(-1, n).sum(axis=1) == 0) & (ahead.reshape(-1, n).sum(axis=1) * 2 >= n)
    return free


def carve_solid(observed: OrientedPoints, views: list[View], obj2world: np.ndarray, voxel_size: float,
                config: CompletionConfig = CompletionConfig()) -> np.ndarray:
    """Lattice indices (K, 3) of the carved solid (see module notes).

    Parameters
    ----------
    observed : OrientedPoints
        The object's observed points, object frame (plane z = 0).
    views : list of View
        The depth views (world frame cameras) the points came from.
    obj2world : ndarray, shape (4, 4)
    voxel_size : float
        Metres (the model's voxel).
    """
    v = float(voxel_size)
    p = observed.points
    if len(p) < 3:
        raise VoxgraspError("too few observed points to complete the object")
    idx_obs = np.floor(p / v + 0.5).astype(np.int64)
    k_top = int(idx_obs[:, 2].max())
    if k_top < 1:
        raise VoxgraspError("the observed object is flat on the plane: nothing to grasp")
    xy = p[:, :2]
    # the footprint may reach beyond the visible outline into each camera's shadow (the far side of a
    # bulging object is hidden below its outline): add the outline moved away from every camera
    w2o = np.linalg.inv(obj2world)
    hull_pts = [xy]
    centroid = p.mean(axis=0)
    for view in views:
        c = w2o[:3, :3] @ view.camera.centre + w2o[:3, 3]
        away = (centroid - c)[:2]
        if config.occluded_extension > 0 and np.linalg.norm(away) > 1e-9:
            hull_pts.append(xy + config.occluded_extension * away / np.linalg.norm(away))
    xy_ext = np.concatenate(hull_pts)
    lo = np.floor(xy_ext.min(axis=0) / v + 0.5).astype(np.int64) - 1
    hi = np.floor(xy_ext.max(axis=0) / v + 0.5).astype(np.int64) + 1
    I, J = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    cols = np.column_stack([I.ravel(), J.ravel()])
    cxy = cols * v
    try:
        hull = ConvexHull(xy_ext)
        # inside the hull grown by the margin: every facet's signed distance at most the margin
        inside = (cxy @ hull.equations[:, :2].T + hull.equations[:, 2]).max(axis=1) <= config.footprint_margin * v
    except Exception:  # degenerate (collinear) footprint: the columns holding points
        inside = np.zeros(len(cols), bool)
    occupied = np.unique((idx_obs[:, 0] - lo[0]) * (hi[1] - lo[1] + 1) + (idx_obs[:, 1] - lo[1]))
    inside |= np.isin((cols[:, 0] - lo[0]) * (hi[1] - lo[1] + 1) + (cols[:, 1] - lo[1]), occupied)
    cols = cols[inside]
    ks = np.arange(1, k_top + 1)
    grid = np.column_stack([np.repeat(cols, len(ks), axis=0), np.tile(ks, len(cols))])
    centres_world = (grid * v) @ obj2world[:3, :3].T + obj2world[:3, 3]
    free = np.zeros(len(grid), bool)
    for view in views:
        free |= _free_in_view(centres_world, view, v, config.free_margin)
    solid = grid[~free]
    # keep what connects to the observed surface (26-connected), drop carving leftovers
    glo = grid.min(axis=0)
    shape = tuple(grid.max(axis=0) - glo + 1)
    occ = np.zeros(shape, bool)
    occ[tuple((solid - glo).T)] = True
    obs_in = idx_obs[(idx_obs[:, 2] >= 1)] - glo
    obs_in = obs_in[((obs_in >= 0) & (obs_in < np.array(shape))).all(axis=1)]
    occ[tuple(obs_in.T)] = True  # observed voxels are solid whatever the carving says
    lab, _ = ndimage.label(occ, structure=ndimage.generate_binary_structure(3, 3))
    keep = np.unique(lab[tuple(obs_in.T)])
    keep = keep[keep > 0]
    occ &= np.isin(lab, keep)
    return np.argwhere(occ) + glo


def complete_cloud(observed: OrientedPoints, views: list[View], obj2world: np.ndarray, voxel_size: float,
                   config: CompletionConfig = CompletionConfig(), *, min_points: int = 3) -> Completion:
    """The observed points plus a hypothesised back surface on the carved solid (see module notes)."""
    v = float(voxel_size)
    solid_idx = carve_solid(observed, views, obj2world, v, config)
    glo = solid_idx.min(axis=0) - 2
    shape = tuple(solid_idx.max(axis=0) - glo + 3)
    occ = np.zeros(shape, bool)
    occ[tuple((solid_idx - glo).T)] = True
    # the desk below the object counts as solid: no boundary, no normal towards it
    below = -glo[2]  # grid layer of lattice z index 0
    ext = occ.copy()
    if 0 <= below < shape[2]:
        ext[:, :, : below + 1] |= ndimage.binary_dilation(occ.any(axis=2), iterations=2)[:, :, None]
    interior = ndimage.binary_erosion(ext, structure=ndimage.generate_binary_structure(3, 1), border_value=0)
    boundary = occ & ~interior
    b_idx = np.argwhere(boundary) + glo
    centres = b_idx * v
    d, _ = cKDTree(observed.points).query(centres, k=1)
    hyp = d > config.seen_distance * v
    smooth = ndimage.gaussian_filter(ext.astype(np.float64), sigma=config.normal_sigma)
    grad = np.stack(np.gradient(smooth), axis=-1)
    g = -grad[tuple((b_idx[hyp] - glo).T)]
    length = np.linalg.norm(g, axis=1)
    ok = length > 1e-9
    h_centres = centres[hyp][ok]
    h_normals = g[ok] / length[ok, None]
    reps = max(int(config.points_per_voxel), int(min_points))
    hp = np.repeat(h_centres, reps, axis=0)
    hn = np.repeat(h_normals, reps, axis=0)
    cloud = OrientedPoints(np.concatenate([observed.points, hp]), np.concatenate([observed.normals, hn]))
    flags = np.concatenate([np.zeros(len(observed), bool), np.ones(len(hp), bool)])
    return Completion(cloud, flags, solid_idx, v)


def partial_view_model(observed: OrientedPoints, views: list[View], obj2world: np.ndarray, voxel: VoxelConfig = VoxelConfig(),
                       config: CompletionConfig = CompletionConfig()) -> tuple[VoxelModel, Completion]:
    """A voxel model of a partially seen object: observed + hypothesised surface, carved solid.

    Parameters
    ----------
    observed : OrientedPoints
        The object's points in the object frame (plane z = 0), e.g. ``Segmentation.object``.
    views : list of View
    obj2world : ndarray, shape (4, 4)
    voxel : VoxelConfig
    config : CompletionConfig

    Returns
    -------
    model : VoxelModel
        ``solid`` is the carved solid united with the model's own fill.
    completion : Completion
    """
    comp = complete_cloud(observed, views, obj2world, voxel.voxel_size, config, min_points=voxel.min_points)
    model = build_voxel_model(comp.cloud, voxel)
    solid = model.solid.copy()
    g = comp.solid_index - model.origin_index
    inside = ((g >= 0) & (g < np.array(model.shape))).all(axis=1)
    solid[tuple(g[inside].T)] = True
    warnings = tuple(w for w in model.warnings if "holes" not in w)  # the carved solid replaces the flood fill's guess
    return dataclasses.replace(model, solid=solid, warnings=warnings), comp
