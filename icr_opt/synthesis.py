"""Prototype grasp synthesis for any mesh: centre points with a large ``d_I``.

The regions of Algorithm 1 grow around a prototype grasp, and the larger the inscribed radius
``d_I`` of the centre points' GWS, the more room the task leaves (the ball TWS is ``alpha d_I``).
:func:`prototype` finds one:

- **near hints** (one approximate fingertip position per finger): each is snapped to the nearest
  vertex with a defined normal, then refined by edge-neighbour ascent within a geodesic
  ``window`` of its snapped vertex: steepest ascent of the proxy, as the built-in objects'
  synthesis does (:func:`icr_opt.objects.synthesize_grasp`, which calls :func:`steepest_ascent`
  here too), then first-improvement ascent of the tilted cone and of the contact model itself;
- **no hints**: a global search from many random starts (vertices drawn by surface area). Each
  climbs a coarse-to-fine ascent whose moves jump anywhere within a Euclidean step that halves
  until it reaches the edge length, then a short edge-neighbour ascent under a finer proxy. The
  contact model itself then ranks the ends: the best few distinct ones climb further by
  first-improvement edge-neighbour ascent, and the best of those further still; the best grasp
  found is reported.

Three scores, each for what it is cheap enough to do:

- the *proxy*, for the climbs: the signed inscribed radius with 3-edge cones (12 wrenches for 4
  fingers, hulled by the compiled Quickhull of :mod:`icr_opt._smallhull` in about 0.1 ms);
- the *tilted 4-edge cone*, for the end of each climb: its edges lie at four of the model's edge
  azimuths (all of them for L = 4; every other one for L = 8), so it sees how the polygonal cone
  is turned on the surface, which decides ``d_I`` on thin objects such as the pencil; its edges
  alternate between two cone angles 2.5 % apart, so the compiled Quickhull takes it (about 0.3 ms);
- the *contact model itself*, for the ranking and the last climbs: qhull with joggled input
  (``QJ``, 1-3 ms for 24-32 wrenches; within 1e-10 of ``d_I`` on force-closure grasps); the
  reported ``d_I`` is the grasp's exact hull.

Many short climbs beat a few long ones: the local optima come in families (on the pencil, the three
pairs of opposite hexagon edges, only one of which lines up with the 8-edge cone), and a search
must reach the best family from some start. ``benchmarks/prototype.py`` measures the search
against random sampling and exhaustive search.

The score of a grasp that is not force closure is negative (minus the origin's distance outside
the hull), so an ascent from such a start is pulled towards force closure; a flat wrench set
scores ``-inf``. Every choice is drawn from ``numpy.random.default_rng(seed)``: the same seed
gives the same grasp.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from .exceptions import InputError
from .surface import Surface

__all__ = [
    "PrototypeGrasp",
    "prototype",
    "snap_distinct",
    "snap_points",
    "steepest_ascent",
    "signed_radius",
    "parse_points",
]

Score = Callable[[np.ndarray], float]


@dataclass
class PrototypeGrasp:
    """A synthesised prototype grasp.

    Attributes
    ----------
    centers : (F,) int64
        Vertex indices, one per finger.
    inscribed_radius : float
        ``d_I`` under the requested contact model (0 when not force closure).
    force_closure : bool
    method : ``"near"`` or ``"global"``
    targets : (F, 3) float or None
        The ``near`` hints, as given.
    snapped : (F,) int64 or None
        The vertex each hint snapped to, before refinement.
    snap_distances : (F,) float or None
        Distance from each hint to its snapped vertex.
    window : float or None
        The geodesic refinement window of the ``near`` search.
    evaluations : dict
        Grasps scored by the proxy and by the contact model itself.
    seconds : float
    """

    centers: np.ndarray
    inscribed_radius: float
    force_closure: bool
    method: str
    targets: np.ndarray | None = None
    snapped: np.ndarray | None = None
    snap_distances: np.ndarray | None = None
    window: float | None = None
    seed: int = 0
    evaluations: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    parameters: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The ``prototype --json`` document's ``prototype`` section."""

        def lst(x: np.ndarray | None) -> list | None:
            return None if x is None else np.asarray(x).tolist()

        return {
            "centers": [int(c) for c in self.centers],
            "inscribed_radius": float(self.inscribed_radius),
            "force_closure": bool(self.force_closure),
            "method": self.method,
            "near": lst(self.targets),
            "snapped": lst(self.snapped),
            "snap_distances": lst(self.snap_distances),
            "window": self.window,
            "seed": int(self.seed),
            "evaluations": dict(self.evaluations),
            "seconds": float(self.seconds),
            "parameters": dict(self.parameters),
        }


# -- points and snapping ----------------------------------------------------------------------


def parse_points(text: str, what: str = "--points") -> np.ndarray:
    """``"x,y,z;x,y,z;..."`` as an ``(n, 3)`` float array; :class:`InputError` if malformed."""
    rows = [r for r in str(text).replace(" ", "").split(";") if r != ""]
    out = []
    for r in rows:
        try:
            xyz = [float(v) for v in r.split(",")]
        except ValueError:
            xyz = []
        if len(xyz) != 3 or not np.all(np.isfinite(xyz)):
            raise InputError(
                f"{what} takes points x,y,z separated by ';', e.g. \"0,40,50;0,-40,50\"; got {r!r}"
            )
        out.append(xyz)
    if not out:
        raise InputError(f"{what} needs at least one point x,y,z")
    return np.asarray(out, dtype=float)


def snap_points(surface: Surface, points: Any) -> tuple[np.ndarray, np.ndarray]:
    """The nearest vertex with a defined normal to each point, and the distance to it.

    Parameters
    ----------
    surface : Surface
    points : (n, 3) float
        In the surface's coordinates (after its ``scale``).

    Returns
    -------
    index : (n,) int64
    distance : (n,) float
    """
    from scipy.spatial import cKDTree

    P = np.atleast_2d(np.asarray(points, dtype=float))
    if P.ndim != 2 or P.shape[1] != 3 or not np.all(np.isfinite(P)):
        raise InputError("points must be a finite (n, 3) array")
    valid = np.flatnonzero(surface.valid)
    dist, k = cKDTree(surface.vertices[valid]).query(P)
    return valid[np.asarray(k, dtype=np.int64)], np.asarray(dist, dtype=float)


def snap_distinct(
    surface: Surface, points: Any, what: str = "points"
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`snap_points`, refusing two points that snap to one vertex (one finger each).

    Raises
    ------
    InputError
        Naming the two points (from 1) and the vertex, with ``what`` as the option's name.
    """
    idx, dist = snap_points(surface, points)
    seen: dict[int, int] = {}
    for k, i in enumerate(idx.tolist()):
        if i in seen:
            raise InputError(
                f"{what} {seen[i] + 1} and {k + 1} snap to the same vertex {i}: give points "
                "apart, on the surface (see icr-opt inspect for the mesh's size)"
            )
        seen[i] = k
    return idx, dist


# -- scores -----------------------------------------------------------------------------------


def signed_radius(W: np.ndarray, small: bool = False, joggle: bool = False) -> float:
    """Signed inscribed radius of ``conv(W)``, ``W : (m, 6)``: ``d`` when the origin is inside,
    minus its distance outside the nearest facet plane when not, ``-inf`` when flat.

    ``small=True`` tries the compiled Quickhull first (sets in general position only).
    ``joggle=True`` runs qhull with ``QJ`` (the points moved by about 1e-11 of their size, so no
    facets are merged): about twice as fast on cone wrenches, whose edges are coplanar, and within
    1e-10 of ``d`` for a force-closure grasp.
    """
    X = np.ascontiguousarray(W, dtype=np.float64)
    if small:
        from ._smallhull import OK, small_hull
        from .hull import SMALL_HULL_EPS

        status, _, eq = small_hull(X, SMALL_HULL_EPS, 64 * len(X) + 256)
        if status == OK and len(eq):
            return float(-eq[:, -1].max())
    from scipy.spatial import ConvexHull, QhullError

    from .hull import QHULL_OPTIONS

    try:
        hull = ConvexHull(X, qhull_options="QJ" if joggle else QHULL_OPTIONS)
    except QhullError:  # flat wrench set
        return -np.inf
    return float(-hull.equations[:, -1].max())  # unit normals: b = -offset


class _Scorer:
    """Cached signed radius of a grasp ``centers -> W[centers]``; counts its hulls."""

    def __init__(self, W: np.ndarray, small: bool, joggle: bool = False) -> None:
        self.W = W
        self.small = small
        self.joggle = joggle
        self.cache: dict[tuple[int, ...], float] = {}

    def __call__(self, c: np.ndarray) -> float:
        key = tuple(np.asarray(c, dtype=np.int64).tolist())
        got = self.cache.get(key)
        if got is None:
            if len(set(key)) < len(key):  # two fingers on one vertex: not a grasp of F fingers
                got = -np.inf
            else:
                W = self.W[list(key)].reshape(-1, 6)
                got = signed_radius(W, self.small, self.joggle)
            self.cache[key] = got
        return got


def _moves(
    graph: sp.csr_matrix, cur: np.ndarray, allowed: np.ndarray | None
) -> list[tuple[int, int]]:
    """The single-finger moves from ``cur``: ``(f, v)`` for every edge-neighbour ``v`` of finger
    ``f``'s vertex (where ``allowed[f, v]``, when given), by finger, then by vertex index."""
    moves: list[tuple[int, int]] = []
    for f in range(len(cur)):
        nb = graph.indices[graph.indptr[cur[f]] : graph.indptr[cur[f] + 1]]
        if allowed is not None:
            nb = nb[allowed[f, nb]]
        moves += [(f, int(v)) for v in np.sort(nb)]
    return moves


def steepest_ascent(
    score: Score,
    graph: sp.csr_matrix,
    start: np.ndarray,
    allowed: np.ndarray | None = None,
    max_iter: int = 50,
) -> tuple[np.ndarray, float]:
    """Steepest ascent of ``score`` over single-finger moves to an edge-neighbour.

    At every step all moves of one finger to an edge-neighbour of its current vertex (where
    ``allowed[f, v]``, when given) are scored; the best strictly improving move is made (ties:
    lowest finger, then lowest vertex index). It stops when no move improves the score, or after
    ``max_iter`` moves.

    Returns
    -------
    centers : (F,) int64
    score : float
    """
    cur = np.asarray(start, dtype=np.int64).copy()
    best = score(cur)
    for _ in range(max_iter):
        move: tuple[float, int, int] | None = None
        for f, v in _moves(graph, cur, allowed):
            trial = cur.copy()
            trial[f] = v
            q = score(trial)
            if q > best and (move is None or q > move[0]):
                move = (q, f, v)
        if move is None:
            break
        best, f, v = move
        cur[f] = v
    return cur, best


def first_ascent(
    score: Score,
    graph: sp.csr_matrix,
    start: np.ndarray,
    rng: np.random.Generator,
    budget: int,
    allowed: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """First-improvement ascent of ``score`` over single-finger moves to an edge-neighbour.

    The moves of every finger to an edge-neighbour of its vertex (where ``allowed[f, v]``, when
    given) are tried in an order drawn from ``rng``; the first that improves the score strictly
    is made, and the next round starts from there. It stops at a local maximum (no move
    improves), or once ``budget`` grasps new to ``score``'s cache have been scored.

    Returns
    -------
    centers : (F,) int64
    score : float
    """
    cur = np.asarray(start, dtype=np.int64).copy()
    best = score(cur)
    cache = getattr(score, "cache", None)
    spent0 = len(cache) if cache is not None else 0
    while cache is None or len(cache) - spent0 < budget:
        moves = _moves(graph, cur, allowed)
        for k in rng.permutation(len(moves)):
            f, v = moves[k]
            trial = cur.copy()
            trial[f] = v
            q = score(trial)
            if q > best:
                best, cur = q, trial
                break
        else:
            break  # a local maximum
    return cur, best


def _tilted_cone_wrenches(surface: Surface, mu: float) -> np.ndarray:
    """Wrenches of a 4-edge cone whose edges alternate between the friction angles
    ``a (1 + 0.025)`` and ``a (1 - 0.025)``, ``a = atan(mu)``, at the azimuths of the model's
    edges ``t_l = -pi + 2 pi l / 4``. An untilted cone's edges are coplanar, which the compiled
    Quickhull refuses; these are in general position. ``(n, 4, 6)``."""
    from .contact import normal_rotations

    a = np.arctan(mu) * (1.0 + 0.025 * np.array([1.0, -1.0, 1.0, -1.0]))
    t = -np.pi + 2.0 * np.pi * np.arange(4) / 4
    local = np.stack([np.sin(a) * np.cos(t), np.sin(a) * np.sin(t), np.cos(a)], axis=1)
    forces = np.einsum("nij,lj->nli", normal_rotations(surface.normals), local)
    torques = np.cross(surface.points[:, None, :], forces) / surface.lam
    return np.concatenate([forces, torques], axis=2)


#: Global search, in the order the steps run (see ``benchmarks/prototype.py``): each climb tries
#: ``CLIMB_MOVES`` candidates a finger a round and halves its step after ``CLIMB_PATIENCE`` idle
#: rounds; the tilted-cone ascent of each climb's end scores at most ``REFINE_BUDGET`` new grasps;
#: the best ``SHORTLIST`` distinct ends by the tilted cone are ranked by the contact model, whose
#: first-improvement ascent then scores ``TRY_BUDGET`` new grasps from each of the best
#: ``TRIED_ENDS``, and ``polish`` more from each of the best ``POLISHED_ENDS`` of those.
CLIMB_MOVES, CLIMB_PATIENCE = 3, 1
REFINE_BUDGET = 25
SHORTLIST = 16
TRIED_ENDS, TRY_BUDGET = 4, 25
POLISHED_ENDS = 2


# -- the search -------------------------------------------------------------------------------


def _vertex_areas(surface: Surface) -> np.ndarray:
    """A third of the area of the faces around each vertex."""
    V, F = surface.vertices, surface.faces
    a = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    out = np.zeros(len(V))
    for k in range(3):
        np.add.at(out, F[:, k], a / 3.0)
    return out


def _median_edge(surface: Surface) -> float:
    data = surface.graph.data
    data = data[np.isfinite(data) & (data > 0)]
    return float(np.median(data)) if len(data) else 0.0


def _climb(
    score: Score,
    start: np.ndarray,
    points: np.ndarray,
    pool: np.ndarray,
    tree: Any,
    steps: Sequence[float],
    rng: np.random.Generator,
    moves: int,
    patience: int,
) -> tuple[np.ndarray, float]:
    """Coarse-to-fine ascent: at each step length, ``moves`` random candidates per finger within
    that Euclidean distance of its vertex (``tree`` holds the positions of ``pool``); the best
    improving candidate of all fingers is taken, and a step length is left after ``patience``
    rounds without improvement."""
    cur = start.copy()
    best = score(cur)
    balls: dict[tuple[int, float], list[int]] = {}
    for step in steps:
        idle = 0
        while idle < patience:
            move: tuple[float, int, int] | None = None
            for f in range(len(cur)):
                key = (int(cur[f]), step)
                near = balls.get(key)
                if near is None:
                    near = balls[key] = tree.query_ball_point(points[cur[f]], step)
                if len(near) <= 1:
                    continue
                pick = rng.choice(len(near), size=min(moves, len(near)), replace=False)
                for k in np.sort(pick):
                    v = int(pool[near[k]])
                    trial = cur.copy()
                    trial[f] = v
                    q = score(trial)
                    if q > best and (move is None or q > move[0]):
                        move = (q, f, v)
            if move is None:
                idle += 1
                continue
            best, f, v = move
            cur[f] = v
            idle = 0
    return cur, best


def prototype(
    surface: Surface,
    fingers: int | None = None,
    near: Any = None,
    seed: int = 0,
    *,
    mu: float = 1.0,
    cone_edges: int = 8,
    soft_mu: float | None = None,
    center_wrench: bool | None = None,
    window: float | None = None,
    samples: int = 64,
    starts: int = 64,
    polish: int = 80,
    max_pool: int = 20_000,
) -> PrototypeGrasp:
    """A force-closure prototype grasp with a large ``d_I``, for any mesh.

    Parameters
    ----------
    surface : Surface
    fingers : int, optional
        Number of fingers (default 4; with ``near``, the number of hints).
    near : (F, 3) float, optional
        Approximate fingertip positions in the surface's coordinates, one per finger: each is
        snapped to its nearest valid vertex and refined within ``window`` along the surface.
        Without it the whole surface is searched.
    seed : int
        Seed of every random choice (a non-negative integer); the same seed gives the same
        grasp.
    mu, cone_edges, soft_mu, center_wrench
        The contact model ``d_I`` is measured with (``center_wrench``: the surface's
        conventions when None).
    window : float, optional
        With ``near``: how far (shortest edge-path length, mesh units) each finger may move from
        its snapped vertex; default 5 % of the bounding-box diagonal. 0 keeps the snapped
        vertices.
    samples, starts : int
        Global search: random grasps drawn (by area), and how many of them (the best by the
        proxy) climb.
    polish : int
        Grasps scored by the contact model in the last edge-neighbour ascent: of each of the
        best ``POLISHED_ENDS`` ends in the global search; of the one grasp with ``near``.
    max_pool : int
        Global search: at most this many vertices (drawn by area) are candidates.

    Returns
    -------
    PrototypeGrasp

    Raises
    ------
    InputError
        Bad parameters, or a mesh with fewer valid vertices than fingers.
    """
    from ._limits import MAX_PROTOTYPE_SAMPLES, MAX_PROTOTYPE_STARTS
    from ._validate import integer, real
    from .contact import ContactModel
    from .grasp import surface_wrenches
    from .hull import compute_wrench_space

    t0 = time.perf_counter()
    seed = integer("the seed", seed, minimum=0)
    targets = None
    if near is not None:
        targets = np.atleast_2d(np.asarray(near, dtype=float))
        if targets.ndim != 2 or targets.shape[1] != 3 or not np.all(np.isfinite(targets)):
            raise InputError("near must be finite points, one (x, y, z) per finger")
        if fingers is not None and int(fingers) != len(targets):
            raise InputError(f"{len(targets)} near points for {fingers} fingers: give one each")
        fingers = len(targets)
    F = integer("the number of fingers", 4 if fingers is None else fingers, minimum=2)
    samples = integer("samples", samples, minimum=1, maximum=MAX_PROTOTYPE_SAMPLES)
    starts = integer("starts", starts, minimum=1, maximum=MAX_PROTOTYPE_STARTS)
    polish = integer("polish", polish, minimum=0)
    cw = surface.conventions.center_wrench if center_wrench is None else bool(center_wrench)
    model = ContactModel(mu, cone_edges, cw, soft_mu)
    proxy_model = ContactModel(mu, 3, False, None)
    valid = np.flatnonzero(surface.valid)
    if len(valid) < F:
        raise InputError(f"the mesh has {len(valid)} contact vertices, fewer than {F} fingers")
    exact = _Scorer(surface_wrenches(surface, model), small=False, joggle=True)
    proxy = _Scorer(surface_wrenches(surface, proxy_model), small=True)
    refine = _Scorer(_tilted_cone_wrenches(surface, mu), small=True)
    diag = float(np.linalg.norm(np.ptp(surface.vertices, axis=0)))
    rng = np.random.default_rng(seed)
    snapped = dist = None
    if targets is not None:
        w = 0.05 * diag if window is None else real("the window", window, minimum=0.0)
        snapped, dist = snap_points(surface, targets)
        if len(set(snapped.tolist())) < F:
            raise InputError(
                f"two near points snap to the same vertex ({snapped.tolist()}): give one point "
                "per finger, apart"
            )
        from scipy.sparse import csgraph

        reach = csgraph.dijkstra(surface.graph, directed=False, indices=snapped, limit=w)
        allowed = np.isfinite(np.atleast_2d(reach)) & surface.valid[None, :]
        cur, _ = steepest_ascent(proxy, surface.graph, snapped, allowed, max_iter=10_000)
        cur, _ = first_ascent(refine, surface.graph, cur, rng, budget=10_000, allowed=allowed)
        cur, _ = first_ascent(exact, surface.graph, cur, rng, budget=polish, allowed=allowed)
        method, window_used = "near", w
    else:
        area = _vertex_areas(surface)[valid]
        prob = area / area.sum() if area.sum() > 0 else None
        pool = valid
        if len(valid) > max_pool:
            pool = np.sort(rng.choice(valid, size=max_pool, replace=False, p=prob))
            prob = _vertex_areas(surface)[pool]
            prob = prob / prob.sum()
        cand = np.stack([rng.choice(pool, size=F, replace=False, p=prob) for _ in range(samples)])
        scores = np.array([proxy(c) for c in cand])
        order = np.argsort(-scores, kind="stable")
        from scipy.spatial import cKDTree

        tree = cKDTree(surface.vertices[pool])
        edge = _median_edge(surface)
        steps: list[float] = []
        s = diag / 4
        while s > 2 * edge and len(steps) < 12:
            steps.append(s)
            s /= 2
        ends: dict[tuple[int, ...], tuple[float, np.ndarray]] = {}  # distinct, in order found
        for i in order[:starts]:
            end, _ = _climb(
                proxy,
                cand[i],
                surface.vertices,
                pool,
                tree,
                steps,
                rng,
                CLIMB_MOVES,
                CLIMB_PATIENCE,
            )
            end, q = first_ascent(refine, surface.graph, end, rng, budget=REFINE_BUDGET)
            ends.setdefault(tuple(sorted(end.tolist())), (q, end))
        # the tilted cone shortlists the ends; the contact model ranks them and climbs from the
        # best few, then again from the best of those
        found = list(ends.values())
        short = sorted(range(len(found)), key=lambda k: (-found[k][0], k))[:SHORTLIST]
        tops = [found[k][1] for k in short]
        for keep, budget in ((TRIED_ENDS, TRY_BUDGET), (POLISHED_ENDS, polish)):
            scored = sorted(
                ((exact(e), k) for k, e in enumerate(tops)), key=lambda t: (-t[0], t[1])
            )
            tops = [
                first_ascent(exact, surface.graph, tops[k], rng, budget=budget)[0]
                for _, k in scored[:keep]
            ]
        cur = max(tops, key=exact)  # the first of equals
        method, window_used = "global", None
    ws = compute_wrench_space(exact.W[cur].reshape(-1, 6))
    return PrototypeGrasp(
        centers=cur.astype(np.int64),
        inscribed_radius=float(ws.inscribed_radius),
        force_closure=bool(ws.force_closure),
        method=method,
        targets=targets,
        snapped=snapped,
        snap_distances=dist,
        window=window_used,
        seed=seed,
        evaluations={"proxy": len(proxy.cache), "refine": len(refine.cache),
                     "model": len(exact.cache)},
        seconds=time.perf_counter() - t0,
        parameters={
            "mu": float(mu), "cone_edges": int(cone_edges), "soft_mu": soft_mu,
            "center_wrench": cw, "samples": samples, "starts": starts, "polish": polish,
        },
    )  # fmt: skip
