"""Where ``plan()`` spends its time on the paper's objects, kernel against glue (issue 26, item 4).

``python -m benchmarks.profile_plan --out docs/plan-profile.md``

Every numba kernel that the planner's modules call from Python is wrapped in a
timer (calls between kernels stay inside the compiled code), so *kernel* time
is measured, not guessed; the rest of a plan is *glue*: Python and numpy
around the kernels.  The glue is then profiled with pyinstrument (sampling)
and listed by function, self time.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict

import numpy as np

__all__ = ["profile_plan"]


def _wrap_kernels(spent: dict) -> list[tuple[object, str, object]]:
    """Replace the module-level numba dispatchers of voxgrasp's loaded modules by timing wrappers."""
    from numba.core.registry import CPUDispatcher

    from voxgrasp.core.jit import Kernel

    undo = []
    for mod_name, mod in list(sys.modules.items()):
        if not mod_name.startswith("voxgrasp.") or mod is None:
            continue
        for attr, value in list(vars(mod).items()):
            if isinstance(value, (CPUDispatcher, Kernel)):
                label = f"{mod_name}.{attr}"

                def timed(*args, _f=value, _label=label, **kwargs):
                    t0 = time.perf_counter()
                    try:
                        return _f(*args, **kwargs)
                    finally:
                        spent[_label] += time.perf_counter() - t0

                # named after the kernel in profiles (pyinstrument names frames by their code object)
                timed.__code__ = timed.__code__.replace(co_name=f"numba:{attr}", co_qualname=f"numba:{attr}")
                setattr(mod, attr, timed)
                undo.append((mod, attr, value))
    return undo


def _self_times(frame, out: dict) -> None:
    """Sum self times (a frame's time less its real children's) by (function, file) over a pyinstrument frame tree."""
    stack = [frame]
    while stack:
        f = stack.pop()
        real = [c for c in f.children if not c.is_synthetic]
        out[(f.function or "?", f.file_path_short or "")] += f.time - sum(c.time for c in real)
        stack.extend(real)


def profile_plan(runs: int = 30, *, top: int = 15) -> str:
    """Markdown: per paper object the plan time split into kernels and glue; then the glue's hottest functions."""
    from pyinstrument import Profiler

    from voxgrasp.core.planner import plan
    from voxgrasp.perception.objects import OBJECTS, make_object
    from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR

    clouds = {name: make_object(name, seed=0, shape_error=PAPER_SHAPE_ERROR) for name in OBJECTS}
    for cloud in clouds.values():
        plan(cloud)  # compile / load every kernel first
    rows = []
    spent_all: dict = defaultdict(float)
    for name, cloud in clouds.items():
        spent: dict = defaultdict(float)
        undo = _wrap_kernels(spent)
        try:
            ts = []
            for _ in range(runs):
                t0 = time.perf_counter()
                r = plan(cloud)
                ts.append(time.perf_counter() - t0)
        finally:
            for mod, attr, value in undo:
                setattr(mod, attr, value)
        total = float(np.sum(ts))
        kernel = float(sum(spent.values()))
        for k, v in spent.items():
            spent_all[k] += v
        stage = {k: v for k, v in r.timings.items()}
        rows.append(f"| {name} | {np.median(ts) * 1e3:.2f} | {kernel / runs * 1e3:.2f} | {(total - kernel) / runs * 1e3:.2f} | "
                    f"{100 * (total - kernel) / total:.0f} % | " + ", ".join(f"{k} {v * 1e3:.2f}" for k, v in stage.items() if k != "total") + " |")
    prof = Profiler(interval=0.0002)
    undo = _wrap_kernels(defaultdict(float))
    try:
        prof.start()
        for cloud in clouds.values():
            for _ in range(runs):
                plan(cloud)
        prof.stop()
    finally:
        for mod, attr, value in undo:
            setattr(mod, attr, value)
    by_function: dict = defaultdict(float)
    _self_times(prof.last_session.root_frame(), by_function)
    grand = sum(by_function.values())
    ranked = sorted(by_function.items(), key=lambda kv: -kv[1])
    hot = [f"| `{fn}` | {path} | {t / (runs * len(clouds)) * 1e3:.3f} | {100 * t / grand:.1f} % |" for (fn, path), t in ranked[:top]]
    kern = sorted(spent_all.items(), key=lambda kv: -kv[1])
    kernels = [f"| `{k}` | {v / (runs * len(clouds)) * 1e3:.3f} |" for k, v in kern]
    return "\n".join([
        "# Where plan() spends its time (issue 26: the glue around the kernel)",
        "",
        f"Reproduce: `python -m benchmarks.profile_plan --out docs/plan-profile.md` ({runs} plans per object after a warm-up; "
        "default `PlanConfig`: 5 mm voxels, 10° steps, F1 + F2; the paper's shape error, seed 0). Kernel time is measured by "
        "timing every call into a numba kernel from Python; glue is the rest. Times are wall clock on a possibly shared "
        "machine: compare rows of the same run.",
        "",
        "| object | plan ms (median) | kernels ms (mean) | glue ms (mean) | glue share | stages ms (planner's own timings, last run) |",
        "|---|---:|---:|---:|---:|---|",
        *rows,
        "",
        "## The kernels (mean ms per plan over all objects)",
        "",
        "| kernel | ms per plan |",
        "|---|---:|",
        *kernels,
        "",
        "## The hottest functions by self time (pyinstrument, all objects)",
        "",
        "Kernel rows: `_search_kernel` (the profiler sees the candidate search under its own name) and `numba:` rows; "
        "`<built-in>` rows are C functions (scipy.ndimage, numpy reductions) called by the function above them in the tree.",
        "",
        "| function | file | ms per plan | share |",
        "|---|---|---:|---:|",
        *hot,
        "",
    ])


def main(argv: list[str] | None = None) -> int:
    s = argparse.ArgumentParser(prog="python -m benchmarks.profile_plan", description=__doc__.splitlines()[0])
    s.add_argument("--runs", type=int, default=30, help="plans per object (default 30)")
    s.add_argument("--out", help="write the markdown here")
    args = s.parse_args(argv)
    text = profile_plan(args.runs)
    if args.out:
        from voxgrasp.core.io import atomic_write

        with atomic_write(args.out, "w") as fh:
            fh.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
