"""The ahead-of-time kernels (core/aot.py, core/jit.py): built at set-up, identical to numba's, used only when valid."""

import dataclasses
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from voxgrasp.core import jit
from voxgrasp.core.config import load_config
from voxgrasp.core.planner import plan
from voxgrasp.core.voxel_fill import outside_of
from voxgrasp.perception.objects import make_object
from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR

REBUILD = "rebuild it: .venv/bin/python -m voxgrasp.core.aot examples/balanced.toml"
built = pytest.mark.skipif(not jit.aot_status()["used"], reason=f"ahead-of-time kernels: {jit.aot_status()['reason']}")


@pytest.fixture
def numba_only(monkeypatch):
    """Run the test's body through numba, then restore what the process used."""
    def switch():
        monkeypatch.setenv("VOXGRASP_JIT", "1")
        jit._STATUS.clear()

    yield switch
    monkeypatch.delenv("VOXGRASP_JIT", raising=False)
    jit._STATUS.clear()


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler: set-up cannot build it")
def test_set_up_built_the_module_for_these_sources():
    status = jit.aot_status()
    assert status["used"] or "VOXGRASP_JIT" in status["reason"], f"{status['reason']}; {REBUILD}"


@built
@pytest.mark.parametrize("name, preset, voxel", [("box", None, 0.005), ("bottle", None, 0.005), ("sphere", "paper", 0.005),
                                                  ("cylinders", None, 0.010), ("hollow_box", "paper", 0.010)])
def test_plans_are_identical_through_numba_and_ahead_of_time(numba_only, name, preset, voxel):
    cfg = load_config(preset)
    cfg = dataclasses.replace(cfg, voxel=dataclasses.replace(cfg.voxel, voxel_size=voxel))
    cloud = make_object(name, seed=3, shape_error=PAPER_SHAPE_ERROR)
    a = plan(cloud, cfg, top=10)
    assert jit._STATUS["used"]
    numba_only()
    b = plan(cloud, cfg, top=10)
    assert not jit._STATUS["used"]
    for field in dataclasses.fields(a.candidates):
        x, y = getattr(a.candidates, field.name), getattr(b.candidates, field.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=field.name)
    np.testing.assert_array_equal(a.F, b.F)
    assert [g.F for g in a.grasps] == [g.F for g in b.grasps]
    np.testing.assert_array_equal(a.model.solid, b.model.solid)


@built
def test_arguments_of_other_types_go_to_numba():
    # a Fortran-ordered grid is not a type the module was built for: the call falls back to numba, same answer
    rng = np.random.default_rng(0)
    wall = rng.random((9, 8, 7)) < 0.3
    c_order = outside_of(wall)
    f_order = outside_of(np.asfortranarray(wall))
    np.testing.assert_array_equal(c_order, f_order)


@built
def test_a_plan_process_does_not_import_numba(tmp_path):
    code = ("import sys, contextlib, io\nfrom voxgrasp.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    rc = main(sys.argv[1:])\n"
            "print(rc, 'numba' in sys.modules)\n")
    env = {k: v for k, v in os.environ.items() if k != "VOXGRASP_JIT"}
    out = subprocess.run([sys.executable, "-c", code, "plan", "--object", "box", "--out", str(tmp_path / "g.json")],
                         capture_output=True, text=True, env=env, timeout=300)
    assert out.stdout.split() == ["0", "False"], out.stderr[-2000:]


def test_a_manifest_for_other_sources_is_not_used(tmp_path, monkeypatch):
    manifest = {"numba": "0", "sources": ["voxel_fill.py"], "stamp": "0" * 64, "environment": jit._environment(), "exports": []}
    (tmp_path / "m.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(jit, "_MANIFEST", tmp_path / "m.json")
    monkeypatch.delenv("VOXGRASP_JIT", raising=False)
    status = jit._load()
    assert not status["used"] and "sources changed" in status["reason"]
    manifest["stamp"] = jit.source_stamp([jit.Path(jit.__file__).parent / "voxel_fill.py"])
    manifest["environment"] = dict(manifest["environment"], python="2.7.18")
    (tmp_path / "m.json").write_text(json.dumps(manifest))
    status = jit._load()
    assert not status["used"] and "another Python" in status["reason"]
