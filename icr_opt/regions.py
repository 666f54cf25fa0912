"""Algorithm 1: independent contact regions by breadth-first growth (paper Sec. IV-B).

``build_prototype`` does the preliminary steps (patches, GWS, TWS check, search zones);
``grow_regions`` grows one region per finger with the cache ``Pi`` of zones already known to be
filled by each point. Fingers are independent and may be grown in parallel threads; the result is
the same either way.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from ._shared import nearest_owner, overlapping
from ._threads import thread_map, usable_cpus
from .backends.problem import LinearProgram
from .contact import (
    ContactModel,
    compute_patches,
    patch_lists,
)
from .exceptions import InputError
from .grasp import grasp_spaces
from .hull import WrenchSpace
from .inclusion import (
    INCLUSION_TESTS,
    InclusionStats,
    build_coulomb_socp,
    build_inclusion_lp,
    coulomb_support,
    wrench_map,
)
from .surface import Surface
from .task import BallTask, Task, ball_task, check_task_contained
from .tolerances import tol
from .zones import SearchZones, compute_search_zones

__all__ = [
    "Prototype",
    "Regions",
    "build_prototype",
    "grow_regions",
    "compute_regions",
    "default_solver",
]

#: Fingers grow in threads by default when the GWS has at least this many facets. The caller
#: grows fingers itself beside the pool's threads (:func:`icr_opt._threads.thread_map`), so
#: threads pay even on point contacts and there is no lower bound (``benchmarks.perf``; figures
#: in ``docs/performance.md``, "The thresholds in the code").
PARALLEL_FACETS = 0

#: A finger gathers its zones' rows through every vertex's facet list (cache-bound reads, only
#: its own rows) on hulls up to this many facets, and scans every facet in room order (reads in
#: sequence) on larger ones, where the rows no longer fit the cache and the sequential scan wins
#: (``benchmarks.perf`` on the reference cases; figures in ``docs/performance.md``).
GATHER_FACETS = 80_000

#: On hulls up to this many facets a ``simple`` or certified ``exact`` growth without a
#: progress callback runs each finger's set-up and growth in one compiled call
#: (:func:`icr_opt._kernels.grow_once`), since on small hulls the Python set-up of a finger (some
#: fifteen numpy calls) costs as much as its growth (``benchmarks.perf``, point contacts;
#: ``docs/performance.md``). The room order is then kept until every finger is done (on larger
#: hulls the last finger to set up frees it, for the peak memory). An ``exact`` finger with an
#: LP for the solver is grown again the resumable way (none of the point-contact references has
#: one).
FUSED_FACETS = 16_384

#: An empty facet order: :func:`icr_opt._kernels.room_order` sorts the facets itself.
_NO_ORDER = np.zeros(0, dtype=np.int64)
#: The LP stage's scratch arrays (:func:`icr_opt._kernels.lp_workspace`) for a coverage test
#: that runs no LP stage (any mode but ``LP_INLINE``).
_NO_WORKSPACE = (np.zeros(0), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))

#: ``progress(finger, visited, region_size, done)``; called from worker threads.
ProgressFn = Callable[[int, int, int, bool], None]


@dataclass
class Prototype:
    """Everything Algorithm 1 needs, computed once from the prototype grasp."""

    surface: Surface
    model: ContactModel
    centers: np.ndarray
    patch_radius: float
    patch_metric: str
    W: np.ndarray  # (S, K, 6) primitive wrenches of every vertex
    patches: list[np.ndarray]
    grasp: np.ndarray
    gws_I: WrenchSpace
    gws: WrenchSpace
    task: Task
    zones: SearchZones
    margin: float
    timings: dict[str, float] = field(default_factory=dict)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def facets_by_room(self) -> np.ndarray:
        """Facets in order of least room ``b_j - rho_j`` first (ties and rooms within about
        ``1e-9`` of the largest room in any order: the order only speeds up the rejection of a
        wrench, it decides nothing; :func:`icr_opt._kernels.facets_by_room`). Computed once and
        shared by the fingers.
        """
        if "by_room" not in self._cache:
            from ._kernels import facets_by_room

            self._cache["by_room"] = facets_by_room(self.gws.b, self.zones.rho)
        return self._cache["by_room"]

    def room_order(self) -> tuple[np.ndarray, ...]:
        """The facets in :meth:`facets_by_room` order as contiguous copies (vertex lists as CSR,
        normals, shifted offsets; :func:`icr_opt._kernels.room_order`), and on hulls of at most
        :data:`GATHER_FACETS` facets every vertex's facets in that order
        (:func:`icr_opt._kernels.vertex_rows`), cached until :meth:`drop_room_order`. Region
        growth builds them once, before its threads start."""
        if "room" not in self._cache:
            from ._kernels import NUMPY_SORT_FACETS, room_order

            fv = self.gws.facet_vertex_incidence()
            gather = self.gws.n_facets <= GATHER_FACETS
            known = self._cache.get("by_room")  # else sorted inside on small hulls
            if known is None and len(self.gws.b) > NUMPY_SORT_FACETS:
                known = self.facets_by_room()
            by_room, *room = room_order(
                np.ascontiguousarray(self.gws.b, dtype=np.float64),
                np.ascontiguousarray(self.zones.rho, dtype=np.float64),
                _NO_ORDER if known is None else known,
                fv.indptr.astype(np.int64), fv.indices,
                np.ascontiguousarray(self.zones.A, dtype=np.float64),
                self.gws.vertex_degrees(), gather,
            )  # fmt: skip
            self._cache["by_room"] = by_room
            self._cache["room"] = tuple(room if gather else room[:4])
        return self._cache["room"]

    def drop_room_order(self) -> None:
        """Free the copies of :meth:`room_order` (as large as the hull's facets)."""
        self._cache.pop("room", None)

    def finger_zones(
        self, zsel: np.ndarray, with_facets: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The zones ``zsel`` stored contiguously, each zone's facets tightest first: ``(zptr,
        ZA, Zr, Zf)`` with zone ``u`` the rows ``zptr[u] : zptr[u + 1]`` of ``ZA @ w >= Zr``, and
        with ``with_facets`` the facet of every row in ``Zf`` (else ``Zf`` is empty)."""
        from ._kernels import finger_zones, finger_zones_gather

        room = self.room_order()
        rptr, ridx, RA, Rr = room[:4]
        if len(room) == 6:  # a small hull: gather the finger's rows
            zsel = np.ascontiguousarray(zsel, dtype=np.int64)
            return finger_zones_gather(
                room[4], room[5], self.facets_by_room(), zsel, RA, Rr, with_facets
            )
        zone_local = np.full(len(self.gws.vertices), -1, dtype=np.int64)
        zone_local[zsel] = np.arange(len(zsel))
        deg = self.zones.degrees()[zsel]
        return finger_zones(rptr, ridx, self.facets_by_room(), zone_local, deg, RA, Rr, with_facets)

    def patch(self, s: int) -> np.ndarray:
        """``P(s)`` with the prototype's radius and metric (valid vertices only)."""
        return compute_patches(
            self.surface.graph,
            self.surface.vertices,
            [s],
            self.patch_radius,
            self.patch_metric,
            self.surface.valid,
            symmetric=True,
        )[0]


def build_prototype(
    surface: Surface,
    centers: Sequence[int] | np.ndarray,
    *,
    mu: float = 1.0,
    cone_edges: int = 8,
    patch_radius: float = 0.0,
    alpha: float | None = None,
    tws_radius: float | None = None,
    task: Task | None = None,
    soft_mu: float | None = None,
    patch_metric: str | None = None,
    center_wrench: bool | None = None,
    max_facets: int | None = None,
) -> Prototype:
    """Preliminary steps of Sec. IV-A: patches (eq. 7), grasp (eq. 8), GWS (eq. 6), TWS, zones.

    Raises
    ------
    InputError
        Bad parameters or centres (out of range, duplicated, undefined normal).
    NotForceClosure
        ``GWS_I`` (centre points) is flat or does not contain the origin.
    TaskNotContained
        The TWS is not inside the patch grasp's GWS.
    """
    g = grasp_spaces(
        surface, centers, mu=mu, cone_edges=cone_edges, patch_radius=patch_radius,
        soft_mu=soft_mu, patch_metric=patch_metric, center_wrench=center_wrench,
        max_facets=max_facets, require_force_closure=True,
    )  # fmt: skip
    I, gws_I, gws = g.centers, g.gws_I, g.gws
    patches = [g.patches[f] for f in range(len(I))]
    t2 = time.perf_counter()
    if task is None:
        task = ball_task(gws_I.inscribed_radius, alpha, tws_radius)
    if isinstance(task, BallTask) and task.radius <= 0:
        raise InputError("the task ball has radius 0: give alpha in (0, 1] or tws_radius > 0")
    margin = check_task_contained(gws.A, gws.b, task, "grasp wrench space")
    zones = compute_search_zones(gws, task, g.patches, shared_zone_owner(surface, g))
    t3 = time.perf_counter()
    timings = {**g.timings, "zones_s": t3 - t2}
    return Prototype(
        surface, g.model, I, g.patch_radius, g.patch_metric, g.W, patches, g.grasp, gws_I, gws,
        task, zones, margin, timings,
    )  # fmt: skip


def _farkas_confirms(problem: Any) -> bool:
    """Whether Proposition 1's LP ``exists lambda in the simplex: C lambda >= rho`` (as built by
    :func:`icr_opt.inclusion.build_inclusion_lp`) is infeasible by a Farkas vector checked from
    its data: the compiled game's mixed strategy over the rows, under which every wrench of the
    cone misses (``hi < 0``). An SOCP or another shape of problem is not confirmed here."""
    from .backends.problem import SecondOrderConeProgram

    if isinstance(problem, SecondOrderConeProgram) or problem.A_ub is None:
        return False
    from ._kernels import game_bounds

    C = -np.ascontiguousarray(np.asarray(problem.A_ub, dtype=np.float64))
    rho = -np.ascontiguousarray(np.asarray(problem.b_ub, dtype=np.float64))
    m, K = C.shape
    _, hi = game_bounds(C, rho, 50 * (m + K), np.inf, 0.0)
    return bool(hi < 0.0)


def shared_zone_owner(surface: Surface, g: Any) -> np.ndarray | None:
    """The one finger each search zone of ``g.gws`` belongs to under the surface's rule for
    shared zones (:mod:`icr_opt._shared`), or None where every finger holding a zone's point
    owns it: under ``every``, and wherever no two patches share a point (the rules agree)."""
    rule = surface.conventions.shared_zones
    if g.row_finger is not None:  # icrcpp: the finger of the copy qhull kept
        return np.asarray(g.row_finger[g.gws.vertices], dtype=np.int64)
    if rule != "nearest" or not overlapping(g.patches.sizes, len(g.grasp)):
        return None
    pts = g.gws.point_of[g.gws.vertices]
    return nearest_owner(surface.vertices, g.centers, g.patches.matrix, pts)


class _FingerGrower:
    """Breadth-first growth of one region, with the cache of filled zones per point (``Pi``).

    The growth is level-synchronous: every vertex of the BFS frontier is tested in one batch (the
    region is the same as with a FIFO queue, because the test of a vertex does not depend on the
    order). The cache is an int8 table ``code[point, zone]`` (codes in :mod:`icr_opt._kernels`),
    filled lazily by the compiled kernel: a pair is evaluated only when a candidate patch has no
    point already known to fill that zone, so most of the table is never computed. LPs and SOCPs
    run here, in Python, only for zones that no point of a patch fills by Corollary 1.
    """

    def __init__(
        self,
        proto: Prototype,
        f: int,
        inclusion: str,
        solver: str | None,
        solver_opts: dict,
        fallback_solver: str | None = None,
        certify: bool = True,
    ) -> None:
        self.p = proto
        self.certify = certify
        self.f = f
        self.inclusion = inclusion
        self.solver = solver
        self.solver_opts = solver_opts
        self.fallback_solver = fallback_solver
        # the LP before each Coulomb SOCP (the installed backends are probed once here, not per LP)
        self.polygon_lp = default_solver("exact") if inclusion == "coulomb" else None
        # the primary's options are its own; the fallback only shares the time limit
        self.fallback_opts = {k: v for k, v in solver_opts.items() if k == "time_limit"}
        self.zsel = proto.zones.of_finger(f)
        self.nz = len(self.zsel)
        self.zptr, self.ZA, self.Zr, self.Zf = proto.finger_zones(
            self.zsel, with_facets=inclusion != "simple"
        )
        self.W = np.ascontiguousarray(proto.W, dtype=np.float64)
        S = len(proto.surface.vertices)
        self.row_of = np.full(S, -1, dtype=np.int64)
        self.n_rows = 0
        self.code = np.zeros((0, self.nz), dtype=np.int8)  # the cache Pi: see _kernels
        self.witness = np.full(self.nz, -1, dtype=np.int64)
        self.order = np.arange(self.nz, dtype=np.int64)
        self.mark = np.zeros(S, dtype=np.int64)
        self.stamp = 0
        self.counts = np.zeros(2, dtype=np.int64)
        # each zone's centre wrench and suffix margins (see _kernels.test_candidates): none yet,
        # the convex combination that last met each zone (the LP stage's first try) and the
        # primitive wrench that last filled it (tried first)
        from ._kernels import zone_table

        self.cen = zone_table(self.nz, self.W.shape[1])
        self.suf = np.empty(len(self.Zr), dtype=np.float64)
        self.stats = InclusionStats()

    def release(self) -> None:
        """Drop the zone copies (``ZA``, ``Zr``, ``Zf``, ``suf``) once the region is grown, so
        that finished fingers do not add to the peak memory of those still growing."""
        empty = np.zeros(0)
        self.ZA, self.Zr, self.Zf, self.suf = np.zeros((0, 6)), empty, np.zeros(0, np.int64), empty

    # -- the (point, zone) tables --------------------------------------------------------------
    def _rows(self, pts: np.ndarray) -> np.ndarray:
        """Table rows of points ``pts``, allocating rows for points not seen before."""
        from ._kernels import UNKNOWN

        new = pts[self.row_of[pts] < 0]
        if len(new):
            need = self.n_rows + len(new)
            if need > len(self.code):
                grown = np.full((max(need, 2 * len(self.code), 64), self.nz), UNKNOWN, np.int8)
                grown[: len(self.code)] = self.code
                self.code = grown
            self.row_of[new] = np.arange(self.n_rows, need)
            self.n_rows = need
        return self.row_of[pts]

    def _solve(self, problem: Any, backend: str | None = None, first: Any | None = None) -> bool:
        """Filled iff the solver finds the LP/SOCP feasible; faults never read as infeasible.

        A backend that raises comes back as an ``error`` status (``try_solve``), and an
        ``optimal`` whose ``x`` does not meet the problem's constraints (checked from the data)
        counts as ``rejected``. Without an answer (neither a checked optimal nor infeasible) the
        problem is retried on the fallback backend when one is named; if that gives no answer
        either, it counts in ``stats.unsolved`` and as not filled, which can only make the region
        smaller. ``backend`` replaces the primary
        (with only its ``time_limit``): the polygon LP that precedes a Coulomb SOCP. ``first``,
        when given, makes the first attempt instead (the direct DAQP call of
        :meth:`_solve_inclusion`); ``problem`` is still what the fallback gets.
        """
        from .backends import try_solve
        from .backends.problem import Solution

        by = self.stats.by_status
        t = time.perf_counter()
        if first is not None:
            try:
                sol = first()
            except Exception as exc:  # noqa: BLE001 - a solver fault is a status, as in try_solve
                sol = Solution.failed("daqp", exc, time.perf_counter() - t)
        elif backend is None:
            sol = try_solve(problem, backend=self.solver, **self.solver_opts)
        else:
            sol = try_solve(problem, backend=backend, **self.fallback_opts)
        self.stats.solved += 1
        by[sol.status.value] = by.get(sol.status.value, 0) + 1
        if callable(problem) and sol.status in ("optimal", "infeasible"):
            problem = problem()  # the answer is checked against the problem's own data
        answered = self._answer_checks(problem, sol, "")
        if not answered and self.fallback_solver is not None:
            self.stats.fallback += 1
            if callable(problem):
                problem = problem()
            sol = try_solve(problem, backend=self.fallback_solver, **self.fallback_opts)
            self.stats.solved += 1
            key = f"fallback:{sol.status.value}"
            by[key] = by.get(key, 0) + 1
            answered = self._answer_checks(problem, sol, "fallback:")
        self.stats.solve_s += time.perf_counter() - t
        if not answered:
            self.stats.unsolved += 1  # not an answer: count it as not filled (conservative)
            return False
        if sol.status == "optimal":
            self.stats.feasible += 1
            return True
        if _farkas_confirms(problem):
            self.stats.infeasible_farkas += 1
        else:
            self.stats.infeasible_trusted += 1
        return False

    def _answer_checks(self, problem: Any, sol: Any, prefix: str) -> bool:
        """Whether ``sol`` is an answer: ``infeasible``, or ``optimal`` with an ``x`` that meets
        the problem's constraints (:meth:`LinearProgram.answer_fault`); an ``optimal`` that does
        not check counts under ``rejected`` (and ``by_status["rejected"]``)."""
        if sol.status == "infeasible":
            return True
        if sol.status != "optimal":
            return False
        if problem.answer_fault(sol, tol.lp_answer) is None:
            return True
        self.stats.rejected += 1
        key = f"{prefix}rejected"
        self.stats.by_status[key] = self.stats.by_status.get(key, 0) + 1
        return False

    def _lp_fills(self, s: int, row: int, u: int) -> bool:
        """Exact (LP) or Coulomb (SOCP) test of point ``s`` against finger zone ``u``."""
        from ._kernels import LP_FILLS, LP_MISSES, NEEDS_LP

        if self.code[row, u] == NEEDS_LP:
            filled = False
            if self.inclusion == "coulomb":
                Az, rz = self.p.zones.constraints(int(self.zsel[u]))
                # The L-gon is inscribed in the disc, so (i) the disc's support is at least the
                # cone edges' best value, and (ii) a feasible polygon LP settles the SOCP. Both
                # keep exact within coulomb under rounding and solver tolerances, and (ii)
                # replaces most SOCPs by a much cheaper LP.
                surf = self.p.surface
                c = Az @ wrench_map(surf.points[s], surf.lam)
                sup = coulomb_support(
                    c, surf.normals[s], self.p.model.mu, self.p.model.center_wrench
                )
                sup = np.maximum(sup, (Az @ self.p.W[s].T).max(axis=1))
                if np.any(sup - rz < tol.zone_slack):
                    self.stats.necessary += 1
                elif self._polygon_fills(s, u, self.polygon_lp):
                    filled = True
                else:
                    prob = build_coulomb_socp(
                        surf.points[s], surf.normals[s], surf.lam, self.p.model.mu,
                        self.p.model.center_wrench, Az, rz,
                    )  # fmt: skip
                    filled = self._solve(prob)
            else:
                filled = self._polygon_fills(s, u)
            self.code[row, u] = LP_FILLS if filled else LP_MISSES
        return bool(self.code[row, u] >= LP_FILLS)

    def _polygon_fills(self, s: int, u: int, backend: str | None = None) -> bool:
        """Proposition 1 for point ``s`` and finger zone ``u`` (``exact``: after the necessary
        test, which the kernel ran on the tightest facets only): a convex-combination witness (the centroid
        or a midpoint of the cone's wrenches), else the LP over the zone's facets that some
        wrench violates (the others hold for every convex combination)."""
        from ._kernels import FILLS, LP_FILLS, LP_MISSES, MISSES, inclusion_rows

        band = float(tol.lp_certificate) if self.certify else -1.0
        answer, C, rho = inclusion_rows(
            self.W, self.ZA, self.Zr, self.Zf, self.zptr, s, u, float(tol.zone_slack), band,
            np.empty(self.W.shape[1] + 1), np.empty(2 * self.W.shape[1]),
        )  # fmt: skip
        if answer == MISSES:
            if self.inclusion == "exact":
                self.stats.necessary += 1
            return False
        if answer == FILLS:
            self.stats.witnessed += 1
            return True
        if answer == LP_FILLS or answer == LP_MISSES:
            self.stats.certified += 1
            return answer == LP_FILLS
        return self._solve_inclusion(C, rho, backend)

    def _solve_inclusion(self, C: np.ndarray, rho: np.ndarray, backend: str | None) -> bool:
        """The LP ``exists lambda >= 0, 1' lambda = 1: C lambda >= rho`` on the chosen backend;
        DAQP without settings is called directly (the same arrays, without the problem object)."""
        K = C.shape[1]

        def problem() -> LinearProgram:
            return LinearProgram(
                c=np.zeros(K), A_ub=-C, b_ub=-rho, A_eq=np.ones((1, K)), b_eq=np.ones(1),
                lb=np.zeros(K), ub=np.ones(K),
            )  # fmt: skip

        name = self.solver if backend is None else backend
        opts = self.solver_opts if backend is None else self.fallback_opts
        if name == "daqp" and not opts:
            from .backends.daqp_ import solve_inclusion

            return self._solve(problem, backend, first=lambda: solve_inclusion(C, rho))
        return self._solve(problem(), backend)

    def _patch_fills(self, P: np.ndarray, u: int) -> bool:
        """``conv(W[P])`` meets zone ``u`` (exact-patch)."""
        Az, rz = self.p.zones.constraints(int(self.zsel[u]))
        Wp = self.p.W[P].reshape(-1, 6)
        vals = (Az @ Wp.T).max(axis=1) - rz
        if np.any(vals < tol.zone_slack):
            self.stats.necessary += 1
            return False
        return self._solve(build_inclusion_lp(Wp, Az, rz))

    def _zone_fills(self, P: np.ndarray, rows: np.ndarray, u: int) -> bool:
        """The LP stage for a zone no point of ``P`` fills by Corollary 1: some point's cone
        (``exact``, ``coulomb``) or the whole patch (``exact-patch``) fills zone ``u``."""
        from ._kernels import FILLS, NEEDS_LP

        if self.inclusion == "exact-patch":
            return self._patch_fills(P, u)
        codes = self.code[rows, u]
        if (codes >= FILLS).any():  # filled by an LP solved for another candidate of the batch
            return True
        return any(
            self._lp_fills(int(P[k]), int(rows[k]), u)
            for k in np.flatnonzero(codes == NEEDS_LP).tolist()
        )

    def test(self, C: np.ndarray) -> np.ndarray:
        """Which candidate centres of ``C`` pass for this finger (their patch fills every zone)."""
        from ._kernels import LP, LP_NECESSARY, SIMPLE, test_candidates

        p = self.p
        surf = p.surface
        out = np.zeros(len(C), dtype=bool)
        ok = surf.valid[C]
        Cv = C[ok]
        if len(Cv) == 0 or self.nz == 0:
            out[ok] = True
            return out
        pptr, pidx = patch_lists(
            surf.graph, surf.vertices, Cv, p.patch_radius, p.patch_metric, surf.valid,
            symmetric=True,
        )  # fmt: skip
        self._rows(np.unique(pidx))
        mode = {"simple": SIMPLE, "exact": LP_NECESSARY}.get(self.inclusion, LP)
        uncovered = np.zeros((len(Cv), self.nz), dtype=bool)
        dead = np.zeros(len(Cv), dtype=bool)
        self.stamp, _ = test_candidates(
            self.W, self.ZA, self.Zr, self.zptr, float(tol.zone_slack), mode, Cv,
            pptr, pidx, self.row_of, self.code, self.witness, self.order, self.mark,
            self.stamp, uncovered, dead, self.counts, self.cen, self.suf, self.Zf, -1.0,
            np.empty((0, 2), dtype=np.int64), np.zeros(len(Cv), dtype=bool), *_NO_WORKSPACE,
        )  # fmt: skip
        passed = np.logical_not(uncovered.any(axis=1))
        self.stats.simple += int(passed.sum())
        if self.inclusion != "simple":
            for c in np.flatnonzero(~passed & ~dead).tolist():
                P = pidx[pptr[c] : pptr[c + 1]]
                prow = self.row_of[P]
                passed[c] = all(
                    self._zone_fills(P, prow, u) for u in np.flatnonzero(uncovered[c]).tolist()
                )
        out[ok] = passed
        return out

    # -- Algorithm 1 -------------------------------------------------------------------------
    def grow(self, progress: ProgressFn | None = None, chunk: int = 256) -> tuple[np.ndarray, int]:
        if self.inclusion == "simple" or (self.inclusion == "exact" and self.certify):
            return self._grow_compiled(progress)
        return self._grow_levels(progress, chunk)

    def _grow_compiled(self, progress: ProgressFn | None = None) -> tuple[np.ndarray, int]:
        """Algorithm 1 in compiled code (:func:`icr_opt._kernels.grow`): the same levels,
        patches and cache as :meth:`_grow_levels`, without Python per level. For ``exact`` the
        kernel settles every LP it can prove; it returns the pairs that need a solver, whose
        answers are cached here before it resumes. With ``progress``, it also returns after
        each level, for the callback (as :meth:`_grow_levels` calls it)."""
        from ._kernels import DONE, LEVEL, LP_FILLS, LP_INLINE, LP_MISSES, MISSES, SIMPLE, grow

        surf = self.p.surface
        indptr, indices, data, V = _graph_arrays(surf)
        r, edge = _growth_radius(self.p)
        exact = self.inclusion == "exact"
        mode = LP_INLINE if exact else SIMPLE
        band = float(tol.lp_certificate)
        S = len(indptr) - 1
        visited = np.zeros(S, dtype=np.bool_)
        region = np.empty(S, dtype=np.int64)
        level = np.empty(S, dtype=np.int64)
        st = np.zeros(5, dtype=np.int64)
        counts = np.zeros(6, dtype=np.int64)
        while True:
            status, self.code, self.n_rows, pend = grow(
                indptr, indices, data, V, surf.valid, int(self.p.centers[self.f]), r, edge,
                self.W, self.ZA, self.Zr, self.Zf, self.zptr, float(tol.zone_slack), mode, band,
                self.code, self.row_of, self.n_rows, self.witness, self.order, counts, self.cen,
                self.suf, visited, region, level, self.mark, st, progress is not None,
            )  # fmt: skip
            if status == DONE:
                break
            if status == LEVEL:
                assert progress is not None
                progress(self.f, int(st[2]), int(st[0]), False)
                continue
            for s, u in pend.tolist():  # close calls: the solver decides, once per pair
                filled = self._polygon_fills(s, u)
                self.code[self.row_of[s], u] = LP_FILLS if filled else LP_MISSES
        self.stats.simple += int(counts[2])
        self.stats.necessary += int(counts[3])
        self.stats.witnessed += int(counts[4])
        self.stats.certified += int(counts[5])
        if exact:  # pairs the kernel's necessary test decided
            self.stats.necessary += int((self.code[: self.n_rows] == MISSES).sum())
        if progress is not None:
            if st[2] > 0:  # the last level (the kernel returned DONE instead of LEVEL)
                progress(self.f, int(st[2]), int(st[0]), False)
            progress(self.f, int(st[2]), int(st[0]), True)
        return np.sort(region[: st[0]]), int(st[2])

    def _grow_levels(self, progress: ProgressFn | None, chunk: int) -> tuple[np.ndarray, int]:
        """Algorithm 1, one BFS level per batch of :meth:`test` calls (every inclusion test)."""
        surf = self.p.surface
        graph = surf.graph
        start = int(self.p.centers[self.f])
        visited = np.zeros(len(surf.vertices), dtype=bool)
        visited[start] = True
        region = [np.array([start], dtype=np.int64)]
        n_region = 1
        level = self._new_neighbors(graph, np.array([start]), visited)
        n_tested = 0
        while len(level):
            passed = np.concatenate(
                [level[i : i + chunk][self.test(level[i : i + chunk])]
                 for i in range(0, len(level), chunk)]
            )  # fmt: skip
            n_tested += len(level)
            region.append(passed)
            n_region += len(passed)
            level = self._new_neighbors(graph, passed, visited)
            if progress is not None:
                progress(self.f, n_tested, n_region, False)
        if self.inclusion == "exact":  # pairs the kernel's necessary test decided
            from ._kernels import MISSES

            self.stats.necessary += int((self.code[: self.n_rows] == MISSES).sum())
        if progress is not None:
            progress(self.f, n_tested, n_region, True)
        return np.sort(np.concatenate(region)), n_tested

    @staticmethod
    def _new_neighbors(graph: sp.csr_matrix, zs: np.ndarray, visited: np.ndarray) -> np.ndarray:
        """Unvisited mesh neighbours of ``zs``, ascending; marks them visited."""
        ptr, idx = graph.indptr, graph.indices
        lens = ptr[zs + 1] - ptr[zs]
        if lens.sum() == 0:
            return np.zeros(0, dtype=np.int64)
        starts = np.repeat(ptr[zs] - np.cumsum(lens) + lens, lens)
        nb = idx[starts + np.arange(lens.sum())]
        nb = np.unique(nb[~visited[nb]]).astype(np.int64)
        visited[nb] = True
        return nb


#: :func:`finger_order` starts the finger with the most room first only when its room is at
#: least this many times every other finger's (else the fingers start in their own order).
ROOM_LEAD = 1.5


def finger_order(proto: Prototype) -> list[int] | None:
    """An order to start the fingers' growth in, longest first as far as it can be foreseen,
    or None for their own order. It decides only which thread grows which finger when, never
    a region.

    A finger's *room* is the least ``b_j - rho_j`` over the facets of its zones: how far its
    prototype wrenches lie inside its search zones (a zone's vertex meets its own facets at
    ``b_j``), hence roughly how far its contact can move. When one finger's room is at least
    :data:`ROOM_LEAD` times every other's it starts first: on the built-in cup's point
    contacts that finger's region holds about 300 points against 4-60 for the others, and it
    started second, after a finger a tenth its size. Otherwise (the reference grasps: equal
    rooms) the fingers keep their order. Needs :meth:`Prototype.room_order` with the vertices'
    rows (small hulls)."""
    from ._kernels import finger_rooms

    room = proto.room_order()
    F = len(proto.centers)
    if len(room) != 6 or F < 2:
        return None
    m = proto.zones.fingers
    rooms = finger_rooms(
        proto.gws.b, proto.zones.rho, proto.facets_by_room(), room[4], room[5],
        m.indptr.astype(np.int64), m.indices.astype(np.int64),
    ).tolist()  # fmt: skip
    top = max(range(F), key=rooms.__getitem__)
    rest = max(x for f, x in enumerate(rooms) if f != top)
    if not (rest > 0 and rooms[top] >= ROOM_LEAD * rest and rooms[top] < np.inf):
        return None
    return [top] + [f for f in range(F) if f != top]


def _growth_radius(proto: Prototype) -> tuple[float, bool]:
    """The patch radius the compiled growth uses, and whether its metric is the edge one (whose
    radius gets the relative tolerance of :func:`icr_opt.contact.compute_patches`)."""
    edge = proto.patch_metric == "edge"
    r = float(proto.patch_radius)
    if edge:
        r *= 1.0 + tol.patch_relative
    return r, edge


def _grow_once(
    proto: Prototype, f: int, inclusion: str
) -> tuple[np.ndarray, int, InclusionStats] | None:
    """Finger ``f``'s region in one compiled call (:data:`FUSED_FACETS`,
    :func:`icr_opt._kernels.grow_once`) for ``simple`` or ``exact`` (certified): the same
    region, points tested and stats as :meth:`_FingerGrower.grow`, or None when some LP needs
    a solver (``exact`` only), which the caller then runs the resumable way."""
    from ._kernels import DONE, LP_INLINE, SIMPLE, grow_once

    surf = proto.surface
    indptr, indices, data, V = _graph_arrays(surf)
    r, edge = _growth_radius(proto)
    zsel = np.ascontiguousarray(proto.zones.of_finger(f), dtype=np.int64)
    room = proto.room_order()
    gather = len(room) == 6
    if gather:  # the vertices' rows; no degrees needed
        vptr, vrows, deg = room[4], room[5], np.zeros(0, dtype=np.int64)
    else:  # the facet scan, with the zones' degrees; no vertex rows
        vptr, vrows = np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int32)
        deg = proto.zones.degrees()[zsel]
    mode = SIMPLE if inclusion == "simple" else LP_INLINE
    status, region, tested, counts, necessary = grow_once(
        indptr, indices, data, V, surf.valid, int(proto.centers[f]), r, edge,
        np.ascontiguousarray(proto.W, dtype=np.float64), float(tol.zone_slack), mode,
        float(tol.lp_certificate), zsel, len(proto.gws.vertices), deg, proto.facets_by_room(),
        room[0], room[1], room[2], room[3], vptr, vrows, gather,
    )  # fmt: skip
    if status != DONE:
        return None
    c = counts.tolist()
    stats = InclusionStats(
        simple=c[2], necessary=c[3] + int(necessary), witnessed=c[4], certified=c[5]
    )
    return region, int(tested), stats


def _graph_arrays(surface: Surface) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The edge graph's CSR arrays (int64 indices, float64 lengths) and the vertices as
    contiguous float64, cached on the surface (the compiled growth reads them)."""
    g = surface.graph
    key = (id(g), id(surface.vertices))
    cache = surface.__dict__.setdefault("_graph_arrays", {})
    if key not in cache:
        cache.clear()
        cache[key] = (
            np.ascontiguousarray(g.indptr, dtype=np.int64),
            np.ascontiguousarray(g.indices, dtype=np.int64),
            np.ascontiguousarray(g.data, dtype=np.float64),
            np.ascontiguousarray(surface.vertices, dtype=np.float64),
        )
    return cache[key]


@dataclass
class Regions:
    """The result of Algorithm 1: one ascending vertex array per finger, and how it was found."""

    prototype: Prototype
    regions: list[np.ndarray]
    inclusion: str
    solver: str | None
    parameters: dict[str, Any]
    tested: list[int]
    stats: list[InclusionStats]
    timings: dict[str, float]
    object_name: str = "mesh"

    @property
    def centers(self) -> np.ndarray:
        return self.prototype.centers

    @property
    def sizes(self) -> list[int]:
        return [len(r) for r in self.regions]

    @property
    def patch_sizes(self) -> list[int]:
        return [len(p) for p in self.prototype.patches]

    def to_json(self) -> dict[str, Any]:
        """The contract's ``icr-opt regions --json`` document."""
        p = self.prototype
        conv = p.surface.conventions.as_dict()
        conv.update(
            origin=[float(x) for x in p.surface.origin],
            center_wrench=bool(p.model.center_wrench),
            patch_metric=p.patch_metric,
            origin_spec=conv["origin"],
            **{"lambda": float(p.surface.lam)},
        )
        return {
            "object": self.object_name,
            "conventions": conv,
            "parameters": dict(self.parameters),
            "centers": [int(c) for c in p.centers],
            "patch_sizes": self.patch_sizes,
            "prototype": {
                "inscribed_radius": p.gws_I.inscribed_radius,
                "force_closure": p.gws_I.force_closure,
                "facets": p.gws_I.n_facets,
            },
            "gws": {
                "points": int(len(p.grasp)),
                "wrenches": int(len(p.gws.W)),
                "vertices": int(len(p.gws.vertices)),
                "facets": p.gws.n_facets,
                "simplicial_facets": p.gws.n_simplices,
                "inscribed_radius": p.gws.inscribed_radius,
            },
            "task": {**p.task.describe(), "margin": p.margin},
            "zones": [len(p.zones.of_finger(f)) for f in range(len(p.centers))],
            "regions": [[int(v) for v in r] for r in self.regions],
            "region_sizes": self.sizes,
            "tested": self.tested,
            "inclusion_stats": [{k: v for k, v in vars(s).items()} for s in self.stats],
            "timings": dict(self.timings),
            **_mesh_section(p.surface),
        }

    def verify_family(
        self, n: int = 100, seed: int = 0, solver: str | None = None, **kwargs: Any
    ) -> Any:
        """Sample ``n`` family members and certify each by LP (see :mod:`icr_opt.family`)."""
        from .family import verify_family

        return verify_family(self, n, seed=seed, solver=solver, **kwargs)


def _mesh_section(surface: Surface) -> dict[str, Any]:
    """``{"mesh": {"file_index": [...]}}`` where the loaded vertex numbering differs from the
    file's (the loaded -> file map of :func:`icr_opt.surface.load_mesh`), else nothing."""
    from .surface import FILE_INDEX_KEY

    meta = surface._mesh_metadata() if isinstance(surface, Surface) else {}
    index = meta.get(FILE_INDEX_KEY)
    if index is None:
        return {}
    return {"mesh": {"file_index": [int(i) for i in index]}}


def default_solver(inclusion: str) -> str | None:
    """The backend an inclusion test uses when none is named: none for ``simple``, Clarabel for
    the ``coulomb`` SOCPs, and for the LPs DAQP when it is installed (the fastest backend that
    the agreement suite accepts on these small dense LPs), else HiGHS."""
    from .backends import DEFAULT_LP, DEFAULT_SOCP, available

    if inclusion == "simple":
        return None
    if inclusion == "coulomb":
        return DEFAULT_SOCP
    return "daqp" if "daqp" in available("lp") else DEFAULT_LP


def _check_inclusion(
    inclusion: str, solver: str | None, fallback_solver: str | None, soft_mu: float | None
) -> tuple[str | None, str | None]:
    """Validate the test and its backends before any work; return the solver and fallback."""
    if inclusion not in INCLUSION_TESTS:
        raise InputError(
            f"unknown inclusion test {inclusion!r}; use one of {list(INCLUSION_TESTS)}"
        )
    if inclusion == "coulomb" and soft_mu:
        raise InputError("the coulomb test models the plain friction cone; drop the soft finger")
    from .backends import get_backend

    if inclusion == "simple":
        if fallback_solver is not None:  # checked when given, even if no LP will need it
            get_backend(fallback_solver)
        return None, None  # the simple test solves nothing

    solver = solver or default_solver(inclusion)
    need = "socp" if inclusion == "coulomb" else "lp"
    for role, name in (("solver", solver), ("fallback solver", fallback_solver)):
        if name is None:
            continue
        if need not in get_backend(name).kinds:  # unknown names fail in get_backend
            raise InputError(f"{role} {name!r} cannot solve {need.upper()}s")
    return solver, fallback_solver


def grow_regions(
    proto: Prototype,
    inclusion: str = "simple",
    *,
    solver: str | None = None,
    solver_opts: dict[str, Any] | None = None,
    parallel: bool | None = None,
    progress: ProgressFn | None = None,
    fallback_solver: str | None = None,
    certify: bool = True,
) -> tuple[list[np.ndarray], list[int], list[InclusionStats], float]:
    """Algorithm 1 for every finger. Returns regions, points tested, stats and seconds.

    ``fallback_solver`` names a backend that retries any LP/SOCP the primary ``solver`` gave
    no answer for (see :func:`compute_regions`); it is checked before any work, like ``solver``.
    ``certify`` lets the compiled simplex settle the clear-cut Proposition 1 LPs (see
    :func:`compute_regions`).
    """
    solver, fallback_solver = _check_inclusion(
        inclusion, solver, fallback_solver, proto.model.soft_mu
    )
    F = len(proto.centers)
    opts = dict(solver_opts or {})

    pending = [F]  # fingers still to set up; the last one frees the shared room-order copies
    lock = threading.Lock()

    def run(f: int) -> tuple[_FingerGrower, tuple[np.ndarray, int]]:
        g = _FingerGrower(proto, f, inclusion, solver, opts, fallback_solver, certify)
        with lock:
            pending[0] -= 1
            if pending[0] == 0:
                proto.drop_room_order()
        out = g.grow(progress)
        g.release()  # the finger's copy of its zones is not needed after its growth
        return g, out

    def run_fused(f: int) -> tuple[np.ndarray, int, InclusionStats]:
        out = _grow_once(proto, f, inclusion)
        if out is None:  # an LP needs the solver: the resumable growth, from the start
            g, (region, tested) = run(f)
            return region, tested, g.stats
        return out

    cpus = usable_cpus()
    if parallel is None:  # see PARALLEL_FACETS
        parallel = cpus > 1 and F > 1 and proto.gws.n_facets >= PARALLEL_FACETS
    fused = (
        (inclusion == "simple" or (inclusion == "exact" and certify))
        and progress is None
        and proto.gws.n_facets <= FUSED_FACETS
    )
    t = time.perf_counter()

    def prepare() -> list[int] | None:
        # shared by the fingers: built once, by the caller while the pool's thread wakes up;
        # then the order the threads take the fingers in
        proto.room_order()
        return finger_order(proto) if fused else None

    work: Callable[[int], Any] = run_fused if fused else run
    if parallel:  # each thread also sets up its finger's zones (compiled, without the GIL)
        out = thread_map(work, range(F), workers=max(min(F, cpus), 1), before=prepare)
    else:
        proto.room_order()
        out = [work(f) for f in range(F)]
    proto.drop_room_order()
    dt = time.perf_counter() - t
    if fused:
        return [o[0] for o in out], [o[1] for o in out], [o[2] for o in out], dt
    return [o[1][0] for o in out], [o[1][1] for o in out], [o[0].stats for o in out], dt


def compute_regions(
    surface: Surface,
    centers: Sequence[int] | np.ndarray,
    *,
    mu: float = 1.0,
    cone_edges: int = 8,
    patch_radius: float = 0.0,
    alpha: float | None = None,
    tws_radius: float | None = None,
    task: Task | None = None,
    inclusion: str = "simple",
    solver: str | None = None,
    solver_opts: dict[str, Any] | None = None,
    soft_mu: float | None = None,
    parallel: bool | None = None,
    progress: ProgressFn | None = None,
    object_name: str | None = None,
    max_facets: int | None = None,
    fallback_solver: str | None = None,
    certify: bool = True,
) -> Regions:
    """Independent contact regions of a prototype grasp, end to end.

    Parameters
    ----------
    surface : Surface, trimesh.Trimesh or path
        The object, with its conventions (origin, normals, centre wrench, patch metric); a mesh
        or a mesh path gets the default ``paper`` conventions. Anything else is an InputError.
    centers : (F,) int
        Prototype centre points ``I`` (vertex indices).
    mu, cone_edges : float, int
        Friction coefficient and number of cone edges ``L``.
    patch_radius : float
        ``r`` of eq. 7 in the mesh's units; 0 is the point contact (ICR^0).
    alpha, tws_radius : float
        The ball TWS radius: ``alpha * d_I`` or absolute (give one, not both). ``task``
        (a :class:`~icr_opt.task.BallTask` or :class:`~icr_opt.task.PolytopeTask`) overrides
        both.
    inclusion : ``"simple"``, ``"exact"``, ``"exact-patch"`` or ``"coulomb"``
        See :mod:`icr_opt.inclusion`.
    solver : str
        Backend for the LP/SOCP tests (see :func:`icr_opt.backends.available`).
    solver_opts : dict
        Passed unchanged to ``solver``; ``time_limit`` (seconds) caps every single solve, and a
        solve past it is reported as ``"time_limit"`` (:func:`icr_opt.backends.solve`).
    parallel : bool
        Grow fingers in threads (default: with more than one CPU and a GWS of at least
        :data:`PARALLEL_FACETS` facets). The regions are the same either way.
    fallback_solver : str, optional
        Backend that retries, with only ``time_limit`` from ``solver_opts``, every problem the
        primary ``solver`` gave no answer for (an error, a raised exception, an iteration or time
        limit, an inaccurate status). ``stats[f].fallback`` counts the retries. A problem with no
        answer from either counts in ``stats[f].unsolved`` and as not filled, never as
        infeasible.
    certify : bool
        Let a compiled simplex settle each Proposition 1 LP it can prove (``exact``, and the
        polygon LP before each ``coulomb`` SOCP): *filled* when the convex combination it finds
        meets every facet (the contract's test, no tolerance), *not filled* when its Farkas
        vector shows every combination missing some facet by more than
        ``tol.lp_certificate`` (1e-5, ten times DAQP's and Gurobi's feasibility tolerance).
        A zone's last Farkas vector is tried first on the next point (on beer_can's point
        contacts it settles 91 of the 252 misses). Only the closer calls reach ``solver``;
        ``stats[f].certified`` counts the others. On the reference models every settled LP
        agrees with DAQP (2,727 LPs compared) and with HiGHS (4,728 pairs of the compiled
        ``exact`` growth, Farkas vectors reused).
        ``False`` sends every LP to ``solver``, for comparing backends.
    """
    from ._inputs import as_surface, check_region_options

    surface = as_surface(surface)
    solver_opts = check_region_options(
        alpha=alpha, tws_radius=tws_radius, task=task, inclusion=inclusion, solver=solver,
        solver_opts=solver_opts, fallback_solver=fallback_solver, soft_mu=soft_mu,
        parallel=parallel, progress=progress, object_name=object_name, max_facets=max_facets,
        certify=certify,
    )  # fmt: skip
    if alpha is None and tws_radius is None and task is None:
        alpha = 0.5
    t0 = time.perf_counter()
    used_solver, fallback_solver = _check_inclusion(inclusion, solver, fallback_solver, soft_mu)
    proto = build_prototype(
        surface, centers, mu=mu, cone_edges=cone_edges, patch_radius=patch_radius,
        alpha=alpha, tws_radius=tws_radius, task=task, soft_mu=soft_mu,
        max_facets=max_facets,
    )  # fmt: skip
    regions, tested, stats, dt = grow_regions(
        proto, inclusion, solver=used_solver, solver_opts=solver_opts, parallel=parallel,
        progress=progress, fallback_solver=fallback_solver, certify=certify,
    )  # fmt: skip
    timings = dict(proto.timings)
    timings["regions_s"] = dt
    timings["total_s"] = time.perf_counter() - t0
    params: dict[str, Any] = {
        "mu": float(mu),
        "cone_edges": int(cone_edges),
        "patch_radius": float(patch_radius),
        "alpha": None if alpha is None else float(alpha),
        "tws_radius": float(proto.task.radius) if isinstance(proto.task, BallTask) else None,
        "inclusion": inclusion,
        "solver": used_solver,
    }
    if fallback_solver is not None:
        params["fallback_solver"] = fallback_solver
    if not certify and inclusion in ("exact", "coulomb"):
        params["certify"] = False
    return Regions(
        proto, regions, inclusion, used_solver, params, tested, stats, timings,
        object_name or surface.name,
    )  # fmt: skip
