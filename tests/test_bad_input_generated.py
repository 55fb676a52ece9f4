"""A generated bad-input suite: over a thousand cases per run across the command line's entry points.

Hypothesis strategies (settings, options, output paths, argument lists) and file mutators (truncated,
garbled, re-numbered PLY / PCD / NPZ / NPY / XYZ / CSV / STL / OBJ / TOML / YAML / PGM / camera JSON), all
run in-process through :func:`voxgrasp.cli.main.main`.  Every case must end in exit 2 with exactly one line
on stderr and no traceback, leave no output file behind, and write no NaN into any JSON; exit 0 is allowed
only where the input is valid (checked against :data:`voxgrasp.core.settings.RANGES`, or a file the readers
may legitimately accept).  Small inputs (3,000 points, 10 mm voxels, ``--step 30``) keep it fast.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from voxgrasp.cli.main import main

FAST = ["--voxel", "0.01", "--step", "30"]
CASES: dict[str, int] = {}
SETTINGS = settings(deadline=None, derandomize=False, suppress_health_check=list(HealthCheck), database=None)


# ----------------------------------------------------------------------------- fixtures (module-wide, built once)
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from PIL import Image

    from voxgrasp.core.oriented_points import OrientedPoints
    from voxgrasp.perception.formats import write_oriented_points
    from voxgrasp.perception.objects import make_object

    d = tmp_path_factory.mktemp("valid")
    cloud = make_object("box", seed=0)
    keep = np.random.default_rng(0).choice(len(cloud), 3000, replace=False)
    small = OrientedPoints(cloud.points[keep], cloud.normals[keep])
    out = {}
    for ext in (".ply", ".pcd", ".xyz", ".csv", ".npy", ".npz"):
        write_oriented_points(d / f"box{ext}", small)
        out[ext] = d / f"box{ext}"
    write_oriented_points(d / "ascii.ply", small, binary=False)
    write_oriented_points(d / "ascii.pcd", small, binary=False)
    out["ascii.ply"], out["ascii.pcd"] = d / "ascii.ply", d / "ascii.pcd"
    import trimesh

    mesh = trimesh.creation.box((0.06, 0.04, 0.05))
    mesh.export(d / "cube.stl")
    mesh.export(d / "cube.obj")
    out[".stl"], out[".obj"] = d / "cube.stl", d / "cube.obj"
    img = np.full((60, 60), 254, np.uint8)
    img[20:25, 10:50] = 0
    Image.fromarray(img).save(d / "room.pgm")
    (d / "room.yaml").write_text("image: room.pgm\nresolution: 0.05\norigin: [-1.5, -1.5, 0.0]\nnegate: 0\n"
                                 "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    out["map"], out["pgm"] = d / "room.yaml", d / "room.pgm"
    depth = np.full((48, 64), 600, np.uint16)
    depth[18:30, 24:40] = 550
    Image.fromarray(depth).save(d / "depth.png")
    (d / "cam.json").write_text(json.dumps({"fx": 60.0, "fy": 60.0, "cx": 32.0, "cy": 24.0, "width": 64, "height": 48}))
    out["depth"], out["camera"] = d / "depth.png", d / "cam.json"
    (d / "afile").write_text("x")
    out["afile"] = d / "afile"
    return out


@contextlib.contextmanager
def workdir():
    d = Path(tempfile.mkdtemp(prefix="vg-bad-"))
    try:
        yield d
    finally:
        shutil.rmtree(d, ignore_errors=True)


def _no_constant(name):
    raise AssertionError(f"bare {name} in JSON")


def run_case(kind: str, argv: list[str], work: Path, *, may_succeed: bool = False, inputs: tuple = ()) -> tuple[int, str]:
    """Run one case in ``work`` and check the contract; returns (exit code, stderr)."""
    before = {p.name for p in work.iterdir()}
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    CASES[kind] = CASES.get(kind, 0) + 1
    text = err.getvalue()
    assert "Traceback" not in text, (argv, text)
    if code == 0:
        assert may_succeed, ("exit 0 on bad input", argv, out.getvalue()[-500:])
        for p in work.rglob("*.json"):
            json.loads(p.read_text(), parse_constant=_no_constant)
        if "--json" in argv:
            json.loads(out.getvalue(), parse_constant=_no_constant)
        return code, text
    lines = text.splitlines()
    assert code == 2, (argv, code, text)
    assert len(lines) == 1 and lines[0].startswith("voxgrasp"), (argv, text)
    after = {p.name for p in work.iterdir()}
    assert after == before, ("partial output", argv, sorted(after - before))
    if "--json" in argv and out.getvalue().strip():
        json.loads(out.getvalue(), parse_constant=_no_constant)
    return code, lines[0]


def _within_ranges(cls_name: str, key: str, value) -> bool:
    from voxgrasp.core.settings import RANGES

    rng = RANGES.get(f"{cls_name}.{key}")
    vals = value if isinstance(value, list) else [value]
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            return False
        if rng is not None and not rng.contains(float(v)):
            return False
    return True


# ----------------------------------------------------------------------------- settings files
BAD_VALUES = st.one_of(
    st.sampled_from([float("nan"), float("inf"), float("-inf"), 1e9, -1e9, 1e308, -1.0, 0.0, 10.0, 2**63, -(2**40)]),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(min_value=-(2**62), max_value=2**62),
    st.text(max_size=6), st.booleans(), st.lists(st.sampled_from([1, "a", 0.5, float("nan")]), max_size=3),
    st.just({"x": 1}),
)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if np.isnan(v) else ("inf" if v == np.inf else "-inf" if v == -np.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ x = 1 }"


def _plan_fields():
    import dataclasses

    from voxgrasp.core.planner import PlanConfig

    cfg = PlanConfig()
    out = []
    for table in ("voxel", "hand", "search", "objective"):
        sub = getattr(cfg, table)
        out += [(table, type(sub).__name__, f.name, getattr(sub, f.name)) for f in dataclasses.fields(sub)]
    return out


PLAN_FIELDS = _plan_fields()


def _is_valid(cls_name: str, key: str, default, value) -> bool | None:
    """True where a value is surely valid, False where surely not, None when a dataclass's own rule decides."""
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, str) or isinstance(value, (str, dict)) or isinstance(default, tuple) and not isinstance(value, list):
        return None if isinstance(value, str) else False
    if isinstance(default, int) and not isinstance(value, int):
        return False
    if not _within_ranges(cls_name, key, value):
        return False
    return None


@settings(SETTINGS, max_examples=200)
@given(field=st.sampled_from(PLAN_FIELDS), value=BAD_VALUES, hand_file=st.booleans())
def test_generated_settings_files(files, field, value, hand_file):
    table, cls_name, key, default = field
    with workdir() as w:
        cfg = w / "c.toml"
        if hand_file and table == "hand":
            cfg.write_text(f"{key} = {_toml_value(value)}\n")
            argv = ["plan", str(files[".npz"]), "--hand", str(cfg), "--out", str(files["afile"] / "g.json")] + FAST
        else:
            cfg.write_text(f"[{table}]\n{key} = {_toml_value(value)}\n")
            argv = ["plan", str(files[".npz"]), "--config", str(cfg), "--out", str(files["afile"] / "g.json")] + FAST
        valid = _is_valid(cls_name, key, default, value)
        code, line = run_case("settings", argv, w)
        if valid is False:
            assert "is a file, not a folder" not in line, ("accepted", table, key, value)


# ----------------------------------------------------------------------------- options
OPTIONS = {
    "--voxel": ("VoxelConfig", "voxel_size"), "--min-points": ("VoxelConfig", "min_points"),
    "--close-gaps": ("VoxelConfig", "close_gaps"), "--mesh-points": (None, None), "--step": ("SearchConfig", "rotation_step_deg"),
    "--top": (None, None), "--seed": (None, None), "--pad-shifts": ("SearchConfig", "pad_shifts"),
}
OPTION_TEXT = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "-0", "1e308", "-1e308", "1e-300", "abc", "", " ", "1,2", "0x10",
                     "3.5", "100000000", "-2,0,0", "0,-1", "0,nan", "0,0.6", "7", "360", "0.0004"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**12), max_value=10**12).map(str),
)


@settings(SETTINGS, max_examples=200)
@given(option=st.sampled_from(sorted(OPTIONS)), text=OPTION_TEXT)
def test_generated_options(files, option, text):
    with workdir() as w:
        # a valid value gets as far as the output check (a path under a regular file): exit 2 there, no planning
        argv = ["plan", str(files[".npz"]), option, text, "--out", str(files["afile"] / "g.json")]
        if option not in ("--voxel", "--step"):
            argv += FAST
        run_case("options", argv, w)


ROBOT_TEXT = st.one_of(st.sampled_from(["-2,0,0", "nan,0,0", "1e308,0,0", "0,0", "0,0,0,0", "a,b,c", "", "-1e3,-1e3,-720",
                                        "inf,0,0", "0.2,0,0,0", "0.2,0,nan,0"]),
                       st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=5).map(
                           lambda v: ",".join(repr(x) for x in v)))


@settings(SETTINGS, max_examples=80)
@given(option=st.sampled_from(["--start", "--object-pose"]), text=ROBOT_TEXT, robot=st.sampled_from(["katana-mobile", "katana", ""]))
def test_generated_robot_options(files, option, text, robot):
    with workdir() as w:
        argv = ["plan", str(files[".npz"]), option, text, "--out", str(files["afile"] / "g.json")] + FAST
        if robot:
            argv += ["--robot", robot]
        run_case("robot options", argv, w)


# ----------------------------------------------------------------------------- file mutators
def _mutate(data: bytes, how: str, rng: np.random.Generator) -> bytes:
    n = len(data)
    if how == "truncate":
        return data[: int(rng.integers(0, max(1, n)))]
    if how == "flip":
        b = bytearray(data)
        for i in rng.integers(0, n, size=int(rng.integers(1, 16))):
            b[i] ^= int(rng.integers(1, 256))
        return bytes(b)
    if how == "garbage":
        i = int(rng.integers(0, n))
        return data[:i] + rng.bytes(int(rng.integers(1, 200))) + data[i:]
    if how == "empty":
        return b""
    if how == "head":
        return data[: min(n, 300)]
    if how == "double":
        return data + data
    if how == "zeros":
        return bytes(n)
    if how == "numbers":
        text = data.decode("latin-1")
        tokens = text.split(" ")
        for i in rng.integers(0, len(tokens), size=8):
            tokens[i] = str(rng.choice(["nan", "inf", "-inf", "1e308", "-1e308", "x", "", "1e-320"]))
        return " ".join(tokens).encode("latin-1")
    if how == "count":
        for key in (b"element vertex ", b"POINTS ", b"WIDTH "):
            i = data.find(key)
            if i >= 0:
                j = data.index(b"\n", i)
                new = str(rng.choice(["0", "-1", "1", "99999999999", "abc", "3001", "2999", "1e3"])).encode()
                return data[: i + len(key)] + new + data[j:]
        return data[:-1]
    raise AssertionError(how)


FILE_KINDS = [".ply", "ascii.ply", ".pcd", "ascii.pcd", ".xyz", ".csv", ".npy", ".npz", ".stl", ".obj"]
MUTATIONS = ["truncate", "flip", "garbage", "empty", "head", "double", "zeros", "numbers", "count"]


@settings(SETTINGS, max_examples=230)
@given(kind=st.sampled_from(FILE_KINDS), how=st.sampled_from(MUTATIONS), seed=st.integers(0, 2**32 - 1))
def test_generated_garbled_files(files, kind, how, seed):
    src = files[kind]
    with workdir() as w:
        bad = w / ("in" + src.suffix)
        bad.write_bytes(_mutate(src.read_bytes(), how, np.random.default_rng(seed)))
        argv = ["voxelize", str(bad), "--voxel", "0.01", "--mesh-points", "2000", "--out", str(w / "m.npz"), "--json"]
        # a garbled file can still be a valid cloud (a flipped byte in a coordinate): exit 0 is then allowed
        run_case("garbled files", argv, w, may_succeed=True)


ARRAYS = {
    "2 columns": lambda r: r.random((3000, 2)), "4 columns": lambda r: r.random((3000, 4)), "1-D": lambda r: r.random(3000),
    "3-D": lambda r: r.random((10, 10, 3)), "empty": lambda r: np.zeros((0, 3)), "nan": lambda r: np.full((3000, 6), np.nan),
    "huge": lambda r: r.random((3000, 6)) * 1e308, "identical": lambda r: np.ones((3000, 6)),
    "zero normals": lambda r: np.column_stack([r.random((3000, 3)) * 0.1, np.zeros((3000, 3))]),
    "strings": lambda r: np.array([["a", "b", "c"]] * 10), "complex": lambda r: r.random((100, 3)) + 1j,
    "ints": lambda r: r.integers(0, 10, (3000, 3)), "bools": lambda r: r.random((3000, 3)) > 0.5,
    "metres as mm": lambda r: r.random((3000, 3)) * 500, "tiny": lambda r: r.random((3000, 3)) * 1e-6,
    "flat": lambda r: np.column_stack([r.random((3000, 2)) * 0.1, np.zeros(3000)]),
    "one point": lambda r: r.random((1, 3)),
}


@settings(SETTINGS, max_examples=100)
@given(name=st.sampled_from(sorted(ARRAYS)), container=st.sampled_from(["npy", "npz", "npz normals", "npz no points"]),
       seed=st.integers(0, 1000))
def test_generated_bad_arrays(files, name, container, seed):
    arr = ARRAYS[name](np.random.default_rng(seed))
    with workdir() as w:
        if container == "npy":
            path = w / "a.npy"
            np.save(path, arr)
        elif container == "npz":
            path = w / "a.npz"
            np.savez(path, points=arr)
        elif container == "npz normals":
            path = w / "a.npz"
            np.savez(path, points=np.random.default_rng(seed).random((3000, 3)) * 0.1, normals=arr)
        else:
            path = w / "a.npz"
            np.savez(path, pts=arr)
        argv = ["voxelize", str(path), "--voxel", "0.01", "--out", str(w / "m.npz")]
        normals_ok = container == "npz normals" and arr.shape == (3000, 3) and np.isfinite(arr).all() and \
            (np.abs(arr).sum(axis=1) > 0).all()
        run_case("bad arrays", argv, w, may_succeed=normals_ok or name in ("ints", "bools") and container != "npz no points")


# ----------------------------------------------------------------------------- maps, cameras, depth images
MAP_YAML = st.fixed_dictionaries({
    "image": st.sampled_from(["room.pgm", "missing.pgm", "", "../afile", "room.yaml"]),
    "resolution": st.sampled_from([0.05, 0.0, -1.0, float("nan"), float("inf"), 1e-9, 1e9, "x", None]),
    "origin": st.sampled_from([[-1.5, -1.5, 0.0], [float("nan"), 0, 0], [0, 0], [0, 0, 1.0], "o", [1e308, 0, 0], None]),
}, optional={"negate": st.sampled_from([0, 1, "x", 2.5]), "free_thresh": st.sampled_from([0.196, float("nan"), "x"])})


@settings(SETTINGS, max_examples=60)
@given(doc=MAP_YAML, garble=st.sampled_from(["none", "yaml", "pgm", "pgm-truncate"]), seed=st.integers(0, 1000))
def test_generated_maps(files, doc, garble, seed):
    import yaml

    with workdir() as w:
        shutil.copy(files["pgm"], w / "room.pgm")
        doc = {k: v for k, v in doc.items() if v is not None}
        text = yaml.safe_dump(doc)
        rng = np.random.default_rng(seed)
        if garble == "yaml":
            text = _mutate(text.encode(), "flip", rng).decode("latin-1")
        elif garble.startswith("pgm"):
            data = (w / "room.pgm").read_bytes()
            (w / "room.pgm").write_bytes(_mutate(data, "truncate" if garble == "pgm-truncate" else "flip", rng))
        (w / "m.yaml").write_text(text, encoding="latin-1")
        argv = ["plan", str(files[".npz"]), "--robot", "katana-mobile", "--map", str(w / "m.yaml"),
                "--out", str(files["afile"] / "g.json")] + FAST
        run_case("maps", argv, w)


CAMERA = st.fixed_dictionaries({
    "fx": st.sampled_from([60.0, 0.0, -1.0, float("nan"), 1e308, "x"]), "fy": st.sampled_from([60.0, float("inf"), 0]),
    "cx": st.sampled_from([32.0, float("nan")]), "cy": st.sampled_from([24.0, -1e9]),
    "width": st.sampled_from([64, 0, -1, 10**9, 3.5, "w"]), "height": st.sampled_from([48, 0, 10**9]),
}, optional={"cam2world": st.sampled_from([[[1, 0, 0, 0]] * 4, "x", [[float("nan")] * 4] * 4]),
             "depth_scale": st.sampled_from([0.001, 0.0, -1.0, float("nan")])})


@settings(SETTINGS, max_examples=60)
@given(cam=CAMERA, depth=st.sampled_from(["valid", "truncate", "flip", "empty", "npy-nan", "npy-3d", "text"]),
       as_yaml=st.booleans(), seed=st.integers(0, 1000))
def test_generated_depth_views(files, cam, depth, as_yaml, seed):
    import yaml

    with workdir() as w:
        cam_path = w / ("cam.yaml" if as_yaml else "cam.json")
        cam_path.write_text(yaml.safe_dump(cam) if as_yaml else json.dumps(cam))
        rng = np.random.default_rng(seed)
        if depth == "valid":
            d = files["depth"]
        elif depth in ("truncate", "flip", "empty"):
            d = w / "d.png"
            d.write_bytes(_mutate(files["depth"].read_bytes(), depth, rng))
        elif depth == "npy-nan":
            d = w / "d.npy"
            np.save(d, np.full((48, 64), np.nan))
        elif depth == "npy-3d":
            d = w / "d.npy"
            np.save(d, rng.random((48, 64, 3)))
        else:
            d = w / "d.png"
            d.write_text("not an image")
        argv = ["segment", "--depth", str(d), "--camera", str(cam_path), "--out", str(w / "obj.ply"), "--plane", str(w / "p.json")]
        run_case("depth views", argv, w, may_succeed=depth == "valid" and cam == json.loads(files["camera"].read_text()))


# ----------------------------------------------------------------------------- output paths
def _out_path(kind: str, files, w: Path, ext: str) -> str:
    return {
        "empty": "", "folder": str(w), "under a file": str(files["afile"] / f"x{ext}"), "no parent": str(w / "nope" / f"x{ext}"),
        "the input": str(files[".npz"]), "wrong ext": str(w / "x.txt"), "dup": str(w / "dup.json"), "valid": str(w / f"x{ext}"),
        "proc": f"/proc/version/x{ext}", "root file": f"/x{ext}/y{ext}",
    }[kind]


OUT_KINDS = ["empty", "folder", "under a file", "no parent", "the input", "wrong ext", "dup", "valid", "proc", "root file"]


@settings(SETTINGS, max_examples=110)
@given(out=st.sampled_from(OUT_KINDS), png=st.sampled_from(OUT_KINDS + ["none"]), html=st.sampled_from(OUT_KINDS + ["none"]))
def test_generated_output_paths(files, out, png, html):
    kinds = [out, png, html]
    if all(k in ("valid", "none") for k in kinds) or kinds.count("dup") == 1 and all(k in ("valid", "none", "dup") for k in kinds):
        return  # every path valid: covered by the plan tests (and slow here)
    with workdir() as w:
        argv = ["plan", str(files[".npz"])] + FAST
        for opt, kind, ext in (("--out", out, ".json"), ("--png", png, ".png"), ("--html", html, ".html")):
            if kind != "none":
                argv += [opt, _out_path(kind, files, w, ext)]
        run_case("output paths", argv, w)


# ----------------------------------------------------------------------------- whole argument lists
COMMANDS = ["plan", "voxelize", "segment", "render-scene", "object", "objects", "evaluate", "batch", "reconstruct", "demo",
            "experiment", "nonsense"]
TOKENS = st.sampled_from(["--out", "--voxel", "nan", "-1", "--seed", "--top", "0", "--views", "--json", "--object", "box",
                          "--depth", "--camera", "--step", "1e308", "--limit", "--seeds", "--workers", "--timeout", "-x", "--",
                          "--thickness", "--n-points", "--engine", "ray", "local", "--address", "::", "--units", "km",
                          "--mesh-points", "--pad-shifts", "-2,0,0", "--f3", "--size", "0,0", "--stride", "--pick", "1",
                          "--config", "default", "paper", "--pose", "settled", "--pose-seed"])


@settings(SETTINGS, max_examples=120)
@given(command=st.sampled_from(COMMANDS), tokens=st.lists(TOKENS, min_size=1, max_size=6))
def test_generated_argument_lists(files, command, tokens):
    with workdir() as w:
        # every output under a regular file, so that no run gets past the output check into real work
        argv = [command] + tokens + ["--out", str(files["afile"] / "x")] if command not in ("objects", "nonsense") else [command] + tokens
        if command == "objects" and set(tokens) <= {"--json"}:
            argv.append("--bogus")
        run_case("argument lists", argv, w)


def test_generated_suite_ran_over_a_thousand_cases():
    expected = {"settings", "options", "robot options", "garbled files", "bad arrays", "maps", "depth views", "output paths",
                "argument lists"}
    if not expected <= set(CASES):
        pytest.skip("only part of the suite ran")
    print(f"generated bad-input cases: {sum(CASES.values())} {CASES}")
    assert sum(CASES.values()) >= 1000, CASES
