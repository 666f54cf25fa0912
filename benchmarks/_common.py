"""Helpers shared by the benchmarks: argument parsing, timing, tidy rows, markdown tables.

Rows are flat dicts (one per run, qpbenchmark style); every benchmark writes them as
``<name>_runs.csv`` and ``<name>_runs.json`` and a markdown summary ``<name>.md`` whose first
lines say how it was made (command, machine, date).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import resource
import shlex
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"

__all__ = [
    "HERE",
    "ROOT",
    "RESULTS",
    "parser",
    "reference_data",
    "timed",
    "best_of",
    "median",
    "quantile",
    "spread",
    "PeakMemory",
    "peak_memory",
    "max_rss_mb",
    "machine",
    "command_line",
    "write_rows",
    "markdown_table",
    "write_markdown",
    "log",
    "warm_up",
]


class _Parser(argparse.ArgumentParser):
    """Without ``--out``, a full run writes to ``benchmarks/results/`` (the committed figures)
    and a ``--quick`` one to the git-ignored ``benchmarks/results/quick/``."""

    def parse_args(self, *args: Any, **kwargs: Any) -> Any:  # type: ignore[override]
        ns = super().parse_args(*args, **kwargs)
        if getattr(ns, "out", "") is None:
            ns.out = str(RESULTS / "quick" if getattr(ns, "quick", False) else RESULTS)
        return ns


def parser(name: str, doc: str | None) -> argparse.ArgumentParser:
    """The options every benchmark has: ``--quick`` and ``--out``."""
    ap = _Parser(
        prog=f"python -m benchmarks.{name}",
        description=doc,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="a small grid that runs in seconds")
    ap.add_argument(
        "--out", default=None,
        help="folder for the CSV/JSON/markdown files (default benchmarks/results/, or "
        "benchmarks/results/quick/ with --quick)",
    )  # fmt: skip
    return ap


def reference_data() -> Path:
    """The icrcpp reference folder: ``$ICR_REFERENCE_DATA``, else ``tests/data/icrcpp``."""
    env = os.environ.get("ICR_REFERENCE_DATA")
    candidates = [Path(env)] if env else []
    candidates += [ROOT / "tests" / "data" / "icrcpp", ROOT.parent / "shared" / "data" / "icrcpp"]
    for c in candidates:
        if (c / "vectors.json").is_file():
            return c
    raise FileNotFoundError("icrcpp reference data not found; set ICR_REFERENCE_DATA")


def timed(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, float]:
    """``(fn(*args, **kwargs), seconds)`` by ``time.perf_counter``."""
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def best_of(repeats: int, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, float]:
    """The last result and the smallest time of ``repeats`` calls (the usual timeit floor)."""
    best, out = math.inf, None
    for _ in range(max(1, repeats)):
        out, dt = timed(fn, *args, **kwargs)
        best = min(best, dt)
    return out, best


def median(values: Iterable[float]) -> float:
    """Median of the finite values; NaN when there are none."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return statistics.median(v) if v else math.nan


def quantile(values: Iterable[float], q: float) -> float:
    """Linear-interpolation quantile ``q`` in [0, 1] of the finite values; NaN when none."""
    v = sorted(float(x) for x in values if x is not None and math.isfinite(float(x)))
    if not v:
        return math.nan
    k = q * (len(v) - 1)
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def spread(values: Iterable[float]) -> tuple[float, float]:
    """The interquartile range as ``(q25, q75)``."""
    v = list(values)
    return quantile(v, 0.25), quantile(v, 0.75)


class PeakMemory:
    """Peak of the memory Python and numpy allocated inside a :func:`peak_memory` block, MiB."""

    mb: float = math.nan


@contextmanager
def peak_memory(enabled: bool = True) -> Iterator[PeakMemory]:
    """Measure the block's peak traced allocation with :mod:`tracemalloc`.

    tracemalloc sees numpy's buffers but not qhull's own C allocations, and it slows Python
    code, so time a block *without* it.
    """
    out = PeakMemory()
    if not enabled:
        yield out
        return
    was = tracemalloc.is_tracing()
    if not was:
        tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    try:
        yield out
    finally:
        out.mb = (tracemalloc.get_traced_memory()[1] - base) / 2**20
        if not was:
            tracemalloc.stop()


def max_rss_mb() -> float:
    """The process's resident-set high-water mark so far (``getrusage``), MiB."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 2**10


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    import numpy
    import scipy

    return {
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "cpu": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "platform": platform.platform(),
        "load_avg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def command_line(name: str, argv: Sequence[str] | None) -> str:
    """The command that reproduces a run (``--out`` left out)."""
    args = list(sys.argv[1:] if argv is None else argv)
    keep: list[str] = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a == "--out":
            skip = True
            continue
        if a.startswith("--out="):
            continue
        keep.append(a)
    return " ".join(["python -m", f"benchmarks.{name}", *map(shlex.quote, keep)])


def _plain(v: Any) -> Any:
    if hasattr(v, "item") and not isinstance(v, (list, dict, str)):
        try:
            return v.item()
        except (ValueError, AttributeError):
            pass
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def write_rows(out: str | Path, name: str, rows: list[dict[str, Any]], meta: dict | None = None):
    """Write ``<name>_runs.csv`` and ``<name>_runs.json`` (rows plus ``meta``); return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fields: list[str] = []
    for r in rows:
        fields += [k for k in r if k not in fields]
    rows = [{k: _plain(v) for k, v in r.items()} for r in rows]
    csv_path = out / f"{name}_runs.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    json_path = out / f"{name}_runs.json"
    json_path.write_text(json.dumps({"meta": meta or {}, "rows": rows}, indent=1) + "\n")
    return csv_path, json_path


def _cell(v: Any, fmt: str | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if fmt:
        return format(v, fmt)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown_table(
    rows: Sequence[dict[str, Any]],
    columns: Sequence[str | tuple[str, str] | tuple[str, str, str]],
) -> str:
    """A GitHub markdown table; a column is ``key``, ``(key, header)`` or ``(key, header, fmt)``."""
    cols = [(c, c, None) if isinstance(c, str) else (*c, None)[:3] for c in columns]
    head = "| " + " | ".join(h for _, h, _ in cols) + " |"
    rule = "|" + "|".join("---" for _ in cols) + "|"
    body = ["| " + " | ".join(_cell(r.get(k), f) for k, _, f in cols) + " |" for r in rows]
    return "\n".join([head, rule, *body])


def write_markdown(
    out: str | Path, name: str, title: str, command: str, sections: Sequence[str]
) -> Path:
    """Write ``<name>.md``: a title, the command and machine, then the sections."""
    m = machine()
    path = Path(out) / f"{name}.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [
        f"# {title}",
        "",
        f"`{command}` on {m['cpus']} CPUs ({m['system']}, Python {m['python']}, "
        f"numpy {m['numpy']}, scipy {m['scipy']}), {m['date']}.",
        "",
    ]
    for s in sections:
        lines += [s, ""]
    path.write_text("\n".join(lines))
    return path


def log(*parts: Any) -> None:
    """Progress to stderr (the results go to files)."""
    print(*parts, file=sys.stderr, flush=True)


def warm_up() -> float:
    """Run Algorithm 1 on the pencil's point contacts (simple and exact, by both growth paths),
    and the small hull once, untimed.

    The first run of a process loads the compiled kernels, qhull and the LP code and their
    imports, so the first timed run would otherwise include them. Returns the seconds spent.
    """
    import numpy as np

    from icr_opt import regions
    from icr_opt._smallhull import small_hull
    from icr_opt.datasets import load_surface
    from icr_opt.objects import prototype_grasp
    from icr_opt.regions import compute_regions

    t = time.perf_counter()
    small_hull(np.random.default_rng(0).standard_normal((12, 6)), 1e-10, 1000)
    surf = load_surface("builtin:pencil")
    fused = regions.FUSED_FACETS
    try:  # both growth paths: one compiled call per finger, and the resumable one (patches)
        for limit in (fused, 0):
            regions.FUSED_FACETS = limit
            for inclusion in ("simple", "exact"):
                compute_regions(surf, prototype_grasp("pencil"), alpha=0.56, inclusion=inclusion)
    finally:
        regions.FUSED_FACETS = fused
    return time.perf_counter() - t
