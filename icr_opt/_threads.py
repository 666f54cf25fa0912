"""The threads that grow the fingers in parallel: one persistent pool, one CPU per worker.

Why not a fresh :class:`~concurrent.futures.ThreadPoolExecutor` per call: on Linux the scheduler
places a woken thread next to the thread that woke it, so right after the single-threaded hull
both workers often start on the same CPU and share it until the periodic load balancer moves
one, a scheduler tick later (4 ms here). Measured on the 2-core CI machine, four 9.5 ms
compiled tasks after a qhull call took 19.4-27 ms (median 27) on fresh or plain pooled
threads, and 19.3-19.7 ms (median 19.4) when each worker first moves itself onto its own CPU.

So each worker of the pool has a slot, and for the length of a task it is bound to the slot's
CPU among those the process may use (``os.sched_setaffinity`` of the calling thread), then
released to all of them again: an idle worker is never pinned, and a task that cannot be bound
(another platform, a changed CPU set) simply runs where the scheduler puts it. The pool is
created on first use and dropped in a forked child, whose copy of it has no threads.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_size = 0
_slots = threading.local()
_next_slot = [0]


def usable_cpus() -> int:
    """How many CPUs this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        try:
            return max(len(os.sched_getaffinity(0)), 1)
        except OSError:  # pragma: no cover - the mask is unreadable
            pass
    return os.cpu_count() or 1


def _take_slot() -> None:
    with _lock:
        _slots.slot = _next_slot[0]
        _next_slot[0] += 1


def _bound(fn: Callable[[Any], T]) -> Callable[[Any], T]:
    """``fn`` run with the worker bound to its slot's CPU (where the OS allows it)."""
    if not hasattr(os, "sched_setaffinity"):
        return fn

    def run(x: Any) -> T:
        try:
            cpus = sorted(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {cpus[getattr(_slots, "slot", 0) % len(cpus)]})
        except (OSError, ValueError):  # not allowed, or the set changed: run unbound
            cpus = []
        try:
            return fn(x)
        finally:
            if cpus:
                try:
                    os.sched_setaffinity(0, cpus)
                except OSError:  # pragma: no cover - the set shrank meanwhile
                    pass

    return run


def _get_pool(workers: int) -> ThreadPoolExecutor:
    """The shared pool, with at least ``workers`` threads (created or replaced as needed)."""
    global _pool, _size
    with _lock:
        if _pool is None or _size < workers:
            old, _pool, _size = _pool, None, 0
            if old is not None:
                old.shutdown(wait=False)
            _pool = ThreadPoolExecutor(
                max_workers=workers, thread_name_prefix="icr_opt", initializer=_take_slot
            )
            _size = workers
            _next_slot[0] = 0
        return _pool


def thread_map(fn: Callable[[Any], T], items: Iterable[Any], workers: int) -> list[T]:
    """``[fn(x) for x in items]`` on up to ``workers`` threads of the shared pool (at least
    ``workers`` threads, created on first use and grown when a call asks for more)."""
    return list(_get_pool(workers).map(_bound(fn), items))


def submit(fn: Callable[[Any], T], arg: Any) -> Future[T]:
    """``fn(arg)`` on a worker of the shared pool (bound to its CPU while it runs), for work
    that overlaps the caller's own; the pool has at least :func:`usable_cpus` threads."""
    return _get_pool(max(usable_cpus(), 2)).submit(_bound(fn), arg)


def _forget_in_child() -> None:
    global _pool, _size, _lock
    _pool, _size, _lock = None, 0, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)
