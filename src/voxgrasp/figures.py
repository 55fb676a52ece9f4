"""PNG figures (matplotlib, headless Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .oriented_points import OrientedPoints
from .voxel_model import VoxelModel

__all__ = ["plot_voxel_model"]


def _figure(width_px: int, height_px: int, dpi: int = 100):
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure

    return Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)


def _equal_axes(ax, lo: np.ndarray, hi: np.ndarray) -> None:
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")


# unit-cube corners of the face on each of the 6 sides, counter-clockwise seen from outside
_FACE_CORNERS = {
    (1, 0, 0): [(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)],
    (-1, 0, 0): [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)],
    (0, 1, 0): [(0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)],
    (0, -1, 0): [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)],
    (0, 0, 1): [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
    (0, 0, -1): [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)],
}


def voxel_quads(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exposed faces of the voxels in ``mask``.

    Parameters
    ----------
    mask : ndarray, shape (X, Y, Z), bool

    Returns
    -------
    quads : ndarray, shape (F, 4, 3)
        Corner coordinates in grid units (voxel ``g`` spans ``[g, g+1]``).
    owner : ndarray, shape (F, 3), int
        Grid index of the voxel each face belongs to.
    """
    padded = np.pad(mask, 1)
    quads, owner = [], []
    for d, corners in _FACE_CORNERS.items():
        neighbour = np.roll(padded, shift=tuple(-np.array(d)), axis=(0, 1, 2))[1:-1, 1:-1, 1:-1]
        g = np.argwhere(mask & ~neighbour)
        quads.append(g[:, None, :] + np.array(corners)[None])
        owner.append(g)
    return np.concatenate(quads).astype(float), np.concatenate(owner)


def _save(fig, path: str | os.PathLike) -> None:
    from .formats import atomic_write

    with atomic_write(Path(path), "wb") as fh:
        fig.savefig(fh, format="png")


def plot_voxel_model(
    model: VoxelModel,
    path: str | os.PathLike,
    *,
    cloud: OrientedPoints | None = None,
    title: str = "",
    size_px: tuple[int, int] = (1200, 600),
    max_points: int = 4000,
    seed: int = 0,
) -> None:
    """Draw the oriented points and the voxel model side by side, as a PNG.

    Left: (a random subset of) the oriented points, with short normals.
    Right: the surface voxels as cubes coloured by their averaged normal
    (RGB = (n + 1) / 2), viewed from the same direction.

    Parameters
    ----------
    model : VoxelModel
    path : path-like
        PNG file to write (atomically).
    cloud : OrientedPoints, optional
        The input points; the left panel is omitted without them.
    title : str
    size_px : (int, int)
        Width and height of the image in pixels.
    max_points : int
        Points drawn at most in the left panel.
    seed : int
        Seed for choosing that subset.
    """
    fig = _figure(*size_px)
    mm = 1000.0
    v = model.voxel_size
    lo = (model.surface_index.min(0) + model.origin_index - 0.5) * v * mm
    hi = (model.surface_index.max(0) + model.origin_index + 0.5) * v * mm
    panels = 2 if cloud is not None else 1
    if cloud is not None:
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        rng = np.random.default_rng(seed)
        pick = rng.choice(len(cloud), size=min(max_points, len(cloud)), replace=False)
        p, n = cloud.points[pick] * mm, cloud.normals[pick]
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=1.5, c=(n + 1) / 2, depthshade=False)
        ax.set_title(f"oriented points ({len(cloud):,})")
        _equal_axes(ax, lo, hi)
        ax.view_init(elev=25, azim=-60)
    ax = fig.add_subplot(1, panels, panels, projection="3d")
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    quads, owner = voxel_quads(model.surface_mask)
    lookup = np.full(model.shape, -1)
    lookup[tuple(model.surface_index.T)] = np.arange(model.n_surface)
    face_rgb = (model.surface_normals[lookup[tuple(owner.T)]] + 1) / 2
    verts = (quads + model.origin_index - 0.5) * v * mm
    ax.add_collection3d(Poly3DCollection(verts, facecolors=face_rgb, edgecolors=(0, 0, 0, 0.15), linewidths=0.2))
    ax.set_title(f"voxel model: {model.n_surface} surface / {model.n_solid} solid voxels ({v * mm:g} mm)")
    _equal_axes(ax, lo, hi)
    ax.view_init(elev=25, azim=-60)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)
