"""Benchmark: region growth on the icrcpp reference cases, per inclusion test and LP backend.

Problem sets x settings, written as tidy CSV rows (one row per run) plus a median summary, in the
qpbenchmark style. Ratios are against ``highs`` on the same machine in the same run. Every
backend row sends each LP to its backend (``certify=False``); the row ``certified`` is the
default, where the compiled certificates settle the LPs they can prove and only the close calls
reach the default backend.

    python benchmarks/bench_regions.py                 # point-contact cases, all exact LP backends
    python benchmarks/bench_regions.py --patches       # add the r > 0 simple cases
    python benchmarks/bench_regions.py --repeats 5 --out benchmarks/results
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("ICR_REFERENCE_DATA", HERE.parent / "tests" / "data" / "icrcpp"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--patches", action="store_true", help="include the r > 0 cases (slow)")
    ap.add_argument("--backends", default=None, help="comma-separated LP backends for exact")
    ap.add_argument("--out", default=str(HERE / "results"))
    a = ap.parse_args(argv)

    from icr_opt.backends import available
    from icr_opt.regions import compute_regions
    from icr_opt.surface import Surface

    vectors = json.loads((DATA / "vectors.json").read_text())["vectors"]
    backends = a.backends.split(",") if a.backends else [
        b for b in available("lp") if not b.startswith("qpsolvers:") and "SCS" not in b and "osqp" not in b.lower()
    ]  # fmt: skip
    surfaces: dict[str, Surface] = {}
    rows = []
    for v in vectors:
        if v["patch_radius"] > 0 and not a.patches:
            continue
        if v["model"] not in surfaces:
            surfaces[v["model"]] = Surface.load(DATA / f"{v['model']}.obj", "icrcpp")
        settings = (
            [("simple", None)]
            if v["inclusion"] == "simple"
            else [("exact", b) for b in backends] + [("exact", "certified")]
        )
        for inclusion, backend in settings:
            certify = backend == "certified"
            for rep in range(a.repeats):
                t = time.perf_counter()
                res = compute_regions(
                    surfaces[v["model"]], v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
                    patch_radius=v["patch_radius"], tws_radius=v["tws_radius"],
                    inclusion=inclusion, solver=None if certify else backend,
                    certify=certify,
                )  # fmt: skip
                wall = time.perf_counter() - t
                correct = [r.tolist() for r in res.regions] == v["regions"]
                rows.append({
                    "model": v["model"], "patch_radius": v["patch_radius"], "inclusion": inclusion,
                    "backend": backend or "-", "repeat": rep, "wall_s": round(wall, 4),
                    "hull_s": round(res.timings["hull_s"], 4),
                    "regions_s": round(res.timings["regions_s"], 4),
                    "lps": sum(s.solved for s in res.stats), "correct": correct,
                })  # fmt: skip
                print(f"{v['model']:<10} r={v['patch_radius']:<6g} {inclusion:<6} {backend or '-':<16} "
                      f"{wall:7.3f} s  lps={rows[-1]['lps']:<5} correct={correct}", file=sys.stderr)  # fmt: skip
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "regions_runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    # summary: median wall time per (case, setting), ratio to highs for exact
    groups: dict[tuple, list[float]] = {}
    for r in rows:
        groups.setdefault((r["model"], r["patch_radius"], r["inclusion"], r["backend"]), []).append(
            r["wall_s"]
        )
    med = {k: statistics.median(v) for k, v in groups.items()}
    summary = []
    for (model, radius, inclusion, backend), m in sorted(med.items()):
        ref = med.get((model, radius, inclusion, "highs"))
        summary.append({"model": model, "patch_radius": radius, "inclusion": inclusion,
                        "backend": backend, "median_s": round(m, 4),
                        "ratio_to_highs": round(m / ref, 2) if ref else ""})  # fmt: skip
    with open(out / "regions_summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(summary[0]))
        w.writeheader()
        w.writerows(summary)
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"median of {a.repeats}")  # fmt: skip
    print(f"{'model':<10} {'r':>6} {'test':<6} {'backend':<16} {'median s':>9} {'/highs':>7}")
    for s in summary:
        print(f"{s['model']:<10} {s['patch_radius']:>6g} {s['inclusion']:<6} {s['backend']:<16} "
              f"{s['median_s']:>9.3f} {s['ratio_to_highs']!s:>7}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
