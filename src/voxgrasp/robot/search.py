"""The full search of eq. 1 over grasp (P1, ξ) and base pose η: F3 and F4 on top of F1, F2.

F1 and F2 do not depend on η, so the grasp search ranks the candidates
first and only the best ``prune`` distinct grasps go on.  Each of those is
paired with every candidate base pose η over x, y and yaw
(:func:`voxgrasp.robot.base_motion.base_candidates`: the shoulder on rings around the
object out to the arm's reach, and straight behind each grasp's horizontal
approach so that the approach lies in the arm's vertical plane; at each
shoulder position the base turned by ``yaw_offsets``; with ``BaseConfig.flush`` along each of those directions
the shoulder as near as the footprint allows, each its own ring (``flush_candidates``); only poses whose exact footprint keeps off
the map's obstacles; a fixed arm has the one pose it stands at).  A pair is dropped without IK when the grasp centre is beyond the
arm's reach from the shoulder.  The rest are visited in order of the lower
bound ``L = F_grasp + w4 F4`` (F3 ≥ 0; F_grasp is the grasp's own F: w1 F1 + w2 F2 in eq. 1, or the
log form's terms and F5 when configured), and the search stops once L
reaches the F of the ``top``-th best grasp found: no later pair can beat it.
Per grasp and ring of base poses (one distance from the object), the
poses come in order of F4 and the first one whose IK is accepted settles
that ring: where the base stands around the object does not change F3 when
the approach is vertical (det(J Jᵀ) of the chain with its base x, y joints
is invariant to turning the whole arrangement about a vertical axis, and the
wrist roll, the last joint, does not enter it), and an approach off the
vertical is only reachable from the few poses behind it.  After
``tries_per_ring`` failures a ring is given up.  For each pair the arm's joints are solved by IK with the base fixed at η
(position above orientation, :mod:`voxgrasp.robot.inverse_kinematics`); the jaw is
symmetric, so the grasp turned half a turn about its approach axis (fingers
swapped) is tried when the first fails.  F3 comes from the Jacobian of the
whole chain (base and arm) at the solution.

What is scored is what the arm does: after IK, the reached hand pose FK(q)
replaces the requested one.  A solution whose reached pose lies farther than
``reach_position_tolerance`` / ``reach_angle_tolerance`` from the requested one
is dropped (``off_target``); with a :class:`~voxgrasp.robot.reached.ReachedScoring`
(the planner's voxel model) F1, F2 (F5) are re-evaluated at the reached pose
and the grasp is dropped with its reason when the jaw cannot take the object
there (:mod:`voxgrasp.robot.reached`).  The placement keeps both poses and their
difference.  (The search's lower bound still uses the requested grasp's F, so the
early stop assumes re-scoring does not lower F by more than the margin between grasps.)

Frames: ``obj2world`` puts the object (its frame: +z up, desk at z = 0) in
the world; ``hand2world = obj2world · hand2obj``; the tool target is
``hand2world · inv(hand2tool)``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from voxgrasp.robot.collision import CapsuleConfig, Environment, arm_contacts
from voxgrasp.robot.base_motion import (BaseConfig, base_candidates, cost_field, empty_map, flush_candidates,
                                        read_map)
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.robot.inverse_kinematics import IKConfig, solve_ik
from voxgrasp.robot.manipulability import F3Config, f3_value
from voxgrasp.robot.model import ROBOT_PRESETS, Robot, RobotConfig, load_robot, robot_config, yaw_pose
from voxgrasp.robot.reached import ReachedScoring, pose_difference

__all__ = ["RobotSearchConfig", "RobotPlacement", "search_robot", "object_pose", "robot_stage", "BasePlanView", "base_plan_view"]

_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # half a turn about the hand's approach axis (x)


@dataclass(frozen=True)
class RobotSearchConfig:
    """The robot part of the plan (``[robot]`` table of the configuration).

    Attributes
    ----------
    name : str
        "" (no robot: F3 and F4 left out), a preset (``katana``, ``katana-mobile``) or a URDF path.
    tool_frame : str
        The tool frame (required with a URDF path; presets know theirs).
    mobile : bool
        With a URDF path: put it on the mobile base.
    mount_xyz, mount_yaw : tuple, float
        The arm's base link in the mobile base frame (m, rad); ``()`` keeps the robot's own
        (the ``katana-mobile`` preset: 0.15 m ahead of the base centre, 0.15 m below the desk top z = 0).
    object_pose : tuple of 4 float
        ``obj2world`` as x, y, z (m), yaw (rad).  Default: 200 mm in front of the arm (§V.B).
    start : tuple of 3 float
        The base's start pose x, y (m), yaw (rad); a fixed arm stands there.
    map : str
        map_server YAML of the environment; "" = no obstacles (F4 = the straight distance).
    prune : int
        How many of the best distinct grasps by F1, F2 go on to IK at a time.
    rounds : int
        When none of them is reachable, the next ``prune`` are tried, up to ``rounds`` times.
    tries_per_ring : int
        Per grasp and ring of base poses, how many failed IK pairs before the ring is given up.
    ik : IKConfig
    f3 : F3Config
    base : BaseConfig
    reach_position_tolerance : float
        Largest distance of the reached hand origin FK(q) from the requested one, m.
    reach_angle_tolerance : float
        Largest rotation between the reached and the requested hand orientation, rad
        (default 0.26, the IK's approximate tolerance: a 5-DOF arm rarely meets a 6-D pose exactly,
        and the reached pose is what F1, F2 are scored at).
    rescore : bool
        The planner stage re-evaluates F1, F2 at the reached pose FK(q) on its voxel model and drops the grasps
        the jaw cannot take there (:mod:`voxgrasp.robot.reached`; ``voxgrasp pick`` always does).  Off by default:
        at the Katana's 10-15 degree orientation errors the re-evaluated contact is often half the requested one
        (F1 = exp(S0/S) several times larger), which reorders the grasps (docs/pick.md).
    collisions : bool
        The planner stage checks the arm's link capsules against desk, walls and the voxel model at the grasp
        (:mod:`voxgrasp.robot.collision`; ``voxgrasp pick`` always does).
    desk_height : float
        The desk top above the floor for those checks, m.
    """

    name: str = ""
    tool_frame: str = ""
    mobile: bool = False
    mount_xyz: tuple = ()
    mount_yaw: float = 0.0
    object_pose: tuple = (0.2, 0.0, 0.0, 0.0)
    start: tuple = (0.0, 0.0, 0.0)
    map: str = ""
    prune: int = 24
    rounds: int = 4
    tries_per_ring: int = 3
    ik: IKConfig = field(default_factory=lambda: IKConfig(restarts=1, max_iterations=40))
    f3: F3Config = field(default_factory=F3Config)
    base: BaseConfig = field(default_factory=BaseConfig)
    reach_position_tolerance: float = 3e-3
    reach_angle_tolerance: float = 0.26
    rescore: bool = False
    collisions: bool = False
    desk_height: float = 0.75

    def __post_init__(self) -> None:
        for name, n in (("object_pose", 4), ("start", 3), ("mount_xyz", 3)):
            v = tuple(float(x) for x in getattr(self, name))
            if name == "mount_xyz" and not v:
                continue
            if len(v) != n or not all(map(math.isfinite, v)):
                raise VoxgraspError(f"robot {name} must be {n} finite numbers")
            object.__setattr__(self, name, v)
        if self.prune < 1 or self.rounds < 1:
            raise VoxgraspError("robot prune and rounds must be >= 1")
        if not (self.reach_position_tolerance > 0 and 0 < self.reach_angle_tolerance <= math.pi):
            raise VoxgraspError("robot reach tolerances must be positive (m) and an angle in (0, pi] (rad)")
        if not self.desk_height >= 0:
            raise VoxgraspError("robot desk_height must be a non-negative height in metres")

    @property
    def enabled(self) -> bool:
        return bool(self.name)

    def active(self) -> bool:
        """The stage runs when a robot is named."""
        return self.enabled

    def wants(self, n: int) -> int:
        """Enough distinct grasps for ``rounds`` batches of ``prune``."""
        return max(n, self.prune * self.rounds)

    def robot_config(self) -> RobotConfig:
        """The :class:`RobotConfig` this names."""
        cfg = robot_config(self.name, tool_frame=self.tool_frame or None) if self.name in ROBOT_PRESETS \
            else robot_config(self.name + (":mobile" if self.mobile else ""), tool_frame=self.tool_frame or None)
        if not self.mount_xyz:
            return cfg
        return dataclasses.replace(cfg, mount_xyz=self.mount_xyz, mount_yaw=self.mount_yaw)


def object_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """``obj2world`` from a position (m) and a yaw about +z (rad)."""
    return yaw_pose(x, y, z, yaw)


@dataclass(frozen=True, eq=False)
class RobotPlacement:
    """How the robot takes one grasp.

    Attributes
    ----------
    base : ndarray (3,)
        Base pose η = (x, y, yaw) in the world (m, rad); the start pose for a fixed arm.
    q : ndarray (nq,)
        Joint configuration of the whole chain (base joints first on a mobile base).
    F3, F4 : float
    position_error, orientation_error : float
        IK errors at q (m, rad).
    ik_reason : str
    hand2obj : ndarray (4, 4)
        The grasp as the arm takes it: the reached hand pose FK(q) in the object frame.
    hand2world : ndarray (4, 4)
        The reached hand pose FK(q) in the world.
    swapped : bool
        The requested grasp was turned half a turn about its approach (fingers swapped).
    path : ndarray (K, 2) or None
        The base path from the start (mobile base only).
    joint_names : tuple of str
    requested_hand2world : ndarray (4, 4) or None
        The hand pose the grasp search asked for (after the swap), world.
    reach_position_difference, reach_angle_difference : float
        Reached vs requested: distance of the hand origins (m) and rotation angle (rad).
    grasp_terms : dict
        F1, F2 (F5) re-evaluated at the reached pose (empty when not re-scored).
    grasp_F : float
        The grasp's own F at the reached pose (w1 F1 + w2 F2 ...), or the requested grasp's without re-scoring.
    jaw_opening : float
        How wide the jaw opens to move in at the reached pose, m (nan without re-scoring).
    """

    base: np.ndarray
    q: np.ndarray
    F3: float
    F4: float
    position_error: float
    orientation_error: float
    ik_reason: str
    hand2obj: np.ndarray
    hand2world: np.ndarray
    swapped: bool
    path: np.ndarray | None
    joint_names: tuple = ()
    requested_hand2world: np.ndarray | None = None
    reach_position_difference: float = 0.0
    reach_angle_difference: float = 0.0
    grasp_terms: dict = field(default_factory=dict)
    grasp_F: float = math.nan
    jaw_opening: float = math.nan

    @property
    def terms(self) -> dict:
        """The grasp's terms as the arm takes it: F1, F2 at the reached pose (when re-scored), F3, F4."""
        return {**self.grasp_terms, "F3": self.F3, "F4": self.F4}

    def to_dict(self) -> dict:
        r = lambda a: [round(float(x), 9) for x in np.ravel(a)]  # noqa: E731
        fin = lambda x: None if not np.isfinite(x) else round(float(x), 9)  # noqa: E731
        return {
            "base_pose": {"x_m": round(float(self.base[0]), 6), "y_m": round(float(self.base[1]), 6),
                          "yaw_rad": round(float(self.base[2]), 6)},
            "q_rad_or_m": {n: round(float(v), 6) for n, v in zip(self.joint_names, self.q)},
            "F3": fin(self.F3),
            "F4": fin(self.F4),
            "ik_position_error_m": round(self.position_error, 9),
            "ik_orientation_error_rad": round(self.orientation_error, 9),
            "ik": self.ik_reason,
            "fingers_swapped": self.swapped,
            "hand2world": [r(row) for row in self.hand2world],
            "reached_hand2world": [r(row) for row in self.hand2world],
            "requested_hand2world": None if self.requested_hand2world is None
            else [r(row) for row in self.requested_hand2world],
            "reached_vs_requested": {"position_m": round(self.reach_position_difference, 9),
                                     "angle_rad": round(self.reach_angle_difference, 9)},
            "terms_at_reached_pose": {k: fin(v) for k, v in self.grasp_terms.items()},
            "jaw_opening_m": fin(self.jaw_opening),
            "base_path_m": None if self.path is None else [r(p) for p in self.path],
        }


@dataclass(frozen=True, eq=False)
class RobotSearch:
    """Outcome of :func:`search_robot`.

    Attributes
    ----------
    order : list of int
        Indices into the grasps given, best F first (only the reachable ones).
    F : list of float
        Total F of each, same order.
    placements : list of RobotPlacement
        Same order.
    stats : dict
        Counts (grasps, bases, pairs, pairs out of reach, IK solves, accepted) and timings.
    robot : Robot
    """

    order: list
    F: list
    placements: list
    stats: dict
    robot: Robot


def _mtime(path) -> float:
    import os

    try:
        return os.stat(path).st_mtime
    except OSError:
        return -1.0


@functools.lru_cache(maxsize=8)
def _map_field(path: str, mtime: float, start: tuple, footprint, yaw_weight: float):
    """The cost field of a map file from a start pose (cached: the planner's rounds and repeated plans in one
    process share it; the file's modification time is part of the key)."""
    del mtime
    return cost_field(read_map(path), np.array(start), footprint=footprint, yaw_weight=yaw_weight)


def _bases(robot: Robot, cfg: RobotSearchConfig, obj2world: np.ndarray, hand2world: np.ndarray | None = None):
    """Candidate base poses, their F4 lower bounds, the cost field (None for a fixed arm) and each pose's ring."""
    start = np.asarray(cfg.start)
    if not robot.n_base:
        return start[None, :], np.zeros(1), None, np.zeros(1, dtype=np.int64)
    obj_xy = obj2world[:2, 3]
    sh = robot.shoulder_in_parent[:2]
    approaches = None
    if hand2world is not None and len(hand2world):
        approaches = np.hstack([hand2world[:, :2, 3], hand2world[:, :2, 0]])
    etas, ring = base_candidates(obj_xy, cfg.base, shoulder_offset=sh, reach=robot.reach, approaches=approaches,
                                 groups=True)
    fp = cfg.base.footprint()
    if cfg.map:
        field_ = _map_field(str(cfg.map), _mtime(cfg.map), tuple(float(v) for v in start), fp, cfg.base.yaw_weight)
    else:
        # an empty map over everything, its cells aligned on the start (so that moving start and object
        # together moves the whole plan with them)
        pts = np.vstack([etas[:, :2], start[None, :2], obj_xy[None]])
        pad, res = fp.circumradius + 0.5, 0.05
        lo = start[:2] - np.ceil((start[:2] - pts.min(axis=0) + pad) / res) * res
        hi = start[:2] + np.ceil((pts.max(axis=0) - start[:2] + pad) / res) * res
        grid = empty_map(lo[0], hi[0], lo[1], hi[1], res)
        field_ = cost_field(grid, start, footprint=fp, yaw_weight=cfg.base.yaw_weight)
    if cfg.base.flush:  # and the shoulder as near as the footprint allows along each direction, each its own ring
        flush, fring = flush_candidates(obj_xy, cfg.base, field_, shoulder_offset=sh, reach=robot.reach, approaches=approaches)
        etas, ring = np.vstack([etas, flush]), np.concatenate([ring, ring.max() + 1 + fring])
    f4 = field_.f4(etas)
    keep = np.isfinite(f4)
    if not keep.any():
        raise VoxgraspError(f"no base pose around the object at ({obj_xy[0]:.2f}, {obj_xy[1]:.2f}) can be reached "
                            f"from the start ({len(etas)} tried: inside obstacles or cut off)")
    etas, ring = etas[keep], ring[keep]
    # a lower bound of F4 (the shortened path is at least the grid cost over the largest ratio of an
    # 8-connected grid path to the straight line, (√2 − 1 + 1)/√(1 + (√2 − 1)²) ≈ 1.0824); the exact
    # F4 of a pose is computed when the search first visits it
    yaw = field_.yaw_weight * np.abs((etas[:, 2] - start[2] + np.pi) % (2 * np.pi) - np.pi)
    f4_lb = (f4[keep] - yaw) / 1.0824 + yaw
    return etas, f4_lb, field_, ring


def search_robot(grasps: list, cfg: RobotSearchConfig, weights: dict, *, top: int = 10,
                 robot: Robot | None = None, scoring: ReachedScoring | None = None,
                 environment: Environment | None = None, capsules: CapsuleConfig = CapsuleConfig()) -> RobotSearch:
    """Add F3 and F4 to graded grasps and re-rank them (eq. 1).

    Parameters
    ----------
    grasps : list of Grasp
        The best distinct grasps by F1, F2 (with ``terms`` F1, F2 and ``hand2obj``).
    cfg : RobotSearchConfig
    weights : dict
        ``{"F1": w1, "F2": w2, "F3": w3, "F4": w4}``.
    top : int
        How many to return.
    robot : Robot, optional
        A robot already built from ``cfg`` (saves loading the URDF).
    scoring : ReachedScoring, optional
        The planner's voxel model and settings: F1, F2 are re-evaluated at the reached pose FK(q)
        and grasps the jaw cannot take there are dropped (without it, the requested grasp's F is kept;
        the reached pose still replaces the requested one).
    environment : Environment, optional
        Desk, walls, object: a solution whose arm capsules (:mod:`voxgrasp.robot.collision`) touch any of them,
        the base or each other at the grasp configuration is dropped (``arm_collision``).
    capsules : CapsuleConfig

    Returns
    -------
    RobotSearch
    """
    t0 = time.perf_counter()
    robot = load_robot(cfg.robot_config()) if robot is None else robot
    if cfg.f3.mode == "paper" and robot.nq < 6:
        raise VoxgraspError(f"F3 'paper' (1/sqrt(det(J J^T))) needs at least 6 joints; {cfg.name} has {robot.nq}: "
                            "use the mobile base, or F3 mode 'lift' or 'exists'")
    obj2world = object_pose(*cfg.object_pose)
    G = len(grasps)
    hand2world = np.array([obj2world @ g.hand2obj for g in grasps]) if G else np.zeros((0, 4, 4))
    etas, f4, field_, ring = _bases(robot, cfg, obj2world, hand2world)
    t_bases = time.perf_counter() - t0
    w3, w4 = weights["F3"], weights["F4"]
    B = len(etas)
    # the grasp terms as the objective combined them (eq. 1's w1 F1 + w2 F2, or the log form, with F5 if used)
    base12 = np.array([g.F for g in grasps]) if G else np.zeros(0)
    tool2hand = robot.tool2hand
    centres = hand2world[:, :3, 3]
    shoulders = np.array([robot.shoulder(e) for e in etas])
    # reach: the last joint's origin sits rigidly in the tool frame, so for the tool at the target (give or take
    # the approximate tolerances) it lies where the chain from the first joint must bring it
    tools = hand2world @ tool2hand if G else hand2world
    wrists = tools[:, :3, :3] @ robot.wrist_in_tool + tools[:, :3, 3]
    slack = cfg.ik.approx_position_tolerance + np.linalg.norm(robot.wrist_in_tool) * cfg.ik.approx_orientation_tolerance
    dist = np.linalg.norm(wrists[:, None, :] - shoulders[None, :, :], axis=2)  # (G, B)
    reachable = dist <= robot.wrist_reach + slack
    n_far = int(G * B - reachable.sum())
    n_plane = 0
    if robot.config.approach_in_pan_plane and robot.first_joint_vertical and G:
        # the approach must be turned into the vertical plane through the pan axis and the grasp centre:
        # that turn, asin(|a . n|), is a lower bound on the orientation error
        radial = centres[:, None, :2] - shoulders[None, :, :2]
        radial /= np.maximum(np.linalg.norm(radial, axis=2, keepdims=True), 1e-9)
        normal = np.stack([-radial[..., 1], radial[..., 0]], axis=-1)
        a = hand2world[:, :3, 0]
        off_plane = np.arcsin(np.clip(np.abs((normal * a[:, None, :2]).sum(axis=2)), 0, 1))
        limit = cfg.ik.approx_orientation_tolerance if cfg.f3.accept == "approximate" else cfg.ik.orientation_tolerance
        bad = reachable & (off_plane > limit + 1e-6)
        n_plane = int(bad.sum())
        reachable &= ~bad
    L = base12[:, None] + w4 * f4[None, :]
    gi, bi = np.nonzero(reachable)
    order = np.lexsort((bi, gi, L[gi, bi]))
    active = np.ones(robot.nq, dtype=bool)
    active[: robot.n_base] = False
    rng = np.random.default_rng(0)
    arm_seed = {}
    best: dict[int, tuple] = {}
    n_ik = n_pairs = n_iter = 0
    f4_exact: dict = {}
    closest = (math.inf, "")
    mode = cfg.f3.accept
    obj2world_inv = np.linalg.inv(obj2world)
    dropped: dict = {}     # reason -> accepted IK solutions dropped at the reached pose
    settled: set = set()   # (grasp, ring) with an accepted solution: the rest of that ring is not tried
    fails: dict = {}       # (grasp, ring) -> failed tries
    # IK depends on the base pose only through the shoulder's position and the pan angle: once it fails from one
    # shoulder position, the poses turned about that shoulder are not tried for the same grasp
    shoulder_key = np.round(shoulders[:, :2], 6)
    no_ik: set = set()     # (grasp, shoulder x, shoulder y)
    for idx in order:
        g, b = int(gi[idx]), int(bi[idx])
        bound = L[g, b]
        if len(best) >= top and bound >= sorted(v[0] for v in best.values())[top - 1]:
            break
        key = (g, int(ring[b]))
        if (g in best and bound >= best[g][0]) or key in settled or fails.get(key, 0) >= cfg.tries_per_ring:
            continue
        skey = (g, float(shoulder_key[b, 0]), float(shoulder_key[b, 1]))
        if skey in no_ik:
            continue
        n_pairs += 1
        eta = etas[b]
        # the last solution on the same ring is a good start: the base faces the object from the same distance
        q0 = robot.configuration(eta, arm_seed.get(key[1], robot.neutral()[robot.n_base:]))
        found = None
        for swapped in (False, True):
            h2w = hand2world[g] @ _FLIP if swapped else hand2world[g]
            res = solve_ik(robot, h2w @ tool2hand, cfg.ik, q0=q0, active=active, rng=rng, accept=mode, aim=True)
            n_ik += 1
            n_iter += res.iterations
            if res.accepted(mode):
                found = (res, swapped, h2w)
                break
            err = res.position_error + cfg.ik.orientation_weight * res.orientation_error
            if err < closest[0]:
                closest = (err, res.reason)
            if res.position_error > cfg.ik.approx_position_tolerance:
                break  # turning the hand about its approach axis does not move the grasp centre
        if found is None:
            # the grasp centre out of reach from this ring: the other poses of the ring stand as far away
            far = res.position_error > cfg.ik.approx_position_tolerance
            fails[key] = cfg.tries_per_ring if far else fails.get(key, 0) + 1
            no_ik.add(skey)
            continue
        res, swapped, h2w = found
        reached = robot.hand_pose(res.q)
        d_pos, d_ang = pose_difference(h2w, reached)
        why = ""
        if d_pos > cfg.reach_position_tolerance or d_ang > cfg.reach_angle_tolerance:
            why = "off_target"
        reached_obj = obj2world_inv @ reached
        F_grasp, gterms, opening = float(base12[g]), {}, math.nan
        if not why and scoring is not None:
            ps = scoring.score(reached_obj, clearance=getattr(grasps[g], "clearance", None))
            why = ps.reason
            F_grasp, gterms, opening = ps.F, dict(ps.terms), ps.opening
        if not why and environment is not None:
            hits = arm_contacts(robot, res.q, environment, capsules)
            if hits:
                why = "arm_collision"
                for link, other in hits:
                    k = f"arm_collision:{link}-{other}"
                    dropped[k] = dropped.get(k, 0) + 1
        if why:
            dropped[why] = dropped.get(why, 0) + 1
            fails[key] = fails.get(key, 0) + 1
            continue
        settled.add(key)
        arm_seed[key[1]] = res.q[robot.n_base:]
        F3 = f3_value(robot.jacobian(res.q), True, cfg.f3.mode)
        if b not in f4_exact:
            f4_exact[b] = field_.path_f4(eta) if field_ is not None else (0.0, None)
        F = F_grasp + (w4 * f4_exact[b][0] if w4 else 0.0) + (w3 * F3 if w3 else 0.0)
        if not np.isfinite(F):
            continue
        if g not in best or F < best[g][0]:
            best[g] = (F, RobotPlacement(base=eta.copy(), q=res.q.copy(), F3=F3, F4=float(f4_exact[b][0]),
                                         position_error=res.position_error, orientation_error=res.orientation_error,
                                         ik_reason=res.reason, hand2obj=reached_obj, hand2world=reached,
                                         swapped=swapped, path=f4_exact[b][1], joint_names=robot.joint_names,
                                         requested_hand2world=h2w, reach_position_difference=d_pos,
                                         reach_angle_difference=d_ang, grasp_terms=gterms, grasp_F=F_grasp,
                                         jaw_opening=opening))
    ranked = sorted(best, key=lambda k: (best[k][0], k))[:top]
    placements = [best[k][1] for k in ranked]
    stats = {
        "robot": cfg.name,
        "joints": robot.nq,
        "grasps_in": G,
        "base_poses": B,
        "pairs": G * B,
        "pairs_out_of_reach": n_far,
        "pairs_approach_out_of_arm_plane": n_plane,
        "pairs_tried": n_pairs,
        "ik_solves": n_ik,
        "ik_iterations": n_iter,
        "reachable_grasps": len(best),
        "closest_failure": closest[1],
        "rescored_at_reached_pose": scoring is not None,
        "dropped_at_reached_pose": dict(sorted(dropped.items())),
        "timings_s": {"bases": round(t_bases, 6), "total": round(time.perf_counter() - t0, 6)},
    }
    return RobotSearch(order=ranked, F=[best[k][0] for k in ranked], placements=placements, stats=stats, robot=robot)


_SUMMED = ("grasps_in", "pairs", "pairs_out_of_reach", "pairs_approach_out_of_arm_plane", "pairs_tried",
           "ik_solves", "ik_iterations", "reachable_grasps")


def robot_stage(grasps: list, context, config: RobotSearchConfig):
    """The planner stage of the robot search: F3 and F4 for the best grasps, the reachable ones best first.

    The best ``prune`` distinct grasps first; while fewer than ``context.want`` of them are reachable, the next
    ``prune``, and so on (up to ``rounds`` batches).  Each reachable grasp gets its placement, F3 and F4 in its
    terms, the full F of eq. 1, and its pose as the robot reaches it; with ``config.rescore`` F1, F2 (F5) are
    re-evaluated at the reached pose on the planner's voxel model (:mod:`voxgrasp.robot.reached`), and grasps the
    jaw cannot take there are dropped.  With ``config.collisions`` the arm's link
    capsules are checked against the desk (``desk_height`` tall), the map's walls and the voxel model too
    (:mod:`voxgrasp.robot.collision`).

    Returns
    -------
    StageOutcome
        The reachable grasps, best first; ``stats`` the search's counts and timings.
    """
    from voxgrasp.core.stages import StageOutcome

    t0 = time.perf_counter()
    weights = context.config.objective.weights()
    want = context.want
    found: list = []
    stats = None
    robot = None
    support = getattr(context.candidates, "support_z", None)
    scoring = ReachedScoring.from_plan(context.model, context.config,
                                       support_z=None if support is None else float(support)) if config.rescore else None
    env = None
    if config.collisions:
        from voxgrasp.robot.collision import environment

        env = environment(read_map(config.map) if config.map else None, object_pose(*config.object_pose),
                          desk_height=config.desk_height, object_points=context.model.solid_centres(),
                          voxel_size=context.model.voxel_size, base_footprint=config.base.footprint(),
                          base_top=config.robot_config().mount_xyz[2])
    for start in range(0, max(1, len(grasps)), config.prune):
        batch = grasps[start : start + config.prune]
        rs = search_robot(batch, config, weights, top=want, robot=robot, scoring=scoring, environment=env)
        robot = rs.robot
        found += [(start + i, F_i, pl) for i, F_i, pl in zip(rs.order, rs.F, rs.placements)]
        if stats is None:
            stats = dict(rs.stats, rounds=1)
        else:
            for k in _SUMMED:
                stats[k] += rs.stats[k]
            stats["rounds"] += 1
            stats["closest_failure"] = stats["closest_failure"] or rs.stats["closest_failure"]
        if len(found) >= want:
            break
    found.sort(key=lambda t: (t[1], t[0]))
    found = found[:want]
    stats["timings_s"]["total"] = round(time.perf_counter() - t0, 6)
    out = [
        dataclasses.replace(grasps[i], rank=rank, F=float(F_i), placement=pl, hand2obj=pl.hand2obj,
                            terms={**grasps[i].terms, **pl.terms})
        for rank, (i, F_i, pl) in enumerate(found, start=1)
    ]
    why = ""
    if not out:
        st = stats
        why = (f"no grasp is reachable by the robot: {st['grasps_in']} best grasps x {st['base_poses']} base poses, "
               f"{st['pairs_out_of_reach']} pairs beyond the arm's reach, "
               f"{st['pairs_approach_out_of_arm_plane']} with the approach out of the arm's plane, {st['ik_solves']} IK solves failed"
               + (f" (closest: {st['closest_failure']})" if st["closest_failure"] else ""))
    return StageOutcome(out, stats, why)


# the top view of a plan for the figures (its own module; here for the callers of voxgrasp.robot.search)
from voxgrasp.robot.base_view import BasePlanView, base_plan_view  # noqa: E402
