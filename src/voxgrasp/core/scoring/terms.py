"""The terms of the objective F, as a registry: a new term is one function and one registration.

Each :class:`Term` names its weight (an attribute of :class:`~voxgrasp.core.scoring.objective.ObjectiveConfig`),
whether it enters the log form as a logarithm, and the function that computes it for every feasible candidate
of a search.  F3 (manipulability) and F4 (base motion) have no function here: the robot stage fills them in
once it has placed the robot (:mod:`voxgrasp.robot.search`).

Built-in terms
--------------
========  ==========================================================  ======  ================
name      what                                                        weight  paper
========  ==========================================================  ======  ================
F1        contact area, eq. 2 (:mod:`.contact_area`)                  w1      eq. 2
F2        gravity balance, eq. 3 (:mod:`.gravity_balance`)            w2      eq. 3
F3        manipulability, eq. 4 (robot stage)                         w3      eq. 4
F4        base motion (robot stage)                                   w4      §IV.F
F5        centre of mass's distance from the grasp axis               w5      not the paper's
F6        gravity's torque about the axis / torsional friction        w6      not the paper's
          (:mod:`.torsion`)
========  ==========================================================  ======  ================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["Term", "TermInputs", "TERMS", "register_term"]


@dataclass(frozen=True, eq=False)
class TermInputs:
    """What a term function may read, for the ``n`` feasible candidates of one search.

    Attributes
    ----------
    model : VoxelModel
    candidates : Candidates
    index : ndarray, shape (n,), int
        Flat indices of the feasible candidates into the candidates' (M, K) arrays.
    config : PlanConfig
    s1, s2 : ndarray, shape (n,)
        Contact areas of pad 1 and pad 2, m².
    c1, c2 : ndarray, shape (n, 3)
        Contact centres, m, object frame.
    """

    model: Any
    candidates: Any
    index: np.ndarray
    config: Any
    s1: np.ndarray
    s2: np.ndarray
    c1: np.ndarray
    c2: np.ndarray


@dataclass(frozen=True)
class Term:
    """One term of F.

    Attributes
    ----------
    name : str
        ``"F1"``, ``"F2"``, ... (the key in each grasp's ``terms``).
    weight : str
        The :class:`ObjectiveConfig` attribute that holds its weight.
    compute : callable or None
        ``compute(inputs: TermInputs) -> ndarray (n,)``, values ≥ 0 (inf: infeasible); ``None``: a stage fills
        the term in (F3, F4).
    log_form : bool
        In the objective's log form the term enters as its logarithm (F1, F2, F5: all ≥ 1).
    always : bool
        Computed even when its weight is 0 (F1, F2: they are reported with every grasp).
    infeasible_reason : int or None
        Candidates whose value is inf are infeasible with this rejection code (F2: 8, unbalanced).
    """

    name: str
    weight: str
    compute: Callable[[TermInputs], np.ndarray] | None = None
    log_form: bool = False
    always: bool = False
    infeasible_reason: int | None = None


#: The registered terms, in the order they are computed and reported.
TERMS: dict[str, Term] = {}


def register_term(term: Term, *, replace: bool = False) -> Term:
    """Add ``term`` to :data:`TERMS` (a name registered twice is an error unless ``replace``)."""
    if term.name in TERMS and not replace:
        raise VoxgraspError(f"a scoring term named {term.name!r} is registered already")
    TERMS[term.name] = term
    return term


def _f1(x: TermInputs) -> np.ndarray:
    from voxgrasp.core.scoring.contact_area import combine_contacts, f1_contact_area

    obj, hand = x.config.objective, x.config.hand
    contact = combine_contacts(x.s1, x.s2)
    s0 = obj.s0_fraction * hand.pad_area
    capped = False
    if obj.s0_mode == "achievable" and len(contact) and float(contact.max()) < s0:
        s0, capped = float(contact.max()), True
    return f1_contact_area(contact, s0, continuous=capped and obj.f1_at_cap == "continuous")


def _f2(x: TermInputs) -> np.ndarray:
    from voxgrasp.core.scoring.gravity_balance import f2_gravity_balance, solid_columns

    if not len(x.index):
        return np.empty(0)
    return f2_gravity_balance(x.c1, x.c2, solid_columns(x.model),
                              vertical_tolerance=np.deg2rad(x.config.search.vertical_tolerance_deg))


def _f5(x: TermInputs) -> np.ndarray:
    from voxgrasp.core.scoring.gravity_balance import centre_of_mass, f5_axis_distance

    if not len(x.index):
        return np.empty(0)
    return f5_axis_distance(x.c1, x.c2, centre_of_mass(x.model), scale=x.config.objective.axis_scale)


def _f6(x: TermInputs) -> np.ndarray:
    from voxgrasp.core.scoring.gravity_balance import centre_of_mass
    from voxgrasp.core.scoring.torsion import f6_torsion, prior_mass

    if not len(x.index):
        return np.empty(0)
    obj = x.config.objective
    return f6_torsion(x.c1, x.c2, x.s1, x.s2, centre_of_mass(x.model), prior_mass(x.model, obj.density), friction=obj.friction,
                      squeeze_force=obj.squeeze_force, vertical_tolerance=np.deg2rad(x.config.search.vertical_tolerance_deg))


register_term(Term("F1", "w1", _f1, log_form=True, always=True))
register_term(Term("F2", "w2", _f2, log_form=True, always=True, infeasible_reason=8))
register_term(Term("F3", "w3"))
register_term(Term("F4", "w4"))
register_term(Term("F5", "w5", _f5, log_form=True))
register_term(Term("F6", "w6", _f6, log_form=True))
