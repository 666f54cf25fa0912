"""Object surface: vertices, inward normals, wrench origin, torque scale and the edge graph.

This is the first step of the pipeline. A contact index ``s`` is a 0-based vertex index of the mesh
as loaded with ``trimesh.load(path, process=False, force="mesh")`` (STL: then
``merge_vertices()``), so OBJ/PLY/OFF vertices keep their file order.
"""

from __future__ import annotations

import logging
import os
import re
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from .conventions import Conventions
from .exceptions import FaceIndexError, InputError, MeshError
from .tolerances import tol

__all__ = [
    "Surface",
    "load_mesh",
    "check_mesh",
    "inspect_mesh",
    "repair_normals",
    "edge_graph",
    "MeshWarning",
    "UndefinedNormalsWarning",
    "WindingWarning",
]


_log = logging.getLogger("icr_opt")
#: A mesh with this many faces says what it is doing (logger ``icr_opt``, level INFO; the
#: command line shows it unless ``--quiet``): its preparation takes a second or more.
_PROGRESS_FACES = 500_000


class MeshWarning(UserWarning):
    """The mesh is usable but degenerate somewhere (zero-area faces, duplicates, ...)."""


class UndefinedNormalsWarning(MeshWarning):
    """Some vertices have no defined normal and are excluded as contacts."""


class WindingWarning(MeshWarning):
    """Face winding is inconsistent or inverted, so face-derived normals point the wrong way."""


def load_mesh(path: str | os.PathLike[str], *, fix_normals: bool = False) -> Any:
    """Load any trimesh-readable file in file vertex order; raise :class:`MeshError` if it fails.

    ``fix_normals=True`` repairs the face winding with trimesh (see :func:`repair_normals`);
    vertex order is kept either way.
    """
    import trimesh

    if not isinstance(path, (str, os.PathLike)):
        raise MeshError(f"a mesh path must be a string or path, not {type(path).__name__}")
    path = os.fspath(path)
    if not isinstance(path, str):
        path = os.fsdecode(path)
    file_type = _mesh_file_type(path)
    obj = _read_obj_indices(path) if file_type == "obj" else None
    try:
        mesh = trimesh.load(path, file_type=file_type, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for unparsable files
        msg = " ".join(str(exc).split()) or type(exc).__name__
        if isinstance(exc, IndexError):
            msg = f"a face refers to a vertex that does not exist ({msg})"
        raise MeshError(f"could not read mesh {path}: {msg}") from exc
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"{path} holds no triangle mesh")
    if obj is not None:
        mesh = _in_file_order(mesh, obj, path)
    check_mesh(mesh, path)
    if path.lower().endswith(".stl"):
        mesh.merge_vertices()
    normals = _file_vertex_normals(path, mesh)
    if normals is not None:
        mesh.metadata[FILE_NORMALS_KEY] = normals
    if fix_normals:
        repair_normals(mesh)
    return mesh


#: ``mesh.metadata`` key of the loaded -> file vertex index map, set where they differ.
FILE_INDEX_KEY = "icr_opt_file_index"

_OBJ_V = re.compile(rb"^v[ \t]+([^\r\n]*)", re.M)
_OBJ_F = re.compile(rb"^f[ \t]+([^\r\n]*)", re.M)
_OBJ_REF = re.compile(rb"/[^\s]*")


def _read_obj_indices(path: str) -> np.ndarray | None:
    """An OBJ file's vertex coordinates, after checking that every face index names one of
    its vertices (OBJ counts from 1; ``-k`` is the k-th vertex before the face). Raises
    :class:`~icr_opt.exceptions.FaceIndexError` (an ``InputError``) naming the file and the
    first bad line (a 0-based file, say); None when
    the file cannot be read here (trimesh then says why)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError:
        return None
    vlines = _OBJ_V.findall(data)
    try:
        V = np.array([ln.split()[:3] for ln in vlines], dtype=float).reshape(-1, 3)
    except ValueError:
        return None  # malformed coordinates: trimesh's reader reports them
    faces = list(_OBJ_F.finditer(data))
    if not faces:
        return V
    refs = _OBJ_REF.sub(b"", b" ".join(m.group(1) for m in faces)).split()
    try:
        idx = np.array(refs, dtype=np.int64)
    except ValueError:
        return None
    n = len(V)
    if idx.size and (idx.min() >= 1 and idx.max() <= n):
        return V
    vpos = np.array([m.start() for m in _OBJ_V.finditer(data)], dtype=np.int64)
    for m in faces:  # the error path: find the first bad line
        before = int(np.searchsorted(vpos, m.start()))
        for tok in _OBJ_REF.sub(b"", m.group(1)).split():
            k = int(tok)
            if not (1 <= k <= n or -before <= k <= -1):
                line = data.count(b"\n", 0, m.start()) + 1
                text = m.group(0).decode("utf-8", "replace").strip()
                why = (
                    "OBJ vertex indices start at 1 (is the file 0-based?)"
                    if k == 0
                    else f"the file has {n} vertices"
                )
                raise FaceIndexError(
                    f"{path}, line {line}: face '{text}' refers to vertex {k}, which does not "
                    f"exist: {why}"
                )
    return V


def _in_file_order(mesh: Any, file_vertices: np.ndarray, path: str) -> Any:
    """The loaded OBJ ``mesh`` with its vertices in the file's order and numbering.

    trimesh drops vertices no face uses and splits a vertex that faces give different texture
    coordinates. Where every file vertex is used, the mesh is rebuilt on the file's vertex list,
    so an index means what it means in the file. Where some are unused, the loaded (shifted)
    numbering stays: a :class:`MeshWarning` names the count, and ``mesh.metadata`` keeps the
    loaded -> file index map (:data:`FILE_INDEX_KEY`), which the result JSON records."""
    import trimesh

    V = np.asarray(mesh.vertices, dtype=float)
    if V.shape == file_vertices.shape and np.array_equal(V, file_vertices):
        return mesh
    # each loaded vertex's file index, by equal coordinates (the first such file vertex)
    first: dict[tuple[float, ...], int] = {}
    for i, row in enumerate(map(tuple, file_vertices.tolist())):
        first.setdefault(row, i)
    file_index = np.array([first.get(row, -1) for row in map(tuple, V.tolist())], np.int64)
    if len(file_index) == 0 or file_index.min() < 0:
        return mesh  # not a renumbering of the file's vertices: leave trimesh's reading alone
    F = file_index[np.asarray(mesh.faces, dtype=np.int64)]
    used = np.zeros(len(file_vertices), bool)
    used[F.ravel()] = True
    if used.all():
        return trimesh.Trimesh(file_vertices.copy(), F, process=False)
    dropped = int((~used).sum())
    warnings.warn(
        f"{path}: {dropped} vertices of the file belong to no face and were dropped, so vertex "
        "indices refer to the mesh as loaded, not to the file (the result JSON maps them back: "
        "mesh.file_index)",
        MeshWarning,
        stacklevel=3,
    )
    mesh.metadata[FILE_INDEX_KEY] = file_index
    return mesh


def _mesh_file_type(path: str) -> str:
    """The format of a mesh file from its extension, after checking it is a regular file.

    Raises :class:`MeshError` for a missing file, a folder, a FIFO or device ("not a regular
    file") and a name without an extension (trimesh would take its folder for the type).
    """
    from ._inputs import check_input_file

    check_input_file(path, "mesh file", MeshError)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if not ext:
        raise MeshError(
            f"cannot tell the format of mesh file {path}: its name has no extension (rename it "
            "to .obj, .stl, .ply, .off, .glb, ...)"
        )
    return ext


def _check_coordinates(V: np.ndarray, name: str, scale: float | None = None) -> None:
    """Refuse coordinates whose squares or cubes (areas, volumes) would overflow a float, or
    whose squares would all underflow to zero."""
    from ._limits import MAX_COORDINATE

    big = float(np.abs(V).max()) if V.size else 0.0
    if 0.0 < big < 1.0 / MAX_COORDINATE:  # lengths' squares would underflow to 0
        if scale is not None and scale != 1.0:
            raise InputError(
                f"{name}: scale {scale:g} makes every coordinate smaller than "
                f"{1.0 / MAX_COORDINATE:g} (areas would underflow to 0): use a larger scale"
            )
        raise MeshError(
            f"{name}: every coordinate is below {1.0 / MAX_COORDINATE:g} (areas would underflow "
            "to 0): rescale the mesh"
        )
    if big > MAX_COORDINATE:
        if scale is not None and scale != 1.0:
            raise InputError(
                f"{name}: scale {scale:g} makes coordinates up to {big:.3g}, more than "
                f"{MAX_COORDINATE:g} (areas and volumes would overflow): use a smaller scale"
            )
        raise MeshError(
            f"{name}: coordinates up to {big:.3g} are too large (at most {MAX_COORDINATE:g}; "
            "areas and volumes would overflow): rescale the mesh"
        )


def check_mesh(mesh: Any, name: str = "mesh") -> None:
    """Raise :class:`MeshError` unless ``mesh`` is a triangle mesh icr_opt can work on.

    Refused: not a ``trimesh.Trimesh``, no vertices or faces (an empty, truncated or unreadable
    file), non-finite coordinates, faces that point at missing vertices, a single triangle or
    fewer than 4 vertices, and faces that all have zero area (no object surface to grasp).
    """
    import trimesh

    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"expected a trimesh.Trimesh, got {type(mesh).__name__}")
    _check_arrays(np.asarray(mesh.vertices), np.asarray(mesh.faces), name)


def _check_arrays(V: np.ndarray, F: np.ndarray, name: str) -> None:
    """:func:`check_mesh` on a mesh's vertex and face arrays."""
    if len(V) == 0 or len(F) == 0:
        raise MeshError(
            f"{name}: the mesh is empty ({len(V)} vertices, {len(F)} faces): an empty, "
            "truncated or unreadable file?"
        )
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise MeshError(f"{name}: expected (n, 3) vertices and (m, 3) triangles")
    if not np.issubdtype(V.dtype, np.number) or not np.all(np.isfinite(V)):
        raise MeshError(f"{name}: the mesh has non-finite vertex coordinates")
    _check_coordinates(V, name)
    if not np.issubdtype(F.dtype, np.integer) or F.min() < 0 or F.max() >= len(V):
        raise MeshError(f"{name}: a face refers to a vertex that does not exist")
    if len(F) < 2 or len(V) < 4:
        raise MeshError(
            f"{name}: {len(F)} face(s) on {len(V)} vertices is no object surface to grasp "
            "(a single triangle?)"
        )
    for part in (F[:1024], F):  # a few faces usually settle it
        tri = V[part]
        if np.any(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])):
            return
    raise MeshError(f"{name}: every face has zero area: there is no surface")


def repair_normals(mesh: Any) -> Any:
    """Make the face winding consistent and outward, in place (``trimesh.repair.fix_normals``).

    Only the order of the corners of some faces changes: vertex indices (the contact indices)
    stay as they are.
    """
    import trimesh

    trimesh.repair.fix_normals(mesh, multibody=True)
    return mesh


def inspect_mesh(vertices: np.ndarray, faces: np.ndarray, graph: sp.csr_matrix) -> dict[str, int]:
    """Counts of what is degenerate in a mesh, all cheap (numpy and one graph search).

    Returns
    -------
    dict with ``zero_area_faces``, ``duplicate_vertices`` (vertices that coincide with an earlier
    one), ``unreferenced_vertices``, ``non_manifold_edges`` (shared by more than two faces),
    ``boundary_edges``, ``components`` (connected by mesh edges, faces only),
    ``inconsistent_edges`` (a manifold edge both faces traverse in the same direction) and
    ``inverted_components`` (closed, consistently wound, negative volume: wound inward).
    """

    return _inspect(vertices, faces, graph)[0]


def _edge_ends(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The directed edges of every face, 0-1s then 1-2s then 2-0s: ``(tail, head)``, (3m,) each."""
    F = np.asarray(faces, dtype=np.int64)
    return (
        np.concatenate([F[:, 0], F[:, 1], F[:, 2]]),
        np.concatenate([F[:, 1], F[:, 2], F[:, 0]]),
    )


def _count_duplicate_rows(V: np.ndarray) -> int:
    """Rows equal to an earlier row (``len(V) - len(np.unique(V, axis=0))``, by one lexsort)."""
    if len(V) < 2:
        return 0
    Vs = V[np.lexsort(V.T[::-1])]
    return int((Vs[1:] == Vs[:-1]).all(axis=1).sum())


@dataclass
class _Edges:
    """The undirected edges of a mesh (degenerate ones, ``a-a``, left out), each an int64 key
    ``min * n + max``, ascending; how many faces hold each, and how many of those traverse it
    from ``min`` to ``max``; and whether the mesh is watertight as trimesh defines it (every
    edge, degenerate ones included, in exactly two faces)."""

    keys: np.ndarray
    count: np.ndarray
    forward: np.ndarray
    watertight: bool


def _edge_table(faces: np.ndarray, n: int) -> _Edges:
    """:class:`_Edges` of ``faces`` on ``n`` vertices: one 1-D sort of ``3 m`` int64 keys
    (``np.unique`` over rows sorts structured records, many times slower)."""
    tail, head = _edge_ends(faces)
    lo, hi = np.minimum(tail, head), np.maximum(tail, head)
    keep = lo != hi
    degenerate = lo[~keep]
    key = lo[keep] * n + hi[keep]
    forward_flag = tail[keep] < head[keep]
    order = np.argsort(key)
    ks = key[order]
    if ks.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return _Edges(empty, empty, empty, False)
    start = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))
    count = np.diff(np.append(start, ks.size))
    forward = np.add.reduceat(forward_flag[order].astype(np.int64), start)
    watertight = bool(np.all(count == 2))
    if watertight and degenerate.size:
        watertight = bool(np.all(np.unique(degenerate, return_counts=True)[1] == 2))
    return _Edges(ks[start], count, forward, watertight)


#: Meshes with at most this many edges are labelled by :func:`_components` (numpy) rather than
#: ``scipy.sparse.csgraph``, whose import (through ``scipy.sparse.linalg`` and ``scipy.linalg``)
#: costs more than the difference up to about this size (``benchmarks.startup``; figures in
#: ``docs/performance.md``).
_NUMPY_COMPONENTS_EDGES = 500_000


def _components(n: int, keys: np.ndarray) -> tuple[int, np.ndarray]:
    """``scipy.sparse.csgraph.connected_components`` of the undirected graph on ``n`` vertices
    with the edge keys ``keys`` (``min * n + max``, :class:`_Edges`): the number of components
    and each vertex's label, components numbered by their smallest vertex, as csgraph numbers
    them. Each root (a vertex that is its own parent; parents are never larger than their
    vertex) takes the smallest root across each edge, then every vertex jumps to its root,
    until no edge joins two roots."""
    a, b = keys // n, keys % n
    parent = np.arange(n)
    while True:
        pa, pb = parent[a], parent[b]
        cross = pa != pb
        if not cross.any():
            break
        pa, pb = pa[cross], pb[cross]
        np.minimum.at(parent, np.maximum(pa, pb), np.minimum(pa, pb))
        while True:
            up = parent[parent]
            if np.array_equal(up, parent):
                break
            parent = up
    roots = parent == np.arange(n)
    return int(roots.sum()), np.cumsum(roots)[parent] - 1


def _inspect(
    vertices: np.ndarray,
    faces: np.ndarray,
    graph: sp.csr_matrix,
    edges: _Edges | None = None,
) -> tuple[dict[str, int], bool]:
    """:func:`inspect_mesh`, and whether the mesh is watertight (see :class:`_Edges`). Given
    ``edges``, ``graph`` must be the graph of their keys (:func:`_graph_of`)."""
    V, F = vertices, faces
    n = len(V)
    tri = V[F]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    extent = float(np.ptp(V, axis=0).max()) or 1.0
    zero_area = ~(area2 > 1e-14 * extent**2)  # also catches NaN
    n_duplicates = _count_duplicate_rows(V)
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True

    e = _edge_table(F, n) if edges is None else edges
    count, forward, watertight = e.count, e.forward, e.watertight
    inconsistent = (count == 2) & ((forward == 0) | (forward == 2))

    if edges is not None and len(edges.keys) <= _NUMPY_COMPONENTS_EDGES:
        n_comp, label = _components(n, edges.keys)
    else:
        from scipy.sparse import csgraph

        n_comp, label = csgraph.connected_components(graph, directed=False)
    n_isolated = int((~used).sum())
    inverted = 0
    if count.size and np.all(count == 2) and not inconsistent.any():
        comp_of_face = label[F[:, 0]]
        vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
        per = np.bincount(comp_of_face, weights=vol, minlength=n_comp)
        inverted = int((per < 0).sum())
    info = {
        "zero_area_faces": int(zero_area.sum()),
        "duplicate_vertices": n_duplicates,
        "unreferenced_vertices": n_isolated,
        "non_manifold_edges": int((count > 2).sum()),
        "boundary_edges": int((count == 1).sum()),
        "components": int(n_comp - n_isolated),
        "inconsistent_edges": int(inconsistent.sum()),
        "inverted_components": inverted,
    }
    return info, watertight


def _volume_and_center(mesh: Any) -> tuple[float, np.ndarray]:
    """``mesh.volume`` and ``mesh.center_mass``, bit for bit: the same operations as
    ``trimesh.triangles.mass_properties`` (the divergence theorem on each triangle, about an
    offset near the mesh), without the inertia, which is most of its cost on a large mesh."""
    tri = np.asarray(mesh.triangles, dtype=np.float64)
    crosses = mesh.triangles_cross  # trimesh's, of the triangles before the offset
    sample = tri[:: len(tri) // 10 + 1].reshape((-1, 3))
    offset = (sample.min(axis=0) + sample.max(axis=0)) / 2.0
    # the corners as contiguous arrays: the same values and operations, in the same order
    t0, t1, t2 = (np.ascontiguousarray(tri[:, k, :]) - offset for k in range(3))
    f1 = t0 + t1 + t2
    squares = t0**2 + t1**2
    f2 = squares + t0 * t1 + t2 * f1
    integral = np.zeros((4, len(f1)))
    integral[0] = crosses[:, 0] * f1[:, 0]
    integral[1:4] = (crosses * f2).T
    integrated = integral.sum(axis=1) / np.array([6, 24, 24, 24], dtype=np.float64)
    volume = float(integrated[0])
    with np.errstate(all="ignore"):
        center = integrated[1:4] / integrated[0] + offset
    return volume, center


def _warn_degenerate(
    name: str, info: dict[str, int], face_normals: bool, stacklevel: int = 3
) -> None:
    """One warning per kind of degeneracy that changes what the user gets (``stacklevel`` as
    :func:`warnings.warn`'s, counted from this function)."""
    hint = "pass fix_normals=True (icr-opt: --fix-normals) to repair the winding"
    if info["zero_area_faces"]:
        warnings.warn(
            f"{name}: {info['zero_area_faces']} faces have zero area and give no normal "
            "(excluded from the vertex normals)",
            MeshWarning,
            stacklevel=stacklevel,
        )
    if info["duplicate_vertices"]:
        warnings.warn(
            f"{name}: {info['duplicate_vertices']} vertices coincide with another vertex; mesh "
            "edges do not join the copies, so patches and regions do not cross between them",
            MeshWarning,
            stacklevel=stacklevel,
        )
    if info["non_manifold_edges"]:
        warnings.warn(
            f"{name}: {info['non_manifold_edges']} edges are shared by more than two faces "
            "(non-manifold)",
            MeshWarning,
            stacklevel=stacklevel,
        )
    if info["components"] > 1:
        warnings.warn(
            f"{name}: the mesh has {info['components']} connected components; patches and "
            "regions stay in the component of their centre",
            MeshWarning,
            stacklevel=stacklevel,
        )
    if face_normals and info["inconsistent_edges"]:
        warnings.warn(
            f"{name}: inconsistent face winding ({info['inconsistent_edges']} edges joined by "
            f"faces wound alike), so some face normals point the wrong way; {hint}",
            WindingWarning,
            stacklevel=stacklevel,
        )
    if face_normals and info["inverted_components"]:
        warnings.warn(
            f"{name}: {info['inverted_components']} closed component(s) are wound inward "
            f"(negative volume), so their inward normals would point outward; {hint}",
            WindingWarning,
            stacklevel=stacklevel,
        )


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
    return _graph_of(vertices, _edge_table(faces, len(vertices)).keys)


def _graph_of(vertices: np.ndarray, keys: np.ndarray) -> sp.csr_matrix:
    """:func:`edge_graph` from the edge keys of :class:`_Edges`."""
    n = len(vertices)
    e = np.stack([keys // n, keys % n], axis=1)
    w = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    # a zero-length edge must still connect: csgraph drops explicit zeros
    w = np.maximum(w, np.finfo(float).tiny)
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    return sp.csr_matrix((np.concatenate([w, w]), (rows, cols)), shape=(n, n))


def _surface_options(conventions: Conventions | str, scale: Any) -> tuple[Conventions, float]:
    """The conventions and the scale of :meth:`Surface.from_mesh`, checked."""
    if isinstance(conventions, str):
        conventions = Conventions.from_profile(conventions)
    if not isinstance(conventions, Conventions):
        raise InputError(
            f"conventions must be a profile name or Conventions, not {type(conventions).__name__}"
        )
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise InputError(f"scale must be a positive number, not {scale!r}") from None
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be a positive number, not {scale}")
    return conventions, scale


class _DeferredMesh:
    """The ``trimesh.Trimesh`` of a mesh file that was read without trimesh
    (:mod:`icr_opt._plain_obj`), loaded by :func:`load_mesh` on first use of
    :attr:`Surface.mesh`; ``vertices`` (before the scale) and ``faces`` are what was read."""

    def __init__(self, path: str, vertices: np.ndarray, faces: np.ndarray) -> None:
        self.path, self.vertices, self.faces = path, vertices, faces

    def load(self) -> Any:
        mesh = load_mesh(self.path)
        V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        if not (
            V.shape == self.vertices.shape
            and F.shape == self.faces.shape
            and np.array_equal(V, self.vertices)
            and np.array_equal(F, self.faces)
        ):
            raise MeshError(f"{self.path} changed after it was read")
        return mesh


def _realised(mesh: Any) -> Any:
    """``mesh``, a :class:`_DeferredMesh` loaded."""
    return mesh.load() if isinstance(mesh, _DeferredMesh) else mesh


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
    diagnostics : dict
        What :func:`inspect_mesh` found degenerate, and ``undefined_normals``.
    mesh : trimesh.Trimesh or None
        The mesh as loaded (before ``scale``). A plain OBJ file read without trimesh (by
        :func:`icr_opt.datasets.load_surface`) gets it from :func:`load_mesh` on first use.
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
    diagnostics: dict[str, int] = field(default_factory=dict)

    @classmethod
    def from_mesh(
        cls,
        mesh: Any,
        conventions: Conventions | str = "paper",
        *,
        scale: float = 1.0,
        name: str = "mesh",
        fix_normals: bool = False,
    ) -> Surface:
        """Build a surface from a ``trimesh.Trimesh`` (vertex order is kept as it is).

        Degenerate parts are answered, not refused: vertices without a defined normal are
        excluded as contacts, and zero-area faces, duplicate vertices, non-manifold edges,
        several components and inconsistent or inverted winding are reported as
        :class:`MeshWarning` (counts in :attr:`diagnostics`). ``fix_normals=True`` repairs the
        winding of a copy of ``mesh`` with trimesh first.

        Raises
        ------
        MeshError
            See :func:`check_mesh`; also when every vertex lies at the wrench origin.
        InputError
            A bad ``scale`` or ``conventions``.
        """
        conventions, scale = _surface_options(conventions, scale)
        check_mesh(mesh, name)
        if fix_normals:
            mesh = repair_normals(mesh.copy())
        V = np.asarray(mesh.vertices, dtype=float)
        F = np.asarray(mesh.faces, dtype=np.int64)
        return cls._from_arrays(
            V, F, conventions, scale, name, mesh, lambda: _stored_vertex_normals(mesh)
        )

    @classmethod
    def _from_arrays(
        cls,
        V: np.ndarray,
        F: np.ndarray,
        conventions: Conventions,
        scale: float,
        name: str,
        mesh: Any,
        stored_normals: Any,
        stacklevel: int = 3,
    ) -> Surface:
        """:meth:`from_mesh` after its checks: ``V`` (n, 3) float and ``F`` (m, 3) int64 are the
        checked mesh's arrays before the scale, ``stored_normals()`` the normals its file stores
        (or None). ``mesh`` is the ``trimesh.Trimesh``, or a :class:`_DeferredMesh` where the
        conventions need nothing of trimesh (file normals and a given or zero origin)."""
        V = V * float(scale)
        _check_coordinates(V, name, scale)
        big = len(F) >= _PROGRESS_FACES
        if big:
            _log.info("%s: %d faces: edges, normals and the wrench origin ...", name, len(F))
        edges = _edge_table(F, len(V))
        graph = _graph_of(V, edges.keys)
        info, watertight = _inspect(V, F, graph, edges)
        _warn_degenerate(name, info, conventions.normals == "faces", stacklevel + 1)

        if conventions.normals == "file":
            N = stored_normals()
            if N is None:
                raise MeshError(
                    f"{name}: normals='file' but the mesh stores no vertex normals "
                    "(use normals='faces')"
                )
            N = N.copy()
        else:
            import trimesh

            mesh = _realised(mesh)
            with np.errstate(all="ignore"):
                N = -trimesh.geometry.weighted_vertex_normals(
                    len(V), F, mesh.face_normals, mesh.face_angles
                )
        length = np.linalg.norm(N, axis=1)
        valid = np.isfinite(length) & (length > tol.normal_length)
        N = np.where(valid[:, None], N / np.where(valid, length, 1.0)[:, None], 0.0)
        n_bad = int((~valid).sum())
        info["undefined_normals"] = n_bad
        if n_bad:
            warnings.warn(
                f"{name}: {n_bad} vertices have undefined normals and are excluded as contacts",
                UndefinedNormalsWarning,
                stacklevel=stacklevel,
            )
        if not valid.any():
            raise MeshError(f"{name}: no vertex has a defined normal, so none can be a contact")

        if isinstance(conventions.origin, tuple):
            origin = np.asarray(conventions.origin, dtype=float)
        elif conventions.origin == "zero":
            origin = np.zeros(3)
        else:
            # centre of mass needs a closed mesh with a volume; a flat one has none
            mesh = _realised(mesh)
            volume, center = _volume_and_center(mesh) if watertight else (0.0, None)
            solid = abs(volume) > 0
            origin = np.asarray(center if solid else mesh.centroid, dtype=float) * scale
        from ._limits import MAX_COORDINATE

        if not float(np.abs(origin).max()) <= MAX_COORDINATE:
            raise InputError(
                f"{name}: the wrench origin {origin.tolist()} is too far out (coordinates at "
                f"most {MAX_COORDINATE:g})"
            )
        lam = float(np.linalg.norm(V - origin, axis=1).max())
        if not (np.isfinite(lam) and lam > 0):
            raise MeshError(f"{name}: every vertex lies at the origin")
        surf = cls(V, F, N, valid, origin, lam, conventions, name, mesh, info)
        surf.__dict__["graph"] = graph  # the cached property, already computed
        return surf

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        conventions: Conventions | str = "paper",
        *,
        scale: float = 1.0,
        fix_normals: bool = False,
    ) -> Surface:
        """Load a mesh file (OBJ, STL, PLY, OFF, ... anything trimesh reads)."""
        mesh = load_mesh(path)
        return cls.from_mesh(
            mesh, conventions, scale=scale, name=os.fspath(path), fix_normals=fix_normals
        )

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    def _mesh_metadata(self) -> dict[str, Any]:
        """``mesh.metadata``, without loading a deferred mesh (a plain OBJ file's reading keeps
        the file's numbering and stores its normals in :attr:`normals`: nothing to say)."""
        mesh = self.__dict__.get("_mesh")
        if mesh is None or isinstance(mesh, _DeferredMesh):
            return {}
        return dict(getattr(mesh, "metadata", None) or {})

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
        try:
            arr = np.asarray(idx)
        except (TypeError, ValueError):  # ragged nesting
            arr = np.asarray(None)
        if arr.ndim != 1 or arr.size == 0:
            raise InputError(
                f"{what} indices must be a non-empty list of integers, not {_short(idx)}"
            )
        kind = arr.dtype.kind  # 'i'/'u' integers, 'f' floats (numpy's issubdtype is slower)
        if kind not in "iuf":
            raise InputError(f"{what} indices must be integers, not {_short(idx)}")
        if kind == "f":
            if not np.all(np.mod(arr, 1) == 0):
                raise InputError(f"{what} indices must be integers, not {arr.tolist()}")
            arr = arr.astype(np.int64)
        n = self.n_vertices
        vals = arr.tolist()  # a few centres: Python's min and max beat numpy's masks
        if min(vals) < 0 or max(vals) >= n:
            bad = next(v for v in vals if v < 0 or v >= n)
            raise InputError(
                f"{what} index {int(bad)} is out of range: the mesh has {n} vertices (0..{n - 1})"
            )
        arr = arr.astype(np.int64)
        if not self.valid[arr].all():
            undefined = arr[~self.valid[arr]]
            raise InputError(f"{what} vertex {int(undefined[0])} has an undefined normal")
        return arr


def _get_mesh(self: Surface) -> Any:
    mesh = self.__dict__.get("_mesh")
    if isinstance(mesh, _DeferredMesh):
        mesh = self.__dict__["_mesh"] = mesh.load()
    return mesh


def _set_mesh(self: Surface, mesh: Any) -> None:
    self.__dict__["_mesh"] = mesh


# ``Surface.mesh``: the ``trimesh.Trimesh``, loaded on first use where the surface was read
# without trimesh (a property over the dataclass field, which stays the constructor's argument)
Surface.mesh = property(  # type: ignore[assignment,method-assign]
    _get_mesh, _set_mesh, doc="The ``trimesh.Trimesh`` (or None)."
)


def _short(x: Any, n: int = 60) -> str:
    text = repr(x)
    return text if len(text) <= n else text[: n - 3] + "..."
