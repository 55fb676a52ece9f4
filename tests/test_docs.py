"""The generated pages are current: docs/configuration.md (from the configuration dataclasses) and
docs/evaluation/results.md (from the committed evaluation JSON).

The generators live in ``benchmarks/`` (which no test imports), so they run here as programs with ``--check``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _check(module: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), str(ROOT), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-m", module, "--check"], cwd=ROOT, env=env, capture_output=True, text=True)


def test_configuration_page_is_current():
    r = _check("benchmarks.config_doc")
    assert r.returncode == 0, r.stderr + r.stdout


def test_results_page_is_current():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("the results page names each file's commit: it needs the git history")
    r = _check("benchmarks.evaluation_tables")
    assert r.returncode == 0, r.stderr + r.stdout


def test_the_strict_judge_pages_are_current():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), str(ROOT), env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, "-m", "benchmarks.default_choice.summarize", "--check", "docs/evaluation/strict",
                        "docs/evaluation/default-choice"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr + r.stdout


def test_every_configuration_key_is_on_the_page():
    """Every field of every table reached from the defaults appears as a row, so a new key cannot go
    undocumented (the check above then fails until the page is regenerated)."""
    import dataclasses

    from voxgrasp.core.planner import PlanConfig

    text = (ROOT / "docs" / "configuration.md").read_text(encoding="utf-8")

    from voxgrasp.core.stages import STAGES

    def walk(obj, prefix=""):
        for f in dataclasses.fields(obj):
            if f.name == "stages":  # the stages' tables, each under its name
                for name in STAGES:
                    assert f"## `[{name}]`" in text
                    yield from walk(obj.stage(name), f"{name}.")
                continue
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                assert f"## `[{prefix}{f.name}]`" in text
                yield from walk(value, f"{prefix}{f.name}.")
            else:
                yield prefix, f.name

    keys = list(walk(PlanConfig()))
    assert len(keys) > 40
    for prefix, name in keys:
        assert f"| `{name}` |" in text, f"[{prefix.rstrip('.')}] {name} is not documented"
