"""Inclusion tests: does a contact point (or a patch) fill a search zone?

Four tests, selectable by name, nest as

.. math:: \\text{simple} \\subseteq \\text{exact} \\subseteq \\text{exact-patch},
          \\qquad \\text{exact} \\subseteq \\text{coulomb}

as region sets, because each admits more wrenches than the one before:

``simple`` (Corollary 1, icrcpp ``Primitive``)
    some primitive wrench ``w_l(s)`` lies in ``S(v)``. Vectorised over points and zones.
``exact`` (Proposition 1, icrcpp ``Convex_Combination``)
    ``conv(W[s])`` meets ``S(v)``: an LP feasibility problem in the convex weights. ``simple`` and
    a per-constraint necessary test (``max_l a_j . w_l >= rho_j`` for every ``j``) run first; only
    undecided pairs reach the solver.
``exact-patch``
    ``conv(W[P(z)])`` meets ``S(v)``: a force anywhere in the patch, not at one point.
``coulomb``
    the circular cone's disc ``{f : n.f = cos a, ||f - (n.f) n|| <= sin a}`` (with the centre
    wrench: its hull with ``n``) mapped to wrenches meets ``S(v)``: an SOCP. The L-gon is inscribed
    in the disc, so ``exact`` implies ``coulomb``.

Every guarantee is one-sided: a point that passes is certified (the zone holds a wrench of that
contact, so the substituted grasp still contains the TWS); a failed or unsolved problem counts as
*not filled*, which only makes a region smaller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .backends.problem import LinearProgram, SecondOrderConeProgram, SOCone
from .exceptions import InputError
from .zones import SearchZones

__all__ = [
    "INCLUSION_TESTS",
    "InclusionStats",
    "simple_fill",
    "necessary_fill",
    "build_inclusion_lp",
    "convex_witness",
    "build_coulomb_socp",
    "coulomb_support",
]

INCLUSION_TESTS = ("simple", "exact", "exact-patch", "coulomb")


@dataclass
class InclusionStats:
    """How many (point, zone) pairs each filter decided.

    Attributes
    ----------
    simple, necessary : int
        Pairs decided by the simple test and by the necessary (per-constraint) filter.
    solved : int
        Problems handed to a solver (a retry on the fallback counts once more).
    feasible : int
        Problems whose final answer was ``optimal`` (filled).
    unsolved : int
        Problems with no answer from any backend tried (neither ``optimal`` nor ``infeasible``:
        an error, a raised exception, an iteration or time limit, an inaccurate status); each
        counts as *not filled*, which can only shrink a region.
    fallback : int
        Problems retried on the fallback backend because the primary gave no answer.
    witnessed : int
        LPs settled without a solver: an explicit convex combination of the cone's wrenches
        (their centroid or the midpoint of two) lies in the zone (:func:`convex_witness`).
    certified : int
        LPs settled without a solver by the compiled simplex (``certify=True``), each with a
        checked certificate: a convex combination in the zone, or a Farkas vector showing every
        combination misses it by more than ``tol.lp_certificate`` (in the compiled ``exact``
        growth the zone's last such vector is tried first, and counts here when it proves a
        neighbouring point's LP too).
    rejected : int
        ``optimal`` answers that did not check against the problem's data
        (:meth:`icr_opt.backends.problem.LinearProgram.answer_fault`): each counts as no answer
        (retried on the fallback, else unsolved), never as filled.
    infeasible_farkas, infeasible_trusted : int
        Final ``infeasible`` answers confirmed by a Farkas vector checked from the data (the
        compiled game of Proposition 1 proves that every convex combination misses a facet),
        and those taken on the solver's word (the SOCPs, and the LPs whose vector could not be
        found). Either only makes a region smaller.
    solve_s : float
        Seconds spent in solver calls.
    by_status : dict
        Primary-backend status -> count; the fallback's under ``"fallback:<status>"``.
    """

    simple: int = 0
    necessary: int = 0
    solved: int = 0
    feasible: int = 0
    unsolved: int = 0
    fallback: int = 0
    witnessed: int = 0
    certified: int = 0
    rejected: int = 0
    infeasible_farkas: int = 0
    infeasible_trusted: int = 0
    solve_s: float = 0.0
    by_status: dict[str, int] = field(default_factory=dict)

    def merge(self, other: InclusionStats) -> None:
        """Add ``other``'s counts into this one."""
        for k in (
            "simple", "necessary", "solved", "feasible", "unsolved", "fallback", "witnessed",
            "certified", "rejected", "infeasible_farkas", "infeasible_trusted", "solve_s",
        ):  # fmt: skip
            setattr(self, k, getattr(self, k) + getattr(other, k))
        for k, v in other.by_status.items():
            self.by_status[k] = self.by_status.get(k, 0) + v


def _sub_zones(zones: SearchZones, zsel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sub = zones.facets[zsel]
    return sub.indptr, sub.indices


@dataclass(frozen=True)
class ZoneBlock:
    """A set of zones restricted to the facets they use, ready for batched tests.

    ``M : (nz, nused)`` sparse float32 incidence, ``A : (nused, 6)``, ``rho : (nused,)``.
    """

    zsel: np.ndarray
    A: np.ndarray
    rho: np.ndarray
    M: sp.csr_matrix

    @classmethod
    def of(cls, zones: SearchZones, zsel: np.ndarray) -> ZoneBlock:
        sub = zones.facets[zsel]
        used, inv = np.unique(sub.indices, return_inverse=True)
        M = sp.csr_matrix(
            (np.ones(sub.nnz, np.float32), inv.ravel(), sub.indptr), shape=(len(zsel), len(used))
        )
        return cls(np.asarray(zsel), zones.A[used], zones.rho[used], M)


def simple_fill(
    Wp: np.ndarray,
    zones: SearchZones | ZoneBlock,
    zsel: np.ndarray | None = None,
    slack: float = 0.0,
    max_entries: int = 4_000_000,
) -> np.ndarray:
    """Corollary 1 for many points and zones at once.

    A wrench ``w`` lies in zone ``S(v)`` when ``a_j . w - rho_j >= slack`` for every facet ``j``
    of the zone. All facet values are computed as one matrix product and the violations are
    counted per zone by a sparse product, in column chunks of at most ``max_entries`` values.

    Parameters
    ----------
    Wp : (B, K, 6) float
        Primitive wrenches of ``B`` points.
    zones : SearchZones (with ``zsel``) or a prepared :class:`ZoneBlock`
    zsel : (nz,) int
        The zones to test (when ``zones`` is a :class:`SearchZones`).
    slack : float
        0, as in icrcpp: no tolerance.

    Returns
    -------
    (B, nz) bool: ``out[b, i]`` when some wrench of point ``b`` lies in zone ``i``.
    """
    block = zones if isinstance(zones, ZoneBlock) else ZoneBlock.of(zones, np.asarray(zsel))
    B, K, _ = Wp.shape
    nz = block.M.shape[0]
    if B == 0 or nz == 0:
        return np.zeros((B, nz), dtype=bool)
    Wf = Wp.reshape(-1, 6)
    step = max(K, (max_entries // max(len(block.A), 1)) // K * K)
    hit = np.empty((nz, B * K), dtype=bool)
    for c0 in range(0, B * K, step):
        V = block.A @ Wf[c0 : c0 + step].T
        fail = (V - block.rho[:, None] < slack).astype(np.float32)
        hit[:, c0 : c0 + step] = (block.M @ fail) == 0
    return hit.reshape(nz, B, K).any(axis=2).T


def necessary_fill(
    Wp: np.ndarray, zones: SearchZones, zsel: np.ndarray, slack: float = 0.0
) -> np.ndarray:
    """Per-constraint necessary test: ``max_l a_j . w_l >= rho_j`` for every ``j`` of the zone.

    ``Wp : (B, K, 6)``; returns ``(B, nz)`` bool. False proves ``conv(W[s])`` misses the zone.
    """
    B, K, _ = Wp.shape
    nz = len(zsel)
    indptr, indices = _sub_zones(zones, zsel)
    used, inv = np.unique(indices, return_inverse=True)
    # best value of each used facet over each point's wrenches: (nused, B)
    vals = (zones.A[used] @ Wp.reshape(-1, 6).T).reshape(len(used), B, K).max(axis=2)
    vals -= zones.rho[used][:, None]
    ok = vals[inv] >= slack  # (nnz, B)
    out = np.ones((B, nz), dtype=bool)
    deg = np.diff(indptr)
    has = deg > 0
    if has.any():
        bad = np.add.reduceat((~ok).astype(np.int32), indptr[:-1][has], axis=0)  # (nhas, B)
        out[:, has] = (bad == 0).T
    return out


def convex_witness(Ws: np.ndarray, Az: np.ndarray, rho_z: np.ndarray) -> bool:
    """A cheap sufficient test of Proposition 1: the centroid of ``Ws`` or the midpoint of two of
    its rows lies in the zone ``A_z w >= rho_z``. True proves ``conv(Ws)`` meets the zone (it
    names a point of both), so the LP is not needed; False says nothing."""
    K = len(Ws)
    i, j = np.triu_indices(K, 1)
    lam = np.zeros((K, 1 + len(i)))
    lam[:, 0] = 1.0 / K
    lam[i, 1 + np.arange(len(i))] = 0.5
    lam[j, 1 + np.arange(len(i))] = 0.5
    V = Az @ (Ws.T @ lam) - rho_z[:, None]
    return bool((V >= 0).all(axis=0).any())


def build_inclusion_lp(
    Ws: np.ndarray, Az: np.ndarray, rho_z: np.ndarray, *, prune: bool = True
) -> LinearProgram:
    """Proposition 1 as an LP feasibility problem.

    .. math:: \\exists \\lambda \\ge 0,\\; \\mathbf 1^T \\lambda = 1:\\;
              A_z W_s^T \\lambda \\ge \\rho_z

    Parameters
    ----------
    Ws : (K, 6) float
        The wrenches whose convex hull is tested (one point's cone, or a whole patch).
    Az : (m, 6) float, rho_z : (m,) float
        The zone ``A_z w >= rho_z``.
    prune : bool
        Drop the constraints that every wrench of ``Ws`` meets: they hold for every convex
        combination, so the feasible set is the same. A zone has hundreds to thousands of
        facets and a nearby cone violates only a few, so the LP shrinks to a handful of rows.
    """
    K = len(Ws)
    C = Az @ Ws.T
    if prune:
        keep = (C - rho_z[:, None]).min(axis=1) < 0
        C, rho_z = C[keep], rho_z[keep]
    return LinearProgram(
        c=np.zeros(K),
        A_ub=-C,
        b_ub=-rho_z,
        A_eq=np.ones((1, K)),
        b_eq=np.ones(1),
        lb=np.zeros(K),
        ub=np.ones(K),
    )


def _disc_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from .contact import normal_rotations

    R = normal_rotations(normal[None, :])[0]
    return R[:, 0], R[:, 1]


def coulomb_support(
    c: np.ndarray, normal: np.ndarray, mu: float, center_wrench: bool
) -> np.ndarray:
    """``max c . f`` over the disc (and ``n`` with the centre wrench), for rows ``c : (m, 3)``."""
    a = np.arctan(mu)
    cn = c @ normal
    tang = np.linalg.norm(c - np.outer(cn, normal), axis=1)
    best = cn * np.cos(a) + np.sin(a) * tang
    return np.maximum(best, cn) if center_wrench else best


def wrench_map(point: np.ndarray, lam: float) -> np.ndarray:
    """``G : (6, 3)`` with ``w = G f = (f, p x f / lambda)``."""
    px = np.array(
        [[0.0, -point[2], point[1]], [point[2], 0.0, -point[0]], [-point[1], point[0], 0.0]]
    )
    return np.vstack([np.eye(3), px / lam])


def build_coulomb_socp(
    point: np.ndarray,
    normal: np.ndarray,
    lam: float,
    mu: float,
    center_wrench: bool,
    Az: np.ndarray,
    rho_z: np.ndarray,
) -> SecondOrderConeProgram:
    """The circular-cone inclusion test as an SOCP feasibility problem in ``u = (x, y, t)``.

    The force is ``f = (1 - t) n + t cos(a) n + x e_1 + y e_2`` with ``||(x, y)|| <= t sin a``
    (``e_1, e_2`` the cone frame's tangent axes); ``t = 1`` without the centre wrench,
    ``t in [0, 1]`` with it. The zone is ``A_z G f >= rho_z``.
    """
    if not (np.isfinite(mu) and mu > 0):
        raise InputError(f"mu must be > 0, not {mu}")
    a = np.arctan(mu)
    e1, e2 = _disc_frame(normal)
    M = np.stack([e1, e2, (np.cos(a) - 1.0) * normal], axis=1)  # f = n + M u
    H = Az @ wrench_map(point, lam)  # (m, 3)
    cone = SOCone(
        F=np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        g=np.zeros(2),
        h=np.array([0.0, 0.0, np.sin(a)]),
        d=0.0,
    )
    lo_t = 0.0 if center_wrench else 1.0
    return SecondOrderConeProgram(
        c=np.zeros(3),
        A_ub=-(H @ M),
        b_ub=H @ normal - rho_z,
        lb=np.array([-np.inf, -np.inf, lo_t]),
        ub=np.array([np.inf, np.inf, 1.0]),
        cones=[cone],
    )
