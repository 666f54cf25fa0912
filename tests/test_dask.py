"""Batches on a real ``distributed.LocalCluster(n_workers=2, processes=True)`` (issue 25).

One cluster, started here, serves every test (its start-up costs seconds). Small jobs: the
RedCup_5k reference grasp with point contacts or 2 mm patches (tens of ms each).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import DATA, reference_surface, reference_vectors, requires_reference

pytest.importorskip("distributed")

from icr_opt.batch import Job, compute_many, iter_results  # noqa: E402
from icr_opt.regions import compute_regions  # noqa: E402

pytestmark = requires_reference

PATH = str(DATA / "RedCup_5k.obj")
ROOT = Path(__file__).resolve().parents[1]


def _centers() -> list[int]:
    return next(v["centers"] for v in reference_vectors() if v["model"] == "RedCup_5k")


COMMON = dict(mu=0.8, cone_edges=6)


def _jobs(n: int, radius: float = 0.002) -> list[dict]:
    return [
        {"surface": PATH, "centers": _centers(), "conventions": "icrcpp", "patch_radius": radius,
         "alpha": round(0.3 + 0.4 * k / n, 4)}
        for k in range(n)
    ]  # fmt: skip


def _serial(job: dict) -> list[list[int]]:
    j = Job.of(job, COMMON)
    res = compute_regions(
        reference_surface("RedCup_5k"), list(j.centers), **{**j.params, "parallel": False}
    )
    return [r.tolist() for r in res.regions]


@pytest.fixture(scope="module")
def client():
    import logging

    import dask
    from distributed import Client, LocalCluster

    config = {
        "distributed.scheduler.allowed-failures": 1,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.deploy.lost-worker-timeout": "1 day",  # as local_cluster: keep restarting
    }
    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=logging.ERROR,
        )  # fmt: skip
        c = Client(cluster)
        yield c
        c.close()
        cluster.close()


def test_regions_equal_serial_and_a_failing_job(client) -> None:
    good = _jobs(3, 0.0)
    no_fc = {"surface": PATH, "centers": _centers()[:2], "conventions": "icrcpp"}
    fraction = {**good[0], "centers": [_centers()[0] + 0.5, *_centers()[1:]]}
    jobs = [good[0], no_fc, good[1], fraction, good[2]]
    out = compute_many(jobs, executor=client, progress=False, errors="return", **COMMON)
    assert [r.index for r in out] == [0, 1, 2, 3, 4]
    assert [r.ok for r in out] == [True, False, True, False, True]
    assert out[1].error_type == "NotForceClosure"
    assert out[3].error_type == "InputError" and "never rounded" in out[3].error
    for k in (0, 2, 4):
        assert out[k].document["regions"] == _serial(jobs[k])
    assert len({r.worker for r in out}) == 2  # both workers took jobs


def test_a_worker_killed_mid_batch_still_gives_every_result(client) -> None:
    jobs = _jobs(16)
    pids = client.run(os.getpid)  # worker address -> pid
    results = []
    killed = None
    for res in iter_results(jobs, client, errors="return", **COMMON):
        results.append(res)
        if killed is None:
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                killed = pids[busy[0]]
                os.kill(killed, signal.SIGKILL)
    assert killed is not None
    assert len(results) == len(jobs) and all(r.ok for r in results), [r.error for r in results]
    results.sort(key=lambda r: r.index)
    assert [r.document["regions"] for r in results] == [_serial(j) for j in jobs]
    client.wait_for_workers(2, timeout=60)  # the nanny restarts it for the next tests


def test_a_job_that_kills_its_workers_is_recorded_as_lost(client) -> None:
    from _batch_faults import die_on_poison

    from icr_opt.executors import DaskRunner

    jobs = [Job.of(j, COMMON) for j in _jobs(3, 0.0)]
    jobs[1] = Job.of({**_jobs(1, 0.0)[0], "name": "poison"}, COMMON)
    out = sorted(DaskRunner(client, fn=die_on_poison).run(list(enumerate(jobs)), "return"),
                 key=lambda r: r.index)  # fmt: skip
    assert [r.ok for r in out] == [True, False, True]
    assert out[1].error_type == "WorkerLost" and "KilledWorker" in out[1].error
    client.wait_for_workers(2, timeout=60)


def _deaths(client, since: float) -> list[set[str]]:
    """The tasks each worker removal since ``since`` charged (those it was processing)."""
    return [
        set(msg["processing-tasks"])
        for t, msg in client.get_events("all")
        if t >= since and isinstance(msg, dict) and msg.get("action") == "remove-worker"
    ]


def test_a_worker_death_charges_only_the_task_it_ran(client) -> None:
    """Small batches too (Dask queues only large ones): one task per worker thread at a time."""
    from _batch_faults import die_on_poison

    from icr_opt.executors import DaskRunner

    since = time.time()
    jobs = [Job.of({**j, "name": "poison" if k == 0 else None}, COMMON)
            for k, j in enumerate(_jobs(4, 0.0))]  # fmt: skip
    out = sorted(DaskRunner(client, fn=die_on_poison).run(list(enumerate(jobs)), "return"),
                 key=lambda r: r.index)  # fmt: skip
    assert [r.ok for r in out] == [False, True, True, True], [r.error for r in out]
    assert out[0].error_type == "WorkerLost"
    deaths = [d for d in _deaths(client, since) if d]
    # the poison alone on its worker the first time; every death charged it
    assert len(deaths) >= 2 and len(deaths[0]) == 1 and all(deaths[0] <= d for d in deaths), deaths
    client.wait_for_workers(2, timeout=60)


def test_a_result_lost_with_its_worker_is_computed_again(client, tmp_path: Path) -> None:
    """A result that finished but died with its worker before it was fetched is redone by Dask
    and waited for, never reported as a failure."""
    from _batch_faults import slow_rerun

    from icr_opt.executors import DaskRunner

    pids = client.run(os.getpid)
    jobs = [Job.of({**j, "name": str(tmp_path / f"job{k}")}, COMMON)
            for k, j in enumerate(_jobs(6, 0.0))]  # fmt: skip
    it = DaskRunner(client, fn=slow_rerun).run(list(enumerate(jobs)), "return")
    out = [next(it)]  # the batch waits here, with the next tasks sent
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until a finished result sits on a worker, unfetched
        where = {k: v for k, v in client.who_has().items() if v and k in client.futures}
        if where:
            break
        time.sleep(0.01)
    assert where
    key, (addr, *_) = next(iter(where.items()))
    os.kill(pids[addr], signal.SIGKILL)
    state = client.futures[key]
    while time.monotonic() < deadline and state.status == "finished":  # the client has heard
        time.sleep(0.01)
    assert state.status in ("lost", "pending"), state.status  # redone, slowly
    out += list(it)
    out.sort(key=lambda r: r.index)
    assert [r.index for r in out] == list(range(len(jobs)))
    assert all(r.ok for r in out), [r.error for r in out]
    client.wait_for_workers(2, timeout=60)


def test_local_cluster_runs_jobs_with_quiet_workers(monkeypatch) -> None:
    """``--dask-local``'s cluster: the regions as serial, workers without Dask's profiler,
    with malloc keeping freed memory (:mod:`icr_opt._malloc`), forked from the warm forkserver
    where there is one."""
    import multiprocessing

    from _batch_faults import forked_warm, kept_after_free, worker_settings

    from icr_opt.executors import local_cluster

    # a nanny writes its variables into this process's environment (the fixture's did)
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    job = _jobs(1, 0.0)[0]
    with local_cluster(1, retries=0) as c:
        (res,) = compute_many([job], executor=c, progress=False, **COMMON)
        assert list(c.run(worker_settings).values()) == [(False, None)]
        (kept,) = c.run(kept_after_free, 16 << 20).values()
        assert kept == -1 or kept >= 16 << 20
        if "forkserver" in multiprocessing.get_all_start_methods() and os.path.isdir("/proc"):
            assert list(c.run(forked_warm).values()) == [("forkserver", True)]
    assert res.document["regions"] == _serial(job)


def _results(folder: Path) -> list[Path]:
    """The result files (pathlib's ``*`` also matches the hidden temporary of a write)."""
    return [p for p in folder.glob("*.json") if not p.name.startswith(".")]


def _batch(jobs_file: Path, out: Path, address: str, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "icr_opt.cli", "batch", str(jobs_file), "--out", str(out),
         "--scheduler", address, *extra],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def test_resume_after_sigkill_runs_only_the_missing_jobs(client, tmp_path: Path) -> None:
    jobs = [{**j, "mu": 0.8, "cone_edges": 6} for j in _jobs(16)]
    jobs_file = tmp_path / "jobs.jsonl"
    jobs_file.write_text("".join(json.dumps(j) + "\n" for j in jobs))
    out = tmp_path / "out"
    results = out / "results"
    address = client.scheduler.address
    proc = _batch(jobs_file, out, address)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if results.is_dir() and _results(results):
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = {p.name: p.stat() for p in _results(results)}
    assert 0 < len(first) < len(jobs), "the kill came too late to test anything"
    for name in first:  # complete, never partial
        assert json.loads((results / name).read_text())["job"]["id"] == name[:-5]
    again = _batch(jobs_file, out, address)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert f"{len(first)} already done" in err and f"{len(jobs) - len(first)} to run" in err
    for name, st in first.items():  # not computed again
        now = (results / name).stat()
        assert (now.st_ino, now.st_mtime_ns) == (st.st_ino, st.st_mtime_ns)
    assert len(_results(results)) == len(jobs)
    assert not list(results.glob(".icr-*")) and not list(out.glob(".icr-*"))
    rows = (out / "summary.csv").read_text().splitlines()
    assert len(rows) == len(jobs) + 1 and all(",ok," in r for r in rows[1:])
    docs = {json.loads(p.read_text())["job"]["source"]: p for p in _results(results)}
    assert json.loads(docs["line 7"].read_text())["regions"] == _serial(jobs[6])
