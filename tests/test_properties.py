"""Hypothesis property tests on random objects and random grasps (issue 7, part 4).

Objects are trimesh primitives (icospheres, subdivided boxes, capsules; 146 to 642 vertices),
stretched along the axes and jittered vertex by vertex (1% of their size), so no two are alike
and none is symmetric. Grasps are 4 random centre points, kept when the centre points alone are
force closure (a drawn object that gives none in 60 tries is rejected with ``assume``). The
paper profile is used throughout, with mu = 0.8 and L = 8.

What is already checked on the icrcpp reference models lives in ``tests/test_regions.py`` and
``tests/test_reference.py`` and is not repeated here: nesting at r = 0 and on RedCup at
r = 4 mm, r = 0 against the reference vectors, parallel = serial on beer_can, 200-member
families on the point-contact cases, "a larger TWS gives smaller regions" on the sphere (simple),
finger order, and ``exact`` on every accepted LP backend. ``tests/test_backends.py`` runs every
backend on the fixed problems of ``tests/problems.py``. This module adds the random-object and
random-LP versions.

Example counts (``max_examples``; every test is derandomized, so CI sees the same examples):

=======================================================  ========  ==========================
property                                                 examples  per example
=======================================================  ========  ==========================
translation invariance (paper profile), simple + exact   6         2 translations
uniform scaling, r scaled alike, simple with patches     6         1 scale factor
rotations: Jaccard index >= ROTATION_JACCARD_BOUND       8         1 rotation
rotations: median Jaccard >= ROTATION_MEDIAN_BOUND       (24)      seeded, not hypothesis
alpha shrinks -> regions grow (exact, with patches)      5         2 alphas
simple ⊆ exact ⊆ exact-patch, exact ⊆ coulomb (patches)   4         4 tests
r below the shortest edge == point contacts              5         simple + exact
every sampled family member holds the task (patches)     3         12 members
backends agree on random LPs (highs, clarabel, daqp)     25        1 LP + 1 infeasible LP
backends agree on random inclusion LPs                   25        1 LP
determinism: runs, parallel on/off, LP backends (exact)  4         5 runs
=======================================================  ========  ==========================

Rotation bound: the cone's discretised edges turn with the global frame, so regions change a
little under a rotation (and a grasp at the margin of force closure may even lose it; such
examples are rejected). Measured on 240 random (object, grasp, rotation) triples, simple test,
point contacts (``python tests/test_properties.py 240`` reruns it and writes
``benchmarks/results/rotation_jaccard.json``): Jaccard index of the pooled (finger, vertex)
sets min 0.381, 5th percentile 0.636, median 0.844, mean 0.832; 15.8% of the rotations leave
the regions identical. The regions here have 2 to 40 vertices per finger, so one vertex more or
less moves the index a lot. Bounds: every example >= 0.3 (under the minimum seen), and the
median of 24 seeded triples >= 0.7 (the median over all 240 is 0.844).
"""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from icr_opt.backends import LinearProgram, available, solve
from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
from icr_opt.exceptions import NotForceClosure
from icr_opt.hull import compute_wrench_space
from icr_opt.inclusion import build_inclusion_lp
from icr_opt.regions import compute_regions
from icr_opt.surface import Surface

ROOT = Path(__file__).resolve().parents[1]
MU, L = 0.8, 8
KINDS = ("icosphere", "box", "capsule")
#: Smallest Jaccard index |A ∩ B| / |A ∪ B| of the pooled (finger, vertex) sets of a grasp's
#: regions before and after a random rotation of the object (simple test, point contacts).
ROTATION_JACCARD_BOUND = 0.3
#: Smallest median of that index over the 24 seeded triples of ``test_rotation_jaccard_median``.
ROTATION_MEDIAN_BOUND = 0.7
#: LP backends held to 1e-7 in tests/test_backends.py that have a direct API.
EXACT_LP = [b for b in ("highs", "clarabel", "daqp") if b in available("lp")]

COMMON = settings(
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


# --- random objects and grasps ----------------------------------------------------------------


@functools.lru_cache(maxsize=64)
def random_mesh(kind: str, seed: int) -> Any:
    """A jittered, stretched primitive (146-642 vertices), watertight."""
    import trimesh

    rng = np.random.default_rng(seed)
    if kind == "icosphere":
        m = trimesh.creation.icosphere(subdivisions=int(rng.integers(2, 4)))
    elif kind == "box":
        m = trimesh.creation.box(extents=rng.uniform(0.6, 1.6, 3))
        m = m.subdivide().subdivide().subdivide()
    else:
        m = trimesh.creation.capsule(
            height=float(rng.uniform(0.5, 1.5)), radius=float(rng.uniform(0.3, 0.6)), count=[12, 12]
        )
    V = np.asarray(m.vertices) * rng.uniform(0.7, 1.3, 3)
    V = V + 0.01 * float(np.ptp(V, axis=0).max()) * rng.normal(size=V.shape)
    return trimesh.Trimesh(V, np.asarray(m.faces), process=False)


def surface_of(mesh: Any, scale: float = 1.0) -> Surface:
    return Surface.from_mesh(mesh, "paper", scale=scale)


def random_grasp(surface: Surface, seed: int, fingers: int = 4, tries: int = 60) -> list[int]:
    """Random force-closure centres (centre points only), or reject the example."""
    W = primitive_wrenches(surface.points, surface.normals, surface.lam, ContactModel(MU, L))
    rng = np.random.default_rng(seed)
    for _ in range(tries):
        I = rng.choice(surface.n_vertices, fingers, replace=False)
        if compute_wrench_space(*wrench_matrix(W, I)).force_closure:
            return [int(i) for i in I]
    assume(False)
    raise AssertionError("unreachable")


def mean_edge(surface: Surface) -> float:
    return float(np.asarray(surface.graph.data).mean())


def min_edge(surface: Surface) -> float:
    return float(np.asarray(surface.graph.data).min())


objects = st.tuples(st.sampled_from(KINDS), st.integers(0, 2**16))
seeds = st.integers(0, 2**16)


def regions(surface: Surface, centers: list[int], **kw: Any) -> list[list[int]]:
    kw = {"mu": MU, "cone_edges": L, "alpha": 0.5, "parallel": False, **kw}
    return [r.tolist() for r in compute_regions(surface, centers, **kw).regions]


def subset(a: list[list[int]], b: list[list[int]]) -> bool:
    return all(set(x) <= set(y) for x, y in zip(a, b, strict=True))


def jaccard(a: list[list[int]], b: list[list[int]]) -> float:
    sa = {(f, v) for f, r in enumerate(a) for v in r}
    sb = {(f, v) for f, r in enumerate(b) for v in r}
    return len(sa & sb) / len(sa | sb)


def rotation_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def moved(mesh: Any, R: np.ndarray | None = None, t: np.ndarray | None = None) -> Any:
    import trimesh

    V = np.asarray(mesh.vertices)
    if R is not None:
        V = V @ R.T
    if t is not None:
        V = V + t
    return trimesh.Trimesh(V, np.asarray(mesh.faces), process=False)


quaternions = st.tuples(*[st.floats(-1, 1) for _ in range(4)]).filter(
    lambda q: 0.1 < math.sqrt(sum(c * c for c in q))
)


# --- invariances ------------------------------------------------------------------------------


@settings(COMMON, max_examples=6, deadline=None)
@given(objects, seeds, st.tuples(*[st.floats(-10, 10) for _ in range(3)]), st.floats(-1e3, 1e3))
def test_translation_invariance(obj, gseed, shift, far) -> None:
    mesh = random_mesh(*obj)
    s = surface_of(mesh)
    I = random_grasp(s, gseed)
    base_simple = regions(s, I)
    base_exact = regions(s, I, inclusion="exact")
    for t in (np.asarray(shift), np.full(3, far)):
        st_ = surface_of(moved(mesh, t=t))
        assert regions(st_, I) == base_simple
        assert regions(st_, I, inclusion="exact") == base_exact


@settings(COMMON, max_examples=6, deadline=None)
@given(objects, seeds, st.floats(0.01, 100.0))
def test_uniform_scaling_with_r_scaled(obj, gseed, k) -> None:
    mesh = random_mesh(*obj)
    s = surface_of(mesh)
    I = random_grasp(s, gseed)
    r = 1.2 * mean_edge(s)
    assert regions(surface_of(mesh, scale=k), I, patch_radius=k * r) == regions(
        s, I, patch_radius=r
    )


@settings(COMMON, max_examples=8, deadline=None)
@given(objects, seeds, quaternions)
def test_rotation_changes_regions_only_a_little(obj, gseed, q) -> None:
    j = rotation_jaccard(obj, gseed, q)
    print(f"rotation Jaccard {j:.3f} ({obj[0]})")
    assert j >= ROTATION_JACCARD_BOUND


def rotation_jaccard(obj: tuple[str, int], gseed: int, q: tuple[float, ...]) -> float:
    mesh = random_mesh(*obj)
    s = surface_of(mesh)
    I = random_grasp(s, gseed)
    rotated = surface_of(moved(mesh, R=rotation_matrix(q)))  # type: ignore[arg-type]
    try:
        turned = regions(rotated, I)
    except NotForceClosure:
        # force closure of the L-gon cones is itself frame-dependent at the margin
        assume(False)
    return jaccard(regions(s, I), turned)


def test_rotation_jaccard_median() -> None:
    out = measure_rotations(24, seed=1)
    print({k: v for k, v in out.items() if k != "rows"})
    assert out["min"] >= ROTATION_JACCARD_BOUND
    assert out["median"] >= ROTATION_MEDIAN_BOUND


# --- monotonicity and nesting -----------------------------------------------------------------


@settings(COMMON, max_examples=5, deadline=None)
@given(objects, seeds, st.floats(0.3, 0.95), st.floats(0.3, 0.95))
def test_regions_grow_as_alpha_shrinks(obj, gseed, a1, a2) -> None:
    s = surface_of(random_mesh(*obj))
    I = random_grasp(s, gseed)
    lo, hi = sorted((a1, a2))
    kw = dict(inclusion="exact", patch_radius=0.8 * mean_edge(s))
    assert subset(regions(s, I, alpha=hi, **kw), regions(s, I, alpha=lo, **kw))


@settings(COMMON, max_examples=4, deadline=None)
@given(objects, seeds)
def test_simple_within_exact_within_exact_patch(obj, gseed) -> None:
    s = surface_of(random_mesh(*obj))
    I = random_grasp(s, gseed)
    kw = dict(alpha=0.8, patch_radius=0.8 * mean_edge(s))
    simple = regions(s, I, **kw)
    exact = regions(s, I, inclusion="exact", **kw)
    patch = regions(s, I, inclusion="exact-patch", **kw)
    coulomb = regions(s, I, inclusion="coulomb", **kw)
    assert subset(simple, exact) and subset(exact, patch) and subset(exact, coulomb)


@settings(COMMON, max_examples=5, deadline=None)
@given(objects, seeds, st.floats(0.0, 0.99))
def test_radius_below_shortest_edge_is_point_contact(obj, gseed, frac) -> None:
    s = surface_of(random_mesh(*obj))
    I = random_grasp(s, gseed)
    r = frac * min_edge(s) / (1 + 1e-6)
    res = compute_regions(s, I, mu=MU, cone_edges=L, alpha=0.5, patch_radius=r, parallel=False)
    assert res.patch_sizes == [1] * len(I)
    assert [x.tolist() for x in res.regions] == regions(s, I, patch_radius=0.0)
    assert regions(s, I, inclusion="exact", patch_radius=r) == regions(s, I, inclusion="exact")


@settings(COMMON, max_examples=3, deadline=None)
@given(objects, seeds, st.sampled_from(["simple", "exact"]))
def test_every_sampled_family_member_holds_the_task(obj, gseed, inclusion) -> None:
    s = surface_of(random_mesh(*obj))
    I = random_grasp(s, gseed)
    res = compute_regions(
        s, I, mu=MU, cone_edges=L, alpha=0.5, patch_radius=0.8 * mean_edge(s),
        inclusion=inclusion, parallel=False,
    )  # fmt: skip
    rep = res.verify_family(12, seed=gseed)
    assert rep.n == 12 and rep.all_held, rep.min_margin


# --- backends ---------------------------------------------------------------------------------


def random_lp(seed: int, m: int, n: int) -> tuple[LinearProgram, LinearProgram]:
    """A feasible bounded LP, and the same LP made infeasible by two contradictory rows."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n))
    x0 = rng.uniform(-1, 1, n)
    b = A @ x0 + rng.uniform(0.0, 1.0, m)
    c = rng.normal(size=n)
    lp = LinearProgram(c=c, A_ub=A, b_ub=b, lb=-2.0, ub=2.0)
    a = rng.normal(size=n)
    bad = LinearProgram(
        c=c, A_ub=np.vstack([A, a, -a]), b_ub=np.concatenate([b, [0.0, -1.0]]), lb=-2.0, ub=2.0
    )
    return lp, bad


@pytest.mark.skipif(len(EXACT_LP) < 2, reason="needs two exact LP backends")
@settings(COMMON, max_examples=25, deadline=None)
@given(seeds, st.integers(1, 30), st.integers(1, 12))
def test_backends_agree_on_random_lps(seed, m, n) -> None:
    lp, bad = random_lp(seed, m, n)
    sols = {b: solve(lp, b) for b in EXACT_LP}
    assert {str(s.status) for s in sols.values()} == {"optimal"}, sols
    ref = sols["highs"].objective if "highs" in sols else next(iter(sols.values())).objective
    for b, sol in sols.items():
        assert abs(sol.objective - ref) <= 1e-6 * (1 + abs(ref)), b
    assert {str(solve(bad, b).status) for b in EXACT_LP} == {"infeasible"}


@pytest.mark.skipif(len(EXACT_LP) < 2, reason="needs two exact LP backends")
@settings(COMMON, max_examples=25, deadline=None)
@given(seeds, st.integers(3, 12), st.integers(1, 6), st.floats(-1.0, 1.0))
def test_backends_agree_on_random_inclusion_lps(seed, K, m, offset) -> None:
    rng = np.random.default_rng(seed)
    Ws = rng.normal(size=(K, 6))
    Az = rng.normal(size=(m, 6))
    Az /= np.linalg.norm(Az, axis=1, keepdims=True)
    # centre the zone on the hull's support so both answers occur; keep clear of ties
    rho = (Az @ Ws.T).mean(axis=1) + offset
    margin = (Az @ Ws.T).max(axis=1) - rho
    assume(np.all(np.abs(margin) > 1e-6))
    statuses = {b: str(solve(build_inclusion_lp(Ws, Az, rho), b).status) for b in EXACT_LP}
    assert len(set(statuses.values())) == 1 and statuses[EXACT_LP[0]] in {"optimal", "infeasible"}


# --- determinism ------------------------------------------------------------------------------


def _doc(res: Any) -> dict[str, Any]:
    doc = res.to_json()
    doc.pop("timings")
    for s in doc["inclusion_stats"]:
        s.pop("solve_s")
    return doc


@settings(COMMON, max_examples=4, deadline=None)
@given(objects, seeds)
def test_deterministic_across_runs_threads_and_backends(obj, gseed) -> None:
    s = surface_of(random_mesh(*obj))
    I = random_grasp(s, gseed)
    kw = dict(mu=MU, cone_edges=L, alpha=0.5, inclusion="exact")
    first = compute_regions(s, I, parallel=True, **kw)
    again = compute_regions(s, I, parallel=True, **kw)
    serial = compute_regions(s, I, parallel=False, **kw)
    assert _doc(first) == _doc(again) == _doc(serial)
    for b in EXACT_LP:  # every LP on the backend, none settled by the compiled certificates
        other = compute_regions(s, I, solver=b, parallel=False, certify=False, **kw)
        assert [r.tolist() for r in other.regions] == [r.tolist() for r in first.regions], b
        assert other.tested == first.tested, b


# --- the rotation measurement -----------------------------------------------------------------


def measure_rotations(n: int = 60, seed: int = 0) -> dict[str, Any]:
    """Jaccard index over ``n`` random (object, grasp, rotation) triples."""
    import warnings

    rng = np.random.default_rng(seed)
    rows: list[dict[str, Any]] = []
    rejected = 0
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*assume.*")  # used here outside a test
        while len(rows) < n:
            rejected += _measure_one(rng, rows)
    return _summary(rows, rejected)


def _measure_one(rng: np.random.Generator, rows: list[dict[str, Any]]) -> int:
    """Append one measured triple to ``rows``; 1 if the drawn triple was rejected, else 0."""
    kind = KINDS[len(rows) % len(KINDS)]
    obj = (kind, int(rng.integers(0, 2**16)))
    q = tuple(float(v) for v in rng.normal(size=4))
    try:
        j = rotation_jaccard(obj, int(rng.integers(0, 2**16)), q)
    except Exception as exc:  # hypothesis' assume() rejects an object with no FC grasp
        if type(exc).__name__ != "UnsatisfiedAssumption":
            raise
        return 1
    rows.append({"object": kind, "seed": obj[1], "jaccard": j})
    return 0


def _summary(rows: list[dict[str, Any]], rejected: int) -> dict[str, Any]:
    js = np.array([r["jaccard"] for r in rows])
    return {
        "what": "Jaccard index of pooled (finger, vertex) region sets before/after a random "
        "rotation; simple test, point contacts, paper profile, mu 0.8, L 8, alpha 0.5",
        "n": len(rows),
        "rejected": rejected,
        "rejected_means": "no force-closure grasp found, or it lost force closure when rotated",
        "min": float(js.min()),
        "p05": float(np.percentile(js, 5)),
        "median": float(np.median(js)),
        "mean": float(js.mean()),
        "identical_fraction": float((js == 1.0).mean()),
        "bound_in_test": ROTATION_JACCARD_BOUND,
        "median_bound_in_test": ROTATION_MEDIAN_BOUND,
        "rows": rows,
    }


if __name__ == "__main__":
    out = measure_rotations(int(sys.argv[1]) if len(sys.argv) > 1 else 60)
    path = ROOT / "benchmarks" / "results" / "rotation_jaccard.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print({k: v for k, v in out.items() if k != "rows"})
