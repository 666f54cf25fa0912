"""Contact models: friction cones, primitive wrenches (eq. 4-5), soft fingers and patches (eq. 7).

Everything is vectorised over many contact points at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .exceptions import InputError
from .tolerances import tol

__all__ = [
    "ContactModel",
    "normal_rotations",
    "cone_edges",
    "primitive_wrenches",
    "wrench_matrix",
    "Patches",
    "compute_patches",
    "compute_patch",
    "patch_lists",
]


@dataclass(frozen=True)
class ContactModel:
    """Point contact with friction, optionally soft (torsional) and with a centre wrench.

    Parameters
    ----------
    mu : float
        Coulomb friction coefficient, > 0.
    cone_edges : int
        ``L``, the number of edges of the polyhedral cone, >= 3.
    center_wrench : bool
        Put the pure normal force first (icrcpp), giving ``L + 1`` wrenches per point.
    soft_mu : float or None
        Torsional friction coefficient of the soft-finger model: two more wrenches per point.
    """

    mu: float = 1.0
    cone_edges: int = 8
    center_wrench: bool = False
    soft_mu: float | None = None

    def __post_init__(self) -> None:
        from ._validate import integer, real

        real("the friction coefficient mu", self.mu, minimum=0.0, open_minimum=True)
        from ._limits import MAX_CONE_EDGES

        integer("the number of cone edges L", self.cone_edges, minimum=3, maximum=MAX_CONE_EDGES)
        if self.soft_mu is not None:
            real("the torsional friction soft_mu", self.soft_mu, minimum=0.0)

    @property
    def n_wrenches(self) -> int:
        """Primitive wrenches per point: ``L`` (+1 centre) (+2 soft)."""
        return int(self.cone_edges) + int(self.center_wrench) + (2 if self.soft_mu else 0)

    @property
    def half_angle(self) -> float:
        return float(np.arctan(self.mu))


def normal_rotations(normals: np.ndarray, angle_tol: float = tol.rotation_angle) -> np.ndarray:
    """Minimal rotations ``R_s`` taking ``e_z`` onto each unit normal (Rodrigues).

    Parameters
    ----------
    normals : (n, 3) float, unit rows

    Returns
    -------
    (n, 3, 3) float. Identity below ``angle_tol``; ``diag(1, -1, -1)`` within it of pi.
    """
    n = np.atleast_2d(np.asarray(normals, dtype=float))
    v = np.stack([-n[:, 1], n[:, 0], np.zeros(len(n))], axis=1)  # e_z x n
    s = np.linalg.norm(v, axis=1)
    c = n[:, 2]
    angle = np.arctan2(s, c)
    k = np.divide(v, s[:, None], out=np.zeros_like(v), where=s[:, None] > 0)
    K = np.zeros((len(n), 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -k[:, 2], k[:, 1]
    K[:, 1, 0], K[:, 1, 2] = k[:, 2], -k[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -k[:, 1], k[:, 0]
    R = np.eye(3) + np.sin(angle)[:, None, None] * K + (1 - np.cos(angle))[:, None, None] * (K @ K)
    R[angle < angle_tol] = np.eye(3)
    R[angle > np.pi - angle_tol] = np.diag([1.0, -1.0, -1.0])
    return R


def cone_edges(normals: np.ndarray, mu: float, L: int) -> np.ndarray:
    """Unit friction-cone edges ``f_l = R_s (sin a cos t_l, sin a sin t_l, cos a)``.

    ``a = atan(mu)``, ``t_l = -pi + 2 pi l / L``.

    Returns
    -------
    (n, L, 3) float
    """
    a = np.arctan(mu)
    t = -np.pi + 2.0 * np.pi * np.arange(L) / L
    local = np.stack([np.sin(a) * np.cos(t), np.sin(a) * np.sin(t), np.full(L, np.cos(a))], axis=1)
    R = normal_rotations(normals)
    return np.einsum("nij,lj->nli", R, local)


def primitive_wrenches(
    points: np.ndarray, normals: np.ndarray, lam: float, model: ContactModel
) -> np.ndarray:
    """Primitive wrenches ``w = (f, p x f / lambda)`` of every point (eq. 4-5).

    Parameters
    ----------
    points : (n, 3) float
        ``p_s``, relative to the wrench origin.
    normals : (n, 3) float
        Unit inward normals.
    lam : float
        Torque scale ``lambda``.
    model : ContactModel

    Returns
    -------
    (n, K, 6) float, ``K = model.n_wrenches``; order: [centre], cone edges, [soft +, soft -].
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    nrm = np.atleast_2d(np.asarray(normals, dtype=float))
    forces = cone_edges(nrm, model.mu, int(model.cone_edges))
    if model.center_wrench:
        forces = np.concatenate([nrm[:, None, :], forces], axis=1)
    torques = np.cross(p[:, None, :], forces)
    W = np.concatenate([forces, torques / lam], axis=2)
    if model.soft_mu:
        tn = np.cross(p, nrm)
        soft = [
            np.concatenate([nrm, (tn + sign * model.soft_mu * nrm) / lam], axis=1)
            for sign in (1.0, -1.0)
        ]
        W = np.concatenate([W, np.stack(soft, axis=1)], axis=1)
    return W


def wrench_matrix(W: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stack the wrenches of the points ``idx``: ``(m, 6)`` wrenches, their point and their edge."""
    idx = np.asarray(idx, dtype=np.int64)
    K = W.shape[1]
    return (
        W[idx].reshape(-1, 6),
        np.repeat(idx, K),
        np.arange(len(idx) * K, dtype=np.int64) % K,  # np.tile(np.arange(K), n), faster
    )


@dataclass(frozen=True)
class Patches:
    """Patches of many seeds, stored compactly as a CSR incidence (seeds x vertices).

    ``patches[i]`` is the ascending vertex array of the i-th seed's patch.
    """

    seeds: np.ndarray
    matrix: sp.csr_matrix

    def __len__(self) -> int:
        return len(self.seeds)

    def __getitem__(self, i: int) -> np.ndarray:
        m = self.matrix
        return m.indices[m.indptr[i] : m.indptr[i + 1]]

    @property
    def sizes(self) -> np.ndarray:
        return np.diff(self.matrix.indptr)


def _euclidean_patch(graph: sp.csr_matrix, vertices: np.ndarray, s: int, r: float) -> np.ndarray:
    """Vertices within Euclidean distance r of ``s``, reached through such vertices."""
    center = vertices[s]
    seen = {s}
    frontier = [s]
    indptr, indices = graph.indptr, graph.indices
    while frontier:
        nxt = []
        for u in frontier:
            nb = indices[indptr[u] : indptr[u + 1]]
            nb = nb[np.linalg.norm(vertices[nb] - center, axis=1) <= r]
            for z in nb.tolist():
                if z not in seen:
                    seen.add(z)
                    nxt.append(z)
        frontier = nxt
    return np.array(sorted(seen), dtype=np.int64)


def compute_patch(
    graph: sp.csr_matrix,
    vertices: np.ndarray,
    s: int,
    r: float,
    metric: str = "edge",
    valid: np.ndarray | None = None,
) -> np.ndarray:
    """``P(s, r)`` as an ascending vertex array (eq. 7). ``r = 0`` gives ``[s]``."""
    return compute_patches(graph, vertices, [s], r, metric, valid)[0]


def _csr64(graph: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``graph``'s CSR arrays as the compiled patch kernels read them (int64 indices, float64
    lengths), cached on the graph object, since converting a mesh's graph on every call cost
    about as much as the rest of a patch's set-up. Only for a :class:`~icr_opt.surface.Surface`'s
    graph (``symmetric=True`` in :func:`patch_lists`), which nothing changes in place."""
    key = (id(graph.indptr), id(graph.indices), id(graph.data), graph.nnz)
    got = graph.__dict__.get("_csr64")
    if got is None or got[0] != key:
        got = (key, _csr64_fresh(graph))
        graph.__dict__["_csr64"] = got
    return got[1]


def _csr64_fresh(graph: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_csr64` without the cache (a graph the caller may change)."""
    return (
        np.ascontiguousarray(graph.indptr, dtype=np.int64),
        np.ascontiguousarray(graph.indices, dtype=np.int64),
        np.ascontiguousarray(graph.data, dtype=np.float64),
    )


def patch_lists(
    graph: sp.csr_matrix,
    vertices: np.ndarray,
    seeds: np.ndarray | list[int],
    r: float,
    metric: str = "edge",
    valid: np.ndarray | None = None,
    chunk: int = 64,
    symmetric: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """The patches of :func:`compute_patches` as bare CSR arrays ``(indptr, indices)``, int64.

    Row ``i`` (``indices[indptr[i] : indptr[i + 1]]``) is ``P(seeds[i], r)``, ascending.
    ``symmetric=True`` promises that ``graph`` equals its transpose (as
    :func:`icr_opt.surface.edge_graph` builds it); the edge metric then runs the compiled
    Dijkstra (:func:`icr_opt._patch_kernels.edge_patches`, the same sets as scipy's, faster).
    """
    seeds = np.asarray(seeds, dtype=np.int64).ravel()
    if not (np.isfinite(r) and r >= 0):
        raise InputError(f"patch radius must be >= 0, not {r}")
    if metric not in ("edge", "euclidean"):
        raise InputError(f"patch metric must be 'edge' or 'euclidean', not {metric!r}")
    if r == 0:
        return np.arange(len(seeds) + 1, dtype=np.int64), seeds.copy()
    if metric == "edge" and symmetric:
        from ._patch_kernels import edge_patches

        gptr, gidx, glen = _csr64(graph)
        ptr, idx = edge_patches(gptr, gidx, glen, seeds, float(r * (1.0 + tol.patch_relative)))
    elif metric == "edge":
        from scipy.sparse import csgraph

        limit = r * (1.0 + tol.patch_relative)
        rows: list[np.ndarray] = []
        for start in range(0, len(seeds), chunk):
            part = seeds[start : start + chunk]
            dist = csgraph.dijkstra(graph, directed=False, indices=part, limit=limit)
            rows += [np.flatnonzero(d <= limit) for d in np.atleast_2d(dist)]
        ptr = np.concatenate([[0], np.cumsum([len(x) for x in rows])]).astype(np.int64)
        idx = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, np.int64)
    else:
        from ._patch_kernels import euclidean_patches

        gptr, gidx, _ = _csr64(graph) if symmetric else _csr64_fresh(graph)
        ptr, idx = euclidean_patches(
            gptr, gidx, np.ascontiguousarray(vertices, dtype=np.float64), seeds, float(r)
        )
    if valid is not None:  # each seed stays in its own patch
        from ._patch_kernels import keep_valid

        ptr, idx = keep_valid(
            np.ascontiguousarray(ptr, dtype=np.int64), np.ascontiguousarray(idx, dtype=np.int64),
            seeds, np.ascontiguousarray(valid, dtype=np.bool_),
        )  # fmt: skip
    return ptr.astype(np.int64, copy=False), idx


def compute_patches(
    graph: sp.csr_matrix,
    vertices: np.ndarray,
    seeds: np.ndarray | list[int],
    r: float,
    metric: str = "edge",
    valid: np.ndarray | None = None,
    chunk: int = 64,
    symmetric: bool = False,
) -> Patches:
    """Patches ``P(s, r)`` of many seeds (eq. 7), without a dense seeds x vertices array.

    Parameters
    ----------
    graph : (S, S) sparse
        Edge graph weighted by edge length (:func:`icr_opt.surface.edge_graph`).
    vertices : (S, 3) float
    seeds : (n,) int
    r : float
        Patch radius in the mesh's units, >= 0.
    metric : ``"edge"`` or ``"euclidean"``
        ``edge``: shortest edge-path length ``<= r (1 + 1e-9)`` (Dijkstra with a limit, in chunks
        of ``chunk`` seeds). ``euclidean``: within distance ``r`` of the seed and connected to it
        through such vertices.
    valid : (S,) bool, optional
        Vertices that may be contacts; others are left out of every patch.
    symmetric : bool
        ``graph`` equals its transpose (a :class:`~icr_opt.surface.Surface`'s graph does): the
        edge metric then runs the compiled Dijkstra (see :func:`patch_lists`).
    """
    seeds = np.asarray(seeds, dtype=np.int64).ravel()
    indptr, indices = patch_lists(graph, vertices, seeds, r, metric, valid, chunk, symmetric)
    data = np.ones(len(indices), dtype=bool)
    S = graph.shape[0]
    from ._sparse import csr

    return Patches(seeds, csr(data, indices, indptr, (len(seeds), S)))
