"""glibc's malloc, set for a process that runs batch jobs one after another (not public).

By default glibc hands freed memory back to the kernel early: an array over 128 KiB is mapped
afresh on each allocation, and the top of the heap is trimmed once 128 KiB of it is free. Its
adaptive thresholds catch up only after tens of large jobs, so a fresh worker faults in every
page of every job's arrays again: about 117,000 minor faults and 0.2 s of system time in 20
RedCup_5k patch jobs (r = 5 mm), against under 8,000 and 0.02 s with the settings here.

:func:`keep_freed_memory` keeps a worker's memory for its next job instead: blocks up to
:data:`MMAP_THRESHOLD` come from the heap, and up to :data:`TRIM_THRESHOLD` of free heap stays
mapped (larger arrays are still mapped and unmapped one by one). A job run in a thread of
its own (``icr-opt batch --processes 1``, :class:`icr_opt.executors.SerialRunner`) takes its
memory from that thread's arena, made of heaps of :data:`TOP_PAD` each, and glibc unmaps a heap
as soon as it is empty, whatever the trim threshold, unless the top pad is a heap's size: so
it is (on the main thread's heap it only keeps that much more after a trim). It changes
nothing under another C library, or where the user has set glibc's own
``MALLOC_MMAP_THRESHOLD_`` or ``MALLOC_TRIM_THRESHOLD_`` (Dask's nanny sets the latter unless
told not to, :data:`icr_opt.executors.WORKER_CONFIG`); a ``MALLOC_TOP_PAD_`` of the user's
keeps their pad.
"""

from __future__ import annotations

import os

__all__ = ["MMAP_THRESHOLD", "TOP_PAD", "TRIM_THRESHOLD", "keep_freed_memory"]

#: Bytes: blocks this size or smaller come from the heap (glibc's ceiling for this setting on
#: 64-bit systems, ``DEFAULT_MMAP_THRESHOLD_MAX``).
MMAP_THRESHOLD = 32 << 20
#: Bytes of free memory at the top of the heap kept mapped for the next job.
TRIM_THRESHOLD = 256 << 20
#: Bytes of free memory kept on top of a heap: that of a thread's arena is unmapped once empty
#: unless this is as large as the heap (``HEAP_MAX_SIZE``, twice glibc's mmap ceiling).
TOP_PAD = 2 * MMAP_THRESHOLD

_M_TRIM_THRESHOLD = -1  # glibc's mallopt parameter numbers (malloc.h)
_M_TOP_PAD = -2
_M_MMAP_THRESHOLD = -3
_ENV = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


def _glibc() -> bool:
    try:
        return os.confstr("CS_GNU_LIBC_VERSION").startswith("glibc")  # type: ignore[union-attr]
    except (AttributeError, ValueError, OSError):  # not a glibc system
        return False


def keep_freed_memory() -> bool:
    """Set this process's malloc to keep freed memory (see the module); True when it did."""
    if any(k in os.environ for k in _ENV) or not _glibc():
        return False
    import ctypes

    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
    except (OSError, AttributeError):  # pragma: no cover - glibc without the usual soname
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    mapped = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)  # all are set, whatever the first says
    trimmed = mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    padded = "MALLOC_TOP_PAD_" in os.environ or mallopt(_M_TOP_PAD, TOP_PAD)
    return bool(mapped and trimmed and padded)
