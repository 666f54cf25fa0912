"""Every installed LP/SOCP backend on the problems a patch-ICR computation poses.

Problem families (built with the public problem builders, from prototypes of the built-in
pencil and cup):

- ``inclusion-lp``: Proposition 1 LPs, ``conv W[s]`` against a search zone, for the (point, zone)
  pairs that region growth sends to the solver (simple test failed, necessary test passed), on
  points within a few edge rings of each prototype centre;
- ``coulomb-socp``: the circular-cone SOCPs of the same pairs;
- ``inscribed-ball``: the epsilon LP (centred ball) and the Chebyshev LP over the GWS
  H-representation;
- ``force-closure``: the min-weight LP on the GWS wrenches, and on the wrenches of two fingers
  only (not force closure);
- ``crosscheck``: the H-representation cross-check LPs: support LPs of sampled facets,
  extremality LPs of sampled vertices and ray-shooting LPs along random directions.

Every backend solves every problem once (``time_limit`` per problem, and a time budget per
backend and family after which its remaining problems are recorded as skipped). Each answer is
compared with the majority status of all backends and, when optimal, with the median optimal
objective, and its point is checked against the constraints. The notebook
``notebooks/solver_comparison.ipynb`` analyses the same rows.

    python -m benchmarks.solvers            # pencil r = 3 mm and cup r = 3 mm
    python -m benchmarks.solvers --quick    # pencil r = 2 mm, a few problems per family
"""

from __future__ import annotations

import collections
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import _common as C

NAME = "solvers"
FAMILIES = ("inclusion-lp", "coulomb-socp", "inscribed-ball", "force-closure", "crosscheck")
#: an optimal objective agrees with the reference when within OBJ_TOL * (1 + |reference|)
OBJ_TOL = 1e-5
#: a returned point is feasible when every constraint is violated by at most this (scaled)
FEAS_TOL = 1e-6


def _rings(surf: Any, start: int, k: int) -> list[int]:
    seen, frontier = {start}, [start]
    for _ in range(k):
        nxt = []
        for v in frontier:
            for y in surf.neighbors(v).tolist():
                if y not in seen and surf.valid[y]:
                    seen.add(y)
                    nxt.append(y)
        frontier = nxt
    return sorted(seen)


def inclusion_pairs(proto: Any, rings: int, limit: int, seed: int) -> list[tuple[int, int, int]]:
    """(finger, point, zone) pairs undecided by the simple and necessary tests, sampled."""
    surf, W, zones = proto.surface, proto.W, proto.zones
    pairs = []
    for f, c in enumerate(proto.centers):
        for s in _rings(surf, int(c), rings):
            for z in zones.of_finger(f).tolist():
                Az, rz = zones.constraints(z)
                V = Az @ W[s].T - rz[:, None]  # (constraints, wrenches)
                if (V >= 0).all(axis=0).any() or (V.max(axis=1) < 0).any():
                    continue  # decided by simple (a wrench inside) or by the necessary test
                pairs.append((f, s, z))
    rng = np.random.default_rng(seed)
    if len(pairs) > limit:
        pairs = [pairs[i] for i in np.sort(rng.choice(len(pairs), limit, replace=False))]
    return pairs


def support_lp(W: np.ndarray, a: np.ndarray) -> Any:
    """``max a . W^T lambda`` over the simplex (the support function of conv W at ``a``)."""
    from icr_opt.backends import LinearProgram

    m = len(W)
    return LinearProgram(
        c=-(W @ a), A_eq=np.ones((1, m)), b_eq=np.ones(1), lb=np.zeros(m), ub=np.ones(m)
    )


def extreme_lp(W: np.ndarray, v: int) -> Any:
    """Is ``W[v]`` a convex combination of the other (distinct) wrenches? Infeasible at a vertex."""
    from icr_opt.backends import LinearProgram

    others = W[~np.all(W == W[v], axis=1)]
    m = len(others)
    return LinearProgram(
        c=np.zeros(m), A_eq=np.vstack([others.T, np.ones((1, m))]), b_eq=np.r_[W[v], 1.0],
        lb=np.zeros(m), ub=np.ones(m),
    )  # fmt: skip


def problem_set(quick: bool, seed: int = 0) -> list[dict[str, Any]]:
    """The problems: dicts with ``family``, ``source``, ``name``, ``size`` and ``problem``."""
    from icr_opt.datasets import load_surface
    from icr_opt.inclusion import build_coulomb_socp, build_inclusion_lp
    from icr_opt.objects import prototype_grasp
    from icr_opt.quality import (
        build_force_closure_lp,
        build_inscribed_ball_lp,
        build_ray_lp,
        random_directions,
    )
    from icr_opt.regions import build_prototype

    cases = [("pencil", 2.0)] if quick else [("pencil", 3.0), ("cup", 3.0)]
    n_pairs = 6 if quick else 60
    n_facets, n_vertices, n_rays = (4, 3, 3) if quick else (15, 10, 10)
    out: list[dict[str, Any]] = []

    def add(family: str, source: str, name: str, problem: Any) -> None:
        size = f"{problem.n} vars"
        out.append(dict(family=family, source=source, name=name, size=size, problem=problem))

    for obj, r in cases:
        surf = load_surface(f"builtin:{obj}")
        proto = build_prototype(surf, prototype_grasp(obj), mu=1.0, alpha=0.56, patch_radius=r)
        src = f"{obj} r={r:g}"
        for f, s, z in inclusion_pairs(proto, rings=3, limit=n_pairs, seed=seed):
            Az, rz = proto.zones.constraints(z)
            add("inclusion-lp", src, f"finger {f} point {s} zone {z}",
                build_inclusion_lp(proto.W[s], Az, rz))  # fmt: skip
            m = proto.model
            add("coulomb-socp", src, f"finger {f} point {s} zone {z}",
                build_coulomb_socp(surf.points[s], surf.normals[s], surf.lam, m.mu,
                                   m.center_wrench, Az, rz))  # fmt: skip
        for label, ws in (("GWS_I", proto.gws_I), ("GWS", proto.gws)):
            add("inscribed-ball", src, f"{label} epsilon ({ws.n_facets} facets)",
                build_inscribed_ball_lp(ws.A, ws.b, True))  # fmt: skip
            add("inscribed-ball", src, f"{label} Chebyshev ({ws.n_facets} facets)",
                build_inscribed_ball_lp(ws.A, ws.b, False))  # fmt: skip
            add(
                "force-closure",
                src,
                f"{label} ({len(ws.W)} wrenches)",
                build_force_closure_lp(ws.W),
            )
        two = np.isin(proto.gws.point_of, np.concatenate(proto.patches[:2]))
        add("force-closure", src, f"fingers 1-2 only ({int(two.sum())} wrenches)",
            build_force_closure_lp(proto.gws.W[two]))  # fmt: skip
        ws = proto.gws
        rng = np.random.default_rng(seed)
        for j in np.sort(rng.choice(ws.n_facets, min(n_facets, ws.n_facets), replace=False)):
            add("crosscheck", src, f"support facet {j}", support_lp(ws.W, ws.A[j]))
        for v in np.sort(rng.choice(ws.vertices, min(n_vertices, len(ws.vertices)), replace=False)):
            add("crosscheck", src, f"extreme vertex {v}", extreme_lp(ws.W, int(v)))
        for k, u in enumerate(random_directions(n_rays, seed)):
            add("crosscheck", src, f"ray {k}", build_ray_lp(ws.W, u))
    return out


def _dense(M: Any) -> np.ndarray:
    return M.toarray() if hasattr(M, "toarray") else np.asarray(M)


def violation(problem: Any, x: np.ndarray | None) -> float:
    """Largest constraint violation of ``x``, each row scaled by ``1 + |rhs|``; inf without x."""
    if x is None or not np.all(np.isfinite(x)) or len(x) != problem.n:
        return math.inf
    v = 0.0
    if problem.A_ub is not None:
        v = max(
            v, float(np.max((_dense(problem.A_ub) @ x - problem.b_ub) / (1 + np.abs(problem.b_ub))))
        )
    if problem.A_eq is not None:
        v = max(
            v,
            float(
                np.max(np.abs(_dense(problem.A_eq) @ x - problem.b_eq) / (1 + np.abs(problem.b_eq)))
            ),
        )
    v = max(v, float(np.max(problem.lower - x)), float(np.max(x - problem.upper)))
    for cone in getattr(problem, "cones", []) or []:
        lhs = np.linalg.norm(_dense(cone.F) @ x + cone.g)
        v = max(v, float(lhs - (cone.h @ x + cone.d)))
    return max(v, 0.0)


def run(
    quick: bool,
    backends: list[str] | None = None,
    *,
    time_limit: float = 2.0,
    budget: float = 15.0,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Solve every problem on every capable backend; one row per (problem, backend)."""
    from icr_opt.backends import available, problem_kind, try_solve

    problems = problem_set(quick, seed)
    lp = backends or available("lp")
    socp = [b for b in (backends or available("socp")) if b in available("socp")]
    rows = []
    for fam in FAMILIES:
        probs = [p for p in problems if p["family"] == fam]
        if not probs:
            continue
        kind = problem_kind(probs[0]["problem"])
        for b in socp if kind == "socp" else lp:
            spent = 0.0
            for i, p in enumerate(probs):
                row = dict(family=fam, source=p["source"], problem=i, name=p["name"],
                           size=p["size"], backend=b)  # fmt: skip
                if spent > budget:
                    rows.append({**row, "status": "skipped", "time_s": math.nan,
                                 "objective": math.nan, "violation": math.nan})  # fmt: skip
                    continue
                t = time.perf_counter()
                sol = try_solve(p["problem"], backend=b, time_limit=time_limit)
                dt = time.perf_counter() - t
                spent += dt
                rows.append({
                    **row, "status": str(sol.status.value), "raw_status": sol.raw_status,
                    "time_s": dt, "objective": float(sol.objective),
                    "violation": violation(p["problem"], sol.x) if sol.status == "optimal" else math.nan,
                })  # fmt: skip
            C.log(f"{fam:15} {b:20} {len(probs)} problems, {spent:.2f} s")
    judge(rows)
    return rows


def judge(rows: list[dict[str, Any]]) -> None:
    """Add ``majority``, ``reference``, ``obj_error`` and ``verdict`` to every row, in place.

    ``verdict``: ``agree`` (the majority's answer, and its objective within tolerance when
    optimal), ``wrong`` (another answer: a different certified status, an optimal objective off by
    more than ``OBJ_TOL``, or an "optimal" point that violates the constraints by more than
    ``FEAS_TOL``), ``failed`` (no answer: error, iteration or time limit, inaccurate) or
    ``skipped`` (over the time budget).
    """
    groups: dict[tuple[str, int], list[dict[str, Any]]] = collections.defaultdict(list)
    for r in rows:
        groups[r["family"], r["problem"]].append(r)
    answered = {"optimal", "infeasible", "unbounded"}
    for grp in groups.values():
        votes = collections.Counter(r["status"] for r in grp if r["status"] in answered)
        majority = votes.most_common(1)[0][0] if votes else "none"
        objs = [
            r["objective"] for r in grp if r["status"] == "optimal" and r["violation"] <= FEAS_TOL
        ]
        ref = float(np.median(objs)) if objs and majority == "optimal" else math.nan
        for r in grp:
            r["majority"], r["reference"] = majority, ref
            r["obj_error"] = (
                abs(r["objective"] - ref)
                if r["status"] == "optimal" and math.isfinite(ref)
                else math.nan
            )
            if r["status"] == "skipped":
                r["verdict"] = "skipped"
            elif r["status"] not in answered:
                r["verdict"] = "failed"
            elif r["status"] != majority:
                r["verdict"] = "wrong"
            elif r["status"] == "optimal" and (
                r["violation"] > FEAS_TOL or r["obj_error"] > OBJ_TOL * (1 + abs(ref))
            ):
                r["verdict"] = "wrong"
            else:
                r["verdict"] = "agree"


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (family, backend): median and IQR time, counts of each verdict."""
    out = []
    keys = sorted(
        {(r["family"], r["backend"]) for r in rows}, key=lambda k: (FAMILIES.index(k[0]), k[1])
    )
    for fam, b in keys:
        sel = [r for r in rows if r["family"] == fam and r["backend"] == b]
        times = [r["time_s"] for r in sel if r["verdict"] != "skipped"]
        q25, q75 = C.spread(times)
        cnt = collections.Counter(r["verdict"] for r in sel)
        errs = [
            r["obj_error"] for r in sel if r["verdict"] == "agree" and math.isfinite(r["obj_error"])
        ]
        out.append(dict(
            family=fam, backend=b, problems=len(sel), median_ms=1e3 * C.median(times),
            q25_ms=1e3 * q25, q75_ms=1e3 * q75, total_s=sum(times), agree=cnt["agree"],
            wrong=cnt["wrong"], failed=cnt["failed"], skipped=cnt["skipped"],
            max_obj_error=max(errs) if errs else math.nan,
        ))  # fmt: skip
    return out


def recommend(summary: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per family: the fastest backend (median) with every answer agreeing, and the runner-up."""
    out = []
    for fam in FAMILIES:
        sel = [s for s in summary if s["family"] == fam]
        if not sel:
            continue
        clean = sorted(
            (s for s in sel if s["agree"] == s["problems"]), key=lambda s: s["median_ms"]
        )
        worst = sorted(sel, key=lambda s: -(s["wrong"] + s["failed"] + s["skipped"]))
        out.append(dict(
            family=fam,
            backends=len(sel),
            all_agree=len(clean),
            recommended=clean[0]["backend"] if clean else "-",
            median_ms=clean[0]["median_ms"] if clean else math.nan,
            runner_up=clean[1]["backend"] if len(clean) > 1 else "-",
            runner_up_ms=clean[1]["median_ms"] if len(clean) > 1 else math.nan,
            most_trouble=(f"{worst[0]['backend']} ({worst[0]['wrong']} wrong, {worst[0]['failed']} "
                          f"failed, {worst[0]['skipped']} skipped)")
            if worst[0]["wrong"] + worst[0]["failed"] + worst[0]["skipped"] else "none",
        ))  # fmt: skip
    return out


SUMMARY_COLUMNS = [
    ("family", "family"), ("backend", "backend"), ("problems", "problems"),
    ("median_ms", "median ms", ".2f"), ("q25_ms", "q25 ms", ".2f"), ("q75_ms", "q75 ms", ".2f"),
    ("agree", "agree"), ("wrong", "wrong"), ("failed", "failed"), ("skipped", "skipped"),
    ("max_obj_error", "max obj. error", ".1e"),
]  # fmt: skip
RECOMMEND_COLUMNS = [
    ("family", "family"), ("backends", "backends"), ("all_agree", "all answers agree"),
    ("recommended", "recommended"), ("median_ms", "median ms", ".2f"),
    ("runner_up", "runner-up"), ("runner_up_ms", "median ms", ".2f"),
    ("most_trouble", "most trouble"),
]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = C.parser(NAME, __doc__)
    ap.add_argument("--backends", default=None, help="comma-separated backend names (default all)")
    ap.add_argument("--time-limit", type=float, default=2.0, help="seconds per problem")
    ap.add_argument("--budget", type=float, default=None, help="seconds per backend and family")
    a = ap.parse_args(argv)
    budget = a.budget if a.budget is not None else (5.0 if a.quick else 15.0)
    rows = run(a.quick, a.backends.split(",") if a.backends else None,
               time_limit=a.time_limit, budget=budget)  # fmt: skip
    out = Path(a.out)
    command = C.command_line(NAME, argv)
    C.write_rows(
        out,
        NAME,
        rows,
        {"command": command, "obj_tol": OBJ_TOL, "feas_tol": FEAS_TOL, **C.machine()},
    )
    summary = summarise(rows)
    rec = C.markdown_table(recommend(summary), RECOMMEND_COLUMNS)
    table = C.markdown_table(summary, SUMMARY_COLUMNS)
    n_prob = len({(r["family"], r["problem"]) for r in rows})
    note = (
        f"{n_prob} problems; time per problem is one solve through `icr_opt.backends.try_solve` "
        f"(problem translation included), time limit {a.time_limit:g} s, budget {budget:g} s per "
        f"backend and family. `wrong`: not the majority's certified status, an optimal objective "
        f"off by more than {OBJ_TOL:g} (1 + |ref|), or a point violating a constraint by more than "
        f"{FEAS_TOL:g}."
    )
    C.write_markdown(out, NAME, "LP/SOCP backends on the problems of a patch-ICR run", command,
                     ["## Recommendation", rec, "## Per backend", table, note])  # fmt: skip
    print(rec + "\n\n" + table + "\n\n" + note)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
