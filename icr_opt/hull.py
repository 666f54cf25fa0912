"""Grasp wrench space: the qhull convex hull of a wrench set as an H-representation (eq. 6).

The one H-representation convention everywhere is ``(A, b)`` with unit rows and ``A @ w <= b``
inside. A wrench set of rank < 6 (qhull's "initial simplex is flat") is an answer, not an error:
the :class:`WrenchSpace` is then *flat*, not force closure, with inscribed radius 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import ConvexHull, QhullError

from .tolerances import tol

__all__ = ["WrenchSpace", "compute_wrench_space", "affine_rank", "linear_rank"]

#: qhull options: scipy's default for dimension > 4 ("Qx", and "Qt" is always on).
QHULL_OPTIONS = "Qx"


def linear_rank(W: np.ndarray, rel: float = tol.rank_relative) -> int:
    """Rank of the wrench set ``W : (m, 6)`` as vectors (singular values above ``rel * s_max``)."""
    if len(W) == 0:
        return 0
    s = np.linalg.svd(np.asarray(W, dtype=float), compute_uv=False)
    return int((s > rel * max(s[0], 1e-300)).sum()) if s[0] > 0 else 0


def affine_rank(W: np.ndarray, rel: float = tol.rank_relative) -> int:
    """Dimension of the affine hull of ``W`` (6 means qhull can build a full hull)."""
    if len(W) < 2:
        return 0
    return linear_rank(W[1:] - W[0], rel)


@dataclass
class WrenchSpace:
    """The convex hull of a wrench set.

    Attributes
    ----------
    W : (m, 6) float
        All wrenches the hull was built from.
    point_of, edge_of : (m,) int
        For every wrench, the contact point and the cone edge it came from.
    A : (nf, 6) float
        Unit outward facet normals, duplicate coplanar facets merged.
    b : (nf,) float
        Facet offsets: ``A @ w <= b`` inside.
    vertices : (nv,) int
        Rows of ``W`` that are hull vertices, ascending.
    incidence : (nv, nf) sparse bool
        ``incidence[i, j]``: vertex ``vertices[i]`` lies on facet ``j``.
    n_simplices : int
        qhull's simplicial facet count (before merging).
    rank : int
        Linear rank of ``W``.
    """

    W: np.ndarray
    point_of: np.ndarray
    edge_of: np.ndarray
    A: np.ndarray
    b: np.ndarray
    vertices: np.ndarray
    incidence: sp.csr_matrix
    n_simplices: int
    rank: int

    @property
    def flat(self) -> bool:
        """True when the wrench set spans less than 6 dimensions (no 6D hull)."""
        return self.A.shape[0] == 0

    @property
    def n_facets(self) -> int:
        return int(self.A.shape[0])

    @property
    def inscribed_radius(self) -> float:
        """Origin-centred inscribed radius ``min_j b_j`` (Ferrari-Canny epsilon), 0 if not FC."""
        if self.flat or self.rank < 6:
            return 0.0
        return max(float(self.b.min()), 0.0)

    @property
    def force_closure(self) -> bool:
        """``rank W = 6`` and the origin strictly inside."""
        return (not self.flat) and self.rank == 6 and float(self.b.min()) > 0

    @property
    def vertex_points(self) -> np.ndarray:
        """The contact point of every hull vertex."""
        return self.point_of[self.vertices]

    def ray_distance(self, u: np.ndarray) -> np.ndarray:
        """Distance from the origin to the hull boundary along unit directions ``u : (k, 6)``."""
        u = np.atleast_2d(u)
        with np.errstate(divide="ignore"):
            t = np.where(self.A @ u.T > 0, self.b[:, None] / (self.A @ u.T), np.inf)
        return t.min(axis=0)


def compute_wrench_space(
    W: np.ndarray,
    point_of: np.ndarray | None = None,
    edge_of: np.ndarray | None = None,
    *,
    qhull_options: str = QHULL_OPTIONS,
    merge_tol: float = tol.facet_merge,
) -> WrenchSpace:
    """Convex hull of ``W : (m, 6)`` with qhull, as an H-representation with merged facets."""
    W = np.asarray(W, dtype=float).reshape(-1, 6)
    m = len(W)
    point_of = np.zeros(m, np.int64) if point_of is None else np.asarray(point_of, np.int64)
    edge_of = np.arange(m, dtype=np.int64) if edge_of is None else np.asarray(edge_of, np.int64)
    rank = linear_rank(W)

    def flat() -> WrenchSpace:
        return WrenchSpace(
            W, point_of, edge_of, np.zeros((0, 6)), np.zeros(0), np.zeros(0, np.int64),
            sp.csr_matrix((0, 0), dtype=bool), 0, rank,
        )  # fmt: skip

    if m < 7 or affine_rank(W) < 6:
        return flat()
    try:
        hull = ConvexHull(W, qhull_options=qhull_options)
    except QhullError:
        # qhull's own precision test can still call a nearly flat set flat
        return flat()
    eq = hull.equations
    nrm = np.linalg.norm(eq[:, :6], axis=1)
    eq = eq / nrm[:, None]
    key = np.round(eq / merge_tol).astype(np.int64) if merge_tol > 0 else eq
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    A = eq[first, :6]
    b = -eq[first, 6]
    simp = hull.simplices
    verts = np.unique(simp)
    local = np.searchsorted(verts, simp)
    rows = local.ravel()
    cols = np.repeat(inverse, simp.shape[1])
    inc = sp.csr_matrix((np.ones(len(rows), dtype=bool), (rows, cols)), shape=(len(verts), len(A)))
    inc.sum_duplicates()
    inc.data[:] = True
    return WrenchSpace(W, point_of, edge_of, A, b, verts, inc, int(len(simp)), rank)
