"""``voxgrasp evaluate`` (plan and judge grasps in MuJoCo) and ``voxgrasp experiment`` (the paper's figures)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from voxgrasp.cli.common import count, input_files, outputs, plan_config, seed
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.io import json_text, write_json

__all__ = ["add_parsers", "cmd_evaluate", "cmd_experiment"]


def cmd_experiment(args) -> int:
    """The ``experiment`` command: every result file goes into --out together, at the end."""
    from voxgrasp.core.progress import wants_progress
    from voxgrasp.eval.experiments import EXPERIMENTS, run_experiment

    names = list(EXPERIMENTS) if args.name == "all" else [args.name]
    if args.name != "all" and args.name not in EXPERIMENTS:
        raise VoxgraspError(f"unknown experiment {args.name!r}; experiments: {', '.join(EXPERIMENTS)}, all")
    show = wants_progress(quiet=args.quiet)
    outs = outputs(args, [("--out", "out", (), True)])
    lines = []
    with outs:
        stage = outs.staging("--out")
        for name in names:
            res = run_experiment(name, progress=show)
            paths = [Path(args.out) / p.name for p in res.write(stage)]
            lines += [res.markdown, f"wrote {', '.join(str(p) for p in paths)}\n"]
            if name in ("fig7", "fig8"):
                from voxgrasp.viz.figures import plot_displacement_curves

                curves = {}
                for label in ("exact", "shape_error"):
                    rows = [r for r in res.rows if r["error"] == label and r["seed"] == 0]
                    curves[label.replace("_", " ")] = (np.array([r["y_mm"] for r in rows]) / 1000, np.array([r["F"] for r in rows]))
                plot_displacement_curves(curves, stage / f"{name}.png", title=res.markdown.splitlines()[0].lstrip("# "))
                lines.append(f"wrote {Path(args.out) / f'{name}.png'}\n")
        outs.commit()
    print("\n".join(lines))
    return 0


def _object_names(spec: list[str], limit: int | None) -> list[str]:
    """The object names of an evaluation's object list (``ycb``, ``heldout``, ``paper`` expanded), each checked."""
    from voxgrasp.eval.ycb import graspable_names, ycb_names
    from voxgrasp.perception.objects import OBJECTS

    names: list = []
    for token in spec:
        if token == "ycb":
            names += list(graspable_names())
        elif token == "heldout":  # the frozen held-out set (voxgrasp.eval.heldout)
            from voxgrasp.eval.heldout import heldout_names

            names += [f"heldout:{n}" for n in heldout_names()]
        elif token == "paper":
            names += ["box", "sphere", "ellipsoid", "cylinders", "bottle"]
        else:
            names.append(token)
    if limit:
        names = names[:limit]
    ycb = set(ycb_names())
    for token in names:  # every name checked before any loading
        if token.startswith("heldout:"):
            from voxgrasp.eval.heldout import heldout_names

            if token.split(":", 1)[1] not in heldout_names():
                raise VoxgraspError(f"unknown held-out object {token!r}; the set: {', '.join(heldout_names())}")
            continue
        if token not in ycb and token not in OBJECTS and not Path(token).is_file():
            raise VoxgraspError(f"unknown object {token!r}: not a YCB name (`voxgrasp evaluate --list`), a built-in object or a mesh file")
    return names


def _eval_objects(spec: list[str], limit: int | None, progress: bool, pose: str = "lowest", hand=None, pose_seed: int = 0):
    from voxgrasp.core.progress import track
    from voxgrasp.eval.ycb import load_ycb, place_mesh, ycb_names
    from voxgrasp.perception.objects import OBJECTS, paper_mesh

    names = _object_names(spec, limit)
    ycb = set(ycb_names())
    placed = []
    for token in track(names, "loading objects (convex decomposition, cached)", enabled=progress):
        if token.startswith("heldout:"):
            from voxgrasp.eval.heldout import load_heldout

            placed.append(load_heldout(token.split(":", 1)[1], pose=pose, hand=hand, pose_seed=pose_seed))
        elif token in ycb:
            placed.append(load_ycb(token, pose=pose, hand=hand, pose_seed=pose_seed))
        elif token in OBJECTS:
            v, f = paper_mesh(token)
            placed.append(place_mesh(token, v, f, pose=pose, hand=hand, pose_seed=pose_seed))
        else:
            import trimesh

            try:
                m = trimesh.load(token, force="mesh")
            except Exception as exc:
                raise VoxgraspError(f"{token}: cannot read mesh ({type(exc).__name__})") from None
            if not len(getattr(m, "faces", [])):
                raise VoxgraspError(f"{token}: holds no triangles")
            if not np.isfinite(np.asarray(m.vertices)).all():
                raise VoxgraspError(f"{token}: mesh has vertices with NaN or inf")
            placed.append(place_mesh(Path(token).stem, np.asarray(m.vertices), np.asarray(m.faces), pose=pose, hand=hand, pose_seed=pose_seed))
    return placed


def cmd_evaluate(args) -> int:
    """The ``evaluate`` command."""
    from dataclasses import replace

    from voxgrasp.core.progress import wants_progress
    from voxgrasp.core.settings import check
    from voxgrasp.eval.evaluate import EvalConfig, combine_seeds, evaluate, report_markdown, write_report
    from voxgrasp.eval.ycb import graspable_names, ycb_names

    if args.list:
        ok = set(graspable_names())
        for n in ycb_names():
            print(f"{n:<28} {'graspable' if n in ok else 'no side under 80 mm'}")
        return 0
    show = wants_progress(quiet=args.quiet, json_output=args.json)
    plan_cfg = plan_config(args)
    # bad options fail before any loading
    from voxgrasp.sim.strict import GRIPPERS, StrictConfig

    base = check(EvalConfig(top_k=args.top, seed=args.seed, oracle=args.oracle, support=args.support, judge=args.judge,
                            strict=StrictConfig(gripper=GRIPPERS[args.gripper]), plan=plan_cfg))
    outs = outputs(args, [("--out", "out", (), True)], input_files(args))
    if args.pick:
        return _evaluate_picks(args, plan_cfg, outs, show)
    with outs:
        # settled poses: seed i drops the objects from the orientations of pose seed POSE_SEED + i
        per_seed = args.pose == "settled" and args.seeds > 1
        placed = [_eval_objects(args.objects or ["ycb"], args.limit, show, pose=args.pose, hand=plan_cfg.hand,
                                pose_seed=args.pose_seed + (i if per_seed else 0)) for i in range(args.seeds if per_seed else 1)]
        if not placed[0]:
            raise VoxgraspError("no objects to evaluate")
        reports, lines = {}, []
        for noise in (["paper", "none"] if args.noise == "both" else [args.noise]):
            runs = [evaluate(placed[i if per_seed else 0], replace(base, noise=noise, seed=args.seed + i), progress=show) for i in range(args.seeds)]
            rep = runs[0] if len(runs) == 1 else combine_seeds(runs)
            reports[noise] = rep
            if args.out:
                paths = write_report(rep, outs.staging("--out"), f"evaluate-{noise}" + (f"-{args.tag}" if args.tag else ""))
                lines.append(f"wrote {', '.join(str(Path(args.out) / p.name) for p in paths)}")
            lines.append(report_markdown(rep))
        outs.commit()
    print(json_text(reports) if args.json else "\n".join(lines))
    return 0


def _evaluate_picks(args, plan_cfg, outs, show: bool) -> int:
    """``evaluate --pick N``: the whole pick and carry (voxgrasp.eval.pick) at N seeded placements per object."""
    from voxgrasp.eval.pick import PickConfig, evaluate_picks, evaluation_markdown

    names = _object_names(args.objects or ["ycb"], args.limit)
    files = [n for n in names if Path(n).is_file()]
    if files:
        raise VoxgraspError(f"--pick takes built-in, YCB and held-out objects, not mesh files: {files[0]}")
    # the pick has its own placements, noise (the paper's), judge (the simulation) and pose (holdable)
    unused = [opt for opt, given in (("--seeds", args.seeds != 1), ("--noise", args.noise != "paper"),
                                     ("--judge", args.judge != "project"), ("--pose", args.pose != "holdable"),
                                     ("--oracle", bool(args.oracle))) if given]
    if unused:
        raise VoxgraspError(f"--pick does not take {', '.join(unused)} (each pick: the paper's noise, the holdable pose, "
                            "the MuJoCo pick's own verdict; placements seeded by --seed)")
    say = (lambda m: print(f"pick: {m}", file=sys.stderr, flush=True)) if show else None
    with outs:
        ev = evaluate_picks(names, args.pick, args.seed, PickConfig(plan=plan_cfg), progress=say)
        md = evaluation_markdown(ev)
        lines = []
        if args.out:
            stem = "evaluate-pick" + (f"-{args.tag}" if args.tag else "")
            write_json(outs.staging("--out") / f"{stem}.json", ev)
            (outs.staging("--out") / f"{stem}.md").write_text(md, encoding="utf-8")
            lines.append(f"wrote {Path(args.out) / (stem + '.json')}, {Path(args.out) / (stem + '.md')}")
        outs.commit()
    print(json_text(ev) if args.json else "\n".join(lines + [md]))
    return 0


def add_parsers(sub) -> None:
    """Add ``experiment`` and ``evaluate`` to the CLI's subparsers."""
    s = sub.add_parser("experiment", help="reproduce the paper's experiments (fig7, fig8, fig5, table, fig6, room, all)")
    s.add_argument("name", help="fig7 | fig8 | fig5 | table | fig6 | room | all")
    s.add_argument("--out", default="experiments", help="folder for the markdown, CSV and PNG results")
    s.set_defaults(func=cmd_experiment)

    s = sub.add_parser("evaluate", help="plan and judge grasps in MuJoCo (close, lift, shake), beside baselines")
    s.add_argument("objects", nargs="*", help="ycb (all graspable YCB objects, default: the tuning set), heldout (the frozen held-out set, "
                                              "data/heldout.toml), paper, YCB names, heldout:NAME, built-in names or mesh files")
    s.add_argument("--noise", default="paper", choices=["paper", "none", "both"], help="shape error of the observed cloud")
    s.add_argument("--top", type=count(1, 1000), default=5, help="grasps simulated per planner (top-K)")
    s.add_argument("--seed", type=seed, default=0)
    s.add_argument("--seeds", type=count(1, 1000), default=1,
                   help="run seeds SEED … SEED+N-1 (another cloud, shape error and random draw each) and report their mean and range")
    s.add_argument("--oracle", type=count(0, 1000), default=0, metavar="N",
                   help="also judge voxgrasp's N best distinct grasps: held if any holds (the ceiling of a better ranking)")
    s.add_argument("--limit", type=count(1, 1_000_000), help="only the first N objects")
    s.add_argument("--support", choices=["table", "cloud"], default="table",
                   help="the planner's support plane: the judge's table, z = 0 (default: a robot knows its desk), "
                        "or the lowest surface voxel of the observed cloud")
    s.add_argument("--hand", help="hand TOML file or preset (paper, katana)")
    s.add_argument("--pad-shifts", help="pad centre positions back from P1, metres (default 0: the paper's pad centred on P1)")
    s.add_argument("--config", help="TOML configuration file")
    s.add_argument("--out", help="folder for evaluate-NOISE.json and .md")
    s.add_argument("--tag", default="", help="suffix of the output file names (evaluate-NOISE-TAG.*)")
    s.add_argument("--pose", choices=["holdable", "lowest", "settled"], default="holdable",
                   help="resting pose: the lowest-energy stable face on which the jaw fits (default), the lowest-energy one, "
                        "or dropped in MuJoCo from a random orientation (settled, seeded by --pose-seed)")
    s.add_argument("--pose-seed", type=seed, default=0, help="seed of the settled poses' drop orientations (with --seeds N, seed i uses POSE_SEED + i)")
    s.add_argument("--judge", choices=["project", "strict"], default="project",
                   help="the project's judge, or the strict one (swept collisions, μ 0.5-1.0 and mass swept, YCB masses)")
    s.add_argument("--gripper", choices=["paper", "katana"], default="paper",
                   help="squeeze force and closing speed of the strict judge's gripper (voxgrasp.sim.strict.GRIPPERS)")
    s.add_argument("--pick", type=count(1, 1000), metavar="N",
                   help="evaluate the whole pick and carry instead (the Katana on its base in the shipped room, MuJoCo): "
                        "N seeded random placements on the desk per object, beside the free-hand judge's verdict")
    s.add_argument("--list", action="store_true", help="list the YCB objects and whether they fit the hand")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_evaluate, voxel=None, min_points=None, close_gaps=None, step=None)
