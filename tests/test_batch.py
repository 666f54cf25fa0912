"""icr_opt.batch.compute_many: results as serial compute_regions, in input order; errors; Ctrl-C.

Small jobs on the RedCup_5k reference model (point contacts, icrcpp profile), so the pool's
start-up dominates: these tests check behaviour, not speed (benchmarks/batch.py measures that).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time

import pytest
from conftest import DATA, reference_surface, reference_vectors, requires_reference

from icr_opt.batch import Job, compute_many
from icr_opt.exceptions import InputError, NotForceClosure
from icr_opt.regions import compute_regions

pytestmark = requires_reference


def _vector() -> dict:
    return next(
        v
        for v in reference_vectors()
        if v["model"] == "RedCup_5k" and v["patch_radius"] == 0 and v["inclusion"] == "simple"
    )


def _common() -> dict:
    v = _vector()
    return dict(mu=v["mu"], cone_edges=v["cone_edges"], tws_radius=v["tws_radius"])


PATH = str(DATA / "RedCup_5k.obj")


def _jobs() -> list[dict]:
    c = _vector()["centers"]
    return [
        {"surface": PATH, "centers": c, "conventions": "icrcpp", "inclusion": "exact"},
        {"surface": PATH, "centers": c[::-1], "conventions": "icrcpp"},
        Job(PATH, tuple(c), {"alpha": 0.3, "tws_radius": None}, conventions="icrcpp"),
    ]


def _serial(job: dict | Job) -> list[list[int]]:
    j = Job.of(job, _common())
    res = compute_regions(
        reference_surface("RedCup_5k"), list(j.centers), **{**j.params, "parallel": False}
    )
    return [r.tolist() for r in res.regions]


def _strip(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in ("timings", "inclusion_stats")}


@pytest.mark.parametrize("processes", [1, 2])
def test_compute_many_equals_serial(processes: int) -> None:
    jobs = _jobs()
    out = compute_many(jobs, processes=processes, progress=False, **_common())
    assert [r.index for r in out] == [0, 1, 2]  # input order
    for job, res in zip(jobs, out, strict=True):
        assert res.ok and res.document is not None and res.regions is not None
        assert [r.tolist() for r in res.regions] == _serial(job)
        assert res.document["regions"] == _serial(job)
    assert out[0].document["parameters"]["inclusion"] == "exact"
    assert out[1].document["centers"] == _vector()["centers"][::-1]
    # finger order does not matter: the reversed grasp gives the same regions, reversed
    plain = _serial({"surface": PATH, "centers": _vector()["centers"], "conventions": "icrcpp"})
    assert [r.tolist() for r in out[1].regions][::-1] == plain
    assert out[2].document["parameters"]["alpha"] == 0.3


def test_pool_documents_match_in_process() -> None:
    jobs = _jobs()[:2]
    one = compute_many(jobs, processes=1, progress=False, **_common())
    two = compute_many(jobs, processes=2, progress=False, **_common())
    for a, b in zip(one, two, strict=True):
        assert _strip(a.document) == _strip(b.document)


def test_errors_return_or_raise() -> None:
    bad = {"surface": PATH, "centers": [227, 274], "conventions": "icrcpp"}  # two fingers: no FC
    out = compute_many([bad, _jobs()[1]], processes=1, progress=False, errors="return", **_common())
    assert not out[0].ok and out[0].error.startswith("NotForceClosure") and out[0].regions is None
    assert out[1].ok
    with pytest.raises(NotForceClosure):
        compute_many([bad], processes=1, progress=False, **_common())


@pytest.mark.parametrize(
    ("jobs", "kw"),
    [
        ([{"surface": PATH}], {}),
        ([{"centers": [1, 2, 3]}], {}),
        ([{"surface": PATH, "centers": [1, 2, 3], "frobnicate": 1}], {}),
        ([{"surface": PATH, "centers": "abc"}], {}),
        (["not a job"], {}),
        ([{"surface": PATH, "centers": [1, 2, 3]}], {"processes": 0}),
        ([{"surface": PATH, "centers": [1, 2, 3]}], {"errors": "ignore"}),
    ],
)
def test_malformed_jobs_fail_before_work(jobs: list, kw: dict) -> None:
    with pytest.raises(InputError):
        compute_many(jobs, progress=False, **kw)


def test_progress_callback_counts_jobs() -> None:
    seen: list[tuple[int, int]] = []
    compute_many(_jobs()[1:], processes=1, progress=lambda d, t: seen.append((d, t)), **_common())
    assert seen == [(1, 2), (2, 2)]


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to look for workers")
def test_keyboard_interrupt_leaves_no_workers() -> None:
    pids: list[int] = []

    def interrupt(done: int, total: int) -> None:
        pids.extend(p.pid for p in mp.active_children() if p.pid is not None)
        raise KeyboardInterrupt  # as if Ctrl-C arrived while waiting for the pool

    c = _vector()["centers"]
    jobs = [{"surface": PATH, "centers": c, "conventions": "icrcpp", "inclusion": "exact"}] * 6
    with pytest.raises(KeyboardInterrupt):
        compute_many(jobs, processes=2, progress=interrupt, **_common())
    assert pids, "no worker was running"
    deadline = time.monotonic() + 10
    while not all(_gone(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(_gone(p) for p in pids), pids
    assert not [p for p in mp.active_children() if p.pid in pids]


# -- failures of any kind, workers that die, executors (issue 25) ------------------------------


def test_errors_return_any_exception() -> None:
    c = _vector()["centers"]
    good = {"surface": PATH, "centers": c, "conventions": "icrcpp"}
    jobs = [
        {**good, "task": "not a task"},  # not an ICRError inside compute_regions
        {**good, "inclusion": "exact", "solver_opts": 5},
        good,
        {**good, "surface": str(DATA / "missing.obj")},
    ]
    out = compute_many(jobs, processes=1, progress=False, errors="return", **_common())
    assert [r.index for r in out] == [0, 1, 2, 3]
    assert not out[0].ok and not out[1].ok and out[2].ok and not out[3].ok
    assert out[3].error_type == "MeshError"
    assert all(r.error and r.regions is None for r in (out[0], out[1], out[3]))
    assert [r.tolist() for r in out[2].regions] == _serial(good)


@pytest.mark.parametrize(
    ("bad", "needle"),
    [(1.5, "not an integer"), (True, "not a vertex index"), (10**6, "out of range"), ("7", "not")],
)
def test_bad_centres_are_job_errors_never_rounded(bad: object, needle: str) -> None:
    c = list(_vector()["centers"])
    job = {"surface": PATH, "centers": [bad, *c[1:]], "conventions": "icrcpp"}
    assert Job.of(job).centers[0] is bad  # kept as given
    good = {"surface": PATH, "centers": c, "conventions": "icrcpp"}
    out = compute_many([job, good], processes=1, progress=False, errors="return", **_common())
    assert out[0].error_type == "InputError" and needle in out[0].error
    assert out[1].ok
    with pytest.raises(InputError):
        compute_many([job], processes=1, progress=False, **_common())


def test_integral_float_centres_are_indices() -> None:
    c = _vector()["centers"]
    job = {"surface": PATH, "centers": [float(x) for x in c], "conventions": "icrcpp"}
    (res,) = compute_many([job], processes=1, progress=False, **_common())
    assert res.document["centers"] == c


def test_thread_pool_executor_equals_serial() -> None:
    from concurrent.futures import ThreadPoolExecutor

    jobs = _jobs()
    with ThreadPoolExecutor(2) as ex:
        out = compute_many(jobs, executor=ex, progress=False, **_common())
    assert [[r.tolist() for r in res.regions] for res in out] == [_serial(j) for j in jobs]
    with pytest.raises(InputError, match="executor"):
        compute_many(jobs, executor=object(), progress=False, **_common())


def _patch_jobs(n: int, radius: float = 0.002) -> list[dict]:
    c = _vector()["centers"]
    return [
        {"surface": PATH, "centers": c, "conventions": "icrcpp", "patch_radius": radius,
         "alpha": round(0.3 + 0.4 * k / n, 4), "tws_radius": None}
        for k in range(n)
    ]  # fmt: skip


@pytest.mark.skipif(
    not (sys.platform.startswith("linux") and "glibc" in (os.confstr("CS_GNU_LIBC_VERSION") or "")),
    reason="the job is held in glibc's pthread_mutex_timedlock",
)
def test_ctrl_c_stops_a_serial_batch_at_once_while_a_job_is_in_c_code(
    monkeypatch, tmp_path
) -> None:
    """``processes=1`` runs the jobs in a thread while the main thread waits: Ctrl-C (here
    ``interrupt_main``) raises at once, not when the job's C code returns, and the job left
    behind stops at its next bytecode."""
    import _thread
    import threading

    import _batch_faults

    from icr_opt.executors import SerialRunner, job_left_running
    from icr_opt.objects import prototype_grasp

    monkeypatch.setattr(_batch_faults, "STUCK_S", 4.0)
    c = prototype_grasp("cup").tolist()
    jobs = [Job.of({"surface": "builtin:cup", "centers": c, "name": str(tmp_path / f"{k}.stuck")},
                   {"alpha": 0.5}) for k in range(2)]  # fmt: skip
    timer = threading.Timer(0.5, _thread.interrupt_main)
    t = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        list(SerialRunner(_batch_faults.stuck_in_c).run(list(enumerate(jobs)), "raise"))
    assert time.monotonic() - t < 2.0
    assert (tmp_path / "0.stuck").exists() and not (tmp_path / "1.stuck").exists()
    left = job_left_running()
    assert left is not None and not left.is_set()
    assert left.wait(30) and job_left_running() is None  # it stopped, never ran the next job
    assert not (tmp_path / "1.stuck").exists()


def test_pool_retries_a_job_whose_worker_was_killed() -> None:
    import signal

    killed: list[int] = []

    def kill_one(done: int, total: int) -> None:
        if not killed:
            pid = next(p.pid for p in mp.active_children() if p.pid is not None)
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    jobs = _patch_jobs(10)
    out = compute_many(jobs, processes=2, progress=kill_one, errors="return", **_common())
    assert killed
    assert all(r.ok for r in out), [r.error for r in out]
    assert [[r.tolist() for r in res.regions] for res in out] == [_serial(j) for j in jobs]
    assert max(r.attempts for r in out) == 2  # charged once, then run alone
    assert all(not r.worker.endswith(f":{killed[0]}") for r in out if r.attempts == 2)


def test_pool_gives_up_on_a_job_that_kills_every_worker() -> None:
    from _batch_faults import die_on_poison

    from icr_opt.exceptions import WorkerLost
    from icr_opt.executors import PoolRunner

    jobs = [Job.of(j, _common()) for j in _patch_jobs(4, 0.0)]
    jobs[1] = Job.of({**_patch_jobs(1, 0.0)[0], "name": "poison"}, _common())
    runner = PoolRunner(2, retries=1, fn=die_on_poison)
    out = sorted(runner.run(list(enumerate(jobs)), "return"), key=lambda r: r.index)
    assert [r.ok for r in out] == [True, False, True, True]
    assert out[1].error_type == "WorkerLost" and out[1].attempts == 2
    assert runner.pools_started >= 2  # a fresh pool after each death
    with pytest.raises(WorkerLost):
        list(PoolRunner(2, retries=0, fn=die_on_poison).run(list(enumerate(jobs)), "raise"))


def test_pool_broken_while_the_caller_holds_a_result_loses_nothing() -> None:
    """A worker that dies while the caller is busy with a result breaks the pool before the
    next job is submitted: the runner starts a fresh pool, it never raises out of the batch."""
    import signal

    from icr_opt.executors import PoolRunner

    jobs = [Job.of(j, _common()) for j in _patch_jobs(8, 0.0)]
    runner = PoolRunner(2, retries=1)
    it = runner.run(list(enumerate(jobs)), "return")
    out = [next(it)]
    pool = runner.pool
    victim = next(iter(pool._processes.values()))
    os.kill(victim.pid, signal.SIGKILL)
    deadline = time.monotonic() + 30
    while not pool._broken and time.monotonic() < deadline:  # the pool has seen the death
        time.sleep(0.01)
    assert pool._broken
    out += list(it)
    out.sort(key=lambda r: r.index)
    assert [r.index for r in out] == list(range(len(jobs)))
    assert all(r.ok for r in out), [r.error for r in out]
    assert [r.document["regions"] for r in out] == [_serial(j) for j in jobs]
    assert runner.pools_started == 2


def test_a_job_may_choose_its_prototype_in_the_worker() -> None:
    """``prototype="auto"`` and ``points`` run in the pool's workers as in this process; two
    ways at once, or a stray ``fingers``, fail that job alone."""
    from icr_opt.batch import Job, compute_many

    cup = {"surface": "builtin:cup"}
    jobs = [
        Job.of({**cup, "prototype": "auto", "fingers": 3}),
        Job.of({**cup, "points": [[0, 40, 50], [0, -40, 50], [40, 0, 20]]}),
        Job.of({**cup, "prototype": "auto", "centers": [1, 2, 3]}),
        Job.of({**cup, "points": "0,40,50;0,-40,50", "fingers": 3}),
    ]
    here = compute_many(jobs[:2], processes=1, progress=False, alpha=0.5)
    pool = compute_many(jobs, processes=2, progress=False, alpha=0.5, errors="return")
    for a, b in zip(here, pool[:2], strict=True):
        assert a.error is None and b.error is None
        assert b.document["centers"] == a.document["centers"]
        assert [r.tolist() for r in b.regions] == [r.tolist() for r in a.regions]
        drop = lambda d: {k: v for k, v in d.items() if k != "seconds"}  # noqa: E731
        assert drop(b.document["prototype_search"]) == drop(a.document["prototype_search"])
    assert pool[2].error.startswith("InputError: give a job's prototype one way")
    assert pool[3].error == "InputError: fingers goes with prototype: auto"


def test_a_worker_searches_a_prototype_once_for_the_jobs_that_share_it(monkeypatch) -> None:
    """Jobs that differ only after the prototype (a grid over radii) share one search."""
    from icr_opt import batch, synthesis
    from icr_opt.batch import Job, run_job

    calls = []
    real = synthesis.prototype
    monkeypatch.setattr(synthesis, "prototype", lambda *a, **k: calls.append(k) or real(*a, **k))
    monkeypatch.setattr(batch, "_SEARCHES", type(batch._SEARCHES)())
    spec = {"surface": "builtin:cup", "prototype": "auto", "fingers": 3, "alpha": 0.5}
    a = run_job(0, Job.of({**spec, "patch_radius": 0.0}))
    b = run_job(1, Job.of({**spec, "patch_radius": 3.0}))
    c = run_job(2, Job.of({**spec, "fingers": 4}))
    assert len(calls) == 2 and a.document["centers"] == b.document["centers"]
    assert len(c.document["centers"]) == 4


def test_a_job_gets_the_checks_of_regions_before_its_work(monkeypatch) -> None:
    """A patch radius larger than the object, or a hull estimated beyond the worker's memory,
    fails the job before qhull takes the memory, in the job's own words (``force``,
    ``max_facets``); ``force`` or a ``max_facets`` of the job's own lets it run."""
    from icr_opt import _safety, batch
    from icr_opt.batch import Job, run_job
    from icr_opt.datasets import load_surface
    from icr_opt.exceptions import HullTooLarge
    from icr_opt.objects import prototype_grasp

    centres = [int(c) for c in prototype_grasp("cup")]
    cup = {"surface": "builtin:cup", "centers": centres, "alpha": 0.5, "patch_radius": 3.0}
    huge = run_job(0, Job.of({**cup, "patch_radius": 1e4}), errors="return")
    assert huge.error.startswith("InputError: patch_radius 10000 is larger than the object")
    assert huge.error.endswith("or force to go on anyway") and "--" not in huge.error
    surf = load_surface("builtin:cup")
    batch._preflight(surf, centres, {"patch_radius": 1e4}, force=True)

    monkeypatch.setattr(_safety, "available_memory", lambda: 1000)  # a worker out of memory
    short = run_job(1, Job.of(cup), errors="return")
    assert short.error.startswith("HullTooLarge: the grasp wrench space")
    assert "max_facets N / force to go on" in short.error
    with pytest.raises(HullTooLarge):
        run_job(1, Job.of(cup))
    for extra in ({"force": True}, {"max_facets": 10**7}):
        ok = run_job(2, Job.of({**cup, **extra}))
        assert ok.error is None and ok.document["parameters"]["force"] == ("force" in extra)
