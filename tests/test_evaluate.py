import dataclasses
import json

import numpy as np
import pytest
import trimesh

from voxgrasp.cli.main import main
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.eval.evaluate import EvalConfig, evaluate, evaluate_object, report_markdown, topdown_baseline
from voxgrasp.eval.ycb import load_ycb, place_mesh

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
    # every failed top-1 is counted once, under its trial's reason; a held one is "success"
    for r in rows:
        assert (r["voxgrasp"]["top1_reason"] == "success") == r["voxgrasp"]["top1"]
    assert sum(s["voxgrasp_top1_failures"].values()) == sum(not r["voxgrasp"]["top1"] for r in rows)
    md = report_markdown(smoke_report)
    assert "| voxgrasp |" in md and "014_lemon" in md and "top-1 failures" in md
    json.dumps(smoke_report)


def test_unknown_object_is_a_clear_error(capsys):
    code = main(["evaluate", "999_teapot"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown object '999_teapot'" in err


def test_bad_noise():
    with pytest.raises(VoxgraspError, match="noise"):
        EvalConfig(noise="loud")


def test_report_files_with_success_bars(tmp_path, smoke_report):
    from voxgrasp.eval.evaluate import write_report

    paths = write_report(smoke_report, tmp_path, "evaluate-paper")
    assert [p.name for p in paths] == ["evaluate-paper.json", "evaluate-paper.md", "evaluate-paper.png"]
    assert paths[2].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and paths[2].stat().st_size > 10_000
    assert json.loads(paths[0].read_text())["summary"]["objects"] == 3


def _fake_report(seed, held):
    """An evaluation of len(held) objects whose voxgrasp top-1 held as given (top-K = 2)."""
    rows = []
    for i, h in enumerate(held):
        rows.append({"object": f"obj{i}", "noise": "paper", "plan_s": 0.01 * (seed + 1), "feasible": 10,
                     "voxgrasp": {"top1": h, "top1_reason": "success" if h else "not_lifted", "topk_rate": 1.0 if h else 0.5, "trials": 2,
                                  "failures": {} if h else {"not_lifted": 1}},
                     "random": {"top1": True, "topk_rate": 0.5, "trials": 2, "failures": {"dropped": 1}},
                     "topdown": {"top1": False, "topk_rate": 0.0, "trials": 1, "failures": {"not_lifted": 1}}})
    summary = {"objects": len(rows), "noise": "paper", "top_k": 2, "seed": seed, "wall_s": 1.0,
               "voxgrasp_failures": {"not_lifted": sum(not h for h in held)}}
    for m in ("voxgrasp", "random", "topdown"):
        summary[m] = {"top1_success": sum(r[m]["top1"] for r in rows) / len(rows),
                      "topk_mean": sum(r[m]["topk_rate"] for r in rows) / len(rows)}
    return {"rows": rows, "summary": summary}


def test_combine_seeds_means_ranges_and_per_object_shares():
    from voxgrasp.eval.evaluate import combine_seeds

    runs = [_fake_report(0, [True, True, False, True]), _fake_report(1, [True, False, False, True]), _fake_report(2, [True, True, True, True])]
    c = combine_seeds(runs)
    v = c["summary"]["voxgrasp"]
    assert c["summary"]["seeds"] == [0, 1, 2]
    assert v["top1_per_seed"] == [0.75, 0.5, 1.0] and v["top1_min"] == 0.5 and v["top1_max"] == 1.0
    assert v["top1_success"] == pytest.approx(0.75)
    assert v["topk_mean"] == pytest.approx(((3.5 + 3.0 + 4.0) / 4) / 3)
    assert [r["voxgrasp"]["top1"] for r in c["rows"]] == pytest.approx([1.0, 2 / 3, 1 / 3, 1.0])
    assert c["rows"][2]["voxgrasp"]["failures"] == {"not_lifted": 2}
    assert c["summary"]["voxgrasp_failures"] == {"not_lifted": 3}
    assert c["summary"]["voxgrasp_top1_failures"] == {"not_lifted": 3}  # summed over the seeds, from each run's rows
    md = report_markdown(c)
    assert "seeds 0, 1, 2" in md and "75.0 % [50.0–100.0]" in md and "| obj2 | 20 | 1/3 |" in md
    json.dumps(c)
    with pytest.raises(VoxgraspError, match="same objects"):
        combine_seeds([runs[0], _fake_report(1, [True])])
    with pytest.raises(VoxgraspError, match="no evaluations"):
        combine_seeds([])


def test_cli_seeds(tmp_path, capsys):
    assert main(["evaluate", "014_lemon", "--seeds", "0"]) == 2
    assert "--seeds: must be at least 1" in capsys.readouterr().err
    code = main(["-q", "evaluate", "014_lemon", "058_golf_ball", "--top", "1", "--seeds", "2", "--out", str(tmp_path)])
    assert code == 0
    rep = json.loads((tmp_path / "evaluate-paper.json").read_text())
    assert rep["summary"]["seeds"] == [0, 1] and len(rep["runs"]) == 2
    assert [r["summary"]["seed"] for r in rep["runs"]] == [0, 1]
    assert "seeds 0, 1" in (tmp_path / "evaluate-paper.md").read_text()


def test_oracle_is_at_least_the_top1_and_names_the_first_held_rank():
    from voxgrasp.eval.evaluate import evaluate_object

    obj = load_ycb("014_lemon")
    row = evaluate_object(obj, EvalConfig(top_k=1, noise="paper", seed=0, oracle=3))
    o, v = row["oracle"], row["voxgrasp"]
    assert 1 <= o["trials"] <= 3 and v["trials"] == 1
    assert o["top1"] >= v["top1"]
    if v["top1"]:
        assert o["first_held_rank"] == 1
    assert o["top1"] == (o["first_held_rank"] is not None)
    # the oracle's ranked grasps start with voxgrasp's own: same first trial
    assert row["voxgrasp"]["topk_rate"] == (1.0 if o["first_held_rank"] == 1 else 0.0)
    with pytest.raises(Exception, match="oracle"):
        EvalConfig(oracle=-1)
    rep = evaluate([obj], EvalConfig(top_k=1, oracle=2))
    assert "oracle" in rep["summary"] and rep["summary"]["oracle_n"] == 2
    assert "first held rank" in report_markdown(rep)


def test_the_planner_is_told_the_table_unless_asked_to_estimate_its_support_from_the_cloud(smoke_report):
    assert smoke_report["summary"]["support"] == "table"
    assert all(r["support_z_m"] == 0.0 for r in smoke_report["rows"])  # the judge's table top
    assert "support plane: the table (z = 0)" in report_markdown(smoke_report)
    # an 8 mm slab: with the paper's shape error (seed 2) its lowest surface voxel lies 5 mm under the table
    m = trimesh.creation.box([0.07, 0.05, 0.008])
    slab = place_mesh("slab", np.asarray(m.vertices), np.asarray(m.faces))
    cloud_row = evaluate_object(slab, EvalConfig(top_k=1, noise="paper", seed=2, support="cloud"))
    table_row = evaluate_object(slab, EvalConfig(top_k=1, noise="paper", seed=2))
    assert cloud_row["support_z_m"] == pytest.approx(-0.005) and table_row["support_z_m"] == 0.0
    # a configuration that sets its own support plane keeps it
    cfg = EvalConfig(top_k=1)
    own = dataclasses.replace(cfg.plan, search=dataclasses.replace(cfg.plan.search, support_z=0.004))
    assert EvalConfig(plan=own).plan_config().search.support_z == 0.004
    with pytest.raises(VoxgraspError, match="support"):
        EvalConfig(support="floor")


@pytest.mark.parametrize("height", [0.06, 0.014, 0.004])
def test_the_topdown_baseline_keeps_the_hand_out_of_the_table_and_reaches_the_object(height):
    from voxgrasp.core.oriented_points import OrientedPoints
    from voxgrasp.core.hand import hand_lowest_point

    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.05, -0.03, 0.0], [0.05, 0.03, height], size=(500, 3))
    cloud = OrientedPoints(pts, np.tile([0.0, 0.0, 1.0], (500, 1)))
    hand = EvalConfig().plan.hand
    (T, width), = topdown_baseline(cloud, hand)
    tips = T[2, 3] - hand.pad_length / 2
    assert hand_lowest_point(T, hand.max_opening, hand, clearance=0.0) >= tips - 1e-12 and tips > 0  # the pad tips are the lowest, above the table
    assert tips < pts[:, 2].max()  # and the pads reach the object
    assert np.isclose(tips, min(0.005, pts[:, 2].max() / 2)) or T[2, 3] == pytest.approx(pts[:, 2].mean())


def test_the_report_records_the_search_settings_that_change_the_ranking(smoke_report):
    s = smoke_report["summary"]
    assert (s["level_deg"], s["antipodal_top"], s["normal_tolerance_deg"], s["model_trial_top"]) == (0.0, 0, 30.0, 0)
    md = report_markdown(smoke_report)
    assert "contact normals within 30°" in md and "levelled" not in md and "antipodal" not in md and "voxel model" not in md
    levelled = {**smoke_report, "summary": {**s, "level_deg": 15.0, "antipodal_top": 2, "model_trial_top": 5}}
    md = report_markdown(levelled)
    assert "normals within 15° of the horizontal levelled" in md and "the more antipodal of the 2 best first" in md
    assert "of the 5 best those that hold in simulation on the voxel model first" in md


def test_the_report_records_the_package_versions_it_ran_with(smoke_report):
    env = smoke_report["summary"]["environment"]
    assert env["numpy"] == np.__version__ and env["trimesh"] == trimesh.__version__ and env["python"]
    assert f"numpy {np.__version__}" in report_markdown(smoke_report).split("| method |")[0]


def test_planned_gaps_count_the_poses_closer_than_the_clearances():
    from voxgrasp.core.planner import PlanConfig
    from voxgrasp.core.search import SearchConfig
    from voxgrasp.eval.evaluate import planned_gaps

    rows = [{"voxgrasp": {"planned_desk_gap_mm": [2.5, 1.999, None], "planned_surface_gap_mm": [3.0, None, 1.5]}},
            {"voxgrasp": {"planned_desk_gap_mm": [], "planned_surface_gap_mm": []}}]
    cfg = EvalConfig(plan=PlanConfig(search=SearchConfig(desk_clearance=0.002, surface_clearance=0.002)))
    g = planned_gaps(rows, cfg)
    assert (g["grasps"], g["closer_to_desk"], g["closer_to_model"]) == (3, 1, 1)
    assert (g["min_desk_gap_mm"], g["min_surface_gap_mm"]) == (1.999, 1.5)
    off = planned_gaps(rows, EvalConfig(plan=PlanConfig(search=SearchConfig(desk_clearance=0.002))))
    assert off["closer_to_model"] is None and off["surface_clearance_mm"] is None


def test_a_real_evaluation_reports_planned_gaps_at_least_the_clearances():
    from voxgrasp.core.planner import PlanConfig
    from voxgrasp.core.search import SearchConfig

    cfg = EvalConfig(top_k=3, plan=PlanConfig(search=SearchConfig(desk_clearance=0.002, surface_clearance=0.002)))
    rep = evaluate([place_mesh("box", *_box_mesh())], cfg)
    g = rep["summary"]["planned_gaps"]
    assert g["grasps"] >= 1 and g["closer_to_desk"] == 0 and g["closer_to_model"] == 0
    assert g["min_desk_gap_mm"] >= 2.0 - 1e-6 and g["min_surface_gap_mm"] >= 2.0 - 1e-6
    assert "Planned hand poses" in report_markdown(rep)


def _box_mesh():
    m = trimesh.creation.box((0.06, 0.04, 0.05))
    return np.asarray(m.vertices), np.asarray(m.faces)


def test_settled_poses_take_one_pose_seed_per_cloud_seed(tmp_path, monkeypatch):
    import voxgrasp.cli.evaluate as cli_eval

    seen = []
    real = cli_eval._eval_objects

    def recording(spec, limit, progress, pose="lowest", hand=None, pose_seed=0):
        seen.append((pose, pose_seed))
        return real(spec, limit, progress, pose="lowest", hand=hand, pose_seed=pose_seed)  # (the box needs no settling)

    monkeypatch.setattr(cli_eval, "_eval_objects", recording)
    assert main(["evaluate", "box", "--pose", "settled", "--pose-seed", "3", "--seed", "100", "--seeds", "2", "--top", "1",
                 "--out", str(tmp_path)]) == 0
    assert seen == [("settled", 3), ("settled", 4)]
    rep = json.loads((tmp_path / "evaluate-paper.json").read_text())
    assert rep["summary"]["seeds"] == [100, 101] and len(rep["summary"]["untakeable_per_seed"]) == 2
    seen.clear()
    assert main(["evaluate", "box", "--seeds", "2", "--top", "1", "--out", str(tmp_path / "b")]) == 0
    assert seen == [("holdable", 0)]  # other poses do not depend on the seed: placed once
