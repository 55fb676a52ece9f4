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

REBUILD = ("rebuild them: .venv/bin/python -m voxgrasp.core.aot examples/balanced.toml; "
           ".venv/bin/python -m voxgrasp.robot.aot")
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
@pytest.mark.parametrize("package", ["voxgrasp.core", "voxgrasp.robot"])
def test_set_up_built_the_module_for_these_sources(package):
    status = jit.aot_status(package)
    assert status["used"] or "VOXGRASP_JIT" in status["reason"], f"{package}: {status['reason']}; {REBUILD}"


@built
@pytest.mark.parametrize("name, preset, voxel", [("box", None, 0.005), ("bottle", None, 0.005), ("sphere", "paper", 0.005),
                                                  ("cylinders", None, 0.010), ("hollow_box", "paper", 0.010)])
def test_plans_are_identical_through_numba_and_ahead_of_time(numba_only, name, preset, voxel):
    cfg = load_config(preset)
    cfg = dataclasses.replace(cfg, voxel=dataclasses.replace(cfg.voxel, voxel_size=voxel))
    cloud = make_object(name, seed=3, shape_error=PAPER_SHAPE_ERROR)
    a = plan(cloud, cfg, top=10)
    assert jit.aot_status()["used"]
    numba_only()
    b = plan(cloud, cfg, top=10)
    assert not jit.aot_status()["used"]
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


robot_built = pytest.mark.skipif(not jit.aot_status("voxgrasp.robot")["used"],
                                 reason=f"the robot's ahead-of-time kernels: {jit.aot_status('voxgrasp.robot')['reason']}")


@robot_built
def test_the_robot_places_identically_through_numba_and_ahead_of_time(numba_only):
    from voxgrasp.core.planner import PlanConfig
    from voxgrasp.core.warmup import box_cloud
    from voxgrasp.robot.base_motion import EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, example_room_path
    from voxgrasp.robot.search import RobotSearchConfig, search_robot

    config = PlanConfig()
    grasps = plan(box_cloud(rng=np.random.default_rng(1)), config, top=5).grasps
    cfg = RobotSearchConfig(name="katana-mobile", map=example_room_path(), start=EXAMPLE_ROOM_START,
                            object_pose=EXAMPLE_ROOM_OBJECT)
    a = search_robot(grasps, cfg, config.objective.weights(), top=3)
    assert jit.aot_status("voxgrasp.robot")["used"]
    numba_only()
    b = search_robot(grasps, cfg, config.objective.weights(), top=3)
    assert a.order == b.order and a.F == b.F
    assert [p.to_dict() for p in a.placements] == [p.to_dict() for p in b.placements]
    counts = {k: v for k, v in a.stats.items() if k != "timings_s"}
    assert counts == {k: v for k, v in b.stats.items() if k != "timings_s"}


@built
@robot_built
def test_a_robot_plan_process_does_not_import_numba(tmp_path):
    code = ("import sys, contextlib, io\nfrom voxgrasp.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    rc = main(sys.argv[1:])\n"
            "print(rc, 'numba' in sys.modules)\n")
    env = {k: v for k, v in os.environ.items() if k != "VOXGRASP_JIT"}
    out = subprocess.run([sys.executable, "-c", code, "plan", "--object", "box", "--robot", "katana-mobile",
                          "--out", str(tmp_path / "g.json")], capture_output=True, text=True, env=env, timeout=300)
    assert out.stdout.split() == ["0", "False"], out.stderr[-2000:]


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
    core = jit.Path(jit.__file__).parent
    manifest = {"module": "voxgrasp.core._aot_kernels", "numba": "0", "sources": ["voxel_fill.py"], "stamp": "0" * 64,
                "environment": jit._environment(), "exports": []}
    (tmp_path / jit.MANIFEST_NAME).write_text(json.dumps(manifest))
    shutil.copy(core / "voxel_fill.py", tmp_path / "voxel_fill.py")
    monkeypatch.delenv("VOXGRASP_JIT", raising=False)
    status = jit._load(tmp_path)
    assert not status["used"] and "sources changed" in status["reason"]
    manifest["stamp"] = jit.source_stamp([tmp_path / "voxel_fill.py"])
    (tmp_path / jit.MANIFEST_NAME).write_text(json.dumps(manifest))
    assert jit._load(tmp_path)["used"]  # the control: the same manifest with the right digest is used
    manifest["environment"] = dict(manifest["environment"], python="2.7.18")
    (tmp_path / jit.MANIFEST_NAME).write_text(json.dumps(manifest))
    status = jit._load(tmp_path)
    assert not status["used"] and "another Python" in status["reason"]
