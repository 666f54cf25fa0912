"""The threads that grow the fingers in parallel: one persistent pool, one CPU per worker.

Why not a fresh :class:`~concurrent.futures.ThreadPoolExecutor` per call: on Linux the scheduler
places a woken thread next to the thread that woke it, so right after the single-threaded hull
both workers often start on the same CPU and share it until the periodic load balancer moves
one, a scheduler tick later. Binding each worker to its own CPU for the length of a map
removes that wait (``benchmarks.perf``; figures in ``docs/performance.md``).

So a map runs on the caller and ``workers - 1`` threads of a persistent pool, and for the
length of the map participant ``k`` is bound to the ``k``-th CPU the process may use
(``os.sched_setaffinity`` of the calling thread), then released to all of them again: an idle
worker is never pinned, the caller keeps its own mask afterwards, and a participant that cannot
be bound (another platform, a changed CPU set) simply runs where the scheduler puts it. The
caller taking part saves a thread wake-up, which is what made threads lose on point contacts.
The pool is created on first use and dropped in a forked child, whose copy has no threads.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any, TypeVar

T = TypeVar("T")

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_size = 0


def usable_cpus() -> int:
    """How many CPUs this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        try:
            return max(len(os.sched_getaffinity(0)), 1)
        except OSError:  # pragma: no cover - the mask is unreadable
            pass
    return os.cpu_count() or 1


#: How many batch jobs (:mod:`icr_opt.batch`, one worker a core) run inside :func:`unpinned`
#: now: while any does, :func:`bound_to` binds nothing, or every worker would put its patch
#: hull on the same first CPU. A count, so that jobs in concurrent threads cannot leave it set.
_unpinned = 0
_unpinned_lock = threading.Lock()


@contextmanager
def unpinned() -> Iterator[None]:
    """Run the block with :func:`bound_to` a no-op (counted: safe in concurrent threads)."""
    global _unpinned
    with _unpinned_lock:
        _unpinned += 1
    try:
        yield
    finally:
        with _unpinned_lock:
            _unpinned -= 1


@contextmanager
def bound_to(k: int) -> Iterator[None]:
    """Bind the calling thread to the ``k``-th CPU it may use (cyclically) for the block, then
    release it to all of them again; a no-op where the OS has no affinity call or refuses, or
    inside :func:`unpinned`."""
    cpus: list[int] = []
    if not _unpinned and hasattr(os, "sched_setaffinity"):
        try:
            cpus = sorted(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {cpus[k % len(cpus)]})
        except (OSError, ValueError):  # not allowed, or the set changed: run unbound
            cpus = []
    try:
        yield
    finally:
        if cpus:
            try:
                os.sched_setaffinity(0, cpus)
            except OSError:  # pragma: no cover - the set shrank meanwhile
                pass


def _get_pool(workers: int) -> ThreadPoolExecutor:
    """The shared pool, with at least ``workers`` threads (created or replaced as needed)."""
    global _pool, _size
    with _lock:
        if _pool is None or _size < workers:
            old, _pool, _size = _pool, None, 0
            if old is not None:
                old.shutdown(wait=False)
            _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="icr_opt")
            _size = workers
        return _pool


def thread_map(
    fn: Callable[[Any], T],
    items: Iterable[Any],
    workers: int,
    before: Callable[[], Any] | None = None,
) -> list[T]:
    """``[fn(x) for x in items]`` on ``workers`` threads: the caller and ``workers - 1`` threads
    of the shared pool, each bound to its own CPU while it runs and taking the next item when
    it is done with one. The first failing item's exception is raised (after the others have
    stopped); no item starts after a failure.

    ``before()``, when given, runs in the caller once the pool's threads are woken and before
    any item starts (the set-up every item shares: waking a thread takes about as long as a
    small one). It may return the order in which to start the items (a permutation of their
    positions, e.g. the longest first); the results stay in the items' order. If it raises, or
    returns something else than a permutation, no item runs and the error is raised."""
    todo = list(items)
    n = min(workers, len(todo))
    if n <= 1:
        if before is not None:
            before()
        return [fn(x) for x in todo]
    results: list[Any] = [None] * len(todo)
    errors: list[tuple[int, BaseException]] = []
    state = [0]
    lock = threading.Lock()

    ready = threading.Event()
    seq = list(range(len(todo)))  # the order items start in (before() may change it)

    def work(k: int) -> None:
        with bound_to(k):
            ready.wait()
            while True:
                with lock:
                    pos = state[0]
                    state[0] += 1
                    if pos >= len(todo) or errors:
                        return
                i = seq[pos]
                try:
                    results[i] = fn(todo[i])
                except BaseException as e:  # noqa: BLE001 - re-raised in the caller
                    with lock:
                        errors.append((i, e))
                    return

    pool = _get_pool(n - 1)
    futures = [pool.submit(work, k) for k in range(1, n)]
    try:
        order = before() if before is not None else None
        if order is not None:
            got = [int(i) for i in order]
            if sorted(got) != seq:
                raise ValueError(f"not an order of {len(todo)} items: {got}")
            seq[:] = got
    except BaseException as e:  # noqa: BLE001 - re-raised once the threads have stopped
        errors.append((-1, e))
    ready.set()
    work(0)
    for f in futures:
        f.result()
    if errors:
        raise min(errors, key=lambda e: e[0])[1]
    return results


def submit(fn: Callable[[Any], T], arg: Any) -> Future[T]:
    """``fn(arg)`` on a worker of the shared pool, bound to the second usable CPU while it
    runs (the caller's own work goes in :func:`bound_to` ``(0)``), for work that overlaps the
    caller's."""

    def run(x: Any) -> T:
        with bound_to(1):
            return fn(x)

    return _get_pool(1).submit(run, arg)


def _forget_in_child() -> None:
    global _pool, _size, _lock
    _pool, _size, _lock = None, 0, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)
