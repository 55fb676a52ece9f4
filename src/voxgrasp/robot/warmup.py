"""Compile the robot's numba functions (inverse kinematics, base motion) into their on-disk cache at
set-up, as :mod:`voxgrasp.core.warmup` does for the planning core.

``python -m voxgrasp.robot.warmup`` (the Makefile runs it after the core's warm-up) plans a box and
places the demo's robot, the Katana on its mobile base in the shipped room, for its best grasps:
the code paths of ``voxgrasp demo`` and of ``voxgrasp plan --robot``.  It prints, per numba
function, how many signatures were loaded from the cache and how many were compiled.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from voxgrasp.core.planner import PlanConfig, plan
from voxgrasp.core.warmup import box_cloud, numba_dispatchers
from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, example_room_path
from voxgrasp.robot.search import RobotSearchConfig, search_robot

__all__ = ["warm_up"]


def warm_up() -> dict[str, tuple[int, int]]:
    """Place the mobile Katana for the box's best grasps; per numba function of the robot package,
    the number of signatures loaded from the cache and the number compiled."""
    config = PlanConfig()
    result = plan(box_cloud(rng=np.random.default_rng(0)), config, top=5)
    cfg = RobotSearchConfig(name="katana-mobile", map=example_room_path(), start=EXAMPLE_ROOM_START, object_pose=EXAMPLE_ROOM_OBJECT)
    search_robot(result.grasps, cfg, config.objective.weights(), top=3)
    return {name: (sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values()))
            for name, d in sorted(numba_dispatchers("voxgrasp.robot").items()) if d.signatures}


def main() -> int:
    t0 = time.perf_counter()
    counts = warm_up()
    parts = ", ".join(f"{name.rsplit('.', 1)[-1]} {hits} loaded / {misses} compiled" for name, (hits, misses) in counts.items())
    print(f"voxgrasp robot warm-up: {parts} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
