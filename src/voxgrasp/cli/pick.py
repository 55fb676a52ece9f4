"""``voxgrasp pick``: the Katana on its mobile base picks a built-in object off the desk, carries it and places it,
in MuJoCo (:mod:`voxgrasp.eval.pick`)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from voxgrasp.cli.common import count, input_files, outputs, seed
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.io import json_text

__all__ = ["add_parser", "run"]


def _floats(text: str, n: int, what: str) -> tuple:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise VoxgraspError(f"{what} takes {n} comma-separated numbers, got {text!r}") from None
    if len(v) != n:
        raise VoxgraspError(f"{what} takes {n} comma-separated numbers, got {text!r}")
    return v


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``pick`` to the CLI's subparsers."""
    s = subparsers.add_parser("pick", help="the Katana on its mobile base picks an object off the desk, carries and "
                                           "places it, in MuJoCo (per-stage results, JSON, a picture strip)")
    s.add_argument("--object", default="box", help="built-in object with a mesh (box, sphere, ellipsoid, cylinders, bottle), a YCB name or heldout:NAME")
    s.add_argument("--seed", type=seed, default=0, help="seed of the object's sampling and shape error")
    s.add_argument("--config", help="planner configuration: TOML file or preset (default: the preset 'default')")
    s.add_argument("--map", default="", help="map_server YAML (default: the shipped room)")
    s.add_argument("--start", help="the base's start pose x,y,yaw (m, rad; default the room's 1,4,0)")
    s.add_argument("--object-pose", help="the object on the desk x,y,z,yaw (m above the desk top, rad; default 4.1,2.5,0,0)")
    s.add_argument("--desk-height", type=float, default=0.75, help="desk top above the floor, m (REP 103: z = 0 the floor)")
    s.add_argument("--drop", help="where to place the object x,y (m; default 0.2-0.3 m from the pick point, along the desk first)")
    s.add_argument("--out", default="pick-out", help="output folder: pick.json and pick-strip.png")
    s.add_argument("--no-render", action="store_true", help="no picture strip (no OpenGL needed)")
    s.add_argument("--placements", type=count(0, 1000), default=0,
                   help="evaluate: N seeded random placements on the desk per object (--object a,b,...); "
                        "writes pick-eval.json and pick-eval.md")
    s.add_argument("--json", action="store_true", help="print the JSON report")
    s.set_defaults(func=run)
    return s


def run(args) -> int:
    """Run the pick; exit code 0 when every stage succeeded, 1 when one failed (the report says which)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from voxgrasp.eval.pick import PickConfig, run_pick, write_strip
    from voxgrasp.sim.pick import PickSimConfig

    kw = {}
    if args.start:
        kw["start"] = _floats(args.start, 3, "--start")
    if args.object_pose:
        kw["object_pose"] = _floats(args.object_pose, 4, "--object-pose")
    if args.drop:
        kw["drop_off"] = _floats(args.drop, 2, "--drop")
    from voxgrasp.cli.common import load_plan_config

    cfg = PickConfig(object=args.object, seed=args.seed, map=args.map, desk_height=args.desk_height,
                     plan=load_plan_config(args.config), **kw)
    out = Path(args.out)
    outs = outputs(args, [("--out", "out", (), True)], input_files(args))  # checked before any work
    if args.placements:
        return _evaluate(args, cfg, out, outs)
    quiet = args.json
    say = (lambda m: None) if quiet else (lambda m: print(f"pick: {m}", file=sys.stderr, flush=True))
    with outs:
        res = run_pick(cfg, sim_config=PickSimConfig(render=not args.no_render), progress=say)
        rep = res.report
        strip = None
        if res.run is not None and not args.no_render and any(f is not None for _, f in res.run.frames):
            write_strip(res.run, outs.temp("--out", "pick-strip.png"))
            strip = str(out / "pick-strip.png")
        rep["picture_strip"] = strip
        outs.temp("--out", "pick.json").write_text(json_text(rep))
        outs.commit()  # pick.json and the strip together, or neither
    if args.json:
        print(json_text(rep))
    else:
        for st in rep["stages"]:
            print(f"{st['name']:9s} {'ok    ' if st['success'] else 'FAILED'} {st['reason']}")
        d = rep.get("reached_vs_requested")
        if d:
            print(f"reached vs requested hand pose: {1000 * d['position_m']:.2f} mm, {d['angle_rad']:.3f} rad")
        print(f"arm-link contacts in the simulation: {len(rep.get('sim_contacts_of_arm_links', []))}")
        print(f"{'success' if rep['success'] else 'failed'} in {rep['timings_s']['total']:.1f} s; wrote {out / 'pick.json'}"
              + (f" and {strip}" if strip else ""))
    return 0 if rep["success"] else 1


def _evaluate(args, cfg, out: Path, outs) -> int:
    from voxgrasp.eval.pick import evaluate_picks, evaluation_markdown

    say = (lambda m: None) if args.json else (lambda m: print(f"pick: {m}", file=sys.stderr, flush=True))
    with outs:
        ev = evaluate_picks([o for o in args.object.split(",") if o], args.placements, args.seed, cfg, progress=say)
        outs.temp("--out", "pick-eval.json").write_text(json_text(ev))
        md = evaluation_markdown(ev)
        outs.temp("--out", "pick-eval.md").write_text(md)
        outs.commit()
    print(json_text(ev) if args.json else md)
    return 0
