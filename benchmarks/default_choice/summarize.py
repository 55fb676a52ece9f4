"""``python -m benchmarks.default_choice.summarize DIR...``: one table of the strict-judge evaluations in DIR.

Every row is read from an ``evaluate-*.json`` file that ``voxgrasp evaluate`` wrote; the table is written to
``DIR/README.md`` below the folder's own notes (``DIR/notes.md``, if any), so every figure quoted from it comes
from a committed file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def _range(q: dict, key: str) -> str:
    lo, hi = q.get(f"{key}_min"), q.get(f"{key}_max")
    return "" if lo is None else f" [{100 * lo:.1f}–{100 * hi:.1f}]"


def _holdable(rep: dict) -> tuple[float | None, list[str]]:
    """voxgrasp's top-1 over the objects a jaw can take and the gripper can hold up, and the objects too heavy
    (``StrictConfig.max_holdable_mass`` of the file's own judge settings; recomputed for files written before
    ``evaluate`` reported it)."""
    s = rep["summary"]
    if s.get("judge") != "strict":
        return None, []
    if "beyond_gripper_force" in s:
        return s["voxgrasp"].get("top1_holdable", s["voxgrasp"].get("top1_takeable", s["voxgrasp"]["top1_success"])), s["beyond_gripper_force"]
    from voxgrasp.eval.evaluate import objects_beyond_force
    from voxgrasp.sim.strict import Gripper, StrictConfig

    sj = s["strict_judge"]
    limit = StrictConfig(frictions=tuple(sj["frictions"]),
                         gripper=Gripper(sj["squeeze_force_n"], sj["close_speed_m_s"], sj["gripper_source"])).max_holdable_mass()
    runs = rep.get("runs", [rep])
    rates, beyond = [], set()
    for run in runs:
        skip = set(run["summary"].get("untakeable", []))
        heavy = set(objects_beyond_force(run["rows"], limit))
        beyond |= heavy
        kept = [r for r in run["rows"] if r["object"] not in skip | heavy]
        rates.append(sum(r["voxgrasp"]["top1"] for r in kept) / max(1, len(kept)))
    return sum(rates) / len(rates), sorted(beyond)


def row(path: Path) -> list[str]:
    rep = json.loads(path.read_text(encoding="utf-8"))
    s = rep["summary"]
    holdable, beyond = _holdable(rep)
    v, r, t = s["voxgrasp"], s["random"], s["topdown"]
    seeds = s.get("seeds", [s.get("seed", 0)])
    g = s.get("planned_gaps") or {}
    gaps = "–" if not g else f"{g['closer_to_desk']} / {'–' if g['closer_to_model'] is None else g['closer_to_model']} of {g['grasps']}"
    per_seed = s.get("untakeable_per_seed")
    untake = (f"{sum(map(len, per_seed))} over {len(per_seed)} seeds" if per_seed else str(len(s.get("untakeable", []))))
    return [path.stem, str(s["objects"]), s["noise"], ", ".join(map(str, seeds)), ", ".join(s.get("resting_pose", [])), s["judge"],
            _pct(v["top1_success"]) + _range(v, "top1"), _pct(v["topk_mean"]) + _range(v, "topk"),
            _pct(v.get("top1_takeable")), _pct(v.get("topk_takeable")), _pct(holdable),
            _pct(r["top1_success"]), _pct(t["top1_success"]), untake, ", ".join(beyond) or "–", gaps]


HEADER = ["file", "objects", "noise", "seeds", "poses", "judge", "voxgrasp top-1", "voxgrasp top-5 mean", "top-1 (takeable)",
          "top-5 (takeable)", "top-1 (takeable, holdable)", "random top-1", "top-down top-1", "untakeable poses",
          "too heavy for the gripper", "planned poses under desk / surface clearance"]


def table(folder: Path) -> str:
    rows = [row(p) for p in sorted(folder.glob("evaluate-*.json"))]
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.default_choice.summarize")
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--check", action="store_true", help="exit 1 when a folder's README.md is not current")
    args = ap.parse_args(argv)
    stale = []
    for folder in args.folders:
        notes = folder / "notes.md"
        head = notes.read_text(encoding="utf-8").rstrip() + "\n\n" if notes.exists() else ""
        text = (head + "## Results (generated from the JSON files here)\n\n" + table(folder)
                + "\nRegenerate: `python -m benchmarks.default_choice.summarize " + folder.as_posix() + "`\n")
        if args.check:
            page = folder / "README.md"
            if not page.exists() or page.read_text(encoding="utf-8") != text:
                stale.append(str(page))
            continue
        (folder / "README.md").write_text(text, encoding="utf-8")
        print(f"wrote {folder / 'README.md'}")
    if stale:
        print("not current: " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
