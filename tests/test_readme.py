"""The README's examples run as written, and its figures come from the committed result files.

Every ```python block is executed in a fresh temporary directory; every line of a ```console or ```bash block
that starts with ``voxgrasp `` is run in-process through :func:`voxgrasp.cli.main.main` and must exit 0.  A
block preceded by ``<!-- readme-test: skip: REASON -->`` is skipped, and the reason must be given.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
SKIP = re.compile(r"<!--\s*readme-test:\s*skip:\s*(.*?)\s*-->\s*$")


def _blocks(text: str) -> list[tuple[str, str, str | None, int]]:
    """(language, code, skip reason or None, line number) of every fenced block."""
    out = []
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        lang, start = m.group(1), i
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        prev = next((lines[k] for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        skip = SKIP.search(prev)
        out.append((lang, "\n".join(lines[start + 1:j]), skip.group(1) if skip else None, start + 1))
        i = j + 1
    return out


BLOCKS = _blocks(README.read_text(encoding="utf-8"))
PYTHON = [b for b in BLOCKS if b[0] == "python"]
SHELL = [b for b in BLOCKS if b[0] in ("console", "bash") and b[1].lstrip().startswith("voxgrasp ")]


def test_readme_is_a_short_guide():
    text = README.read_text(encoding="utf-8")
    assert len(text.encode("utf-8")) <= 15_000
    assert not re.search(r"\bsession", text, re.I), "the README names no sessions: history goes to docs/evaluation/history.md"
    assert PYTHON and SHELL


def test_the_first_python_example_is_the_plan_call():
    assert PYTHON[0][1].splitlines()[0:3] == [
        "import voxgrasp as vg",
        'cloud = vg.make_object("box", seed=0, shape_error=vg.PAPER_SHAPE_ERROR)',
        'result = vg.plan(cloud, vg.load_config("default"), top=5)',  # what `voxgrasp plan` uses
    ]


@pytest.mark.parametrize("block", PYTHON, ids=[f"line{b[3]}" for b in PYTHON])
def test_python_block_runs(block, tmp_path, monkeypatch, capsys):
    lang, code, skip, line = block
    if skip is not None:
        assert skip, f"README line {line}: a skipped block must say why"
        pytest.skip(skip)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "__readme__"})
    assert capsys.readouterr().out.strip(), "every example prints something to look at"


@pytest.mark.parametrize("block", SHELL, ids=[f"line{b[3]}" for b in SHELL])
def test_shell_block_runs(block, tmp_path, monkeypatch):
    from voxgrasp.cli.main import main

    lang, code, skip, line = block
    if skip is not None:
        assert skip, f"README line {line}: a skipped block must say why"
        pytest.skip(skip)
    monkeypatch.chdir(tmp_path)
    for cmd in code.splitlines():
        cmd = cmd.split("  #")[0].strip()
        if not cmd.startswith("voxgrasp "):
            continue
        assert main(shlex.split(cmd)[1:]) == 0, cmd


def test_box_sides_in_the_same_order_as_voxgrasp_objects(capsys):
    """`voxgrasp objects` and the README give the box as 30 x 120 x 60 mm (along x, y, z)."""
    from voxgrasp.cli.main import main
    from voxgrasp.perception.objects import OBJECTS, make_object

    assert main(["objects"]) == 0
    listed = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("box "))
    sides = re.search(r"(\d+) x (\d+) x (\d+) mm", listed).groups()
    row = next(line for line in README.read_text(encoding="utf-8").splitlines() if line.startswith("| `box` |"))
    assert " x ".join(sides) + " mm" in row
    points = make_object("box", seed=0).points
    extent = points.max(axis=0) - points.min(axis=0)
    assert [round(1000 * e) for e in extent] == [int(s) for s in sides]  # the listed order is x, y, z
    assert "box" in OBJECTS


def _results_section() -> str:
    text = README.read_text(encoding="utf-8")
    return text.split("\n## Results\n", 1)[1].split("\n## ", 1)[0]


def test_results_figures_come_from_the_committed_files():
    """Every percentage of the README's results table is in a generated results page (docs/evaluation/results.md,
    docs/evaluation/strict/README.md, docs/evaluation/default-choice/README.md); every speed figure (ms, trials
    per second) is in docs/bench.md."""
    section = _results_section()
    results = "\n".join((ROOT / "docs" / "evaluation" / page).read_text(encoding="utf-8")
                        for page in ("results.md", "strict/README.md", "default-choice/README.md"))
    bench = (ROOT / "docs" / "bench.md").read_text(encoding="utf-8")
    table = [line for line in section.splitlines() if line.startswith("| ") and "%" in line]
    assert table
    for line in table:
        for x in re.findall(r"(?<![\d.])\d{1,3}\.\d(?=\s*(?:%|/|–))", line):
            assert f"{x} %" in results or f"{x}–" in results or f"–{x}]" in results, f"{x} % is not in results.md: {line}"
        for held, total in re.findall(r"\((\d+) / (\d+)\)", line):
            assert f"({held} / {total})" in results
    speed = section.split("Speed", 1)[1]
    figures = re.findall(r"(?<![\d.])\d+\.\d+", speed)
    assert len(figures) >= 5
    for x in figures:
        assert re.search(rf"(?<![\d.]){re.escape(x)}(?![\d])", bench), f"{x} is not in docs/bench.md"
