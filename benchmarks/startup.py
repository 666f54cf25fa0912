"""Benchmark: what a user waits for before any work, cold and warm (issues 6 and 22).

Each command runs in a fresh interpreter, several times: ``import icr_opt``, ``icr-opt --help``,
a point-contact ``icr-opt regions`` run (RedCup_5k, the icrcpp reference grasp) and
``icr-opt demo``, next to the bare interpreter (``python -c pass``) for the floor.

- *warm*: the installed package, after one run that is not counted (its bytecode written, the
  files in the OS cache);
- *cold*: as the first run after install with every cache empty: the package copied to a fresh
  folder without bytecode and run from there with ``-B`` (none written), ``HOME``'s caches
  (``XDG_CACHE_HOME``, ``MPLCONFIGDIR``) fresh empty folders for every run. The compiled
  kernels are built by ``pip install``; nothing is compiled at run time.

Targets (issue 22; medians): ``import icr_opt`` warm at most 0.1 s, ``icr-opt --help`` at most
0.5 s, the warm point-contact ``regions`` run at most 0.5 s wall, and the cold demo at most 1.3
times the warm one.

    python -m benchmarks.startup                 # 15 runs each (3 of the demo)
    python -m benchmarks.startup --runs 5 --demo-runs 1 --out benchmarks/results
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ._common import machine, reference_data

HERE = Path(__file__).resolve().parent

#: The point-contact reference grasp timed by the ``regions`` case.
REGIONS_MODEL = "RedCup_5k"

#: (label, kind, what, warm target s): kind "code" runs ``python -c what``, "cli" the CLI with
#: the arguments ``what`` ({mesh} and {out} filled in).
CASES: list[tuple[str, str, str, float | None]] = [
    ("python -c pass", "code", "pass", None),
    ("import icr_opt", "code", "import icr_opt", 0.1),
    ("icr-opt --help", "cli", "--help", 0.5),
    ("icr-opt regions (RedCup_5k, point contacts)", "cli", "regions", 0.5),
    ("icr-opt demo", "cli", "demo --out {out}/demo --quiet", None),
]

#: The cold demo may take at most this many times the warm one.
DEMO_RATIO = 1.3


def _regions_args(mesh: Path, vector: dict) -> list[str]:
    return [
        "regions", str(mesh), "--conventions", "icrcpp", "--mu", str(vector["mu"]),
        "--cone-edges", str(vector["cone_edges"]), "--tws-radius", str(vector["tws_radius"]),
        "--centers", ",".join(str(c) for c in vector["centers"]), "--quiet",
    ]  # fmt: skip


def _command(kind: str, what: str, regions: list[str], out: str, cold: bool) -> list[str]:
    py = [sys.executable, "-B"] if cold else [sys.executable]
    if kind == "code":
        return [*py, "-c", what]
    args = regions if what == "regions" else what.format(out=out).split()
    return [*py, "-c", f"import sys; from icr_opt.cli import main; sys.exit(main({args!r}))"]


def _cold_package(root: Path) -> Path:
    """A copy of the installed package without bytecode; returns the folder to put on the path."""
    import icr_opt

    site = root / "site"
    src = Path(icr_opt.__file__).resolve().parent
    shutil.copytree(src, site / "icr_opt", ignore=shutil.ignore_patterns("__pycache__"))
    return site


def _run(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    t = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)!r} failed:\n{done.stderr}")
    return dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--demo-runs", type=int, default=3)
    ap.add_argument("--out", default=str(HERE / "results"))
    a = ap.parse_args(argv)

    data = reference_data()
    vector = next(
        v for v in json.loads((data / "vectors.json").read_text())["vectors"]
        if v["model"] == REGIONS_MODEL and v["patch_radius"] == 0 and v["inclusion"] == "simple"
    )  # fmt: skip
    regions = _regions_args(data / f"{REGIONS_MODEL}.obj", vector)
    rows = []
    with tempfile.TemporaryDirectory(prefix="icr-startup-") as tmp:
        root = Path(tmp)
        site = _cold_package(root)
        (root / "cwd").mkdir()
        # warm runs write and reuse bytecode as a user's would (cold ones run with -B)
        drop = ("PYTHONPYCACHEPREFIX", "PYTHONDONTWRITEBYTECODE")
        base = {k: v for k, v in os.environ.items() if k not in drop}
        for n_case, (label, kind, what, target) in enumerate(CASES):
            runs = a.demo_runs if label == "icr-opt demo" else a.runs
            times: dict[str, list[float]] = {"warm": [], "cold": []}
            warm_cmd = _command(kind, what, regions, str(root / "warm"), cold=False)
            _run(warm_cmd, base, root / "cwd")  # bytecode and the OS file cache
            for i in range(runs):
                # alternate, so that a busy spell of the machine hits both alike
                times["warm"].append(_run(warm_cmd, base, root / "cwd"))
                fresh = root / f"cold-{n_case}-{i}"
                (fresh / "cache").mkdir(parents=True)
                (fresh / "mpl").mkdir()
                env = {
                    **base, "PYTHONPATH": str(site), "XDG_CACHE_HOME": str(fresh / "cache"),
                    "MPLCONFIGDIR": str(fresh / "mpl"),
                }  # fmt: skip
                cold_cmd = _command(kind, what, regions, str(fresh), cold=True)
                times["cold"].append(_run(cold_cmd, env, root / "cwd"))
            warm, cold = statistics.median(times["warm"]), statistics.median(times["cold"])
            row = {
                "case": label,
                "runs": runs,
                "warm_median_s": warm,
                "warm_min_s": min(times["warm"]),
                "cold_median_s": cold,
                "cold_min_s": min(times["cold"]),
                "cold_over_warm": cold / warm,
                "target": None,
                "met": None,
                "seconds": times,
            }
            if target is not None:
                row["target"] = f"warm <= {target} s"
                row["met"] = warm <= target
            if label == "icr-opt demo":
                row["target"] = f"cold <= {DEMO_RATIO} x warm"
                row["met"] = cold <= DEMO_RATIO * warm
            rows.append(row)
            print(f"{label}: warm {warm:.3f} s, cold {cold:.3f} s", file=sys.stderr)
    print(f"| case | warm median s | cold median s | cold / warm | target | met |  ({a.runs} runs each, {a.demo_runs} of the demo)")  # fmt: skip
    print("|---|---:|---:|---:|---|---|")
    for r in rows:
        met = "" if r["met"] is None else ("yes" if r["met"] else "NO")
        print(
            f"| `{r['case']}` | {r['warm_median_s']:.3f} | {r['cold_median_s']:.3f} | "
            f"{r['cold_over_warm']:.2f} | {r['target'] or ''} | {met} |"
        )
    doc = {"benchmark": "startup", "rows": rows, "machine": machine()}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "startup.json").write_text(json.dumps(doc, indent=2) + "\n")
    return 0 if all(r["met"] is not False for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
