"""Space carving of partial views (perception.partial_view): ray-cast views of a low cube on the desk, an
analytic scene (the slab method), no renderer."""

import numpy as np
import pytest

from voxgrasp.core.oriented_points import OrientedPoints
from voxgrasp.perception.depth import Camera, View
from voxgrasp.perception.partial_view import CompletionConfig, carve_solid
from voxgrasp.perception.scene_render import look_at

HALF = np.array([0.009, 0.009, 0.0083])  # a 18 x 18 x 16.6 mm die resting on z = 0, centred on the z axis
V = 0.005


def _view(azimuth_deg: float, elevation_deg: float = 20.0, distance: float = 0.6) -> tuple[View, np.ndarray, np.ndarray]:
    """Depth of the die and the desk plane from a camera on a ring, and the die's visible points and normals."""
    a, e = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    target = np.array([0.0, 0.0, HALF[2]])
    eye = target + distance * np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    cam = Camera(fx=525.0, fy=525.0, cx=159.5, cy=119.5, width=320, height=240, cam2world=look_at(eye, target))
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    R = cam.cam2world[:3, :3]
    rays = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones(u.shape)], -1).reshape(-1, 3) @ R.T
    centre = np.array([0.0, 0.0, HALF[2]])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (centre - HALF - eye) / rays
        t2 = (centre + HALF - eye) / rays
    t_near = np.minimum(t1, t2).max(axis=1)
    t_far = np.maximum(t1, t2).min(axis=1)
    hit_box = (t_near <= t_far) & (t_near > 0)
    t_desk = np.where(rays[:, 2] < 0, -eye[2] / rays[:, 2], np.inf)
    t = np.where(hit_box, t_near, t_desk)
    depth = np.where(np.isfinite(t), t, 0.0)  # the ray's z-depth: rays have a unit third camera coordinate
    pts = eye + t[hit_box, None] * rays[hit_box]
    face = np.argmax(np.abs(pts - centre) / HALF, axis=1)
    normals = np.zeros_like(pts)
    normals[np.arange(len(pts)), face] = np.sign((pts - centre)[np.arange(len(pts)), face])
    return View(depth.reshape(cam.height, cam.width), cam), pts, normals


@pytest.mark.parametrize("azimuths", [(20.0, 110.0, 200.0, 290.0), (20.0, 200.0)])
def test_low_object_seen_round_about_keeps_no_skirt(azimuths):
    views, pts, nrm = [], [], []
    for az in azimuths:
        view, p, n = _view(az)
        views.append(view)
        pts.append(p)
        nrm.append(n)
    p, n = np.concatenate(pts), np.concatenate(nrm)
    keep = p[:, 2] > 0.004  # as the fusion region starts above the desk
    solid = carve_solid(OrientedPoints(p[keep], n[keep]), views, np.eye(4), V, CompletionConfig())  # the default 12 mm shadow extension
    centres = solid * V
    outside = np.maximum(np.abs(centres[:, :2]) - HALF[:2], 0).max(axis=1)
    # every side was seen: no solid voxel centre beyond the die by more than half a voxel (no skirt on the desk)
    assert outside.max() <= V / 2 + 1e-9
    # and the die's own voxels are all kept (the lattice voxels whose centre lies inside it, above the desk layer)
    g = np.arange(-3, 4)
    I, J, K = np.meshgrid(g, g, np.arange(1, 4), indexing="ij")
    want = np.column_stack([I.ravel(), J.ravel(), K.ravel()])
    inside = (np.abs(want[:, :2] * V) <= HALF[:2]).all(axis=1) & (want[:, 2] * V <= 2 * HALF[2])
    have = {tuple(x) for x in solid}
    assert all(tuple(x) in have for x in want[inside])
