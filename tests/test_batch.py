"""icr_opt.batch.compute_many: results as serial compute_regions, in input order; errors; Ctrl-C.

Small jobs on the RedCup_5k reference model (point contacts, icrcpp profile), so the pool's
start-up dominates: these tests check behaviour, not speed (benchmarks/batch.py measures that).
"""

from __future__ import annotations

import multiprocessing as mp
import os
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
