"""``pick``: plan a grasp for an object on the desk, and have the Katana on its mobile base pick it up,
carry it to a drop-off on the desk and place it there, in MuJoCo.

1. The object's oriented points (a built-in object with the paper's shape
   error) → the planner's grasps (F1, F2; no robot stage).
2. The robot search (:func:`voxgrasp.robot.search.search_robot`) with the reached
   pose re-scored on the planner's voxel model and the arm's capsules checked
   against desk, walls, the object's model and themselves at the grasp.
3. For each reachable grasp in order of F until one passes: the joint trajectory
   home → pre-grasp → grasp → lift → carry (:mod:`voxgrasp.robot.trajectory`),
   checked for arm contacts at every ``check_every``-th sample (the object
   carried along with the hand after the grasp); a drop-off on the desk
   whose base pose (the grasp's, moved with the object) keeps the footprint
   clear and can be driven to, and the place motion (the pick's, reversed, at
   that base pose) checked likewise.
4. The MuJoCo run (:mod:`voxgrasp.sim.pick`): drive along the F4 path with the
   arm at home, reach, approach, close, lift, carry (fold the arm, drive to the
   drop-off), place (lower, open, retreat); the real mesh of the object, not the
   planner's model.

Frames: the planner and the robot search work in the desk frame (z = 0 the
desk top, the object frame's z = 0); the MuJoCo world is REP 103 (z = 0 the
floor), the desk top at ``desk_height``; the one is the other moved up by
``desk_height`` (conversion here, at the edge).  ``desk_height = 0`` makes the
two the same.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from voxgrasp.core.config import load_config
from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.planner import PlanConfig, plan
from voxgrasp.robot.base_motion import (EXAMPLE_ROOM_OBJECT, EXAMPLE_ROOM_START, BaseConfig, cost_field,
                                        example_room_path, read_map)
from voxgrasp.robot.collision import (CapsuleConfig, arm_contacts, desk_under, environment, hand_contacts, held_contacts,
                                      held_hits)
from voxgrasp.robot.reached import ReachedScoring
from voxgrasp.robot.search import RobotSearchConfig, object_pose, search_robot
from voxgrasp.robot.trajectory import TrajectoryConfig, pick_trajectory, time_path

__all__ = ["PickConfig", "PickOutcome", "pick_object", "run_pick", "write_strip", "random_placements", "evaluate_picks",
           "evaluation_markdown"]


@dataclass(frozen=True)
class PickConfig:
    """A pick-and-carry run.

    Attributes
    ----------
    object : str
        A built-in object with a mesh (box, sphere, ellipsoid, cylinders, bottle).
    seed : int
        Seed of the object's sampling and shape error.
    map : str
        map_server YAML ("" = the shipped room).
    start : tuple
        The base's start pose x, y (m), yaw (rad).
    object_pose : tuple
        The object on the desk: x, y (m), z (m above the desk top, 0), yaw (rad).
    desk_height : float
        The desk top above the floor, m (REP 103).
    wall_height : float
        m.
    drop_off : tuple
        x, y of the place on the desk, m; ``()``: the first of 0.3, 0.2 m along the desk's long side either way
        whose base pose is clear and reachable.
    robot : str
        A mobile robot preset (``katana-mobile``).
    candidates : int
        Reachable grasps tried, best F first, until one passes the trajectory checks.
    base_speed, base_yaw_rate : float
        The base's speed limits, m/s and rad/s.
    check_every : int
        Trajectory samples between collision checks.
    mass, friction : float
        The simulated object's mass (kg) and the Coulomb coefficient of every contact.
    plan : PlanConfig
        The planner's configuration (default: the ``default`` preset, as ``voxgrasp plan``; its robot stage is
        replaced by the pick's own search).
    base : BaseConfig
    trajectory : TrajectoryConfig
    capsules : CapsuleConfig
    """

    object: str = "box"
    seed: int = 0
    map: str = ""
    start: tuple = EXAMPLE_ROOM_START
    object_pose: tuple = EXAMPLE_ROOM_OBJECT
    desk_height: float = 0.75
    wall_height: float = 1.5
    drop_off: tuple = ()
    robot: str = "katana-mobile"
    candidates: int = 8
    base_speed: float = 0.5
    base_yaw_rate: float = 1.0
    check_every: int = 5
    mass: float = 0.2
    friction: float = 0.8
    plan: PlanConfig = field(default_factory=lambda: load_config(None))
    base: BaseConfig = field(default_factory=BaseConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    capsules: CapsuleConfig = field(default_factory=CapsuleConfig)

    def __post_init__(self) -> None:
        if not (self.desk_height >= 0 and self.wall_height > 0 and self.base_speed > 0 and self.base_yaw_rate > 0):
            raise VoxgraspError("pick: desk_height >= 0, wall_height, base_speed and base_yaw_rate > 0")
        if len(self.start) != 3 or len(self.object_pose) != 4 or len(self.drop_off) not in (0, 2):
            raise VoxgraspError("pick: start is x, y, yaw; object_pose x, y, z, yaw; drop_off x, y")


@dataclass(frozen=True, eq=False)
class PickOutcome:
    """A pick run: its JSON report (``report``), the simulation run (``run``; None if nothing could be tried)."""

    report: dict
    run: object


def _up(T: np.ndarray, dz: float) -> np.ndarray:
    U = np.array(T, dtype=np.float64, copy=True)
    U[2, 3] += dz
    return U


def _base_drive(path_xy: np.ndarray, yaw0: float, yaw1: float, arm: np.ndarray, cfg: PickConfig, dt: float):
    """(t, q) of the base along a path, the yaw turned evenly along it, the arm held."""
    path_xy = np.asarray(path_xy, dtype=np.float64)
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1) if len(path_xy) > 1 else np.zeros(0)
    total = float(seg.sum())
    dyaw = (yaw1 - yaw0 + math.pi) % (2 * math.pi) - math.pi
    n = max(2, int(math.ceil(max(total / 0.02, abs(dyaw) / 0.02))) + 1)
    s = np.linspace(0.0, 1.0, n)
    if total > 0:
        cum = np.concatenate([[0.0], np.cumsum(seg)]) / total
        xy = np.stack([np.interp(s, cum, path_xy[:, 0]), np.interp(s, cum, path_xy[:, 1])], axis=1)
    else:
        xy = np.repeat(path_xy[:1], n, axis=0)
    pts = np.hstack([xy, (yaw0 + dyaw * s)[:, None], np.repeat(arm[None], n, axis=0)])
    vmax = np.concatenate([[cfg.base_speed, cfg.base_speed, cfg.base_yaw_rate], np.full(len(arm), np.inf)])
    return time_path(pts, vmax, 1.0, dt)


def _reverse(t: np.ndarray, q: np.ndarray):
    return t[-1] - t[::-1], q[::-1].copy()


def _traj_contacts(robot, qs: np.ndarray, env, caps, carried: np.ndarray | None, q_grasp, every: int) -> list:
    """Arm contacts over samples; with ``carried`` the object's points move with the hand from q_grasp, checked
    against the arm and, as ``("object", desk/wall/floor)``, against the desk, the walls and the floor."""
    hits = set()
    H0inv = np.linalg.inv(robot.hand_pose(q_grasp)) if carried is not None else None
    # (voxel centres that the noisy model already puts inside the desk where it was grasped do not count)
    at_grasp = None if carried is None else np.any(list(held_hits(carried, env).values()), axis=0)
    for k in sorted(set(range(0, len(qs), max(1, every))) | {len(qs) - 1}):
        q = qs[k]
        e = env
        if carried is not None:
            M = robot.hand_pose(q) @ H0inv
            e = dataclasses.replace(env, object_points=carried @ M[:3, :3].T + M[:3, 3])
            hits.update(("object", o) for o in held_contacts(e.object_points, env, ignore=at_grasp))
        hits.update(arm_contacts(robot, q, e, caps))
    return sorted(hits)


def _stage_hits(robot, q: np.ndarray, stages, env, solid: np.ndarray, q_grasp: np.ndarray, cfg: PickConfig) -> list:
    """Contacts (stage, part, other) of the arm's capsules at every ``check_every``-th sample of every stage of
    the joint path ``q``; in the lift and carry the object's ``solid`` moves with the hand from ``q_grasp`` (and
    is no longer where ``env`` had it)."""
    free = dataclasses.replace(env, object_points=np.zeros((0, 3)))
    hits = []
    for name, i0, i1 in stages:
        carried = solid if name in ("lift", "carry") else None
        hits += [(name,) + h for h in _traj_contacts(robot, q[i0 : i1 + 1], env if carried is None else free,
                                                     cfg.capsules, carried, q_grasp, cfg.check_every)]
    return hits


def _trajectory_hits(robot, traj, env, solid: np.ndarray, opening: float, hand, cfg: PickConfig) -> list:
    """Contacts of a pick's trajectory (stage, part, other): :func:`_stage_hits`, and the open jaw along the
    reach (joint space) against the object and the desk."""
    hits = _stage_hits(robot, traj.q, traj.stages, env, solid, traj.waypoints["grasp"], cfg)
    i0, i1 = [(a, b) for n_, a, b in traj.stages if n_ == "reach"][0]
    for k in sorted(set(range(i0, i1 + 1, max(1, cfg.check_every))) | {i1}):
        hits += [("reach",) + h for h in hand_contacts(robot.hand_pose(traj.q[k]), opening, hand, env)]
    return hits


def _drop_off(robot, traj, cfg: PickConfig, grid, env, rect: np.ndarray, solid: np.ndarray, obj_xy: np.ndarray,
              base: np.ndarray):
    """The first drop-off (:func:`_drop_candidates`) where the object stays on the desk, the base moved with it
    keeps its footprint clear and can be driven there, the arm in its carry configuration and the held object
    touch nothing along that drive (every 5 cm), and the lift and carry reversed there place it without contacts.

    Returns
    -------
    ((drop xy, base pose at the drop, base path, its F4) or None, the rejected drop-offs' reasons)
    """
    why = []
    env_p = dataclasses.replace(env, object_points=np.zeros((0, 3)))
    q_grasp = traj.waypoints["grasp"]
    q_carry = traj.waypoints["carry"]
    field_ = cost_field(grid, base, footprint=cfg.base.footprint())
    for drop in _drop_candidates(cfg, rect, obj_xy):
        shift = drop - obj_xy
        moved = solid[:, :2] + shift
        at = f"({drop[0]:.2f}, {drop[1]:.2f})"
        if not ((moved[:, 0] > rect[0] + 0.01).all() and (moved[:, 0] < rect[1] - 0.01).all()
                and (moved[:, 1] > rect[2] + 0.01).all() and (moved[:, 1] < rect[3] - 0.01).all()):
            why.append(f"{at} off the desk")
            continue
        base_place = base + np.array([shift[0], shift[1], 0.0])
        f4, path = field_.path_f4(base_place)
        if path is None:
            why.append(f"{at} no base path")
            continue
        # the drive with the arm in its carry configuration, the object held (the yaw stays: a translation)
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.linspace(0.0, cum[-1], max(2, int(math.ceil(cum[-1] / 0.05)) + 1))
        drive = np.repeat(q_carry[None], len(s), axis=0)
        drive[:, 0] = np.interp(s, cum, path[:, 0])
        drive[:, 1] = np.interp(s, cum, path[:, 1])
        ph = [("drive",) + h for h in _traj_contacts(robot, drive, env_p, cfg.capsules, solid, q_grasp, 1)]
        # the place: the lift and carry reversed with the base moved by the shift
        qp, qg = traj.q.copy(), q_grasp.copy()
        qp[:, :2] += shift
        qg[:2] += shift
        ph += _stage_hits(robot, qp, traj.stages, env_p, solid + np.array([shift[0], shift[1], 0.0]), qg, cfg)
        if ph:
            why.append(f"{at} arm contacts " + ", ".join(sorted({f"{h[0]}:{h[1]}-{h[2]}" for h in ph})))
            continue
        return (drop, base_place, path, f4), why
    return None, why


def _drop_candidates(cfg: PickConfig, rect: np.ndarray, obj_xy: np.ndarray) -> list:
    """Drop-offs to try in turn: ``cfg.drop_off`` alone, else 0.3 and 0.2 m from the pick point along the desk's
    long axis, then along its short axis, then along the diagonals (each shift is also the base's, so a base
    that stands at the desk's end can still carry sideways)."""
    if cfg.drop_off:
        return [np.asarray(cfg.drop_off, dtype=np.float64)]
    long_x = (rect[1] - rect[0]) >= (rect[3] - rect[2])
    axis = np.array([1.0, 0.0]) if long_x else np.array([0.0, 1.0])
    side = axis[::-1].copy()
    diagonals = [(a * axis + b * side) / math.sqrt(2.0) for a in (-1.0, 1.0) for b in (-1.0, 1.0)]
    return ([obj_xy + d * axis for d in (-0.3, 0.3, -0.2, 0.2)] + [obj_xy + d * side for d in (-0.3, 0.3, -0.2, 0.2)]
            + [obj_xy + d * u for d in (0.3, 0.2) for u in diagonals])


def pick_object(name: str, seed: int):
    """The object of a pick: its observed oriented points (the paper's shape error, seed ``seed``), its mesh's
    convex parts for MuJoCo, and its published mass (kg; None: the pick's ``mass``).

    ``name`` is a built-in object with a mesh (box, sphere, ellipsoid, cylinders, bottle), a YCB object
    (``005_tomato_soup_can``) or a held-out one (``heldout:NAME``); YCB and held-out objects rest in their
    ``holdable`` pose (:func:`voxgrasp.eval.ycb.resting_transform`), on their own z = 0 like the built-ins.
    """
    from voxgrasp.perception.objects import OBJECTS, make_object, paper_mesh
    from voxgrasp.perception.shape_error import PAPER_SHAPE_ERROR
    from voxgrasp.sim.convex import convex_parts

    if name in OBJECTS:
        v, f = paper_mesh(name)
        return make_object(name, seed=seed, shape_error=PAPER_SHAPE_ERROR), convex_parts(v, f), None
    from voxgrasp.eval.masses import ycb_mass
    from voxgrasp.eval.ycb import load_ycb, observed_cloud, ycb_names

    if name.startswith("heldout:"):
        from voxgrasp.eval.heldout import load_heldout

        obj, mass = load_heldout(name.split(":", 1)[1], pose="holdable"), None
    elif name in ycb_names():
        obj, mass = load_ycb(name, pose="holdable"), ycb_mass(name)
    else:
        raise VoxgraspError(f"pick: unknown object {name!r}: a built-in object with a mesh, a YCB name or heldout:NAME")
    return observed_cloud(obj, seed=seed, shape_error=PAPER_SHAPE_ERROR), obj.parts, mass


def run_pick(cfg: PickConfig = PickConfig(), *, sim_config=None, progress=None) -> PickOutcome:
    """Plan and simulate one pick-and-carry.

    Parameters
    ----------
    cfg : PickConfig
    sim_config : voxgrasp.sim.pick.PickSimConfig, optional
    progress : callable(str), optional
        Told what is being done.

    Returns
    -------
    PickOutcome
        ``report["success"]``, per-stage results with reasons, the chosen grasp's requested and reached poses,
        the joint trajectories, the arm contacts seen in the simulation, timings.
    """
    from voxgrasp.sim.pick import STAGE_CHECKS, PickSimConfig, PickWorld, Segment, run_pick_sim

    say = progress or (lambda msg: None)
    timings = {}
    t0 = time.perf_counter()
    map_path = cfg.map or example_room_path()
    grid = read_map(map_path)
    cloud, parts, published_mass = pick_object(cfg.object, cfg.seed)
    rc = RobotSearchConfig(name=cfg.robot, map=map_path, start=tuple(cfg.start), object_pose=tuple(cfg.object_pose),
                           base=cfg.base)
    pc = cfg.plan.with_stage(RobotSearchConfig())  # the planner without its robot stage: searched below
    say("planning grasps")
    n_grasps = rc.prune * rc.rounds
    result = plan(cloud, pc, top=n_grasps)
    timings["plan"] = time.perf_counter() - t0
    if not result.grasps:
        raise VoxgraspError(f"pick: {result.why_none()}")
    obj2world = object_pose(*rc.object_pose)
    rcfg = rc.robot_config()
    base_top = rcfg.mount_xyz[2]
    env = environment(grid, obj2world, desk_height=cfg.desk_height, wall_height=cfg.wall_height,
                      object_points=result.model.solid_centres(), voxel_size=result.model.voxel_size,
                      base_footprint=cfg.base.footprint(), base_top=base_top)
    scoring = ReachedScoring.from_plan(result.model, pc, float(result.candidates.support_z))
    t1 = time.perf_counter()
    say("searching base poses and arm configurations")
    placements, stats, robot = [], {"dropped_at_reached_pose": {}}, None
    grasps = list(result.grasps)
    # the fixed rings of base poses first; when no grasp is reachable from them, also the poses with the
    # shoulder flush against the desk (BaseConfig.flush: 6-9 times the IK solves, so only then)
    for search_cfg in (rc, dataclasses.replace(rc, base=dataclasses.replace(rc.base, flush=True))):
        for s0 in range(0, len(grasps), rc.prune):
            rs = search_robot(grasps[s0 : s0 + rc.prune], search_cfg, pc.objective.weights(), top=cfg.candidates,
                              robot=robot, scoring=scoring, environment=env, capsules=cfg.capsules)
            robot = rs.robot
            dropped = stats["dropped_at_reached_pose"]
            for why, n in rs.stats.get("dropped_at_reached_pose", {}).items():
                dropped[why] = dropped.get(why, 0) + n
            stats = {**rs.stats, "dropped_at_reached_pose": dropped, "flush_bases": search_cfg.base.flush}
            placements += [(F, pl, grasps[s0 + i]) for i, F, pl in zip(rs.order, rs.F, rs.placements)]
            if len(placements) >= cfg.candidates:
                break
        if placements or rc.base.flush:
            break
    placements.sort(key=lambda x: x[0])
    timings["robot_search"] = time.perf_counter() - t1
    if not placements:
        raise VoxgraspError(f"pick: no grasp is reachable by the robot without collisions "
                            f"(dropped at the reached pose: {stats['dropped_at_reached_pose']})")
    rect, _ = desk_under(grid, obj2world[:2, 3])
    solid = result.model.solid_centres() @ obj2world[:3, :3].T + obj2world[:3, 3]
    t2 = time.perf_counter()
    say("trajectories and their collision checks")
    tried, chosen = [], None
    hand = pc.hand
    for F, pl, g in placements[: cfg.candidates]:
        entry = {"F": round(float(F), 6), "base_pose": [round(float(v), 6) for v in pl.base]}
        # the open jaw on its way to the pre-grasp pose (joint space, not a straight line) against the object, desk
        opening = float(pl.jaw_opening) if np.isfinite(pl.jaw_opening) else \
            min(hand.max_opening, float(g.width) + 2 * (hand.approach_clearance if g.clearance is None else g.clearance))
        why_not = []
        for carry_pose in cfg.trajectory.carry_poses:
            traj, why = pick_trajectory(robot, pl.q, hand.approach_distance, cfg.trajectory, carry_pose=carry_pose)
            if traj is None:
                why_not.append(f"{carry_pose} carry: {why}" if why.startswith("carry") else why)
                if why.startswith("carry"):
                    continue
                break  # before the carry: the same for every carry pose
            hits = sorted(set(_trajectory_hits(robot, traj, env, solid, opening, hand, cfg)))
            if hits:
                why_not.append(f"{carry_pose} carry: arm contact along the trajectory: "
                               + ", ".join(sorted({f"{h[0]}:{h[1]}-{h[2]}" for h in hits})))
                continue
            place, drop_why = _drop_off(robot, traj, cfg, grid, env, rect, solid, obj2world[:2, 3], pl.base)
            if place is None:
                why_not.append(f"{carry_pose} carry: no drop-off on the desk whose base pose is clear, reachable and "
                               "lets the arm carry and place without contacts: " + "; ".join(drop_why))
                continue
            chosen = (F, pl, g, traj, place)
            break
        tried.append({**entry, "rejected": "" if chosen else "; ".join(why_not),
                      **({"carry_pose": carry_pose} if chosen else {})})
        if chosen:
            break
    timings["trajectories"] = time.perf_counter() - t2
    report = {
        "object": cfg.object, "seed": cfg.seed, "map": map_path, "desk_height_m": cfg.desk_height,
        "frames": "world: REP 103, z = 0 the floor, metres; the planner's frame is the desk top (world z - desk_height)",
        "grasps_planned": len(grasps), "robot_search": stats, "candidates": tried,
    }
    if chosen is None:
        report.update(success=False, stages=[{"name": "plan", "success": False,
                                              "reason": "no candidate grasp passed the trajectory checks"}])
        timings["total"] = time.perf_counter() - t0
        report["timings_s"] = {k: round(v, 3) for k, v in timings.items()}
        return PickOutcome(report, None)
    F, pl, g, traj, (drop, base_place, path_out, f4_out) = chosen
    dz = cfg.desk_height
    nb = robot.n_base
    home = traj.waypoints["home"][nb:]
    carry = traj.waypoints["carry"][nb:]
    dt = cfg.trajectory.dt
    width = float(g.width)
    clearance = hand.approach_clearance if g.clearance is None else float(g.clearance)
    # the jaw opens as the reached pose needs it (symmetric about the hand origin), else as the grasp planned
    opening = float(pl.jaw_opening) if np.isfinite(pl.jaw_opening) else min(hand.max_opening, width + 2 * clearance)
    del width, clearance
    sim_config = PickSimConfig() if sim_config is None else sim_config
    sim_config = dataclasses.replace(sim_config, drop_off=tuple(float(v) for v in drop),
                                     lift_height=cfg.trajectory.lift_height)
    # the segments, base joints first (the same numbers in both frames: x, y, yaw)
    t_in, q_in = _base_drive(pl.path if pl.path is not None else np.array([cfg.start[:2], pl.base[:2]]),
                             float(cfg.start[2]), float(pl.base[2]), home, cfg, dt)
    segs = [Segment("drive", t_in, q_in, "open", opening)]
    st = {n: (i0, i1) for n, i0, i1 in traj.stages}

    def part(name):
        i0, i1 = st[name]
        return traj.t[i0 : i1 + 1] - traj.t[i0], traj.q[i0 : i1 + 1]

    t_r, q_r = part("reach")
    segs.append(Segment("reach", t_r, q_r, "open", opening, _up(robot.hand_pose(traj.waypoints["pre_grasp"]), dz)))
    t_a, q_a = part("approach")
    segs.append(Segment("approach", t_a, q_a, "open", opening, _up(robot.hand_pose(traj.waypoints["grasp"]), dz)))
    q_g = traj.waypoints["grasp"]
    segs.append(Segment("close", np.array([0.0, sim_config.close_time]), np.array([q_g, q_g]), "close"))
    t_l, q_l = part("lift")
    segs.append(Segment("lift", t_l, q_l, "close"))
    t_c, q_c = part("carry")
    segs.append(Segment("carry", t_c, q_c, "close"))
    t_o, q_o = _base_drive(path_out, float(pl.base[2]), float(base_place[2]), carry, cfg, dt)
    segs.append(Segment("carry", t_o, q_o, "close"))
    shift = np.zeros(robot.nq)
    shift[:2] = base_place[:2] - pl.base[:2]
    for name in ("carry", "lift"):
        t_, q_ = _reverse(*part(name))
        segs.append(Segment("place", t_, q_ + shift, "close"))
    segs.append(Segment("place", np.array([0.0, 0.4]), np.array([q_g + shift] * 2), "open", opening))
    for name in ("approach", "reach"):
        t_, q_ = _reverse(*part(name))
        segs.append(Segment("place", t_, q_ + shift, "open", opening))
    rect_w = tuple(float(x) for x in rect)
    _, desk_cells = desk_under(grid, obj2world[:2, 3])
    world = PickWorld(
        urdf=robot.config.urdf or str(resources.files("voxgrasp") / "data" / "robots" / "katana_6m180.urdf"),
        tool_frame=robot.config.tool_frame, hand2tool=robot.hand2tool,
        mount_xyz=(rcfg.mount_xyz[0], rcfg.mount_xyz[1], rcfg.mount_xyz[2] + dz), mount_yaw=rcfg.mount_yaw,
        base_shape=cfg.base.footprint_shape, base_radius=cfg.base.base_radius, base_length=cfg.base.base_length,
        base_width=cfg.base.base_width, capsule_radii=cfg.capsules.radii, gripper_end=cfg.capsules.gripper_end,
        hand=hand, walls=grid.occupied & ~desk_cells, resolution=grid.resolution, origin=tuple(grid.origin),
        wall_height=cfg.wall_height, desk_rect=rect_w, desk_height=dz, parts=parts, obj2world=_up(obj2world, dz),
        mass=cfg.mass if published_mass is None else published_mass, friction=cfg.friction)
    timings["prepare"] = time.perf_counter() - t0 - sum(timings.values())
    # the free-hand judge's verdict on the same (reached) grasp, for comparison
    from voxgrasp.sim.judge import Judge

    verdict = Judge(parts, hand).trial(pl.hand2obj, width=float(g.width), clearance=g.clearance)
    say("simulating")
    run = run_pick_sim(world, segs, sim_config)
    timings["simulation"] = run.seconds
    timings["total"] = time.perf_counter() - t0
    arm_contacts_sim = [c for c in run.contacts if not set(c["geoms"]) & {"pad1", "pad2"}]
    report.update({
        "success": run.success,
        "stages": [dataclasses.asdict(s) for s in run.stages],
        "stage_checks": {s.name: STAGE_CHECKS[s.name] for s in run.stages},
        "grasp": {**g.to_dict(), "robot": pl.to_dict()},
        "requested_hand2world": [[round(float(x), 9) for x in row] for row in _up(pl.requested_hand2world, dz)],
        "reached_hand2world": [[round(float(x), 9) for x in row] for row in _up(pl.hand2world, dz)],
        "reached_vs_requested": {"position_m": round(pl.reach_position_difference, 9),
                                 "angle_rad": round(pl.reach_angle_difference, 9)},
        "drop_off_m": [round(float(x), 6) for x in drop],
        "base_path_in_m": [[round(float(x), 6) for x in p] for p in (pl.path if pl.path is not None else [])],
        "base_path_out_m": [[round(float(x), 6) for x in p] for p in path_out],
        "joint_trajectory": traj.to_dict(every=5),
        "sim_contacts_of_arm_links": arm_contacts_sim,
        "free_hand_judge": verdict.reason,
        "sim_time_s": round(run.sim_time, 3),
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    })
    return PickOutcome(report, run)


def write_strip(run, path) -> str | None:
    """The run's pictures side by side, each labelled with its stage and outcome (PNG); None without pictures."""
    from PIL import Image, ImageDraw

    frames = [(n, f) for n, f in run.frames if f is not None]
    if not frames:
        return None
    ok = {s.name: s.success for s in run.stages}
    h, w = frames[0][1].shape[:2]
    strip = Image.new("RGB", (w * len(frames), h + 18), "white")
    draw = ImageDraw.Draw(strip)
    for k, (name, img) in enumerate(frames):
        strip.paste(Image.fromarray(img), (k * w, 18))
        draw.text((k * w + 4, 3), f"{name}: {'ok' if ok.get(name) else 'FAILED'}", fill=(0, 0, 0))
    strip.save(path)
    return str(path)


def random_placements(map_path: str, n: int, rng: np.random.Generator, *, margin: float = 0.12,
                      near: tuple = EXAMPLE_ROOM_OBJECT) -> list:
    """``n`` object poses (x, y, 0, yaw) uniformly on the desk under ``near`` (kept ``margin`` from its edges)."""
    grid = read_map(map_path)
    rect, _ = desk_under(grid, np.asarray(near[:2], dtype=np.float64))
    x0, x1, y0, y1 = rect[0] + margin, rect[1] - margin, rect[2] + margin, rect[3] - margin
    if x0 > x1 or y0 > y1:
        raise VoxgraspError(f"the desk {rect.round(3).tolist()} is too small for placements {margin} m from its edges")
    return [(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), 0.0, float(rng.uniform(-math.pi, math.pi)))
            for _ in range(n)]


def evaluate_picks(objects, placements: int = 3, seed: int = 0, cfg: PickConfig = PickConfig(), *,
                   progress=None) -> dict:
    """Pick-and-carry success over objects at seeded random placements on the desk.

    Each object is placed ``placements`` times (poses from ``numpy.random.default_rng(seed)``, one stream for the
    whole run, objects in the order given), its oriented points drawn with seed ``seed + k`` for placement k.

    Returns
    -------
    dict
        ``rows`` (object, placement, success, first failing stage and reason, free-hand judge verdict,
        reached vs requested, arm-link contacts, seconds) and ``summary`` (per object and overall).
    """
    from voxgrasp.sim.pick import PickSimConfig

    rng = np.random.default_rng(seed)
    map_path = cfg.map or example_room_path()
    rows = []
    for name in objects:
        for k, pose in enumerate(random_placements(map_path, placements, rng, near=cfg.object_pose)):
            if progress:
                progress(f"{name} placement {k}: ({pose[0]:.2f}, {pose[1]:.2f}, yaw {pose[3]:.2f})")
            row = {"object": name, "placement": k, "object_pose": [round(v, 4) for v in pose]}
            try:
                out = run_pick(dataclasses.replace(cfg, object=name, seed=seed + k, object_pose=pose),
                               sim_config=PickSimConfig(render=False))
                r = out.report
                bad = [st for st in r["stages"] if not st["success"]]
                row.update(success=bool(r["success"]), failed_stage=bad[0]["name"] if bad else "",
                           reason=bad[0]["reason"] if bad else "", free_hand_judge=r.get("free_hand_judge"),
                           reached_vs_requested=r.get("reached_vs_requested"),
                           arm_link_contacts=len(r.get("sim_contacts_of_arm_links", [])),
                           seconds=r["timings_s"]["total"])
            except VoxgraspError as exc:
                row.update(success=False, failed_stage="plan", reason=exc.reason, free_hand_judge=None,
                           reached_vs_requested=None, arm_link_contacts=0, seconds=None)
            rows.append(row)
    summary = {}
    for name in list(objects) + ["all"]:
        rs = [r for r in rows if name == "all" or r["object"] == name]
        summary[name] = {"picks": len(rs), "success": sum(r["success"] for r in rs),
                         "free_hand_held": sum(r["free_hand_judge"] == "success" for r in rs),
                         "arm_link_contacts": sum(r["arm_link_contacts"] for r in rs)}
    done = [r["reached_vs_requested"] for r in rows if r.get("reached_vs_requested")]
    summary["all"]["success_rate"] = summary["all"]["success"] / max(1, summary["all"]["picks"])
    summary["all"]["max_reached_vs_requested"] = {"position_m": max((d["position_m"] for d in done), default=None),
                                                  "angle_rad": max((d["angle_rad"] for d in done), default=None)}
    return {"seed": seed, "placements": placements, "map": cfg.map or "the shipped room (voxgrasp/data/maps/room.yaml)",
            "configuration": cfg.plan.to_dict(),
            "rows": rows, "summary": summary}


def evaluation_markdown(ev: dict) -> str:
    """The evaluation as a Markdown table (per pick, then per object)."""
    a = ev["summary"].get("all")
    total = "" if a is None else (f": {a['success']} of {a['picks']} picks carried and placed "
                                  f"({100 * a['success'] / max(1, a['picks']):.1f} %), {a['arm_link_contacts']} arm-link contacts")
    lines = [f"Pick-and-carry, {ev['placements']} seeded placements per object (seed {ev['seed']}), map {ev['map']}{total}", "",
             "| object | placement (x, y, yaw) | pick and carry | failed stage: reason | free-hand judge | contacts |",
             "|---|---|---|---|---|---:|"]
    for r in ev["rows"]:
        x, y, _, yaw = r["object_pose"]
        lines.append(f"| {r['object']} | ({x:.2f}, {y:.2f}, {yaw:.2f}) | {'success' if r['success'] else 'failed'} | "
                     f"{(r['failed_stage'] + ': ' + r['reason']) if r['failed_stage'] else ''} | "
                     f"{r['free_hand_judge'] or ''} | {r['arm_link_contacts']} |")
    lines += ["", "| object | picks | pick and carry | free-hand judge held | arm-link contacts |", "|---|---:|---:|---:|---:|"]
    for name, v in ev["summary"].items():
        lines.append(f"| {name} | {v['picks']} | {v['success']} | {v['free_hand_held']} | {v['arm_link_contacts']} |")
    return "\n".join(lines) + "\n"
