"""``plan``: oriented points in, ranked jaw-gripper grasps out.

A composition of steps, each a function of its own module:

voxelize (§IV.B, :mod:`voxgrasp.core.voxel_model`) → search every (P1, ξ) candidate (§IV.C,
:mod:`voxgrasp.core.search`) → score the feasible ones with the registered terms (eqs. 2–3 and options,
:mod:`voxgrasp.core.scoring.terms`) into F (eq. 1) → rank by F and keep the distinct grasps
(:mod:`voxgrasp.core.ranking`) → the stages the configuration turns on, in order (:mod:`voxgrasp.core.stages`:
the antipodal re-ranking, the robot search with F3 and F4, the model trial).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from voxgrasp.core.grasp import Grasp, PlanResult
from voxgrasp.core.hand import HandConfig
from voxgrasp.core.oriented_points import OrientedPoints
from voxgrasp.core.ranking import distinct as _distinct_grasps
from voxgrasp.core.scoring.contact_area import contact_normal_deviation
from voxgrasp.core.scoring.objective import ObjectiveConfig, objective
from voxgrasp.core.scoring.terms import TERMS, TermInputs
from voxgrasp.core.search import REASON_KEYS, Candidates, SearchConfig, search_candidates
from voxgrasp.core.search.surface_gap import surface_gaps
from voxgrasp.core.stages import STAGES, StageContext, ordered, resolve, stage_config_class
from voxgrasp.core.voxel_model import VoxelConfig, VoxelModel, build_voxel_model

__all__ = ["Grasp", "PlanResult", "PlanConfig", "plan", "score_candidates"]


@dataclass(frozen=True)
class PlanConfig:
    """Everything ``plan`` needs to know.

    Attributes
    ----------
    voxel : VoxelConfig
    hand : HandConfig
    search : SearchConfig
    objective : ObjectiveConfig
    stages : tuple
        The settings of the stages that differ from their defaults, one configuration dataclass per stage
        (:data:`voxgrasp.core.stages.STAGES`: ``AntipodalConfig``, ``RobotSearchConfig``,
        ``ModelTrialConfig``).  Read one with :meth:`stage` (or as an attribute: ``config.robot``), change one
        with :meth:`with_stage`.
    """

    voxel: VoxelConfig = field(default_factory=VoxelConfig)
    hand: HandConfig = field(default_factory=HandConfig)
    search: SearchConfig = field(default_factory=SearchConfig)
    objective: ObjectiveConfig = field(default_factory=ObjectiveConfig)
    stages: tuple = ()

    def __post_init__(self) -> None:
        names = [_stage_name(s) for s in self.stages]
        if len(set(names)) != len(names):
            raise ValueError(f"PlanConfig.stages names a stage twice: {names}")
        object.__setattr__(self, "stages", tuple(self.stages))

    def stage(self, name: str):
        """The settings of stage ``name``: the configured ones, else the stage's defaults (off)."""
        for s in self.stages:
            if _stage_name(s) == name:
                return s
        return stage_config_class(name)()

    def with_stage(self, *settings) -> "PlanConfig":
        """A copy with these stage settings in place of the same stages' current ones."""
        names = {_stage_name(s) for s in settings}
        return dataclasses.replace(self, stages=tuple(s for s in self.stages if _stage_name(s) not in names) + tuple(settings))

    def __getattr__(self, name: str):
        # config.robot, config.model_trial, config.antipodal: a stage's settings
        if name.startswith("_") or name == "stages" or name not in STAGES:
            raise AttributeError(name)
        return self.stage(name)

    def to_dict(self) -> dict:
        """Plain nested dictionaries, one table per part and per configured stage (the TOML layout; for JSON).

        A stage registered by import path that the configuration does not name is off and has no table.
        """
        out = {f.name: dataclasses.asdict(getattr(self, f.name)) for f in dataclasses.fields(self) if f.name != "stages"}
        for name, settings in _known_stages(self):
            out[name] = dataclasses.asdict(settings)
        return out


def _known_stages(config: PlanConfig) -> list:
    """(name, settings) of every stage in running order, but for stages registered by import path that the
    configuration does not name: those are off by their defaults, and reading them would load their module
    (a plan without a robot loads no robot code)."""
    named = {_stage_name(s): s for s in config.stages}
    return [(name, named[name] if name in named else config.stage(name)) for name in ordered(STAGES)
            if name in named or not isinstance(STAGES[name].config, str)]


def _stage_name(settings) -> str:
    cls = type(settings)
    for name, st in STAGES.items():
        if isinstance(st.config, str):  # compare by import path: naming a stage imports none of the others
            module, _, attr = st.config.partition(":")
            if cls.__module__ == module and cls.__qualname__ == attr:
                return name
        elif cls is st.config:
            return name
    raise ValueError(f"{type(settings).__name__} is not the configuration of a registered stage")


def score_candidates(model: VoxelModel, cand: Candidates, config: PlanConfig) -> tuple[np.ndarray, dict, np.ndarray]:
    """Every registered term that has a function (F1, F2; F5 when its weight is positive) and F, per candidate.

    Returns
    -------
    F : ndarray (M, K)
        inf where infeasible (including a term that marks the candidate infeasible: F2 = inf is reason 8).
    terms : dict of str to ndarray (M, K)
    reason : ndarray (M, K) of int8
        The candidates' reasons, with those of the terms added.
    """
    shape = cand.reason.shape
    idx = np.flatnonzero(cand.reason == 0)  # the feasible candidates, as flat indices (faster than a mask)
    inputs = TermInputs(model, cand, idx, config, cand.s1.ravel()[idx], cand.s2.ravel()[idx],
                        cand.c1.reshape(-1, 3)[idx], cand.c2.reshape(-1, 3)[idx])
    weights = config.objective.weights()
    reason = cand.reason.copy()
    ok = np.ones(len(idx), bool)
    terms, values = {}, {}
    for name, term in TERMS.items():
        if term.compute is None or not (term.always or weights[name] > 0):
            continue
        v = np.asarray(term.compute(inputs), dtype=np.float64)
        full = np.full(shape, np.inf)
        full.ravel()[idx] = v
        terms[name], values[name] = full, v
        if term.infeasible_reason is not None:
            bad = ~np.isfinite(v)
            reason.ravel()[idx[bad & ok]] = term.infeasible_reason
            ok &= ~bad
    f = objective(values, config.objective)
    F = np.full(shape, np.inf)
    F.ravel()[idx] = np.where(ok, f, np.inf)
    return F, terms, reason


def _grasps(model: VoxelModel, cand: Candidates, F: np.ndarray, terms: dict, order: np.ndarray, config: PlanConfig) -> list[Grasp]:
    """The candidates ``order`` (flat indices) as Grasps, ranked 1, 2, ... in that order."""
    K = F.shape[1]
    ps, ks = np.divmod(order, K)
    poses = cand.hand2obj(ps, ks)
    # the search decides the surface clearance without measuring gaps; the returned grasps report theirs
    gaps = surface_gaps(model, config.hand, config.search, cand, ps, ks)
    # contact normals from the surface voxels where the search placed them
    surface = model.surface_points if config.search.positions == "means" else model.surface_centres
    pads = dict(pad_length=config.hand.pad_length, pad_width=config.hand.pad_width, depth=config.search.contact_depth * model.voxel_size)
    return [
        Grasp(
            rank=rank,
            F=float(F[p, k]),
            terms={name: float(t[p, k]) for name, t in terms.items()},
            s1=float(cand.s1[p, k]),
            s2=float(cand.s2[p, k]),
            width=float(cand.width[p, k]),
            contact1=cand.c1[p, k].copy(),
            contact2=cand.c2[p, k].copy(),
            hand2obj=pose,
            p1=int(p),
            xi=float(cand.xi[k]),
            clearance=float(cand.clearance[p, k]),
            desk_gap=float(cand.desk_gap[p, k]),
            surface_gap=float(gap),
            normal_deviation=float(contact_normal_deviation(surface, model.surface_normals, pose, float(cand.width[p, k]), **pads).max()),
        )
        for rank, (p, k, pose, gap) in enumerate(zip(ps, ks, poses, gaps), start=1)
    ]


def plan(source: OrientedPoints | VoxelModel, config: PlanConfig = PlanConfig(), *, top: int = 10, distinct: bool = True) -> PlanResult:
    """Plan jaw-gripper grasps for an object.

    Parameters
    ----------
    source : OrientedPoints or VoxelModel
        Oriented points (metres, object frame, gravity -z), or a voxel model already built.
    config : PlanConfig
    top : int
        How many of the best grasps to return.
    distinct : bool
        Leave out grasps that repeat a better one (centre within one voxel, axes within 15°, the closing
        axis up to sign: the same grasp found from the other finger's voxel; :func:`voxgrasp.core.ranking.distinct`).

    Returns
    -------
    PlanResult
        ``grasps`` is empty when nothing is feasible; ``why_none()`` says why.
    """
    timings = {}
    t0 = time.perf_counter()
    model = source if isinstance(source, VoxelModel) else build_voxel_model(source, config.voxel)
    timings["voxelize"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    cand = search_candidates(model, config.hand, config.search)
    timings["search"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    F, terms, reason = score_candidates(model, cand, config)
    if (reason != cand.reason).any():
        cand = dataclasses.replace(cand, reason=reason)
    M, K = F.shape
    flat = F.ravel()
    finite = np.flatnonzero(np.isfinite(flat))
    ranked = finite[np.lexsort((finite, flat[finite]))]
    # the stages that run, and how many grasps each must hand on: a later stage's needs (a model trial
    # simulates its N best whatever `top` asks for) set what the earlier ones keep
    active = [(name, s) for name, s in _known_stages(config) if s.active()]
    need, wants = max(0, int(top)), []
    for _, settings in reversed(active):
        wants.append(need)
        need = settings.wants(need)
    wants.reverse()
    order = _distinct_grasps(cand, ranked, K, need, model.voxel_size) if distinct else ranked[: max(0, need)]
    grasps = _grasps(model, cand, F, terms, order, config)
    timings["score"] = time.perf_counter() - t2
    stage_stats, why_empty = {}, ""
    for (name, settings), want in zip(active, wants):
        ts = time.perf_counter()
        out = resolve(STAGES[name].run)(grasps, StageContext(model, cand, config, want), settings)
        grasps = list(out.grasps)
        if out.stats is not None:
            stage_stats[name] = out.stats
        if not grasps and out.why_none:
            why_empty = out.why_none
        timings[name] = time.perf_counter() - ts
    grasps = grasps[: max(0, int(top))]
    timings["total"] = time.perf_counter() - t0
    counts = {}
    n = np.bincount(reason.ravel().view(np.uint8), minlength=len(REASON_KEYS))
    for c in np.flatnonzero(n):
        if c != 0:
            counts[REASON_KEYS[int(c)]] = int(n[c])
    return PlanResult(tuple(grasps), model, cand, F, terms, counts, M * K, timings, config, stage_stats, why_empty)
