"""Settings: frozen dataclasses built from TOML tables, validated in one place.

:func:`build` turns a parsed TOML table into a configuration dataclass, checking every key and every value's
type against the dataclass's fields; :func:`check` then checks every numeric setting of it (and of the
dataclasses nested in it) for finiteness and against :data:`RANGES`, the one table of allowed ranges keyed by
``ClassName.field``.  :func:`read_toml` reads a file into such a dataclass, turning every failure into a one-line
:class:`~voxgrasp.core.errors.VoxgraspError` naming the file.  :func:`require_memory` is called before any large
allocation (voxel grids, mesh samples, maps) and refuses with the size it would need.

The table names classes as strings, so core holds the ranges of every layer's configuration without importing
it; a layer may add its own with :func:`register_ranges`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.io import read_text

__all__ = ["Range", "RANGES", "register_ranges", "build", "check", "check_value", "read_toml", "memory_limit", "require_memory",
           "format_bytes"]


@dataclass(frozen=True)
class Range:
    """The allowed values of one numeric setting.

    Attributes
    ----------
    lo, hi : float
        Bounds (``None``: unbounded on that side).
    unit : str
        Unit named in messages (``"m"``, ``"deg"``, ``""``).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    """

    lo: float | None
    hi: float | None
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, x: float) -> bool:
        """Whether ``x`` (finite) lies in the range."""
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        if self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi):
            return False
        return True

    def describe(self) -> str:
        """The range as text, e.g. ``(0, 1] m``."""
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        text = f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}{')' if self.hi_open or self.hi is None else ']'}"
        unit = _UNIT_WORDS.get(self.unit, self.unit)
        return f"{text} {unit}".rstrip()


_UNIT_WORDS = {"m": "metres", "deg": "degrees", "rad": "radians", "s": "seconds", "m2": "square metres", "kg": "kilograms",
               "N": "newtons", "px": "pixels", "m/s": "metres per second", "m, rad": "metres and radians"}


def _r(lo, hi, unit="", lo_open=False, hi_open=False) -> Range:
    return Range(lo, hi, unit, lo_open, hi_open)


_POS = dict(lo_open=True)
_SEED = _r(0, 2**63 - 1)

#: Allowed range of every numeric setting of every configuration dataclass, keyed by ``ClassName.field``.
#: A tuple-valued setting has the range of each of its elements.  The bounds are physical or practical
#: limits (a hand-held gripper, a desk, a room) wide enough for every use in the package and narrow enough
#: that no setting alone can make a run allocate terabytes or take hours.
RANGES: dict[str, Range] = {
    # core: the hand, the voxel model, the search, the objective
    "HandConfig.pad_length": _r(0, 1.0, "m", **_POS),
    "HandConfig.pad_width": _r(0, 1.0, "m", **_POS),
    "HandConfig.max_opening": _r(0, 1.0, "m", **_POS),
    "HandConfig.finger_thickness": _r(0, 0.1, "m"),
    "HandConfig.palm_depth": _r(0, 0.5, "m"),
    "HandConfig.palm_width": _r(0, 1.0, "m"),
    "HandConfig.approach_clearance": _r(0, 0.1, "m"),
    "HandConfig.approach_distance": _r(0, 0.5, "m"),
    "VoxelConfig.voxel_size": _r(0.0005, 0.1, "m"),
    "VoxelConfig.min_points": _r(1, 1_000_000),
    "VoxelConfig.close_gaps": _r(0, 10),
    "VoxelConfig.max_extent": _r(0, 10.0, "m", **_POS),
    "VoxelConfig.min_extent": _r(0, 1.0, "m"),
    "SearchConfig.rotation_step_deg": _r(1.0, 360.0, "deg"),
    "SearchConfig.contact_depth": _r(0, 10.0, "voxels", **_POS),
    "SearchConfig.normal_tolerance_deg": _r(0, 90.0, "deg", lo_open=True, hi_open=True),
    "SearchConfig.min_contact_area": _r(0, 1.0, "m2"),
    "SearchConfig.min_normal_consistency": _r(0, 1.0),
    "SearchConfig.support_z": _r(-10.0, 10.0, "m"),
    "SearchConfig.desk_clearance": _r(0, 0.1, "m", hi_open=True),
    "SearchConfig.surface_clearance": _r(0, 0.1, "m", hi_open=True),
    "SearchConfig.noise_margin": _r(0, 0.1, "m", hi_open=True),
    "SearchConfig.min_clearance": _r(0, 10.0, "voxels"),
    "SearchConfig.vertical_tolerance_deg": _r(0, 90.0, "deg"),
    "SearchConfig.axis_bin_deg": _r(0, 90.0, "deg"),
    "SearchConfig.pad_shifts": _r(0, 0.5, "m"),
    "SearchConfig.level_deg": _r(0, 90.0, "deg", hi_open=True),
    "ObjectiveConfig.w1": _r(0, 1e6),
    "ObjectiveConfig.w2": _r(0, 1e6),
    "ObjectiveConfig.w3": _r(0, 1e6),
    "ObjectiveConfig.w4": _r(0, 1e6),
    "ObjectiveConfig.w5": _r(0, 1e6),
    "ObjectiveConfig.s0_fraction": _r(0, 1.0, **_POS),
    "ObjectiveConfig.axis_scale": _r(0, 1.0, "m", **_POS),
    "ObjectiveConfig.w6": _r(0, 1e6),
    "ObjectiveConfig.density": _r(0, 30000.0, "kg/m³", **_POS),
    "ObjectiveConfig.friction": _r(0, 10.0, **_POS),
    "ObjectiveConfig.squeeze_force": _r(0, 1e4, "N", **_POS),
    "AntipodalConfig.top": _r(0, 100_000),
    # robot
    "RobotConfig.mount_xyz": _r(-10.0, 10.0, "m"),
    "RobotConfig.mount_yaw": _r(-2 * math.pi, 2 * math.pi, "rad"),
    "RobotConfig.hand2tool": _r(-10.0, 10.0),
    "RobotConfig.base_limit": _r(0, 1000.0, "m", **_POS),
    "RobotSearchConfig.mount_xyz": _r(-10.0, 10.0, "m"),
    "RobotSearchConfig.mount_yaw": _r(-2 * math.pi, 2 * math.pi, "rad"),
    "RobotSearchConfig.object_pose": _r(-1000.0, 1000.0, "m, rad"),
    "RobotSearchConfig.start": _r(-1000.0, 1000.0, "m, rad"),
    "RobotSearchConfig.prune": _r(1, 10_000),
    "RobotSearchConfig.rounds": _r(1, 100),
    "RobotSearchConfig.tries_per_ring": _r(1, 100),
    "RobotSearchConfig.reach_position_tolerance": _r(0, 1.0, "m", **_POS),
    "RobotSearchConfig.reach_angle_tolerance": _r(0, math.pi, "rad", **_POS),
    "RobotSearchConfig.desk_height": _r(0, 10.0, "m"),
    "IKConfig.position_tolerance": _r(0, 1.0, "m", **_POS),
    "IKConfig.orientation_tolerance": _r(0, math.pi, "rad", **_POS),
    "IKConfig.approx_position_tolerance": _r(0, 1.0, "m", **_POS),
    "IKConfig.approx_orientation_tolerance": _r(0, math.pi, "rad", **_POS),
    "IKConfig.orientation_weight": _r(0, 100.0),
    "IKConfig.damping": _r(0, 100.0),
    "IKConfig.max_iterations": _r(1, 10_000),
    "IKConfig.restarts": _r(0, 1000),
    "IKConfig.step_limit": _r(0, 10.0, "rad", **_POS),
    "BaseConfig.radii": _r(0, 10.0, "m", **_POS),
    "BaseConfig.n_angles": _r(1, 3600),
    "BaseConfig.base_radius": _r(0, 5.0, "m"),
    "BaseConfig.yaw_weight": _r(0, 1e6),
    "BaseConfig.yaw_offsets": _r(-2 * math.pi, 2 * math.pi, "rad"),
    "BaseConfig.base_length": _r(0, 10.0, "m"),
    "BaseConfig.base_width": _r(0, 10.0, "m"),
    "BaseConfig.min_radius": _r(0, 10.0, "m", **_POS),
    "BaseConfig.radius_step": _r(0, 10.0, "m", **_POS),
    # sim
    "TrialConfig.mass": _r(0, 100.0, "kg", **_POS),
    "TrialConfig.friction": _r(0, 10.0),
    "TrialConfig.torsional_friction": _r(0, 1.0),
    "TrialConfig.squeeze_force": _r(0, 10_000.0, "N"),
    "TrialConfig.close_speed": _r(0, 10.0, "m/s", **_POS),
    "TrialConfig.approach_time": _r(0, 60.0, "s"),
    "TrialConfig.close_time": _r(0, 60.0, "s"),
    "TrialConfig.lift_time": _r(0, 60.0, "s"),
    "TrialConfig.hold_time": _r(0, 60.0, "s"),
    "TrialConfig.shake_time": _r(0, 60.0, "s"),
    "TrialConfig.lift_height": _r(0, 2.0, "m"),
    "TrialConfig.shake_amplitude": _r(0, 1.0, "m"),
    "TrialConfig.shake_frequency": _r(0, 100.0, "Hz"),
    "TrialConfig.slip_tolerance": _r(0, 1.0, "m", **_POS),
    "TrialConfig.timestep": _r(1e-5, 0.05, "s"),
    "Gripper.squeeze_force": _r(0, 10_000.0, "N", **_POS),
    "Gripper.close_speed": _r(0, 10.0, "m/s", **_POS),
    "StrictConfig.frictions": _r(0, 10.0, **_POS),
    "StrictConfig.masses": _r(0, 100.0, "kg", **_POS),
    "StrictConfig.max_density": _r(0, 100_000.0, "kg/m³", **_POS),
    "StrictConfig.step": _r(1e-5, 0.001, "m"),
    "StrictConfig.penetration": _r(0, 0.01, "m"),
    "StrictConfig.settle_time": _r(0, 60.0, "s"),
    "StrictConfig.lift_height": _r(0, 2.0, "m"),
    "StrictConfig.lift_time": _r(0, 60.0, "s", **_POS),
    "StrictConfig.hold_time": _r(0, 60.0, "s"),
    "StrictConfig.shake_amplitude": _r(0, 1.0, "m"),
    "StrictConfig.shake_frequency": _r(0, 100.0, "Hz"),
    "StrictConfig.shake_time": _r(0, 60.0, "s"),
    "StrictConfig.vertical_time": _r(0, 60.0, "s"),
    "StrictConfig.slip_tolerance": _r(0, 1.0, "m", **_POS),
    "StrictConfig.torsional_friction": _r(0, 1.0),
    "StrictConfig.timestep": _r(1e-5, 0.05, "s"),
    "SfmConfig.first_octave": _r(-1, 8),
    "SfmConfig.tri_min_angle_deg": _r(0, 90.0, "deg"),
    "SfmConfig.tri_max_reproj_px": _r(0, 1000.0, "px", **_POS),
    "SfmConfig.min_track_length": _r(2, 1000),
    "EpipolarConfig.max_epipolar_px": _r(0, 1000.0, "px", **_POS),
    "EpipolarConfig.ratio": _r(0, 1.0, **_POS),
    "EpipolarConfig.max_distance": _r(0, 2.0, **_POS),
    "EpipolarConfig.max_pair_angle_deg": _r(0, 180.0, "deg", **_POS),
    "EpipolarConfig.min_neighbours": _r(1, 1000),
    "EpipolarConfig.min_matches": _r(1, 1_000_000),
    "ModelTrialConfig.top": _r(0, 1000),
    "ModelTrialConfig.voxels_per_part": _r(1, 1_000_000),
    "ModelTrialConfig.max_parts": _r(1, 4096),
    # perception
    "DepthConfig.min_depth": _r(0, 100.0, "m"),
    "DepthConfig.max_depth": _r(0, 100.0, "m", **_POS),
    "DepthConfig.window": _r(3, 51),
    "DepthConfig.max_jump": _r(0, 1.0, "m", **_POS),
    "DepthConfig.min_neighbours": _r(1, 2601),
    "SceneConfig.support_margin": _r(-0.5, 0.5, "m"),
    "CompletionConfig.seen_distance": _r(0, 100.0, "voxels"),
    "CompletionConfig.points_per_voxel": _r(1, 1000),
    "CompletionConfig.footprint_margin": _r(0, 100.0, "voxels"),
    "CompletionConfig.normal_sigma": _r(0, 100.0, "voxels"),
    "CompletionConfig.occluded_extension": _r(0, 1.0, "m"),
    "CompletionConfig.free_margin": _r(0, 1.0, "m"),
    "SegmentConfig.plane_threshold": _r(0, 1.0, "m", **_POS),
    "SegmentConfig.ransac_points": _r(3, 10_000_000),
    "SegmentConfig.ransac_trials": _r(1, 100_000),
    "SegmentConfig.min_plane_fraction": _r(0, 1.0),
    "SegmentConfig.min_plane_points": _r(3, 100_000_000),
    "SegmentConfig.remove_height": _r(0, 1.0, "m"),
    "SegmentConfig.max_height": _r(0, 10.0, "m", **_POS),
    "SegmentConfig.cluster_voxel": _r(0.0005, 1.0, "m"),
    "SegmentConfig.cluster_eps": _r(0, 1.0, "m", **_POS),
    "SegmentConfig.min_cluster_points": _r(1, 100_000_000),
    "SegmentConfig.on_plane_height": _r(0, 10.0, "m"),
    "SegmentConfig.near_radius": _r(0, 10.0, "m", **_POS),
    "SegmentConfig.foot_height": _r(0, 1.0, "m"),
    "SegmentConfig.foot_angle_deg": _r(0, 90.0, "deg"),
    "SegmentConfig.seed": _SEED,
    "SfmConfig.exhaustive_max": _r(0, 100_000),
    "SfmConfig.sequential_overlap": _r(1, 10_000),
    "SfmConfig.max_features": _r(1, 1_000_000),
    "SfmConfig.num_threads": _r(-1, 1024),
    "SfmConfig.seed": _SEED,
    "SfmConfig.min_registered": _r(2, 100_000),
    "StreamConfig.box_size": _r(0, 1.0, "m", **_POS),
    "StreamConfig.n_views": _r(1, 1000),
    "StreamConfig.width": _r(16, 8192, "px"),
    "StreamConfig.height": _r(16, 8192, "px"),
    "StreamConfig.fov_deg": _r(1.0, 170.0, "deg"),
    "StreamConfig.distance": _r(0, 100.0, "m", **_POS),
    "StreamConfig.elevation_deg": _r(-90.0, 90.0, "deg"),
    "StreamConfig.table_size": _r(0, 100.0, "m", **_POS),
    "StreamConfig.texture_px": _r(16, 8192, "px"),
    "StreamConfig.seed": _SEED,
    "PatchConfig.max_edge_px": _r(0, 100_000.0, "px", **_POS),
    "PatchConfig.max_edge_3d": _r(0, 100.0, "m", **_POS),
    "PatchConfig.stride": _r(1, 1000),
    "PatchConfig.neighbours": _r(1, 1000),
    "PatchConfig.min_shared": _r(3, 1_000_000),
    "PatchConfig.max_view_angle_deg": _r(0, 90.0, "deg", **_POS),
    # eval
    "EvalConfig.top_k": _r(1, 1000),
    "EvalConfig.seed": _SEED,
    "EvalConfig.n_points": _r(100, 5_000_000),
    "EvalConfig.oracle": _r(0, 1000),
    "BatchConfig.top_k": _r(1, 1000),
    "BatchConfig.seed": _SEED,
    "BatchConfig.n_points": _r(100, 5_000_000),
    "BatchConfig.mesh_points": _r(100, 5_000_000),
}


def register_ranges(cls_name: str, ranges: dict[str, Range]) -> None:
    """Add the ranges of a configuration dataclass defined outside this table (an extension's)."""
    for name, rng in ranges.items():
        RANGES[f"{cls_name}.{name}"] = rng


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) or type(x).__module__ == "numpy" and hasattr(x, "dtype") and x.dtype.kind in "iuf"


def check(obj: Any, where: str = "") -> Any:
    """Check every numeric setting of dataclass ``obj`` and of the dataclasses nested in it.

    Every int or float (or element of a tuple of them) must be finite and, where :data:`RANGES` names the
    setting, in its range.  Returns ``obj`` unchanged.

    Raises
    ------
    VoxgraspError
        ``"hand.palm_depth must be in [0, 0.5] m, got 1e+09"``.
    """
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        return obj
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        here = f"{where}.{f.name}" if where else f.name
        if dataclasses.is_dataclass(value):
            check(value, here)
        elif isinstance(value, tuple) and any(dataclasses.is_dataclass(x) for x in value):
            for x in value:  # a record of dataclasses (the plan's stages)
                check(x, f"{here}.{type(x).__name__}")
        else:
            check_value(type(obj).__name__, f.name, value, here)
    return obj


def check_value(cls_name: str, name: str, value: Any, here: str) -> None:
    """Check one setting's value (a number or a tuple of numbers) for finiteness and its range in :data:`RANGES`."""
    values = value if isinstance(value, (tuple, list)) else (value,)
    rng = RANGES.get(f"{cls_name}.{name}")
    for x in values:
        if not _is_number(x):
            continue
        if not math.isfinite(float(x)):
            raise VoxgraspError(f"{here} must be a finite number, got {float(x)!r}")
        if rng is not None and not rng.contains(float(x)):
            raise VoxgraspError(f"{here} must be in {rng.describe()}, got {float(x):g}")


def _field_types(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # annotations naming types not importable here: fall back on the defaults' types
        return {}


def _allows(hint: Any, kind: type) -> bool:
    args = typing.get_args(hint)
    return hint is kind or kind in args


def build(cls: type, data: dict[str, Any], where: str, base: Any = None):
    """Instantiate dataclass ``cls`` from ``data``, checking keys, types and ranges.

    Parameters
    ----------
    cls : type
        A frozen dataclass whose field annotations (or defaults) give every field's type.
    data : dict
        The table as parsed from TOML.
    where : str
        The table's name, for messages (``"hand"``, ``"search"``).
    base : cls, optional
        Keys not given keep this instance's values (default: the class defaults), so a nested table only
        changes what it names.

    Raises
    ------
    VoxgraspError
        Unknown key, wrong type, non-finite or out-of-range number (see :func:`check`).
    """
    defaults = cls() if base is None else base
    names = [f.name for f in dataclasses.fields(cls)]
    if not isinstance(data, dict):
        raise VoxgraspError(f"[{where or 'top level'}] must be a table")
    unknown = set(data) - set(names)
    if unknown:
        raise VoxgraspError(f"unknown key(s) {', '.join(sorted(unknown))} in [{where or 'top level'}]; known: {', '.join(names)}")
    hints = _field_types(cls)
    kwargs = {}
    for k, value in data.items():
        default = getattr(defaults, k)
        hint = hints.get(k)
        here = f"{where}.{k}" if where else k
        if dataclasses.is_dataclass(default):
            if not isinstance(value, dict):
                raise VoxgraspError(f"[{here}] must be a table")
            value = build(type(default), value, here, default)
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise VoxgraspError(f"{here} must be true or false, got {value!r}")
        elif isinstance(default, float) or (default is None and hint is not None and _allows(hint, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise VoxgraspError(f"{here} must be a number, got {value!r}")
            value = float(value)
        elif isinstance(default, int) and not (hint is not None and _allows(hint, str) and isinstance(value, str)):
            if isinstance(value, bool) or not isinstance(value, int):
                raise VoxgraspError(f"{here} must be an integer, got {value!r}")
        elif isinstance(default, tuple):
            if not isinstance(value, list):
                raise VoxgraspError(f"{here} must be a list, got {value!r}")
            if default and all(_is_number(x) for x in default) and not all(_is_number(x) for x in value):
                raise VoxgraspError(f"{here} must be a list of numbers, got {value!r}")
            value = tuple(value)
        elif isinstance(default, str) and not (hint is not None and _allows(hint, int)):
            if not isinstance(value, str):
                raise VoxgraspError(f"{here} must be a string, got {value!r}")
        if not dataclasses.is_dataclass(value):
            check_value(cls.__name__, k, value, here)  # before the dataclass's own checks, for one message style
        kwargs[k] = value
    try:
        built = dataclasses.replace(defaults, **kwargs)
    except VoxgraspError:
        raise
    except (TypeError, ValueError) as exc:
        raise VoxgraspError(f"[{where or 'top level'}] bad value ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    return check(built, where)


def read_toml(path: str | os.PathLike, make: Callable[[dict], Any], *, missing: str):
    """Read a TOML file and ``make(data)`` from it; every failure is a VoxgraspError naming the file.

    Parameters
    ----------
    path : path-like
    make : callable
        Turns the parsed tables into the value wanted (raising VoxgraspError on bad keys or types).
    missing : str
        The reason given when the file does not exist.
    """
    if not Path(path).exists():
        raise VoxgraspError(f"{path}: {missing}")
    text = read_text(path, "TOML file")  # folders, permissions, non-UTF-8 text: one line each
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise VoxgraspError(f"{path}: not valid TOML ({str(exc).splitlines()[0]})") from None
    try:
        return make(data)
    except VoxgraspError as exc:
        raise VoxgraspError(f"{path}: {exc.reason}") from None


# --------------------------------------------------------------------------- memory
_DEFAULT_LIMIT = 4 * 2**30


def format_bytes(n: float) -> str:
    """``n`` bytes as text with a binary prefix (``"2.9 TiB"``)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def memory_limit() -> int:
    """Bytes one allocation may need: ``VOXGRASP_MEMORY_LIMIT`` (bytes, or with a K/M/G/T suffix), default 4 GiB."""
    text = os.environ.get("VOXGRASP_MEMORY_LIMIT", "").strip()
    if not text:
        return _DEFAULT_LIMIT
    scale = {"k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}.get(text[-1].lower(), 1)
    try:
        value = float(text[:-1] if scale > 1 else text) * scale
    except ValueError:
        raise VoxgraspError(f"VOXGRASP_MEMORY_LIMIT must be a size in bytes (e.g. 8G), got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise VoxgraspError(f"VOXGRASP_MEMORY_LIMIT must be a positive size, got {text!r}")
    return int(value)


def require_memory(nbytes: float, what: str, hint: str = "") -> None:
    """Refuse, before allocating, work that would need more than :func:`memory_limit` bytes.

    Parameters
    ----------
    nbytes : float
        Estimated peak bytes of the allocation.
    what : str
        What would be allocated, for the message (``"a 2000 x 2000 x 2000 voxel grid"``).
    hint : str
        What to change, appended to the message.
    """
    limit = memory_limit()
    if not (nbytes <= limit):  # also refuses NaN
        raise VoxgraspError(f"{what} would need about {format_bytes(nbytes)} of memory, over the limit of "
                            f"{format_bytes(limit)} (VOXGRASP_MEMORY_LIMIT)" + (f"; {hint}" if hint else ""))
