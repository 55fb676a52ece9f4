"""Compile the planning core's numba functions into their on-disk cache, at set-up, so that a user's
first plan loads machine code instead of compiling it (10–50 s).

``python -m voxgrasp.core.warmup [CONFIG.toml ...]`` (the Makefile runs it after the install) plans a
box like the built-in one with the default configuration at both of the paper's voxel sizes (5 and
10 mm) and with each configuration file given (its voxel, hand, search and objective tables; stages
outside the core are not run).  Every numba function of the package is declared
``cache=True``: numba writes the compiled code beside the source, in ``__pycache__``, and a later
process finds it there as long as the source file is unchanged (numba compares the file's
modification time and size).  A compiled entry is per argument types, so the warm-up must reach
the types a plan passes; it prints, per numba function, how many signatures were loaded from the
cache and how many were compiled.

Only the core's functions are warmed here (the core imports nothing outside it); the robot's and the
depth renderer's numba functions compile on their first use and are cached from then on.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from voxgrasp.core.oriented_points import OrientedPoints

__all__ = ["box_cloud", "warm_up", "numba_dispatchers"]

#: The voxel sizes a plan is usually run at, m (paper: 5 and 10 mm).
VOXEL_SIZES = (0.005, 0.010)


def box_cloud(size=(0.030, 0.120, 0.060), n_points: int = 8400, *, rng: np.random.Generator) -> OrientedPoints:
    """Oriented points spread over a box's faces by area, the box standing on z = 0.

    Parameters
    ----------
    size : (3,) float
        Side lengths along x, y, z, m (default: the paper's box, 30 × 120 × 60 mm).
    n_points : int
    rng : numpy.random.Generator

    Returns
    -------
    OrientedPoints
        ``n_points`` points (m) with outward unit normals.
    """
    size = np.asarray(size, float)
    faces = [(axis, sign) for axis in range(3) for sign in (-1.0, 1.0)]
    areas = np.array([np.prod(np.delete(size, axis)) for axis, _ in faces])
    face = rng.choice(len(faces), size=n_points, p=areas / areas.sum())
    pts = (rng.random((n_points, 3)) - 0.5) * size
    nrm = np.zeros((n_points, 3))
    for f, (axis, sign) in enumerate(faces):
        sel = face == f
        pts[sel, axis] = sign * size[axis] / 2
        nrm[sel, axis] = sign
    pts[:, 2] += size[2] / 2
    return OrientedPoints(pts, nrm)


def numba_dispatchers(prefix: str = "voxgrasp") -> dict[str, object]:
    """The numba dispatchers of the loaded modules named ``prefix...``, by ``module.function`` (a
    :class:`~voxgrasp.core.jit.Kernel`'s once it has created one)."""
    from numba.core.registry import CPUDispatcher

    from voxgrasp.core.jit import Kernel

    out = {}
    for name, module in list(sys.modules.items()):
        if module is None or not name.startswith(prefix):
            continue
        for attr, obj in list(vars(module).items()):
            if isinstance(obj, Kernel):
                obj = obj._dispatcher  # created on first use, and only when the call did not go ahead of time
            if isinstance(obj, CPUDispatcher) and obj.__module__ == name:
                out[f"{name}.{attr}"] = obj
    return out


def warm_up(config_paths=(), voxel_sizes=VOXEL_SIZES) -> dict[str, tuple[int, int]]:
    """Plan the box with the defaults at every voxel size and with every configuration file at its
    own; return per numba function the number of signatures loaded from the cache and the number
    compiled.

    Parameters
    ----------
    config_paths : sequence of path-like
        TOML configuration files, planned with besides the defaults.
    voxel_sizes : sequence of float
        Voxel sizes of the default configuration's runs, m.
    """
    from voxgrasp.core.config import load_config
    from voxgrasp.core.jit import use_numba_only
    from voxgrasp.core.planner import PlanConfig, plan

    use_numba_only()  # numba's cache is what this fills, even where the ahead-of-time module exists

    cloud = box_cloud(rng=np.random.default_rng(0))
    default = load_config(None)
    runs = [dataclasses.replace(default.voxel, voxel_size=v) for v in voxel_sizes]
    runs = [(default, voxel) for voxel in runs] + [(cfg, cfg.voxel) for cfg in map(load_config, config_paths)]
    for cfg, voxel in runs:
        core_only = dataclasses.replace(PlanConfig(), voxel=voxel, hand=cfg.hand, search=cfg.search, objective=cfg.objective)
        plan(cloud, core_only, top=3)
    # a cloud without normals (a raw scan): the k-nearest-neighbour and eigen-solve kernels, and the orientation
    from voxgrasp.core.normals import estimate_normals, orient_normals

    orient_normals(cloud.points, estimate_normals(cloud.points), viewpoints=np.array([[0.0, 0.0, 1.0]]))
    orient_normals(cloud.points, estimate_normals(cloud.points))
    return {name: (sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values()))
            for name, d in sorted(numba_dispatchers().items()) if d.signatures}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m voxgrasp.core.warmup", description=__doc__.split("\n\n")[0])
    parser.add_argument("config", nargs="*", help="TOML configuration files to plan with besides the defaults")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    counts = warm_up(args.config)
    parts = ", ".join(f"{name.rsplit('.', 1)[-1]} {hits} loaded / {misses} compiled" for name, (hits, misses) in counts.items())
    print(f"voxgrasp warm-up: {parts} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
