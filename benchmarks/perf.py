"""Performance against the hull floor (issue 6): every icrcpp reference case, in-process and warm.

For each case of ``vectors.json`` with the ``simple`` test (the icrcpp profile), it times

- the **floor**: scipy's qhull alone on the very wrench set the pipeline hulls, with the options
  the pipeline uses (the ``icrcpp`` profile's ``Q0 Qt``, the options issue 6 names for icrcpp;
  scipy's default ``Qt Qx`` beside it for reference, reported as ``floor_qx_s``);
- the **total** of ``compute_regions`` (patches, hull, zones, Algorithm 1), ``simple``;
- the same with ``exact`` on the fastest correct LP backend (``daqp``, else ``highs``);

and reports medians, ``total / floor``, ``exact / simple`` and whether the regions equal the
reference vector. A repeat runs the floor, ``simple``, the ``Qt Qx`` hull and ``exact``, so each
pipeline run follows one hull run: when ``exact`` followed both hulls and ``simple`` the
previous ``exact``, the finger threads' wake-up favoured ``simple`` (on the sphere's point
contacts ``exact / simple`` read 1.31 that way against 1.28 alike, 600 alternating runs). Peak memory is measured in fresh subprocesses (Linux ``VmHWM``, reset after
the set-up through ``/proc/self/clear_refs``): qhull alone
versus the whole pipeline (fingers in threads, the default), each as the rise above the same baseline (imports, surface, compiled
kernels and the wrench set, set up identically in both).

    python -m benchmarks.perf                 # every case, 5 repeats, memory (a few minutes)
    python -m benchmarks.perf --quick         # point contacts and r = 5, 1 repeat, no memory
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from typing import Any

from ._common import (
    command_line,
    log,
    machine,
    markdown_table,
    median,
    parser,
    reference_data,
    warm_up,
    write_markdown,
    write_rows,
)

NAME = "perf"

#: icrcpp's single-threaded end-to-end time on a 2-core machine, as quoted in issue 6 (not
#: measured here: icrcpp is not built in this project).
ICRCPP_S = {
    ("RedCup_5k", 0.005): 0.42,
    ("RedCup_5k", 0.01): 2.6,
    ("beer_can", 5.0): 0.25,
    ("beer_can", 10.0): 2.6,
    ("sphere", 5.0): 0.87,
    ("sphere", 10.0): 14.4,
    ("sphere", 0.0): 0.002,
}

#: Cases faster than this (point contacts, about 2 ms) are repeated for about
#: :data:`SHORT_BUDGET_S` of ``simple`` runs instead of ``--repeats`` times: their medians
#: of 5 moved by 20-40 % from run to run.
SHORT_S = 0.05
SHORT_BUDGET_S = 0.5

_MEMORY_SCRIPT = """
import json, sys
import numpy as np
from scipy.spatial import ConvexHull
from icr_opt.regions import build_prototype, compute_regions
from icr_opt.surface import Surface
v = json.loads(sys.argv[2])
s = Surface.load(sys.argv[1], "icrcpp")
kw = dict(mu=v["mu"], cone_edges=v["cone_edges"], tws_radius=v["tws_radius"])
# the same set-up in every mode: imports, the surface, compiled kernels, the wrench set
import icr_opt.regions as R
fused, R.FUSED_FACETS = R.FUSED_FACETS, 0  # the growth of patch hulls (not one compiled call)
compute_regions(s, v["centers"], patch_radius=0.0, parallel=False, **kw)
R.FUSED_FACETS = fused  # and that of small hulls
compute_regions(s, v["centers"], patch_radius=0.0, parallel=False, **kw)
W = build_prototype(s, v["centers"], patch_radius=0.0, **kw).W
from icr_opt.contact import compute_patches, wrench_matrix
pt = compute_patches(s.graph, s.vertices, v["centers"], v["patch_radius"],
                     s.conventions.patch_metric, s.valid)
Wg = wrench_matrix(W, np.unique(pt.matrix.indices))[0]
def status(key):  # kB, from /proc (Linux)
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1])
with open("/proc/self/clear_refs", "w") as fh:  # reset the high-water mark VmHWM to VmRSS
    fh.write("5")
base = status("VmRSS")
if sys.argv[3] == "hull":
    ConvexHull(Wg, qhull_options="Q0 Qt")
elif sys.argv[3] == "pipeline":
    compute_regions(s, v["centers"], patch_radius=v["patch_radius"], **kw)  # default threads
peak = status("VmHWM")
print(json.dumps({"base_mb": base / 1024, "above_base_mb": (peak - base) / 1024}))
"""


def _peak(model_path: str, vector: dict, what: str) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", _MEMORY_SCRIPT, model_path, json.dumps(vector), what],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = parser(NAME, __doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-memory", action="store_true", help="skip the subprocess memory runs")
    a = ap.parse_args(argv)
    repeats = 1 if a.quick else a.repeats
    memory = not (a.quick or a.no_memory)

    from scipy.spatial import ConvexHull

    from icr_opt.backends import available
    from icr_opt.regions import build_prototype, compute_regions
    from icr_opt.surface import Surface

    data = reference_data()
    vectors = json.loads((data / "vectors.json").read_text())["vectors"]
    cases = [v for v in vectors if v["inclusion"] == "simple"]
    if a.quick:
        cases = [v for v in cases if v["patch_radius"] in (0.0, 5.0, 0.005)][:3]
    lp = "daqp" if "daqp" in available("lp") else "highs"
    log(f"warm-up (kernels and imports) {warm_up():.1f} s")
    surfaces: dict[str, Surface] = {}
    rows: list[dict[str, Any]] = []
    for v in cases:
        model = v["model"]
        if model not in surfaces:
            surfaces[model] = Surface.load(data / f"{model}.obj", "icrcpp")
        surf = surfaces[model]
        kw = dict(
            mu=v["mu"], cone_edges=v["cone_edges"], patch_radius=v["patch_radius"],
            tws_radius=v["tws_radius"],
        )  # fmt: skip
        t_simple, t_exact, t_floor, t_qx = [], [], [], []
        phases: dict[str, list[float]] = {}
        res = None
        n_runs, i = repeats, 0
        # the GWS's wrenches for the floor runs (untimed); then each pipeline run follows
        # one hull run, so that `simple` and `exact` find the pool's thread equally idle
        Wg = build_prototype(surf, v["centers"], **kw).gws.W
        while i < n_runs:
            i += 1
            t = time.perf_counter()
            ConvexHull(Wg, qhull_options="Q0 Qt")
            t_floor.append(time.perf_counter() - t)
            t = time.perf_counter()
            res = compute_regions(surf, v["centers"], inclusion="simple", **kw)
            t_simple.append(time.perf_counter() - t)
            if i == 1 and t_simple[0] < SHORT_S:  # milliseconds: a median of 5 is noise
                n_runs = max(repeats, int(SHORT_BUDGET_S / t_simple[0]))
            for k, x in res.timings.items():
                phases.setdefault(k, []).append(x)
            t = time.perf_counter()
            ConvexHull(Wg, qhull_options="Qt Qx")
            t_qx.append(time.perf_counter() - t)
            t = time.perf_counter()
            ex = compute_regions(surf, v["centers"], inclusion="exact", solver=lp, **kw)
            t_exact.append(time.perf_counter() - t)
        assert res is not None
        row: dict[str, Any] = {
            "model": model,
            "r": v["patch_radius"],
            "wrenches": len(res.prototype.gws.W),
            "facets": res.prototype.gws.n_simplices,
            "floor_s": median(t_floor),
            "floor_qx_s": median(t_qx),
            "total_s": median(t_simple),
            "ratio": median(t_simple) / median(t_floor),
            **{f"{k}": median(x) for k, x in phases.items() if k != "total_s"},
            "exact_s": median(t_exact),
            "exact_solver": lp,
            "exact_over_simple": median(t_exact) / median(t_simple),
            "lps": sum(s.solved for s in ex.stats),
            "regions_match": [list(map(int, r)) for r in res.regions] == v["regions"],
            "icrcpp_s": ICRCPP_S.get((model, v["patch_radius"])),
            "repeats": n_runs,
        }
        if row["icrcpp_s"]:
            row["vs_icrcpp"] = row["total_s"] / row["icrcpp_s"]
        if memory:
            path = str(data / f"{model}.obj")
            row["qhull_peak_mb"] = _peak(path, v, "hull")["above_base_mb"]
            row["pipeline_peak_mb"] = _peak(path, v, "pipeline")["above_base_mb"]
            q = row["qhull_peak_mb"]  # below 1 MiB (point contacts) a ratio means nothing
            row["memory_ratio"] = row["pipeline_peak_mb"] / q if q >= 1 else None
        log(
            f"{model} r={v['patch_radius']}: total {row['total_s']:.3f} s, floor "
            f"{row['floor_s']:.3f} s, ratio {row['ratio']:.2f}, exact/simple "
            f"{row['exact_over_simple']:.2f}, match {row['regions_match']}"
        )
        rows.append(row)

    cmd = command_line(NAME, argv)
    write_rows(a.out, NAME, rows, {"machine": machine(), "command": cmd})
    cols: list[Any] = [
        ("model", "case"), ("r", "r"), ("facets", "GWS facets"), ("total_s", "total s", ".3g"),
        ("floor_s", "qhull floor s", ".3g"), ("ratio", "total / floor", ".2f"),
        ("hull_s", "hull s", ".3g"), ("regions_s", "Alg. 1 s", ".3g"),
        ("exact_s", "exact s", ".3g"), ("exact_over_simple", "exact / simple", ".2f"),
        ("icrcpp_s", "icrcpp s (issue 6)"), ("regions_match", "regions = reference"),
    ]  # fmt: skip
    if memory:
        cols += [
            ("qhull_peak_mb", "qhull peak MiB", ".0f"),
            ("pipeline_peak_mb", "pipeline peak MiB", ".0f"),
            ("memory_ratio", "memory ratio", ".2f"),
        ]
    table = markdown_table(rows, cols)
    path = write_markdown(
        a.out, NAME, "Patch-ICR pipeline against the qhull floor", cmd,
        [
            f"Medians of {repeats} in-process warm runs (of about {SHORT_BUDGET_S:g} s of "
            f"`simple` runs for cases under {SHORT_S * 1e3:g} ms: column `repeats` of "
            f"`{NAME}.json`); `exact` on `{lp}`.",
            table,
        ],
    )  # fmt: skip
    print(path.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
