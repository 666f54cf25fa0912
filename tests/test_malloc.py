"""Batch workers keep freed memory for their next job (:mod:`icr_opt._malloc`).

A fresh worker under glibc's defaults maps and faults in every large array of every job again;
these tests check, through glibc's own accounting (``mallinfo2``), that the pool's workers and
``--dask-local``'s keep a freed block instead, that a plain process does not, and that the
user's own ``MALLOC_*`` settings win.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SIZE = 16 << 20

pytestmark = pytest.mark.skipif(
    not (sys.platform.startswith("linux") and "glibc" in (os.confstr("CS_GNU_LIBC_VERSION") or "")),
    reason="glibc's malloc only",
)


def _kept(code: str, env: dict[str, str] | None = None) -> int:
    """``kept_after_free`` in a fresh interpreter, after ``code`` ran there."""
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nfrom _batch_faults import kept_after_free\n"
         f"print(kept_after_free({SIZE}))"],
        cwd=HERE, capture_output=True, text=True, check=True, timeout=60,
        env={**os.environ, "PYTHONPATH": str(HERE), **(env or {})},
    )  # fmt: skip
    kept = int(out.stdout.split()[-1])
    if kept < 0:
        pytest.skip("this glibc has no mallinfo2")
    return kept


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}


def test_a_plain_process_gives_a_large_block_back(monkeypatch) -> None:
    """The control: without the setting the block is mapped apart and unmapped on free (so
    the checks below can fail)."""
    for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"):
        monkeypatch.delenv(k, raising=False)
    assert _kept("import icr_opt") < SIZE


def test_keep_freed_memory_keeps_the_block(monkeypatch) -> None:
    for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"):
        monkeypatch.delenv(k, raising=False)
    code = "from icr_opt._malloc import keep_freed_memory\nassert keep_freed_memory()"
    assert _kept(code) >= SIZE


def test_the_users_own_malloc_settings_win(monkeypatch) -> None:
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "131072")
    code = "from icr_opt._malloc import keep_freed_memory\nassert not keep_freed_memory()"
    assert _kept(code) < SIZE


def test_pool_workers_keep_freed_memory() -> None:
    """A worker of the local pool, forked from a fresh forkserver and through its initializer
    (in a fresh interpreter, whose forkserver starts with a clean environment)."""
    code = (
        "from concurrent.futures import ProcessPoolExecutor\n"
        "from icr_opt.executors import _context, _init_worker\n"
        "from _batch_faults import kept_after_free\n"
        "if __name__ == '__main__':\n"
        "    with ProcessPoolExecutor(1, mp_context=_context(), initializer=_init_worker,\n"
        "                             initargs=([], None)) as pool:\n"
        f"        print(pool.submit(kept_after_free, {SIZE}).result(timeout=120))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=HERE, capture_output=True, text=True, check=True,
        timeout=180, env={**_clean_env(), "PYTHONPATH": str(HERE)},
    )  # fmt: skip
    kept = int(out.stdout.split()[-1])
    if kept < 0:
        pytest.skip("this glibc has no mallinfo2")
    assert kept >= SIZE


def test_a_batch_run_in_the_clis_own_process_keeps_freed_memory(
    monkeypatch, tmp_path: Path
) -> None:
    """``icr-opt batch --processes 1`` runs the jobs in its own process, which is then the
    worker (a library call in the user's process leaves their malloc alone)."""
    for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"):  # a Dask nanny's, say
        monkeypatch.delenv(k, raising=False)
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text('{"surface": "builtin:cup"}\n')
    run = (
        "from icr_opt.cli import main\n"
        f"assert main(['batch', {str(jobs)!r}, '--out', {str(tmp_path / 'out')!r},"
        " '--processes', '1', '--quiet']) == 0"
    )
    assert _kept(run) >= SIZE
    library = (
        "from icr_opt.batch import compute_many\n"
        "from icr_opt.objects import prototype_grasp\n"
        "compute_many([{'surface': 'builtin:cup', 'centers': prototype_grasp('cup').tolist()}],"
        " processes=1, progress=False, alpha=0.5)"
    )
    assert _kept(library) < SIZE


def _kept_in_a_thread(env: dict[str, str]) -> tuple[int, int]:
    code = (
        "from icr_opt._malloc import keep_freed_memory\nassert keep_freed_memory()\n"
        "from _batch_faults import kept_in_a_thread\nprint(*kept_in_a_thread())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=HERE, capture_output=True, text=True, check=True,
        timeout=60, env={**env, "PYTHONPATH": str(HERE)},
    )  # fmt: skip
    kept, peak = map(int, out.stdout.split()[-2:])
    if peak < 0:
        pytest.skip("this glibc has no mallinfo2")
    return kept, peak


def test_a_jobs_own_thread_keeps_its_freed_heaps() -> None:
    """``--processes 1`` runs each job in a thread (:class:`icr_opt.executors.SerialRunner`),
    whose arena's heaps glibc unmaps once empty unless the top pad says otherwise; a user's
    ``MALLOC_TOP_PAD_`` wins (the control)."""
    kept, peak = _kept_in_a_thread(_clean_env())
    assert peak >= 64 << 20 and kept >= peak, (kept, peak)
    kept, peak = _kept_in_a_thread({**_clean_env(), "MALLOC_TOP_PAD_": "131072"})
    assert kept < peak - (32 << 20), (kept, peak)
