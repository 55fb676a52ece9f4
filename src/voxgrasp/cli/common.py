"""What the command modules share: argument types, the configuration from options, outputs, printing.

Argument types refuse a bad number at parse time (exit 2, one line); the configuration is built from the
TOML file and the options through :mod:`voxgrasp.core.settings` (types, finiteness, ranges) before any work.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace

import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.io import json_text
from voxgrasp.core.outputs import Output, Outputs

__all__ = ["positive_float", "finite_float", "count", "seed", "floats", "emit", "voxel_config", "plan_config",
           "robot_options", "voxel_and_input_options", "outputs", "CLOUD_EXTENSIONS"]

#: Extensions the cloud writers write (perception.formats.WRITE_EXTENSIONS, repeated to keep imports lazy).
CLOUD_EXTENSIONS = (".ply", ".pcd", ".xyz", ".csv", ".npy", ".npz")
#: Largest mesh sample count an option may ask for (the memory check in the sampler refuses beyond the limit).
MAX_MESH_POINTS = 5_000_000


def finite_float(text: str) -> float:
    """An argparse type: a finite number."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be a finite number: {text!r}")
    return x


def positive_float(text: str) -> float:
    """An argparse type: a finite positive number."""
    x = finite_float(text)
    if x <= 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return x


def count(lo: int, hi: int):
    """An argparse type: an integer in ``[lo, hi]``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if n < lo:
            raise argparse.ArgumentTypeError(f"must be at least {lo}, got {n}")
        if n > hi:
            raise argparse.ArgumentTypeError(f"must be at most {hi:,}, got {n:,}")
        return n

    parse.__name__ = "integer"
    return parse


#: An argparse type: a random seed, a non-negative integer below 2**63.
seed = count(0, 2**63 - 1)


def floats(text: str, n: int, what: str) -> tuple:
    """``n`` comma-separated finite numbers."""
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != n or not np.isfinite(v).all():
        raise VoxgraspError(f"{what} takes {n} comma-separated numbers, got {text!r}")
    return v


def emit(args, human: str, data: dict) -> None:
    """Print the human report, or with ``--json`` the data as strict JSON."""
    if getattr(args, "json", False):
        print(json_text(data))
    else:
        print(human)
    sys.stdout.flush()


def outputs(args, specs: list[tuple[str, str, tuple[str, ...], bool]], inputs=()) -> Outputs:
    """Check a command's outputs: ``specs`` holds (option, attribute, extensions, folder) per output."""
    outs = [Output(opt, getattr(args, attr, None), ext, folder) for opt, attr, ext, folder in specs]
    return Outputs(outs, inputs)


def input_files(args) -> list:
    """Every file a command reads, by its options (for the outputs' "not an input" check)."""
    files = []
    for name in ("input", "config", "hand", "map", "plane_in", "calib"):
        v = getattr(args, name, None)
        if v and not (name == "hand" and v in ("paper", "katana")):
            files.append(v)
    for name in ("depth", "camera", "rgb", "inputs", "objects"):
        files += list(getattr(args, name, None) or [])
    if getattr(args, "map", None):
        try:
            from pathlib import Path

            import yaml

            data = yaml.safe_load(Path(args.map).read_text())
            if isinstance(data, dict) and isinstance(data.get("image"), str):
                files.append(str(Path(args.map).parent / data["image"]))
        except Exception:  # an unreadable map is reported by its reader, later
            pass
    return files


def voxel_and_input_options(s) -> None:
    """The voxel and file-reading options."""
    s.add_argument("--voxel", type=positive_float, help="voxel edge in metres (default 0.005)")
    s.add_argument("--min-points", type=count(1, 1_000_000), help="keep voxels holding at least K points (default 3)")
    s.add_argument("--close-gaps", type=count(0, 10), help="closing iterations before filling the solid (default auto)")
    s.add_argument("--units", default="m", choices=["m", "cm", "mm"], help="unit of the file's coordinates")
    s.add_argument("--mesh-points", type=count(100, MAX_MESH_POINTS), default=20_000, help="samples drawn from a mesh file")


def load_plan_config(path):
    """The whole configuration from a TOML file or a preset (``None``: the defaults), types and ranges checked."""
    from voxgrasp.core.config import load_config
    from voxgrasp.core.settings import check

    return check(load_config(path))


def voxel_config(args, cfg=None):
    """[voxel] of ``--config`` with ``--voxel``, ``--min-points``, ``--close-gaps`` applied."""
    from voxgrasp.core.settings import check

    cfg = (load_plan_config(getattr(args, "config", None)) if cfg is None else cfg).voxel
    changes = {}
    if getattr(args, "voxel", None) is not None:
        changes["voxel_size"] = args.voxel
    if getattr(args, "min_points", None) is not None:
        changes["min_points"] = args.min_points
    if getattr(args, "close_gaps", None) is not None:
        changes["close_gaps"] = args.close_gaps
    return check(replace(cfg, **changes) if changes else cfg, "voxel")


def plan_config(args):
    """The plan's configuration: ``--config``, then ``--hand``, ``--voxel``, ``--step``, ``--pad-shifts``, robot options."""
    from voxgrasp.core.hand import load_hand
    from voxgrasp.core.settings import check

    cfg = load_plan_config(getattr(args, "config", None))
    cfg = replace(cfg, voxel=voxel_config(args, cfg))
    if getattr(args, "hand", None):
        cfg = replace(cfg, hand=load_hand(args.hand))
    if getattr(args, "step", None) is not None:
        cfg = replace(cfg, search=replace(cfg.search, rotation_step_deg=args.step))
    if getattr(args, "pad_shifts", None) is not None:
        try:
            shifts = tuple(float(x) for x in args.pad_shifts.split(","))
        except ValueError:
            raise VoxgraspError(f"--pad-shifts takes comma-separated metres, e.g. 0,0.0125,0.025; got {args.pad_shifts!r}") from None
        cfg = replace(cfg, search=replace(cfg.search, pad_shifts=shifts))
    return check(_robot(args, cfg))


def _robot(args, cfg):
    """--robot, --tool-frame, --map, --start, --object-pose, --f3 into the [robot] configuration."""
    if not getattr(args, "robot", None):
        for opt in ("map", "start", "object_pose", "f3", "tool_frame"):
            if getattr(args, opt, None) is not None:
                raise VoxgraspError(f"--{opt.replace('_', '-')} needs --robot (katana, katana-mobile or a URDF)")
        return cfg
    from voxgrasp.robot.manipulability import F3Config  # (a plan without a robot loads none of it)

    rc = cfg.robot
    changes = {"name": args.robot}
    if args.tool_frame:
        changes["tool_frame"] = args.tool_frame
    if args.robot.endswith(":mobile"):
        changes["name"], changes["mobile"] = args.robot[: -len(":mobile")], True
    if args.map:
        changes["map"] = args.map
    if args.start is not None:
        x, y, yaw = floats(args.start, 3, "--start")
        changes["start"] = (x, y, float(np.deg2rad(yaw)))
    if args.object_pose is not None:
        x, y, z, yaw = floats(args.object_pose, 4, "--object-pose")
        changes["object_pose"] = (x, y, z, float(np.deg2rad(yaw)))
    f3 = args.f3 or ("exists" if changes["name"] == "katana" else rc.f3.mode)
    changes["f3"] = F3Config(mode=f3, accept=rc.f3.accept)
    rc = replace(rc, **changes)
    rc.robot_config()  # fail early on an unknown robot or a missing tool frame
    if rc.map:
        from voxgrasp.robot.base_motion import read_map

        read_map(rc.map)  # and on a bad map, before any planning
    return cfg.with_stage(rc)


def robot_options(s) -> None:
    """The robot options of ``plan``."""
    g = s.add_argument_group("robot (F3 manipulability, F4 base motion)")
    g.add_argument("--robot", help="katana (fixed on the desk, the paper's V.B), katana-mobile (on a mobile base), "
                                   "or a URDF file (append :mobile to put it on the base; needs --tool-frame)")
    g.add_argument("--tool-frame", help="with a URDF: the name of its tool frame (x axis = approach)")
    g.add_argument("--map", help="environment map (ROS map_server YAML + PGM/PNG) for F4")
    g.add_argument("--start", help="robot start pose x,y,yaw (m, m, degrees); default 0,0,0")
    g.add_argument("--object-pose", help="object in the world x,y,z,yaw (m, m, m, degrees); default 0.2,0,0,0")
    g.add_argument("--f3", choices=["paper", "lift", "exists"],
                   help="F3: 1/sqrt(det(J J^T)) (paper, default on a mobile base), 1/manipulability along +z (lift), "
                        "or only whether IK has an approximate solution (exists: the paper's V.B, default for katana)")


def number(lo: float, hi: float, *, lo_open: bool = False):
    """An argparse type: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    def parse(text: str) -> float:
        x = finite_float(text)
        if x > hi or x < lo or (lo_open and x == lo):
            raise argparse.ArgumentTypeError(f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {text!r}")
        return x

    parse.__name__ = "number"
    return parse
