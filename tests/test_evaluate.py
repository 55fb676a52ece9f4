import json

import pytest

from voxgrasp.cli import main
from voxgrasp.evaluate import EvalConfig, evaluate, report_markdown, topdown_baseline
from voxgrasp.ycb import load_ycb

# three small, nearly convex YCB objects: no CoACD run, so the smoke test stays small
SMOKE = ("018_plum", "014_lemon", "058_golf_ball")


@pytest.fixture(scope="module")
def smoke_report():
    objects = [load_ycb(n) for n in SMOKE]
    trivial = lambda cloud: topdown_baseline(cloud, EvalConfig().plan.hand)  # noqa: E731 - an "external" planner
    return evaluate(objects, EvalConfig(top_k=2, noise="paper", seed=0), external={"trivial": trivial})


def test_end_to_end_smoke(smoke_report):
    rows, s = smoke_report["rows"], smoke_report["summary"]
    assert [r["object"] for r in rows] == list(SMOKE)
    for r in rows:
        assert r["feasible"] > 0 and r["voxgrasp"]["trials"] == 2
        assert 0.0 <= r["voxgrasp"]["topk_rate"] <= 1.0
    for m in ("voxgrasp", "random", "topdown", "trivial"):
        assert 0.0 <= s[m]["top1_success"] <= 1.0
    # the adapter judged the same way as the built-in top-down baseline
    assert [r["trivial"]["top1"] for r in rows] == [r["topdown"]["top1"] for r in rows]
    md = report_markdown(smoke_report)
    assert "| voxgrasp |" in md and "014_lemon" in md
    json.dumps(smoke_report)


def test_unknown_object_is_a_clear_error(capsys):
    code = main(["evaluate", "999_teapot"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown object '999_teapot'" in err


def test_bad_noise():
    from voxgrasp.errors import VoxgraspError

    with pytest.raises(VoxgraspError, match="noise"):
        EvalConfig(noise="loud")


def test_report_files_with_success_bars(tmp_path, smoke_report):
    from voxgrasp.evaluate import write_report

    paths = write_report(smoke_report, tmp_path, "evaluate-paper")
    assert [p.name for p in paths] == ["evaluate-paper.json", "evaluate-paper.md", "evaluate-paper.png"]
    assert paths[2].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and paths[2].stat().st_size > 10_000
    assert json.loads(paths[0].read_text())["summary"]["objects"] == 3
