"""Grasp quality three ways: epsilon by hull, by LP over the H-representation, by ray shooting.

For a contact set on the built-in cup (the prototype's four centres, then more points of the four
fingers' 10 mm patches, taken round-robin) and a number of cone edges L:

- ``hull``: qhull's H-representation (``compute_wrench_space``), epsilon = min_j b_j;
- ``lp``: the inscribed-ball LP over that H-representation (``inscribed_ball``; time excludes the
  hull it needs);
- ``ray``: the hull-free upper bound ``ray_epsilon_bound`` from K ray-shooting LPs on the wrenches
  themselves, for K in 50 and 200 directions.

Accuracy is against the hull's value: ``|eps_lp - eps_hull|`` and the ray bound's relative gap
``(bound - eps_hull) / eps_hull`` (never negative for a valid bound).

    python -m benchmarks.quality            # contacts 4..32 x L 4..16
    python -m benchmarks.quality --quick
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import _common as C

NAME = "quality"


def contact_set(n: int, seed: int = 0) -> tuple[Any, np.ndarray]:
    """The cup surface and ``n`` contacts: the 4 centres, then patch points round-robin."""
    from icr_opt.contact import compute_patches
    from icr_opt.datasets import load_surface
    from icr_opt.objects import prototype_grasp

    surf = load_surface("builtin:cup")
    I = prototype_grasp("cup")
    pt = compute_patches(
        surf.graph, surf.vertices, I, 10.0, surf.conventions.patch_metric, surf.valid
    )
    rng = np.random.default_rng(seed)
    pools = [rng.permutation(np.setdiff1d(pt[f], I)) for f in range(len(I))]
    chosen = list(I)
    k = 0
    while len(chosen) < n:
        f = k % len(I)
        pos = k // len(I)
        if pos < len(pools[f]):
            chosen.append(int(pools[f][pos]))
        k += 1
        if k > 4 * n + 100:
            break
    return surf, np.array(chosen[:n], dtype=np.int64)


def run(
    contacts: list[int], edges: list[int], directions: list[int], repeats: int
) -> list[dict[str, Any]]:
    from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
    from icr_opt.hull import compute_wrench_space
    from icr_opt.quality import inscribed_ball, ray_epsilon_bound

    rows = []
    for n in contacts:
        surf, idx = contact_set(n)
        for L in edges:
            W = primitive_wrenches(surf.points, surf.normals, surf.lam, ContactModel(1.0, L))
            Wg = wrench_matrix(W, idx)
            ws, t_hull = C.best_of(repeats, compute_wrench_space, *Wg)
            ball, t_lp = C.best_of(repeats, inscribed_ball, ws)
            e_hull, e_lp = ws.inscribed_radius, ball.epsilon
            base = dict(contacts=n, cone_edges=L, wrenches=len(Wg[0]), facets=ws.n_facets,
                        force_closure=ws.force_closure, eps_hull=e_hull)  # fmt: skip
            rows.append({**base, "method": "hull", "directions": None, "epsilon": e_hull,
                         "time_s": t_hull, "abs_error": 0.0, "rel_gap": 0.0})  # fmt: skip
            rows.append({**base, "method": "lp", "directions": None, "epsilon": e_lp,
                         "time_s": t_lp, "abs_error": abs(e_lp - e_hull),
                         "rel_gap": (e_lp - e_hull) / e_hull if e_hull > 0 else math.nan})  # fmt: skip
            for K in directions:
                bound, t_ray = C.best_of(1, ray_epsilon_bound, Wg[0], K, 0)
                rows.append({**base, "method": "ray", "directions": K, "epsilon": bound,
                             "time_s": t_ray, "abs_error": abs(bound - e_hull),
                             "rel_gap": (bound - e_hull) / e_hull if e_hull > 0 else math.nan})  # fmt: skip
            C.log(f"contacts {n:3} L {L:2}: {len(Wg[0])} wrenches, {ws.n_facets} facets, "
                  f"hull {t_hull:.3f} s, LP {t_lp:.3f} s, eps {e_hull:.5f}")  # fmt: skip
    return rows


def table(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One line per (contacts, L): the three methods side by side."""
    out = []
    keys = sorted({(r["contacts"], r["cone_edges"]) for r in rows})
    for n, L in keys:
        sel = [r for r in rows if (r["contacts"], r["cone_edges"]) == (n, L)]
        h = next(r for r in sel if r["method"] == "hull")
        lp = next(r for r in sel if r["method"] == "lp")
        line = dict(contacts=n, cone_edges=L, wrenches=h["wrenches"], facets=h["facets"],
                    eps_hull=h["eps_hull"], hull_ms=1e3 * h["time_s"], lp_ms=1e3 * lp["time_s"],
                    lp_error=lp["abs_error"])  # fmt: skip
        for r in sel:
            if r["method"] == "ray":
                K = r["directions"]
                line[f"ray{K}_ms"] = 1e3 * r["time_s"]
                line[f"ray{K}_gap"] = r["rel_gap"]
                line[f"ray{K}_valid"] = r["epsilon"] >= h["eps_hull"] - 1e-9
        out.append(line)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = C.parser(NAME, __doc__)
    ap.add_argument("--contacts", default=None, help="comma-separated contact counts")
    ap.add_argument("--edges", default=None, help="comma-separated cone edge counts L")
    ap.add_argument("--directions", default=None, help="comma-separated ray counts K")
    ap.add_argument("--repeats", type=int, default=None, help="best of this many (hull, LP)")
    a = ap.parse_args(argv)

    def ints(s: str | None, quick: list[int], full: list[int]) -> list[int]:
        return [int(x) for x in s.split(",")] if s else (quick if a.quick else full)

    contacts = ints(a.contacts, [4, 8], [4, 8, 16, 32])
    edges = ints(a.edges, [4, 8], [4, 6, 8, 12, 16])
    directions = ints(a.directions, [50], [50, 200])
    repeats = a.repeats or (1 if a.quick else 3)
    rows = run(contacts, edges, directions, repeats)
    out = Path(a.out)
    command = C.command_line(NAME, argv)
    C.write_rows(out, NAME, rows, {"command": command, **C.machine()})
    lines = table(rows)
    cols: list[Any] = [
        ("contacts", "contacts"), ("cone_edges", "L"), ("wrenches", "wrenches"),
        ("facets", "facets"), ("eps_hull", "eps (hull)", ".5f"), ("hull_ms", "hull ms", ".1f"),
        ("lp_ms", "LP ms", ".1f"), ("lp_error", "\\|LP - hull\\|", ".1e"),
    ]  # fmt: skip
    for K in directions:
        cols += [(f"ray{K}_ms", f"ray K={K} ms", ".0f"), (f"ray{K}_gap", f"ray K={K} gap", ".1%")]
    md = C.markdown_table(lines, cols)
    gaps = {
        K: [ln[f"ray{K}_gap"] for ln in lines if math.isfinite(ln[f"ray{K}_gap"])]
        for K in directions
    }
    valid = all(ln[f"ray{K}_valid"] for ln in lines for K in directions)
    note = (
        f"Best of {repeats} for hull and LP, one run for the ray bounds (K LPs each, highs). "
        f"Largest \\|LP - hull\\|: {max(ln['lp_error'] for ln in lines):.1e}. The ray bound is "
        f"{'never below' if valid else 'SOMETIMES BELOW'} the hull's epsilon; its median relative "
        f"gap: " + ", ".join(f"{C.median(g):.1%} at K = {K}" for K, g in gaps.items()) + "."
    )
    C.write_markdown(out, NAME, "Epsilon by hull, LP and ray-shooting bound", command, [md, note])
    print(md + "\n\n" + note)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
