"""Pick and carry in MuJoCo: the arm on its mobile base executes a planned pick (:mod:`voxgrasp.sim.pick_world`).

No body is welded to a mocap target: every motion comes from joint servos
following the planned joint trajectory (:class:`Segment`), sampled at the
trajectory's times and interpolated linearly at each physics step.

A run plays the segments in order; after each *stage* (one or more segments)
it checks the stage's outcome (:data:`STAGE_CHECKS`) and stops at the first
failure.  Contacts of the arm's links, palm or base with anything but the
object (and of anything with the walls) are collected with the stage and time
they began.  A picture strip (MuJoCo offscreen rendering, ``MUJOCO_GL=egl`` or
``osmesa``) shows the world at the end of each stage.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.sim.pick_world import PickSimConfig, PickWorld, build_pick_xml

__all__ = ["Segment", "StageResult", "PickRun", "run_pick_sim", "STAGE_CHECKS", "PickWorld", "PickSimConfig"]

#: What each stage must achieve.
STAGE_CHECKS = {
    "drive": "the base reaches the grasp's base pose (2 cm, 0.05 rad) touching nothing",
    "reach": "the hand reaches the pre-grasp pose (1 cm) with no arm contact",
    "approach": "the hand reaches the grasp pose (1 cm) with no arm contact",
    "close": "both pads touch the object",
    "lift": "the object rose at least lift_height - slip_tolerance, between both pads",
    "carry": "the object stays between both pads, off the desk, as the arm goes to its carry configuration and the base drives to the drop-off",
    "place": "the object rests on the desk within 3 cm of the drop-off, tilted less than 15 degrees, the hand away",
}


@dataclass(frozen=True, eq=False)
class Segment:
    """A piece of joint trajectory to play.

    Attributes
    ----------
    name : str
        The stage it belongs to (a key of :data:`STAGE_CHECKS`); consecutive segments of one stage are
        checked together at the last one's end.
    t : ndarray (N,)
        s from the segment's start.
    q : ndarray (N, 3 + n_arm)
        Base x, y, yaw and the arm's joints.
    grip : str
        "open" (fingers at ``opening``), "close" (closing at ``close_speed`` to the force cap) or "hold".
    opening : float
        Jaw opening for "open", m.
    hand_target : ndarray (4, 4) or None
        The planned hand pose at the segment's end (world), checked by "reach" and "approach".
    """

    name: str
    t: np.ndarray
    q: np.ndarray
    grip: str = "hold"
    opening: float = 0.08
    hand_target: np.ndarray | None = None


@dataclass(frozen=True)
class StageResult:
    """Outcome of one stage: success, a one-line reason, and its simulated time span (s)."""

    name: str
    success: bool
    reason: str
    t0: float
    t1: float


@dataclass(frozen=True, eq=False)
class PickRun:
    """What a run did.

    Attributes
    ----------
    stages : list of StageResult
        Up to and including the first failure.
    contacts : list of dict
        Contacts of arm links, palm or base with anything but the object: geoms, stage, time.
    frames : list of (str, ndarray (H, W, 3) uint8)
        The world at the end of each stage.
    object_pose : ndarray (4, 4)
        The object at the end.
    seconds : float
        Wall time.
    sim_time : float
        Simulated time, s.
    """

    stages: list
    contacts: list
    frames: list
    object_pose: np.ndarray
    seconds: float
    sim_time: float

    @property
    def success(self) -> bool:
        return bool(self.stages) and all(s.success for s in self.stages) and self.stages[-1].name == "place"


class _Sim:
    """The compiled world and the bookkeeping of one run."""

    def __init__(self, world: PickWorld, config: PickSimConfig) -> None:
        import mujoco

        self.mj = mujoco
        xml, self.arm_joints = build_pick_xml(world, config)
        self.m = mujoco.MjModel.from_xml_string(xml)
        self.d = mujoco.MjData(self.m)
        m = self.m
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i) or ""  # noqa: E731
        self.geom_names = [name(mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom)]
        self.obj = {i for i, n in enumerate(self.geom_names) if n.startswith("obj")}
        self.pads = {self.geom_names.index("pad1"), self.geom_names.index("pad2")}
        self.robot_geoms = {i for i, n in enumerate(self.geom_names) if n.startswith("link:") or n in ("palm", "base")}
        self.support = {i for i, n in enumerate(self.geom_names) if n in ("desk", "floor")}
        self.walls = {i for i, n in enumerate(self.geom_names) if n.startswith("wall")}
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        self.qadr = np.array([m.jnt_qposadr[jid(n)] for n in ["base_x", "base_y", "base_yaw"] + self.arm_joints])
        self.fadr = [m.jnt_qposadr[jid(n)] for n in ("f1", "f2")]
        self.obj_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self.hand_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand")
        self.n_q = len(self.qadr)
        self.half_open = world.hand.max_opening / 2
        self.contacts: dict = {}
        self.t = 0.0
        self.config = config
        self.renderer = None

    def set_q(self, q: np.ndarray, opening: float) -> None:
        self.d.qpos[self.qadr] = q
        f = (2 * self.half_open - opening) / 2
        self.d.qpos[self.fadr] = f
        self.d.ctrl[: self.n_q] = q
        self.d.ctrl[self.n_q :] = f
        self.mj.mj_forward(self.m, self.d)

    def step(self, stage: str) -> None:
        self.mj.mj_step(self.m, self.d)
        self.t += self.m.opt.timestep
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            pair = {g1, g2}
            robot = pair & self.robot_geoms
            if (robot and not pair & self.obj) or (pair & self.walls and not pair <= self.walls):
                if c.dist < -1e-4:
                    key = tuple(sorted((self.geom_names[g1], self.geom_names[g2])))
                    if key not in self.contacts:
                        self.contacts[key] = {"geoms": list(key), "stage": stage, "t_s": round(self.t, 4),
                                              "depth_m": round(-float(c.dist), 6)}
                    else:
                        self.contacts[key]["depth_m"] = max(self.contacts[key]["depth_m"], round(-float(c.dist), 6))

    def touching(self) -> tuple[bool, bool]:
        """Both pads on the object; the object on the desk or floor."""
        pads, on = set(), False
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if pair & self.obj:
                pads |= pair & self.pads
                on = on or bool(pair & self.support)
        return pads == self.pads, on

    def hand_on_object(self) -> bool:
        """Whether a pad or the palm touches the object now."""
        palm = self.geom_names.index("palm")
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if pair & self.obj and pair & (self.pads | {palm}):
                return True
        return False

    def hand_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.d.site_xmat[self.hand_site].reshape(3, 3)
        T[:3, 3] = self.d.site_xpos[self.hand_site]
        return T

    def object_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.d.xmat[self.obj_body].reshape(3, 3)
        T[:3, 3] = self.d.xpos[self.obj_body]
        return T

    def com(self) -> np.ndarray:
        self.mj.mj_kinematics(self.m, self.d)
        return self.d.xipos[self.obj_body].copy()

    def stage_contacts(self, stage: str) -> list:
        return [c for c in self.contacts.values() if c["stage"] == stage]

    def frame(self, lookat: np.ndarray) -> np.ndarray:
        mj = self.mj
        if self.renderer is None:
            self.renderer = mj.Renderer(self.m, self.config.height, self.config.width)
            self.cam = mj.MjvCamera()
            self.cam.distance, self.cam.elevation = 2.0, -30.0
        self.cam.lookat[:] = lookat
        self.cam.azimuth = 180.0 + math.degrees(float(self.d.qpos[self.qadr[2]])) - 60.0
        self.renderer.update_scene(self.d, self.cam)
        return self.renderer.render().copy()


def _play(sim: _Sim, seg: Segment) -> None:
    dt = sim.m.opt.timestep
    n = max(1, int(round(float(seg.t[-1]) / dt)))
    n_hold = int(round(sim.config.hold_time / dt))
    f_target = float(sim.d.ctrl[sim.n_q])
    for k in range(1, n + n_hold + 1):
        tk = min(k * dt, float(seg.t[-1]))
        q = np.array([np.interp(tk, seg.t, seg.q[:, j]) for j in range(seg.q.shape[1])])
        sim.d.ctrl[: sim.n_q] = q
        if seg.grip == "open":
            f_target = max(0.0, (2 * sim.half_open - seg.opening) / 2)
        elif seg.grip == "close":
            f_target = min(sim.half_open, f_target + sim.config.close_speed * dt)
        sim.d.ctrl[sim.n_q :] = f_target
        sim.step(seg.name)


def _pose_gap(T: np.ndarray, U: np.ndarray) -> tuple[float, float]:
    d = float(np.linalg.norm(T[:3, 3] - U[:3, 3]))
    c = (float(np.trace(T[:3, :3].T @ U[:3, :3])) - 1) / 2
    return d, math.acos(min(1.0, max(-1.0, c)))


def run_pick_sim(world: PickWorld, segments: list, config: PickSimConfig = PickSimConfig()) -> PickRun:
    """Play a pick in the world and judge each stage.

    Parameters
    ----------
    world : PickWorld
    segments : list of Segment
        In order: "drive", "reach", "approach", "close", "lift", "carry" (one or more), "place" (one or more);
        the first sample of the first segment is where the robot starts.
    config : PickSimConfig

    Returns
    -------
    PickRun
    """
    if not segments:
        raise VoxgraspError("a pick needs at least one segment")
    t_wall = time.perf_counter()
    sim = _Sim(world, config)
    first = segments[0]
    sim.set_q(first.q[0], first.opening)
    for _ in range(int(round(config.settle_time / config.timestep))):
        sim.d.ctrl[: sim.n_q] = first.q[0]
        sim.step("settle")
    z0 = float(sim.com()[2])
    stages, frames = [], []
    groups: list = []
    for seg in segments:
        if groups and groups[-1][0] == seg.name:
            groups[-1][1].append(seg)
        else:
            groups.append((seg.name, [seg]))
    for name, segs in groups:
        t0 = sim.t
        for seg in segs:
            _play(sim, seg)
        last = segs[-1]
        ok, why = True, "ok"
        arm_hits = [c for c in sim.stage_contacts(name) if not set(c["geoms"]) & {"pad1", "pad2"}]
        pads, on_support = sim.touching()
        if name == "drive":
            e = np.abs(sim.d.qpos[sim.qadr[:3]] - last.q[-1, :3])
            e[2] = abs((e[2] + math.pi) % (2 * math.pi) - math.pi)
            if arm_hits:
                ok, why = False, "touched " + ", ".join("-".join(c["geoms"]) for c in arm_hits)
            elif max(e[0], e[1]) > 0.02 or e[2] > 0.05:
                ok, why = False, f"base {1000 * max(e[0], e[1]):.0f} mm, {e[2]:.3f} rad off its goal"
        elif name in ("reach", "approach"):
            gap = _pose_gap(sim.hand_pose(), last.hand_target) if last.hand_target is not None else (0.0, 0.0)
            if arm_hits:
                ok, why = False, "touched " + ", ".join("-".join(c["geoms"]) for c in arm_hits)
            elif gap[0] > 0.01:
                early = " (the hand touches the object before the approach)" if name == "reach" and sim.hand_on_object() else ""
                ok, why = False, f"the hand is {1000 * gap[0]:.1f} mm from the planned pose{early}"
            else:
                why = f"hand {1000 * gap[0]:.1f} mm, {gap[1]:.3f} rad from the planned pose"
        elif name == "close":
            if not pads:
                ok, why = False, "the pads do not both touch the object"
        elif name == "lift":
            rise = float(sim.com()[2]) - z0
            if not pads or rise < config.lift_height - config.slip_tolerance:
                ok, why = False, f"the object rose {1000 * rise:.0f} mm" + ("" if pads else ", not between both pads")
            else:
                why = f"the object rose {1000 * rise:.0f} mm"
        elif name == "carry":
            if not pads or on_support:
                ok, why = False, "the object was lost on the way" if not pads else "the object touches the desk or floor"
            elif arm_hits:
                ok, why = False, "touched " + ", ".join("-".join(c["geoms"]) for c in arm_hits)
        elif name == "place":
            T = sim.object_pose()
            tilt = math.degrees(math.acos(min(1.0, max(-1.0, float(T[2, 2] * world.obj2world[2, 2] + T[:2, 2] @ world.obj2world[:2, 2])))))
            drop = np.asarray(config.drop_off, dtype=np.float64) if len(config.drop_off) else world.obj2world[:2, 3]
            off = float(np.linalg.norm(sim.com()[:2] - (drop + (world.obj2world[:3, :3] @ world.parts.inertia(world.mass)[0])[:2])))
            if pads:
                ok, why = False, "the object is still between the pads"
            elif not on_support:
                ok, why = False, "the object is not on the desk"
            elif off > 0.03 or tilt > 15.0:
                ok, why = False, f"the object lies {1000 * off:.0f} mm from the drop-off, tilted {tilt:.0f} deg"
            else:
                why = f"the object lies {1000 * off:.0f} mm from the drop-off, tilted {tilt:.1f} deg"
        stages.append(StageResult(name, ok, why, round(t0, 4), round(sim.t, 4)))
        if config.render:
            look = sim.d.xpos[sim.obj_body].copy() if name != "drive" else sim.d.qpos[sim.qadr[:3]].copy()
            look[2] = world.desk_height
            try:
                frames.append((name, sim.frame(look)))
            except Exception as exc:  # no OpenGL context: the run stands without pictures
                frames.append((name, None))
                stages[-1] = StageResult(name, ok, why + f" (no picture: {str(exc).splitlines()[0][:80]})", stages[-1].t0, stages[-1].t1)
                config = PickSimConfig(**{**config.__dict__, "render": False})
        if not ok:
            break
    return PickRun(stages, list(sim.contacts.values()), frames, sim.object_pose(), time.perf_counter() - t_wall, sim.t)
