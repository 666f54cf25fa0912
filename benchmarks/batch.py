"""Benchmark: batch throughput against workers, local pool and Dask LocalCluster (issues 6, 25).

Twenty force-closure prototype grasps on the RedCup_5k reference model (icrcpp profile, mu 0.8,
L = 6, alpha 0.5): each is the reference 4-finger grasp with every centre moved by a short
random walk on the mesh, kept when its centre points are force closure. Every grasp is grown
with small patches (r = 5 mm, ``simple``; about 70k GWS facets each) by default.

The baseline, the *plain serial loop*, is what a user writes without the batch machinery: load
the mesh once (``load_surface``), then ``compute_regions(surf, c, parallel=False, ...)`` for each
grasp in this process (``parallel=False`` as in the workers, so it is one core against one
worker). Its time includes that one mesh load, and each executor's time includes each worker's
one load of the mesh (the Dask workers' surface caches are emptied before every run), so the
load is in both.

The machine's speed drifts: on the 2-core VM the same 20 jobs took 5.3 s at one moment and 8.7 s
twenty minutes later, whatever ran them. So an executor is compared with the serial loop run
back to back with it, in a *block* (its runs in a random order, seeded by ``--seed``), and each
executor has its own phase, so that one's processes starting and stopping (and the memory they
free, slow for the next fresh process to touch on this VM: ``benchmarks.fresh_memory``) do not
fall inside another's runs:

- **the pool's phase**: every repeat is a block of the serial loop, a fresh pool of 1 and one of
  2 workers. The pool is what ``compute_many`` starts on every call, so its start-up (a fresh
  pool from the warm forkserver running no-op jobs on a tiny mesh, timed apart) is a cost of
  every batch: it is reported as the *cold start* and taken off the pool's times.
- **the cluster's phases**: a ``distributed.LocalCluster`` of 1 worker process, then one of 2
  (one alive at a time: an idle cluster's processes would share the cores), each started and
  warmed once, as a cluster a user has running; every repeat is a block of the serial loop and
  the cluster. Its start-up is reported apart.

From the blocks:

- the **per-job overhead** of the 1-worker executor: its time less the serial loop's, over the
  jobs (target <= 5 % of the median job);
- the **speedup** of 2 workers over 1: of each executor's time over its own block's serial loop,
  the 1-worker one over the 2-worker one (target >= 1.7 on 2 cores).

The machine's speed also swings within seconds: blocks of even 5 jobs, run back to back, differ
by 10-20 % either way, so the blocks' overhead interval stays wider than its target. The last
phase, **the paired phase**, pairs at the scale of one job instead: a warm 1-worker executor
(the pool and the LocalCluster, one alive at a time, in a random order) and this process run
the same job one right after the other (in a random order), ``--pairs`` rounds of the 20 jobs.
Each pair's **overhead** is the executor's wall time for that job alone (sent, run in the
worker, its result back here) less this process's time for it. A job sent alone pays the whole
round trip, which a batch overlaps with the next job (the pool keeps one job queued ahead, Dask
sends the next task before it fetches a result): this is an upper bound of a long batch's
steady per-job overhead. It leaves out what a call pays once, which the blocks include: the
pool's cold start, and the first touch of the memory a fresh worker grows into
(``benchmarks.fresh_memory``). Beside it, its two parts: the job's own time in the worker less
this process's, and the round trip (wall time less the job's own time).

The workers keep freed memory for their next job (:mod:`icr_opt._malloc`), which saves them
page faults. The blocks' serial loop runs with glibc's default malloc, as a user's own loop
does (``--keep-freed-memory`` gives it the workers' setting). The paired phase gives this
process the workers' setting before it starts, so that it compares the executors alone: with
glibc's default the same jobs ran here a median 6 % slower than in the workers, which would
flatter the executors.

Each figure is the median over the repeats (or pairs), with its range and a distribution-free
95 % confidence interval of the median (from order statistics: :func:`median_ci`). A target is
*met* when the whole interval meets it, *missed* when none of it does, and *undecided* (run
more repeats) otherwise: single blocks swing by 20-40 % on this VM, so a median of a few blocks
decides nothing near a 5 % target. Beside them: the overhead measured within each run (wall
time less the jobs' own times, the machinery's own cost, which drift moves least), and each
executor's median times. Regions are checked identical everywhere.

    python -m benchmarks.batch --repeats 21 --pairs 10       # 20 grasps, about 25 minutes
    python -m benchmarks.batch --repeats 21 --phases dask_1  # one phase: overhead on Dask
    python -m benchmarks.batch --phases paired --pairs 10    # overhead paired job by job
    python -m benchmarks.batch --pooled run1/batch.json run2/batch.json  # several runs' blocks
    python -m benchmarks.batch --grasps 8 --repeats 1 --no-dask
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import os
import random
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from ._common import machine

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("ICR_REFERENCE_DATA", HERE.parent / "tests" / "data" / "icrcpp"))
MODEL = "RedCup_5k"
#: The benchmark's phases, in the order they run (see the module).
PHASES = ("pool", "dask_1", "dask_2", "paired")
#: Issue 25's targets on 2 cores: 2 workers against 1, and the 1-worker executor's per-job
#: overhead against the serial loop, as a fraction of the median job.
SPEEDUP_TARGET = 1.7
OVERHEAD_TARGET = 0.05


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


def median_ci(values: list[float], level: float = 0.95) -> tuple[float, float]:
    """A distribution-free confidence interval of the median of ``values``: the order
    statistics ``x[k-1]`` and ``x[n-k]`` (sorted, 0-based) for the largest ``k`` with
    ``P(Binomial(n, 1/2) < k) <= (1 - level) / 2``. Under 6 values no ``k`` reaches 95 %:
    the interval is then the whole range, and says so by its width."""
    from scipy.stats import binom

    x = sorted(values)
    n = len(x)
    k = 1
    while k < n // 2 and binom.cdf(k, n, 0.5) <= (1 - level) / 2:  # P(B <= k) = P(B < k + 1)
        k += 1
    return x[k - 1], x[n - k]


def verdict(ci: tuple[float, float], target: float, at_most: bool, n: int = 6) -> str:
    """``met`` when the whole interval meets the target, ``missed`` when none of it does,
    ``undecided`` otherwise (more repeats narrow the interval) and under 6 repeats ``n``,
    whose interval falls short of 95 %."""
    lo, hi = ci
    if n < 6:
        return "undecided"
    good, bad = (hi <= target, lo > target) if at_most else (lo >= target, hi < target)
    return "met" if good else "missed" if bad else "undecided"


def _serial(
    grasps: list[list[int]], common: dict[str, Any]
) -> tuple[float, list, list[float], float]:
    """The plain serial loop: wall time (mesh load included), regions, each grasp's time, and
    the mesh load's time."""
    from icr_opt.datasets import load_surface
    from icr_opt.regions import compute_regions

    regions, each = [], []
    t = time.perf_counter()
    surf = load_surface(str(DATA / f"{MODEL}.obj"), "icrcpp")
    load = time.perf_counter() - t
    for c in grasps:
        t1 = time.perf_counter()
        res = compute_regions(surf, c, parallel=False, **common)
        each.append(time.perf_counter() - t1)
        regions.append([r.tolist() for r in res.regions])
    return time.perf_counter() - t, regions, each, load


def _timed(jobs: list[Any], runner: Any) -> tuple[float, list, float]:
    """Run ``jobs`` on ``runner``: wall time, regions in input order, the jobs' own time."""
    t = time.perf_counter()
    res = sorted(runner.run(list(enumerate(jobs)), "raise"), key=lambda r: r.index)
    dt = time.perf_counter() - t
    return dt, [[r.tolist() for r in j.regions or []] for j in res], sum(j.seconds for j in res)


def _noop(index: int, job: Any, errors: str) -> Any:
    """A job function that does nothing (times a pool's start-up and round trip)."""
    from icr_opt.batch import JobResult

    return JobResult(index, job, [], None, None, 0.0)


def _paired_phase(
    jobs: list[Any], grasps: list[list[int]], common: dict[str, Any], rounds: int,
    rng: random.Random, executors: list[str],
) -> tuple[list[dict[str, Any]], bool]:  # fmt: skip
    """The paired phase (see the module): for each executor in ``executors`` (``pool``,
    ``dask``), warm with one worker, ``rounds`` rounds of every job run once by it and once
    here (with the workers' malloc setting), in a random order. Each pair's times, and whether
    every region matched."""
    from icr_opt._malloc import keep_freed_memory
    from icr_opt.batch import run_job
    from icr_opt.datasets import load_surface
    from icr_opt.executors import DaskRunner, PoolRunner, local_cluster
    from icr_opt.regions import compute_regions

    keep_freed_memory()  # the workers' malloc setting here too: the executors alone compared
    surf = load_surface(str(DATA / f"{MODEL}.obj"), "icrcpp")
    pin = hasattr(os, "sched_setaffinity")
    cpus = sorted(os.sched_getaffinity(0)) if pin else [None]
    pairs: list[dict[str, Any]] = []
    same = True

    def here(k: int, cpu: int | None) -> tuple[float, list]:
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
        t = time.perf_counter()
        res = compute_regions(surf, grasps[k], parallel=False, **common)
        return time.perf_counter() - t, [r.tolist() for r in res.regions]

    def run(name: str, send: Any) -> None:
        nonlocal same
        for rnd in range(rounds):
            for k in range(len(jobs)):
                first, cpu = rng.choice(("here", name)), rng.choice(cpus)
                for side in (first, name if first == "here" else "here"):
                    if side == "here":
                        main_s, mine = here(k, cpu)
                    else:
                        wall, res = send(k, cpu)
                same = same and mine == [r.tolist() for r in res.regions or []]
                pairs.append(dict(executor=name, round=rnd, job=k, first=first, cpu=cpu,
                                  main_s=main_s, wall_s=wall, worker_job_s=res.seconds))  # fmt: skip
            print(f"paired phase, {name}: round {rnd + 1} of {rounds}", file=sys.stderr)

    def on_pool(k: int, cpu: int | None) -> tuple[float, Any]:
        t = time.perf_counter()
        res = pool.submit(_pinned_job, cpu, k, jobs[k], "raise").result()
        return time.perf_counter() - t, res

    def on_dask(k: int, cpu: int | None) -> tuple[float, Any]:
        one.fn = functools.partial(_pinned_job, cpu)
        t = time.perf_counter()
        res = next(iter(one.run([(k, jobs[k])], "raise")))
        return time.perf_counter() - t, res

    try:
        for name in executors:
            if name == "pool":
                pool = PoolRunner(1)._new_pool([jobs[0]])  # compute_many's pool, kept warm here
                try:
                    pool.submit(run_job, 0, jobs[0], "raise").result()
                    run("pool", on_pool)
                finally:
                    pool.shutdown()
            else:
                with local_cluster(1) as client:
                    client.wait_for_workers(1)
                    client.run(run_job, 0, jobs[0])
                    one = DaskRunner(client)  # each job sent alone, by the batch's own path
                    run("dask", on_dask)
    finally:
        if pin:
            os.sched_setaffinity(0, set(cpus))
    return pairs, same


def _pinned_job(cpu: int | None, index: int, job: Any, errors: str) -> Any:
    """``run_job`` with the calling thread bound to ``cpu`` (None: where it is): the paired
    phase runs both jobs of a pair on one CPU, as this VM's two CPUs differ in speed."""
    from icr_opt.batch import run_job

    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    return run_job(index, job, errors)


def _forget_surfaces() -> None:
    """Empty this worker's surface cache, so that the next run loads the mesh again."""
    from icr_opt import batch

    batch._SURFACES.clear()


def _pool_startup(workers: int, folder: Path) -> float:
    """Wall time of a fresh pool of ``workers`` running one no-op job each on a tiny mesh."""
    import trimesh

    from icr_opt.batch import Job
    from icr_opt.executors import PoolRunner

    tiny = folder / "tiny.obj"
    if not tiny.exists():
        trimesh.creation.icosphere(subdivisions=1).export(tiny)
    jobs = [(k, Job(str(tiny), (0,))) for k in range(workers)]
    t = time.perf_counter()
    list(PoolRunner(workers, fn=_noop).run(jobs, "raise"))
    return time.perf_counter() - t


def spread(values: list[float], target: float | None, at_most: bool) -> dict[str, Any]:
    """Median, range and 95 % interval of ``values``; the verdict, where there is a target."""
    ci = median_ci(values)
    return dict(median=statistics.median(values), min=min(values), max=max(values),
                ci95=list(ci), target=target,
                verdict=None if target is None else verdict(ci, target, at_most, len(values)))  # fmt: skip


def block_figures(doc: dict[str, Any]) -> dict[str, dict[str, list[float]]]:
    """Each block's speedup (2 workers against 1) and 1-worker overhead (ms a job) in a
    ``batch.json`` document, by executor: the values whose medians the summary quotes."""
    n = doc["grasps"]
    runs = {(r["block"], r["executor"], r["workers"], r["repeat"]): r for r in doc["runs"]}
    out: dict[str, dict[str, list[float]]] = {}
    for e in ("pool", "dask"):
        one, two = ("pool", "pool") if e == "pool" else ("dask_1", "dask_2")
        figs: dict[str, list[float]] = {"speedup": [], "overhead_ms": []}
        for k in range(doc["repeats"]):
            r1, s1 = runs.get((one, e, 1, k)), runs.get((one, "serial", 1, k))
            r2, s2 = runs.get((two, e, 2, k)), runs.get((two, "serial", 1, k))
            if r1 and s1:
                figs["overhead_ms"].append((r1["started_s"] - s1["seconds"]) / n * 1e3)
            if r1 and s1 and r2 and s2:
                figs["speedup"].append((r1["started_s"] / s1["seconds"])
                                       / (r2["started_s"] / s2["seconds"]))  # fmt: skip
        out[e] = figs
    return out


def pooled(paths: list[str]) -> int:
    """Print the blocks of several runs' ``batch.json`` pooled: each executor's speedup and
    overhead, as the median over all their blocks with its 95 % interval and verdict."""
    docs = [json.loads(Path(p).read_text()) for p in paths]
    print("| executor | blocks | speedup 2 vs 1 | blocks | overhead ms/job vs the serial loop |")
    print("|---|---:|---:|---:|---:|")
    target = OVERHEAD_TARGET * statistics.median(d["median_job_s"] for d in docs) * 1e3
    for e in ("pool", "dask"):
        sp = [x for d in docs for x in block_figures(d)[e]["speedup"]]
        ov = [x for d in docs for x in block_figures(d)[e]["overhead_ms"]]
        cells = []
        for v, t, most in ((sp, SPEEDUP_TARGET, False), (ov, target, True)):
            if v:
                f = spread(v, t, most)
                lo, hi = f["ci95"]
                cells += [str(len(v)), f"{f['median']:.2f} [{lo:.2f}, {hi:.2f}] {f['verdict']}"]
            else:
                cells += ["0", "-"]
        print(f"| {e} | " + " | ".join(cells) + " |")
    print(f"\n{len(docs)} runs pooled; overhead target {target:.1f} ms (5 % of the median job).")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--grasps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--radius", type=float, default=0.005, help="patch radius r (metres)")
    ap.add_argument("--inclusion", default="simple")
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster runs")
    ap.add_argument("--phases", default=",".join(PHASES),
                    help=f"the phases to run, comma-separated (default: {','.join(PHASES)})")  # fmt: skip
    ap.add_argument("--pairs", type=int, default=5,
                    help="rounds of the jobs in the paired phase (default: 5)")  # fmt: skip
    ap.add_argument("--keep-freed-memory", action="store_true",
                    help="run the blocks' serial loop with the workers' malloc setting "
                    "(icr_opt._malloc; the paired phase always does)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0, help="seeds the order of blocks and runs")
    ap.add_argument("--out", default=str(HERE / "results"))
    ap.add_argument("--pooled", nargs="+", metavar="JSON",
                    help="print the blocks of these runs' batch.json pooled, and run nothing")  # fmt: skip
    a = ap.parse_args(argv)
    if a.pooled:
        return pooled(a.pooled)
    phases = [p.strip() for p in a.phases.split(",") if p.strip()]
    if not phases or set(phases) - set(PHASES):
        ap.error(f"--phases takes some of {','.join(PHASES)}, not {a.phases!r}")

    import tempfile

    import icr_opt._batch_warmup  # noqa: F401 - the serial loop starts warm, as the workers do
    from icr_opt._malloc import keep_freed_memory

    kept = keep_freed_memory() if a.keep_freed_memory else False
    from icr_opt.batch import Job, run_job
    from icr_opt.executors import DaskRunner, PoolRunner, local_cluster

    grasps = make_grasps(a.grasps)
    path = str(DATA / f"{MODEL}.obj")
    common = dict(mu=0.8, cone_edges=6, alpha=0.5, patch_radius=a.radius, inclusion=a.inclusion)
    jobs = [
        Job.of({"surface": path, "centers": c, "conventions": "icrcpp"}, common) for c in grasps
    ]
    dask = not a.no_dask and importlib.util.find_spec("distributed") is not None
    rng = random.Random(a.seed)
    runs: list[dict[str, Any]] = []
    regions: dict[str, list] = {}
    job_times: list[float] = []
    loads: list[float] = []
    n = a.grasps

    def note(
        block: str, executor: str, workers: int, rep: int, dt: float, jobs_s: float, start: float
    ) -> None:
        runs.append(dict(block=block, executor=executor, workers=workers, repeat=rep,
                         seconds=dt, jobs_seconds=jobs_s, cold_start_s=start,
                         started_s=dt - start, jobs_per_s=n / (dt - start)))  # fmt: skip
        print(f"repeat {rep + 1}, {block} block: {executor} x{workers} {dt:.2f} s", file=sys.stderr)

    def serial(block: str, rep: int) -> None:
        dt, regions["serial"], each, load = _serial(grasps, common)
        job_times.extend(each)
        loads.append(load)
        note(block, "serial", 1, rep, dt, sum(each), 0.0)

    def pool(w: int, rep: int, tmp: Path) -> None:
        # the default executor: a fresh pool each run, as compute_many starts one on each call
        start = _pool_startup(w, tmp)
        dt, regions[f"pool_{w}"], js = _timed(jobs, PoolRunner(w))
        note("pool", "pool", w, rep, dt, js, start)

    def cluster_phase(w: int, tmp: Path) -> None:
        # a cluster a user has running: started and warmed once, then every repeat's block
        # (the serial loop and this cluster, in a random order); one cluster alive at a time
        # (an idle one's processes would share the cores)
        t = time.perf_counter()
        with local_cluster(w) as client:
            client.wait_for_workers(w)
            client.run(run_job, 0, jobs[0])  # on every worker: the first job's costs
            cold_dask.append(time.perf_counter() - t)
            for rep in range(a.repeats):
                order = ["serial", "dask"]
                rng.shuffle(order)
                for k in order:
                    if k == "serial":
                        serial(f"dask_{w}", rep)
                        continue
                    client.run(_forget_surfaces)  # each worker loads the mesh in the run
                    dt, regions[f"dask_{w}"], js = _timed(jobs, DaskRunner(client))
                    note(f"dask_{w}", "dask", w, rep, dt, js, 0.0)

    cold_dask: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        if "pool" in phases:
            _timed(jobs[:1], PoolRunner(1))  # starts the forkserver, which warms up once
        for rep in range(a.repeats if "pool" in phases else 0):  # the pool's phase
            order: list[Any] = ["serial", 1, 2]
            rng.shuffle(order)
            for k in order:
                if k == "serial":
                    serial("pool", rep)
                else:
                    pool(k, rep, Path(tmp))
        for w in (1, 2) if dask else ():  # then the cluster's
            if f"dask_{w}" in phases:
                cluster_phase(w, Path(tmp))
    pairs: list[dict[str, Any]] = []
    paired_same = True
    if "paired" in phases:
        names = ["pool", "dask"] if dask else ["pool"]
        rng.shuffle(names)
        pairs, paired_same = _paired_phase(jobs, grasps, common, a.pairs, rng, names)

    same = paired_same and all(r == regions["serial"] for r in regions.values())

    job_s = statistics.median(job_times) if job_times else None
    load_s = statistics.median(loads) if loads else None
    blocks = block_figures(dict(grasps=n, repeats=a.repeats, runs=runs))
    summary: dict[str, Any] = {}
    for e in ("serial", "pool", "dask"):
        for w in (1, 2):
            mine = [r for r in runs if (r["executor"], r["workers"]) == (e, w)]
            if not mine:
                continue
            row: dict[str, Any] = dict(
                median_s=statistics.median(r["seconds"] for r in mine),
                started_median_s=statistics.median(r["started_s"] for r in mine),
                jobs_per_s=statistics.median(r["jobs_per_s"] for r in mine),
                cold_start_s=statistics.median(r["cold_start_s"] for r in mine) if e == "pool"
                else statistics.median(cold_dask) if e == "dask" else None,
                speedup=None, overhead_ms=None, overhead_in_run_ms=None,
            )  # fmt: skip
            figs = blocks.get(e, {})
            if w == 2 and figs.get("speedup"):  # the pool's pairs share a block, not Dask's
                row["speedup"] = spread(figs["speedup"], SPEEDUP_TARGET, at_most=False)
            if w == 1 and figs.get("overhead_ms"):
                row["overhead_ms"] = spread(
                    figs["overhead_ms"], OVERHEAD_TARGET * job_s * 1e3, at_most=True
                )
                row["overhead_in_run_ms"] = statistics.median(
                    (r["started_s"] - r["jobs_seconds"]) / n * 1e3 for r in mine
                )
            summary[f"{e}_{w}"] = row

    paired: dict[str, Any] = {}
    for e in ("pool", "dask"):
        mine = [p for p in pairs if p["executor"] == e]
        if not mine:
            continue
        main_ms = statistics.median(p["main_s"] for p in mine) * 1e3
        paired[e] = dict(
            pairs=len(mine),
            main_job_ms=main_ms,
            worker_job_ms=statistics.median(p["worker_job_s"] for p in mine) * 1e3,
            job_difference_ms=spread([(p["worker_job_s"] - p["main_s"]) * 1e3 for p in mine],
                                     None, at_most=True),
            round_trip_ms=spread([(p["wall_s"] - p["worker_job_s"]) * 1e3 for p in mine],
                                 None, at_most=True),
            overhead_ms=spread([(p["wall_s"] - p["main_s"]) * 1e3 for p in mine],
                               OVERHEAD_TARGET * main_ms, at_most=True),
        )  # fmt: skip

    def cell(v: Any, f: str) -> str:
        if v is None:
            return "-"
        if isinstance(v, dict):
            lo, hi = v["ci95"]
            tail = f" {v['verdict']}" if v["verdict"] else ""
            return f"{v['median']:{f}} [{lo:{f}}, {hi:{f}}]{tail}"
        return format(v, f)

    if summary:
        print(
            "\n| executor | workers | median s | jobs/s | speedup 2 vs 1 | overhead ms/job vs"
            " the serial loop | in the run ms/job | cold start s |"
        )
        print("|---|---:|---:|---:|---:|---:|---:|---:|")
        for key, row in summary.items():
            e, w = key.rsplit("_", 1)
            print(f"| {e} | {w} | {row['median_s']:.2f} | {row['jobs_per_s']:.2f} |"
                  f" {cell(row['speedup'], '.2f')} | {cell(row['overhead_ms'], '.1f')} |"
                  f" {cell(row['overhead_in_run_ms'], '.1f')} | {cell(row['cold_start_s'], '.2f')} |")  # fmt: skip
        print(
            f"\n{n} grasps on {MODEL}, r = {a.radius:g}, {a.inclusion}, {a.repeats} repeats; "
            f"median job {job_s * 1e3:.0f} ms in the serial loop (5 % = {job_s * 50:.1f} ms), "
            f"mesh load {load_s * 1e3:.0f} ms (in the serial loop and once in each worker). "
            "Speedup and overhead are medians over the repeats, from times taken back to back "
            "with the serial loop in one block, with their 95 % confidence interval in brackets "
            f"and the verdict against the target (speedup >= {SPEEDUP_TARGET}, overhead <= "
            f"{OVERHEAD_TARGET:.0%} of the median job); the executor is started: jobs/s and the "
            "overhead leave out the pool's cold start, paid by every compute_many call; the "
            "LocalCluster's cold start (start-up and first job) is paid once."
        )
    if paired:
        print(
            "\n| executor, 1 worker | pairs | job here ms | job in the worker ms | job in the"
            " worker less here ms | round trip ms | overhead ms/job vs the plain loop, paired |"
        )
        print("|---|---:|---:|---:|---:|---:|---:|")
        for e, row in paired.items():
            print(f"| {e} | {row['pairs']} | {row['main_job_ms']:.0f} | {row['worker_job_ms']:.0f} |"
                  f" {cell(row['job_difference_ms'], '.1f')} | {cell(row['round_trip_ms'], '.1f')} |"
                  f" {cell(row['overhead_ms'], '.1f')} |")  # fmt: skip
        print(
            f"\nThe paired phase: {a.pairs} rounds of the {n} jobs, each run alone by a warm "
            "1-worker executor and by this process (with the workers' malloc setting), in a "
            "random order; medians over the pairs, "
            "with their 95 % confidence interval, and the overhead's verdict against 5 % of the "
            "median job here. A job sent alone pays the round trip that a batch overlaps: an "
            "upper bound of a long batch's steady per-job overhead."
        )
    print(f"\nRegions identical everywhere: {same}.")
    doc = {
        "benchmark": "batch",
        "model": MODEL,
        "grasps": a.grasps,
        "parameters": common,
        "repeats": a.repeats,
        "runs": runs,
        "summary": summary,
        "pairs": pairs,
        "paired": paired,
        "paired_rounds": a.pairs,
        "serial_loop_keeps_freed_memory": kept,  # the blocks'; the paired phase's always does
        "median_job_s": job_s,
        "mesh_load_s": load_s,
        "seed": a.seed,
        "targets": {
            "speedup_2_workers": SPEEDUP_TARGET,
            "overhead_fraction_of_job": OVERHEAD_TARGET,
        },
        "regions_identical": same,
        "machine": machine(),
    }
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "batch.json").write_text(json.dumps(doc, indent=2) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
