"""Job functions that fail the way a worker can (imported by the pool's workers in tests)."""

from __future__ import annotations

import os
from typing import Any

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


def forked_warm() -> tuple[str, bool]:
    """How this process started (the parent's command line, ``forkserver`` when it forked from
    one) and whether the pipeline's compiled kernels were already imported."""
    import sys

    try:
        with open(f"/proc/{os.getppid()}/cmdline", "rb") as fh:
            parent = fh.read().decode(errors="replace")
    except OSError:
        parent = ""
    return ("forkserver" if "multiprocessing.forkserver" in parent else "other",
            "icr_opt._kernels" in sys.modules)  # fmt: skip


def _libc_with_mallinfo2() -> Any:
    """glibc through ctypes, with ``malloc``, ``free`` and ``mallinfo2`` typed; None where the
    C library has no ``mallinfo2``."""
    import ctypes

    libc = ctypes.CDLL("libc.so.6")
    if not hasattr(libc, "mallinfo2"):
        return None

    class Mallinfo2(ctypes.Structure):
        _fields_ = [(name, ctypes.c_size_t) for name in (
            "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
            "fordblks", "keepcost")]  # fmt: skip

    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    libc.mallinfo2.restype = Mallinfo2
    return libc


def kept_after_free(size: int = 16 << 20) -> int:
    """Bytes glibc's malloc keeps at the top of its heap once a block of ``size`` bytes, written
    and freed, is gone (``mallinfo2().keepcost``): at least ``size`` where it keeps freed
    memory (:func:`icr_opt._malloc.keep_freed_memory`), little where the block was mapped
    apart and unmapped (glibc's default for blocks over 128 KiB), whatever the kernel's huge
    pages. -1 where the C library has no ``mallinfo2``."""
    import ctypes

    libc = _libc_with_mallinfo2()
    if libc is None:
        return -1
    block = libc.malloc(size)
    ctypes.memset(block, 1, size)
    libc.free(block)
    return int(libc.mallinfo2().keepcost)


#: Seconds a job held in C code by :func:`stuck_in_c` stays there.
STUCK_S = 60.0


def stuck_in_c(index: int, job: Job, errors: str) -> JobResult:
    """Run the job; a job named with a path ending in ``.stuck`` whose file does not exist yet
    creates it, then stays :data:`STUCK_S` in one C call that no signal cuts short and that
    holds no GIL (a second ``pthread_mutex_timedlock`` of a mutex this thread holds), as a long
    hull, kernel or LP does: Python can run no signal handler in this thread meanwhile. Run
    again, the job runs at once (glibc only)."""
    import ctypes
    import time
    from pathlib import Path

    if str(job.name).endswith(".stuck") and not Path(str(job.name)).exists():
        Path(str(job.name)).touch()

        class Timespec(ctypes.Structure):
            _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        mutex = ctypes.create_string_buffer(64)  # zeroed: PTHREAD_MUTEX_INITIALIZER in glibc
        assert libc.pthread_mutex_lock(mutex) == 0
        deadline = Timespec(int(time.time() + STUCK_S), 0)  # CLOCK_REALTIME, as it wants
        libc.pthread_mutex_timedlock(mutex, ctypes.byref(deadline))  # ETIMEDOUT, at the deadline
        libc.pthread_mutex_unlock(mutex)
    return run_job(index, job, errors)


def kept_in_a_thread(size: int = 160 << 20, block: int = 8 << 20) -> tuple[int, int]:
    """Bytes of heap glibc's malloc holds for a new thread that has written ``size`` bytes in
    blocks of ``block`` and then freed them, and the bytes it held with the blocks in use
    (``mallinfo2().arena``, less what it was before): the thread's own arena, whose 64 MiB
    heaps glibc unmaps as each empties unless told to keep them. (-1, -1) where the C library
    has no ``mallinfo2``."""
    import ctypes
    import threading

    libc = _libc_with_mallinfo2()
    if libc is None:
        return -1, -1
    box: list[int] = []

    def work() -> None:
        before = int(libc.mallinfo2().arena)
        blocks = [libc.malloc(block) for _ in range(size // block)]
        for b in blocks:
            ctypes.memset(b, 1, block)
        box.append(int(libc.mallinfo2().arena) - before)
        for b in reversed(blocks):
            libc.free(b)
        box.append(int(libc.mallinfo2().arena) - before)

    t = threading.Thread(target=work)
    t.start()
    t.join()
    return box[1], box[0]
