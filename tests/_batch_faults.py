"""Job functions that fail the way a worker can (imported by the pool's workers in tests)."""

from __future__ import annotations

import os

from icr_opt.batch import Job, JobResult, run_job


def die_on_poison(index: int, job: Job, errors: str) -> JobResult:
    """Kill this worker process for a job named ``poison``; run any other job."""
    if job.name == "poison":
        os._exit(3)
    return run_job(index, job, errors)
