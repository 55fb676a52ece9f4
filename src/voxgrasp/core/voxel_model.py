"""The voxel model (paper §IV.B.2): thin oriented-point model and volumetric model.

Lattice
-------
Voxels of edge ``v`` are centred on the integer multiples of ``v`` in the
object frame: voxel ``(i, j, k)`` covers ``[(i-½)v, (i+½)v) × …`` and has its
centre at ``(i, j, k)·v``.  The lattice is fixed to the frame, not to the
cloud, so translating a cloud by whole voxels translates its model exactly.

Thin model (surface voxels)
---------------------------
Voxels holding at least ``min_points`` oriented points are kept; the others
are deleted.  Each kept voxel becomes one oriented point at its centre whose
normal is the mean of the normals inside it, re-normalised.  The mean of the
points inside it is kept too (``surface_points``): where the surface lies in
the voxel, to a fraction of a voxel — the grasp search can measure opening
widths from it (``SearchConfig.positions``; the centre alone may lie up to
half a voxel off the surface).  The length of
that mean before re-normalising, ``normal_consistency`` in [0, 1], says how
well the normals agree (1: all parallel; near 0: a thin wall seen from both
sides, or noise) — the grasp search can require a minimum.

Volumetric model (solid)
------------------------
A voxel grid one voxel larger than the model on every side is flood-filled
from its corner, moving across faces (6-connectivity; :mod:`voxgrasp.core.voxel_fill`)
and stopped by every voxel that holds at least one oriented point — any point
is evidence of surface, even in a voxel too sparse to be a surface voxel.
What the flood reaches is outside.  The solid is the rest, less the voxels
that hold points but fewer than ``min_points`` (so stray points add nothing):
the surface voxels and the space they enclose, used for moments and for
collision.  Hollows and concavities that are open to the outside are reached
by the flood and stay empty.

Holes in the surface.  The thin model is one voxel thick, and a single
empty voxel in it (a sampling gap, an unseen patch, a thick SFM shell with
gaps) lets a face-connected flood in, leaving only the shell as "solid".
With ``close_gaps="auto"`` (the default) the plain fill is tried first; when
a morphological closing of the occupied voxels (3 × 3 × 3 cube) encloses
much more than the plain fill did (more than twice its interior, plus 8
voxels), the plain fill leaked and the smallest closing that seals (1, then 2
iterations: gaps up to 2 or 4 voxels) is used instead, with a warning.  A
sealed model also has open hollows narrower than the sealed gap filled in
its *solid*; the surface voxels, from which contact is counted, are never
changed.  ``close_gaps=0`` is the paper's plain fill; an integer forces that
many iterations.  Gaps too wide to seal are reported (a warning when nothing
inside was filled for a model more than 2 voxels thick) rather than hidden.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.oriented_points import OrientedPoints
from voxgrasp.core.voxel_fill import close_cube, grow_within, outside_of

__all__ = ["VoxelConfig", "VoxelModel", "build_voxel_model", "check_cloud", "save_voxel_model", "load_voxel_model"]

_DENSE_CELL_LIMIT = 16_000_000  # grids up to this many cells are counted with bincount


@dataclass(frozen=True)
class VoxelConfig:
    """Options of the voxel model.

    Attributes
    ----------
    voxel_size : float
        Voxel edge, metres (paper: 0.005 or 0.010).
    min_points : int
        Keep voxels holding at least this many oriented points ("several").
    close_gaps : int or "auto"
        Morphological closing iterations applied to the occupied voxels before
        the flood fill (0: the paper's plain fill).  ``"auto"`` (default) uses
        the plain fill unless it leaked, then the smallest closing (1 or 2)
        that seals the surface.  See module notes on holes.
    max_extent : float
        Largest plausible object size, metres; a bigger cloud is rejected as
        most likely given in the wrong units.
    min_extent : float
        Smallest plausible object size, metres.
    """

    voxel_size: float = 0.005
    min_points: int = 3
    close_gaps: int | str = "auto"
    max_extent: float = 1.0
    min_extent: float = 0.005

    def __post_init__(self) -> None:
        if not (np.isfinite(self.voxel_size) and self.voxel_size > 0):
            raise VoxgraspError(f"voxel size must be a positive length in metres, got {self.voxel_size}")
        if self.voxel_size > 0.1:
            raise VoxgraspError(f"voxel size {self.voxel_size} m is larger than a hand-held object; sizes are in metres (e.g. 0.005)")
        if int(self.min_points) != self.min_points or self.min_points < 1:
            raise VoxgraspError(f"min_points must be a positive integer, got {self.min_points}")
        if self.close_gaps != "auto" and not (isinstance(self.close_gaps, int) and not isinstance(self.close_gaps, bool) and self.close_gaps >= 0):
            raise VoxgraspError(f"close_gaps must be 'auto' or an integer >= 0, got {self.close_gaps!r}")


@dataclass(frozen=True, eq=False)
class VoxelModel:
    """Thin oriented-point model plus volumetric model on one voxel grid.

    Attributes
    ----------
    voxel_size : float
        Voxel edge, metres.
    origin_index : ndarray, shape (3,), int64
        Lattice index of grid cell ``[0, 0, 0]``; cell ``g`` has its centre at
        ``(origin_index + g) * voxel_size``.
    solid : ndarray, shape (X, Y, Z), bool
        The volumetric model (surface voxels and what they enclose).  The grid
        has at least one empty layer on every side.
    surface_index : ndarray, shape (M, 3), int64
        Grid indices of the surface voxels (sorted, C order).
    surface_normals : ndarray, shape (M, 3)
        Averaged unit normals of the surface voxels (zero where the normals
        cancel exactly).
    surface_counts : ndarray, shape (M,), int64
        Oriented points in each surface voxel.
    surface_points : ndarray, shape (M, 3)
        Mean position of the oriented points in each surface voxel, metres
        (inside the voxel; on the sampled surface to a fraction of a voxel).
    normal_consistency : ndarray, shape (M,)
        Length of the mean normal before re-normalising, in [0, 1].
    n_points : int
        Oriented points the model was built from.
    close_gaps_used : int
        Closing iterations the fill used (see :class:`VoxelConfig`).
    warnings : tuple of str
        Things the user should know (e.g. a leaky surface).
    """

    voxel_size: float
    origin_index: np.ndarray
    solid: np.ndarray
    surface_index: np.ndarray
    surface_normals: np.ndarray
    surface_counts: np.ndarray
    surface_points: np.ndarray
    normal_consistency: np.ndarray
    n_points: int
    close_gaps_used: int = 0
    warnings: tuple[str, ...] = field(default=())

    @property
    def shape(self) -> tuple[int, int, int]:
        """Grid shape (X, Y, Z)."""
        return tuple(self.solid.shape)  # type: ignore[return-value]

    @property
    def n_surface(self) -> int:
        """Number of surface voxels."""
        return len(self.surface_index)

    @property
    def n_solid(self) -> int:
        """Number of solid voxels."""
        return int(self.solid.sum())

    @property
    def surface_centres(self) -> np.ndarray:
        """Centres of the surface voxels, shape (M, 3), metres."""
        return (self.surface_index + self.origin_index) * self.voxel_size

    def solid_centres(self) -> np.ndarray:
        """Centres of the solid voxels, shape (K, 3), metres."""
        return (np.argwhere(self.solid) + self.origin_index) * self.voxel_size

    @property
    def surface_mask(self) -> np.ndarray:
        """Surface voxels as a boolean grid of shape ``self.shape``."""
        m = np.zeros(self.shape, bool)
        m[tuple(self.surface_index.T)] = True
        return m

    def thin_model(self) -> OrientedPoints:
        """The thin oriented-point model: voxel centres with averaged normals.

        Voxels whose normals cancel exactly are left out.
        """
        ok = self.normal_consistency > 1e-9
        return OrientedPoints(self.surface_centres[ok], self.surface_normals[ok])

    def world_to_index(self, points: np.ndarray) -> np.ndarray:
        """Grid indices of the voxels containing ``points`` (N, 3) metres → (N, 3) int."""
        return np.floor(np.asarray(points) / self.voxel_size + 0.5).astype(np.int64) - self.origin_index

    def interior_filled(self) -> int:
        """Solid voxels that are not surface voxels (the filled inside)."""
        return self.n_solid - self.n_surface


def check_cloud(cloud: OrientedPoints, config: VoxelConfig) -> tuple[np.ndarray, np.ndarray]:
    """Reject clouds that cannot be a hand-held object, with a reason.

    Returns
    -------
    lo, hi : ndarray, shape (3,)
        Axis-aligned bounds of the cloud, metres.

    Raises
    ------
    VoxgraspError
        Too few points, all points identical, a flat cloud, or a size that is
        implausible for a hand-held object (likely wrong units).
    """
    n = len(cloud)
    if n == 0:
        raise VoxgraspError("the cloud is empty")
    if n < config.min_points:
        raise VoxgraspError(f"the cloud has {n} points, fewer than the {config.min_points} a voxel needs to be kept")
    pt = np.ascontiguousarray(cloud.points.T)  # (3, N): row reductions are several times faster than axis-0 ones
    lo, hi = pt.min(axis=1), pt.max(axis=1)
    ext = hi - lo
    size = float(ext.max())
    if size == 0.0:
        raise VoxgraspError(f"all {n} points are identical: no shape to grasp")
    if size > config.max_extent:
        hint = " (millimetres read as metres? pass --units mm)" if size / 1000 <= config.max_extent else ""
        raise VoxgraspError(f"the cloud is {size:.3g} m across, too large for a hand-held object{hint}")
    if size < config.min_extent:
        hint = " (metres read as millimetres? pass --units m)" if size * 1000 >= config.min_extent else ""
        raise VoxgraspError(f"the cloud is only {size * 1000:.3g} mm across, too small to grasp{hint}")
    c = pt - pt.mean(axis=1, keepdims=True)
    cov = (c @ c.T) / n
    thickness = 2 * np.sqrt(max(np.linalg.eigvalsh(cov)[0], 0.0))
    if thickness < 1e-6 * size:
        raise VoxgraspError("the cloud is flat (zero thickness): a single surface has no solid to grasp")
    return lo, hi


def _fill(seen: np.ndarray, kept: np.ndarray, close_gaps: int) -> np.ndarray:
    """Solid = not reached by a face-connected flood from the grid corner.

    The flood is stopped by every voxel holding any point (the *wall*, after
    ``close_gaps`` closing iterations).  Wall voxels that are not surface
    voxels — voxels holding too few points, voxels the closing added — are
    *fuzz*: where fuzz faces the outside it is peeled off (up to
    ``close_gaps + 1`` layers, a geodesic dilation of the outside within the
    fuzz), so stray points and the closing do not fatten the solid; fuzz deeper
    inside stays solid.
    """
    wall = seen
    if close_gaps:
        wall = close_cube(seen, close_gaps) | seen
    outside = outside_of(wall)
    fuzz = wall & ~kept
    outside = grow_within(outside, outside | fuzz, close_gaps + 1)
    return ~outside


def build_voxel_model(cloud: OrientedPoints, config: VoxelConfig = VoxelConfig()) -> VoxelModel:
    """Build the voxel model of an oriented-point cloud.

    Parameters
    ----------
    cloud : OrientedPoints
        Oriented points, metres, object frame.
    config : VoxelConfig

    Returns
    -------
    VoxelModel

    Raises
    ------
    VoxgraspError
        See :func:`check_cloud`; also when no voxel holds ``min_points``.
    """
    p_lo, p_hi = check_cloud(cloud, config)
    v = float(config.voxel_size)
    inv_v = 1.0 / v
    p, nrm = cloud.points, cloud.normals
    idx = np.floor(p * inv_v + 0.5).astype(np.int64)
    pad = 3  # room for up to 2 closing iterations and the outside flood
    # floor(x / v + 0.5) is monotonic, so the bounds of idx are those of the points
    lo = np.floor(p_lo * inv_v + 0.5).astype(np.int64) - pad
    shape = tuple(int(s) for s in np.floor(p_hi * inv_v + 0.5).astype(np.int64) - lo + 1 + pad)
    ncell = shape[0] * shape[1] * shape[2]
    from voxgrasp.core.settings import require_memory

    # the fill holds a few boolean grids and one int32 label grid at once: about 16 bytes a cell
    require_memory(16.0 * ncell, f"a {shape[0]} x {shape[1]} x {shape[2]} grid of {v * 1000:g} mm voxels",
                   "use a larger voxel size")
    rel = idx - lo
    lin = (rel[:, 0] * shape[1] + rel[:, 1]) * shape[2] + rel[:, 2]
    if ncell <= _DENSE_CELL_LIMIT:
        counts_all = np.bincount(lin, minlength=ncell)
        seen_lin = np.flatnonzero(counts_all)
        keep_lin = seen_lin[counts_all[seen_lin] >= config.min_points]
        counts = counts_all[keep_lin]
        sums = np.empty((len(keep_lin), 3))
        psums = np.empty((len(keep_lin), 3))
        for a in range(3):
            sums[:, a] = np.bincount(lin, weights=nrm[:, a], minlength=ncell)[keep_lin]
            psums[:, a] = np.bincount(lin, weights=p[:, a], minlength=ncell)[keep_lin]
    else:
        uniq, inv, cnt = np.unique(lin, return_inverse=True, return_counts=True)
        ok = cnt >= config.min_points
        seen_lin, keep_lin, counts = uniq, uniq[ok], cnt[ok]
        s = np.zeros((len(uniq), 3))
        np.add.at(s, inv, nrm)
        sums = s[ok]
        s = np.zeros((len(uniq), 3))
        np.add.at(s, inv, p)
        psums = s[ok]
    if len(keep_lin) == 0:
        raise VoxgraspError(
            f"no {v * 1000:g} mm voxel holds {config.min_points} points: the cloud is too sparse for this voxel size "
            "(use a larger --voxel or a smaller --min-points)"
        )
    mean = sums / counts[:, None]
    consistency = np.linalg.norm(mean, axis=1)
    normals = np.divide(mean, consistency[:, None], out=np.zeros_like(mean), where=consistency[:, None] > 1e-12)
    surface_index = np.column_stack(np.unravel_index(keep_lin, shape)).astype(np.int64)

    kept = np.zeros(ncell, bool)
    kept[keep_lin] = True
    kept = kept.reshape(shape)
    seen = np.zeros(ncell, bool)
    seen[seen_lin] = True
    seen = seen.reshape(shape)
    span = surface_index.max(axis=0) - surface_index.min(axis=0) + 1
    warnings: list[str] = []
    if config.close_gaps == "auto":
        solid, used = _fill(seen, kept, 0), 0
        interior = int(solid.sum()) - len(keep_lin)
        for iterations in (1, 2):
            sealed = _fill(seen, kept, iterations)
            if int(sealed.sum()) - len(keep_lin) <= 2 * interior + 8:
                break  # closing adds only its own sealing: the plain fill did not leak
            solid, used, interior = sealed, iterations, int(sealed.sum()) - len(keep_lin)
        if used:
            warnings.append(
                f"the surface had holes; sealed them with {used} closing iteration(s) before filling "
                f"(open hollows narrower than {2 * used} voxels are filled in the solid)"
            )
    else:
        used = int(config.close_gaps)
        solid = _fill(seen, kept, used)
    if int(solid.sum()) == len(keep_lin) and span.min() > 2:
        warnings.append(
            "the surface has holes: the flood fill reached the inside, so the solid is only the shell "
            "(try a larger voxel or close_gaps)"
        )
    return VoxelModel(
        voxel_size=v,
        origin_index=lo,
        solid=solid,
        surface_index=surface_index,
        surface_normals=normals,
        surface_counts=counts.astype(np.int64),
        surface_points=psums / counts[:, None],
        normal_consistency=np.minimum(consistency, 1.0),
        n_points=len(cloud),
        close_gaps_used=used,
        warnings=tuple(warnings),
    )


def save_voxel_model(path: str | os.PathLike, model: VoxelModel) -> None:
    """Write a voxel model to an ``.npz`` file atomically (no partial file on failure)."""
    from voxgrasp.core.io import atomic_write

    with atomic_write(Path(path), "wb") as fh:
        np.savez_compressed(
            fh,
            format=np.array("voxgrasp-voxel-model-2"),
            voxel_size=np.array(model.voxel_size),
            origin_index=model.origin_index,
            solid=model.solid,
            surface_index=model.surface_index,
            surface_normals=model.surface_normals,
            surface_counts=model.surface_counts,
            surface_points=model.surface_points,
            normal_consistency=model.normal_consistency,
            n_points=np.array(model.n_points),
            close_gaps_used=np.array(model.close_gaps_used),
            warnings=np.array(list(model.warnings), dtype=str),
        )


def load_voxel_model(path: str | os.PathLike) -> VoxelModel:
    """Read a voxel model written by :func:`save_voxel_model`."""
    try:
        with np.load(path, allow_pickle=False) as z:
            fmt = str(z["format"]) if "format" in z.files else ""
            if fmt not in ("voxgrasp-voxel-model-1", "voxgrasp-voxel-model-2"):
                raise VoxgraspError(f"{path}: not a voxgrasp voxel model")
            return VoxelModel(
                voxel_size=float(z["voxel_size"]),
                origin_index=z["origin_index"],
                solid=z["solid"],
                surface_index=z["surface_index"],
                surface_normals=z["surface_normals"],
                surface_counts=z["surface_counts"],
                # format 1 kept no mean positions: the voxel centres stand in for them
                surface_points=(z["surface_points"] if fmt.endswith("-2")
                                else (z["surface_index"] + z["origin_index"]) * float(z["voxel_size"])),
                normal_consistency=z["normal_consistency"],
                n_points=int(z["n_points"]),
                close_gaps_used=int(z["close_gaps_used"]),
                warnings=tuple(str(w) for w in z["warnings"]),
            )
    except VoxgraspError:
        raise
    except Exception as exc:
        raise VoxgraspError(f"{path}: cannot read voxel model ({type(exc).__name__})") from None
