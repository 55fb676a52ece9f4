"""``voxgrasp demo``: the paper's box with shape error, the Katana on its mobile base in the example room: the plan
with its pictures and JSON, then the pick executed in MuJoCo (its report and picture strip)."""

from __future__ import annotations

import argparse
import time

from voxgrasp.cli.common import emit, outputs, seed
from voxgrasp.cli.plan import grasp_table, robot_lines
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.io import json_text

__all__ = ["add_parser", "cmd_demo"]


def cmd_demo(args) -> int:
    """The ``demo`` command: its files go into --out together or not at all."""
    from voxgrasp.core.config import load_config
    from voxgrasp.core.planner import plan
    from voxgrasp.core.voxel_model import save_voxel_model
    from voxgrasp.perception.objects import make_object
    from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR
    from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, example_room_path
    from voxgrasp.robot.search import RobotSearchConfig, base_plan_view
    from voxgrasp.viz.figures import plot_base_plan, plot_grasps, plot_voxel_model
    from voxgrasp.viz.viewer import write_viewer

    outs = outputs(args, [("--out", "out", (), True)])
    with outs:
        cloud = make_object("box", seed=args.seed, shape_error=PAPER_SHAPE_ERROR)
        # the default configuration (as `voxgrasp plan`), with the Katana on its mobile base in the shipped room:
        # start by the door, the box on the desk
        config = load_config(None).with_stage(RobotSearchConfig(name="katana-mobile", map=example_room_path(),
                                                                start=EXAMPLE_ROOM_START, object_pose=EXAMPLE_ROOM_OBJECT))
        result = plan(cloud, config, top=10)
        if not result.grasps:  # pragma: no cover - the built-in box always has grasps
            raise VoxgraspError(result.why_none())
        t1 = time.perf_counter()
        names = ["grasps.png", "voxel_model.png", "view.html", "grasps.json", "voxel_model.npz", "base_plan.png"]
        tmp = {n: outs.temp("--out", n) for n in names}
        plot_grasps(result, tmp["grasps.png"], title="")
        plot_base_plan(base_plan_view(result), tmp["base_plan.png"])
        plot_voxel_model(result.model, tmp["voxel_model.png"], cloud=cloud,
                         title="the paper's box (30 x 120 x 60 mm along x, y, z) with the paper's shape error")
        write_viewer(result, tmp["view.html"], cloud=cloud, title="the paper's box with shape error")
        t_fig = time.perf_counter() - t1
        data = result.to_dict()
        data["demo"] = {"object": "box", "shape_error": "paper (2.5 sigma = 5 mm, 10 deg, truncated)", "seed": args.seed,
                        "figures_s": round(t_fig, 3), "robot": "katana-mobile", "map": "data/maps/room.yaml",
                        "start": list(EXAMPLE_ROOM_START), "object_pose": list(EXAMPLE_ROOM_OBJECT)}
        tmp["grasps.json"].write_text(json_text(data) + "\n")
        save_voxel_model(tmp["voxel_model.npz"], result.model)
        pick = None if args.no_pick else _pick(args, outs)
        if pick is not None:
            names += ["pick.json"] + (["pick-strip.png"] if pick["picture_strip"] else [])
        outs.commit()
    files = [outs.path("--out") / n for n in names]
    t = result.timings
    human = "\n".join([
        f"the paper's box with shape error: {len(cloud):,} oriented points -> {result.model.n_surface} surface / "
        f"{result.model.n_solid} solid voxels ({result.model.voxel_size * 1000:g} mm)",
        f"candidates: {result.n_candidates:,} evaluated, {result.n_feasible:,} feasible; planning {t['total'] * 1000:.1f} ms; figures {t_fig:.2f} s",
        grasp_table(result, 10),
    ] + robot_lines(result) + _pick_lines(pick) + [
        f"wrote {', '.join(str(f) for f in files)}",
    ])
    emit(args, human, data)
    return 0


def _pick(args, outs) -> dict | None:
    """The pick and carry of the box in MuJoCo (``voxgrasp pick --object box``): its report, the strip written when
    an offscreen GL context could render; None when MuJoCo is not installed."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")  # (read when mujoco is first imported)
    try:
        import mujoco  # noqa: F401
    except ModuleNotFoundError:
        return None
    from voxgrasp.eval.pick import PickConfig, run_pick, write_strip
    from voxgrasp.sim.pick import PickSimConfig

    res = run_pick(PickConfig(object="box", seed=args.seed), sim_config=PickSimConfig(render=True))
    rep = res.report
    rep["picture_strip"] = None
    if res.run is not None and any(f is not None for _, f in res.run.frames):
        write_strip(res.run, outs.temp("--out", "pick-strip.png"))
        rep["picture_strip"] = "pick-strip.png"
    outs.temp("--out", "pick.json").write_text(json_text(rep) + "\n")
    return rep


def _pick_lines(rep: dict | None) -> list:
    if rep is None:
        return ["pick: skipped (MuJoCo is not installed: pip install 'voxgrasp[sim]')"]
    stages = ", ".join(f"{s['name']} {'ok' if s['success'] else 'FAILED: ' + s['reason']}" for s in rep["stages"])
    return [f"pick in MuJoCo: {'success' if rep['success'] else 'failed'} in {rep['timings_s']['total']:.1f} s ({stages})"
            + ("" if rep["picture_strip"] else "; no picture strip (no offscreen GL: make gl)")]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``demo`` to the CLI's subparsers."""
    s = sub.add_parser("demo", help="the main job: the paper's box with shape error, the Katana on its base in the example room; pictures and JSON, then the pick in MuJoCo")
    s.add_argument("--out", default="demo-out", help="output folder")
    s.add_argument("--seed", type=seed, default=0)
    s.add_argument("--no-pick", action="store_true", help="plan only: no pick and carry in MuJoCo")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_demo)
    return s
