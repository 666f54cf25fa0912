"""The compiled kernels against independent numpy implementations of the same tests."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import reference_surface, reference_vectors, requires_reference

from icr_opt._kernels import FILLS, LP_NECESSARY, MISSES, NEEDS_LP, SIMPLE, eval_pair, zone_table
from icr_opt.contact import _euclidean_patch, patch_lists
from icr_opt.inclusion import necessary_fill, simple_fill
from icr_opt.regions import _FingerGrower, build_prototype

pytestmark = requires_reference


def _vector(model: str, r: float) -> dict:
    return next(
        v for v in reference_vectors()
        if v["model"] == model and v["patch_radius"] == r and v["inclusion"] == "simple"
    )  # fmt: skip


@pytest.fixture(scope="module")
def beer_can_r5():
    """The beer_can r = 5 reference case and its prototype (patches, GWS, zones)."""
    v = _vector("beer_can", 5.0)
    p = build_prototype(
        reference_surface("beer_can"), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=5.0, tws_radius=v["tws_radius"],
    )  # fmt: skip
    return v, p


def _beer_can(r: float, beer_can_r5):
    """The beer_can reference case and its prototype at ``r`` = 0 (point contacts) or 5."""
    if r == 5.0:
        return beer_can_r5
    v = _vector("beer_can", r)
    p = build_prototype(
        reference_surface("beer_can"), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=r, tws_radius=v["tws_radius"],
    )  # fmt: skip
    return v, p


def test_compiled_euclidean_patches_equal_the_python_bfs():
    s = reference_surface("RedCup_5k")
    seeds = np.random.default_rng(0).choice(s.n_vertices, 60, replace=False)
    ptr, idx = patch_lists(s.graph, s.vertices, seeds, 0.01, "euclidean")
    for k, z in enumerate(seeds):
        assert (
            idx[ptr[k] : ptr[k + 1]].tolist()
            == _euclidean_patch(s.graph, s.vertices, int(z), 0.01).tolist()
        )


def test_pair_codes_equal_the_vectorised_simple_and_necessary_tests(beer_can_r5):
    v, p = beer_can_r5
    g = _FingerGrower(p, 0, "exact", "highs", {})
    rng = np.random.default_rng(1)
    pts = np.unique(np.concatenate([p.patches[0], rng.choice(len(p.W), 40, replace=False)]))
    zs = np.arange(g.nz)

    def fresh() -> tuple[np.ndarray, np.ndarray]:  # no zone centre: every row is read
        return zone_table(g.nz, g.W.shape[1]), np.empty(len(g.Zr))

    simple = simple_fill(p.W[pts], p.zones, g.zsel)  # (points, zones)
    nec = necessary_fill(p.W[pts], p.zones, g.zsel)
    seen = set()
    for a, s in enumerate(pts.tolist()):
        for u in zs.tolist():
            args = (g.W, g.ZA, g.Zr, g.zptr, s, u, 0.0)
            code_simple = eval_pair(*args, SIMPLE, *fresh())
            code = eval_pair(*args, LP_NECESSARY, *fresh())
            assert (code_simple == FILLS) == simple[a, u]
            want = FILLS if simple[a, u] else (NEEDS_LP if nec[a, u] else MISSES)
            assert code == want
            seen.add(code)
    assert seen == {FILLS, NEEDS_LP, MISSES}  # every branch was exercised


def test_batched_candidates_answer_as_one_by_one(beer_can_r5):
    # with patches, candidates of one batch share points: a zone an LP fills for one of them
    # covers it for the others too (a batch once missed that and answered "not filled")
    v, p = beer_can_r5
    graph = p.surface.graph
    for inclusion, solver in (("exact", "highs"), ("coulomb", "clarabel")):
        f = 1
        region = np.array(v["regions"][f])
        ring = np.setdiff1d(np.unique(graph[region].indices), region)
        cand = np.concatenate([region[::4], ring[::3]])
        batch = _FingerGrower(p, f, inclusion, solver, {}).test(cand)
        single = [
            bool(_FingerGrower(p, f, inclusion, solver, {}).test(cand[k : k + 1])[0])
            for k in range(len(cand))
        ]
        assert batch.tolist() == single, inclusion


@pytest.mark.parametrize("r", [0.0, 5.0])
def test_compiled_growth_equals_the_level_loop(beer_can_r5, r):
    # the simple test's compiled growth (_kernels.grow) against the Python level loop, which the
    # other tests and a progress callback use: the same regions, candidates and cache
    v, p = _beer_can(r, beer_can_r5)
    for f in range(len(p.centers)):
        a, b = _FingerGrower(p, f, "simple", None, {}), _FingerGrower(p, f, "simple", None, {})
        ra, na = a.grow()
        rb, nb = b._grow_levels(None, 256)
        assert ra.tolist() == rb.tolist() == v["regions"][f]
        assert na == nb
        assert a.stats.simple == b.stats.simple


@pytest.mark.parametrize("r", [0.0, 5.0])
@pytest.mark.parametrize("gather", [True, False])
@pytest.mark.parametrize("inclusion", ["simple", "exact"])
def test_one_call_growth_equals_the_resumable_one(beer_can_r5, r, gather, inclusion, monkeypatch):
    # _kernels.grow_once (set-up and growth in one compiled call, used on small hulls) against
    # _FingerGrower.grow: the same regions, points tested and stats, from either zone set-up
    import icr_opt.regions as R

    v, p = _beer_can(r, beer_can_r5)
    monkeypatch.setattr(R, "GATHER_FACETS", 10**9 if gather else 0)
    p.drop_room_order()
    assert len(p.room_order()) == (6 if gather else 4)
    for f in range(len(p.centers)):
        g = _FingerGrower(p, f, inclusion, "daqp", {})
        region, tested = g.grow()
        out = R._grow_once(p, f, inclusion)
        if out is None:  # an LP for the solver: the caller grows it the resumable way
            assert inclusion == "exact" and g.stats.solved > 0
            continue
        got, got_tested, stats = out
        assert got.tolist() == region.tolist()
        if inclusion == "simple":
            assert got.tolist() == v["regions"][f]
        assert got_tested == tested and stats == g.stats
    p.drop_room_order()


@pytest.mark.parametrize("inclusion", ["simple", "exact"])
def test_one_call_growth_runs_on_small_hulls_only(beer_can_r5, inclusion, monkeypatch):
    # grow_regions takes the one-call path on hulls up to FUSED_FACETS facets without a
    # progress callback, and gives the same regions and stats either way
    import icr_opt.regions as R

    v, p = _beer_can(0.0, beer_can_r5)
    calls = []
    real = R._grow_once
    monkeypatch.setattr(R, "_grow_once", lambda p, f, inc: calls.append(f) or real(p, f, inc))
    fused = R.grow_regions(p, inclusion, solver="daqp")
    assert sorted(calls) == [0, 1, 2, 3]
    monkeypatch.setattr(R, "FUSED_FACETS", 0)
    plain = R.grow_regions(p, inclusion, solver="daqp")
    assert len(calls) == 4
    assert [r.tolist() for r in fused[0]] == [r.tolist() for r in plain[0]]
    if inclusion == "simple":
        assert [r.tolist() for r in fused[0]] == v["regions"]
    assert fused[1] == plain[1] and fused[2] == plain[2]
    R.grow_regions(p, inclusion, solver="daqp", certify=False)  # the solver for every LP
    assert len(calls) == 4


def test_finger_order_starts_the_roomiest_finger_first_only_when_it_stands_out():
    # the order decides only which thread grows which finger when: the built-in cup's third
    # finger (about 300 points against 4-60) starts first, the reference grasps keep theirs,
    # and the regions are the same in any order
    from icr_opt.datasets import load_surface
    from icr_opt.objects import prototype_grasp
    from icr_opt.regions import finger_order, grow_regions

    p = build_prototype(
        load_surface("builtin:cup"), prototype_grasp("cup"), mu=1.0, alpha=0.56, patch_radius=1.0
    )
    assert finger_order(p) == [2, 0, 1, 3]
    regions = grow_regions(p, "simple")[0]
    assert max(range(4), key=lambda f: len(regions[f])) == 2
    serial = grow_regions(p, "simple", parallel=False)[0]
    assert [r.tolist() for r in regions] == [r.tolist() for r in serial]
    for model in ("RedCup_5k", "beer_can", "sphere"):
        v = _vector(model, 0.0)
        q = build_prototype(
            reference_surface(model), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
            patch_radius=0.0, tws_radius=v["tws_radius"],
        )  # fmt: skip
        assert finger_order(q) is None, model


def test_one_call_exact_growth_hands_solver_pairs_back(beer_can_r5, monkeypatch):
    # an exact finger whose LP the compiled simplex cannot settle: grow_once says so (None)
    # and grow_regions grows that finger the resumable way, with the same regions
    import dataclasses

    import icr_opt.regions as R

    _, p = _beer_can(0.0, beer_can_r5)
    want = R.grow_regions(p, "exact", solver="daqp", parallel=False)
    monkeypatch.setattr(R, "FUSED_FACETS", 0)
    plain = R.grow_regions(p, "exact", solver="daqp", parallel=False)
    monkeypatch.setattr(R, "FUSED_FACETS", 16_384)
    # a band so wide that no Farkas vector proves a miss: those LPs go to DAQP
    monkeypatch.setattr(R, "tol", dataclasses.replace(R.tol, lp_certificate=1e6))
    assert R._grow_once(p, 0, "exact") is None
    got = R.grow_regions(p, "exact", solver="daqp", parallel=False)
    assert [r.tolist() for r in got[0]] == [r.tolist() for r in want[0]]
    assert sum(s.solved for s in got[2]) > 0
    assert [r.tolist() for r in plain[0]] == [r.tolist() for r in want[0]]


def test_zone_centres_decide_as_full_scans(beer_can_r5):
    # after a growth the zones have centres (eval_pair stops a scan early when the centre's
    # margins prove the remaining rows met); a fresh scan of every row agrees on every pair
    v, p = beer_can_r5
    g = _FingerGrower(p, 2, "simple", None, {})
    g.grow()
    assert (g.cen[:, 6] > 0).sum() > 0.5 * g.nz  # most zones got a centre
    rows = np.flatnonzero(g.row_of >= 0)
    rng = np.random.default_rng(5)
    n_fills = 0
    for s in rng.choice(rows, 60, replace=False).tolist():
        for u in range(g.nz):
            args = (g.W, g.ZA, g.Zr, g.zptr, s, u, 0.0, SIMPLE)
            with_centre = eval_pair(*args, g.cen.copy(), g.suf.copy())
            fresh = eval_pair(*args, zone_table(g.nz, g.W.shape[1]), np.empty(len(g.Zr)))
            assert with_centre == fresh
            n_fills += fresh == FILLS
    assert n_fills > 100


def test_compiled_edge_patches_equal_scipy_dijkstra():
    from icr_opt.datasets import load_surface

    s = load_surface("builtin:cup")
    seeds = np.random.default_rng(0).choice(len(s.vertices), 200, replace=False)
    for r in (1.0, 3.0, 6.0, 25.0):
        want = patch_lists(s.graph, s.vertices, seeds, r, "edge", s.valid)
        got = patch_lists(s.graph, s.vertices, seeds, r, "edge", s.valid, symmetric=True)
        assert np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1]), r


@pytest.mark.parametrize("edge", [True, False])
def test_isolated_seeds_are_exactly_the_one_point_patches(edge: bool) -> None:
    """The growth's shortcut (:func:`icr_opt._kernels._isolated`) holds for a set of seeds
    exactly when the patch search gives every one of them a patch of its own point alone
    (before invalid vertices are dropped), for radii around the cup's edge lengths."""
    from icr_opt._kernels import _isolated, edge_patches, euclidean_patches
    from icr_opt.datasets import load_surface
    from icr_opt.regions import _graph_arrays

    s = load_surface("builtin:cup")
    indptr, indices, data, V = _graph_arrays(s)
    rng = np.random.default_rng(3)
    lengths = np.quantile(data, [0.0, 0.01, 0.2, 0.5])
    seen = set()
    for trial in range(400):
        seeds = rng.choice(len(s.vertices), int(rng.integers(1, 4)), replace=False)
        seeds = seeds.astype(np.int64)
        r = float(lengths[trial % 4] * rng.uniform(0.9, 1.1))
        if trial % 7 == 0:  # exactly an edge's length: that edge is in the patch
            r = float(data[indptr[seeds[0]]])
        if edge:
            ptr, _ = edge_patches(indptr, indices, data, seeds, r)
        else:
            ptr, _ = euclidean_patches(indptr, indices, V, seeds, r)
        alone = bool(np.all(np.diff(ptr) == 1))
        assert _isolated(indptr, indices, data, V, seeds, r, edge) == alone, (trial, r)
        seen.add(alone)
    assert seen == {True, False}


def test_compiled_growth_equals_the_level_loop_edge_metric():
    from icr_opt.datasets import load_surface
    from icr_opt.objects import prototype_grasp
    from icr_opt.regions import _grow_once

    s = load_surface("builtin:cup")
    for r in (0.0, 1.0, 6.0):
        p = build_prototype(s, prototype_grasp("cup"), mu=1.0, alpha=0.56, patch_radius=r)
        for f in range(len(p.centers)):
            a = _FingerGrower(p, f, "simple", None, {})
            b = _FingerGrower(p, f, "simple", None, {})
            ra, na = a.grow()
            rb, nb = b._grow_levels(None, 256)
            assert ra.tolist() == rb.tolist() and na == nb, (r, f)
            rc, nc, stats = _grow_once(p, f, "simple")  # the one-call growth of small hulls
            assert rc.tolist() == ra.tolist() and nc == na and stats == a.stats, (r, f)
        p.drop_room_order()


# --- the compiled LP (game_bounds) and the compiled exact growth -------------------------------


def _game_value(C: np.ndarray, rho: np.ndarray) -> float:
    """``max_{lambda in simplex} min_t (C lambda - rho)_t`` by HiGHS (an independent LP)."""
    from scipy.optimize import linprog

    m, K = C.shape
    res = linprog(
        np.r_[np.zeros(K), -1.0], A_ub=np.c_[-C, np.ones(m)], b_ub=-rho,
        A_eq=np.r_[np.ones(K), 0.0][None], b_eq=[1.0], bounds=[(0, None)] * K + [(None, None)],
        method="highs",
    )  # fmt: skip
    assert res.status == 0
    return float(-res.fun)


def test_game_bounds_bracket_the_lp_value_tightly():
    # random games, and degenerate ones (integer data, every row twice: ties in every ratio test)
    from icr_opt._kernels import game_bounds

    rng = np.random.default_rng(0)
    for trial in range(600):
        m, K = int(rng.integers(1, 60)), int(rng.integers(2, 12))
        C = rng.normal(size=(m, K))
        rho = 0.5 * rng.normal(size=m) + 0.5 * rng.normal()
        if trial % 3 == 0:
            C, rho = np.vstack([np.round(C)] * 2), np.concatenate([np.round(rho)] * 2)
        lo, hi = game_bounds(C, rho, 10_000)
        v = _game_value(C, rho)
        assert lo <= v + 1e-9 and v - 1e-9 <= hi and hi - lo <= 1e-9, (trial, lo, v, hi)


def test_game_bounds_stopping_early_decide_as_the_converged_bounds():
    # with stops at lo >= 0 and hi < -band the certificate returns as soon as it can decide;
    # the decision (filled / not filled / a solver's) must be the converged one
    from icr_opt._kernels import game_bounds

    def decide(lo: float, hi: float, band: float) -> int:
        return 1 if lo >= 0.0 else (-1 if hi < -band else 0)

    rng = np.random.default_rng(2)
    early = 0
    for trial in range(400):
        m, K = int(rng.integers(1, 60)), int(rng.integers(2, 12))
        C = rng.normal(size=(m, K))
        rho = 0.5 * rng.normal(size=m) + 0.5 * rng.normal()
        band = [1e-5, 0.05, 0.5][trial % 3]
        lo, hi = game_bounds(C, rho, 10_000)
        slo, shi = game_bounds(C, rho, 10_000, 0.0, -band)
        assert decide(slo, shi, band) == decide(lo, hi, band), trial
        assert slo <= lo + 1e-12 and shi >= hi - 1e-12  # never tighter than converged
        early += hi - lo < 1e-9 < shi - slo
    assert early > 20  # the stops do cut rounds


def test_game_bounds_certificates_hold_by_themselves():
    # lo is met by an explicit convex combination; hi < 0 is a Farkas vector: recheck both from
    # the definitions (every convex combination is a mix of the K vertices e_l)
    from icr_opt._kernels import game_bounds

    rng = np.random.default_rng(1)
    for _ in range(200):
        C = rng.normal(size=(int(rng.integers(3, 40)), 8))
        rho = rng.normal(size=len(C)) * 0.3
        lo, hi = game_bounds(C, rho, 10_000)
        lam = rng.dirichlet(np.ones(8), size=500)  # random combinations never beat hi
        assert (np.min(lam @ C.T - rho, axis=1) <= hi + 1e-12).all()
        # no pure strategy (one cone edge alone) beats the optimum lo either
        assert (np.min(C - rho[:, None], axis=0)).max() <= lo + 1e-12 <= hi + 2e-12


def test_game_bounds_best_combination_meets_lo():
    # lam_best is the convex combination whose worst row is lo (the certificate "filled")
    from icr_opt._kernels import game_bounds

    rng = np.random.default_rng(3)
    for _ in range(200):
        K = int(rng.integers(2, 10))
        C = rng.normal(size=(int(rng.integers(1, 40)), K))
        rho = rng.normal(size=len(C)) * 0.3
        lam = np.full(K, np.nan)
        lo, hi = game_bounds(C, rho, 10_000, np.inf, -np.inf, lam)
        assert lam.min() >= 0 and abs(lam.sum() - 1) < 1e-12
        assert np.min(C @ lam - rho) >= lo - 1e-12


def test_lp_stage_combinations_are_witnesses(beer_can_r5):
    # every pair inclusion_rows proves filled hands back its combination, which meets every
    # facet of the zone, and the stage's first try (_combination_miss) accepts it
    from icr_opt._kernels import FILLS, LP_FILLS, _combination_miss, inclusion_rows

    _, p = _beer_can(0.0, beer_can_r5)
    seen = missed = 0
    for f in range(len(p.centers)):
        g = _FingerGrower(p, f, "exact", None, {})
        K = g.W.shape[1]
        for s in range(0, len(p.surface.vertices), 7):
            for u in range(g.nz):
                lam = np.full(K + 1, np.nan)
                answer, _, _ = inclusion_rows(
                    g.W, g.ZA, g.Zr, g.Zf, g.zptr, s, u, 0.0, 1e-5, lam, np.empty(2 * K)
                )
                if answer not in (FILLS, LP_FILLS):
                    continue
                seen += answer == LP_FILLS
                w = lam[:K] @ g.W[s]
                rows = slice(g.zptr[u], g.zptr[u + 1])
                assert lam[:K].min() >= 0 and abs(lam[:K].sum() - 1) < 1e-12
                assert (g.ZA[rows] @ w - g.Zr[rows] >= -1e-12).all()
                cen = zone_table(g.nz, K)
                cen[u, 8 : 8 + K] = lam[:K]
                cen[u, 8 + K] = 1.0
                a0, a1 = g.zptr[u], g.zptr[u + 1]
                if (g.ZA[rows] @ w - g.Zr[rows] > 1e-12).all():
                    assert _combination_miss(g.W, g.ZA, g.Zr, a0, a1, s, cen, u, K) == -1
                # on a neighbouring point the same weights: the first facet they miss
                s2 = (s + 1) % len(p.surface.vertices)
                m = g.ZA[rows] @ (lam[:K] @ g.W[s2]) - g.Zr[rows]
                if np.abs(m).min() > 1e-12:
                    want = int(np.argmax(m < 0)) if (m < 0).any() else -1
                    got = _combination_miss(g.W, g.ZA, g.Zr, a0, a1, s2, cen, u, K)
                    assert got == want, (f, s2, u)
                    missed += want >= 0
    assert seen > 10 and missed > 10


def test_lp_stage_farkas_vectors_prove_misses(beer_can_r5):
    # every Farkas vector inclusion_rows hands back proves its own pair missed; reused on other
    # points of the finger (as _lp_zone does), it only ever proves pairs whose LP (HiGHS, an
    # independent solver) is infeasible
    from scipy.optimize import linprog

    from icr_opt._kernels import LP_MISSES, _farkas_misses, inclusion_rows

    _, p = _beer_can(0.0, beer_can_r5)
    band = 1e-5
    proved = reused = 0
    for f in range(len(p.centers)):
        g = _FingerGrower(p, f, "exact", None, {})
        K = g.W.shape[1]
        pts = list(range(0, len(p.surface.vertices), 11))
        for u in range(g.nz):
            cen = zone_table(g.nz, K)
            for s in pts:
                lam, far = np.empty(K + 1), np.empty(2 * K)
                answer, _, _ = inclusion_rows(
                    g.W, g.ZA, g.Zr, g.Zf, g.zptr, s, u, 0.0, band, lam, far
                )
                if answer != LP_MISSES:
                    continue
                y = far[K:]
                assert y.min() >= 0 and abs(y.sum() - 1) < 1e-12 and (y > 0).sum() <= K
                cen[u, 10 + K : 10 + 3 * K] = far
                assert _farkas_misses(g.W, g.ZA, g.Zr, g.zptr, s, u, cen, K, band)
                proved += 1
                break
            else:
                continue
            rows = slice(g.zptr[u], g.zptr[u + 1])
            for s in pts[::3]:
                if not _farkas_misses(g.W, g.ZA, g.Zr, g.zptr, s, u, cen, K, band):
                    continue
                C = g.ZA[rows] @ g.W[s].T  # (T, K): a_t . w_l
                lp = linprog(
                    np.zeros(K), A_ub=-C, b_ub=-g.Zr[rows], A_eq=np.ones((1, K)), b_eq=[1.0],
                    bounds=[(0, None)] * K, method="highs",
                )  # fmt: skip
                assert lp.status == 2, (f, u, s)  # infeasible
                reused += 1
    assert proved > 5 and reused > 20


@pytest.mark.parametrize("model", ["RedCup_5k", "beer_can", "sphere"])
def test_every_pair_the_exact_growth_settles_agrees_with_highs(model):
    # point contacts: every (point, zone) pair the compiled exact growth cached as LP_FILLS or
    # LP_MISSES without a solver (the zone's last combination or Farkas vector, the necessary
    # test, the witnesses, the simplex certificates) against HiGHS on Proposition 1's LP
    from scipy.optimize import linprog

    from icr_opt._kernels import LP_FILLS, LP_MISSES

    v = _vector(model, 0.0)
    p = build_prototype(
        reference_surface(model), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=0.0, tws_radius=v["tws_radius"],
    )  # fmt: skip
    n = 0
    for f in range(len(p.centers)):
        g = _FingerGrower(p, f, "exact", "daqp", {})
        g.grow()
        K = g.W.shape[1]
        for s in np.flatnonzero(g.row_of >= 0).tolist():
            for u in range(g.nz):
                code = g.code[g.row_of[s], u]
                if code not in (LP_FILLS, LP_MISSES):
                    continue
                rows = slice(g.zptr[u], g.zptr[u + 1])
                lp = linprog(
                    np.zeros(K), A_ub=-(g.ZA[rows] @ g.W[s].T), b_ub=-g.Zr[rows],
                    A_eq=np.ones((1, K)), b_eq=[1.0], bounds=[(0, None)] * K, method="highs",
                )  # fmt: skip
                assert lp.status in (0, 2) and (lp.status == 0) == (code == LP_FILLS), (f, s, u)
                n += 1
        assert g.stats.solved == 0
    assert n > 100


@pytest.mark.parametrize("r", [0.0, 5.0])
def test_compiled_exact_growth_equals_the_level_loop(beer_can_r5, r):
    # exact: the compiled growth with its LP stage against the Python level loop with the same
    # certificates, and against every LP on DAQP (certify=False): regions and candidates. (The
    # counts differ: the compiled stage stops a candidate at its first zone no LP fills, and
    # its LP answers serve the rest of the level at once.)
    v, p = _beer_can(r, beer_can_r5)
    certified = 0
    for f in range(len(p.centers)):
        a = _FingerGrower(p, f, "exact", "daqp", {})
        b = _FingerGrower(p, f, "exact", "daqp", {})
        c = _FingerGrower(p, f, "exact", "daqp", {}, certify=False)
        ra, na = a.grow()
        rb, nb = b._grow_levels(None, 256)
        rc, nc = c.grow()
        assert ra.tolist() == rb.tolist() == rc.tolist() and na == nb == nc, f
        assert b.stats.simple == c.stats.simple, f
        assert a.stats.solved == b.stats.solved == 0 and c.stats.solved == b.stats.certified
        certified += a.stats.certified
    assert certified > 100


def test_compiled_exact_growth_resumes_after_solver_pairs(beer_can_r5, monkeypatch):
    # a certificate band wider than any LP's margin: every infeasible LP is a close call that
    # the kernel hands back (PENDING) for DAQP; the resumed growth gives the same region
    import dataclasses

    from icr_opt import regions

    v, p = beer_can_r5
    want = [_FingerGrower(p, f, "exact", "daqp", {}).grow() for f in range(len(p.centers))]
    monkeypatch.setattr(regions, "tol", dataclasses.replace(regions.tol, lp_certificate=1e9))
    solved = 0
    for f in range(len(p.centers)):
        g = _FingerGrower(p, f, "exact", "daqp", {})
        got = g.grow()
        assert got[0].tolist() == want[f][0].tolist() and got[1] == want[f][1], f
        solved += g.stats.solved
    assert solved > 20


def test_compiled_coplanar_groups_equal_the_numpy_grouping():
    # the hull's merge of coplanar facets: the built-in cup's GWS (point contacts and r = 3,
    # where qhull splits flat regions into many coplanar simplices), and random rows repeated
    # with perturbations below and above the merge tolerance
    from scipy.spatial import ConvexHull

    from icr_opt._kernels import coplanar_groups, normalize_and_hash
    from icr_opt.datasets import load_surface
    from icr_opt.hull import _MIX, _coplanar_groups
    from icr_opt.objects import prototype_grasp

    s = load_surface("builtin:cup")
    cases = []
    for r in (0.0, 3.0):
        p = build_prototype(s, prototype_grasp("cup"), mu=1.0, alpha=0.56, patch_radius=r)
        cases.append(np.ascontiguousarray(ConvexHull(p.gws.W, qhull_options="Qx").equations))
    rng = np.random.default_rng(3)
    base = rng.normal(size=(300, 7))
    rows = base[rng.integers(0, 300, 900)] + rng.choice([0.0, 1e-13, 1e-6], (900, 1))
    cases.append(rows)
    merged = 0
    for eq in cases:
        eq = eq.copy()
        h, _, A, b = normalize_and_hash(eq, 1e-9, _MIX)
        assert np.array_equal(A, eq[:, :6]) and np.array_equal(b, -eq[:, 6])
        inverse, n = coplanar_groups(eq, 1e-9, h)
        want = _coplanar_groups(eq, 1e-9)
        assert np.array_equal(inverse, want) and n == want.max() + 1
        merged += len(eq) - n
    assert merged > 100


def test_finger_zones_by_gathering_equal_the_facet_scan(beer_can_r5, monkeypatch):
    # small hulls gather each zone's rows through the vertices' facet lists, large ones scan
    # every facet in room order: the same zones, row for row
    import icr_opt.regions as R

    _, p = beer_can_r5
    out = {}
    for limit in (0, 10**9):
        monkeypatch.setattr(R, "GATHER_FACETS", limit)
        p.drop_room_order()
        assert len(p.room_order()) == (4 if limit == 0 else 6)
        out[limit] = [p.finger_zones(p.zones.of_finger(f), with_facets=True) for f in range(4)]
    p.drop_room_order()
    for scan, gather in zip(out[0], out[10**9], strict=True):
        assert all(np.array_equal(a, b) for a, b in zip(scan, gather, strict=True))


def test_hull_vertex_degrees_count_the_facets_of_every_vertex():
    # the degrees come from the compiled vertex pass when no facet merges, and from the merged
    # incidence otherwise; both must equal the facet count of every vertex's incidence row
    from icr_opt.datasets import load_surface
    from icr_opt.hull import compute_wrench_space
    from icr_opt.objects import prototype_grasp

    s = load_surface("builtin:cup")
    p = build_prototype(s, prototype_grasp("cup"), mu=1.0, alpha=0.56, patch_radius=3.0)
    generic = compute_wrench_space(np.random.default_rng(5).normal(size=(60, 6)))
    assert generic._degrees is not None  # no coplanar facets: the compiled counts
    assert p.gws.n_simplices > p.gws.n_facets  # the cup's flat regions merge
    for ws in (generic, p.gws):
        counts = np.diff(ws.incidence.indptr)
        assert np.array_equal(ws.vertex_degrees(), counts)


@pytest.mark.parametrize("inclusion", ["simple", "exact"])
def test_compiled_growth_reports_progress_as_the_level_loop(beer_can_r5, inclusion):
    # with a progress callback the compiled growth returns after every level to report it:
    # the same calls, with the same counts, as the Python level loop makes
    v, p = beer_can_r5
    for f in (0, 3):
        compiled: list[tuple[int, int, int, bool]] = []
        levels: list[tuple[int, int, int, bool]] = []
        a = _FingerGrower(p, f, inclusion, "daqp", {})
        b = _FingerGrower(p, f, inclusion, "daqp", {})
        ra, _ = a.grow(lambda *x: compiled.append(x))  # noqa: B023 - used within the iteration
        rb, _ = b._grow_levels(lambda *x: levels.append(x), 256)  # noqa: B023
        assert ra.tolist() == rb.tolist()
        assert compiled == levels and len(compiled) > 3 and compiled[-1][3], (f, inclusion)


@pytest.mark.parametrize("model", ["beer_can", "sphere"])
def test_lazy_lp_answers_are_certificates_that_agree_with_the_full_pass_and_highs(model):
    # _lazy_pair (constraint generation on the zone's rows, seeded by the zone's last pair) on
    # the pairs the LP stage gets (no primitive wrench fills the zone), points in order of
    # distance from the finger's centre with one zone table per finger, as the growth keeps
    # it: every answer is a certificate that holds by itself, agrees with inclusion_rows (the
    # full pass and game_bounds) wherever that decides, and with HiGHS
    from scipy.optimize import linprog

    from icr_opt import _kernels as kern

    LP_FILLS, LP_MISSES = kern.LP_FILLS, kern.LP_MISSES

    v = _vector(model, 0.0)
    p = build_prototype(
        reference_surface(model), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=0.0, tws_radius=v["tws_radius"],
    )  # fmt: skip
    band = 1e-5
    seen = {FILLS: 0, MISSES: 0, LP_MISSES: 0, NEEDS_LP: 0}
    V = p.surface.vertices
    for f in range(len(p.centers)):
        g = _FingerGrower(p, f, "exact", None, {})
        K = g.W.shape[1]
        fw, iw, bw = kern.lp_workspace(K, g.zptr, g.Zr, True)
        olo, ofar = kern._lazy_offsets(K, kern.LAZY_ROWS_PER_WRENCH * K + 2)[9:]
        cen = zone_table(g.nz, K)
        near = np.argsort(np.linalg.norm(V - V[p.centers[f]], axis=1))[:120]
        for s in near.tolist():
            for u in range(g.nz):
                rows = slice(g.zptr[u], g.zptr[u + 1])
                C = g.ZA[rows] @ g.W[s].T  # (T, K): a_t . w_l
                if (C >= g.Zr[rows, None]).all(axis=0).any():
                    continue  # Corollary 1 fills it: not the LP stage's
                a = kern._lazy_pair(
                    g.W, g.ZA, g.Zr, g.zptr[u], g.zptr[u + 1], fw[len(fw) - g.nz + u], s, 0.0,
                    band, cen, u, fw, iw, bw,
                )  # fmt: skip
                lam, far = fw[olo : olo + K], fw[ofar : ofar + 2 * K]
                b, _, _ = kern.inclusion_rows(
                    g.W, g.ZA, g.Zr, g.Zf, g.zptr, s, u, 0.0, band, np.empty(K + 1),
                    np.empty(2 * K),
                )  # fmt: skip
                seen[a] += 1
                if a == NEEDS_LP:
                    continue
                lp = linprog(
                    np.zeros(K), A_ub=-C, b_ub=-g.Zr[rows], A_eq=np.ones((1, K)), b_eq=[1.0],
                    bounds=[(0, None)] * K, method="highs",
                )  # fmt: skip
                assert lp.status in (0, 2) and (lp.status == 0) == (a == FILLS), (f, s, u, a)
                if a == FILLS:
                    assert b in (FILLS, LP_FILLS, NEEDS_LP), (f, s, u)
                    assert lam.min() >= 0 and abs(lam.sum() - 1) < 1e-12
                    cen[u, 8 : 8 + K] = lam
                    cen[u, 8 + K] = 1.0
                    a0, a1 = g.zptr[u], g.zptr[u + 1]
                    assert kern._combination_miss(g.W, g.ZA, g.Zr, a0, a1, s, cen, u, K) == -1
                elif a == MISSES:
                    assert b == MISSES, (f, s, u)
                else:
                    assert b in (MISSES, LP_MISSES, NEEDS_LP), (f, s, u)
                    cen[u, 10 + K : 10 + 3 * K] = far
                    assert kern._farkas_misses(g.W, g.ZA, g.Zr, g.zptr, s, u, cen, K, band)
    assert min(seen[FILLS], seen[MISSES], seen[LP_MISSES]) > 20, seen
    assert seen[NEEDS_LP] <= 0.02 * sum(seen.values()), seen
