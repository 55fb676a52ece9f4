"""``python -m benchmarks.config_doc``: ``docs/configuration.md`` from the configuration dataclasses themselves.

Every TOML table of a configuration file is a frozen dataclass reached from :class:`voxgrasp.core.planner.PlanConfig`
(a field whose default is a dataclass is a nested table: ``[robot.ik]``).  For every key the page gives the type
and the default (read from the dataclass), the unit and the meaning (read from the class's numpydoc
``Attributes`` section) and the range: the values the dataclass's own validation accepts, found by trying
values against it (bisection on each side for numbers; the choices a string field's error message names).
So the page says what the code does, and ``--check`` tells a test when it no longer does.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import typing
from pathlib import Path

from voxgrasp.core.errors import VoxgraspError

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "configuration.md"

#: Keys whose accepted values are not an interval or a set of strings (the probe cannot summarise them).
RANGE_NOTES = {
    ("search", "rotation_step_deg"): "> 0, dividing 360",
    ("search", "pad_shifts"): "non-negative, the first 0",
    ("voxel", "close_gaps"): '"auto" or an integer ≥ 0',
    ("robot", "mount_xyz"): "[] or 3 numbers",
    ("robot", "object_pose"): "4 finite numbers",
    ("robot", "start"): "3 finite numbers",
    ("robot.base", "radii"): "positive, at least one",
    ("search", "support_z"): "any (omit it for the lowest surface voxel)",
}


def attribute_docs(cls: type) -> dict[str, tuple[str, str | None]]:
    """Field name → its description, from the class docstring's numpydoc ``Attributes`` section.

    A line ``a, b : type`` documents several fields at once; the description is the indented lines under it,
    joined into one.
    """
    doc = cls.__doc__ or ""
    m = re.search(r"\n\s*Attributes\n\s*-+\n(.*?)(?:\n\s*\n\s*[A-Z][a-z]+\n\s*-+\n|\Z)", doc, re.S)
    if not m:
        return {}
    lines = m.group(1).split("\n")
    indent = min((len(l) - len(l.lstrip()) for l in lines if l.strip()), default=0)
    out: dict[str, tuple[str, str | None]] = {}
    current: list[str] = []
    text: list[str] = []

    def flush():
        desc = " ".join(text).strip()
        units = re.search(r"\(([^()]*)\)", desc)
        parts = [u.strip() for u in units.group(1).split(",")] if units else []
        own = len(current) > 1 and len(parts) == len(current) and all(re.fullmatch(r"m|rad|s|kg|N|m/s|Hz", u) for u in parts)
        for i, name in enumerate(current):
            out[name] = (desc, parts[i] if own else None)

    for line in lines:
        if line.strip() and len(line) - len(line.lstrip()) == indent:
            flush()
            head = line.strip().split(" : ")[0]
            current = [n.strip() for n in head.split(",")]
            kind = line.strip().split(" : ", 1)[1] if " : " in line else ""
            text = [f"({kind})"] if kind and not re.fullmatch(r"[\w\s,|.\[\]{}\"'()-]*", kind) else []
        elif line.strip():
            text.append(line.strip())
    flush()
    return out


#: Units the first-unit rule below would get wrong (a ratio of units, or several).
UNIT_NOTES = {
    ("robot", "object_pose"): "m, rad",
    ("robot", "start"): "m, rad",
    ("robot.base", "yaw_weight"): "m per rad",
    ("robot.ik", "orientation_weight"): "m per rad",
    ("robot.ik", "step_limit"): "rad or m",
}

_UNITS = ((r"(?<![\w/])m²", "m²"), (r"voxel edges", "voxel edges"), (r"\bdegrees\b", "°"), (r"\bkg\b", "kg"),
          (r"(?<![\w/])m/s(?!²)", "m/s"), (r"\bHz\b", "Hz"), (r"(?<=, )N\b", "N"), (r"\brad\b", "rad"),
          (r"(?:(?<=, )|^)s\b(?!')", "s"), (r"\bmetres\b", "m"), (r"(?:(?<=, )|(?<=\()|^)m\b(?![/²'])", "m"))


def _unit(name: str, desc: str, given: str | None = None) -> str:
    """The field's unit: ``given`` (from a grouped line's "(m, rad)"), a ``_deg`` name, else the first unit the
    description names."""
    if given:
        return given
    if name.endswith("_deg"):
        return "°"
    hits = [(m.start(), unit) for pattern, unit in _UNITS for m in [re.search(pattern, desc)] if m]
    return min(hits)[1] if hits else "–"


def _type(cls: type, f: dataclasses.Field, default) -> str:
    hint = typing.get_type_hints(cls).get(f.name, type(default))
    args = set(typing.get_args(hint))
    if args and type(None) in args:
        return "number (or omitted)"
    if args == {int, str}:
        return "integer or string"
    if isinstance(default, bool):
        return "true / false"
    if isinstance(default, int):
        return "integer"
    if isinstance(default, float):
        return "number"
    if isinstance(default, str):
        return "string"
    if isinstance(default, tuple):
        return "array of numbers"
    return type(default).__name__


def _accepts(cls: type, name: str, value) -> bool:
    from voxgrasp.core.settings import check

    try:
        check(cls(**{name: value}))  # the dataclass's own checks, then the ranges of core.settings.RANGES
    except (VoxgraspError, TypeError, ValueError):
        return False
    return True


def _nice(x: float) -> str:
    if abs(x) < 1e-9:
        return "0"
    for digits in range(0, 12):
        r = round(x, digits)
        if abs(r - x) <= 1e-9 * max(1.0, abs(x)):
            return f"{r:g}"
    return f"{x:g}"


def _edge(cls, name, inside: float, outside: float, integer: bool) -> tuple[float, bool]:
    """The boundary between an accepted value ``inside`` and a refused ``outside``: (value, value accepted)."""
    a, b = inside, outside
    for _ in range(200):
        if integer and abs(b - a) <= 1:
            break
        if not integer and abs(b - a) <= 1e-9 * max(1.0, abs(a)):
            break
        mid = (a + b) // 2 if integer else (a + b) / 2
        if _accepts(cls, name, int(mid) if integer else mid):
            a = mid
        else:
            b = mid
    if integer:
        return float(a), True
    # a boundary at a round number: is the round number itself accepted?
    edge = float(_nice(b)) if abs(float(_nice(b)) - b) < 1e-6 * max(1.0, abs(b)) else b
    return edge, _accepts(cls, name, edge)


def numeric_range(cls: type, name: str, default, integer: bool) -> str:
    """The interval of values the dataclass accepts for ``name`` (found by trying; '' when any is accepted)."""
    big = 10**9 if integer else 1e9
    lo_txt = hi_txt = ""
    if not _accepts(cls, name, -big):
        edge, ok = _edge(cls, name, default, -big, integer)
        lo_txt = f"≥ {_nice(edge)}" if ok else f"> {_nice(edge)}"
    if not _accepts(cls, name, big):
        edge, ok = _edge(cls, name, default, big, integer)
        hi_txt = f"≤ {_nice(edge)}" if ok else f"< {_nice(edge)}"
    if lo_txt and hi_txt:
        lo_v, hi_v = lo_txt.split(" ", 1)[1], hi_txt.split(" ", 1)[1]
        return f"{'[' if lo_txt[0] == '≥' else '('}{lo_v}, {hi_v}{']' if hi_txt[0] == '≤' else ')'}"
    return lo_txt or hi_txt or "any"


def string_range(cls: type, name: str) -> str:
    """The choices a string field accepts, from the message the dataclass gives for a value it refuses."""
    try:
        cls(**{name: "\u00bfnot-a-choice?"})
    except VoxgraspError as exc:
        reason = str(exc.reason)
        choices = [c for c in re.findall(r"'([\w-]+)'", reason)]
        listed = re.search(r"one of (.*?), got", reason)
        if listed:
            choices += [c.strip() for c in listed.group(1).split(",")]
        return " \\| ".join(f'"{c}"' for c in dict.fromkeys(choices)) or "checked"
    except (TypeError, ValueError):
        return "checked"
    return "any"


def tables(root_cls: type, prefix: str = "") -> list[tuple[str, type]]:
    """(table name, dataclass) of every table under ``root_cls``, in field order, nested tables after theirs."""
    out = []
    inst = root_cls()
    for f in dataclasses.fields(root_cls):
        value = getattr(inst, f.name)
        if dataclasses.is_dataclass(value):
            name = f"{prefix}{f.name}"
            out.append((name, type(value)))
            out += tables(type(value), name + ".")
    return out


def all_tables() -> list[tuple[str, type]]:
    """The tables of a configuration file: those of PlanConfig, then one per registered stage, in running order."""
    import voxgrasp  # noqa: F401  (registers the stages outside the core)
    from voxgrasp.core.planner import PlanConfig
    from voxgrasp.core.stages import STAGES, ordered, stage_config_class

    found = tables(PlanConfig)
    for name in ordered(STAGES):
        cls = stage_config_class(name)
        found += [(name, cls)] + tables(cls, name + ".")
    return found


def render() -> str:
    out = ["# Configuration", "",
           "Generated by `python -m benchmarks.config_doc` from the configuration dataclasses (do not edit by hand;",
           "`--check` tells whether this page is current). A configuration file (`--config FILE.toml`,",
           "`voxgrasp.load_config`) has one table per part; every key is optional and keeps its default when left",
           "out (the defaults below are the paper's method, the preset `paper`; with no `--config` the commands use the",
           "preset `default`, `src/voxgrasp/data/presets/default.toml`, what measured best: docs/evaluation/default-choice/);",
           "unknown tables or keys, values of the wrong type and values out of range are errors (one line, exit",
           "code 2). **Range** is what the validation accepts (the dataclass's own checks and `voxgrasp.core.settings.RANGES`), found by trying values",
           "(\"any\": it checks nothing more than the type). `examples/balanced.toml` is a worked example.", ""]
    for name, cls in all_tables():
        docs = attribute_docs(cls)
        first = (cls.__doc__ or "").strip().split("\n")[0]
        out.append(f"## `[{name}]`")
        out.append("")
        out.append(f"`{cls.__module__}.{cls.__name__}`: {first}")
        out.append("")
        out.append("| key | type | unit | default | range | meaning |")
        out.append("|---|---|---|---|---|---|")
        inst = cls()
        for f in dataclasses.fields(cls):
            default = getattr(inst, f.name)
            if dataclasses.is_dataclass(default):
                continue
            desc, given = docs.get(f.name, ("", None))
            kind = _type(cls, f, default)
            if (name, f.name) in RANGE_NOTES:
                rng = RANGE_NOTES[(name, f.name)]
            elif isinstance(default, bool):
                rng = "true, false"
            elif isinstance(default, str):
                rng = string_range(cls, f.name)
            elif isinstance(default, (int, float)) and default is not None:
                rng = numeric_range(cls, f.name, default, isinstance(default, int))
            else:
                rng = "–"
            if isinstance(default, str):
                shown = f'"{default}"'
            elif isinstance(default, tuple):
                shown = "[" + ", ".join(f"{x:g}" for x in default) + "]"
            elif default is None:
                shown = "(none)"
            elif isinstance(default, bool):
                shown = str(default).lower()
            elif isinstance(default, float):
                shown = _nice(default)
            else:
                shown = str(default)
            meaning = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", desc).replace("``", "`").replace("|", "\\|") or "(not documented)"
            out.append(f"| `{f.name}` | {kind} | {UNIT_NOTES.get((name, f.name)) or _unit(f.name, desc, given)} | `{shown}` | {rng} | {meaning} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.config_doc", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(OUT), help="markdown file to write (default docs/configuration.md)")
    ap.add_argument("--check", action="store_true", help="only compare with the file; exit 1 when it is not current")
    args = ap.parse_args(argv)
    text = render()
    out = Path(args.out)
    if args.check:
        if not out.exists() or out.read_text() != text:
            print(f"{out} is not current: run python -m benchmarks.config_doc", file=sys.stderr)
            return 1
        print(f"{out} is current")
        return 0
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
