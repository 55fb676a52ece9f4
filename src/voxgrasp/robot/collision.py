"""The arm's links as capsules, checked against the desk, the walls, the object's voxel model, the base and each other.

Capsules (segment + radius) between consecutive joint origins of the chain,
as FK places them (:func:`link_capsules`).  For the Katana 6M180 the segment
lengths are the reference sheet's (``shared/reference/katana-6m180.md``: base
height 0.2015, link 2 0.19, link 3 0.139, link 4 0.1523 m; the gripper body
from the wrist roll towards the tool frame); the sheet gives no link
thicknesses, so the radii are this project's estimates of the housings,
erring on the generous side, and are parameters (:class:`CapsuleConfig`):

========== ======================================== ========
capsule    segment                                  radius
========== ======================================== ========
column     arm base (+ its radius) → joint 2         0.070 m
upper_arm  joint 2 → joint 3 (0.19 m)               0.045 m
forearm    joint 3 → joint 4 (0.139 m)              0.040 m
wrist      joint 4 → joint 5 (0.1523 m)             0.035 m
gripper    joint 5 → 0.055 m along the approach     0.035 m
========== ======================================== ========

The gripper's palm and fingers themselves are the hand of
:mod:`voxgrasp.core.hand`, checked against the object and the desk by the grasp
search and by :mod:`voxgrasp.robot.reached`; the gripper capsule's end cap
reaches the palm's back face (0.1505 − 0.030 − 0.030 − 0.035 = 0.055 m for
the paper's hand on the Katana).

The environment (:class:`Environment`, world frame of the search, z = 0 the desk
top): the desk as boxes, the walls as a map's occupied cells extruded from the
floor to ``wall_height`` (capsules are tested in plan view against the cells:
sampled along their segment every quarter radius, each sample's distance to
the occupied squares bounded from below by a distance transform on 1 cm
cells less one cell diagonal, and compared with the radius grown by half the
sampling step, so the test is conservative by at most about 2 cm), the object's solid voxel
centres (a voxel is hit when its centre lies within the radius plus half a
voxel of the segment), the mobile base's body (its footprint from the floor to
the arm's mount), and the links among themselves (pairs that are not
neighbours in the chain).  A contact is reported as ``(link, other)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["CapsuleConfig", "Capsule", "Environment", "link_capsules", "arm_contacts", "segment_distance",
           "segment_box_distance", "desk_under", "environment", "hand_contacts", "held_contacts", "held_hits"]


@dataclass(frozen=True)
class CapsuleConfig:
    """Radii of the arm's link capsules (m), and how far the gripper capsule reaches towards the tool.

    Attributes
    ----------
    radii : tuple of float
        One per link from the arm's base: column, upper arm, forearm, wrist, gripper (a URDF with more or
        fewer joints repeats the last).
    gripper_end : float
        Distance from the last joint's origin along the tool's approach axis where the gripper capsule's
        segment ends (its end cap then reaches the palm's back face), m.
    """

    radii: tuple = (0.070, 0.045, 0.040, 0.035, 0.035)
    gripper_end: float = 0.055

    def __post_init__(self) -> None:
        object.__setattr__(self, "radii", tuple(float(r) for r in self.radii))
        if not self.radii or min(self.radii) <= 0 or not all(map(math.isfinite, self.radii)):
            raise VoxgraspError("link capsule radii must be positive lengths in metres")
        if not self.gripper_end >= 0:
            raise VoxgraspError("gripper_end must be a non-negative length in metres")


@dataclass(frozen=True, eq=False)
class Capsule:
    """A segment ``a``–``b`` (world, m) swept by a ball of ``radius``; ``index`` counts from the arm's base."""

    name: str
    a: np.ndarray
    b: np.ndarray
    radius: float
    index: int


_NAMES = ("column", "upper_arm", "forearm", "wrist", "gripper")


def link_capsules(robot, q: np.ndarray, config: CapsuleConfig = CapsuleConfig()) -> list:
    """The arm's capsules at joint configuration ``q`` (world frame of the robot model).

    The column starts one radius above the arm's base link (it stands on the base or the desk) and ends at
    the second joint; then one capsule per link between joint origins; the last from the last joint along
    the tool's approach axis to ``gripper_end``.
    """
    import pinocchio as pin

    pin.framesForwardKinematics(robot.model, robot.data, np.asarray(q, dtype=np.float64))
    first = robot.n_base + 1
    last = robot.model.njoints - 1
    mount = robot.mount_pose(np.asarray(q)[:3]) if robot.n_base else np.eye(4)
    origins = [robot.data.oMi[j].translation.copy() for j in range(first, last + 1)]
    # joints at one place (the Katana's pan and first lift) give no segment: merge them
    pts = [origins[0]]
    for p in origins[1:]:
        if np.linalg.norm(p - pts[-1]) > 1e-6:
            pts.append(p)
    tool = robot.data.oMf[robot.tool_id]
    approach = (tool.homogeneous @ robot.hand2tool)[:3, 0]
    radii = config.radii
    rad = lambda i: radii[min(i, len(radii) - 1)]  # noqa: E731
    base_pt = mount[:3, 3] + mount[:3, 2] * rad(0)
    caps = [Capsule(_NAMES[0], base_pt, pts[0], rad(0), 0)]
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:]), start=1):
        caps.append(Capsule(_NAMES[i] if i < len(_NAMES) - 1 else f"link{i}", a, b, rad(i), i))
    end = pts[-1] + approach * config.gripper_end
    k = len(caps)
    caps.append(Capsule("gripper", pts[-1], end, rad(max(k, len(radii) - 1)), k))
    return caps


def segment_distance(p1, q1, p2, q2) -> float:
    """Shortest distance between segments p1–q1 and p2–q2 (3-D, m).

    The smaller of the four end-to-segment distances and, when the lines are not parallel and their closest
    points lie inside both segments, the distance between those: exact for parallel, nearly parallel and
    zero-length segments alike (the shortest distance involves an end unless it is between interiors).
    """
    p1, q1, p2, q2 = (np.asarray(x, dtype=np.float64) for x in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = float(d1 @ d1), float(d2 @ d2)

    def to_segment(p, o, d, dd):
        s = 0.0 if dd == 0.0 else min(max(float((p - o) @ d) / dd, 0.0), 1.0)
        return float(np.linalg.norm(p - (o + s * d)))

    best = min(to_segment(p1, p2, d2, e), to_segment(q1, p2, d2, e), to_segment(p2, p1, d1, a), to_segment(q2, p1, d1, a))
    if a > 0.0 and e > 0.0:
        b, c, f = float(d1 @ d2), float(d1 @ r), float(d2 @ r)
        den = a * e - b * b
        if den > 1e-12 * a * e:
            s, t = (b * f - c * e) / den, (a * f - b * c) / den
            if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
                best = min(best, float(np.linalg.norm((p1 + s * d1) - (p2 + t * d2))))
    return best


def _point_box_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.linalg.norm(d, axis=-1)


def segment_box_distance(a: np.ndarray, b: np.ndarray, lo, hi, *, step: float = 0.005) -> float:
    """Distance from segment a–b to the axis-aligned box [lo, hi] (m): the smallest over samples every ``step``,
    less half a step (so that it never exceeds the true distance)."""
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = a + t * (b - a)
    spacing = float(np.linalg.norm(b - a)) / (n - 1)
    return max(0.0, float(_point_box_distance(pts, np.asarray(lo, float), np.asarray(hi, float)).min()) - 0.5 * spacing)


@dataclass(frozen=True, eq=False)
class Environment:
    """What the arm must not touch, in the search's world frame (z = 0 the desk top).

    Attributes
    ----------
    desks : list of (lo, hi)
        Axis-aligned boxes (each a pair of 3-vectors, m).
    walls : OccupancyMap or None
        Occupied cells extruded from ``floor_z`` to ``wall_height`` (the desk's own cells left out).
    floor_z : float
        The floor, m (``-desk_height``).
    wall_height : float
        Top of the walls above the floor, m.
    object_points : ndarray (K, 3)
        The object's solid voxel centres in the world, m.
    voxel_size : float
    base_footprint : Footprint or None
        The mobile base's outline; its body fills it from the floor up to ``base_top`` in the base frame.
    base_top : float
        Top of the base body in the base frame (z), m (the arm's mount height).
    """

    desks: list = field(default_factory=list)
    walls: object = None
    floor_z: float = -0.75
    wall_height: float = 1.5
    object_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    voxel_size: float = 0.005
    base_footprint: object = None
    base_top: float = 0.0
    wall_distance: tuple | None = None

    def __post_init__(self) -> None:
        if self.walls is not None and self.wall_distance is None:
            from scipy.ndimage import distance_transform_edt

            from voxgrasp.robot.footprint import refine_map

            fine = refine_map(self.walls, 0.01)
            res = fine.resolution
            # a lower bound of the distance from any point of a cell to the occupied squares
            d = distance_transform_edt(~fine.occupied) * res - math.sqrt(2) * res if fine.occupied.any() \
                else np.full(fine.shape, np.inf)
            object.__setattr__(self, "wall_distance", (fine, np.maximum(d, 0.0)))


def _wall_hit(wall_distance, cap: Capsule, floor_z: float, top: float) -> bool:
    fine, dist = wall_distance
    step = 0.25 * cap.radius
    n = max(2, int(math.ceil(np.linalg.norm(cap.b - cap.a) / step)) + 1)
    pts = cap.a + np.linspace(0.0, 1.0, n)[:, None] * (cap.b - cap.a)
    pts = pts[(pts[:, 2] - cap.radius < top) & (pts[:, 2] + cap.radius > floor_z)]
    if not len(pts):
        return False
    rc = fine.cell(pts[:, :2])
    inside = fine.inside(rc)
    if not inside.all():
        return True  # off the map: unknown space
    return bool((dist[rc[:, 0], rc[:, 1]] < cap.radius + 0.5 * step).any())


def held_contacts(points: np.ndarray, env: Environment, *, ignore: np.ndarray | None = None) -> list:
    """What a held object's solid voxel centres (K, 3; world, m) run into: ``"desk"``, ``"wall"``, ``"floor"``.

    A centre counts when it is more than half a voxel inside a desk box, below the floor, or over an occupied
    wall cell (or off the map) below the walls' top: the centres lie up to half a voxel inside the object's
    surface, so an object resting on the desk (its lowest centres half a voxel above the top) does not count.
    ``ignore`` (K,) leaves centres out: those a noisy model already puts inside the desk where it was grasped
    (:func:`held_hits` there), so that only what the motion adds counts.
    """
    hit = held_hits(points, env)
    keep = slice(None) if ignore is None else ~np.asarray(ignore, dtype=bool)
    return [name for name in ("desk", "floor", "wall") if hit[name][keep].any()]


def held_hits(points: np.ndarray, env: Environment) -> dict:
    """Per centre (K,) bool masks of :func:`held_contacts`: ``{"desk": ..., "floor": ..., "wall": ...}``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    h = 0.5 * env.voxel_size
    desk = np.zeros(len(pts), dtype=bool)
    for lo, hi in env.desks:
        lo, hi = np.asarray(lo, dtype=np.float64) + h, np.asarray(hi, dtype=np.float64) - h
        desk |= ((pts > lo) & (pts < hi)).all(axis=1)
    wall = np.zeros(len(pts), dtype=bool)
    if env.walls is not None and len(pts):
        low = pts[:, 2] < env.floor_z + env.wall_height
        rc = env.walls.cell(pts[low, :2])
        inside = env.walls.inside(rc)
        occupied = np.ones(len(rc), dtype=bool)
        occupied[inside] = env.walls.occupied[rc[inside, 0], rc[inside, 1]]
        wall[low] = occupied
    return {"desk": desk, "floor": pts[:, 2] < env.floor_z - h, "wall": wall}


def arm_contacts(robot, q: np.ndarray, env: Environment, config: CapsuleConfig = CapsuleConfig(), *,
                 object_links: tuple | None = None) -> list:
    """Contacts of the arm's capsules at ``q`` with the environment and with each other.

    Parameters
    ----------
    robot : Robot
    q : ndarray (nq,)
    env : Environment
    config : CapsuleConfig
    object_links : tuple of str, optional
        Links checked against the object's voxels (default all of them).

    Returns
    -------
    list of (str, str)
        ``(link, other)``: other is ``"desk"``, ``"wall"``, ``"object"``, ``"base"`` or another link's name.
    """
    caps = link_capsules(robot, q, config)
    out = []
    pts = env.object_points
    for cap in caps:
        for lo, hi in env.desks:
            if segment_box_distance(cap.a, cap.b, lo, hi) < cap.radius:
                out.append((cap.name, "desk"))
                break
        if env.walls is not None and _wall_hit(env.wall_distance, cap, env.floor_z, env.floor_z + env.wall_height):
            out.append((cap.name, "wall"))
        if len(pts) and (object_links is None or cap.name in object_links):
            d = cap.b - cap.a
            L2 = float(d @ d)
            t = np.clip(((pts - cap.a) @ d) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(pts))
            dist = np.linalg.norm(pts - (cap.a + t[:, None] * d), axis=1)
            if (dist < cap.radius + 0.5 * env.voxel_size).any():
                out.append((cap.name, "object"))
    if robot.n_base and env.base_footprint is not None:
        # the base body: its footprint from the floor up to base_top, in the base frame
        base = np.asarray(q)[:3]
        c, s = math.cos(base[2]), math.sin(base[2])
        fp = env.base_footprint
        for cap in caps[1:]:  # the column stands on it
            n = max(2, int(math.ceil(np.linalg.norm(cap.b - cap.a) / 0.005)) + 1)
            pts_ = np.linspace(0, 1, n)[:, None] * (cap.b - cap.a) + cap.a
            grow = cap.radius + 0.5 * float(np.linalg.norm(cap.b - cap.a)) / (n - 1)
            rel = pts_[:, :2] - base[:2]
            u = c * rel[:, 0] + s * rel[:, 1]
            v = -s * rel[:, 0] + c * rel[:, 1]
            low = pts_[:, 2] - grow < env.base_top
            if fp.shape == "disc":
                inside = np.hypot(u, v) < fp.radius + grow
            else:
                inside = (np.abs(u) < fp.length / 2 + grow) & (np.abs(v) < fp.width / 2 + grow)
            if (low & inside).any():
                out.append((cap.name, "base"))
    for i in range(len(caps)):
        for j in range(i + 2, len(caps)):
            ci, cj = caps[i], caps[j]
            if segment_distance(ci.a, ci.b, cj.a, cj.b) < ci.radius + cj.radius:
                out.append((ci.name, cj.name))
    return out


def desk_under(grid, xy) -> tuple[np.ndarray, np.ndarray]:
    """The desk the object stands on: the map's connected occupied region under ``xy``.

    Returns
    -------
    rect : ndarray (4,)
        xmin, xmax, ymin, ymax of its cells' squares, m.
    cells : ndarray of bool (H, W)
        Its cells.

    Raises
    ------
    VoxgraspError
        No occupied cell under ``xy`` (the object does not stand on anything the map knows).
    """
    from scipy.ndimage import label

    rc = grid.cell(np.asarray(xy, dtype=np.float64))
    if not grid.inside(rc) or not grid.occupied[rc[0], rc[1]]:
        raise VoxgraspError(f"no desk on the map under the object at ({xy[0]:.2f}, {xy[1]:.2f}): "
                            "the cell there is free")
    lab, _ = label(grid.occupied)
    cells = lab == lab[rc[0], rc[1]]
    rows, cols = np.nonzero(cells)
    x0, y0 = grid.origin
    res = grid.resolution
    return np.array([x0 + cols.min() * res, x0 + (cols.max() + 1) * res,
                     y0 + rows.min() * res, y0 + (rows.max() + 1) * res]), cells


def environment(grid, obj2world: np.ndarray, *, desk_height: float, wall_height: float = 1.5,
                object_points: np.ndarray | None = None, voxel_size: float = 0.005, base_footprint=None,
                base_top: float = 0.0) -> Environment:
    """The arm's environment from a map: the desk under the object (a box from the floor to z = 0, the
    search's desk-top frame) and the other occupied cells as walls.

    Parameters
    ----------
    grid : OccupancyMap or None
        None: only a desk slab 2 m wide under the object (no walls).
    obj2world : ndarray (4, 4)
    desk_height : float
        Height of the desk top above the floor, m.
    object_points : ndarray (K, 3), optional
        The object's solid voxel centres in the object frame (moved to the world here).
    """
    from voxgrasp.robot.base_motion import OccupancyMap

    o = obj2world[:3, 3]
    floor = -float(desk_height)
    if grid is None:
        desks = [(np.array([o[0] - 1.0, o[1] - 1.0, floor]), np.array([o[0] + 1.0, o[1] + 1.0, 0.0]))]
        walls = None
    else:
        rect, cells = desk_under(grid, o[:2])
        desks = [(np.array([rect[0], rect[2], floor]), np.array([rect[1], rect[3], 0.0]))]
        walls = OccupancyMap(grid.occupied & ~cells, grid.resolution, grid.origin)
    pts = np.zeros((0, 3)) if object_points is None else \
        np.asarray(object_points, dtype=np.float64) @ obj2world[:3, :3].T + o
    return Environment(desks, walls, floor, float(wall_height), pts, float(voxel_size), base_footprint, float(base_top))


def hand_contacts(hand2world: np.ndarray, opening: float, hand, env: Environment) -> list:
    """Contacts of the open jaw (palm and both fingers as boxes, :mod:`voxgrasp.core.hand`) at ``hand2world``.

    Parameters
    ----------
    hand2world : ndarray (4, 4)
    opening : float
        Distance between the pads, m.
    hand : HandConfig
    env : Environment
        Its object points (a point strictly inside a box is a contact) and desks (a box corner below a desk's
        top inside its rectangle is a contact).

    Returns
    -------
    list of (str, str)
        ``("finger1" | "finger2" | "palm", "object" | "desk")``.
    """
    L, W, T = hand.pad_length, hand.pad_width, hand.finger_thickness
    h = 0.5 * opening
    ph = hand.max_opening / 2 + T
    boxes = {
        "finger1": ([-L / 2, -h - T, -W / 2], [L / 2, -h, W / 2]),
        "finger2": ([-L / 2, h, -W / 2], [L / 2, h + T, W / 2]),
        "palm": ([-L / 2 - hand.palm_depth, -ph, -hand.palm_width / 2], [-L / 2, ph, hand.palm_width / 2]),
    }
    R, o = hand2world[:3, :3], hand2world[:3, 3]
    out = []
    pts = env.object_points
    q = (pts - o) @ R if len(pts) else pts
    for name, (lo, hi) in boxes.items():
        lo, hi = np.asarray(lo), np.asarray(hi)
        if len(q) and np.all((q > lo) & (q < hi), axis=1).any():
            out.append((name, "object"))
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) @ R.T + o
        for dlo, dhi in env.desks:
            inside = np.all((corners > np.asarray(dlo)) & (corners < np.asarray(dhi)), axis=1)
            if inside.any():
                out.append((name, "desk"))
                break
    return out
