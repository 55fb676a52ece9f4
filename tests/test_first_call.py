"""A fresh process plans the box without compiling: the warm-up's numba cache is found and valid.

Plans normally go through the ahead-of-time module and import no numba (tests/test_aot.py); these tests
check the path a process takes without it (``VOXGRASP_JIT=1``, or a module built for other sources).
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import voxgrasp

SRC = Path(voxgrasp.__file__).resolve().parents[1]  # the tree this test imports (src/)
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# A user's first call (the command line given), then every numba function's cache statistics
PROBE = r"""
import contextlib, io, json, sys
from voxgrasp.cli.main import main
with contextlib.redirect_stdout(io.StringIO()):
    rc = main(sys.argv[1:])
from voxgrasp.core.warmup import numba_dispatchers
stats = {n: [sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values())]
         for n, d in numba_dispatchers().items() if d.signatures}
print(json.dumps({"rc": rc, "stats": stats}))
"""


def _run(src: Path, *args: str, code: str | None = None, module: str = "voxgrasp.core.warmup") -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["VOXGRASP_JIT"] = "1"
    env["PYTHONPATH"] = os.pathsep.join([str(src)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    cmd = [sys.executable, "-c", code, *args] if code else [sys.executable, "-m", module, *args]
    out = subprocess.run(cmd, env=env, cwd=src.parent, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    return out


def _probe(src: Path, *args: str) -> dict:
    result = json.loads(_run(src, *args, code=PROBE).stdout.strip().splitlines()[-1])
    assert result["rc"] == 0
    return result["stats"]


def assert_first_calls_compile_nothing(src: Path) -> None:
    """Plan the box in fresh processes (both voxel sizes) and fail if a numba function compiled."""
    for args in ((), ("--voxel", "0.01")):
        stats = _probe(src, "plan", "--object", "box", *args)
        assert {"voxgrasp.core.search.kernel._search_kernel", "voxgrasp.core.scoring.gravity_balance._f2_kernel"} <= set(stats)
        compiled = {name: misses for name, (hits, misses) in stats.items() if misses}
        assert not compiled, f"compiled in the first call {args}: {compiled}"
        assert all(hits >= 1 for hits, _ in stats.values())


def test_a_fresh_process_after_the_warm_up_compiles_nothing():
    _run(SRC, str(EXAMPLES / "balanced.toml"))  # what the Makefile's venv step runs (a no-op when the cache is warm)
    assert_first_calls_compile_nothing(SRC)


def test_the_demo_after_both_warm_ups_compiles_nothing(tmp_path):
    # `make demo` after the venv step: the demo places the mobile Katana (inverse kinematics, base motion)
    if not (SRC / "voxgrasp" / "data" / "three-bundle.js").exists():
        pytest.skip("the demo's viewer needs the three.js bundle (make viewer)")
    _run(SRC, str(EXAMPLES / "balanced.toml"))
    _run(SRC, module="voxgrasp.robot.warmup")
    stats = _probe(SRC, "demo", "--out", str(tmp_path / "demo"))
    assert {"voxgrasp.robot.inverse_kinematics._lm_update", "voxgrasp.robot.base_motion._string_pull_nb"} <= set(stats)
    compiled = {name: misses for name, (hits, misses) in stats.items() if misses}
    assert not compiled, f"compiled in the demo: {compiled}"


@pytest.mark.slow
def test_without_the_warm_up_the_first_call_compiles(tmp_path):
    # the control: a copy of the package with no __pycache__ (no warm-up) fails the check above
    shutil.copytree(SRC / "voxgrasp", tmp_path / "src" / "voxgrasp", ignore=shutil.ignore_patterns("__pycache__"))
    with pytest.raises(AssertionError, match="compiled in the first call"):
        assert_first_calls_compile_nothing(tmp_path / "src")
