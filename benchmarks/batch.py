"""Benchmark: batch throughput against workers, local pool and Dask LocalCluster (issues 6, 25).

Twenty force-closure prototype grasps on the RedCup_5k reference model (icrcpp profile, mu 0.8,
L = 6, alpha 0.5): each is the reference 4-finger grasp with every centre moved by a short
random walk on the mesh, kept when its centre points are force closure. Every grasp is grown
with small patches (r = 5 mm, ``simple``; about 70k GWS facets each) by default.

Each repeat runs the same jobs

- in a plain serial loop: ``compute_regions`` on a surface loaded beforehand, no batch
  machinery (the baseline);
- on the local process pool with 1 and 2 workers, a fresh pool per run (so its time includes
  starting the workers from the warm forkserver, loading the mesh, sending jobs and results);
- on a ``distributed.LocalCluster`` of 1 and 2 worker processes, started once per worker count
  and warmed by one job a worker before the timed runs (a long-lived cluster, as a sweep uses
  one; its start-up is reported apart).

It reports jobs per second against workers, the speedup of 2 workers over 1 for each executor
(target >= 1.7 on 2 cores) and the per-job overhead of each 1-worker executor: its time less the
serial loop's, over the jobs (target <= 5 % of one job), beside the same overhead measured within
the run (wall time less the jobs' own time), which other load on the machine does not inflate,
and that less the pool's start-up (a fresh pool running point-contact jobs, timed apart): the
cost that stays per job in a long sweep. Regions are checked identical everywhere.

    python -m benchmarks.batch                       # 20 grasps, 3 repeats
    python -m benchmarks.batch --grasps 8 --repeats 1 --no-dask
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from ._common import machine

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("ICR_REFERENCE_DATA", HERE.parent / "tests" / "data" / "icrcpp"))
MODEL = "RedCup_5k"


def make_grasps(n: int, seed: int = 0, steps: int = 4) -> list[list[int]]:
    """``n`` distinct force-closure centre sets near the RedCup_5k reference grasp."""
    import numpy as np

    from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
    from icr_opt.hull import compute_wrench_space
    from icr_opt.surface import Surface

    vectors = json.loads((DATA / "vectors.json").read_text())["vectors"]
    base = next(v["centers"] for v in vectors if v["model"] == MODEL)
    surf = Surface.load(DATA / f"{MODEL}.obj", "icrcpp")
    W = primitive_wrenches(surf.points, surf.normals, surf.lam, ContactModel(0.8, 6, True))
    rng = np.random.default_rng(seed)
    out: list[list[int]] = []
    seen: set[tuple[int, ...]] = set()
    while len(out) < n:
        centres = []
        for c in base:
            z = int(c)
            for _ in range(int(rng.integers(0, steps + 1))):
                nb = surf.neighbors(z)
                z = int(nb[rng.integers(len(nb))])
            centres.append(z)
        key = tuple(centres)
        if key in seen or len(set(centres)) < len(centres) or not surf.valid[centres].all():
            continue
        if compute_wrench_space(*wrench_matrix(W, centres)).force_closure:
            seen.add(key)
            out.append(centres)
    return out


def _serial(grasps: list[list[int]], common: dict[str, Any]) -> tuple[float, list, list[float]]:
    from icr_opt.regions import compute_regions
    from icr_opt.surface import Surface

    surf = Surface.load(DATA / f"{MODEL}.obj", "icrcpp")
    regions, each = [], []
    t = time.perf_counter()
    for c in grasps:
        t1 = time.perf_counter()
        res = compute_regions(surf, c, parallel=False, **common)
        each.append(time.perf_counter() - t1)
        regions.append([r.tolist() for r in res.regions])
    return time.perf_counter() - t, regions, each


def _timed(jobs: list[Any], runner: Any) -> tuple[float, list, float]:
    """Run ``jobs`` on ``runner``: wall time, regions in input order, the jobs' own time."""
    t = time.perf_counter()
    res = sorted(runner.run(list(enumerate(jobs)), "raise"), key=lambda r: r.index)
    dt = time.perf_counter() - t
    return dt, [[r.tolist() for r in j.regions or []] for j in res], sum(j.seconds for j in res)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--grasps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--radius", type=float, default=0.005, help="patch radius r (metres)")
    ap.add_argument("--inclusion", default="simple")
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster runs")
    ap.add_argument("--out", default=str(HERE / "results"))
    a = ap.parse_args(argv)

    import icr_opt._batch_warmup  # noqa: F401 - the serial loop starts warm, as the workers do
    from icr_opt.batch import Job, run_job
    from icr_opt.executors import DaskRunner, PoolRunner, local_cluster

    grasps = make_grasps(a.grasps)
    path = str(DATA / f"{MODEL}.obj")
    common = dict(mu=0.8, cone_edges=6, alpha=0.5, patch_radius=a.radius, inclusion=a.inclusion)
    jobs = [
        Job.of({"surface": path, "centers": c, "conventions": "icrcpp"}, common) for c in grasps
    ]
    dask = not a.no_dask and importlib.util.find_spec("distributed") is not None
    runs: list[dict[str, Any]] = []
    regions: dict[str, list] = {}
    job_times: list[float] = []

    def note(executor: str, workers: int, rep: int, dt: float, jobs_s: float) -> None:
        runs.append(dict(executor=executor, workers=workers, repeat=rep, seconds=dt,
                         jobs_seconds=jobs_s, jobs_per_s=a.grasps / dt))  # fmt: skip
        print(f"repeat {rep + 1}: {executor} x{workers} {dt:.2f} s", file=sys.stderr)

    _timed(jobs[:1], PoolRunner(1))  # starts the forkserver, which warms up once
    tiny = [replace(j, params={**j.params, "patch_radius": 0.0}) for j in jobs[:2]]
    startup: dict[str, float] = {}
    pool_start: dict[int, list[float]] = {1: [], 2: []}
    clusters: dict[int, Any] = {}
    try:
        if dask:
            for w in (1, 2):
                t = time.perf_counter()
                cm = local_cluster(w)
                client = cm.__enter__()
                client.wait_for_workers(w)
                startup[f"dask_{w}"] = time.perf_counter() - t
                clusters[w] = (cm, client)
                client.run(run_job, 0, jobs[0])  # on every worker: loads the mesh, warms up
        for rep in range(a.repeats):
            dt, regions["serial"], each = _serial(grasps, common)
            job_times += each
            note("serial", 1, rep, dt, sum(each))
            for w in (1, 2):  # the default executor; a fresh pool each run, inside the time
                dt, _, js = _timed(tiny[:w], PoolRunner(w))  # point contacts: about start-up
                pool_start[w].append(dt - js / w)
                dt, regions[f"pool_{w}"], js = _timed(jobs, PoolRunner(w))
                note("pool", w, rep, dt, js)
            for w, (_, client) in clusters.items():
                dt, regions[f"dask_{w}"], js = _timed(jobs, DaskRunner(client))
                note("dask", w, rep, dt, js)
    finally:
        for cm, _ in clusters.values():
            cm.__exit__(None, None, None)

    same = all(r == regions["serial"] for r in regions.values())
    med = {
        (e, w): statistics.median(
            r["seconds"] for r in runs if (r["executor"], r["workers"]) == (e, w)
        )
        for e, w in {(r["executor"], r["workers"]) for r in runs}
    }
    inside = {
        (e, w): statistics.median(
            (r["seconds"] - r["jobs_seconds"]) / a.grasps
            for r in runs
            if (r["executor"], r["workers"]) == (e, w)
        )
        for e, w in med
    }
    start = {w: statistics.median(v) for w, v in pool_start.items() if v}
    steady = {("pool", w): inside[("pool", w)] - start[w] / a.grasps for w in start}
    steady.update({("dask", w): inside[("dask", w)] for w in clusters})
    job_s = statistics.median(job_times)
    serial = med[("serial", 1)]
    print(f"\n| executor | workers | median s ({a.repeats} repeats) | jobs/s | speedup 2 vs 1 |"
          " overhead ms/job vs serial | overhead ms/job in-run | same, start-up apart |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    summary: dict[str, Any] = {}
    for e in ("serial", "pool", "dask"):
        for w in (1, 2):
            if (e, w) not in med:
                continue
            t = med[(e, w)]
            sp = med[(e, 1)] / t if w == 2 else None
            over = (t - serial) / a.grasps * 1e3 if w == 1 and e != "serial" else None
            own = inside[(e, w)] * 1e3 if w == 1 and e != "serial" else None
            st = steady[(e, w)] * 1e3 if w == 1 and (e, w) in steady else None
            summary[f"{e}_{w}"] = dict(median_s=t, jobs_per_s=a.grasps / t, speedup=sp,
                                       overhead_ms=over, overhead_in_run_ms=own,
                                       overhead_steady_ms=st)  # fmt: skip
            cell = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
            print(f"| {e} | {w} | {t:.2f} | {a.grasps / t:.2f} | {cell(sp, '.2f')} | "
                  f"{cell(over, '.1f')} | {cell(own, '.1f')} | {cell(st, '.1f')} |")  # fmt: skip
    print(
        f"\n{a.grasps} grasps on {MODEL}, r = {a.radius:g}, {a.inclusion}; median job "
        f"{job_s * 1e3:.0f} ms in the serial loop (5 % = {job_s * 50:.1f} ms); regions identical: "
        f"{same}; pool start-up (fresh pool, warm forkserver) "
        + ", ".join(f"{w} worker(s) {v:.2f} s" for w, v in start.items())
        + "; LocalCluster start-up "
        + ", ".join(f"{k[5:]} worker(s) {v:.1f} s" for k, v in startup.items())
    )
    doc = {
        "benchmark": "batch",
        "model": MODEL,
        "grasps": a.grasps,
        "parameters": common,
        "repeats": a.repeats,
        "runs": runs,
        "summary": summary,
        "median_job_s": job_s,
        "dask_startup_s": startup,
        "pool_startup_s": start,
        "targets": {"speedup_2_workers": 1.7, "overhead_fraction_of_job": 0.05},
        "regions_identical": same,
        "machine": machine(),
    }
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "batch.json").write_text(json.dumps(doc, indent=2) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
