"""Ranking stages: what happens to the ranked grasps after F, each configured by a table of its own.

``plan`` ranks the feasible candidates by F, keeps the distinct ones, and hands them through the stages the
configuration turns on, in the registry's order: the antipodal re-ranking (:mod:`voxgrasp.core.ranking`), the
robot search (F3, F4: :mod:`voxgrasp.robot.search`), the model trial (:mod:`voxgrasp.sim.model_trial`).  A stage
is registered by name with the import paths of its configuration class and its function, so the core imports no
stage's code until a configuration uses it (the robot's and the simulator's stages live outside the core).

A stage's configuration is a frozen dataclass with two methods:

* ``active() -> bool``: whether the stage runs;
* ``wants(n: int) -> int``: how many ranked distinct grasps it needs to hand ``n`` on (at least ``n``).

Its function is ``run(grasps: list[Grasp], context: StageContext, config) -> StageOutcome``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Callable

from voxgrasp.core.errors import VoxgraspError

__all__ = ["Stage", "StageContext", "StageOutcome", "STAGES", "register_stage", "stage_config_class", "resolve"]


@dataclass(frozen=True, eq=False)
class StageContext:
    """What a stage may read besides the grasps.

    Attributes
    ----------
    model : VoxelModel
    candidates : Candidates
    config : PlanConfig
    want : int
        How many grasps the stage must hand on, at least (when it can).
    """

    model: Any
    candidates: Any
    config: Any
    want: int


@dataclass(frozen=True, eq=False)
class StageOutcome:
    """What a stage returns.

    Attributes
    ----------
    grasps : list of Grasp
        Best first.
    stats : dict or None
        Counts and timings to report under the stage's name in the plan's JSON.
    why_none : str
        When ``grasps`` is empty: one line saying why.
    """

    grasps: list
    stats: dict | None = None
    why_none: str = ""


@dataclass(frozen=True)
class Stage:
    """A registered stage.

    Attributes
    ----------
    name : str
        Its configuration table (``[robot]``, ``[model_trial]``, ``[antipodal]``).
    order : int
        Stages run in increasing order.
    config : str or type
        Its configuration class, or ``"module:Class"`` imported on first use.  A stage registered by import
        path must be off by its defaults: a plan whose configuration does not name it skips it unread
        (so that a plan without a robot loads no robot code).
    run : str or callable
        Its function, or ``"module:function"`` imported on first use.
    """

    name: str
    order: int
    config: str | type
    run: str | Callable = field(compare=False)


#: The registered stages by name.
STAGES: dict[str, Stage] = {}


def resolve(ref):
    """The object named by ``"module:attribute"`` (imported now), or ``ref`` itself."""
    if not isinstance(ref, str):
        return ref
    module, _, attr = ref.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except ImportError as exc:
        raise VoxgraspError(f"this stage needs {exc.name}, which is not installed (pip install 'voxgrasp[all]')") from None


def register_stage(stage: Stage, *, replace: bool = False) -> Stage:
    """Add ``stage`` to :data:`STAGES` (a name registered twice is an error unless ``replace``)."""
    if stage.name in STAGES and not replace:
        raise VoxgraspError(f"a stage named {stage.name!r} is registered already")
    STAGES[stage.name] = stage
    return stage


def stage_config_class(name: str) -> type:
    """The configuration class of the stage ``name``."""
    try:
        return resolve(STAGES[name].config)
    except KeyError:
        raise VoxgraspError(f"no stage named {name!r}; known: {', '.join(STAGES)}") from None


def ordered(names) -> list[str]:
    """``names`` in the stages' running order."""
    return sorted(names, key=lambda n: (STAGES[n].order, n))


register_stage(Stage("antipodal", 10, "voxgrasp.core.ranking:AntipodalConfig", "voxgrasp.core.ranking:antipodal_stage"))
# the robot search and the model trial are registered by the package (voxgrasp/__init__.py): the core names no code outside it
