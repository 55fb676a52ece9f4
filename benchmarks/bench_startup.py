"""Start-up figures (issue 26, "Fast from the first call"): fresh processes, wall time.

A user sees the whole process, not the kernel: interpreter start, imports,
loading the compiled kernels, planning, printing.  Each figure is the median
wall time of fresh processes after one untimed warm-up process (so the numba
cache and the operating system's file cache are warm).
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["bench_startup", "process_times"]

#: the command timed, as a user types it
PLAN_BOX = ["plan", "--object", "box"]

#: a process that does nothing but what every numba-cached program must: import numpy and numba, load one
#: function from numba's on-disk cache (numba then fills its typing and target registries, a fixed cost) and
#: call it.  Its cache lands in ``__pycache__`` of the working directory (the untimed warm-up run fills it).
NUMBA_FLOOR = (
    "import pathlib, sys; p = pathlib.Path('numba_floor.py'); p.exists() or p.write_text("
    "'import numba\\n@numba.njit(cache=True)\\ndef f(x):\\n    return x + 1\\n'); "
    "sys.path.insert(0, '.'); import numpy, numba_floor; numba_floor.f(1.0)"
)


def _voxgrasp_command() -> list[str]:
    """The ``voxgrasp`` console script beside this interpreter, else the same entry point through ``-c``."""
    script = Path(sys.executable).with_name("voxgrasp")
    if script.exists() or shutil.which("voxgrasp") == str(script):
        return [sys.executable, str(script)]
    return [sys.executable, "-c", "import sys; from voxgrasp.cli import main; sys.argv[0] = 'voxgrasp'; sys.exit(main())"]


def process_times(argv: list[str], repeat: int, *, cwd: str | os.PathLike | None = None) -> np.ndarray:
    """Wall and CPU times (s) of ``repeat`` fresh runs of ``argv``, after one untimed warm-up run.

    Returns
    -------
    times : ndarray, shape (repeat, 2)
        Wall time and the child's CPU time (user + system) of each run.  On a
        loaded machine the wall time grows with the wait for a core; the CPU
        time much less.

    Raises
    ------
    RuntimeError
        When a run fails (its stderr is quoted).
    """
    def once() -> tuple[float, float]:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run(argv, capture_output=True, text=True, cwd=cwd, timeout=600)
        dt = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if out.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({out.returncode}): {out.stderr.strip()[-400:]}")
        return dt, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)

    once()
    return np.array([once() for _ in range(max(1, repeat))])


def bench_startup(repeat: int, *, tmp: str | os.PathLike) -> str:
    """Table: a fresh ``voxgrasp plan --object box`` process and a bare ``import voxgrasp``, median wall time."""
    from voxgrasp.core.jit import aot_status

    target = 0.6
    status = aot_status()
    plan_t = process_times(_voxgrasp_command() + PLAN_BOX, repeat, cwd=tmp)
    paper_t = process_times(_voxgrasp_command() + PLAN_BOX + ["--config", "paper"], repeat, cwd=tmp)
    os.environ["VOXGRASP_JIT"] = "1"
    try:
        numba_t = process_times(_voxgrasp_command() + PLAN_BOX, repeat, cwd=tmp)
    finally:
        del os.environ["VOXGRASP_JIT"]
    import_t = process_times([sys.executable, "-c", "import voxgrasp"], repeat, cwd=tmp)
    bare_t = process_times([sys.executable, "-c", "pass"], repeat, cwd=tmp)
    numpy_t = process_times([sys.executable, "-c", "import numpy"], repeat, cwd=tmp)
    floor_t = process_times([sys.executable, "-c", NUMBA_FLOOR], repeat, cwd=tmp)

    def row(label, t, verdict):
        wall, cpu = t[:, 0], t[:, 1]
        return [label, f"{np.median(wall):.3f}", f"{wall.min():.3f} – {wall.max():.3f}", f"{np.median(cpu):.3f}", verdict]

    wall = float(np.median(plan_t[:, 0]))
    rows = [
        row(f"`voxgrasp plan --object box` ({'ahead-of-time kernels' if status['used'] else 'numba cache: ' + status['reason']})",
            plan_t, f"≤ {target:g} s wall: {'met' if wall <= target else 'NOT met'}"),
        row("`voxgrasp plan --object box --config paper`", paper_t, "–"),
        row("`VOXGRASP_JIT=1 voxgrasp plan --object box` (the kernels through numba's cache, no ahead-of-time module)",
            numba_t, "–"),
        row("`python -c 'import voxgrasp'`", import_t, "–"),
        row("`python -c 'import numpy'` (for scale)", numpy_t, "–"),
        row("numba's floor: one trivial `@njit(cache=True)` function loaded from its cache and called", floor_t,
            f"{'below' if np.median(floor_t[:, 0]) <= target else 'above'} {target:g} s"),
        row("`python -c 'pass'` (the interpreter alone)", bare_t, "–"),
    ]
    header = ["fresh process", "median wall s", "wall range s", "median CPU s (user + sys)", "target (issue 26: warm process)"]
    out = ["| " + " | ".join(header) + " |", "|---|---:|---:|---:|---:|"] + ["| " + " | ".join(r) + " |" for r in rows]
    return (f"Median of {max(1, repeat)} fresh processes after one warm-up run; the planning configuration is the preset "
            "`default` (what `voxgrasp plan` uses: three pad positions, the 2 mm surface clearance, no robot, no model trial), "
            "and beside it the paper's method.  Set-up builds the core's kernels ahead of time (`python -m voxgrasp.core.aot`, "
            "the Makefile's venv step), so a plan process does not import numba; the `VOXGRASP_JIT=1` row is the same "
            "command through numba's on-disk cache, as a process runs without that module.  The numba floor row is what any "
            "process that loads numba-compiled code from numba's cache pays before it does any work (import numba, and "
            "on the first cached function numba fills its typing and lowering registries, which imports scipy.linalg "
            "for its BLAS check).\n\n" + "\n".join(out) + "\n\n"
            + import_profile(_voxgrasp_command() + PLAN_BOX, cwd=tmp))


def in_process(repeat: int = 7, rounds: int = 3) -> str:
    """Table: ``plan()`` of each paper object in one process, through the ahead-of-time module and through numba,
    alternating rounds (median ms of ``repeat`` plans per round, median over rounds)."""
    import time as _time

    from voxgrasp.core import jit
    from voxgrasp.core.config import load_config
    from voxgrasp.core.planner import plan
    from voxgrasp.perception.objects import make_object
    from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR

    if not jit.aot_status()["used"]:
        return f"(no ahead-of-time module: {jit.aot_status()['reason']})\n"
    cfg = load_config(None)
    names = ("box", "hollow_box", "ellipsoid", "sphere", "cylinders", "bottle")
    clouds = {n: make_object(n, seed=0, shape_error=PAPER_SHAPE_ERROR) for n in names}
    ms = {(n, m): [] for n in names for m in ("aot", "numba")}
    before = os.environ.get("VOXGRASP_JIT")
    try:
        for _ in range(rounds):
            for mode in ("aot", "numba"):
                if mode == "numba":
                    os.environ["VOXGRASP_JIT"] = "1"
                else:
                    os.environ.pop("VOXGRASP_JIT", None)
                jit._STATUS.clear()
                for n, cloud in clouds.items():
                    plan(cloud, cfg, top=10)
                    ts = []
                    for _ in range(repeat):
                        t0 = _time.perf_counter()
                        plan(cloud, cfg, top=10)
                        ts.append(_time.perf_counter() - t0)
                    ms[(n, mode)].append(1000 * float(np.median(ts)))
    finally:
        if before is None:
            os.environ.pop("VOXGRASP_JIT", None)
        else:
            os.environ["VOXGRASP_JIT"] = before
        jit._STATUS.clear()
    rows = []
    for n in names:
        a, b = float(np.median(ms[(n, "aot")])), float(np.median(ms[(n, "numba")]))
        rows.append(f"| {n} | {a:.1f} | {b:.1f} | {a / b:.2f} |")
    return (f"In one process, `plan()` with the default preset (the paper's shape error, seed 0), median of {repeat} plans "
            f"per round, {rounds} alternating rounds:\n\n| object | ahead-of-time ms | numba ms | ratio |\n|---|---:|---:|---:|\n"
            + "\n".join(rows) + "\n")


def import_profile(argv: list[str], *, cwd: str | os.PathLike | None = None, top: int = 8) -> str:
    """Table: import time of one ``argv`` process (``python -X importtime``), summed by top-level package."""
    out = subprocess.run([argv[0], "-X", "importtime", *argv[1:]], capture_output=True, text=True, cwd=cwd, timeout=600)
    by_package: dict[str, int] = {}
    for line in out.stderr.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, _, name = (p.strip() for p in line.split(":", 1)[1].split("|"))  # self, cumulative, module
        package = name.split(".")[0]
        by_package[package] = by_package.get(package, 0) + int(self_us)
    total = sum(by_package.values())
    ranked = sorted(by_package.items(), key=lambda kv: -kv[1])
    rows = [f"| {name} | {us / 1000:.0f} | {100 * us / max(total, 1):.0f} % |" for name, us in ranked[:top]]
    rest = sum(us for _, us in ranked[top:])
    rows.append(f"| everything else ({len(ranked) - top} packages) | {rest / 1000:.0f} | {100 * rest / max(total, 1):.0f} % |")
    return ("Where a `voxgrasp plan --object box` process spends its import time (one process, `python -X importtime`, "
            f"self time summed by top-level package; {total / 1000:.0f} ms in all):\n\n"
            "| package | import ms | share |\n|---|---:|---:|\n" + "\n".join(rows) + "\n")


def compare_trees(sources: list[str], repeat: int, *, tmp: str | os.PathLike) -> str:
    """Table: the same fresh-process figures for several source trees (``PYTHONPATH=<src>``), measured in one run."""
    rows = []
    for src in sources:
        env_before = os.environ.get("PYTHONPATH")
        os.environ["PYTHONPATH"] = src
        try:
            plan_t = process_times(_voxgrasp_command() + PLAN_BOX, repeat, cwd=tmp)
            import_t = process_times([sys.executable, "-c", "import voxgrasp"], repeat, cwd=tmp)
        finally:
            if env_before is None:
                os.environ.pop("PYTHONPATH", None)
            else:
                os.environ["PYTHONPATH"] = env_before
        head = subprocess.run(["git", "-C", src, "log", "-1", "--format=%h"], capture_output=True, text=True).stdout.strip() or "?"
        rows.append(f"| `{src}` at {head} | {np.median(plan_t[:, 0]):.3f} | {np.median(plan_t[:, 1]):.3f} | "
                    f"{np.median(import_t[:, 0]):.3f} | {np.median(import_t[:, 1]):.3f} |")
    return ("| source tree | `voxgrasp plan --object box` wall s | its CPU s | `import voxgrasp` wall s | its CPU s |\n"
            "|---|---:|---:|---:|---:|\n" + "\n".join(rows) + "\n")


if __name__ == "__main__":
    import argparse
    import tempfile

    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_startup",
                                 description="fresh-process start-up: this install's table (no sources), or several source trees")
    ap.add_argument("sources", nargs="*", help="src folders to put on PYTHONPATH in turn (none: make bench's start-up table alone)")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        if a.sources:
            text = (f"Median of {a.repeat} fresh processes per tree after one warm-up each (numba caches warm), one run: "
                    f"`python -m benchmarks.bench_startup {' '.join(a.sources)} --repeat {a.repeat}`.\n\n"
                    + compare_trees(a.sources, a.repeat, tmp=d))
        else:
            text = (f"# Start-up of a fresh process (issue 26)\n\n`python -m benchmarks.bench_startup --repeat {a.repeat} "
                    f"--out docs/startup.md` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
                    f"{os.getloadavg()[0]:.1f}): the same table as `make bench`'s, alone; compare rows of one run.\n\n"
                    + bench_startup(a.repeat, tmp=d) + "\n" + in_process())
    if a.out:
        Path(a.out).write_text(text)
    print(text)
