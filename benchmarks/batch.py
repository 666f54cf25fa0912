"""Benchmark: batch throughput of :func:`icr_opt.batch.compute_many`, 1 process vs N (issue 6.6).

Twenty force-closure prototype grasps on the RedCup_5k reference model (icrcpp profile, mu 0.8,
L = 6, alpha 0.5): each is the reference 4-finger grasp with every centre moved by a short
random walk on the mesh, kept when its centre points are force closure. Every grasp is grown
with small patches (r = 5 mm, ``simple``; about 70k GWS facets each) by default.

``processes=1`` runs the jobs in this process, one after another, with no pool (the serial
baseline, warm); ``processes=N`` uses a fresh pool per repeat (forkserver), so its time includes
starting the workers, sending the jobs and the results. The target is a speedup of at least 1.7
on 2 cores. Regions are checked identical between the two.

    python -m benchmarks.batch                       # 20 grasps, 1 vs 2 processes, 3 repeats
    python -m benchmarks.batch --grasps 20 --repeats 5 --processes 2 --radius 0.003
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--grasps", type=int, default=20)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--radius", type=float, default=0.005, help="patch radius r (metres)")
    ap.add_argument("--inclusion", default="simple")
    ap.add_argument("--out", default=str(HERE / "results"))
    a = ap.parse_args(argv)

    from icr_opt.batch import compute_many

    grasps = make_grasps(a.grasps)
    path = str(DATA / f"{MODEL}.obj")
    jobs = [{"surface": path, "centers": c, "conventions": "icrcpp"} for c in grasps]
    common = dict(mu=0.8, cone_edges=6, alpha=0.5, patch_radius=a.radius, inclusion=a.inclusion)
    times: dict[int, list[float]] = {1: [], a.processes: []}
    job_wall: dict[int, list[float]] = {1: [], a.processes: []}
    job_cpu: dict[int, list[float]] = {1: [], a.processes: []}
    regions: dict[int, list[list[list[int]]]] = {}
    for rep in range(a.repeats):
        for procs in (1, a.processes):
            t = time.perf_counter()
            res = compute_many(jobs, processes=procs, progress=False, **common)
            dt = time.perf_counter() - t
            times[procs].append(dt)
            job_wall[procs].append(sum(j.seconds for j in res))
            job_cpu[procs].append(sum(j.cpu_seconds for j in res))
            regions[procs] = [[r.tolist() for r in j.regions or []] for j in res]
            print(f"repeat {rep + 1}: {procs} process(es) {dt:.2f} s", file=sys.stderr)
    same = regions[1] == regions[a.processes]
    t1 = statistics.median(times[1])
    tn = statistics.median(times[a.processes])
    speedup = t1 / tn
    print(f"\n| processes | median s ({a.repeats} repeats) | grasps/s | speedup |")
    print("|---:|---:|---:|---:|")
    print(f"| 1 (in-process) | {t1:.2f} | {a.grasps / t1:.2f} | 1.00 |")
    print(f"| {a.processes} (pool) | {tn:.2f} | {a.grasps / tn:.2f} | {speedup:.2f} |")
    cpu1, cpun = statistics.median(job_cpu[1]), statistics.median(job_cpu[a.processes])
    wall1, walln = statistics.median(job_wall[1]), statistics.median(job_wall[a.processes])
    print(
        f"\nsum over jobs (median of repeats): 1 process {wall1:.2f} s wall / {cpu1:.2f} s CPU; "
        f"pool {walln:.2f} s wall / {cpun:.2f} s CPU. Jobs whose wall time exceeds their CPU "
        "time were waiting for a core (other load on the machine)."
    )
    print(
        f"\n{a.grasps} grasps on {MODEL}, r = {a.radius:g}, {a.inclusion}; target >= 1.7x on "
        f"2 cores: {'met' if speedup >= 1.7 else 'NOT met'}; regions identical: {same}"
    )
    doc = {
        "benchmark": "batch",
        "model": MODEL,
        "grasps": a.grasps,
        "parameters": common,
        "processes": a.processes,
        "repeats": a.repeats,
        "seconds": {str(k): v for k, v in times.items()},
        "median_s": {"1": t1, str(a.processes): tn},
        "speedup": speedup,
        "jobs_wall_s": {"1": job_wall[1], str(a.processes): job_wall[a.processes]},
        "jobs_cpu_s": {"1": job_cpu[1], str(a.processes): job_cpu[a.processes]},
        "target": 1.7,
        "regions_identical": same,
        "machine": machine(),
    }
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "batch.json").write_text(json.dumps(doc, indent=2) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
