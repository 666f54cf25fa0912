"""Benchmark: start-up time of ``import icr_opt`` and ``icr-opt --help`` (issue 6, item 5).

Each command runs in a fresh interpreter, several times; the table gives the median and the
fastest run, next to the bare interpreter (``python -c pass``) for the floor. Targets:
``import icr_opt`` at most 0.3 s, ``icr-opt --help`` at most 0.5 s.

    python -m benchmarks.startup               # 15 runs each
    python -m benchmarks.startup --runs 30 --out benchmarks/results
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ._common import machine

HERE = Path(__file__).resolve().parent

#: (label, what it runs, target seconds or None)
CASES: list[tuple[str, str, float | None]] = [
    ("python -c pass", "pass", None),
    ("import icr_opt", "import icr_opt", 0.3),
    ("import icr_opt.cli", "import icr_opt.cli", None),
    ("icr-opt --help", "__script__ --help", 0.5),
    ("icr-opt regions --help", "__script__ regions --help", 0.5),
]


def _command(what: str) -> list[str]:
    if what.startswith("__script__"):
        args = what.split()[1:]
        script = shutil.which("icr-opt", path=str(Path(sys.executable).parent))
        if script:
            return [script, *args]
        return [sys.executable, "-c", f"import sys; from icr_opt.cli import main; sys.exit(main({args!r}))"]  # fmt: skip
    return [sys.executable, "-c", what]


def _time(cmd: list[str], runs: int) -> list[float]:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    subprocess.run(cmd, check=True, capture_output=True, env=env)  # warm the file cache
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        out.append(time.perf_counter() - t)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--out", default=str(HERE / "results"))
    a = ap.parse_args(argv)

    rows = []
    for label, what, target in CASES:
        cmd = _command(what)
        times = _time(cmd, a.runs)
        med = statistics.median(times)
        rows.append(
            {
                "case": label,
                "command": cmd if cmd[0] != sys.executable else ["python", *cmd[1:]],
                "runs": a.runs,
                "median_s": med,
                "min_s": min(times),
                "max_s": max(times),
                "target_s": target,
                "met": None if target is None else med <= target,
                "seconds": times,
            }
        )
    print(f"| case | median s | min s | target s | met |  ({a.runs} runs each)")
    print("|---|---:|---:|---:|---|")
    for r in rows:
        tgt = "" if r["target_s"] is None else f"{r['target_s']:.1f}"
        met = "" if r["met"] is None else ("yes" if r["met"] else "NO")
        print(f"| `{r['case']}` | {r['median_s']:.3f} | {r['min_s']:.3f} | {tgt} | {met} |")
    doc = {
        "benchmark": "startup",
        "rows": rows,
        "machine": machine(),
    }
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "startup.json").write_text(json.dumps(doc, indent=2) + "\n")
    return 0 if all(r["met"] is not False for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
