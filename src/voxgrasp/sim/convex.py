"""Convex decomposition of object meshes for collision, cached on disk.

MuJoCo collides meshes as their convex hulls, so a non-convex object needs
a decomposition into convex parts.  :func:`convex_parts` uses CoACD
(PyPI ``coacd``), computed once per mesh and cached by the mesh's content
hash (``$VOXGRASP_CACHE`` or ``~/.cache/voxgrasp/convex``).  A mesh that is
already nearly convex (its volume at least 97 % of its hull's) is its own
hull and skips CoACD.  CoACD runs in a forked child process, so a crash inside it
becomes a clear error rather than the end of the program.
"""

from __future__ import annotations

import hashlib
import logging
import multiprocessing as mp
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voxgrasp.core.errors import VoxgraspError

log = logging.getLogger("voxgrasp")

__all__ = ["ConvexParts", "convex_parts", "convex_hull", "cache_dir", "surface_deviation"]

COACD_SETTINGS = {"threshold": 0.04, "max_convex_hull": 32, "resolution": 1000, "mcts_iterations": 40, "mcts_max_depth": 2, "preprocess_resolution": 40}


@dataclass(frozen=True, eq=False)
class ConvexParts:
    """Convex pieces of one object, in its frame (metres).

    Attributes
    ----------
    vertices : tuple of ndarray (Vi, 3)
    faces : tuple of ndarray (Fi, 3) of int
    source : str
        ``"hull"``, ``"coacd"`` or ``"cache"``.
    """

    vertices: tuple
    faces: tuple
    source: str

    def __len__(self) -> int:
        return len(self.vertices)

    def volume(self) -> float:
        """Sum of the parts' volumes, m³ (overlaps counted twice: at least the volume of their union)."""
        import trimesh

        return float(sum(max(trimesh.Trimesh(v, f, process=False).volume, 0.0) for v, f in zip(self.vertices, self.faces)))

    def inertia(self, mass: float) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (3,) and full inertia (xx yy zz xy xz yz) of the union, uniform density."""
        import trimesh

        hulls = [trimesh.Trimesh(v, f, process=False) for v, f in zip(self.vertices, self.faces)]
        vols = np.array([max(h.volume, 1e-12) for h in hulls])
        density = mass / vols.sum()
        com = sum(h.center_mass * vol for h, vol in zip(hulls, vols)) / vols.sum()
        I = np.zeros((3, 3))
        for h, vol in zip(hulls, vols):
            h.density = density
            c = h.center_mass - com
            I += h.moment_inertia + density * vol * (c @ c * np.eye(3) - np.outer(c, c))
        return com, np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def cache_dir() -> Path:
    """Where decompositions are cached."""
    return Path(os.environ.get("VOXGRASP_CACHE", Path.home() / ".cache" / "voxgrasp")) / "convex"


def convex_hull(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of points (N, 3), metres: its vertices (V, 3) and outward-oriented triangles (F, 3) of int.

    Raises scipy's ``QhullError`` for degenerate input (fewer than four points not in one plane)."""
    from scipy.spatial import ConvexHull

    h = ConvexHull(vertices)
    used = np.unique(h.simplices)
    remap = np.full(len(vertices), -1)
    remap[used] = np.arange(len(used))
    faces = remap[h.simplices]
    # orient faces outward
    v = vertices[used]
    c = v.mean(axis=0)
    n = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    flip = np.einsum("ij,ij->i", n, v[faces[:, 0]] - c) < 0
    faces[flip] = faces[flip][:, ::-1]
    return v, faces.astype(np.int64)


def _coacd_worker(vertices, faces, settings, queue) -> None:  # pragma: no cover - runs in a child process
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces.astype(np.int32)), **settings)
    queue.put([(np.asarray(v, float), np.asarray(f, np.int64)) for v, f in parts])


def convex_parts(vertices: np.ndarray, faces: np.ndarray, *, cache: Path | None = None, timeout: float = 600.0) -> ConvexParts:
    """Convex parts of a mesh: its hull if nearly convex, else CoACD's decomposition (cached).

    Parameters
    ----------
    vertices : ndarray (V, 3)
        Metres.
    faces : ndarray (F, 3) of int
    cache : Path, optional
        Cache folder (default :func:`cache_dir`).
    timeout : float
        Seconds CoACD may take.

    Raises
    ------
    VoxgraspError
        A mesh with no volume, or CoACD failing or timing out.
    """
    import trimesh

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if len(faces) == 0 or not np.isfinite(vertices).all():
        raise VoxgraspError("the mesh has no faces or has non-finite vertices")
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    try:
        hv, hf = convex_hull(mesh.vertices)
    except Exception:
        raise VoxgraspError("the mesh encloses no volume (flat or degenerate): nothing to grasp") from None
    hull_volume = trimesh.Trimesh(hv, hf, process=False).volume
    if hull_volume < 1e-9:
        raise VoxgraspError("the mesh encloses no volume (flat or degenerate): nothing to grasp")
    if mesh.is_watertight and mesh.volume >= 0.97 * hull_volume:
        return ConvexParts((hv,), (hf,), "hull")
    key = hashlib.sha256(vertices.tobytes() + faces.tobytes() + repr(sorted(COACD_SETTINGS.items())).encode()).hexdigest()[:32]
    folder = cache or cache_dir()
    path = folder / f"{key}.npz"
    if path.exists():
        with np.load(path) as z:
            n = int(z["n"])
            return ConvexParts(tuple(z[f"v{i}"] for i in range(n)), tuple(z[f"f{i}"] for i in range(n)), "cache")
    if not mesh.is_watertight:
        log.warning("the mesh is not watertight: CoACD remeshes it before decomposing (its volume is approximate)")
    # a forked child: a crash in CoACD's C++ code ends the child, not this process
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_coacd_worker, args=(np.asarray(mesh.vertices), np.asarray(mesh.faces), COACD_SETTINGS, queue), daemon=True)
    try:
        proc.start()
        parts = queue.get(timeout=timeout)
    except Exception:
        if proc.is_alive():
            proc.kill()
        proc.join(5)
        raise VoxgraspError(f"convex decomposition (CoACD) failed or took over {timeout:g} s (exit code {proc.exitcode})") from None
    proc.join(5)
    if not parts:
        raise VoxgraspError("convex decomposition (CoACD) returned no parts")
    folder.mkdir(parents=True, exist_ok=True)
    from voxgrasp.core.io import atomic_write

    with atomic_write(path, "wb") as fh:
        np.savez(fh, n=len(parts), **{f"v{i}": v for i, (v, _) in enumerate(parts)}, **{f"f{i}": f for i, (_, f) in enumerate(parts)})
    return ConvexParts(tuple(v for v, _ in parts), tuple(f for _, f in parts), "coacd")


def surface_deviation(parts: ConvexParts, vertices: np.ndarray, faces: np.ndarray, *, n_samples: int = 600, seed: int = 0) -> dict:
    """How far the judge's collision shape strays from the mesh it stands for.

    Points are sampled on every part's surface; those inside another part (to
    within 0.5 mm: the cut faces between parts) are dropped, which leaves the
    outer surface of the union, and each is measured to the nearest of 200,000
    points sampled on the mesh (so distances under about 0.5 mm are noise).

    Parameters
    ----------
    parts : ConvexParts
    vertices : ndarray (V, 3)
        The mesh, metres, in the frame of ``parts``.
    faces : ndarray (F, 3) of int
    n_samples : int
        Points per part.
    seed : int

    Returns
    -------
    dict
        ``median_m``, ``p95_m``, ``max_m``: distances of the union's outer surface from the mesh, metres.
    """
    import trimesh
    from scipy.spatial import ConvexHull, cKDTree

    mesh = trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, np.int64), process=False)
    tree = cKDTree(trimesh.sample.sample_surface(mesh, 200_000, seed=seed)[0])
    samples = [trimesh.sample.sample_surface(trimesh.Trimesh(v, f, process=False), n_samples, seed=seed + 1 + i)[0]
               for i, (v, f) in enumerate(zip(parts.vertices, parts.faces))]
    pts = np.vstack(samples)
    owner = np.repeat(np.arange(len(samples)), [len(x) for x in samples])
    inner = np.zeros(len(pts), bool)
    if len(samples) > 1:
        for j, v in enumerate(parts.vertices):
            eq = ConvexHull(v).equations
            inner |= (pts @ eq[:, :3].T + eq[:, 3] < 5e-4).all(axis=1) & (owner != j)
    d, _ = tree.query(pts[~inner])
    return {"median_m": float(np.median(d)), "p95_m": float(np.percentile(d, 95)), "max_m": float(d.max())}
