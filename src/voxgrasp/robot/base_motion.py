"""F4, the amount of robot motion (paper §IV.F), on an occupancy map; and the candidate base poses η.

The map is in the ROS ``map_server`` format: a YAML file naming an image
(PGM/PNG) with ``resolution`` (m/cell), ``origin`` [x, y, yaw] (the world
pose of the lower-left pixel), ``negate``, ``occupied_thresh`` and
``free_thresh``.  A pixel is occupied when its occupancy p = (255 − v)/255
(or v/255 when negated) exceeds ``occupied_thresh``; unknown pixels (between
the thresholds) count as obstacles.  Image row 0 is the top of the map
(largest y).

Occupied cells are squares, not points.  The map is refined to cells of at
most ``max_cell`` (1.25 cm by default), and a refined cell is blocked when any
point in it lies nearer to an occupied square than the base's (circumscribed)
radius (:func:`voxgrasp.robot.footprint.blocked_cells`): a base centre anywhere in
a free cell keeps its whole footprint off the obstacles.  One
:class:`skimage.graph.MCP_Geometric` sweep from the start cell gives the travel
cost to every cell.  The path to a goal is the traceback of that sweep,
shortened by line-of-sight (string pulling, sampled every quarter refined cell)
on the blocked cells, so that on an empty map the path is the straight segment
and F4 is exactly the distance.  A goal pose must also keep the exact
footprint (disc or rectangle at its yaw) off every occupied square
(:func:`voxgrasp.robot.footprint.footprint_clear`).  F4 = path length (m) + ``yaw_weight`` · |Δyaw| (m/rad), ∞ when the
goal is unreachable or inside a grown obstacle.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.robot.footprint import Footprint, blocked_cells, check_map_scale, footprint_clear, refine_map

__all__ = ["OccupancyMap", "read_map", "empty_map", "CostField", "cost_field", "BaseConfig",
           "base_candidates", "flush_candidates", "write_map"]


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2-D occupancy grid.

    Attributes
    ----------
    occupied : ndarray of bool, shape (H, W)
        Row 0 at the *bottom* (smallest y) here: ``occupied[i, j]`` is the cell
        with centre ``origin + ((j + ½) r, (i + ½) r)``.
    resolution : float
        m per cell.
    origin : ndarray, shape (2,)
        World x, y of the lower-left corner of cell (0, 0), m.
    """

    occupied: np.ndarray
    resolution: float
    origin: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def cell(self, xy: np.ndarray) -> np.ndarray:
        """Integer (row, col) of world points (..., 2); may lie outside the grid."""
        xy = np.asarray(xy, dtype=np.float64)
        ij = np.floor((xy - self.origin) / self.resolution).astype(np.int64)
        return ij[..., ::-1]

    def inside(self, rc: np.ndarray) -> np.ndarray:
        rc = np.asarray(rc)
        return (rc[..., 0] >= 0) & (rc[..., 0] < self.shape[0]) & (rc[..., 1] >= 0) & (rc[..., 1] < self.shape[1])

    def centre(self, rc: np.ndarray) -> np.ndarray:
        """World x, y of cell centres (..., 2) from (row, col)."""
        rc = np.asarray(rc, dtype=np.float64)
        return self.origin + (rc[..., ::-1] + 0.5) * self.resolution

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax), m."""
        h, w = self.shape
        x0, y0 = self.origin
        return float(x0), float(x0 + w * self.resolution), float(y0), float(y0 + h * self.resolution)


def empty_map(xmin: float, xmax: float, ymin: float, ymax: float, resolution: float = 0.05) -> OccupancyMap:
    """A map with no obstacles over the given rectangle (m)."""
    w = int(math.ceil((xmax - xmin) / resolution))
    h = int(math.ceil((ymax - ymin) / resolution))
    return OccupancyMap(np.zeros((h, w), dtype=bool), float(resolution), np.array([xmin, ymin], dtype=np.float64))


def _parse_yaml(text: str, path) -> dict:
    import yaml

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise VoxgraspError(f"{path}: not a map_server YAML file ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise VoxgraspError(f"{path}: not a map_server YAML file (not a mapping)")
    return data


def read_map(path: str | os.PathLike) -> OccupancyMap:
    """Read a ROS map_server map (YAML + PGM/PNG image).

    Raises
    ------
    VoxgraspError
        Missing file, keys missing or malformed, unreadable image.
    """
    from voxgrasp.core.io import read_text

    path = Path(path)
    data = _parse_yaml(read_text(path, "map file"), path)
    for key in ("image", "resolution", "origin"):
        if key not in data:
            raise VoxgraspError(f"{path}: map YAML lacks '{key}'")
    try:
        res = float(data["resolution"])
        origin = [float(v) for v in data["origin"]]
        occ_t = float(data.get("occupied_thresh", 0.65))
        free_t = float(data.get("free_thresh", 0.196))
        negate = int(data.get("negate", 0))
    except (TypeError, ValueError):
        raise VoxgraspError(f"{path}: resolution, origin and thresholds must be numbers") from None
    if not (res > 0 and math.isfinite(res)) or len(origin) != 3:
        raise VoxgraspError(f"{path}: resolution must be positive and origin [x, y, yaw]")
    if not all(math.isfinite(v) for v in origin + [occ_t, free_t]):
        raise VoxgraspError(f"{path}: origin and thresholds must be finite numbers, got origin {origin}")
    if not all(abs(v) <= 1e6 for v in origin[:2]) or not 1e-4 <= res <= 100:
        raise VoxgraspError(f"{path}: origin beyond 1000 km, or a resolution outside 0.1 mm to 100 m a cell: not a map in metres")
    if abs(origin[2]) > 1e-9:
        raise VoxgraspError(f"{path}: a rotated map origin (yaw {origin[2]}) is not supported")
    img_path = Path(str(data["image"]))
    if not img_path.is_absolute():
        img_path = path.parent / img_path
    try:
        from PIL import Image

        from voxgrasp.core.settings import require_memory

        with Image.open(img_path) as im:
            # the decoded image, its float copy, the occupancy and the cost-field grids: about 40 bytes a pixel
            require_memory(40.0 * im.width * im.height, f"a {im.width} x {im.height} map image", "downsample the map")
            img = np.asarray(im.convert("L"), dtype=np.float64)
    except VoxgraspError:
        raise
    except FileNotFoundError:
        raise VoxgraspError(f"{path}: map image {img_path} not found") from None
    except Exception as exc:
        raise VoxgraspError(f"{path}: map image {img_path} unreadable ({exc})") from None
    p = img / 255.0 if negate else (255.0 - img) / 255.0
    occupied = p > free_t  # occupied, and unknown (between the thresholds), are obstacles for the base
    del occ_t
    occupied, res = _coarsen(occupied[::-1], res)
    return OccupancyMap(occupied, res, np.array(origin[:2]))


#: A map finer than this is coarsened (m a cell): the base's footprint is tens of centimetres.
FINEST_MAP_RESOLUTION = 0.01
#: A map of more cells is coarsened (the travel-cost sweep takes about 10 s per 4 million cells).
MAX_MAP_CELLS = 4_000_000


def _coarsen(occupied: np.ndarray, res: float) -> tuple[np.ndarray, float]:
    """Merge k x k cells (occupied if any is) so that the cells are at least 1 cm and at most 4 million.

    Conservative: an obstacle never shrinks; the map's origin (its lower-left corner) stays; cells added to
    fill the last block are outside the map and count as occupied.
    """
    h, w = occupied.shape
    k = max(1, math.ceil(FINEST_MAP_RESOLUTION / res - 1e-9), math.ceil(math.sqrt(h * w / MAX_MAP_CELLS) - 1e-9))
    if k == 1:
        return np.ascontiguousarray(occupied), res
    padded = np.ones((-(-h // k) * k, -(-w // k) * k), dtype=bool)
    padded[:h, :w] = occupied
    merged = padded.reshape(padded.shape[0] // k, k, padded.shape[1] // k, k).any(axis=(1, 3))
    return merged, res * k


def write_map(path: str | os.PathLike, grid: OccupancyMap) -> None:
    """Write a map as map_server YAML + PGM (the image beside it, same stem)."""
    from PIL import Image

    path = Path(path)
    img = np.where(grid.occupied[::-1], 0, 254).astype(np.uint8)
    Image.fromarray(img).save(path.with_suffix(".pgm"))
    x0, y0 = grid.origin
    path.write_text(f"image: {path.with_suffix('.pgm').name}\nresolution: {grid.resolution}\n"
                    f"origin: [{x0}, {y0}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")


@dataclass(frozen=True, eq=False)
class CostField:
    """Travel costs from the start over a map whose obstacles are grown by the base radius.

    Attributes
    ----------
    grid : OccupancyMap
        The map refined to cells of at most ``max_cell`` (what ``blocked`` and ``cost`` are on).
    blocked : ndarray of bool (H, W)
        Cells the base centre may not enter (some point of them nearer an obstacle than the footprint's
        circumradius).
    cost : ndarray (H, W)
        Path cost from the start cell, m (inf where unreachable).
    start : ndarray (3,)
        Start pose (x, y, yaw).
    yaw_weight : float
        m per rad of base turning added to F4.
    """

    grid: OccupancyMap
    blocked: np.ndarray
    cost: np.ndarray
    start: np.ndarray
    yaw_weight: float
    _mcp: object
    source: OccupancyMap | None = None
    footprint: Footprint = Footprint()

    def f4(self, goals: np.ndarray) -> np.ndarray:
        """Cheap F4 for many base poses (N, 3): the 8-connected grid cost (≥ the shortened path length)."""
        goals = np.atleast_2d(goals)
        rc = self.grid.cell(goals[:, :2])
        ok = self.grid.inside(rc)
        out = np.full(len(goals), np.inf)
        r, c = rc[ok, 0], rc[ok, 1]
        out[ok] = np.where(self.blocked[r, c], np.inf, self.cost[r, c])
        if self.source is not None:
            fin = np.flatnonzero(np.isfinite(out))
            out[fin[~footprint_clear(self.source, goals[fin], self.footprint)]] = np.inf
        dyaw = np.abs((goals[:, 2] - self.start[2] + np.pi) % (2 * np.pi) - np.pi)
        return out + self.yaw_weight * dyaw

    def path(self, goal: np.ndarray) -> np.ndarray | None:
        """The base path (K, 2) from the start to ``goal`` (x, y[, yaw]), shortened; None if unreachable."""
        rc = self.grid.cell(np.asarray(goal[:2]))
        if not self.grid.inside(rc) or self.blocked[rc[0], rc[1]] or not np.isfinite(self.cost[rc[0], rc[1]]):
            return None
        if self.source is not None and len(goal) > 2 and not footprint_clear(self.source, np.asarray(goal)[None],
                                                                              self.footprint)[0]:
            return None
        cells = np.array(self._mcp.traceback((int(rc[0]), int(rc[1]))), dtype=np.int64)
        pts = self.grid.centre(cells)
        pts[0] = self.start[:2]
        pts[-1] = goal[:2]
        return _string_pull(pts, self.blocked, self.grid)

    def path_f4(self, goal: np.ndarray) -> tuple[float, np.ndarray | None]:
        """F4 of one base pose from its shortened path: (length + yaw term, path)."""
        p = self.path(goal)
        if p is None:
            return math.inf, None
        length = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        dyaw = abs((goal[2] - self.start[2] + math.pi) % (2 * math.pi) - math.pi) if len(goal) > 2 else 0.0
        return length + self.yaw_weight * dyaw, p


@numba.njit(cache=True)
def _visible_nb(ax, ay, bx, by, blocked, x0, y0, res):
    """No blocked cell on the segment a→b (world metres), sampled every quarter cell."""
    h, w = blocked.shape
    n = max(2, int(np.ceil(np.hypot(bx - ax, by - ay) / (0.25 * res))) + 1)
    for k in range(n):
        t = k / (n - 1)
        c = int(np.floor((ax + t * (bx - ax) - x0) / res))
        r = int(np.floor((ay + t * (by - ay) - y0) / res))
        if r < 0 or r >= h or c < 0 or c >= w or blocked[r, c]:
            return False
    return True


@numba.njit(cache=True)
def _string_pull_nb(pts, blocked, x0, y0, res):
    """Indices of the points kept by line-of-sight shortening (two passes)."""
    n = pts.shape[0]
    keep = [0]
    i = 0
    while i < n - 1:  # first pass: from each kept point, go along the path while the next is in sight
        j = i + 1
        while j + 1 < n and _visible_nb(pts[i, 0], pts[i, 1], pts[j + 1, 0], pts[j + 1, 1], blocked, x0, y0, res):
            j += 1
        keep.append(j)
        i = j
    out = [keep[0]]
    i = 0
    m = len(keep)
    while i < m - 1:  # second pass over the few left: from each, the farthest in sight
        j = m - 1
        while j > i + 1 and not _visible_nb(pts[keep[i], 0], pts[keep[i], 1], pts[keep[j], 0], pts[keep[j], 1],
                                            blocked, x0, y0, res):
            j -= 1
        out.append(keep[j])
        i = j
    return np.array(out)


def _string_pull(pts: np.ndarray, blocked: np.ndarray, grid: OccupancyMap) -> np.ndarray:
    """Line-of-sight shortening of a grid path (K, 2) → (K', 2)."""
    idx = _string_pull_nb(np.ascontiguousarray(pts, dtype=np.float64), blocked, float(grid.origin[0]),
                          float(grid.origin[1]), float(grid.resolution))
    return pts[idx]


def cost_field(grid: OccupancyMap, start: np.ndarray, *, base_radius: float = 0.25, yaw_weight: float = 0.0,
               footprint: Footprint | None = None, max_cell: float = 0.0125, check_scale: bool = True) -> CostField:
    """Sweep travel costs from the start pose over ``grid``, keeping the base's footprint off its obstacles.

    Parameters
    ----------
    grid : OccupancyMap
    start : array-like (3,)
        Start pose x, y (m), yaw (rad).
    base_radius : float
        Radius of a disc footprint, m (when ``footprint`` is not given).
    yaw_weight : float
        m of F4 per rad of turning.
    footprint : Footprint, optional
        The base's outline; paths keep its circumscribed disc clear (it may turn anywhere), goals its exact shape.
    max_cell : float
        Largest refined cell, m.
    check_scale : bool
        Refuse a map whose scale contradicts the footprint (:func:`voxgrasp.robot.footprint.check_map_scale`).

    Raises
    ------
    VoxgraspError
        The start lies outside the map or where the footprint meets an obstacle; the map's scale is implausible.
    """
    from skimage.graph import MCP_Geometric

    start = np.asarray(start, dtype=np.float64)
    if start.shape != (3,) or not np.isfinite(start).all():
        raise VoxgraspError("start pose must be three finite numbers x, y, yaw")
    fp = Footprint("disc", float(base_radius)) if footprint is None else footprint
    if check_scale:
        check_map_scale(grid, fp)
    source = grid
    grid = refine_map(grid, max_cell)
    blocked = blocked_cells(grid, fp.circumradius)
    rc = grid.cell(start[:2])
    if not grid.inside(rc):
        raise VoxgraspError(f"start pose ({start[0]:.2f}, {start[1]:.2f}) is outside the map {grid.extent()}")
    if blocked[rc[0], rc[1]]:
        what = "an obstacle" if grid.occupied[rc[0], rc[1]] else \
            f"an obstacle grown by the {fp.circumradius:g} m base radius"
        raise VoxgraspError(f"start pose ({start[0]:.2f}, {start[1]:.2f}) is inside {what}")
    costs = np.where(blocked, np.inf, 1.0)
    # 8-connected sweep (grid costs up to ~8 % above the straight distance); paths are then shortened
    mcp = MCP_Geometric(costs, fully_connected=True)
    cum, _ = mcp.find_costs([(int(rc[0]), int(rc[1]))])
    cum = np.where(np.isfinite(cum), cum * grid.resolution, np.inf)
    return CostField(grid, blocked, cum, start, float(yaw_weight), mcp, source, fp)


@dataclass(frozen=True)
class BaseConfig:
    """Candidate base poses η around the object, and the base itself.

    Attributes
    ----------
    radii : tuple of float
        Horizontal distances of the arm's shoulder (its first joint) from the object, m.  ``()``
        (default): every ``radius_step`` from ``min_radius`` out to the arm's reach (the search knows the robot).
    n_angles : int
        Directions around the object per radius.
    base_radius : float
        Radius of a disc footprint, m.
    yaw_weight : float
        m of F4 per rad of base turning.
    yaw_offsets : tuple of float
        Base yaws tried per shoulder position, rad, relative to facing the object (or the grasp, for the
        poses behind a grasp's approach): the shoulder stays where it is and the base turns about it.
    footprint_shape : {"disc", "rectangle"}
    base_length, base_width : float
        A rectangle footprint's size along the base's x and y axes, m.
    min_radius, radius_step : float
        The automatic radii, m.
    flush : bool
        Also the poses with the shoulder as near as the footprint allows along each direction
        (:func:`flush_candidates`), each its own ring: 6–9 times the IK solves; the pick turns it on when no
        grasp is reachable without.
    """

    radii: tuple = ()
    n_angles: int = 24
    base_radius: float = 0.25
    yaw_weight: float = 0.0
    yaw_offsets: tuple = (0.0, math.pi / 4, -math.pi / 4, math.pi / 2, -math.pi / 2)
    footprint_shape: str = "disc"
    base_length: float = 0.5
    base_width: float = 0.4
    min_radius: float = 0.15
    radius_step: float = 0.1
    flush: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "radii", tuple(float(r) for r in self.radii))
        object.__setattr__(self, "yaw_offsets", tuple(float(r) for r in self.yaw_offsets))
        if (self.radii and min(self.radii) <= 0) or self.n_angles < 1 or self.base_radius < 0:
            raise VoxgraspError("base radii must be positive, n_angles >= 1, base_radius >= 0")
        if not self.yaw_offsets or not all(map(math.isfinite, self.yaw_offsets)):
            raise VoxgraspError("base yaw_offsets must be one or more finite angles (rad)")
        if not (self.min_radius > 0 and self.radius_step > 0):
            raise VoxgraspError("base min_radius and radius_step must be positive (m)")
        self.footprint()  # validates the shape and sizes

    def footprint(self) -> Footprint:
        """The base's :class:`~voxgrasp.robot.footprint.Footprint`."""
        return Footprint(self.footprint_shape, self.base_radius, self.base_length, self.base_width)

    def ring_radii(self, reach: float = 0.4) -> tuple:
        """The shoulder radii: ``radii``, or every ``radius_step`` from ``min_radius`` up to ``reach`` (m)."""
        if self.radii:
            return self.radii
        n = max(1, int(math.floor((reach - self.min_radius) / self.radius_step + 1e-9)) + 1)
        return tuple(round(self.min_radius + k * self.radius_step, 12) for k in range(n))


def base_candidates(obj_xy: np.ndarray, config: BaseConfig, *, shoulder_offset: np.ndarray = np.zeros(2),
                    reach: float = 0.4, approaches: np.ndarray | None = None, groups: bool = False):
    """Base poses η (N, 3): the shoulder on rings around the object, the base turned about it.

    Parameters
    ----------
    obj_xy : array-like (2,)
        Object position (or the grasp centres' mean) in the world, m.
    config : BaseConfig
    shoulder_offset : array-like (2,)
        The arm's first joint in the base frame (x forward, y left), m: the
        rings are of the shoulder, so the base stands behind it.
    reach : float
        The arm's reach, m (the automatic radii go up to it).
    approaches : ndarray (G, 4), optional
        Per grasp: its centre x, y (m) and its approach direction's horizontal part ax, ay.  Each grasp
        whose approach is not near vertical adds shoulders straight behind it at every radius, so the
        approach lies in the arm's vertical plane (the Katana's joints 2-4 are parallel).
    groups : bool
        Also return each pose's radius index (poses at one radius form a ring).

    Returns
    -------
    ndarray (N, 3), and with ``groups`` ndarray of int (N,)
        Yaw ``config.yaw_offsets[j]`` from facing the object (or the grasp).
    """
    obj_xy = np.asarray(obj_xy, dtype=np.float64)
    off = np.asarray(shoulder_offset, dtype=np.float64)
    out, ring = [], []

    def add(shoulder, facing, i):
        for dy in config.yaw_offsets:
            yaw = (facing + dy + math.pi) % (2 * math.pi) - math.pi
            c, s = math.cos(yaw), math.sin(yaw)
            base = shoulder - np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
            out.append((base[0], base[1], yaw))
            ring.append(i)

    radii = config.ring_radii(reach)
    for i, r in enumerate(radii):
        for k in range(config.n_angles):
            th = 2 * math.pi * k / config.n_angles
            d = np.array([math.cos(th), math.sin(th)])
            add(obj_xy + r * d, math.atan2(-d[1], -d[0]), i)
    if approaches is not None:
        for cx, cy, ax, ay in np.asarray(approaches, dtype=np.float64).reshape(-1, 4):
            h = math.hypot(ax, ay)
            if h < math.sin(math.radians(10.0)):
                continue  # near vertical: the rings around the object serve it
            u = np.array([ax, ay]) / h
            for i, r in enumerate(radii):
                add(np.array([cx, cy]) - r * u, math.atan2(u[1], u[0]), i)
    etas = np.array(out)
    return (etas, np.array(ring, dtype=np.int64)) if groups else etas


def flush_candidates(obj_xy: np.ndarray, config: BaseConfig, field: "CostField", *,
                     shoulder_offset: np.ndarray = np.zeros(2), reach: float = 0.4,
                     approaches: np.ndarray | None = None, step: float = 0.01):
    """Base poses η (N, 3) with the shoulder as near the object (or a grasp) as the footprint allows.

    Along each direction of :func:`base_candidates` (the ``n_angles`` around the object, and straight behind
    each grasp's horizontal approach) and at each of its yaws, the shoulder moves out from ``min_radius`` in
    steps of ``step`` up to ``reach``; where the first poses are blocked (the footprint meets an obstacle, such
    as the desk the object stands on) the first clear and reachable one (``field.f4`` finite) is kept.  The
    fixed rings of :func:`base_candidates` land on such a pose only by chance, and for an arm whose reach over
    the obstacle is short it may be the only pose from which the grasp can be taken.

    Returns
    -------
    ndarray (N, 3), ndarray of int (N,)
        The poses and their direction's index (the yaws of one direction share it).
    """
    obj_xy = np.asarray(obj_xy, dtype=np.float64)
    off = np.asarray(shoulder_offset, dtype=np.float64)
    dirs = [(obj_xy, np.array([math.cos(t), math.sin(t)]))
            for t in 2 * math.pi * np.arange(config.n_angles) / config.n_angles]
    for cx, cy, ax, ay in (np.zeros((0, 4)) if approaches is None else np.asarray(approaches, float).reshape(-1, 4)):
        h = math.hypot(ax, ay)
        if h >= math.sin(math.radians(10.0)):  # as in base_candidates: near vertical approaches use the rings
            dirs.append((np.array([cx, cy]), -np.array([ax, ay]) / h))
    radii = np.arange(config.min_radius, reach + 1e-9, step)
    if not dirs or not len(radii):
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    c = np.array([d[0] for d in dirs])[:, None, None, :]
    u = np.array([d[1] for d in dirs])
    yaw = (np.arctan2(-u[:, 1], -u[:, 0])[:, None] + np.asarray(config.yaw_offsets)[None, :] + math.pi) \
        % (2 * math.pi) - math.pi                                                    # (P, Y)
    shoulder = c + radii[None, None, :, None] * u[:, None, None, :]                  # (P, 1, K, 2)
    cs, sn = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    base = shoulder - np.stack([cs * off[0] - sn * off[1], sn * off[0] + cs * off[1]], axis=-1)  # (P, Y, K, 2)
    P, Y, K = base.shape[:3]
    poses = np.concatenate([base, np.broadcast_to(yaw[:, :, None, None], (P, Y, K, 1))], axis=-1)
    clear = np.isfinite(field.f4(poses.reshape(-1, 3))).reshape(P, Y, K)
    first = clear.argmax(axis=2)
    keep = clear.any(axis=2) & (first > 0)
    p_idx, y_idx = np.nonzero(keep)
    return poses[p_idx, y_idx, first[p_idx, y_idx]], p_idx.astype(np.int64)


def example_room() -> OccupancyMap:
    """The shipped example environment (``data/maps/room.yaml``), as built.

    A 6 × 5 m room at 5 cm cells with walls; a desk 1.0 × 0.5 m at
    x ∈ [3.6, 4.6], y ∈ [2.25, 2.75] (the object stands on it at (4.1, 2.5));
    a partition wall at x ∈ [2.5, 2.7] from the north wall down to y = 1.5,
    between the start (1.0, 4.0) and the desk: going round it makes the desk's
    south side nearer than its north side, which is nearer as the crow flies.
    """
    res = 0.05
    grid = np.zeros((100, 120), dtype=bool)  # rows: y from 0 to 5 m, cols: x from 0 to 6 m

    def box(x0, x1, y0, y1):
        grid[int(round(y0 / res)):int(round(y1 / res)), int(round(x0 / res)):int(round(x1 / res))] = True

    box(0, 6, 0, 0.1)
    box(0, 6, 4.9, 5)
    box(0, 0.1, 0, 5)
    box(5.9, 6, 0, 5)
    box(3.6, 4.6, 2.25, 2.75)   # desk
    box(2.5, 2.7, 1.5, 5)       # partition
    return OccupancyMap(grid, res, np.array([0.0, 0.0]))


#: Where the example room expects things: the robot's start pose and the object on the desk.
EXAMPLE_ROOM_START = (1.0, 4.0, 0.0)
EXAMPLE_ROOM_OBJECT = (4.1, 2.5, 0.0, 0.0)


def example_room_path() -> str:
    """Path of the shipped ``room.yaml``."""
    from importlib import resources

    return str(resources.files("voxgrasp") / "data" / "maps" / "room.yaml")
