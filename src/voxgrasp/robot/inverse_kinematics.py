"""Inverse kinematics: weighted damped least squares over pinocchio, with joint limits and restarts.

The tool error at q is ``e = (p* − p, log(R* Rᵀ))`` in the world-aligned
frame (metres, radians).  Each step solves

    (Jᵀ W J + λ² I) Δq = Jᵀ W e,   W = diag(1, 1, 1, w², w², w²)

over the active joints, clips q to the joint limits, and keeps the step only
if the weighted error fell (else λ grows, Levenberg–Marquardt style).  With
``w = orientation_weight`` (metres per radian) small, position wins over
orientation, so a 5-DOF arm such as the Katana lands on the *approximate*
solution the paper accepts (§V.A): the position reached, the orientation as
near as its joints allow.

A result is **solved** when the errors are within ``position_tolerance`` and
``orientation_tolerance``; **approximate** when within the looser
``approx_position_tolerance`` / ``approx_orientation_tolerance``.  Which of
the two a caller accepts is its choice (``IKResult.accepted(mode)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.robot.model import Robot

__all__ = ["IKConfig", "IKResult", "solve_ik", "solve_ik_batch", "pose_error"]


@dataclass(frozen=True)
class IKConfig:
    """Options of the IK solver.

    Attributes
    ----------
    position_tolerance : float
        Solved when the position error is at most this, m.
    orientation_tolerance : float
        ... and the orientation error at most this, rad.
    approx_position_tolerance, approx_orientation_tolerance : float
        Looser bounds of an acceptable approximate solution (m, rad).
    orientation_weight : float
        w: metres of position error worth one radian of orientation error.
    damping : float
        Initial λ of the damped least squares, in the units of the weighted error.
    max_iterations : int
        Per start.
    restarts : int
        Random starts after the given one (seeded), tried while not solved.
    step_limit : float
        Largest change of any joint per iteration (rad or m).
    """

    position_tolerance: float = 1e-3
    orientation_tolerance: float = 0.01
    approx_position_tolerance: float = 3e-3
    approx_orientation_tolerance: float = 0.26
    orientation_weight: float = 0.05
    damping: float = 1e-3
    max_iterations: int = 60
    restarts: int = 8
    step_limit: float = 0.5

    def __post_init__(self) -> None:
        if min(self.position_tolerance, self.orientation_tolerance, self.orientation_weight, self.step_limit) <= 0:
            raise VoxgraspError("IK tolerances, orientation_weight and step_limit must be positive")
        if self.max_iterations < 1 or self.restarts < 0:
            raise VoxgraspError("IK max_iterations must be >= 1 and restarts >= 0")


@dataclass(frozen=True, eq=False)
class IKResult:
    """The outcome of one IK solve.

    Attributes
    ----------
    q : ndarray, shape (nq,)
        Best configuration found (always within the joint limits).
    solved : bool
        Within the exact tolerances.
    approximate : bool
        Within the approximate tolerances (True whenever ``solved``).
    position_error : float
        m.
    orientation_error : float
        rad.
    iterations : int
        Total over all starts.
    reason : str
        "solved", "approximate", or why it failed.
    """

    q: np.ndarray
    solved: bool
    approximate: bool
    position_error: float
    orientation_error: float
    iterations: int
    reason: str

    def accepted(self, mode: str = "exact") -> bool:
        """Whether the solution counts: ``mode`` "exact" or "approximate"."""
        return self.solved if mode == "exact" else self.approximate


@numba.njit(cache=True)
def _lm_update(q, J, e, wd, lam2, active_idx, lo, hi, step_limit):
    """q + Δq over the active joints, clipped to the limits, with
    Δq = (Jaᵀ W Ja + λ² I)⁻¹ Jaᵀ W e (Ja: the active columns of J (6, nq), W = diag(wd))."""
    n = active_idx.size
    H = np.zeros((n, n))
    g = np.zeros(n)
    for a in range(n):
        i = active_idx[a]
        for k in range(6):
            g[a] += J[k, i] * wd[k] * e[k]
        for b in range(a, n):
            j = active_idx[b]
            acc = 0.0
            for k in range(6):
                acc += J[k, i] * wd[k] * J[k, j]
            H[a, b] = acc
            H[b, a] = acc
        H[a, a] += lam2
    dq = np.linalg.solve(H, g)
    big = np.abs(dq).max()
    if big > step_limit:
        dq *= step_limit / big
    qn = q.copy()
    for a in range(n):
        i = active_idx[a]
        qn[i] = min(max(q[i] + dq[a], lo[a]), hi[a])
    return qn


@numba.njit(cache=True)
def _error(pt, Rt, p, R, e):
    """Fill e (6,) with (p* − p, log(R* Rᵀ)); return (|e_p|², |e_r|²)."""
    for k in range(3):
        e[k] = pt[k] - p[k]
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = Rt[i, 0] * R[j, 0] + Rt[i, 1] * R[j, 1] + Rt[i, 2] * R[j, 2]
    c = (M[0, 0] + M[1, 1] + M[2, 2] - 1.0) * 0.5
    c = min(1.0, max(-1.0, c))
    th = np.arccos(c)
    wx, wy, wz = M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]
    if th < 1e-6:
        f = 0.5
        e[3], e[4], e[5] = f * wx, f * wy, f * wz
    elif th > np.pi - 1e-4:
        # near half a turn: the axis from the symmetric part, signed like the skew part
        best = 0
        for k in range(3):
            if M[k, k] > M[best, best]:
                best = k
        d = np.sqrt(max((M[best, best] + 1.0) * 0.5, 1e-12))
        ax = np.empty(3)
        for k in range(3):
            ax[k] = (M[k, best] + M[best, k]) * 0.25 / d if k != best else d
        nrm = np.sqrt(ax[0] ** 2 + ax[1] ** 2 + ax[2] ** 2)
        sgn = 1.0 if ax[0] * wx + ax[1] * wy + ax[2] * wz >= 0 else -1.0
        for k in range(3):
            e[3 + k] = sgn * th * ax[k] / nrm
    else:
        f = th / (2.0 * np.sin(th))
        e[3], e[4], e[5] = f * wx, f * wy, f * wz
    return e[0] ** 2 + e[1] ** 2 + e[2] ** 2, e[3] ** 2 + e[4] ** 2 + e[5] ** 2


def pose_error(p: np.ndarray, R: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``(p* − p, log(R* Rᵀ))``: 6 numbers, world-aligned (m, rad)."""
    e = np.empty(6)
    _error(np.ascontiguousarray(target[:3, 3]), np.ascontiguousarray(target[:3, :3]), np.asarray(p, float),
           np.asarray(R, float), e)
    return e


def _descend(robot: Robot, target: np.ndarray, q: np.ndarray, active: np.ndarray, cfg: IKConfig, w: float):
    """One damped least-squares descent from q with orientation weight w; returns (q, pos_err, rot_err, iterations)."""
    import pinocchio as pin

    model, data, fid = robot.model, robot.data, robot.tool_id
    jac, upd, frame = pin.computeFrameJacobian, pin.updateFramePlacement, pin.LOCAL_WORLD_ALIGNED
    idx = np.flatnonzero(active)
    lo, hi = robot.lower[idx], robot.upper[idx]
    w2 = w * w
    wd = np.array([1.0, 1.0, 1.0, w2, w2, w2])
    pt, Rt = np.ascontiguousarray(target[:3, 3]), np.ascontiguousarray(target[:3, :3])
    ptol2, rtol2 = (cfg.position_tolerance * 0.2) ** 2, (cfg.orientation_tolerance * 0.2) ** 2
    e, en = np.empty(6), np.empty(6)
    J = jac(model, data, q, fid, frame)
    M = upd(model, data, fid)
    pe2, re2 = _error(pt, Rt, M.translation, M.rotation, e)
    cost = pe2 + w2 * re2
    lam2 = cfg.damping ** 2
    it = 0
    for it in range(1, cfg.max_iterations + 1):
        if pe2 <= ptol2 and re2 <= rtol2:
            break
        qn = _lm_update(q, J, e, wd, lam2 + 1e-12, idx, lo, hi, cfg.step_limit)
        Jn = jac(model, data, qn, fid, frame)
        M = upd(model, data, fid)
        pn2, rn2 = _error(pt, Rt, M.translation, M.rotation, en)
        cn = pn2 + w2 * rn2
        if cn < cost:
            # converged: position within tolerance and the weighted error no longer falling (the
            # approximate optimum of a pose the joints cannot reach exactly)
            small = cost - cn < 1e-4 * cost
            q, J, cost, pe2, re2 = qn, Jn, cn, pn2, rn2
            e, en = en, e
            lam2 = max(lam2 * 0.3, 1e-12)
            if small:
                break
        else:
            lam2 = lam2 * 10.0 + 1e-8
            if lam2 > 1e2:
                break
    return q, float(np.sqrt(pe2)), float(np.sqrt(re2)), it


def solve_ik(robot: Robot, target: np.ndarray, config: IKConfig = IKConfig(), *, q0: np.ndarray | None = None,
             active: np.ndarray | None = None, rng: np.random.Generator | None = None,
             accept: str = "exact", aim: bool = False) -> IKResult:
    """Joint angles that put the tool at ``target`` (``tool2world``, 4×4).

    Parameters
    ----------
    robot : Robot
    target : ndarray, shape (4, 4)
        Wanted ``tool2world``.
    config : IKConfig
    q0 : ndarray, shape (nq,), optional
        First start (default: the robot's neutral configuration); the inactive joints keep its values.
    active : ndarray of bool, shape (nq,), optional
        Joints the solver may move (default all).  A fixed base pose: all but the first three.
    rng : numpy.random.Generator, optional
        For the random restarts (default: seeded 0, so results are repeatable).
    accept : str
        "exact": restart until solved within the exact tolerances; "approximate":
        stop at the first start within the approximate ones.
    aim : bool
        On an arm whose first joint is vertical, turn it towards the target in the first start too
        (the other joints as in ``q0``).

    Returns
    -------
    IKResult
        Never raises for an unreachable target: the best attempt, with its errors and the reason.
    """
    target = np.asarray(target, dtype=np.float64)
    if target.shape != (4, 4) or not np.isfinite(target).all():
        raise VoxgraspError("IK target must be a finite 4x4 transform")
    q = robot.neutral() if q0 is None else np.clip(np.asarray(q0, dtype=np.float64), robot.lower, robot.upper)
    active = np.ones(robot.nq, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    rng = np.random.default_rng(0) if rng is None else rng
    best = None
    total = 0
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    q_first = q
    n_active = int(active.sum())
    pan = robot.n_base if robot.first_joint_vertical else -1
    for start in range(config.restarts + 1):
        if start == 0 and aim and pan >= 0 and active[pan]:
            q = q_first.copy()
            d = np.linalg.inv(robot.mount_pose(q[:3]))[:3] @ np.append(target[:3, 3], 1.0)
            q[pan] = min(max(math.atan2(d[1], d[0]), lo[pan]), hi[pan])
        if start:
            q = q_first.copy()
            arm = active.copy()
            arm[: robot.n_base] = False  # restarts draw the arm's joints; base joints keep their start
            q[arm] = rng.uniform(lo[arm], hi[arm])
            if pan >= 0 and active[pan]:
                # turn the first (vertical) joint towards the target, or away from it (over the top)
                d = np.linalg.inv(robot.mount_pose(q[:3]))[:3] @ np.append(target[:3, 3], 1.0)
                a = math.atan2(d[1], d[0]) + (math.pi if start % 4 == 0 else 0.0)
                a = (a + math.pi) % (2 * math.pi) - math.pi
                q[pan] = min(max(a, lo[pan]), hi[pan])
        # with six or more joints: a full-pose descent first (fast on reachable poses); then (or with
        # fewer joints, which cannot reach most 6-D poses, at once) position weighted above orientation
        if n_active >= 6:
            qs, pe, re, it = _descend(robot, target, q, active, config, 1.0)
            total += it
        else:
            qs, pe, re = q, math.inf, math.inf
        if not (pe <= config.position_tolerance and re <= config.orientation_tolerance) and \
                config.orientation_weight < 1.0:
            qs, pe, re, it = _descend(robot, target, qs, active, config, config.orientation_weight)
            total += it
        score = pe + config.orientation_weight * re
        if best is None or score < best[0]:
            best = (score, qs, pe, re)
        if pe <= config.position_tolerance and re <= config.orientation_tolerance:
            break
        if accept == "approximate" and pe <= config.approx_position_tolerance and \
                re <= config.approx_orientation_tolerance:
            break
    _, qs, pe, re = best
    solved = pe <= config.position_tolerance and re <= config.orientation_tolerance
    approx = pe <= config.approx_position_tolerance and re <= config.approx_orientation_tolerance
    if solved:
        reason = "solved"
    elif approx:
        reason = f"approximate: {pe * 1000:.2f} mm, {math.degrees(re):.1f} deg off"
    elif pe > config.approx_position_tolerance:
        reason = f"out of reach: best {pe * 1000:.1f} mm from the target position"
    else:
        reason = f"orientation not reachable: best {math.degrees(re):.1f} deg off"
    return IKResult(q=qs, solved=solved, approximate=approx, position_error=pe, orientation_error=re,
                    iterations=total, reason=reason)


def solve_ik_batch(robot: Robot, targets: np.ndarray, config: IKConfig = IKConfig(), *,
                   q0: np.ndarray | None = None, active: np.ndarray | None = None,
                   rng: np.random.Generator | None = None, warm_start: bool = True) -> list[IKResult]:
    """:func:`solve_ik` over many targets (N, 4, 4), warm-starting each from the previous solution.

    Warm starts make neighbouring targets (the grasps of one object) cheap; a
    target that fails restarts from ``q0``.
    """
    targets = np.asarray(targets, dtype=np.float64)
    if targets.ndim != 3 or targets.shape[1:] != (4, 4):
        raise VoxgraspError("IK targets must have shape (N, 4, 4)")
    rng = np.random.default_rng(0) if rng is None else rng
    start = robot.neutral() if q0 is None else np.asarray(q0, dtype=np.float64)
    out = []
    prev = start
    for T in targets:
        res = solve_ik(robot, T, config, q0=prev if warm_start else start, active=active, rng=rng)
        if warm_start and not res.solved and prev is not start:
            again = solve_ik(robot, T, config, q0=start, active=active, rng=rng)
            if again.position_error + config.orientation_weight * again.orientation_error < \
                    res.position_error + config.orientation_weight * res.orientation_error:
                res = IKResult(again.q, again.solved, again.approximate, again.position_error,
                               again.orientation_error, again.iterations + res.iterations, again.reason)
        out.append(res)
        prev = res.q if res.solved else start
    return out
