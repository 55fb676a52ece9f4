"""Every defect of issue 27, each with a test: bad input is one line on stderr and exit 2; outputs are all or none."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from voxgrasp.cli.main import main
from voxgrasp.core.errors import VoxgraspError

FAST = ["--voxel", "0.01", "--step", "30"]


@pytest.fixture(scope="module")
def box(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("box")
    assert main(["object", "box", "--out", str(d / "box.ply")]) == 0
    return d / "box.ply"


def refused(argv, capsys, match: str | None = None) -> str:
    """Run argv: exit 2, exactly one line on stderr, no traceback; returns the line."""
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert code == 2, (argv, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    if match:
        assert match in lines[0], lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- TOML files
@pytest.mark.parametrize("content, match", [
    (b"\xff\xfe[hand]\n", "not UTF-8"),
    (b'[search]\npad_shifts = ["a"]\n', "list of numbers"),
    (b'[search]\nsupport_z = "desk"\n', "must be a number"),
    (b"[hand]\npalm_depth = 1e9\n", "palm_depth must be in"),
    (b"[hand]\napproach_distance = 1e9\n", "approach_distance must be in"),
    (b"[hand]\nfinger_thickness = 10.0\n", "finger_thickness must be in"),
    (b"[hand]\napproach_clearance = 10.0\n", "approach_clearance must be in"),
    (b"[objective]\nw2 = nan\n", "finite"),
    (b"[search]\ncontact_depth = inf\n", "finite"),
    (b"[search]\nrotation_step_deg = 0.001\n", "rotation_step_deg must be in"),
])
def test_bad_config_files_are_one_line(tmp_path, box, capsys, content, match):
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(content)
    refused(["plan", str(box), "--config", str(cfg)] + FAST, capsys, match)


@pytest.mark.parametrize("key", ["pad_length", "pad_width", "max_opening", "finger_thickness", "palm_depth", "palm_width",
                                 "approach_clearance", "approach_distance"])
@pytest.mark.parametrize("value", ["nan", "inf", "-1.0", "10.0"])
def test_every_hand_length_is_range_checked(tmp_path, box, capsys, key, value):
    hand = tmp_path / "h.toml"
    hand.write_text(f"[hand]\n{key} = {value}\n")
    refused(["plan", str(box), "--hand", str(hand)] + FAST, capsys, key)


def test_nan_is_refused_for_every_float_setting_of_the_plan(tmp_path, box, capsys):
    import dataclasses

    from voxgrasp.core.planner import PlanConfig

    n = 0
    for table in ("voxel", "hand", "search", "objective"):
        for f in dataclasses.fields(getattr(PlanConfig(), table)):
            if isinstance(getattr(getattr(PlanConfig(), table), f.name), float) or f.name == "support_z":
                cfg = tmp_path / "c.toml"
                cfg.write_text(f"[{table}]\n{f.name} = nan\n")
                line = refused(["plan", str(box), "--config", str(cfg)] + FAST, capsys)
                assert f.name in line or f.name.replace("_", " ") in line, line
                n += 1
    assert n >= 11


def test_config_that_is_a_folder_or_missing(tmp_path, box, capsys):
    refused(["plan", str(box), "--config", str(tmp_path)], capsys, "is a folder")
    refused(["plan", str(box), "--hand", str(tmp_path)], capsys, "is a folder")
    refused(["plan", str(box), "--hand", str(tmp_path / "none.toml")], capsys, "no such hand file")


def test_every_numeric_setting_has_a_range():
    import dataclasses
    import typing

    from voxgrasp.core.settings import RANGES
    from voxgrasp.eval.batch import BatchConfig
    from voxgrasp.eval.evaluate import EvalConfig
    from voxgrasp.perception.acquisition.pipeline import AcquisitionConfig
    from voxgrasp.perception.acquisition.render import StreamConfig
    from voxgrasp.perception.scene import SceneConfig
    from voxgrasp.robot.model import RobotConfig

    seen, missing = set(), []

    def walk(cls):
        if cls in seen:
            return
        seen.add(cls)
        obj = cls() if cls is not RobotConfig else RobotConfig(urdf="x")
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                walk(type(v))
                continue
            numeric = (isinstance(v, (int, float)) and not isinstance(v, bool)) or "float" in str(hints[f.name]) or \
                (isinstance(v, tuple) and v and all(isinstance(x, (int, float)) for x in v))
            if numeric and f"{cls.__name__}.{f.name}" not in RANGES:
                missing.append(f"{cls.__name__}.{f.name}")

    from voxgrasp.core.stages import STAGES, stage_config_class

    for cls in (BatchConfig, EvalConfig, SceneConfig, AcquisitionConfig, StreamConfig, RobotConfig):
        walk(cls)
    for name in STAGES:  # the plan's stages, registered outside core
        walk(stage_config_class(name))
    assert len(seen) >= 20 and not missing, missing


def test_check_refuses_out_of_range_and_nonfinite_values():
    from dataclasses import replace

    from voxgrasp.core.settings import check
    from voxgrasp.sim.judge import TrialConfig

    check(TrialConfig())
    with pytest.raises(VoxgraspError, match="timestep must be in"):
        check(replace(TrialConfig(), timestep=5.0))
    with pytest.raises(VoxgraspError, match="finite"):
        check(replace(TrialConfig(), lift_time=math.nan))


# ----------------------------------------------------------------------------- options
def test_negative_seed_and_steps(box, capsys):
    refused(["plan", "--object", "box", "--seed", "-1"], capsys, "--seed")
    refused(["plan", str(box), "--voxel", "0.01", "--step", "0.001"], capsys, "rotation_step_deg")
    # so small that 360 / step overflows (Hypothesis found it: an OverflowError, exit 1, before)
    refused(["plan", str(box), "--voxel", "0.01", "--step", "1.7934613251452626e-306"], capsys, "rotation step")
    refused(["plan", str(box), "--mesh-points", "100000000"], capsys, "--mesh-points")
    refused(["render-scene", "--out", "x", "--views", "0"], capsys, "--views")


def test_argparse_errors_are_one_line_without_usage(capsys):
    line = refused(["plan", "--no-such-option"], capsys, "unrecognized arguments")
    assert "usage" not in line
    refused(["plan", "--top", "ten"], capsys, "--top")
    refused([], capsys, "required")


def test_negative_numbers_after_a_space_are_values(box, capsys):
    code = main(["plan", str(box), "--robot", "katana-mobile", "--start", "-2,0,0", "--top", "1"] + FAST)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "(-2.00, 0.00)" in captured.out


def test_file_and_object_together_are_refused(box, capsys):
    refused(["plan", str(box), "--object", "box"], capsys, "not both")


def test_python_warnings_do_not_precede_the_error(tmp_path, capsys):
    p = tmp_path / "huge.npy"
    rng = np.random.default_rng(0)
    np.save(p, np.column_stack([rng.random((500, 3)) * 1e308, rng.random((500, 3))]))
    refused(["plan", str(p)] + FAST, capsys, "too large")


def test_npz_with_two_columns_and_pcd_claiming_more_points(tmp_path, box, capsys):
    np.savez(tmp_path / "two.npz", points=np.random.default_rng(0).random((3000, 2)))
    refused(["plan", str(tmp_path / "two.npz")] + FAST, capsys, "shape (N, 3)")
    assert main(["object", "box", "--out", str(tmp_path / "b.pcd")]) == 0
    data = (tmp_path / "b.pcd").read_bytes()
    i = data.index(b"DATA")
    head = data[:i].replace(b"POINTS 8400", b"POINTS 9000").replace(b"WIDTH 8400", b"WIDTH 9000")
    (tmp_path / "more.pcd").write_bytes(head + data[i:])
    capsys.readouterr()
    refused(["plan", str(tmp_path / "more.pcd")] + FAST, capsys, "header claims 9000 points")


def test_nan_map_origin_is_named(tmp_path, box, capsys):
    from PIL import Image

    Image.fromarray(np.full((40, 40), 254, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [.nan, 0.0, 0.0]\n")
    refused(["plan", str(box), "--robot", "katana-mobile", "--map", str(tmp_path / "m.yaml")] + FAST, capsys, "origin")


def test_absurd_map_resolution_and_empty_poses(tmp_path, box, capsys):
    from PIL import Image

    Image.fromarray(np.full((40, 40), 254, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 1e-12\norigin: [0.0, 0.0, 0.0]\n")
    refused(["plan", str(box), "--robot", "katana-mobile", "--map", str(tmp_path / "m.yaml")] + FAST, capsys, "resolution")
    refused(["plan", str(box), "--robot", "katana-mobile", "--start", ""] + FAST, capsys, "--start")
    refused(["plan", str(box), "--robot", "katana", "--object-pose", ""] + FAST, capsys, "--object-pose")
    refused(["plan", str(box), "--pad-shifts", ""] + FAST, capsys, "--pad-shifts")
    refused(["render-scene", "--out", str(tmp_path / "rs"), "--distance", "1e-9"], capsys, "--distance")
    refused(["batch", "plan", "box", "--out", str(tmp_path / "b"), "--timeout", "1e-9"], capsys, "--timeout")


def test_a_fine_map_is_coarsened_conservatively(tmp_path):
    from PIL import Image

    from voxgrasp.robot.base_motion import read_map

    img = np.full((3000, 2000), 254, np.uint8)
    img[1000, 500] = 0  # one occupied 1 mm pixel
    Image.fromarray(img).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.001\norigin: [0.0, 0.0, 0.0]\n")
    grid = read_map(tmp_path / "m.yaml")
    assert grid.resolution == pytest.approx(0.01) and grid.occupied.shape == (300, 200)
    assert grid.occupied.sum() == 1  # the obstacle kept, not grown beyond its coarse cell
    r, c = np.argwhere(grid.occupied)[0]
    assert (r, c) == ((3000 - 1 - 1000) // 10, 50)


def test_memory_estimate_refuses_a_fine_voxel_grid(monkeypatch):
    from voxgrasp.core.oriented_points import OrientedPoints
    from voxgrasp.core.voxel_model import VoxelConfig, build_voxel_model

    rng = np.random.default_rng(0)
    cloud = OrientedPoints(rng.random((2000, 3)) * 0.9, rng.normal(size=(2000, 3)))
    with pytest.raises(VoxgraspError, match="would need about .* GiB"):
        build_voxel_model(cloud, VoxelConfig(voxel_size=0.0005))
    monkeypatch.setenv("VOXGRASP_MEMORY_LIMIT", "1M")
    with pytest.raises(VoxgraspError, match="MiB of memory"):
        build_voxel_model(cloud, VoxelConfig(voxel_size=0.01))


def test_unreachable_ray_address_fails_fast(tmp_path, capsys):
    pytest.importorskip("ray")
    import time

    t0 = time.monotonic()
    refused(["batch", "plan", "box", "--out", str(tmp_path / "b"), "--address", "127.0.0.1:1"] + FAST, capsys, "127.0.0.1:1")
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "b").exists()  # refused before the results folder is made


# ----------------------------------------------------------------------------- outputs
def test_output_paths_are_checked_before_any_work(tmp_path, box, capsys):
    (tmp_path / "afile").write_text("x")
    cases = [
        (["--out", str(tmp_path)], "is a folder"),
        (["--out", str(tmp_path / "afile" / "g.json")], "is a file, not a folder"),
        (["--out", str(tmp_path / "nowhere" / "g.json")], "does not exist"),
        (["--out", str(box)], "is an input"),
        (["--out", str(tmp_path / "x.png"), "--png", str(tmp_path / "x.png")], "writes JSON"),
        (["--out", str(tmp_path / "x.json"), "--html", str(tmp_path / "x.json")], "both name"),
        (["--out", str(tmp_path / "g.json"), "--png", str(tmp_path / "g.png"), "--html", str(tmp_path / "g.png")], "both name"),
        (["--out", ""], "empty path"),
        (["--png", str(tmp_path / "g.jpg")], "writes PNG"),
    ]
    for extra, match in cases:
        refused(["plan", str(box)] + FAST + extra, capsys, match)
    refused(["voxelize", str(box), "--out", str(tmp_path / "m.txt")], capsys, "writes NPZ")
    refused(["object", "box", "--out", str(tmp_path / "o.txt")], capsys, "give a name ending in")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_two_outputs_at_one_path(tmp_path):
    from voxgrasp.core.outputs import Output, Outputs

    same = tmp_path / "g.json"
    with pytest.raises(VoxgraspError, match="both name"):
        Outputs([Output("--out", str(same), (".json",)), Output("--plane", str(tmp_path / "." / "g.json"), (".json",))])
    with pytest.raises(VoxgraspError, match="lies in the output folder"):
        Outputs([Output("--out", str(tmp_path / "d"), (), True), Output("--plane", str(tmp_path / "d" / "p.json"), (".json",))])
    outs = Outputs([Output("--out", str(same), (".json",)), Output("--png", None, (".png",))])
    outs.temp("--out").write_text("{}")
    assert outs.commit() == [str(same)] and same.read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_a_failing_writer_leaves_no_output(tmp_path, box, capsys, monkeypatch):
    import voxgrasp.viz.figures as figures

    def broken(*a, **k):
        raise VoxgraspError("the figure failed")

    monkeypatch.setattr(figures, "plot_grasps", broken)
    refused(["plan", str(box), "--out", str(tmp_path / "g.json"), "--png", str(tmp_path / "g.png")] + FAST, capsys, "figure failed")
    assert list(tmp_path.iterdir()) == []


def test_an_output_written_meanwhile_is_not_replaced(tmp_path, box, capsys, monkeypatch):
    import voxgrasp.core.planner as planner

    out = tmp_path / "g.json"
    real = planner.plan

    def plan_and_meanwhile_another_run_writes(*a, **k):
        res = real(*a, **k)
        out.write_text('{"other": 1}')
        return res

    monkeypatch.setattr(planner, "plan", plan_and_meanwhile_another_run_writes)
    refused(["plan", str(box), "--out", str(out)] + FAST, capsys, "written by another process")
    assert json.loads(out.read_text()) == {"other": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_render_scene_writes_every_file_or_none(tmp_path, capsys, monkeypatch):
    import voxgrasp.perception.scene_render as sr

    real = sr.write_scene

    def half(out, scene, views):
        real(out, scene, views)
        raise VoxgraspError("disk full after the files")

    monkeypatch.setattr(sr, "write_scene", half)
    refused(["render-scene", "--object", "box", "--out", str(tmp_path / "rs")], capsys, "disk full")
    assert not (tmp_path / "rs").exists()


def test_json_never_holds_nan():
    from voxgrasp.core.io import json_text

    text = json_text({"a": math.nan, "b": [1.0, math.inf, np.float64(-np.inf)], "c": np.array([1.0, np.nan])})
    def no_constant(name):
        raise AssertionError(f"bare {name} in JSON")

    data = json.loads(text, parse_constant=no_constant)
    assert data["a"] is None and data["b"] == [1.0, None, None] and data["c"] == [1.0, None]
    assert data["null_values"] == {"a": "NaN", "b[1]": "Infinity", "b[2]": "-Infinity", "c[1]": "NaN"}


def test_cli_module_runs_without_warnings(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    r = subprocess.run([sys.executable, "-W", "error::RuntimeWarning", "-m", "voxgrasp.cli.main", "objects"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr


# ----------------------------------------------------------------------------- permissions (as another user)
NOBODY = 65534


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="needs root to act as user nobody")
def test_unreadable_inputs_and_unwritable_folders_as_another_user(box, capsys, request):
    """Mode bits do not stop root: run the command as user nobody, where they do."""
    import shutil

    import tempfile

    base = Path(tempfile.mkdtemp(prefix="voxgrasp-perm-", dir="/tmp"))  # pytest's tmp_path is root's own (0700)
    request.addfinalizer(lambda: shutil.rmtree(base, ignore_errors=True))
    os.chmod(base, 0o777)
    locked = base / "locked"
    locked.mkdir()
    shutil.copy(box, locked / "box.ply")
    os.chmod(locked, 0o000)
    secret = base / "secret.ply"
    shutil.copy(box, secret)
    os.chmod(secret, 0o000)
    ro = base / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    readable = base / "box.ply"
    shutil.copy(box, readable)
    os.chmod(readable, 0o644)
    cases = [
        ([str(locked / "box.ply")], "permission denied"),
        ([str(secret)], "permission denied"),
        ([str(readable), "--out", str(ro / "g.json")], "cannot write in"),
        ([str(readable), "--out", str(base / "g.json"), "--png", str(ro / "g.png")], "cannot write in"),
    ]
    # warm up every import as root (the interpreter's own files may not be readable by nobody), then run as nobody
    assert main(["plan", str(readable), "--out", str(base / "w.json"), "--png", str(base / "w.png")] + FAST) == 0
    (base / "w.json").unlink()
    (base / "w.png").unlink()
    for extra, match in cases:
        os.setegid(NOBODY)
        os.seteuid(NOBODY)
        try:
            code = main(["plan"] + extra + FAST)
        finally:
            os.seteuid(0)
            os.setegid(0)
        lines = capsys.readouterr().err.splitlines()
        assert code == 2 and len(lines) == 1 and match in lines[0], (extra, lines)
        assert not (base / "g.json").exists()


def test_camera_sizes_that_are_not_numbers_are_refused():
    # found by the generated suite: 'width': 'w' escaped as ValueError from int('w')
    from voxgrasp.perception.depth import Camera

    for bad in ("w", None, float("nan"), float("inf"), 2.5, True):
        with pytest.raises(VoxgraspError, match="width"):
            Camera(fx=60.0, fy=60.0, cx=32.0, cy=24.0, width=bad, height=48)
