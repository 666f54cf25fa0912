"""Every benchmark's ``--quick`` mode runs as ``python -m benchmarks.<name>`` and writes its files.

No timing thresholds: only that each run ends cleanly and leaves tidy rows and a markdown table.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))  # benchmarks/ is a package at the repository root

CASES = {
    "icr_scaling": [],
    "solvers": ["--backends", "highs,clarabel,daqp"],
    "quality": [],
    "reference": [],
    "prototype": [],
}


def run_benchmark(name: str, out: Path, *extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", f"benchmarks.{name}", "--quick", "--out", str(out), *extra],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.parametrize("name", sorted(CASES))
def test_benchmark_quick(name: str, tmp_path: Path) -> None:
    if name == "reference" and not (ROOT / "tests" / "data" / "icrcpp" / "vectors.json").is_file():
        if not os.environ.get("ICR_REFERENCE_DATA"):
            pytest.skip("no icrcpp reference data")
    proc = run_benchmark(name, tmp_path, *CASES[name])
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = list(csv.DictReader(open(tmp_path / f"{name}_runs.csv")))
    assert rows, "no rows written"
    doc = json.loads((tmp_path / f"{name}_runs.json").read_text())
    assert len(doc["rows"]) == len(rows) and "command" in doc["meta"]
    md = (tmp_path / f"{name}.md").read_text()
    assert f"python -m benchmarks.{name} --quick" in md
    assert "|---|" in md
    assert "|---|" in proc.stdout
    if name == "icr_scaling":
        check_icr_scaling(tmp_path)


def check_icr_scaling(out: Path) -> None:
    assert (out / "icr_scaling.png").stat().st_size > 0
    md = (out / "icr_scaling.md").read_text()
    assert "qhull floor s" in md and "total s" in md
    rows = list(csv.DictReader(open(out / "icr_scaling_runs.csv")))
    for row in rows:
        phases = sum(float(row[k]) for k in ("prepare_s", "hull_s", "zones_s", "regions_s"))
        assert phases <= float(row["total_s"]) + 1e-6
        assert float(row["qhull_s"]) > 0
    assert max(int(row["G"]) for row in rows) > 4  # r = 3 mm reaches beyond the four centres


def test_solvers_verdicts(tmp_path: Path) -> None:
    from benchmarks.solvers import judge

    rows = [
        dict(family="f", problem=0, backend=b, status=s, objective=o, violation=v)
        for b, s, o, v in [
            ("a", "optimal", 1.0, 0.0),
            ("b", "optimal", 1.0 + 1e-9, 0.0),
            ("c", "optimal", 1.1, 0.0),
            ("d", "infeasible", float("nan"), float("nan")),
            ("e", "error", float("nan"), float("nan")),
        ]
    ]
    judge(rows)
    assert [r["verdict"] for r in rows] == ["agree", "agree", "wrong", "wrong", "failed"]


def test_quick_runs_keep_away_from_the_committed_results() -> None:
    from benchmarks._common import RESULTS, parser

    ap = parser("perf", None)
    assert ap.parse_args(["--quick"]).out == str(RESULTS / "quick")
    assert ap.parse_args([]).out == str(RESULTS)
    assert ap.parse_args(["--quick", "--out", "x"]).out == "x"
    assert "results/quick/" in (RESULTS.parent.parent / ".gitignore").read_text()


def test_fresh_memory_runs() -> None:
    """``benchmarks.fresh_memory`` (no files: a table of first and second writes)."""
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.fresh_memory", "--mb", "16", "--sleep", "0",
         "--repeats", "1"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = [
        line for line in proc.stdout.splitlines() if line.startswith("| ") and "s |" not in line
    ]
    assert "|---|" in proc.stdout and len(rows) == 2


def test_the_batch_benchmarks_median_interval_is_the_textbook_one() -> None:
    import numpy as np

    from benchmarks.batch import median_ci, verdict

    x = list(range(1, 26))
    assert median_ci(x) == (8, 18)  # n = 25: the 8th and 18th order statistics
    assert median_ci(list(range(1, 10))) == (2, 8)  # n = 9 (96.1 %)
    assert median_ci([3.0, 1.0, 2.0, 5.0, 4.0]) == (1.0, 5.0)  # under 6: the whole range
    rng = np.random.default_rng(0)  # it covers the true median at least 95 % of the time
    hits = [lo <= np.log(2) <= hi for lo, hi in (median_ci(list(rng.exponential(size=15)))
                                                 for _ in range(2000))]  # fmt: skip
    assert np.mean(hits) >= 0.95
    assert verdict((10.0, 15.0), 18.5, at_most=True) == "met"
    assert verdict((10.0, 25.0), 18.5, at_most=True) == "undecided"
    assert verdict((20.0, 25.0), 18.5, at_most=True) == "missed"
    assert verdict((1.75, 1.9), 1.7, at_most=False) == "met"
    assert verdict((1.6, 1.9), 1.7, at_most=False) == "undecided"
    assert verdict((1.5, 1.6), 1.7, at_most=False) == "missed"
    assert verdict((20.0, 25.0), 18.5, at_most=True, n=5) == "undecided"  # too few to say


def test_the_batch_benchmarks_paired_phase_runs(tmp_path: Path) -> None:
    """``--phases paired`` on the pool alone: every pair's times, regions checked, each part's
    median and interval, and the overhead's verdict against 5 % of the job here."""
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.batch", "--phases", "paired", "--no-dask",
         "--grasps", "2", "--pairs", "2", "--out", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads((tmp_path / "batch.json").read_text())
    assert doc["regions_identical"] and not doc["runs"] and not doc["summary"]
    assert len(doc["pairs"]) == 4 and {p["executor"] for p in doc["pairs"]} == {"pool"}
    assert all(p["wall_s"] >= p["worker_job_s"] > 0 and p["main_s"] > 0 for p in doc["pairs"])
    row = doc["paired"]["pool"]
    assert row["pairs"] == 4 and row["overhead_ms"]["verdict"] == "undecided"  # under 6 pairs
    assert row["overhead_ms"]["target"] == pytest.approx(0.05 * row["main_job_ms"])
    assert row["round_trip_ms"]["verdict"] is None
    assert "| pool | 4 |" in proc.stdout


def test_the_batch_benchmarks_pooled_blocks_agree_with_its_summary(capsys) -> None:
    """``--pooled`` of one run gives back that run's own medians (the committed results)."""
    import statistics

    from benchmarks.batch import block_figures, pooled

    path = ROOT / "benchmarks" / "results" / "batch.json"
    doc = json.loads(path.read_text())
    figs = block_figures(doc)
    for e in ("pool", "dask"):
        assert (
            statistics.median(figs[e]["speedup"]) == doc["summary"][f"{e}_2"]["speedup"]["median"]
        )
        assert statistics.median(figs[e]["overhead_ms"]) == pytest.approx(
            doc["summary"][f"{e}_1"]["overhead_ms"]["median"]
        )
    assert pooled([str(path)]) == 0
    out = capsys.readouterr().out
    assert "| pool | 21 |" in out and "1 runs pooled" in out
