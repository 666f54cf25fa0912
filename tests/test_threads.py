"""The shared finger pool (:mod:`icr_opt._threads`): order, errors, CPU binding, fork."""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest

from icr_opt import _threads

LINUX_AFFINITY = hasattr(os, "sched_setaffinity") and hasattr(os, "sched_getaffinity")


def test_results_come_back_in_order_from_the_caller_and_a_pool_thread() -> None:
    main = threading.get_ident()
    barrier = threading.Barrier(2, timeout=10)

    def task(x: int) -> tuple[int, int]:
        if x < 2:  # the first two items run at once: one on the caller, one on the pool
            barrier.wait()
        return x * x, threading.get_ident()

    out = _threads.thread_map(task, range(9), workers=2)
    assert [o[0] for o in out] == [x * x for x in range(9)]
    who = {o[1] for o in out}
    assert len(who) == 2 and main in who
    assert _threads.thread_map(task, [5], workers=2) == [(25, main)]  # one item: no thread


def test_an_error_in_a_task_reaches_the_caller_and_the_pool_still_works() -> None:
    def boom(x: int) -> int:
        if x == 2:
            raise ValueError("task 2")
        return x

    with pytest.raises(ValueError, match="task 2"):
        _threads.thread_map(boom, range(4), workers=2)
    assert _threads.thread_map(lambda x: x + 1, range(3), workers=2) == [1, 2, 3]


@pytest.mark.skipif(not LINUX_AFFINITY, reason="needs sched_setaffinity")
def test_before_runs_once_in_the_caller_before_any_item() -> None:
    main = threading.get_ident()
    done: list[int] = []

    def before() -> None:
        assert threading.get_ident() == main and not started
        done.append(1)

    started: list[int] = []

    def task(x: int) -> int:
        assert done == [1]
        started.append(x)
        return x + 1

    assert _threads.thread_map(task, range(6), workers=2, before=before) == list(range(1, 7))
    assert done == [1] and sorted(started) == list(range(6))
    done.clear()
    started.clear()
    assert _threads.thread_map(task, [3], workers=2, before=before) == [4]  # no thread
    assert done == [1]


def test_before_may_order_the_items_and_results_keep_theirs() -> None:
    started: list[int] = []
    lock = threading.Lock()

    def task(x: int) -> int:
        with lock:
            started.append(x)
        time.sleep(0.002)  # the other thread cannot run through the rest meanwhile
        return 10 * x

    out = _threads.thread_map(task, range(5), workers=2, before=lambda: [3, 0, 1, 2, 4])
    assert out == [0, 10, 20, 30, 40]
    assert started[0] in (3, 0) and started.index(3) < started.index(4)
    with pytest.raises(ValueError, match="not an order"):
        _threads.thread_map(task, range(3), workers=2, before=lambda: [0, 0, 1])


def test_a_failing_before_stops_every_item_and_reaches_the_caller() -> None:
    ran: list[int] = []

    def before() -> None:
        raise RuntimeError("set-up failed")

    with pytest.raises(RuntimeError, match="set-up failed"):
        _threads.thread_map(ran.append, range(5), workers=2, before=before)
    assert ran == []
    assert _threads.thread_map(lambda x: 2 * x, range(3), workers=2) == [0, 2, 4]


def test_workers_are_bound_to_distinct_cpus_only_while_they_run() -> None:
    allowed = os.sched_getaffinity(0)
    if len(allowed) < 2:
        pytest.skip("one usable CPU")
    barrier = threading.Barrier(2, timeout=10)

    def where(_: int) -> tuple[frozenset[int], int]:
        mask = frozenset(os.sched_getaffinity(0))
        barrier.wait()  # both tasks run at once, on the caller and on a pool thread
        return mask, threading.get_native_id()

    out = _threads.thread_map(where, range(2), workers=2)
    masks = [m for m, _ in out]
    assert all(len(m) == 1 and m <= allowed for m in masks)
    assert masks[0] != masks[1]  # one CPU each
    # once the map is done, every participant (the caller among them) may run anywhere again
    for _, tid in out:
        assert os.sched_getaffinity(tid) == allowed
    assert os.sched_getaffinity(0) == allowed


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_child_starts_its_own_pool() -> None:
    _threads.thread_map(lambda x: x, range(2), workers=2)  # the parent's pool exists
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: its copy of the pool has no threads, so it must make a new one
        try:
            ok = _threads._pool is None and _threads.thread_map(lambda x: -x, [1, 2], 2) == [-1, -2]
            os.write(w, b"1" if ok else b"0")
        finally:
            os._exit(0)
    os.close(w)
    got = os.read(r, 1)
    os.waitpid(pid, 0)
    assert got == b"1"


def test_the_patch_hull_overlaps_gws_i_only_with_a_force_closure_certificate(monkeypatch) -> None:
    from icr_opt import grasp

    monkeypatch.setattr(_threads, "usable_cpus", lambda: 2)
    rng = np.random.default_rng(0)
    half = rng.normal(size=(14, 6))
    around = np.vstack([half, -half]) + 0.01 * rng.normal(size=(28, 6))  # about the origin
    assert grasp._overlap_hulls(around, True)
    one_side = np.abs(around)  # every wrench in one orthant: the origin is outside
    assert not grasp._overlap_hulls(one_side, True)
    flat = around.copy()
    flat[:, 5] = 0.0  # rank 5
    assert not grasp._overlap_hulls(flat, True)
    assert grasp._overlap_hulls(one_side, False)  # nothing to refuse first: always overlap
    monkeypatch.setattr(_threads, "usable_cpus", lambda: 1)
    assert not grasp._overlap_hulls(around, True)  # one CPU: nothing to gain


def test_unpinned_jobs_in_concurrent_threads_leave_pinning_on() -> None:
    """Batch jobs turn pinning off while they run; overlapping jobs in threads (a thread-pool
    executor) must not leave it off for what follows."""
    both_in = threading.Barrier(2, timeout=10)
    first_out = threading.Event()

    def job(k: int) -> None:
        with _threads.unpinned():
            both_in.wait()
            if k == 0:
                first_out.set()
            else:
                first_out.wait(10)

    threads = [threading.Thread(target=job, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert _threads._unpinned == 0
    if hasattr(os, "sched_setaffinity") and len(os.sched_getaffinity(0)) > 1:
        with _threads.bound_to(0):
            assert len(os.sched_getaffinity(0)) == 1
