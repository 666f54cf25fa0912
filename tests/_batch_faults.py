"""Job functions that fail the way a worker can (imported by the pool's workers in tests)."""

from __future__ import annotations

import os

from icr_opt.batch import Job, JobResult, run_job


def die_on_poison(index: int, job: Job, errors: str) -> JobResult:
    """Kill this worker process for a job named ``poison``; run any other job."""
    if job.name == "poison":
        os._exit(3)
    return run_job(index, job, errors)


#: Seconds a job run a second time waits first (see :func:`slow_rerun`).
RERUN_DELAY_S = 3.0


def slow_rerun(index: int, job: Job, errors: str) -> JobResult:
    """Run the job; its second run (a marker file at the path ``job.name`` says there was a
    first) waits :data:`RERUN_DELAY_S` first, so a test can act while it is being redone."""
    import time
    from pathlib import Path

    marker = Path(str(job.name))
    if marker.exists():
        time.sleep(RERUN_DELAY_S)
    else:
        marker.touch()
    return run_job(index, job, errors)


def worker_settings() -> tuple[object, object]:
    """This Dask worker's profiler setting and malloc trim threshold (None: glibc's default)."""
    import dask

    return dask.config.get("distributed.worker.profile.enabled"), os.environ.get(
        "MALLOC_TRIM_THRESHOLD_"
    )
