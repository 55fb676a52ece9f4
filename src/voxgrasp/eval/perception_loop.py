"""Perception in the loop, measured: the robot's camera (a MuJoCo render) → a model → a grasp.

Two paths, each against the truth the simulator knows:

* :func:`white_object_figures` — RGB only, known poses: a **plain white** object (no texture at all)
  on a dark desk, rendered from a ring of poses, goes through ``reconstruct`` with the poses and
  the silhouettes (visual hull fused with whatever the features triangulate); the model's
  projections are compared with the true silhouettes (MuJoCo's segmentation), the model with the
  true box, and the best grasp with the best grasp on the true box.
* :func:`depth_figures` — depth views with a Kinect-v1 sensor's noise
  (:class:`~voxgrasp.perception.fusion.DepthNoise`) fused by TSDF on the planner's lattice, the unseen
  rest completed as :mod:`voxgrasp.perception.partial_view` does, for 1, 2, 4, 8 views.

The scene is :func:`voxgrasp.sim.camera.desk_scene_xml` (a box on a desk, world = object frame,
desk at ``z = 0``) with cameras on rings looking at the object; the robot's own pick world will
replace it (poses from forward kinematics) without changing these functions, which take poses.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["depth_figures", "judge_on_box", "next_view_figures", "next_view_loop", "robot_reach", "strict_view_count_figures", "ycb_next_view_figures", "ycb_view_count_figures", "ring_poses", "views_to_folder", "white_object_figures"]


def ring_poses(target, *, n: int, distance: float, elevations_deg=(35.0,), start_deg: float = 0.0) -> list[np.ndarray]:
    """``world2cam`` of ``n`` cameras on a ring around ``target`` looking at it (elevations alternate)."""
    from voxgrasp.sim.camera import look_at

    target = np.asarray(target, float)
    out = []
    for k in range(n):
        az = np.deg2rad(start_deg) + 2 * np.pi * k / n
        el = np.deg2rad(elevations_deg[k % len(elevations_deg)])
        eye = target + distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        out.append(look_at(eye, target))
    return out


def views_to_folder(views, folder: str | os.PathLike):
    """Write rendered views as PNG images with a voxgrasp calibration JSON; return the Calibration."""
    from PIL import Image

    from voxgrasp.perception.acquisition.calibration import Calibration, CameraView, write_calibration_json

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cams = []
    for k, v in enumerate(views):
        name = f"view{k:03d}.png"
        Image.fromarray(v.rgb).save(folder / name)
        cams.append(CameraView(name, v.intrinsics.K, v.world2cam, v.intrinsics.width, v.intrinsics.height))
    cal = Calibration(tuple(cams))
    write_calibration_json(folder / "calibration.json", cal)
    return cal


def _truth_plan(box_size, seed: int):
    from voxgrasp.core.planner import PlanConfig, plan
    from voxgrasp.core.search import SearchConfig
    from voxgrasp.perception.objects import box

    pcfg = PlanConfig(search=SearchConfig(support_z=0.0))
    return pcfg, plan(box(20_000, size=tuple(box_size), rng=np.random.default_rng(seed)), pcfg, top=5)


def judge_on_box(box_size, result, pcfg, top: int = 5) -> dict:
    """The planned grasps judged on the true box (MuJoCo, :class:`voxgrasp.sim.judge.Judge`, default trial).

    Returns ``top1`` (the best grasp held), ``held`` (how many of the first ``top``), ``reasons``.
    """
    import trimesh

    from voxgrasp.sim.convex import ConvexParts
    from voxgrasp.sim.judge import Judge

    if not result.grasps:
        return {"top1": False, "held": 0, "reasons": []}
    m = trimesh.creation.box(extents=box_size)
    m.apply_translation([0, 0, box_size[2] / 2])
    judge = Judge(ConvexParts((np.asarray(m.vertices),), (np.asarray(m.faces),), "hull"), pcfg.hand)
    reasons = [judge.trial(g.hand2obj, g.width, g.clearance).reason for g in result.grasps[:top]]
    return {"top1": reasons[0] == "success", "held": sum(r == "success" for r in reasons), "reasons": reasons}


def _surface_coverage(points: np.ndarray, box_size, tol: float = 0.002, seed: int = 0) -> float:
    """Fraction of the box's surface above 4 mm (sides and top) within ``tol`` of a point."""
    import trimesh
    from scipy.spatial import cKDTree

    m = trimesh.creation.box(extents=box_size)
    m.apply_translation([0, 0, box_size[2] / 2])
    S, _ = trimesh.sample.sample_surface_even(m, 20_000, seed=seed)
    S = S[S[:, 2] > 0.004]
    return float((cKDTree(points).query(S)[0] < tol).mean()) if len(points) else 0.0


def white_object_figures(*, n_views: int = 16, size=(640, 480), box_size=(0.06, 0.09, 0.10), distance: float = 0.45,
                         threshold: float = 60.0, elevations_deg=(35.0, 8.0), seed: int = 0, workdir: str | os.PathLike | None = None) -> dict:
    """Render a plain white box on a dark desk, reconstruct it from RGB with known poses, plan on it.

    Returns
    -------
    dict
        registered, sparse_points, patch_points, hull counts, coverage (of the true silhouettes, 2 px),
        coverage_patches (the triangulated points alone), dist_median_m / dist_p99_m (to the true
        box), surface_coverage (box surface within 2 mm), seconds (render, reconstruct), and the plan
        comparison with the true box.
    """
    from voxgrasp.eval.acquisition import silhouette_coverage
    from voxgrasp.perception.acquisition.pipeline import AcquisitionConfig, close_on_support, compare_best, reconstruct
    from voxgrasp.perception.acquisition.render import box_surface_distance
    from voxgrasp.perception.acquisition.triangle_patches import Crop
    from voxgrasp.perception.acquisition.visual_hull import HullConfig
    from voxgrasp.core.planner import plan
    from voxgrasp.sim.camera import Intrinsics, SceneRenderer, desk_scene_xml

    bs = np.asarray(box_size, float)
    w, h = int(size[0]), int(size[1])
    intr = Intrinsics(width=w, height=h, fy=0.5 * h / np.tan(np.deg2rad(22.5)), near=0.05, far=3.0)
    poses = ring_poses([0.0, 0.0, bs[2] / 2], n=n_views, distance=distance, elevations_deg=elevations_deg, start_deg=7.0 * seed)
    t0 = time.perf_counter()
    with SceneRenderer(desk_scene_xml(box_size=bs, desk_size=1.5), intr) as r:
        views = r.render_all(poses)
    t_render = time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="voxgrasp-white-") as tmp:
        folder = Path(workdir) if workdir else Path(tmp)
        cal = views_to_folder(views, folder)
        crop = Crop(lo=[-bs[0] / 2 - 0.01, -bs[1] / 2 - 0.01, 0.003], hi=[bs[0] / 2 + 0.01, bs[1] / 2 + 0.01, bs[2] + 0.01])
        cfg = AcquisitionConfig(hull=HullConfig(threshold=threshold))
        t1 = time.perf_counter()
        acq = reconstruct(folder, calibration=cal, crop=crop, config=cfg)
        t_rec = time.perf_counter() - t1
    true_masks = [v.object_mask for v in views]
    p = acq.cloud.points
    cov = silhouette_coverage(p, cal, true_masks, radius_px=2.0)
    cov_p = silhouette_coverage(acq.patches.cloud.points, cal, true_masks, radius_px=2.0) if len(acq.patches.cloud) else {"mean": 0.0}
    dist, _ = box_surface_distance(p, bs)
    out = {
        "views": n_views, "size": [w, h], "box_size_m": bs.tolist(), "threshold": threshold,
        "registered": len(acq.sfm.images), "sparse_points": len(acq.sfm.points), "patch_points": len(acq.patches.cloud),
        "hull": acq.hull, "oriented_points": len(p),
        "coverage": cov["mean"], "coverage_min_view": float(np.min(cov["per_view"])), "coverage_patches": cov_p["mean"],
        "dist_median_m": float(np.median(dist)), "dist_p99_m": float(np.percentile(dist, 99)),
        "surface_coverage_2mm": _surface_coverage(p, bs),
        "render_s": t_render, "reconstruct_s": t_rec, "timings_s": {k: round(v, 3) for k, v in acq.timings.items()},
    }
    pcfg, truth = _truth_plan(bs, seed)
    res = plan(close_on_support(acq.cloud, support_z=0.0), pcfg, top=5)
    out["plan"] = {**compare_best(res, truth), "feasible": res.n_feasible, "judged": judge_on_box(bs, res, pcfg)}
    if not res.grasps:
        out["plan"]["why_none"] = res.why_none()
    return out


def depth_figures(*, view_counts=(1, 2, 4, 8), size=(640, 480), box_size=(0.06, 0.09, 0.10), distance: float = 0.6,
                  seed: int = 0, noise=True) -> list[dict]:
    """Fuse 1, 2, 4, 8 noisy depth views of a box on the desk by TSDF; complete; plan; compare with the truth.

    The first ``n`` poses of one 8-view ring are used (45° apart, so 2 views see two sides).
    """
    from voxgrasp.core.planner import plan
    from voxgrasp.core.voxel_model import VoxelConfig
    from voxgrasp.perception.acquisition.pipeline import compare_best
    from voxgrasp.perception.acquisition.render import box_surface_distance
    from voxgrasp.perception.depth import Camera, View
    from voxgrasp.perception.fusion import DepthNoise, FusionConfig, fuse_depth_views, noisy_depth
    from voxgrasp.perception.partial_view import partial_view_model
    from voxgrasp.sim.camera import Intrinsics, SceneRenderer, desk_scene_xml

    bs = np.asarray(box_size, float)
    w, h = int(size[0]), int(size[1])
    intr = Intrinsics(width=w, height=h, fy=525.0 * h / 480, near=0.1, far=4.0)
    n_max = max(view_counts)
    poses = ring_poses([0.0, 0.0, bs[2] / 2], n=n_max, distance=distance, elevations_deg=(45.0,), start_deg=20.0 + 7.0 * seed)
    order = [0, 4, 2, 6, 1, 5, 3, 7][:n_max] if n_max == 8 else list(range(n_max))
    with SceneRenderer(desk_scene_xml(box_size=bs, desk_size=2.0), intr) as r:
        rendered = [r.render(poses[k]) for k in order]
    rng = np.random.default_rng(seed)
    sensor = DepthNoise()
    views = []
    for v in rendered:
        T = np.linalg.inv(v.world2cam)
        cam = Camera(fx=intr.fy, fy=intr.fy, cx=w / 2 - 0.5, cy=h / 2 - 0.5, width=w, height=h, cam2world=T)  # integer pixel centres
        d = noisy_depth(v.depth, cam, sensor, rng) if noise else v.depth
        views.append(View(np.where(d > 0, d, 0.0), cam))
    vcfg = VoxelConfig()
    fcfg = FusionConfig(voxel_size=vcfg.voxel_size, subdivide=2)
    lo = [-bs[0] / 2 - 0.02, -bs[1] / 2 - 0.02, 0.004]
    hi = [bs[0] / 2 + 0.02, bs[1] / 2 + 0.02, bs[2] + 0.02]
    pcfg, truth = _truth_plan(bs, seed)
    rows = []
    for n in view_counts:
        t0 = time.perf_counter()
        cloud, vol = fuse_depth_views(views[:n], lo, hi, fcfg)
        t_fuse = time.perf_counter() - t0
        dist, _ = box_surface_distance(cloud.points, bs)
        row = {"views": n, "points": len(cloud), "fuse_s": t_fuse, "dist_median_m": float(np.median(dist)),
               "dist_p99_m": float(np.percentile(dist, 99)), "surface_coverage_2mm": _surface_coverage(cloud.points, bs),
               "unknown_fraction": float(vol.unknown.mean())}
        try:
            model, comp = partial_view_model(cloud, views[:n], np.eye(4), vcfg)
            res = plan(model, pcfg, top=5)
            row["plan"] = {**compare_best(res, truth), "feasible": res.n_feasible, "hypothesised_voxels": comp.n_hypothesised_voxels,
                           "judged": judge_on_box(bs, res, pcfg)}
            if not res.grasps:
                row["plan"]["why_none"] = res.why_none()
        except VoxgraspError as exc:
            row["plan"] = {"error": exc.reason if hasattr(exc, "reason") else str(exc)}
        rows.append(row)
    return rows


def next_view_loop(scene_xml: str, lo, hi, *, size=(640, 480), distance: float = 0.6, seed: int = 0, noise: bool = True,
                   config=None, pcfg=None, reach=None) -> dict:
    """The robot chooses its depth views (:mod:`voxgrasp.perception.next_view`) until the top grasp's contacts are seen.

    Candidates: 12 azimuths x elevations 50° and 20° around the region's centre at ``distance``; the
    first view is the candidate at azimuth ``20° + 7° seed``, elevation 50°.  Each view is rendered
    (:class:`voxgrasp.sim.camera.SceneRenderer`), given the sensor's noise, fused by TSDF over
    ``[lo, hi]`` (object frame = world, desk at ``z = 0``), completed and planned on.

    Returns
    -------
    dict
        ``views_used``, ``chosen`` (azimuth, elevation) per view, ``steps`` (per view: points, unknown
        fraction, feasible grasps, whether the top grasp's contacts were seen, the next view's gain),
        ``contacts_seen``, and ``result`` (the last :class:`~voxgrasp.core.planner.PlanResult`, not JSON).

    With ``reach`` (a function of the wanted ``world2cam`` list returning
    :class:`~voxgrasp.eval.robot_camera.ReachedView` objects, e.g. :func:`voxgrasp.eval.robot_camera.reach_views`
    bound to the robot and the object's place), the candidates are the views the robot can take, each
    rendered and fused at the camera pose of its forward kinematics; ``robot_views`` reports the chosen
    ones' base poses and how far each came from the wanted view, ``candidates_reachable`` how many of the
    24 the robot can take.
    """
    from voxgrasp.core.planner import PlanConfig, plan
    from voxgrasp.core.search import SearchConfig
    from voxgrasp.core.voxel_model import VoxelConfig
    from voxgrasp.perception.depth import Camera, View
    from voxgrasp.perception.fusion import DepthNoise, FusionConfig, fuse_depth_views, noisy_depth
    from voxgrasp.perception.next_view import NbvConfig, contacts_seen, view_gains
    from voxgrasp.perception.partial_view import partial_view_model
    from voxgrasp.sim.camera import Intrinsics, SceneRenderer

    cfg = config or NbvConfig()
    pcfg = pcfg or PlanConfig(search=SearchConfig(support_z=0.0))
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    w, h = int(size[0]), int(size[1])
    intr = Intrinsics(width=w, height=h, fy=525.0 * h / 480, near=0.1, far=4.0)
    target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] / 2]
    labels, poses = [], []
    for el in (50.0, 20.0):
        poses += ring_poses(target, n=12, distance=distance, elevations_deg=(el,), start_deg=20.0 + 7.0 * seed)
        labels += [(round((20.0 + 7.0 * seed + 30.0 * k) % 360, 1), el) for k in range(12)]
    reached = None
    if reach is not None:
        every = list(reach(poses))
        keep = [i for i, r in enumerate(every) if r.reachable]
        reached, labels = [every[i] for i in keep], [labels[i] for i in keep]
        poses = [r.world2cam for r in reached]
        if not poses:
            raise VoxgraspError("the robot can take none of the candidate views")
    cams = [Camera(fx=intr.fy, fy=intr.fy, cx=w / 2 - 0.5, cy=h / 2 - 0.5, width=w, height=h, cam2world=np.linalg.inv(T)) for T in poses]
    rng = np.random.default_rng(seed)
    sensor = DepthNoise()
    vcfg = VoxelConfig()
    fcfg = FusionConfig(voxel_size=vcfg.voxel_size, subdivide=2)
    chosen, views, steps = [0], [], []
    res = None
    t0 = time.perf_counter()
    with SceneRenderer(scene_xml, intr) as r:
        while True:
            k = chosen[-1]
            d = r.render(poses[k]).depth
            d = noisy_depth(d, cams[k], sensor, rng) if noise else d
            views.append(View(np.where(d > 0, d, 0.0), cams[k]))
            cloud, vol = fuse_depth_views(views, lo, hi, fcfg)
            model, _ = partial_view_model(cloud, views, np.eye(4), vcfg)
            res = plan(model, pcfg, top=cfg.top)
            step = {"view": labels[k], "points": len(cloud), "unknown_fraction": float(vol.unknown.mean()), "feasible": res.n_feasible}
            if res.grasps:
                g = res.grasps[0]
                step["top_contacts_seen"] = contacts_seen(cloud.points, np.stack([g.contact1, g.contact2]), cfg.seen_distance)
            else:
                step["top_contacts_seen"] = False
            steps.append(step)
            if step["top_contacts_seen"] or len(views) >= cfg.max_views:
                break
            contacts = np.concatenate([np.stack([g.contact1, g.contact2]) for g in res.grasps]) if res.grasps else cloud.points
            rest = [c for c in range(len(poses)) if c not in chosen]
            gains = view_gains(vol, [cams[c] for c in rest], contacts, cloud.points, cfg)
            if gains.max() <= 0:
                step["stop"] = "no candidate sees unknown space near the contacts"
                break
            chosen.append(rest[int(np.argmax(gains))])
            step["next_gain"] = int(gains.max())
    out = {"views_used": len(views), "chosen": [labels[c] for c in chosen], "steps": steps,
           "contacts_seen": steps[-1]["top_contacts_seen"], "seconds": time.perf_counter() - t0, "result": res}
    if reached is not None:
        out["camera_poses"] = "forward kinematics of the robot's IK solutions (base pose and arm joints)"
        out["candidates_reachable"] = len(reached)
        out["robot_views"] = [reached[c].to_dict() for c in chosen]
    return out


def robot_reach():
    """:func:`voxgrasp.eval.robot_camera.reach_views` for the Katana on its base in the shipped room, the object
    where the pick puts it (on the desk at (4.1, 2.5)), base poses checked against the room's map."""
    from functools import partial

    from voxgrasp.eval.robot_camera import reach_views
    from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, BaseConfig, example_room_path, read_map
    from voxgrasp.robot.search import object_pose

    return partial(reach_views, obj2world=object_pose(*EXAMPLE_ROOM_OBJECT), grid=read_map(example_room_path()),
                   footprint=BaseConfig().footprint())


def next_view_figures(*, box_size=(0.06, 0.09, 0.10), size=(640, 480), distance: float = 0.6, seed: int = 0,
                      noise: bool = True, config=None, robot: bool = False) -> dict:
    """:func:`next_view_loop` on a box; the final plan against the plan on the true box, both judged on it.
    ``robot``: only the views the Katana on its base can take, each at its forward kinematics (:func:`robot_reach`)."""
    from voxgrasp.perception.acquisition.pipeline import compare_best
    from voxgrasp.sim.camera import desk_scene_xml

    bs = np.asarray(box_size, float)
    pcfg, truth = _truth_plan(bs, seed)
    lo = [-bs[0] / 2 - 0.02, -bs[1] / 2 - 0.02, 0.004]
    hi = [bs[0] / 2 + 0.02, bs[1] / 2 + 0.02, bs[2] + 0.02]
    out = next_view_loop(desk_scene_xml(box_size=bs, desk_size=2.0), lo, hi, size=size, distance=distance, seed=seed, noise=noise,
                         config=config, pcfg=pcfg, reach=robot_reach() if robot else None)
    res = out.pop("result")
    out["plan"] = ({**compare_best(res, truth), "feasible": res.n_feasible, "judged": judge_on_box(bs, res, pcfg)}
                   if res is not None and res.grasps else {"feasible": 0})
    out["truth_judged"] = judge_on_box(bs, truth, pcfg)
    return out


def ycb_next_view_figures(names, *, seed: int = 0, size=(640, 480), distance: float = 0.6, n_points: int = 10_000,
                          robot: bool = False) -> list[dict]:
    """YCB objects in their resting pose: the grasp planned on the robot's own views (:func:`next_view_loop`)
    beside the grasp planned on the sampled full cloud (everything but the underside, no noise), both
    judged on the true mesh (:class:`voxgrasp.sim.judge.Judge`, default trial).  ``robot``: only views the
    Katana on its base can take, each at its forward kinematics (:func:`robot_reach`)."""
    import trimesh

    from voxgrasp.core.planner import PlanConfig, plan
    from voxgrasp.core.search import SearchConfig
    from voxgrasp.eval.ycb import load_ycb, observed_cloud
    from voxgrasp.sim.camera import desk_scene_xml
    from voxgrasp.sim.judge import Judge

    pcfg = PlanConfig(search=SearchConfig(support_z=0.0))
    rows = []
    for name in names:
        obj = load_ycb(name)
        judge = Judge(obj.parts, pcfg.hand)
        row = {"object": name, "seed": seed}
        full = plan(observed_cloud(obj, n_points=n_points, seed=seed), pcfg, top=1)
        row["full_cloud_top1"] = bool(full.grasps) and judge.trial(full.grasps[0].hand2obj, full.grasps[0].width,
                                                                  full.grasps[0].clearance).reason == "success"
        with tempfile.TemporaryDirectory(prefix="voxgrasp-ycb-") as tmp:
            stl = Path(tmp) / "object.stl"
            trimesh.Trimesh(obj.vertices, obj.faces, process=False).export(stl)
            lo = obj.vertices.min(0) - [0.02, 0.02, 0.0]
            hi = obj.vertices.max(0) + 0.02
            lo[2] = 0.004
            try:
                out = next_view_loop(desk_scene_xml(mesh_file=stl, desk_size=2.0), lo, hi, size=size, distance=distance,
                                     seed=seed, pcfg=pcfg, reach=robot_reach() if robot else None)
            except VoxgraspError as exc:
                row.update({"error": str(exc), "views_top1": False})
                rows.append(row)
                continue
        res = out.pop("result")
        row.update({k: out[k] for k in ("views_used", "contacts_seen", "seconds", "candidates_reachable") if k in out})
        row["views_top1"] = bool(res.grasps) and judge.trial(res.grasps[0].hand2obj, res.grasps[0].width,
                                                            res.grasps[0].clearance).reason == "success"
        if res.grasps:
            row["views_reason"] = judge.trial(res.grasps[0].hand2obj, res.grasps[0].width, res.grasps[0].clearance).reason
        else:
            row["views_reason"] = "no grasp: " + res.why_none()
        rows.append(row)
    return rows



@contextlib.contextmanager
def _mesh_desk_scene(obj):
    """The MuJoCo desk scene (:func:`voxgrasp.sim.camera.desk_scene_xml`) with the object's mesh, valid inside the block
    (the mesh is written to a temporary STL file the scene refers to)."""
    import trimesh

    from voxgrasp.sim.camera import desk_scene_xml

    with tempfile.TemporaryDirectory(prefix="voxgrasp-scene-") as tmp:
        stl = Path(tmp) / "object.stl"
        trimesh.Trimesh(obj.vertices, obj.faces, process=False).export(stl)
        yield desk_scene_xml(mesh_file=stl, desk_size=2.0)


def _noisy_depth_views(obj, world2cams, intr, rng) -> list:
    """The object's mesh on the desk scene rendered from each ``world2cam`` (object frame), with the sensor's noise."""
    from voxgrasp.perception.depth import Camera, View
    from voxgrasp.perception.fusion import DepthNoise, noisy_depth
    from voxgrasp.sim.camera import SceneRenderer

    w, h = intr.width, intr.height
    views = []
    with _mesh_desk_scene(obj) as scene:
        with SceneRenderer(scene, intr) as r:
            for w2c in world2cams:
                cam = Camera(fx=intr.fy, fy=intr.fy, cx=w / 2 - 0.5, cy=h / 2 - 0.5, width=w, height=h, cam2world=np.linalg.inv(w2c))
                d = noisy_depth(r.render(w2c).depth, cam, DepthNoise(), rng)
                views.append(View(np.where(d > 0, d, 0.0), cam))
    return views

def ycb_view_count_figures(names, *, view_counts=(1, 2, 4, 8), seed: int = 0, size=(640, 480), distance: float = 0.6) -> list[dict]:
    """YCB objects seen from a fixed ring of 8 noisy depth views (45° elevation, first ``n`` in the order
    0°, 180°, 90°, 270°, ...): per view count, whether the top-1 planned on the fused, completed model
    holds on the true mesh."""
    from voxgrasp.core.planner import PlanConfig, plan
    from voxgrasp.core.search import SearchConfig
    from voxgrasp.core.voxel_model import VoxelConfig
    from voxgrasp.eval.ycb import load_ycb
    from voxgrasp.perception.fusion import FusionConfig, fuse_depth_views
    from voxgrasp.perception.partial_view import partial_view_model
    from voxgrasp.sim.camera import Intrinsics
    from voxgrasp.sim.judge import Judge

    pcfg = PlanConfig(search=SearchConfig(support_z=0.0))
    w, h = int(size[0]), int(size[1])
    intr = Intrinsics(width=w, height=h, fy=525.0 * h / 480, near=0.1, far=4.0)
    vcfg = VoxelConfig()
    fcfg = FusionConfig(voxel_size=vcfg.voxel_size, subdivide=2)
    order = [0, 4, 2, 6, 1, 5, 3, 7]
    rows = []
    for name in names:
        obj = load_ycb(name)
        judge = Judge(obj.parts, pcfg.hand)
        lo = obj.vertices.min(0) - [0.02, 0.02, 0.0]
        hi = obj.vertices.max(0) + 0.02
        lo[2] = 0.004
        target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] / 2]
        poses = ring_poses(target, n=8, distance=distance, elevations_deg=(45.0,), start_deg=20.0 + 7.0 * seed)
        views = _noisy_depth_views(obj, [poses[k] for k in order[: max(view_counts)]], intr, np.random.default_rng(seed))
        row = {"object": name, "seed": seed}
        for n in view_counts:
            try:
                cloud, _ = fuse_depth_views(views[:n], lo, hi, fcfg)
                model, _ = partial_view_model(cloud, views[:n], np.eye(4), vcfg)
                res = plan(model, pcfg, top=1)
                row[f"top1_{n}"] = bool(res.grasps) and judge.trial(res.grasps[0].hand2obj, res.grasps[0].width,
                                                                   res.grasps[0].clearance).reason == "success"
            except VoxgraspError:
                row[f"top1_{n}"] = False
        rows.append(row)
    return rows


def strict_view_count_figures(names, *, view_counts=(1, 2, 4, 8), seed: int = 0, size=(640, 480), distance: float = 0.6,
                              elevation_deg: float = 20.0, robot: bool = True, n_points: int = 10_000,
                              chosen_views: int = 4) -> list[dict]:
    """The grasp planned on the robot's own depth views against the grasp planned on the sampled cloud, both
    judged by the strict judge on the true mesh (issue 25, item 5).

    Each object (a YCB name or ``heldout:NAME``, in its ``holdable`` pose) is seen from a ring of 8 noisy depth
    views at ``elevation_deg`` (first ``n`` in the order 0°, 180°, 90°, 270°, ...); with ``robot`` only the
    views the Katana on its base reaches, each rendered at its forward-kinematics pose (:func:`robot_reach`).
    For each view count the views are fused (TSDF on the planner's lattice), the unseen rest completed, and
    the ``default`` preset plans on the model (desk at z = 0); the full-cloud plan uses ``n_points`` samples of
    the true surface without the underside and with the paper's shape error.  Judge:
    :class:`voxgrasp.sim.strict.StrictJudge` with the object's published mass (YCB) or the mass sweep.

    With ``chosen_views`` > 0 the robot also chooses its views (:func:`next_view_loop` with
    ``NbvConfig(max_views=chosen_views)``: it stops when the top grasp's contacts have been seen, or after
    ``chosen_views``); ``chosen`` is that grasp's verdict and ``chosen_views_used`` how many views it took.
    """
    import dataclasses

    from voxgrasp.core.config import load_config
    from voxgrasp.core.planner import plan
    from voxgrasp.core.voxel_model import VoxelConfig
    from voxgrasp.eval.masses import ycb_mass
    from voxgrasp.eval.ycb import load_ycb, observed_cloud
    from voxgrasp.perception.fusion import FusionConfig, fuse_depth_views
    from voxgrasp.perception.partial_view import partial_view_model
    from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR
    from voxgrasp.sim.camera import Intrinsics
    from voxgrasp.sim.strict import StrictJudge

    base = load_config(None)
    pcfg = dataclasses.replace(base, search=dataclasses.replace(base.search, support_z=0.0))
    w, h = int(size[0]), int(size[1])
    intr = Intrinsics(width=w, height=h, fy=525.0 * h / 480, near=0.1, far=4.0)
    vcfg = VoxelConfig()
    fcfg = FusionConfig(voxel_size=vcfg.voxel_size, subdivide=2)
    order = [0, 4, 2, 6, 1, 5, 3, 7]
    reach = robot_reach() if robot else None
    rows = []
    for name in names:
        if name.startswith("heldout:"):
            from voxgrasp.eval.heldout import load_heldout

            obj, mass = load_heldout(name.split(":", 1)[1], pose="holdable"), None
        else:
            obj, mass = load_ycb(name, pose="holdable"), ycb_mass(name)
        judge = StrictJudge(obj.parts, pcfg.hand, mass=mass)

        def held(result) -> str:
            if not result.grasps:
                return "no_grasp"
            g = result.grasps[0]
            return judge.trial(g.hand2obj, g.width, g.clearance).reason

        row = {"object": name, "seed": seed}
        row["full_cloud"] = held(plan(observed_cloud(obj, n_points=n_points, seed=seed, shape_error=PAPER_SHAPE_ERROR), pcfg, top=1))
        lo = obj.vertices.min(0) - [0.02, 0.02, 0.0]
        hi = obj.vertices.max(0) + 0.02
        lo[2] = 0.004
        target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] / 2]
        ring = ring_poses(target, n=8, distance=distance, elevations_deg=(elevation_deg,), start_deg=20.0 + 7.0 * seed)
        poses = [ring[k] for k in order]
        if reach is not None:
            poses = [r.world2cam for r in reach(poses) if r.reachable]
        row["views_reachable"] = len(poses)
        views = _noisy_depth_views(obj, poses[: max(view_counts)], intr, np.random.default_rng(seed))
        for n in view_counts:
            if n > len(views):
                row[f"views_{n}"] = "fewer views reachable"
                continue
            try:
                cloud, _ = fuse_depth_views(views[:n], lo, hi, fcfg)
                model, _ = partial_view_model(cloud, views[:n], np.eye(4), vcfg)
                row[f"views_{n}"] = held(plan(model, pcfg, top=1))
            except VoxgraspError as exc:
                row[f"views_{n}"] = f"error: {str(exc).splitlines()[0]}"
        if chosen_views > 0:
            row.update(_chosen_views(obj, lo, hi, seed=seed, size=size, distance=distance, pcfg=pcfg, reach=reach,
                                     max_views=chosen_views, held=held))
        rows.append(row)
    return rows


def _chosen_views(obj, lo, hi, *, seed, size, distance, pcfg, reach, max_views, held) -> dict:
    """The robot's own choice of views (:func:`next_view_loop`) of a mesh object on the desk, its top grasp judged."""
    from voxgrasp.perception.next_view import NbvConfig

    with _mesh_desk_scene(obj) as scene:
        try:
            out = next_view_loop(scene, lo, hi, size=size, distance=distance,
                                 seed=seed, config=NbvConfig(max_views=max_views), pcfg=pcfg, reach=reach)
        except VoxgraspError as exc:
            return {"chosen": f"error: {str(exc).splitlines()[0]}", "chosen_views_used": 0}
    return {"chosen": held(out["result"]), "chosen_views_used": out["views_used"],
            "chosen_contacts_seen": bool(out["contacts_seen"])}
