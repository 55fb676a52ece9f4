"""Joint trajectories of a pick: home → pre-grasp → grasp → lift → carry, within the URDF's limits.

With the base standing at the grasp's base pose, the arm goes

1. ``reach``: from ``home`` (the arm folded over its base) in joint space to
   a stand-off configuration (the hand ``standoff`` further back along its
   approach and ``standoff`` higher than the pre-grasp pose, when the arm
   reaches it; else straight to the pre-grasp), then in a straight line of the
   hand to the pre-grasp configuration (the hand ``approach_distance`` back
   along its approach from the reached grasp pose), so that the open jaw does
   not swing through the object on its way in;
2. ``approach``: in along the approach axis to the grasp configuration, a
   straight line of the hand (IK at ``line_samples`` points on it, each
   seeded from the previous, the base fixed);
3. (the jaw closes: no arm motion);
4. ``lift``: straight up by ``lift_height`` (IK along the line likewise);
5. ``carry``: to the carry configuration (:data:`CARRY_POSES`: the arm held
   as lifted, folded over the base with the hand turned as lifted, or the
   ``carry`` joints), in joint space.

Each stage is a piecewise-linear path in joint space through its waypoints,
timed by one cosine profile ``s(t) = (1 − cos(π t / T)) / 2`` over its whole
length, with ``T`` the shortest for which no joint exceeds
``speed_fraction`` × its URDF velocity limit (peak ``π / 2`` · the largest
step per unit of ``s`` over the limit); positions stay within the limits since
every waypoint does (IK clips) and the limits are a box.  The trajectory is
sampled every ``dt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["TrajectoryConfig", "Trajectory", "KATANA_HOME", "KATANA_CARRY", "pick_trajectory", "time_path",
           "limit_violations", "orientation_keeping_carry", "CARRY_POSES"]

#: The Katana's arm folded over its base (rad; pan, three lifts, wrist roll): the gripper up above the mount.
KATANA_HOME = (0.0, 2.0, -2.2, -1.8, 0.0)
#: Carrying: the hand 0.39 m ahead of the base centre (on the ``katana-mobile`` mount), 0.10 m above the
#: mount's desk-top level, its approach tilted 54° below the horizontal (joint 4 near its limit) (rad).
KATANA_CARRY = (0.0, 1.7, -0.8, 1.85, 0.0)


@dataclass(frozen=True)
class TrajectoryConfig:
    """How the pick moves the arm.

    Attributes
    ----------
    home, carry : tuple of float
        Arm joints (rad) folded over the base, and carrying (the object over the base).
    carry_poses : tuple of str
        The carry configurations a pick tries in turn (names in :data:`CARRY_POSES`): ``hold`` the arm as
        lifted (the base alone carries; the held object is not swung about its grasp), ``level`` folded over
        the base with the hand turned as lifted (:func:`orientation_keeping_carry`), ``fixed`` the ``carry``
        joints.
    lift_height : float
        How far the hand rises after closing, m.
    standoff : float
        How much further back (and higher) than the pre-grasp pose the reach's joint-space part ends, m.
    line_samples : int
        IK points per straight-line stage (approach, lift).
    speed_fraction : float
        Fraction of each joint's URDF velocity limit the profile may reach (0, 1].
    dt : float
        Sampling step of the trajectory, s.
    line_tolerance : float
        Largest distance of an IK point from the straight line of the hand, m.
    """

    home: tuple = KATANA_HOME
    carry: tuple = KATANA_CARRY
    carry_poses: tuple = ("hold", "level", "fixed")
    lift_height: float = 0.10
    standoff: float = 0.06
    line_samples: int = 6
    speed_fraction: float = 0.5
    dt: float = 0.01
    line_tolerance: float = 3e-3

    def __post_init__(self) -> None:
        object.__setattr__(self, "home", tuple(float(x) for x in self.home))
        object.__setattr__(self, "carry", tuple(float(x) for x in self.carry))
        object.__setattr__(self, "carry_poses", tuple(self.carry_poses))
        unknown = [m for m in self.carry_poses if m not in CARRY_POSES]
        if not self.carry_poses or unknown:
            raise VoxgraspError(f"trajectory carry_poses must name some of {sorted(CARRY_POSES)} (got {list(self.carry_poses)})")
        if not 0 < self.speed_fraction <= 1:
            raise VoxgraspError("trajectory speed_fraction must be in (0, 1]")
        if self.dt <= 0 or self.lift_height < 0 or self.line_samples < 2 or self.line_tolerance <= 0:
            raise VoxgraspError("trajectory dt and line_tolerance must be positive, lift_height >= 0, line_samples >= 2")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed joint trajectory of the whole chain.

    Attributes
    ----------
    joint_names : tuple of str
    t : ndarray (N,)
        s from the start.
    q : ndarray (N, nq)
        rad (m for prismatic base joints).
    stages : list of (str, int, int)
        Stage name and its first and last sample index.
    waypoints : dict of str to ndarray (nq,)
        home, pre_grasp, grasp, lift, carry.
    """

    joint_names: tuple
    t: np.ndarray
    q: np.ndarray
    stages: list
    waypoints: dict = field(default_factory=dict)

    def stage(self, name: str) -> np.ndarray:
        """The samples (K, nq) of one stage."""
        for n, i0, i1 in self.stages:
            if n == name:
                return self.q[i0 : i1 + 1]
        raise KeyError(name)

    def to_dict(self, every: int = 1) -> dict:
        """JSON-ready: the samples (every ``every``-th, the last of each stage always kept), stages, waypoints."""
        keep = sorted(set(range(0, len(self.t), max(1, every))) | {i1 for _, _, i1 in self.stages})
        return {
            "joint_names": list(self.joint_names),
            "t_s": [round(float(self.t[i]), 6) for i in keep],
            "q": [[round(float(x), 6) for x in self.q[i]] for i in keep],
            "stages": [{"name": n, "t0_s": round(float(self.t[i0]), 6), "t1_s": round(float(self.t[i1]), 6)}
                       for n, i0, i1 in self.stages],
            "waypoints": {k: [round(float(x), 6) for x in v] for k, v in self.waypoints.items()},
        }


def time_path(points: np.ndarray, vmax: np.ndarray, speed_fraction: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Time a piecewise-linear joint path by one cosine profile within ``speed_fraction`` × ``vmax``.

    Parameters
    ----------
    points : ndarray (K, n)
        Waypoints (K ≥ 1).
    vmax : ndarray (n,)
        Velocity limits (inf for unlimited joints).

    Returns
    -------
    t : ndarray (M,)
    q : ndarray (M, n)
        Samples at t = 0, dt, ..., T (T itself the last).
    """
    points = np.asarray(points, dtype=np.float64)
    K = len(points)
    if K == 1 or np.allclose(points, points[0], atol=1e-12):
        return np.zeros(1), points[:1].copy()
    steps = np.abs(np.diff(points, axis=0))  # (K-1, n), per unit s each step spans 1/(K-1)
    lim = speed_fraction * np.asarray(vmax, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.isfinite(lim) & (lim > 0), steps / lim, 0.0)
    T = 0.5 * math.pi * (K - 1) * float(ratio.max())
    T = max(T, dt)
    n = int(math.ceil(T / dt))
    t = np.minimum(np.arange(n + 1) * dt, T)
    t[-1] = T
    s = 0.5 * (1.0 - np.cos(math.pi * t / T)) * (K - 1)
    k = np.minimum(np.floor(s).astype(np.int64), K - 2)
    f = (s - k)[:, None]
    q = points[k] * (1 - f) + points[k + 1] * f
    return t, q


def limit_violations(robot, traj: Trajectory, *, tol: float = 1e-9) -> list:
    """Joints leaving their position limits, or faster than their velocity limits (finite differences)."""
    out = []
    lo, hi = robot.lower, robot.upper
    bad = np.flatnonzero(((traj.q < lo - tol) | (traj.q > hi + tol)).any(axis=0))
    out += [f"{traj.joint_names[j]} outside its position limits" for j in bad]
    if len(traj.t) > 1:
        dt = np.diff(traj.t)
        ok = dt > 1e-12
        v = np.abs(np.diff(traj.q, axis=0)[ok]) / dt[ok, None]
        vmax = np.asarray(robot.model.velocityLimit, dtype=np.float64)
        bound = np.where(vmax < 1e300, np.minimum(vmax, 1e300) * (1 + 1e-6) + tol, np.inf)
        fast = np.flatnonzero((v > bound).any(axis=0))
        out += [f"{traj.joint_names[j]} faster than {vmax[j]:g}" for j in fast]
    return out


def _line(robot, q_from: np.ndarray, start: np.ndarray, end: np.ndarray, n: int, ik, active, tol: float):
    """IK at n points of the hand's straight line start → end (4×4 poses; same orientation as ``end``),
    seeded from q_from; returns the joint waypoints (n, nq) or a reason."""
    from voxgrasp.robot.inverse_kinematics import solve_ik

    qs = [q_from]
    q = q_from
    for s in np.linspace(0.0, 1.0, n)[1:]:
        T = end.copy()
        T[:3, 3] = start[:3, 3] + s * (end[:3, 3] - start[:3, 3])
        res = solve_ik(robot, T @ robot.tool2hand, ik, q0=q, active=active, accept="approximate")
        reached = robot.hand_pose(res.q)
        if np.linalg.norm(reached[:3, 3] - T[:3, 3]) > tol:
            return None, f"the hand cannot follow the straight line ({res.reason})"
        q = res.q
        qs.append(q)
    return np.array(qs), ""


def orientation_keeping_carry(robot, q_lift: np.ndarray, q_carry: np.ndarray, tol_deg: float = 0.5) -> np.ndarray | None:
    """The carry configuration with the hand turned as at ``q_lift``, or None.

    For an arm of a pan, three lifts about parallel axes and a wrist roll (the Katana): the pan and the roll
    from ``q_lift``, the first two lifts from ``q_carry``, and the third making the three lifts' sum (each
    with its axis' sense, found by probing the forward kinematics) what it was at the lift, so that the hand's
    rotation is the lift's (where the third would pass its limit it stops there and the second makes up the
    rest).  Checked by forward kinematics (the rotation within ``tol_deg``
    of the lift's): None for another arm, or when no such configuration is within the joint limits.

    Parameters
    ----------
    robot : Robot
    q_lift, q_carry : ndarray (nq,)
        The whole chain (base joints first), rad.
    """
    nb = robot.n_base
    if robot.nq - nb != 5:
        return None
    q = np.array(q_carry, dtype=np.float64)
    q[nb] = q_lift[nb]
    q[nb + 4] = q_lift[nb + 4]
    # each lift's sense about the common axis, relative to the first (an axis may point the other way):
    # turning the first by +d and lift i by -sign d leaves the hand's rotation as it was
    sign = [1.0, 1.0, 1.0]
    for i in (1, 2):
        for sg in (1.0, -1.0):
            probe = np.array(q_lift, dtype=np.float64)
            probe[nb + 1] += 0.1
            probe[nb + 1 + i] -= sg * 0.1
            if _rotation_deg(robot.hand_pose(probe), robot.hand_pose(q_lift)) < 1e-6:
                sign[i] = sg
                break
        else:
            return None  # not parallel lifts
    # the third lift makes up the (signed) sum; where that is beyond its limits, the elbow takes the rest
    total = sum(sign[i] * q_lift[nb + 1 + i] for i in range(3))
    q[nb + 3] = float(np.clip((total - q[nb + 1] - sign[1] * q[nb + 2]) / sign[2], robot.lower[nb + 3], robot.upper[nb + 3]))
    q[nb + 2] = (total - q[nb + 1] - sign[2] * q[nb + 3]) / sign[1]
    if not (robot.lower[nb + 2] <= q[nb + 2] <= robot.upper[nb + 2]):
        return None
    return q if _rotation_deg(robot.hand_pose(q), robot.hand_pose(q_lift)) <= tol_deg else None


def _rotation_deg(A: np.ndarray, B: np.ndarray) -> float:
    """The angle between two poses' rotations (4×4 or 3×3), degrees (from ‖Rb − Ra‖ = 2√2 sin(θ/2): precise for
    small angles, where the trace's arccos is not)."""
    chord = float(np.linalg.norm(B[:3, :3] - A[:3, :3])) / (2.0 * math.sqrt(2.0))
    return math.degrees(2.0 * math.asin(min(1.0, chord)))


def _hold_carry(robot, q_lift: np.ndarray, q_carry: np.ndarray) -> np.ndarray:
    return np.array(q_lift, dtype=np.float64)


def _fixed_carry(robot, q_lift: np.ndarray, q_carry: np.ndarray) -> np.ndarray:
    return np.array(q_carry, dtype=np.float64)


#: Carry configurations by name: f(robot, q_lift, q_carry) -> the carry configuration (nq,) or None (none exists).
CARRY_POSES = {"hold": _hold_carry, "level": orientation_keeping_carry, "fixed": _fixed_carry}


def pick_trajectory(robot, q_grasp: np.ndarray, approach_distance: float, config: TrajectoryConfig = TrajectoryConfig(),
                    ik=None, carry_pose: str | None = None) -> tuple[Trajectory | None, str]:
    """The arm's trajectory for one grasp, the base standing at ``q_grasp``'s base pose.

    Parameters
    ----------
    robot : Robot
    q_grasp : ndarray (nq,)
        The grasp configuration (IK solution; its FK is the reached grasp pose).
    approach_distance : float
        How far back along the approach the pre-grasp pose is, m.
    config : TrajectoryConfig
    ik : IKConfig, optional
    carry_pose : str, optional
        A name in :data:`CARRY_POSES`; default ``config.carry_poses[0]``.

    Returns
    -------
    (Trajectory, "") or (None, reason); a reason about the carry starts with "carry".
    """
    from voxgrasp.robot.inverse_kinematics import IKConfig, solve_ik

    ik = IKConfig(restarts=2, max_iterations=60) if ik is None else ik
    q_grasp = np.asarray(q_grasp, dtype=np.float64)
    nb = robot.n_base
    active = np.ones(robot.nq, dtype=bool)
    active[:nb] = False
    grasp = robot.hand_pose(q_grasp)
    a = grasp[:3, 0]
    pre = grasp.copy()
    pre[:3, 3] -= approach_distance * a
    res = solve_ik(robot, pre @ robot.tool2hand, ik, q0=q_grasp, active=active, accept="approximate")
    if np.linalg.norm(robot.hand_pose(res.q)[:3, 3] - pre[:3, 3]) > config.line_tolerance:
        return None, f"no IK for the pre-grasp pose ({res.reason})"
    q_pre = res.q
    # the stand-off pose: further back along the approach and higher; from there a straight line to the pre-grasp
    far = pre.copy()
    far[:3, 3] += -config.standoff * a + np.array([0.0, 0.0, config.standoff])
    res_far = solve_ik(robot, far @ robot.tool2hand, ik, q0=q_pre, active=active, accept="approximate")
    in_line = None
    if np.linalg.norm(robot.hand_pose(res_far.q)[:3, 3] - far[:3, 3]) <= config.line_tolerance:
        in_line, _ = _line(robot, res_far.q, robot.hand_pose(res_far.q), robot.hand_pose(q_pre), config.line_samples,
                           ik, active, config.line_tolerance)
        if in_line is not None:
            in_line[-1] = q_pre
    # the approach: from the pre-grasp pose in along the line to the grasp, ending exactly at q_grasp
    line, why = _line(robot, q_pre, robot.hand_pose(q_pre), grasp, config.line_samples, ik, active, config.line_tolerance)
    if line is None:
        return None, f"approach: {why}"
    line[-1] = q_grasp
    up = grasp.copy()
    up[:3, 3] += np.array([0.0, 0.0, config.lift_height])
    lift, why = _line(robot, q_grasp, grasp, up, config.line_samples, ik, active, config.line_tolerance)
    if lift is None:
        return None, f"lift: {why}"
    arm = lambda v: np.concatenate([q_grasp[:nb], np.clip(v, robot.lower[nb:], robot.upper[nb:])])  # noqa: E731
    if len(config.home) != robot.nq - nb or len(config.carry) != robot.nq - nb:
        raise VoxgraspError(f"trajectory home and carry need {robot.nq - nb} arm joints")
    q_home, q_carry = arm(np.array(config.home)), arm(np.array(config.carry))
    carry_pose = config.carry_poses[0] if carry_pose is None else carry_pose
    if carry_pose not in CARRY_POSES:
        raise VoxgraspError(f"unknown carry pose {carry_pose!r}: one of {sorted(CARRY_POSES)}")
    q_carry = CARRY_POSES[carry_pose](robot, lift[-1], q_carry)
    if q_carry is None:
        return None, f"carry: no {carry_pose} carry configuration within the joint limits"
    vmax = np.asarray(robot.model.velocityLimit, dtype=np.float64)
    reach = [np.array([q_home, q_pre])] if in_line is None else [np.array([q_home, in_line[0]]), in_line]
    parts = [("reach", reach), ("approach", [line]), ("lift", [lift]),
             ("carry", [np.array([lift[-1], q_carry])])]
    ts, qs, stages = [], [], []
    t0, i0 = 0.0, 0
    for name, pieces in parts:
        # each piece its own cosine profile (at rest where two meet), one after the other
        t, q = time_path(pieces[0], vmax, config.speed_fraction, config.dt)
        for pts in pieces[1:]:
            tp, qp = time_path(pts, vmax, config.speed_fraction, config.dt)
            t, q = np.concatenate([t, tp[1:] + t[-1]]), np.vstack([q, qp[1:]])
        if ts:  # the first sample repeats the previous stage's last
            t, q = t[1:], q[1:]
            if not len(t):
                stages.append((name, i0 - 1, i0 - 1))
                continue
        ts.append(t + t0)
        qs.append(q)
        stages.append((name, i0 - (1 if i0 else 0), i0 + len(t) - 1))
        t0 = float(ts[-1][-1])
        i0 += len(t)
    traj = Trajectory(robot.joint_names, np.concatenate(ts), np.vstack(qs), stages,
                      {"home": q_home, **({"standoff": in_line[0]} if in_line is not None else {}), "pre_grasp": q_pre, "grasp": q_grasp, "lift": lift[-1], "carry": q_carry})
    return traj, ""
