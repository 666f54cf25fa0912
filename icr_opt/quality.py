"""Grasp quality, every step an optimisation problem solved on any LP backend.

- :func:`inscribed_ball`: the largest origin-centred ball in ``{A w <= b}`` (Ferrari-Canny
  epsilon) and the Chebyshev ball (largest ball anywhere, with its centre), by LP.
- :func:`force_closure_lp`: the min-weight LP ``max t : W^T lambda = 0, 1^T lambda = 1,
  lambda >= t``, with the rank test.
- :func:`crosscheck_hull`: qhull's H-representation against support, extremality and
  ray-shooting LPs, as a report of the largest discrepancies.
- :func:`ray_epsilon_bound`: a hull-free upper bound on epsilon from ray-shooting LPs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .backends import DEFAULT_LP, solve
from .backends.problem import LinearProgram
from .exceptions import BackendError, SolverError
from .hull import WrenchSpace, linear_rank
from .tolerances import tol

__all__ = [
    "BallQuality",
    "ForceClosure",
    "CrossCheck",
    "build_inscribed_ball_lp",
    "inscribed_ball",
    "build_force_closure_lp",
    "force_closure_lp",
    "build_ray_lp",
    "ray_distances_lp",
    "ray_epsilon_bound",
    "crosscheck_hull",
    "random_directions",
]


def _need(sol: object, what: str, problem: LinearProgram | None = None) -> np.ndarray:
    """The ``x`` of an ``optimal`` answer, checked against ``problem``'s data
    (:meth:`LinearProgram.answer_fault`); anything else raises, never a number."""
    x = getattr(sol, "x", None)
    backend = getattr(sol, "backend", "?")
    if getattr(sol, "status", None) != "optimal":
        raise BackendError(f"{what}: the solver {backend} returned {getattr(sol, 'status', '?')}")
    if x is None:
        raise SolverError(f"{what}: the answer of {backend} does not check: no x")
    if problem is not None:
        fault = problem.answer_fault(sol, tol.lp_answer)  # type: ignore[arg-type]
        if fault is not None:
            raise SolverError(f"{what}: the answer of {backend} does not check: {fault}")
    return np.asarray(x)


@dataclass(frozen=True)
class BallQuality:
    """Inscribed radius at the origin (epsilon) and the Chebyshev ball."""

    epsilon: float
    chebyshev_radius: float
    chebyshev_center: np.ndarray
    backend: str


def build_inscribed_ball_lp(A: np.ndarray, b: np.ndarray, centered: bool) -> LinearProgram:
    """``max r`` s.t. ``A c + r ||a_j|| <= b`` (``c = 0`` when ``centered``), variables (c, r)."""
    norms = np.linalg.norm(A, axis=1)
    if centered:
        return LinearProgram(c=np.array([-1.0]), A_ub=norms[:, None], b_ub=b, lb=np.zeros(1))
    d = A.shape[1]
    return LinearProgram(
        c=np.r_[np.zeros(d), -1.0],
        A_ub=np.hstack([A, norms[:, None]]),
        b_ub=b,
        lb=np.r_[np.full(d, -np.inf), 0.0],
    )


def inscribed_ball(ws: WrenchSpace, backend: str | None = None, **opts: object) -> BallQuality:
    """Epsilon and the Chebyshev ball of a wrench space by LP over its H-representation.

    A flat or non-force-closure wrench space gives epsilon 0 (an answer, not an error).
    """
    backend = backend or DEFAULT_LP
    if ws.flat:
        return BallQuality(0.0, 0.0, np.zeros(6), backend)
    eps = 0.0  # the origin outside (or on) the hull: the centred LP is infeasible, epsilon 0
    if ws.force_closure:
        lp = build_inscribed_ball_lp(ws.A, ws.b, True)
        eps = float(_need(solve(lp, backend, **opts), "epsilon LP", lp)[0])
    lp = build_inscribed_ball_lp(ws.A, ws.b, False)
    y = _need(solve(lp, backend, **opts), "Chebyshev LP", lp)
    return BallQuality(max(eps, 0.0), float(y[-1]), y[:-1].copy(), backend)


@dataclass(frozen=True)
class ForceClosure:
    """Force closure by the rank test and the min-weight LP."""

    force_closure: bool
    rank: int
    min_weight: float


def build_force_closure_lp(W: np.ndarray) -> LinearProgram:
    """``max t`` s.t. ``W^T lambda = 0``, ``1^T lambda = 1``, ``lambda_i - t >= 0``."""
    m = len(W)
    A_eq = np.zeros((7, m + 1))
    A_eq[:6, :m] = W.T
    A_eq[6, :m] = 1.0
    A_ub = np.hstack([-np.eye(m), np.ones((m, 1))])
    return LinearProgram(
        c=np.r_[np.zeros(m), -1.0],
        A_ub=A_ub,
        b_ub=np.zeros(m),
        A_eq=A_eq,
        b_eq=np.r_[np.zeros(6), 1.0],
        lb=np.r_[np.zeros(m), -np.inf],
        ub=np.r_[np.ones(m), np.inf],
    )


def force_closure_lp(W: np.ndarray, backend: str | None = None, **opts: object) -> ForceClosure:
    """Force closure of a wrench set: ``rank W = 6`` and a strictly positive min weight.

    The origin is a strictly positive combination of all wrenches iff it is in the relative
    interior of their hull; with rank 6 that is the interior, i.e. force closure.
    """
    W = np.asarray(W, dtype=float).reshape(-1, 6)
    rank = linear_rank(W)
    lp = build_force_closure_lp(W)
    sol = solve(lp, backend or DEFAULT_LP, **opts)
    if sol.status == "infeasible":
        return ForceClosure(False, rank, 0.0)
    x = _need(sol, "force-closure LP", lp)
    t = float(x[-1])
    return ForceClosure(rank == 6 and t > tol.lp_feasibility, rank, t)


def random_directions(n: int, seed: int = 0, dim: int = 6) -> np.ndarray:
    """``n`` unit directions, uniform on the sphere, deterministic under ``seed``."""
    u = np.random.default_rng(seed).standard_normal((n, dim))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def build_ray_lp(W: np.ndarray, u: np.ndarray) -> LinearProgram:
    """Ray shooting: ``max s`` s.t. ``s u = W^T lambda``, ``1^T lambda = 1``, ``lambda >= 0``."""
    m = len(W)
    A_eq = np.zeros((7, m + 1))
    A_eq[:6, :m] = W.T
    A_eq[:6, m] = -u
    A_eq[6, :m] = 1.0
    return LinearProgram(
        c=np.r_[np.zeros(m), -1.0],
        A_eq=A_eq,
        b_eq=np.r_[np.zeros(6), 1.0],
        lb=np.r_[np.zeros(m), -np.inf],
        ub=np.r_[np.ones(m), np.inf],
    )


def ray_distances_lp(
    W: np.ndarray, U: np.ndarray, backend: str | None = None, **opts: object
) -> np.ndarray:
    """Distance from the origin to the boundary of ``conv(W)`` along each row of ``U``."""
    out = np.empty(len(U))
    for k, u in enumerate(U):
        lp = build_ray_lp(W, u)
        sol = solve(lp, backend or DEFAULT_LP, **opts)
        out[k] = float(_need(sol, "ray LP", lp)[-1]) if sol.status != "infeasible" else -np.inf
    return out


def ray_epsilon_bound(
    W: np.ndarray, n_directions: int = 200, seed: int = 0, backend: str | None = None
) -> float:
    """Hull-free upper bound on epsilon: ``min_u ray(u)`` over random directions.

    Any boundary point ``s u`` has ``u . (s u) = s``, so ``epsilon <= s`` for every ``u``.
    """
    return float(max(ray_distances_lp(W, random_directions(n_directions, seed), backend).min(), 0))


@dataclass
class CrossCheck:
    """Largest discrepancies between qhull's H-representation and the LPs."""

    support: float  # max_j |b_j - max_i a_j . w_i| (support LP)
    extreme: int  # reported vertices that the LP writes as a combination of the others
    ray: float  # max_u |ray_hull(u) - ray_lp(u)|
    epsilon_hull: float
    epsilon_lp: float
    epsilon_bound: float  # hull-free upper bound
    facets_checked: int
    vertices_checked: int
    directions: int
    tolerance: float

    @property
    def ok(self) -> bool:
        return (
            self.support <= self.tolerance
            and self.extreme == 0
            and self.ray <= self.tolerance * max(1.0, abs(self.epsilon_hull))
            and abs(self.epsilon_hull - self.epsilon_lp) <= self.tolerance
            and self.epsilon_bound >= self.epsilon_hull - self.tolerance
        )

    def as_dict(self) -> dict[str, object]:
        return {**asdict(self), "ok": self.ok}


def _support_lp(W: np.ndarray, a: np.ndarray) -> LinearProgram:
    m = len(W)
    return LinearProgram(
        c=-(W @ a), A_eq=np.ones((1, m)), b_eq=np.ones(1), lb=np.zeros(m), ub=np.ones(m)
    )


def _extreme_lp(W: np.ndarray, v: int) -> LinearProgram:
    others = np.delete(W, v, axis=0)
    m = len(others)
    A_eq = np.vstack([others.T, np.ones((1, m))])
    return LinearProgram(
        c=np.zeros(m), A_eq=A_eq, b_eq=np.r_[W[v], 1.0], lb=np.zeros(m), ub=np.ones(m)
    )


def crosscheck_hull(
    ws: WrenchSpace,
    backend: str | None = None,
    *,
    max_facets: int = 100,
    max_vertices: int = 50,
    n_directions: int = 50,
    seed: int = 0,
    tolerance: float = tol.crosscheck,
) -> CrossCheck:
    """Cross-check qhull's facets, vertices and ray distances with independent LPs.

    At most ``max_facets`` facets and ``max_vertices`` vertices are checked (a deterministic
    sample under ``seed``; all of them when there are fewer).
    """
    backend = backend or DEFAULT_LP
    rng = np.random.default_rng(seed)
    W = ws.W
    if ws.flat:
        return CrossCheck(0.0, 0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, tolerance)
    fj = np.arange(ws.n_facets)
    if len(fj) > max_facets:
        fj = np.sort(rng.choice(len(fj), max_facets, replace=False))
    sup = 0.0
    for j in fj:
        lp = _support_lp(W, ws.A[j])
        x = _need(solve(lp, backend), "support LP", lp)
        sup = max(sup, abs(ws.b[j] - float(ws.A[j] @ (W.T @ x))))
    vj = ws.vertices
    if len(vj) > max_vertices:
        vj = np.sort(rng.choice(vj, max_vertices, replace=False))
    # a duplicate of a vertex makes it a combination of "the others": compare distinct points
    extreme = 0
    for v in vj:
        Wd = np.delete(W, np.flatnonzero(np.all(W == W[v], axis=1) & (np.arange(len(W)) != v)), 0)
        vv = int(np.flatnonzero(np.all(Wd == W[v], axis=1))[0])
        if solve(_extreme_lp(Wd, vv), backend).status == "optimal":
            extreme += 1
    ball = inscribed_ball(ws, backend)
    if not ws.force_closure:  # rays from an origin outside the hull are undefined: skip them
        return CrossCheck(
            sup, extreme, 0.0, ws.inscribed_radius, ball.epsilon, 0.0, len(fj), len(vj), 0,
            tolerance,
        )  # fmt: skip
    U = random_directions(n_directions, seed)
    r_lp = ray_distances_lp(W, U, backend)
    r_hull = ws.ray_distance(U)
    ray = float(np.max(np.abs(r_lp - r_hull)))
    return CrossCheck(
        sup, extreme, ray, ws.inscribed_radius, ball.epsilon, float(max(r_lp.min(), 0)),
        len(fj), len(vj), n_directions, tolerance,
    )  # fmt: skip
