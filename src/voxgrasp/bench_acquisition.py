"""Acquisition figures (issue: Acquisition): rendered box and the Middlebury temple.

``voxgrasp bench --acquisition --out docs/acquisition-bench.md`` runs them (a few minutes on
2 cores: the SfM dominates); they are not part of the default ``make bench``.

Rendered sequence: views of the textured box of :mod:`voxgrasp.render`
(default 24, 640 x 480) with their calibration; oriented points cropped to the
box grown by 10 mm (above 3 mm, off the table) are compared with the true box
surface; the planner runs on the reconstruction (with the desk contact added)
and on points sampled on the true box.

Temple: ``templeSparseRing`` (16 views, Middlebury calibration in metres).
Up is the world ``+y`` axis: the camera ring lies in a plane ``y ≈ 0.16`` m
whose normal is ``y`` (±0.04), every camera looks slightly towards ``-y``
(down), the images show the temple standing on its base on the cloth with
the image's ``+x`` (the calibration's ``+y``) pointing from base to roof, and
the README's tight box spans 160 mm in ``y`` (the temple's height) from
``y = 0.021728`` m, the desk.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from .errors import VoxgraspError

__all__ = [
    "TEMPLE_BBOX",
    "TEMPLE_DIR",
    "TEMPLE_UP",
    "bench_acquisition",
    "compare_best",
    "render_config",
    "rendered_figures",
    "temple_figures",
]

# the Middlebury temple beside the checkout (../shared/data/templeSparseRing), or $VOXGRASP_TEMPLE
TEMPLE_DIR = Path(os.environ.get("VOXGRASP_TEMPLE",
                                 Path(__file__).resolve().parents[3] / "shared" / "data" / "templeSparseRing"))
TEMPLE_BBOX = (np.array([-0.073568, 0.021728, -0.012445]), np.array([0.028855, 0.181892, 0.062736]))
TEMPLE_UP = ("+y", 0.021728)


def render_config():
    """Acquisition options for rendered rings (as ``reconstruct --render-demo``): sequential
    matching, 4096 SIFT features per image, every second pixel of a patch."""
    from .acquisition import AcquisitionConfig
    from .sfm import SfmConfig
    from .triangle_patches import PatchConfig

    return AcquisitionConfig(sfm=SfmConfig(matcher="sequential", max_features=4096), patches=PatchConfig(stride=2))


def compare_best(result, truth) -> dict:
    """Compare the best grasp on a reconstruction with the best on the true shape.

    The face pair is the object-frame axis the closing direction is nearest;
    the centre is the grasp frame's origin.
    """
    if not result.grasps or not truth.grasps:
        return {"same_face_pair": False, "centre_distance_m": float("inf"), "axis": None, "true_axis": None}
    g, t = result.grasps[0], truth.grasps[0]
    a, b = int(np.argmax(np.abs(g.closing))), int(np.argmax(np.abs(t.closing)))
    d = float(np.linalg.norm(g.hand2obj[:3, 3] - t.hand2obj[:3, 3]))
    return {"same_face_pair": a == b, "centre_distance_m": round(d, 6), "axis": "xyz"[a], "true_axis": "xyz"[b],
            "width_m": round(g.width, 6), "true_width_m": round(t.width, 6)}


def _coverage(cloud_points: np.ndarray, size: np.ndarray, seed: int = 0, tol: float = 0.002) -> float:
    """Fraction of the box's visible surface (sides above 4 mm and top) within ``tol`` of a point."""
    import trimesh
    from scipy.spatial import cKDTree

    m = trimesh.creation.box(extents=size)
    m.apply_translation([0, 0, size[2] / 2])
    S, _ = trimesh.sample.sample_surface_even(m, 20_000, seed=seed)
    S = S[S[:, 2] > 0.004]
    return float((cKDTree(cloud_points).query(S)[0] < tol).mean())


def rendered_figures(*, n_views: int = 24, size: tuple = (640, 480), seed: int = 0, workdir: str | os.PathLike | None = None,
                     config=None, plan_too: bool = True) -> dict:
    """Render, reconstruct and measure the box sequence; see the module docstring.

    Returns
    -------
    dict
        registered, views, sparse_points, oriented_points, dist_median_m,
        dist_p99_m, normal_median_deg, coverage, centre_error_mean_m,
        render_s, sfm_s, patches_s and, with ``plan_too``, the planner comparison.
    """
    from .acquisition import close_on_support, reconstruct
    from .calibration import read_calibration
    from .grasp_search import SearchConfig
    from .objects import box
    from .planner import PlanConfig, plan
    from .render import StreamConfig, box_surface_distance, render_stream
    from .triangle_patches import Crop

    with tempfile.TemporaryDirectory(prefix="voxgrasp-bench-acq-") as tmp:
        d = Path(workdir) if workdir else Path(tmp) / "images"
        t0 = time.perf_counter()
        stream = render_stream(d, StreamConfig(n_views=n_views, width=size[0], height=size[1], seed=seed))
        t_render = time.perf_counter() - t0
        bs = stream.box_size
        crop = Crop(lo=[-bs[0] / 2 - 0.01, -bs[1] / 2 - 0.01, 0.003], hi=[bs[0] / 2 + 0.01, bs[1] / 2 + 0.01, bs[2] + 0.01])
        acq = reconstruct(d, calibration=read_calibration(stream.calibration_json), crop=crop, config=config or render_config())
    p, n = acq.cloud.points, acq.cloud.normals
    dist, true_n = box_surface_distance(p, bs)
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n, true_n), -1, 1)))
    out = {
        "views": n_views,
        "size": list(size),
        "registered": len(acq.sfm.images),
        "sparse_points": len(acq.sfm.points),
        "oriented_points": len(p),
        "dist_median_m": float(np.median(dist)),
        "dist_p99_m": float(np.percentile(dist, 99)),
        "normal_median_deg": float(np.median(ang)),
        "coverage": _coverage(p, bs),
        "centre_error_mean_m": float(np.mean(acq.sfm.centre_errors)),
        "render_s": t_render,
        "sfm_s": acq.timings["sfm"],
        "patches_s": acq.timings["patches"],
    }
    if plan_too:
        pcfg = PlanConfig(search=SearchConfig(support_z=0.0))
        res = plan(close_on_support(acq.cloud, support_z=0.0), pcfg, top=5)
        truth = plan(box(20_000, size=tuple(bs), rng=np.random.default_rng(seed)), pcfg, top=5)
        out["plan"] = compare_best(res, truth)
        out["plan"]["feasible"] = res.n_feasible
    return out


def temple_figures(path: str | os.PathLike = TEMPLE_DIR, *, config=None, plan_too: bool = True) -> dict:
    """Reconstruct templeSparseRing with its calibration and measure it; see the module docstring."""
    from .acquisition import AcquisitionConfig, close_on_support, reconstruct
    from .calibration import read_calibration
    from .cli_reconstruct import up_frame
    from .grasp_search import SearchConfig
    from .planner import PlanConfig, plan
    from .triangle_patches import Crop

    path = Path(path)
    par = path / "templeSR_par.txt"
    if not par.is_file():
        raise VoxgraspError(f"{path}: no templeSR_par.txt (set VOXGRASP_TEMPLE to the templeSparseRing folder)")
    lo, hi = TEMPLE_BBOX
    t0 = time.perf_counter()
    acq = reconstruct(path, calibration=read_calibration(par), config=config or AcquisitionConfig())
    seconds = time.perf_counter() - t0
    p = acq.cloud.points
    inside = ((p >= lo - 0.003) & (p <= hi + 0.003)).all(1)
    out = {
        "views": acq.sfm.n_input,
        "registered": len(acq.sfm.images),
        "sparse_points": len(acq.sfm.points),
        "centre_error_mean_m": float(np.mean(acq.sfm.centre_errors)),
        "centre_error_max_m": float(np.max(acq.sfm.centre_errors)),
        "oriented_points": len(p),
        "inside_bbox_3mm": float(inside.mean()),
        "seconds": seconds,
    }
    if plan_too:
        crop = Crop(lo=lo - 0.003, hi=hi + 0.003)
        m = crop.mask(p)
        from .oriented_points import OrientedPoints

        cloud = OrientedPoints(p[m], acq.cloud.normals[m]).transformed(up_frame(*TEMPLE_UP))
        cloud = close_on_support(cloud, support_z=0.0)
        res = plan(cloud, PlanConfig(search=SearchConfig(support_z=0.0)), top=5)
        out["plan_feasible"] = res.n_feasible
        if res.grasps:
            g = res.grasps[0]
            out["best_grasp"] = {"F": g.F, "width_m": g.width, "centre_m": g.hand2obj[:3, 3].tolist(), "approach": g.approach.tolist(),
                                 "closing": g.closing.tolist()}
    return out


def _ok(flag: bool) -> str:
    return "met" if flag else "**NOT met**"


def bench_acquisition(*, repeat: int = 3, quick: bool = False, progress: bool = False) -> str:
    """Markdown with the acquisition figures: medians over ``repeat`` runs (seeds 0.. for the renders)."""
    from .progress import track

    rows_r, rows_t = [], []
    n_views, size = (8, (320, 240)) if quick else (24, (640, 480))
    for k in track(range(repeat), "rendered box: render, SfM, patches, plan", enabled=progress):
        rows_r.append(rendered_figures(n_views=n_views, size=size, seed=k))
    for _ in track(range(repeat), "templeSparseRing: SfM, patches, plan", enabled=progress):
        rows_t.append(temple_figures())
    med = lambda rows, key: float(np.median([r[key] for r in rows]))
    lines = [
        "## Acquisition (issue: Acquisition; paper §III.B, §IV.B.1)",
        "",
        f"Medians of {repeat} runs (rendered: seeds 0..{repeat - 1}, each a new texture); 2 cores shared with other jobs. "
        "Reproduce: `voxgrasp bench --acquisition --out docs/acquisition-bench.md`.",
        "",
        f"### Rendered box ({n_views} views, {size[0]}x{size[1]}, 60 x 90 x 100 mm, textured, on a textured table)",
        "",
        "| figure | target | per run | median | |",
        "|---|---:|---:|---:|---|",
    ]
    per = lambda rows, key, f: ", ".join(f(r[key]) for r in rows)
    reg_all = all(r["registered"] == r["views"] for r in rows_r)
    specs = [
        ("views registered", f"all {n_views}", lambda r: f"{r['registered']}/{r['views']}", f"{med(rows_r, 'registered'):.0f}", reg_all),
        ("point-to-surface distance, median", "≤ 0.5 mm", lambda r: f"{r['dist_median_m'] * 1e3:.3f}", f"{med(rows_r, 'dist_median_m') * 1e3:.3f} mm", med(rows_r, "dist_median_m") <= 0.0005),
        ("point-to-surface distance, 99th percentile", "≤ 3 mm", lambda r: f"{r['dist_p99_m'] * 1e3:.2f}", f"{med(rows_r, 'dist_p99_m') * 1e3:.2f} mm", med(rows_r, "dist_p99_m") <= 0.003),
        ("normal error, median", "≤ 5°", lambda r: f"{r['normal_median_deg']:.2f}", f"{med(rows_r, 'normal_median_deg'):.2f}°", med(rows_r, "normal_median_deg") <= 5),
        ("visible surface covered (within 2 mm)", "–", lambda r: f"{r['coverage'] * 100:.1f} %", f"{med(rows_r, 'coverage') * 100:.1f} %", True),
        ("oriented points", "–", lambda r: f"{r['oriented_points']:,}", f"{med(rows_r, 'oriented_points'):,.0f}", True),
        ("camera centres vs. calibration, mean", "–", lambda r: f"{r['centre_error_mean_m'] * 1e3:.3f}", f"{med(rows_r, 'centre_error_mean_m') * 1e3:.3f} mm", True),
        ("SfM time", "–", lambda r: f"{r['sfm_s']:.1f}", f"{med(rows_r, 'sfm_s'):.1f} s", True),
        ("patch time", "–", lambda r: f"{r['patches_s']:.2f}", f"{med(rows_r, 'patches_s'):.2f} s", True),
    ]
    for name, target, f, m, ok in specs:
        lines.append(f"| {name} | {target} | {', '.join(f(r) for r in rows_r)} | {m or ''} | {_ok(ok) if target != '–' else ''} |")
    same = [r["plan"]["same_face_pair"] for r in rows_r]
    dists = [r["plan"]["centre_distance_m"] for r in rows_r]
    okp = all(same) and max(dists) <= 0.010
    lines.append("| best grasp vs. best on the true box: same face pair, centre distance | same, ≤ 10 mm | "
                 + ", ".join(f"{'same' if s else 'OTHER'} {d * 1e3:.1f} mm" for s, d in zip(same, dists)) + f" | | {_ok(okp)} |")
    lines += [
        "",
        "### templeSparseRing (16 real views, Middlebury calibration)",
        "",
        "| figure | target | per run | median | |",
        "|---|---:|---:|---:|---|",
        f"| views registered | ≥ 12 of 16 | {per(rows_t, 'registered', str)} | {med(rows_t, 'registered'):.0f} | {_ok(med(rows_t, 'registered') >= 12)} |",
        f"| camera centres vs. calibration after alignment, mean | ≤ 2 mm | {per(rows_t, 'centre_error_mean_m', lambda x: f'{x * 1e3:.2f}')} | {med(rows_t, 'centre_error_mean_m') * 1e3:.2f} mm | {_ok(med(rows_t, 'centre_error_mean_m') <= 0.002)} |",
        f"| oriented points inside the tight box grown by 3 mm | ≥ 99 % | {per(rows_t, 'inside_bbox_3mm', lambda x: f'{x * 100:.2f}')} | {med(rows_t, 'inside_bbox_3mm') * 100:.2f} % | {_ok(med(rows_t, 'inside_bbox_3mm') >= 0.99)} |",
        f"| oriented points | – | {per(rows_t, 'oriented_points', lambda x: f'{x:,}')} | {med(rows_t, 'oriented_points'):,.0f} | |",
        f"| time (SfM + patches) | < 30 s | {per(rows_t, 'seconds', lambda x: f'{x:.1f}')} | {med(rows_t, 'seconds'):.1f} s | {_ok(med(rows_t, 'seconds') < 30)} |",
    ]
    feas = [r.get("best_grasp") for r in rows_t]
    okt = all(b is not None and b["width_m"] <= 0.080 for b in feas)
    lines.append("| feasible grasp within the 80 mm opening (up = +y, desk y = 0.0217 m) | yes | "
                 + ", ".join(f"width {b['width_m'] * 1e3:.1f} mm" if b else "none" for b in feas) + f" | | {_ok(okt)} |")
    return "\n".join(lines) + "\n"
