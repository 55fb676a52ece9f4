"""The planner's configuration: :class:`~voxgrasp.core.planner.PlanConfig` from TOML.

A configuration file has one table per part of the pipeline and one per stage; every key is optional and
defaults to the documented value::

    [voxel]
    voxel_size = 0.005         # m
    min_points = 3
    [hand]
    pad_length = 0.060         # m
    max_opening = 0.080
    [search]
    rotation_step_deg = 10.0
    [objective]
    w1 = 1.0
    w2 = 0.1
    [antipodal]                # a stage (voxgrasp.core.stages): off unless top >= 2
    top = 2
    [robot]                    # the robot stage: F3, F4
    name = "katana-mobile"
    [model_trial]              # the model-trial stage
    top = 5

Unknown tables or keys are errors (a typo must not be silently ignored); keys and types are checked by
:func:`voxgrasp.core.settings.build`, ranges by each dataclass.  ``docs/configuration.md`` lists every key.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.planner import PlanConfig
from voxgrasp.core.settings import build, read_toml
from voxgrasp.core.stages import STAGES, ordered, stage_config_class

__all__ = ["Config", "PRESETS", "load_config", "config_from_dict", "config_to_dict"]

#: Named configurations shipped with the package (``src/voxgrasp/data/presets/NAME.toml``): ``default``, what
#: measured best on the tuning set under the strict judge (used when no configuration is given;
#: docs/evaluation/default-choice/); ``paper``, the paper's own method (every key at its documented default);
#: ``balanced``, the options chosen on YCB under the project's judge (docs/method.md).
PRESETS = ("default", "paper", "balanced")

#: The whole configuration: the planner's tables and one per stage.
Config = PlanConfig

_PARTS = tuple(f.name for f in dataclasses.fields(PlanConfig) if f.name != "stages")


def config_from_dict(data: dict[str, Any], base: PlanConfig | None = None) -> PlanConfig:
    """Build a :class:`PlanConfig` from nested dictionaries (as read from TOML).

    Parameters
    ----------
    data : dict
        Tables ``voxel``, ``hand``, ``search``, ``objective`` and one per registered stage.
    base : PlanConfig, optional
        Values not given keep this configuration's (default: the defaults).
    """
    base = PlanConfig() if base is None else base
    unknown = set(data) - set(_PARTS) - set(STAGES)
    if unknown:
        raise VoxgraspError(f"unknown key(s) {', '.join(sorted(unknown))} in [top level]; known: {', '.join(_PARTS + tuple(ordered(STAGES)))}")
    parts = {name: build(type(getattr(base, name)), data[name], name, getattr(base, name)) for name in _PARTS if name in data}
    config = dataclasses.replace(base, **parts)
    stages = [build(stage_config_class(name), data[name], name, config.stage(name)) for name in ordered(STAGES) if name in data]
    return config.with_stage(*stages) if stages else config


def config_to_dict(config: PlanConfig) -> dict[str, Any]:
    """The configuration as plain nested dictionaries, in the TOML layout (for JSON output)."""
    return config.to_dict()


def load_config(path: str | os.PathLike | None) -> PlanConfig:
    """Read a TOML configuration file, or a preset by name (:data:`PRESETS`); ``None`` gives the ``default`` preset.

    A file's keys not given keep their documented defaults, which are the paper's method (the ``paper``
    preset); the ``default`` preset is a file like any other (copy it to change one key of it).

    Raises
    ------
    VoxgraspError
        Missing file, TOML syntax error, unknown tables or keys, wrong types, values out of range.
    """
    if path is None:
        path = "default"
    if str(path) in PRESETS:
        from importlib import resources

        with resources.as_file(resources.files("voxgrasp") / "data" / "presets" / f"{path}.toml") as preset:
            return read_toml(preset, config_from_dict, missing="preset file missing from the installation")
    return read_toml(path, config_from_dict, missing=f"no such configuration file (nor a preset: {', '.join(PRESETS)})")
