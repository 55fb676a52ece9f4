"""Build the robot's kernels (inverse kinematics, base motion) ahead of time, at set-up.

``python -m voxgrasp.robot.aot`` (the Makefile's venv step runs it after the core's) places the demo's robot
for a box's best grasps through numba (:func:`voxgrasp.robot.warmup.warm_up`) to learn the kernels' argument
types, then builds them into ``voxgrasp/robot/_aot_kernels*.so`` with its manifest
(:func:`voxgrasp.core.aot.build`; :mod:`voxgrasp.core.jit` decides per call whether to use it).  With it,
``voxgrasp plan --robot`` and ``voxgrasp demo`` do not import numba.
"""

from __future__ import annotations

import sys

from voxgrasp.core.aot import run

__all__ = ["KERNELS"]

#: The robot's kernels compiled ahead of time: ``module:function`` (those Python calls; ``_visible_nb`` is
#: called only inside ``_string_pull_nb`` and is compiled into it).
KERNELS = (
    "voxgrasp.robot.inverse_kinematics:_error",
    "voxgrasp.robot.inverse_kinematics:_lm_update",
    "voxgrasp.robot.base_motion:_string_pull_nb",
)


def main() -> int:
    from voxgrasp.robot.warmup import warm_up

    return run(KERNELS, "voxgrasp.robot", warm_up, "python -m voxgrasp.robot.aot")


if __name__ == "__main__":
    sys.exit(main())
