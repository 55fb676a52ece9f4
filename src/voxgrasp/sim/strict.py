"""The strict judge: a swept collision check of the hand's real geometry, a close that always ends, a sweep of μ and mass.

Where :class:`voxgrasp.sim.judge.Judge` checks contact only at the pre-grasp pose and the table only
at the grasp pose, squeezes for a fixed time and gives every object one mass and one friction, a
strict trial (defaults in :class:`StrictConfig`) asks what a real jaw gripper would meet:

1. **Swept collision.**  The hand's boxes — the planner's own (:func:`voxgrasp.core.hand.hand_boxes`:
   two fingers ``pad_length`` × ``finger_thickness`` × ``pad_width`` outside the pads, the palm
   behind them) — are placed at every pose along the straight approach from the pre-grasp pose
   (``approach_distance`` back, fingers opened by the grasp's clearance) to the grasp pose, at steps
   of at most ``step`` (1 mm).  At each pose the signed distance of every hand box to every convex
   part of the object and to the table is measured (MuJoCo ``mj_geomDistance``).  More than
   ``penetration`` (0.2 mm) of overlap fails the grasp: at the first pose ``start_collision``, with
   the table ``table_collision``, with the object ``object_collision``.  The smallest distances to
   the desk and to the object along the way are reported (:attr:`StrictResult.min_desk_m`,
   :attr:`StrictResult.min_object_m`).
2. **Close until something stops it.**  Physics starts at the grasp pose (the sweep proved the way
   in clear).  The servo targets move towards fully closed at the gripper's ``close_speed``; once
   both pads touch the object the target jumps to fully closed, so each pad presses with the
   gripper's force cap, and the close ends after ``settle_time`` of both pads touching.  It also
   ends when the fingers meet (``closed_empty``).  No fixed window: the only limit is a ceiling of
   three full strokes' time plus a second, reported as ``close_stalled`` if ever reached.
3. **Lift, hold, shake** as the project's judge, but the lift is smooth (half a cosine: 2.0 m/s² at most
   for 10 cm in 0.5 s, where a ramp's jump in speed jerks the object) and the shake is harder: a horizontal circle of
   ``shake_amplitude`` at ``shake_frequency`` for ``shake_time`` (two turns, same peak acceleration
   as today's one turn: 2.4 m/s²), then a vertical oscillation of the same amplitude and frequency
   for ``vertical_time``.
4. **Sweep.**  Steps 2–3 are repeated for every friction coefficient in ``frictions`` and every
   mass in ``masses`` (or the object's own published mass, :class:`StrictJudge` ``mass=``).  A swept
   mass is no more than the object could weigh: its collision volume (the sum of its convex parts'
   volumes, which cover the mesh) times ``max_density`` (7850 kg/m³, steel); a heavier one is replaced
   by that bound.  Without it a 19 cm³ toy-airplane part was judged at 0.6 kg, 31 g/cm³, denser than any
   metal, and its grasps failed only there.  A grasp succeeds only if it holds in every condition;
   :attr:`StrictResult.held` keeps each verdict.

The squeeze comes from the gripper (:data:`GRIPPERS`; see :class:`Gripper` for where its numbers
come from).  The MJCF model is the project judge's (:func:`voxgrasp.sim.judge.build_model_xml`), so
both judges share the hand frame and the contact settings; mass and friction are changed in the
compiled model between conditions (inertia scaled with the mass: uniform density).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.hand import HandConfig
from voxgrasp.sim.convex import ConvexParts
from voxgrasp.sim.judge import TrialConfig, build_model_xml, check_pose

__all__ = ["Gripper", "GRIPPERS", "StrictConfig", "StrictResult", "StrictJudge", "STRICT_FAIL_REASONS"]

STRICT_FAIL_REASONS = {
    "success": "held after lift and shake in every friction and mass condition",
    "too_wide": "the grasp is wider than the hand's maximum opening",
    "start_collision": "the hand at the pre-grasp pose overlaps the object or the table by more than the tolerance",
    "table_collision": "the hand reaches into the table on the way from the pre-grasp pose to the grasp pose",
    "object_collision": "the hand (palm or finger backs) reaches into the object on the way in",
    "closed_empty": "the fingers met without both pads on the object",
    "close_stalled": "the close neither reached the object with both pads nor met (a ceiling of three strokes' time)",
    "not_lifted": "the object was not lifted (never held, or it fell back to the table)",
    "slipped": "the object is still between the pads and off the table, but its centre of mass rose less than "
               "lift_height - slip_tolerance",
    "dropped": "the object was lifted but lost during the shake",
}


@dataclass(frozen=True)
class Gripper:
    """What a jaw gripper's mechanism gives the judge.

    Attributes
    ----------
    squeeze_force : float
        Force of each pad on the object once closed, N.
    close_speed : float
        Speed of each finger while closing, m/s.
    source : str
        Where the numbers come from.
    """

    squeeze_force: float = 10.0
    close_speed: float = 0.1
    source: str = "assumption: the project judge's 10 N per pad; the paper gives no force or speed"

    def __post_init__(self) -> None:
        if not (self.squeeze_force > 0 and self.close_speed > 0):
            raise VoxgraspError("a gripper's squeeze force (N) and closing speed (m/s) must be positive")


#: Named grippers.  No public source found states the Katana 6M180 gripper's force: the Katana
#: manual is not public, and the only number in its ROS description (uos/katana_driver,
#: ``katana_description/urdf/katana_300_6m180.urdf.xacro``) is an effort limit of 0.5 N·m on each
#: finger joint, which its authors say was "measured experimentally from the maximum effort the
#: Gazebo controller uses", not a hardware rating.  In that description the finger joints sit
#: 0.066 m beyond the wrist-roll link (0.0323 + 0.034) and the fingertips about 0.12 m beyond it
#: (``/work/shared/reference/katana-6m180.md``), so a finger is about 0.054 m long: 0.5 N·m there
#: would be about 9 N at the tip, and the URDF's finger velocity limit (0.72 rad/s) about 0.04 m/s.
#: Both presets therefore use the documented assumption of the project's judge, 10 N per pad (it
#: holds 0.6 kg at μ 0.5 by Coulomb, m g / (2 μ) = 5.9 N, with a margin for the shake); the
#: Katana closes at the 0.04 m/s so derived, the paper's hand (no speed given) at 0.1 m/s.
GRIPPERS: dict[str, Gripper] = {
    "paper": Gripper(10.0, 0.1, "assumption: the project judge's 10 N per pad; the paper gives no force or speed"),
    "katana": Gripper(10.0, 0.04, "assumption: no public source states the Katana 6M180 gripper force (see GRIPPERS); the ROS "
                                  "description's finger effort limit 0.5 N·m (Gazebo-measured) at a 0.054 m finger is ~9 N; "
                                  "speed from its finger velocity limit 0.72 rad/s at 0.054 m"),
}


@dataclass(frozen=True)
class StrictConfig:
    """Parameters of a strict trial.

    Attributes
    ----------
    gripper : Gripper
        Squeeze force and closing speed (default ``GRIPPERS["paper"]``).
    frictions : tuple of float
        Sliding friction coefficients swept (default 0.5, 0.75, 1.0).
    masses : tuple of float
        Object masses swept, kg (default 0.1, 0.3, 0.6), unless the judge is given the object's mass.
    max_density : float or None
        Densest material a swept object may be made of, kg/m³ (default 7850, steel: the densest YCB object
        with a published mass, the adjustable wrench, is 5970 kg/m³ by its convex parts' volume).  Each swept
        mass is at most this times the object's collision volume (the sum of its convex parts' volumes, at
        least the mesh's), so no condition is an object that cannot exist.  ``None``: no bound.  A published
        mass (:class:`StrictJudge` ``mass=``) is measured and never bounded.
    step : float
        Largest step of the swept collision check, m (default 0.001).
    penetration : float
        Largest overlap allowed between the hand and the object or table, m (default 0.0002).
    settle_time : float
        How long both pads must touch before the close ends, s.
    lift_height, lift_time, hold_time : float
        m, s, s (0.10, 0.5, 0.2).
    shake_amplitude, shake_frequency, shake_time, vertical_time : float
        Circle radius (m), Hz, duration of the horizontal circle and of the vertical oscillation (s):
        0.015 m, 2 Hz, 1.0 s, 0.5 s.
    slip_tolerance : float
        How much less than ``lift_height`` the object may rise and still count as held, m (0.01).
    torsional_friction, timestep : float
        As :class:`voxgrasp.sim.judge.TrialConfig`.
    """

    gripper: Gripper = field(default_factory=lambda: GRIPPERS["paper"])
    frictions: tuple = (0.5, 0.75, 1.0)
    masses: tuple = (0.1, 0.3, 0.6)
    max_density: float | None = 7850.0
    step: float = 0.001
    penetration: float = 0.0002
    settle_time: float = 0.1
    lift_height: float = 0.10
    lift_time: float = 0.5
    hold_time: float = 0.2
    shake_amplitude: float = 0.015
    shake_frequency: float = 2.0
    shake_time: float = 1.0
    vertical_time: float = 0.5
    slip_tolerance: float = 0.01
    torsional_friction: float = 0.005
    timestep: float = 0.002

    def max_holdable_mass(self) -> float:
        """The heaviest object any grasp can hold in every condition, kg: two pads pressing with the gripper's
        force and the lowest friction hold at most ``2 μ_min F`` along the pads, against gravity plus the peak
        vertical acceleration of the lift (half a cosine) and of the vertical shake (a necessary condition: a
        heavier object slips in some condition whatever the grasp; torques make the real limit lower)."""
        lift = np.pi**2 * self.lift_height / (2 * self.lift_time**2)
        shake = (2 * np.pi * self.shake_frequency) ** 2 * self.shake_amplitude
        return 2 * min(self.frictions) * self.gripper.squeeze_force / (9.81 + max(lift, shake))

    def __post_init__(self) -> None:
        if not self.frictions or not all(f > 0 for f in self.frictions):
            raise VoxgraspError("the strict judge needs at least one positive friction coefficient")
        if not self.masses or not all(m > 0 for m in self.masses):
            raise VoxgraspError("the strict judge needs at least one positive mass, in kg")
        if self.max_density is not None and not self.max_density > 0:
            raise VoxgraspError(f"the densest material must be a positive density in kg/m³ (or None), got {self.max_density!r}")
        if not (0 < self.step <= 0.005):
            raise VoxgraspError(f"the swept check's step must be in (0, 5 mm], got {self.step!r} m")
        if not (self.penetration >= 0 and self.timestep > 0 and self.lift_height > 0):
            raise VoxgraspError("penetration must be non-negative, timestep and lift height positive")


@dataclass(frozen=True)
class StrictResult:
    """Outcome of one strict trial.

    Attributes
    ----------
    success : bool
        Held in every (friction, mass) condition.
    reason : str
        A key of ``STRICT_FAIL_REASONS``: the geometric failure, or the first failing condition's.
    held : dict
        ``{(friction, mass_kg): bool}`` for every condition simulated (empty after a geometric failure).
    reasons : dict
        ``{(friction, mass_kg): reason}``.
    min_desk_m, min_object_m : float
        Smallest signed distance of the hand's boxes to the table and to the object along the approach, m
        (negative: overlap; ``inf`` beyond 1 cm).
    lift : float
        Centre-of-mass rise of the last condition simulated, m.
    seconds : float
    """

    success: bool
    reason: str
    held: dict
    reasons: dict
    min_desk_m: float
    min_object_m: float
    lift: float
    seconds: float

    @property
    def held_fraction(self) -> float:
        """Share of the conditions in which the grasp held (0 after a geometric failure)."""
        return sum(self.held.values()) / len(self.held) if self.held else 0.0


class StrictJudge:
    """Strict trials of grasps on one object; the MuJoCo model is compiled once.

    Parameters
    ----------
    parts : ConvexParts
        The object's collision geometry in its resting pose (table top z = 0).
    hand : HandConfig
    config : StrictConfig
    mass : float, optional
        The object's own mass, kg (e.g. from :func:`voxgrasp.eval.masses.ycb_mass`): replaces the sweep
        of ``config.masses``.

    Attributes
    ----------
    masses : tuple of float
        The masses judged, kg: ``(mass,)``, or ``config.masses`` each bounded by :attr:`mass_bound` (repeats dropped).
    mass_bound : float or None
        The heaviest the object could be, kg (``config.max_density`` times its convex parts' volume; ``None``
        when unbounded or the mass is given).
    """

    def __init__(self, parts: ConvexParts, hand: HandConfig = HandConfig(), config: StrictConfig = StrictConfig(),
                 mass: float | None = None) -> None:
        import mujoco

        if mass is not None and not mass > 0:
            raise VoxgraspError(f"an object's mass must be positive, in kg, got {mass!r}")
        self._mj = mujoco
        self.parts, self.hand, self.config = parts, hand, config
        self.mass_bound = None if mass is not None or config.max_density is None else config.max_density * parts.volume()
        if mass is not None:
            self.masses = (float(mass),)
        else:  # each swept mass at most what the object could weigh; repeats (several above the bound) once
            bounded = [float(m) if self.mass_bound is None else min(float(m), self.mass_bound) for m in config.masses]
            self.masses = tuple(dict.fromkeys(bounded))
        self._base = TrialConfig(mass=self.masses[0], friction=config.frictions[0], squeeze_force=config.gripper.squeeze_force,
                                 torsional_friction=config.torsional_friction, timestep=config.timestep)
        self.model = mujoco.MjModel.from_xml_string(build_model_xml(parts, hand, self._base))
        self.data = mujoco.MjData(self.model)
        m = self.model
        gid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        jadr = lambda n: int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)])  # noqa: E731
        self._pads = {gid("pad1"), gid("pad2")}
        self._hand_geoms = [gid("pad1"), gid("pad2"), gid("palm")]
        self._table = gid("table")
        self._obj_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self._object_geoms = [i for i in range(m.ngeom) if m.geom_bodyid[i] == self._obj_body]
        self._f = [jadr("f1"), jadr("f2")]
        self._fv = [int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]) for n in ("f1", "f2")]
        self._hand_q = jadr("hand")
        self._mass0 = float(m.body_mass[self._obj_body])
        self._inertia0 = m.body_inertia[self._obj_body].copy()

    # -- geometry ---------------------------------------------------------------------------------------
    def _place(self, pos: np.ndarray, quat: np.ndarray, q_open: float) -> None:
        d = self.data
        d.qpos[self._hand_q: self._hand_q + 3] = pos
        d.qpos[self._hand_q + 3: self._hand_q + 7] = quat
        for a in self._f:
            d.qpos[a] = q_open

    def _distances(self) -> tuple[float, float]:
        """Smallest signed distance of the hand's geoms to the table and to the object (``inf`` beyond 1 cm)."""
        mj, m, d = self._mj, self.model, self.data
        mj.mj_kinematics(m, d)
        # queried to 11 mm, reported to 10 mm: mj_geomDistance returns its cut-off (or just under) when farther
        desk = min(mj.mj_geomDistance(m, d, g, self._table, 0.011, None) for g in self._hand_geoms)
        obj = min(mj.mj_geomDistance(m, d, g, o, 0.011, None) for g in self._hand_geoms for o in self._object_geoms)
        return (float(desk) if desk < 0.01 else np.inf), (float(obj) if obj < 0.01 else np.inf)

    def sweep(self, hand2obj: np.ndarray, opening: float) -> tuple[str | None, float, float]:
        """The swept collision check: the failure reason (``None`` if clear) and the smallest distances to desk and object, m.

        Parameters
        ----------
        hand2obj : ndarray (4, 4)
            The grasp pose.
        opening : float
            The distance between the pads on the way in, m.
        """
        mj, hand, cfg = self._mj, self.hand, self.config
        T = check_pose(hand2obj)
        R, p = T[:3, :3], T[:3, 3]
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, np.ascontiguousarray(R).ravel())
        q_open = (hand.max_opening - opening) / 2
        n = max(1, int(np.ceil(hand.approach_distance / cfg.step)))
        mj.mj_resetData(self.model, self.data)  # the object back at rest (a previous trial moved it)
        lo_desk = lo_obj = np.inf
        for i, back in enumerate(np.linspace(hand.approach_distance, 0.0, n + 1)):
            self._place(p - back * R[:, 0], quat, q_open)
            desk, obj = self._distances()
            lo_desk, lo_obj = min(lo_desk, desk), min(lo_obj, obj)
            if min(desk, obj) < -cfg.penetration:
                return ("start_collision" if i == 0 else "table_collision" if desk < -cfg.penetration else "object_collision"), lo_desk, lo_obj
        return None, lo_desk, lo_obj

    # -- physics ----------------------------------------------------------------------------------------
    def _set_condition(self, friction: float, mass: float) -> None:
        m = self.model
        m.geom_friction[:, 0] = friction
        m.body_mass[self._obj_body] = mass
        m.body_inertia[self._obj_body] = self._inertia0 * (mass / self._mass0)
        self._mj.mj_setConst(m, self.data)

    def _pads_and_table(self) -> tuple[bool, bool]:
        d = self.data
        touching, on_table = set(), False
        objs = set(self._object_geoms)
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if pair & objs:
                touching |= pair & self._pads
                on_table = on_table or self._table in pair
        return touching == self._pads, on_table

    def _com_z(self) -> float:
        self._mj.mj_kinematics(self.model, self.data)
        return float(self.data.xipos[self._obj_body, 2])

    def _simulate(self, T: np.ndarray, q_open: float) -> tuple[str, float]:
        """One condition: close, lift, hold, shake; the reason and the lift, m."""
        mj, m, d, cfg, hand = self._mj, self.model, self.data, self.config, self.hand
        mj.mj_resetData(m, d)
        R, p = T[:3, :3], T[:3, 3]
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, np.ascontiguousarray(R).ravel())
        self._place(p, quat, q_open)
        d.mocap_pos[0], d.mocap_quat[0] = p, quat
        d.ctrl[:] = q_open
        mj.mj_forward(m, d)
        z0 = self._com_z()
        dt = cfg.timestep
        steps = lambda s: max(1, int(round(s / dt)))  # noqa: E731
        closed = hand.max_opening / 2
        # close: until both pads have touched for settle_time, or the fingers meet
        target, touching_for, outcome = q_open, 0, "close_stalled"
        for _ in range(steps(3 * closed / cfg.gripper.close_speed + 1.0)):
            both, _ = self._pads_and_table()
            target = closed if both else min(closed, target + cfg.gripper.close_speed * dt)
            d.ctrl[:] = target
            mj.mj_step(m, d)
            touching_for = touching_for + 1 if both else 0
            if touching_for >= steps(cfg.settle_time):
                outcome = "closed"
                break
            if min(d.qpos[a] for a in self._f) >= closed - 1e-4:
                outcome = "closed_empty"
                break
        if outcome != "closed":
            return outcome, 0.0
        # lift and hold
        n = steps(cfg.lift_time)
        for i in range(n):  # a smooth rise (half a cosine): no jump in velocity, peak acceleration h π² / (2 t²)
            d.mocap_pos[0] = p + [0.0, 0.0, cfg.lift_height * (1 - np.cos(np.pi * (i + 1) / n)) / 2]
            mj.mj_step(m, d)
        top = p + np.array([0.0, 0.0, cfg.lift_height])
        for _ in range(steps(cfg.hold_time)):
            mj.mj_step(m, d)
        lifted = self._com_z() - z0
        if lifted < cfg.lift_height - cfg.slip_tolerance:
            pads, on_table = self._pads_and_table()
            return ("slipped" if pads and not on_table else "not_lifted"), lifted
        # shake: a horizontal circle, then up and down
        w, A = 2 * np.pi * cfg.shake_frequency, cfg.shake_amplitude
        for i in range(steps(cfg.shake_time)):
            t = (i + 1) * dt
            d.mocap_pos[0] = top + A * np.array([np.sin(w * t), 1 - np.cos(w * t), 0.0])
            mj.mj_step(m, d)
        for i in range(steps(cfg.vertical_time)):
            t = (i + 1) * dt
            d.mocap_pos[0] = top + A * np.array([0.0, 0.0, np.sin(w * t)])
            mj.mj_step(m, d)
        d.mocap_pos[0] = top
        for _ in range(steps(0.1)):
            mj.mj_step(m, d)
        lifted = self._com_z() - z0
        pads, on_table = self._pads_and_table()
        if lifted >= cfg.lift_height - cfg.slip_tolerance and pads:
            return "success", lifted
        return ("slipped" if pads and not on_table else "dropped"), lifted

    def trial(self, hand2obj: np.ndarray, width: float | None = None, clearance: float | None = None) -> StrictResult:
        """Judge one grasp strictly.

        Parameters
        ----------
        hand2obj : ndarray, shape (4, 4)
            The grasp pose in the object frame (hand frame of :mod:`voxgrasp.core.hand`).
        width : float, optional
            The planned opening, m (``None``: fully open).
        clearance : float, optional
            How far each finger opens beyond ``width`` on the way in, m (``None``: the hand's ``approach_clearance``).
        """
        t0 = time.perf_counter()
        hand = self.hand
        T = check_pose(hand2obj)
        if clearance is not None and not clearance >= 0:
            raise VoxgraspError(f"the approach clearance must be a non-negative length in metres, got {clearance!r}")
        if width is not None and width > hand.max_opening + 1e-9:
            return StrictResult(False, "too_wide", {}, {}, np.inf, np.inf, 0.0, time.perf_counter() - t0)
        c = hand.approach_clearance if clearance is None else float(clearance)
        opening = hand.max_opening if width is None else min(width + 2 * c, hand.max_opening)
        why, desk, obj = self.sweep(T, opening)
        if why is not None:
            return StrictResult(False, why, {}, {}, desk, obj, 0.0, time.perf_counter() - t0)
        q_open = (hand.max_opening - opening) / 2
        held, reasons, lift = {}, {}, 0.0
        for mu in self.config.frictions:
            for mass in self.masses:
                self._set_condition(mu, mass)
                reason, lift = self._simulate(T, q_open)
                held[(mu, mass)], reasons[(mu, mass)] = reason == "success", reason
        first = next((r for r in reasons.values() if r != "success"), "success")
        return StrictResult(first == "success", first, held, reasons, desk, obj, lift, time.perf_counter() - t0)
