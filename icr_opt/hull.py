"""Grasp wrench space: the qhull convex hull of a wrench set as an H-representation (eq. 6).

The one H-representation convention everywhere is ``(A, b)`` with unit rows and ``A @ w <= b``
inside. A wrench set of rank < 6 (qhull's "initial simplex is flat") is an answer, not an error:
the :class:`WrenchSpace` is then *flat*, not force closure, with inscribed radius 0.

Small sets in general position (point-contact grasps: 28 wrenches) are hulled by the compiled
Quickhull of :mod:`icr_opt._smallhull`, which proves its answer is qhull's or refuses it (then
qhull runs): see :data:`SMALL_HULL_WRENCHES`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import _lapack  # noqa: F401  (the kernels' BLAS and LAPACK, see icr_opt._lapack)
from ._sparse import csr
from .exceptions import InputError
from .tolerances import tol

__all__ = ["WrenchSpace", "compute_wrench_space", "affine_rank", "linear_rank"]

#: qhull options by default: scipy's for dimension > 4 (``Qx``, exact pre-merges; ``Qt`` is always
#: on). The ``icrcpp`` convention profile uses ``Q0`` (no pre-merging), as icrcpp does: on the
#: reference models it gives the very facets of ``Qx``, faster (our own merge of coplanar facets
#: follows), but on meshes with flat regions, such as the built-in cup, it stops with a precision
#: error after most of the work.
QHULL_OPTIONS = "Qx"
#: Tried in turn (those not already tried) when qhull stops with a precision or topology error:
#: ``Qx`` (pre-merges), then ``Qx Q12``, which allows the wide merge of QH6271 ("wide merge due
#: to dupridge", seen on nearly coplanar patch wrenches), as qhull suggests.
RETRY_OPTIONS = ("Qx", "Qx Q12")
#: Wrench sets of at most this many wrenches are hulled by the compiled Quickhull of
#: :mod:`icr_opt._smallhull` when it can certify its answer, qhull otherwise (and always for
#: other ``qhull_options`` than these). Its hull is qhull's (the same simplices; equations
#: within 1e-13), and faster than qhull on point-contact grasps; larger patch grasps gain less
#: and are refused more often (points within 1e-10 of a facet, flat patches), each refusal
#: costing part of a qhull run, so they go to qhull (``benchmarks.perf``; figures in
#: ``docs/performance.md``). Only asked for by :func:`icr_opt.grasp.grasp_spaces`
#: (``compute_wrench_space(..., small_hull=True)``).
SMALL_HULL_WRENCHES = 64
SMALL_HULL_OPTIONS = ("Q0", "Qx")
#: The certificate's margin, relative to the largest coordinate: every point that is not a
#: vertex of a facet must lie this far below it (the reference models' closest come within
#: 6e-10; qhull's roundoff is about 1e-15).
SMALL_HULL_EPS = 1e-10
#: Odd multipliers of the row hash in :func:`icr_opt._hull_kernels.normalize_and_hash`.
_MIX = np.random.default_rng(0x1C4).integers(1, 2**62, size=7, dtype=np.int64) | 1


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


#: :func:`surely_full_rank` answers only for at most this many wrenches (the Gram matrices'
#: rounding, about ``m * 6 * 1.1e-16`` of the largest eigenvalue, stays below 1e-12).
GRAM_RANK_WRENCHES = 1024


def surely_full_rank(W: np.ndarray, rel: float = tol.rank_relative) -> bool:
    """True when :func:`linear_rank` and :func:`affine_rank` of ``W`` are certainly both 6, by
    the eigenvalues of the two 6 x 6 Gram matrices (:func:`icr_opt._hull_kernels.gram_full_rank`):
    ``lambda_min > max(1e-10, (1e3 rel)^2) lambda_max``, so that ``s_min / s_max`` exceeds
    ``rel`` a thousandfold even after the Gram matrices' rounding. False means "ask the SVDs"
    (a flat or ill-conditioned set, or more than :data:`GRAM_RANK_WRENCHES` wrenches); on small
    sets this test is several times cheaper than the two SVDs."""
    if not 7 <= len(W) <= GRAM_RANK_WRENCHES:
        return False
    from ._hull_kernels import gram_full_rank

    return bool(gram_full_rank(W, max(1e-10, (1e3 * rel) ** 2)))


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
    facet_vertices : (nf, nv) sparse bool
        ``facet_vertices[j, i]``: vertex ``vertices[i]`` lies on facet ``j``.
    n_simplices : int
        qhull's simplicial facet count (before merging).
    rank : int
        Linear rank of ``W``.
    incidence : (nv, nf) sparse bool
        The transpose of ``facet_vertices``, each row's facets ascending: a property, built on
        first use (region growth never needs it; on a large hull it costs as much as a tenth of
        qhull's time).
    """

    W: np.ndarray
    point_of: np.ndarray
    edge_of: np.ndarray
    A: np.ndarray
    b: np.ndarray
    vertices: np.ndarray
    facet_vertices: sp.csr_matrix
    n_simplices: int
    rank: int
    _incidence: sp.csr_matrix | None = field(default=None, repr=False, compare=False)
    _degrees: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def incidence(self) -> sp.csr_matrix:
        """``(nv, nf)`` CSR: the facets of every vertex, ascending (built once, on demand)."""
        if self._incidence is None:
            inc = self.facet_vertices.T.tocsr()
            inc.sort_indices()
            self._incidence = inc
        return self._incidence

    def facet_vertex_incidence(self) -> sp.csr_matrix:
        """``(nf, nv)`` CSR: the (local) vertices of every facet."""
        return self.facet_vertices

    def vertex_degrees(self) -> np.ndarray:
        """``(nv,)`` int64: how many facets each vertex lies on (without building
        :attr:`incidence`)."""
        if self._degrees is None:
            fv = self.facet_vertices
            self._degrees = np.bincount(fv.indices, minlength=fv.shape[1]).astype(np.int64)
        return self._degrees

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


def _coplanar_groups(eq: np.ndarray, merge_tol: float) -> np.ndarray:
    """Group id of every facet equation; equations equal after rounding to ``merge_tol`` share one.

    Rows are hashed to one integer each (a 1-D sort instead of a row-wise one); a hash collision
    is detected by comparing the rounded rows and then the exact row-wise grouping is used.
    """
    if len(eq) == 0 or merge_tol <= 0:
        return np.arange(len(eq))
    key = np.round(eq / merge_tol).astype(np.int64)
    mix = np.random.default_rng(0x1C4).integers(1, 2**62, size=key.shape[1], dtype=np.int64) | 1
    with np.errstate(over="ignore"):
        h = (key * mix).sum(axis=1)
    hs = np.sort(h)
    if not (hs[1:] == hs[:-1]).any():  # all distinct: nothing to merge (the usual case)
        return np.arange(len(eq))
    _, first, inverse = np.unique(h, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    if not np.array_equal(key[first][inverse], key):
        _, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.ravel()
    # number groups in order of first appearance, so unmerged facets keep qhull's order
    _, first, inverse = np.unique(inverse, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.ravel()]


def _certified_hull(W: np.ndarray, qhull_options: str) -> tuple[np.ndarray, np.ndarray] | None:
    """``(simplices, equations)`` of ``W``'s hull from :func:`icr_opt._smallhull.small_hull`,
    or None where qhull must run (too many wrenches, other options, a refused certificate)."""
    if len(W) > SMALL_HULL_WRENCHES or qhull_options not in SMALL_HULL_OPTIONS:
        return None
    from ._smallhull import FULL, OK, small_hull
    from .guard import estimate_hull

    X = np.ascontiguousarray(W, dtype=np.float64)
    cap = 4 * estimate_hull(len(X)).facets + 64  # facets made: about 2.5 x those kept
    for _ in range(3):
        status, simp, eq = small_hull(X, SMALL_HULL_EPS, cap)
        if status != FULL:
            break
        cap *= 4
    return (simp, eq) if status == OK else None


def compute_wrench_space(
    W: np.ndarray,
    point_of: np.ndarray | None = None,
    edge_of: np.ndarray | None = None,
    *,
    qhull_options: str = QHULL_OPTIONS,
    merge_tol: float = tol.facet_merge,
    small_hull: bool = False,
) -> WrenchSpace:
    """Convex hull of ``W : (m, 6)`` with qhull, as an H-representation with merged facets.

    With ``small_hull`` a set of at most :data:`SMALL_HULL_WRENCHES` wrenches is hulled by the
    certified compiled Quickhull first (the same facets, or a refusal and then qhull). It pays
    only on sets in general position: :func:`icr_opt.grasp.grasp_spaces` asks for it when the
    contact model gives them (a refusal costs about a third of qhull's time, and the kernel's
    first compilation on a machine about 10 s).

    Raises
    ------
    InputError
        ``W`` is not an ``(m, 6)`` array of real numbers, or holds NaN or infinite entries.
    """
    try:
        W = np.asarray(W, dtype=float)
    except (TypeError, ValueError):
        raise InputError("wrenches must be real numbers, an (m, 6) array") from None
    if W.size == 0:
        W = W.reshape(0, 6)
    if W.ndim != 2 or W.shape[1] != 6:
        raise InputError(f"wrenches must be an (m, 6) array, not shape {W.shape}")
    if not np.isfinite(W).all():
        raise InputError("the wrench set holds NaN or infinite entries")
    m = len(W)
    point_of = np.zeros(m, np.int64) if point_of is None else np.asarray(point_of, np.int64)
    edge_of = np.arange(m, dtype=np.int64) if edge_of is None else np.asarray(edge_of, np.int64)
    full = surely_full_rank(W)  # both ranks 6 without the SVDs (the usual case)
    rank = 6 if full else linear_rank(W)

    def flat() -> WrenchSpace:
        return WrenchSpace(
            W, point_of, edge_of, np.zeros((0, 6)), np.zeros(0), np.zeros(0, np.int64),
            sp.csr_matrix((0, 0), dtype=bool), 0, rank,
        )  # fmt: skip

    if not full and (m < 7 or affine_rank(W) < 6):
        return flat()
    simplicial = _certified_hull(W, qhull_options) if small_hull else None
    if simplicial is not None:
        simp, eq = simplicial
    else:
        # scipy.spatial only here: a certified small hull (point contacts) needs none of it
        from scipy.spatial import ConvexHull, QhullError

        hull = None
        for options in dict.fromkeys((qhull_options, *RETRY_OPTIONS)):
            try:
                hull = ConvexHull(W, qhull_options=options)
                break
            except QhullError:
                # a precision error without pre-merging, or a "dupridge" topology error on a
                # full-rank set: retry with merging, then with qhull's advice (Q12); if that
                # fails too, qhull's own precision test calls the set flat
                continue
        if hull is None:
            return flat()
        eq = np.ascontiguousarray(hull.equations, dtype=np.float64)
        simp = np.ascontiguousarray(hull.simplices)  # int32 from scipy, read as it is
    from ._hull_kernels import coplanar_groups, hull_vertices, merged_incidence, normalize_and_hash

    nf, d = simp.shape
    # unit normals in place; a merge is possible only when two rounded rows hash alike
    h, clash, A1, b1 = normalize_and_hash(eq, float(merge_tol) if merge_tol > 0 else 1.0, _MIX)
    verts, local, deg = hull_vertices(simp, m)
    nv = len(verts)
    if merge_tol > 0 and clash and nf:
        inverse, n_groups = coplanar_groups(eq, float(merge_tol), h)  # = _coplanar_groups
    else:
        n_groups = nf
    inc = None  # the vertex -> facet incidence: built here only when merging needs it
    degrees = None
    if n_groups == nf:  # nothing to merge (the usual case): facet j is simplex j
        degrees = deg
        A, b = A1, b1
        fv = csr(
            np.ones(nf * d, dtype=bool), local, np.arange(0, nf * d + 1, d, dtype=np.int32),
            (nf, nv),
        )  # fmt: skip
    else:  # each merged facet keeps the equation of its first simplex
        first, fptr, fidx, vptr, vidx, degrees = merged_incidence(local, inverse, n_groups, nv, d)
        A, b = np.ascontiguousarray(eq[first, :6]), -eq[first, 6]
        ones = np.ones(len(fidx), dtype=bool)
        fv = csr(ones, fidx, fptr, (n_groups, nv))
        inc = csr(ones.copy(), vidx, vptr, (nv, n_groups))
    return WrenchSpace(W, point_of, edge_of, A, b, verts, fv, int(nf), rank, inc, degrees)
