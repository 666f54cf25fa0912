"""Solver faults (issue 7, part 3): a backend that raises, returns a failed or inaccurate status,
or runs past its time limit is reported, never read as infeasible; a fallback backend repairs it.

The fakes replace ``icr_opt.backends.highs_.solve_lp`` (the registry looks the function up on
every call), so region growth goes through the real registry, validation and statistics. The
region checks use the RedCup_5k ``exact`` point-contact reference vector (icrcpp profile).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from conftest import reference_surface, reference_vectors, requires_reference

from icr_opt.backends import (
    BackendError,
    BackendNotFound,
    LinearProgram,
    ProblemError,
    Solution,
    Status,
    available,
    highs_,
    solve,
    try_solve,
)
from icr_opt.exceptions import InputError
from icr_opt.regions import compute_regions

REAL_HIGHS = highs_.solve_lp


def _unique_lp() -> LinearProgram:
    return LinearProgram(
        c=[-1.0, -2.0], A_ub=[[1.0, 1.0], [1.0, 3.0]], b_ub=[4.0, 6.0], lb=[0.0, 0.0]
    )


def _slow_lp() -> LinearProgram:
    # dense 400 x 120: every backend here needs well over 1 ms for it
    rng = np.random.default_rng(0)
    A = rng.normal(size=(400, 120))
    return LinearProgram(c=-rng.random(120), A_ub=A, b_ub=rng.random(400) + 1.0, lb=-10, ub=10)


def _raising(problem: LinearProgram, **kwargs: Any) -> Solution:
    raise RuntimeError("solver segfaulted (simulated)")


def _wrapped_raising(problem: LinearProgram, **kwargs: Any) -> Solution:
    try:
        raise ZeroDivisionError("pivot 0")
    except ZeroDivisionError as exc:
        raise BackendError("highs failed: pivot 0") from exc


def _status(status: str):
    def fake(problem: LinearProgram, **kwargs: Any) -> Solution:
        return Solution(status=status, backend="highs", raw_status=f"fake {status}")

    return fake


def _sleeping(seconds: float):
    def fake(problem: LinearProgram, **kwargs: Any) -> Solution:
        time.sleep(seconds)
        return REAL_HIGHS(problem, **kwargs)

    return fake


# --- the backend layer ------------------------------------------------------------------------


@pytest.mark.parametrize("fake", [_raising, _wrapped_raising])
def test_raising_backend_is_an_error_solution(monkeypatch: pytest.MonkeyPatch, fake) -> None:
    monkeypatch.setattr(highs_, "solve_lp", fake)
    sol = try_solve(_unique_lp(), "highs")
    assert sol.status is Status.ERROR and not sol.status.answered
    assert sol.backend == "highs" and sol.x is None and np.isnan(sol.objective)
    assert sol.raw_status.startswith("raised ")
    assert ("RuntimeError" if fake is _raising else "ZeroDivisionError") in sol.raw_status
    with pytest.raises((RuntimeError, BackendError)):  # solve() itself still raises
        solve(_unique_lp(), "highs")


def test_try_solve_still_rejects_caller_mistakes() -> None:
    with pytest.raises(BackendNotFound):
        try_solve(_unique_lp(), "no-such-solver")
    with pytest.raises(ProblemError):
        try_solve(_unique_lp(), "highs", time_limit=-1.0)
    with pytest.raises(ProblemError):
        try_solve(_unique_lp(), "highs", time_limit="soon")
    assert try_solve(_unique_lp(), "highs", time_limit=float("inf")).found


@pytest.mark.parametrize("name", ["highs", "clarabel", "osqp"])
def test_native_time_limit(name: str) -> None:
    if name not in available():
        pytest.skip(f"{name} not installed")
    sol = solve(_slow_lp(), name, time_limit=1e-3)
    assert sol.status is Status.TIME_LIMIT and sol.x is None
    # the solver's own limit stopped it: its raw status, not the registry's after-the-fact note
    assert not sol.raw_status.startswith("returned"), sol.raw_status


def test_time_limit_without_native_support_is_checked_after() -> None:
    if "daqp" not in available():
        pytest.skip("daqp not installed")
    sol = solve(_slow_lp(), "daqp", time_limit=1e-4)
    assert sol.status is Status.TIME_LIMIT and sol.x is None
    assert sol.raw_status.startswith("returned optimal") and "time_limit" in sol.raw_status


def test_sleeping_backend_reports_time_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(highs_, "solve_lp", _sleeping(0.05))
    late = solve(_unique_lp(), "highs", time_limit=0.01)
    assert late.status == "time_limit" and late.solve_time >= 0.05
    assert solve(_unique_lp(), "highs", time_limit=5.0).found  # in time: the answer stands
    assert solve(_unique_lp(), "highs").found  # no limit given: none applied


def _modules() -> list[Any]:
    import importlib

    out = []
    for mod in ("highs_", "clarabel_", "osqp_", "daqp_", "cvxpy_", "qpsolvers_"):
        try:
            out.append(importlib.import_module(f"icr_opt.backends.{mod}"))
        except ImportError:  # pragma: no cover - an optional solver is missing
            pass
    return out


@pytest.mark.parametrize("module", _modules(), ids=lambda m: m.__name__.rsplit(".", 1)[1])
def test_inaccurate_and_limit_statuses_are_never_infeasible(module: Any) -> None:
    for key, status in module.STATUS_MAP.items():
        text = str(key).lower()
        if "inaccurate" in text or "almost" in text:
            assert status is Status.INACCURATE, key
        if "time" in text:
            assert status is Status.TIME_LIMIT, key
        if status is Status.INFEASIBLE:
            assert "inaccurate" not in text and "almost" not in text, key
    assert callable(module.time_limit_options)


# --- region growth ----------------------------------------------------------------------------


def _vector(inclusion: str) -> dict:
    return next(
        v
        for v in reference_vectors()
        if v["model"] == "RedCup_5k" and v["patch_radius"] == 0 and v["inclusion"] == inclusion
    )


def _grow(**kw: Any):
    v = _vector("exact")
    kw.setdefault("solver", "highs")  # the backend the fakes replace (the default may be daqp)
    kw.setdefault("certify", False)  # every LP to the (faked) solver, none to the certificates
    return compute_regions(
        reference_surface("RedCup_5k"),
        v["centers"],
        mu=v["mu"],
        cone_edges=v["cone_edges"],
        tws_radius=v["tws_radius"],
        inclusion="exact",
        **kw,
    )


def _lists(res) -> list[list[int]]:
    return [r.tolist() for r in res.regions]


def _total(res, key: str) -> int:
    return sum(getattr(s, key) for s in res.stats)


def _statuses(res) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in res.stats:
        for k, n in s.by_status.items():
            out[k] = out.get(k, 0) + n
    return out


def _conservative(res) -> None:
    """Every fault counted as unsolved and not filled: simple ⊆ result ⊆ exact."""
    simple, exact = _vector("simple")["regions"], _vector("exact")["regions"]
    for got, lo, hi in zip(_lists(res), simple, exact, strict=True):
        assert set(lo) <= set(got) <= set(hi)


FAULTS = {
    "raises": _raising,
    "error": _status("error"),
    "max_iter": _status("max_iter"),
    "inaccurate": _status("inaccurate"),
}


@requires_reference
def test_reference_case_solves_lps() -> None:
    res = _grow()
    assert _lists(res) == _vector("exact")["regions"]
    assert _total(res, "solved") > 0 and _total(res, "unsolved") == 0
    assert _total(res, "fallback") == 0


@requires_reference
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_is_reported_not_infeasible(monkeypatch: pytest.MonkeyPatch, fault: str) -> None:
    monkeypatch.setattr(highs_, "solve_lp", FAULTS[fault])
    res = _grow()  # never raises
    want = "error" if fault == "raises" else fault
    solved = _total(res, "solved")
    assert solved > 0
    assert _statuses(res) == {want: solved}  # nothing was read as infeasible (or feasible)
    assert _total(res, "unsolved") == solved and _total(res, "feasible") == 0
    _conservative(res)
    assert _lists(res) != _vector("exact")["regions"]  # the LPs did matter in this case
    doc = res.to_json()
    assert sum(s["unsolved"] for s in doc["inclusion_stats"]) == solved


@requires_reference
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fallback_gives_the_reference_regions(monkeypatch: pytest.MonkeyPatch, fault: str) -> None:
    monkeypatch.setattr(highs_, "solve_lp", FAULTS[fault])
    res = _grow(fallback_solver="clarabel", parallel=False)
    assert _lists(res) == _vector("exact")["regions"]
    retried = _total(res, "fallback")
    assert retried > 0 and _total(res, "unsolved") == 0
    assert _total(res, "solved") == 2 * retried  # each problem: the primary, then the fallback
    st = _statuses(res)
    assert st.get("error" if fault == "raises" else fault) == retried
    assert st.get("fallback:optimal", 0) + st.get("fallback:infeasible", 0) == retried
    doc = res.to_json()
    assert doc["parameters"]["fallback_solver"] == "clarabel"
    assert sum(s["fallback"] for s in doc["inclusion_stats"]) == retried


@requires_reference
def test_sleeping_backend_in_region_growth(monkeypatch: pytest.MonkeyPatch) -> None:
    import clarabel  # noqa: F401 - imported before the clock starts on the fallback

    # generous numbers: the fallback must answer within the same limit on a busy machine
    monkeypatch.setattr(highs_, "solve_lp", _sleeping(0.12))
    late = _grow(solver_opts={"time_limit": 0.1})
    solved = _total(late, "solved")
    assert _statuses(late) == {"time_limit": solved} and _total(late, "unsolved") == solved
    _conservative(late)
    fixed = _grow(solver_opts={"time_limit": 0.1}, fallback_solver="clarabel")
    assert _lists(fixed) == _vector("exact")["regions"]
    retried = _total(fixed, "fallback")
    assert _total(fixed, "unsolved") == 0 and _statuses(fixed)["time_limit"] == retried > 0


@requires_reference
def test_fallback_does_not_run_when_the_primary_answers(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []

    def spy(problem: LinearProgram, **kwargs: Any) -> Solution:
        calls.append(1)
        return REAL_HIGHS(problem, **kwargs)

    from icr_opt.backends import clarabel_

    monkeypatch.setattr(clarabel_, "solve_lp", spy)
    res = _grow(fallback_solver="clarabel")
    assert _lists(res) == _vector("exact")["regions"] and not calls
    assert _total(res, "fallback") == 0


@requires_reference
def test_fallback_solver_is_checked_before_work() -> None:
    v = _vector("exact")
    s = reference_surface("RedCup_5k")
    kw = dict(mu=v["mu"], cone_edges=v["cone_edges"], tws_radius=v["tws_radius"])
    with pytest.raises(BackendNotFound):
        compute_regions(s, v["centers"], inclusion="exact", fallback_solver="nope", **kw)
    if "highs" in available() and "clarabel" in available():
        with pytest.raises(InputError, match="fallback"):
            compute_regions(s, v["centers"], inclusion="coulomb", fallback_solver="highs", **kw)
    # the simple test solves nothing, so a fallback is ignored (and not recorded)
    res = compute_regions(s, v["centers"], fallback_solver="clarabel", **kw)
    assert "fallback_solver" not in res.to_json()["parameters"]


def test_family_backends_name_their_solvers_time_limit() -> None:
    from icr_opt.backends import cvxpy_, daqp_, qpsolvers_

    assert cvxpy_.time_limit_options(2.0, "CLARABEL") == {"time_limit": 2.0}
    assert cvxpy_.time_limit_options(2.0, "SCS") == {"time_limit_secs": 2.0}
    assert cvxpy_.time_limit_options(2.0, "SCIPY") == {"scipy_options": {"time_limit": 2.0}}
    assert cvxpy_.time_limit_options(2.0, "DAQP") == {}
    assert qpsolvers_.time_limit_options(2.0, "highs") == {"time_limit": 2.0}
    assert qpsolvers_.time_limit_options(2.0, "scs") == {"time_limit_secs": 2.0}
    assert daqp_.time_limit_options(2.0) == {}


def test_time_limit_reaches_a_family_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    if "qpsolvers:highs" not in available():
        pytest.skip("qpsolvers:highs not installed")
    import qpsolvers

    seen: dict[str, Any] = {}
    real = qpsolvers.solve_problem

    def spy(problem: Any, solver: str, **kwargs: Any) -> Any:
        seen.update(kwargs)
        return real(problem, solver=solver, **kwargs)

    monkeypatch.setattr(qpsolvers, "solve_problem", spy)
    sol = solve(_unique_lp(), "qpsolvers:highs", time_limit=30.0)
    assert sol.found and seen.get("time_limit") == 30.0
