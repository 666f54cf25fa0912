"""Object surface: vertices, inward normals, wrench origin, torque scale and the edge graph.

This is the first step of the pipeline. A contact index ``s`` is a 0-based vertex index of the mesh
as loaded with ``trimesh.load(path, process=False, force="mesh")`` (STL: then
``merge_vertices()``), so OBJ/PLY/OFF vertices keep their file order.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from .conventions import Conventions
from .exceptions import InputError, MeshError
from .tolerances import tol

__all__ = ["Surface", "load_mesh", "edge_graph", "UndefinedNormalsWarning"]


class UndefinedNormalsWarning(UserWarning):
    """Some vertices have no defined normal and are excluded as contacts."""


def load_mesh(path: str | os.PathLike[str]) -> Any:
    """Load any trimesh-readable file in file vertex order; raise :class:`MeshError` if it fails."""
    import trimesh

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise MeshError(f"mesh file not found: {path}")
    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for unparsable files
        raise MeshError(f"could not read mesh {path}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"{path} holds no triangle mesh")
    if path.lower().endswith(".stl"):
        mesh.merge_vertices()
    normals = _file_vertex_normals(path, mesh)
    if normals is not None:
        mesh.metadata[FILE_NORMALS_KEY] = normals
    return mesh


#: ``mesh.metadata`` key under which :func:`load_mesh` keeps the normals stored in the file.
FILE_NORMALS_KEY = "icr_opt_file_vertex_normals"


def _file_vertex_normals(path: str, mesh: Any) -> np.ndarray | None:
    """The per-vertex normals a file stores, in the loaded vertex order, or None.

    ``trimesh.load(..., force="mesh")`` drops them on its way through a scene, so OBJ normals are
    read again with trimesh's OBJ reader (``maintain_order=True``) and kept only when its vertices
    are exactly the loaded ones. Other formats keep them in trimesh's cache, if anywhere.
    """
    if path.lower().endswith(".obj"):
        from trimesh.exchange.obj import load_obj

        try:
            with open(path, "rb") as fh:
                loaded = load_obj(fh, maintain_order=True)
        except Exception:
            return None
        parts = list(loaded.get("geometry", {"": loaded}).values())
        if len(parts) == 1:
            kw = parts[0]
            N, V = kw.get("vertex_normals"), kw.get("vertices")
            if (
                N is not None
                and V is not None
                and np.shape(V) == np.shape(mesh.vertices)
                and np.array_equal(V, mesh.vertices)
            ):
                return np.asarray(N, dtype=float)
        return None
    return None


def _stored_vertex_normals(mesh: Any) -> np.ndarray | None:
    """The vertex normals a file stored (trimesh keeps them in its cache), or None."""
    stored = getattr(mesh, "metadata", {}).get(FILE_NORMALS_KEY)
    if stored is not None and len(stored) == len(mesh.vertices):
        return np.asarray(stored, dtype=float)
    cache = getattr(mesh, "_cache", None)
    store = getattr(cache, "cache", {}) if cache is not None else {}
    normals = store.get("vertex_normals") if hasattr(store, "get") else None
    if normals is None or len(normals) != len(mesh.vertices):
        return None
    return np.asarray(normals, dtype=float)


def edge_graph(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Symmetric sparse adjacency of the mesh edges, weighted by Euclidean edge length.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int

    Returns
    -------
    (n, n) ``scipy.sparse.csr_matrix``; entry ``(i, j)`` is ``||v_i - v_j||`` for an edge.
    """
    n = len(vertices)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = e[e[:, 0] != e[:, 1]]
    e = np.unique(np.sort(e, axis=1), axis=0)
    w = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    # a zero-length edge must still connect: csgraph drops explicit zeros
    w = np.maximum(w, np.finfo(float).tiny)
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    return sp.csr_matrix((np.concatenate([w, w]), (rows, cols)), shape=(n, n))


@dataclass
class Surface:
    """A discretised object surface with the contract's conventions applied.

    Attributes
    ----------
    vertices : (S, 3) float
        Vertex coordinates in the mesh frame (after ``scale``).
    faces : (M, 3) int
    normals : (S, 3) float
        Unit inward normals; rows of undefined normals are zero.
    valid : (S,) bool
        Vertices that may be contacts (defined normal).
    origin : (3,) float
        Origin of the wrench frame.
    lam : float
        Torque scale ``lambda = max_s ||p_s||`` (eq. 4).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    valid: np.ndarray
    origin: np.ndarray
    lam: float
    conventions: Conventions
    name: str = "mesh"
    mesh: Any = field(default=None, repr=False)

    @classmethod
    def from_mesh(
        cls,
        mesh: Any,
        conventions: Conventions | str = "paper",
        *,
        scale: float = 1.0,
        name: str = "mesh",
    ) -> Surface:
        """Build a surface from a ``trimesh.Trimesh`` (vertex order is kept as it is)."""
        import trimesh

        if isinstance(conventions, str):
            conventions = Conventions.from_profile(conventions)
        if not isinstance(mesh, trimesh.Trimesh):
            raise MeshError(f"expected a trimesh.Trimesh, got {type(mesh).__name__}")
        if not (np.isfinite(scale) and scale > 0):
            raise InputError(f"scale must be a positive number, not {scale}")
        V = np.asarray(mesh.vertices, dtype=float)
        F = np.asarray(mesh.faces, dtype=np.int64)
        if len(V) == 0 or len(F) == 0:
            raise MeshError(f"{name}: the mesh is empty ({len(V)} vertices, {len(F)} faces)")
        if not np.all(np.isfinite(V)):
            raise MeshError(f"{name}: the mesh has non-finite vertex coordinates")
        if F.min() < 0 or F.max() >= len(V):
            raise MeshError(f"{name}: a face refers to a vertex that does not exist")
        V = V * float(scale)

        if conventions.normals == "file":
            N = _stored_vertex_normals(mesh)
            if N is None:
                raise MeshError(
                    f"{name}: normals='file' but the mesh stores no vertex normals "
                    "(use normals='faces')"
                )
            N = N.copy()
        else:
            with np.errstate(all="ignore"):
                N = -trimesh.geometry.weighted_vertex_normals(
                    len(V), F, mesh.face_normals, mesh.face_angles
                )
        length = np.linalg.norm(N, axis=1)
        valid = np.isfinite(length) & (length > tol.normal_length)
        N = np.where(valid[:, None], N / np.where(valid, length, 1.0)[:, None], 0.0)
        n_bad = int((~valid).sum())
        if n_bad:
            warnings.warn(
                f"{name}: {n_bad} vertices have undefined normals and are excluded as contacts",
                UndefinedNormalsWarning,
                stacklevel=2,
            )

        if isinstance(conventions.origin, tuple):
            origin = np.asarray(conventions.origin, dtype=float)
        elif conventions.origin == "zero":
            origin = np.zeros(3)
        else:
            origin = np.asarray(
                mesh.center_mass if mesh.is_watertight else mesh.centroid, dtype=float
            ) * float(scale)
        lam = float(np.linalg.norm(V - origin, axis=1).max())
        if not lam > 0:
            raise MeshError(f"{name}: every vertex lies at the origin")
        return cls(V, F, N, valid, origin, lam, conventions, name, mesh)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        conventions: Conventions | str = "paper",
        *,
        scale: float = 1.0,
    ) -> Surface:
        """Load a mesh file (OBJ, STL, PLY, OFF, ... anything trimesh reads)."""
        return cls.from_mesh(load_mesh(path), conventions, scale=scale, name=os.fspath(path))

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @cached_property
    def points(self) -> np.ndarray:
        """``p_s = vertex_s - origin``, (S, 3)."""
        return self.vertices - self.origin

    @cached_property
    def graph(self) -> sp.csr_matrix:
        """The edge graph, weighted by edge length (see :func:`edge_graph`)."""
        return edge_graph(self.vertices, self.faces)

    def neighbors(self, s: int) -> np.ndarray:
        """``N(s)``: the vertices sharing a mesh edge with ``s``, ascending."""
        g = self.graph
        return g.indices[g.indptr[s] : g.indptr[s + 1]]

    def check_indices(self, idx: Any, what: str = "centre") -> np.ndarray:
        """Validate contact indices: integers in range, with defined normals."""
        arr = np.asarray(idx)
        if arr.ndim != 1 or arr.size == 0:
            raise InputError(f"{what} indices must be a non-empty list of integers")
        if not np.issubdtype(arr.dtype, np.integer):
            if not np.all(np.mod(arr, 1) == 0):
                raise InputError(f"{what} indices must be integers, not {arr.tolist()}")
            arr = arr.astype(np.int64)
        bad = arr[(arr < 0) | (arr >= self.n_vertices)]
        if bad.size:
            raise InputError(
                f"{what} index {int(bad[0])} is out of range: the mesh has {self.n_vertices} "
                f"vertices (0..{self.n_vertices - 1})"
            )
        undefined = arr[~self.valid[arr]]
        if undefined.size:
            raise InputError(f"{what} vertex {int(undefined[0])} has an undefined normal")
        return arr.astype(np.int64)
