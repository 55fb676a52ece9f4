import json
import subprocess
import sys

import numpy as np
import pytest

from voxgrasp.cli.main import main
from voxgrasp.perception.formats import write_oriented_points
from voxgrasp.perception.objects import make_object


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def box_ply(tmp_path):
    path = tmp_path / "box.ply"
    write_oriented_points(path, make_object("box", seed=0))
    return path


def test_voxelize_prints_counts_and_writes_model(tmp_path, box_ply, capsys):
    out = tmp_path / "model.npz"
    code, text, err = run(["voxelize", str(box_ply), "--out", str(out)], capsys)
    assert code == 0 and err == ""
    assert "points in:      8,400" in text and "surface voxels:" in text and "solid voxels:" in text and "time:" in text
    assert out.exists()


def test_voxelize_json_and_units(tmp_path, capsys):
    path = tmp_path / "box_mm.xyz"
    c = make_object("box", seed=0)
    np.savetxt(path, np.hstack([c.points * 1000, c.normals]))
    code, text, _ = run(["voxelize", str(path), "--units", "mm", "--voxel", "0.01", "--json"], capsys)
    data = json.loads(text)
    assert code == 0 and data["points_in"] == 8400 and data["voxel_size_m"] == 0.01 and data["surface_voxels"] > 100


def test_millimetres_read_as_metres_is_explained(tmp_path, capsys):
    path = tmp_path / "box_mm.xyz"
    c = make_object("box", seed=0)
    np.savetxt(path, np.hstack([c.points * 1000, c.normals]))
    out = tmp_path / "m.npz"
    code, text, err = run(["voxelize", str(path), "--out", str(out)], capsys)
    assert code == 2 and text == ""
    assert err.startswith("voxgrasp: error:") and "--units mm" in err and err.count("\n") == 1
    assert not out.exists() and list(tmp_path.iterdir()) == [path]


@pytest.mark.parametrize(
    "content, name, message",
    [
        (b"", "e.ply", "empty"),
        (b"garbage\x00\x01", "g.ply", "corrupt|cannot parse"),
        (b"1 2 3\n", "x.dat", "unknown file type"),
        (b"nan nan nan\n", "n.xyz", "NaN"),
        (b"0 0 0 0 0 1\n" * 50, "same.xyz", "identical"),
    ],
)
def test_bad_input_exit_code_2_one_line_no_output(tmp_path, capsys, content, name, message):
    import re

    path = tmp_path / name
    path.write_bytes(content)
    out = tmp_path / "m.npz"
    code, text, err = run(["voxelize", str(path), "--out", str(out)], capsys)
    assert code == 2 and re.search(message, err) and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_nan_rows_are_reported(tmp_path, capsys):
    c = make_object("box", seed=0)
    arr = np.hstack([c.points, c.normals])
    arr[:7, 0] = np.nan
    path = tmp_path / "c.npy"
    np.save(path, arr)
    code, text, _ = run(["voxelize", str(path)], capsys)
    assert code == 0 and "dropped 7 rows with NaN/inf" in text


def test_config_file(tmp_path, box_ply, capsys):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[voxel]\nvoxel_size = 0.01\nmin_points = 2\n")
    code, text, _ = run(["voxelize", str(box_ply), "--config", str(cfg), "--json"], capsys)
    data = json.loads(text)
    assert data["voxel_size_m"] == 0.01 and data["min_points"] == 2
    cfg.write_text("[voxel]\nvoxel_sise = 0.01\n")
    code, _, err = run(["voxelize", str(box_ply), "--config", str(cfg)], capsys)
    assert code == 2 and "voxel_sise" in err


def test_objects_and_object_export(tmp_path, capsys):
    code, text, _ = run(["objects"], capsys)
    assert code == 0 and all(n in text for n in ("box", "hollow_box", "ellipsoid", "sphere", "cylinders", "bottle"))
    out = tmp_path / "b.pcd"
    code, text, _ = run(["object", "bottle", "--out", str(out), "--shape-error"], capsys)
    assert code == 0 and out.exists()
    code, _, err = run(["object", "teapot", "--out", str(tmp_path / "t.ply")], capsys)
    assert code == 2 and "unknown object" in err and not (tmp_path / "t.ply").exists()


def test_demo_plans_the_box_and_writes_pictures_and_json(tmp_path):
    import subprocess
    import sys

    # a fresh process, as `make demo` runs it: its offscreen GL context is the process's first (MuJoCo cannot
    # always make another after other tests' renderers in the same process)
    out = subprocess.run([sys.executable, "-c", "import sys; from voxgrasp.cli import main; sys.exit(main(sys.argv[1:]))",
                          "demo", "--out", str(tmp_path / "d")], capture_output=True, text=True, timeout=600)
    code, text = out.returncode, out.stdout
    assert code == 0 and "rank" in text, out.stderr[-2000:]
    data = json.loads((tmp_path / "d" / "grasps.json").read_text())
    assert data["model"]["points_in"] == 8400 and len(data["grasps"]) == 10
    for png in ("grasps.png", "voxel_model.png"):
        assert (tmp_path / "d" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the pick of the same box in MuJoCo: its report, and its strip exactly when the report names one
    pick = json.loads((tmp_path / "d" / "pick.json").read_text())
    assert pick["object"] == "box" and [s["name"] for s in pick["stages"]][:1] == ["drive"]
    assert ("pick in MuJoCo: success" in text) == pick["success"]
    strip = tmp_path / "d" / "pick-strip.png"
    assert (pick["picture_strip"] is None and not strip.exists()) or strip.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_without_the_pick(tmp_path, capsys):
    code, _, _ = run(["demo", "--no-pick", "--out", str(tmp_path / "d")], capsys)
    assert code == 0 and (tmp_path / "d" / "grasps.json").exists() and not (tmp_path / "d" / "pick.json").exists()


def test_plan_a_file_writes_json_and_png(tmp_path, box_ply, capsys):
    out, png = tmp_path / "g.json", tmp_path / "g.png"
    code, text, err = run(["plan", str(box_ply), "--top", "3", "--out", str(out), "--png", str(png)], capsys)
    assert code == 0 and err == ""
    data = json.loads(out.read_text())
    assert len(data["grasps"]) == 3 and data["grasps"][0]["rank"] == 1
    assert png.stat().st_size > 10_000
    assert "feasible" in text and "rejected" in text


def test_plan_builtin_object_json_stdout(capsys):
    code, text, _ = run(["plan", "--object", "sphere", "--shape-error", "--top", "2", "--json", "--step", "20"], capsys)
    data = json.loads(text)
    assert code == 0 and len(data["grasps"]) == 2 and data["config"]["search"]["rotation_step_deg"] == 20


def test_plan_nothing_feasible_exit_2_no_output(tmp_path, capsys):
    from tests.conftest import dense_box

    path = tmp_path / "cube.ply"
    write_oriented_points(path, dense_box((0.1, 0.1, 0.1), 50_000, np.random.default_rng(0), centre=(0, 0, 0.05)))
    out = tmp_path / "g.json"
    code, text, err = run(["plan", str(path), "--out", str(out)], capsys)
    assert code == 2 and "no feasible grasp" in err and "wider than the 80 mm opening" in err and err.count("\n") == 1
    assert not out.exists()


def test_plan_with_hand_preset_and_config(tmp_path, box_ply, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[objective]\nw2 = 0.5\n[search]\nrotation_step_deg = 30\n")
    code, text, _ = run(["plan", str(box_ply), "--hand", "katana", "--config", str(cfg), "--json"], capsys)
    data = json.loads(text)
    assert code == 0 and data["config"]["hand"]["max_opening"] == 0.06 and data["config"]["objective"]["w2"] == 0.5
    assert data["candidates"]["rotations_per_voxel"] == 12


def test_experiment_writes_tables(tmp_path, capsys):
    code, text, _ = run(["experiment", "fig5", "--out", str(tmp_path)], capsys)
    assert code == 0 and (tmp_path / "fig5.md").exists() and (tmp_path / "fig5.csv").exists()
    code, _, err = run(["experiment", "fig99", "--out", str(tmp_path)], capsys)
    assert code == 2 and "unknown experiment" in err


def test_console_script_runs_as_a_process(tmp_path):
    # the installed entry point, not just main(): exit code and stderr as a user sees them
    exe = [sys.executable, "-m", "voxgrasp.cli.main"]
    r = subprocess.run(exe + ["voxelize", str(tmp_path / "missing.ply")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().endswith("no such file") and "Traceback" not in r.stderr
