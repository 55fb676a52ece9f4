"""Perception figures (issue 25): the real temple with known poses, a plain white object from RGB, depth fusion.

``python -m benchmarks.bench_perception --out docs/perception-figures.json`` runs them (minutes on 2
shared cores; not part of ``make bench``).  Each row records the machine's load average when it
started, because every wall time here depends on what else runs: the CPU seconds of the process
are given beside it.  Set ``VOXGRASP_TEMPLE`` to the templeSparseRing folder.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def run(parts: list[str], repeat: int = 1, ycb_every: int = 3, ycb_seeds=(0, 3)) -> dict:
    out: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version()}, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    if "temple" in parts:
        from voxgrasp.eval.acquisition import temple_figures

        rows = []
        for _ in range(repeat):
            load = _load()
            rows.append({"load_1min": load, **temple_figures(plan_too=True)})
        out["temple_patches"] = rows
        load = _load()
        out["temple_hull"] = [{"load_1min": load, **temple_figures(plan_too=False, hull=True)}]
    if "temple_mapped" in parts:  # the path before known-pose triangulation: incremental mapping, then alignment
        from voxgrasp.eval.acquisition import temple_figures
        from voxgrasp.perception.acquisition.pipeline import AcquisitionConfig
        from voxgrasp.perception.acquisition.sfm import SfmConfig

        load = _load()
        out["temple_mapped"] = [{"load_1min": load, **temple_figures(config=AcquisitionConfig(sfm=SfmConfig(known_poses=False)), plan_too=False)}]
    if "white" in parts:
        from voxgrasp.eval.perception_loop import white_object_figures

        load = _load()
        c0 = time.process_time()
        f = white_object_figures()
        out["white_box_rgb"] = [{"load_1min": load, "cpu_seconds": time.process_time() - c0, **f}]
    if "depth" in parts:
        from voxgrasp.eval.perception_loop import depth_figures

        out["depth_fusion"] = {"noisy": depth_figures(noise=True), "clean": depth_figures(noise=False)}
    if "nbv" in parts:
        from voxgrasp.eval.perception_loop import next_view_figures

        out["next_best_view"] = [{"seed": s, **next_view_figures(seed=s)} for s in range(5)]
    if "nbv_robot" in parts:  # only the views the Katana on its base can take, each at its FK pose
        from voxgrasp.eval.perception_loop import next_view_figures

        out["next_best_view_robot"] = [{"seed": s, **next_view_figures(seed=s, robot=True)} for s in range(5)]
    if "ycb_robot" in parts:
        from voxgrasp.eval.perception_loop import ycb_next_view_figures
        from voxgrasp.eval.ycb import graspable_names

        names = graspable_names()[::ycb_every]
        out["ycb_next_best_view_robot"] = {"objects": list(names), "every": ycb_every,
                                           "rows": [r for s in ycb_seeds for r in ycb_next_view_figures(names, seed=s, robot=True)]}
    if "strict_views" in parts:  # the robot's reachable views, 1/2/4/8, against the full cloud, the strict judge
        from voxgrasp.eval.heldout import heldout_names
        from voxgrasp.eval.perception_loop import strict_view_count_figures
        from voxgrasp.eval.ycb import graspable_names

        names = graspable_names()[::ycb_every]
        out["strict_view_counts"] = {
            "tuning": {"objects": list(names), "every": ycb_every, "seed": 0, "rows": strict_view_count_figures(names, seed=0)},
            "heldout": {"objects": list(heldout_names()), "seed": 100,
                        "rows": strict_view_count_figures([f"heldout:{n}" for n in heldout_names()], seed=100)}}
    if "ycb" in parts:
        from voxgrasp.eval.perception_loop import ycb_next_view_figures
        from voxgrasp.eval.ycb import graspable_names

        names = graspable_names()[::ycb_every]
        out["ycb_next_best_view"] = {"objects": list(names), "every": ycb_every,
                                     "rows": [r for s in ycb_seeds for r in ycb_next_view_figures(names, seed=s)]}
    if "ycb_counts" in parts:
        from voxgrasp.eval.perception_loop import ycb_view_count_figures
        from voxgrasp.eval.ycb import graspable_names

        names = graspable_names()[::ycb_every]
        out["ycb_view_counts"] = {"objects": list(names), "every": ycb_every,
                                  "rows": [r for s in ycb_seeds for r in ycb_view_count_figures(names, seed=s)]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_perception")
    ap.add_argument("--out", default="docs/perception-figures.json")
    ap.add_argument("--parts", default="temple,white,depth,nbv")
    ap.add_argument("--repeat", type=int, default=1, help="temple runs")
    ap.add_argument("--ycb-every", type=int, default=3, help="ycb part: every N-th graspable YCB object")
    ap.add_argument("--ycb-seeds", default="0,3", help="ycb part: seeds (0-2 tuning, 3-5 held out in the README's evaluation)")
    a = ap.parse_args(argv)
    res = run(a.parts.split(","), a.repeat, a.ycb_every, tuple(int(x) for x in a.ycb_seeds.split(",")))
    for rows in (res.get("temple_patches", []), res.get("temple_hull", [])):
        for r in rows:
            r.pop("per_view", None)
    with open(a.out, "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    print(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
