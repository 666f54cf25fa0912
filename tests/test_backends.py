"""Every installed backend x every shared problem (tests/problems.py), plus the registry."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from icr_opt import backends
from icr_opt.backends import (
    STATUS,
    BackendError,
    BackendNotFound,
    LinearProgram,
    ProblemError,
    SecondOrderConeProgram,
    SOCone,
    Solution,
    Status,
    available,
    get_backend,
    kinds,
    solve,
)

try:
    from problems import CASES, Case
except ImportError:  # tests/ is a package
    from tests.problems import CASES, Case

ROOT = Path(__file__).resolve().parents[1]

# Per-backend tolerances, relative to (1 + scale): "obj" on the objective, "x" on a unique
# optimum, "feas" on the worst constraint violation. Interior-point and simplex/active-set
# solvers are tight; first-order (ADMM) methods are not: OSQP's default eps is 1e-3 and SCS's
# 1e-4. cvxpy polishes OSQP answers, but we do not rely on that.
_EXACT = {"obj": 1e-7, "x": 1e-6, "feas": 1e-7}
_OSQP = {"obj": 1e-3, "x": 1e-2, "feas": 1e-2}
_SCS = {"obj": 1e-4, "x": 1e-3, "feas": 1e-3}
TOLERANCES: dict[str, dict[str, float]] = {
    "highs": _EXACT,
    "clarabel": _EXACT,
    "daqp": _EXACT,
    "osqp": _OSQP,
    "cvxpy:CLARABEL": _EXACT,
    "cvxpy:SCS": _SCS,
    "cvxpy:SCIPY": _EXACT,
    "cvxpy:HIGHS": _EXACT,
    "cvxpy:OSQP": _OSQP,
    "cvxpy:DAQP": _EXACT,
    "qpsolvers:clarabel": _EXACT,
    "qpsolvers:daqp": _EXACT,
    "qpsolvers:highs": _EXACT,
    "qpsolvers:osqp": _OSQP,
    "qpsolvers:scs": _SCS,
}
#: For a backend installed later and not listed above.
DEFAULT_TOLERANCE = {"obj": 1e-6, "x": 1e-5, "feas": 1e-6}

# Wrong answers at default settings, recorded rather than hidden. Strict xfail: when one starts
# passing the test fails, so the entry gets removed.
_QPSOLVERS_NO_REASON = (
    "qpsolvers only reports found=False, not why; the backend maps that to 'error' rather "
    "than guess between infeasible, unbounded and an iteration limit"
)
KNOWN_FAILURES: dict[tuple[str, str], str] = {
    # qpsolvers' Solution carries no status: every non-optimal answer comes back as "error",
    # although the underlying solver certified infeasibility / unboundedness (its own warning
    # says so). Use the direct backend (clarabel, osqp, daqp, highs) when the reason matters.
    ("qpsolvers:clarabel", "lp_infeasible"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:clarabel", "lp_unbounded"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:daqp", "lp_infeasible"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:daqp", "lp_unbounded"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:highs", "lp_infeasible"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:highs", "lp_unbounded"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:osqp", "lp_infeasible"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:osqp", "lp_unbounded"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:scs", "lp_infeasible"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:scs", "lp_unbounded"): _QPSOLVERS_NO_REASON,
    # No constraint rows at all: qpsolvers' osqp, daqp and highs come back found=False, as above.
    ("qpsolvers:daqp", "lp_free"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:highs", "lp_free"): _QPSOLVERS_NO_REASON,
    ("qpsolvers:osqp", "lp_free"): _QPSOLVERS_NO_REASON,
    # ... while for clarabel and scs qpsolvers skips the solver ("QP is unconstrained: solving
    # with SciPy's LSQR") and raises its own ProblemError "problem is unbounded below", which the
    # backend re-raises as BackendError (it does not parse exception messages into statuses).
    ("qpsolvers:clarabel", "lp_free"): "qpsolvers raises ProblemError on an unconstrained LP",
    ("qpsolvers:scs", "lp_free"): "qpsolvers raises ProblemError on an unconstrained LP",
    # cvxpy will not hand a problem without constraints to SCS ("The solver SCS cannot solve
    # this problem", a SolverError), so the backend raises BackendError.
    ("cvxpy:SCS", "lp_free"): "cvxpy refuses SCS for a problem with no constraints",
}


def _matrix_cases() -> list[tuple[str, str]]:
    return [
        (name, case) for name in available() for case, c in CASES.items() if c.kind in kinds(name)
    ]


def _violation(problem: LinearProgram, x: np.ndarray) -> float:
    """Worst constraint violation at x (0 when feasible)."""
    parts = [np.zeros(1), problem.lower - x, x - problem.upper]
    if problem.A_ub is not None:
        parts.append(problem.A_ub @ x - problem.b_ub)
    if problem.A_eq is not None:
        parts.append(np.abs(problem.A_eq @ x - problem.b_eq))
    if isinstance(problem, SecondOrderConeProgram):
        for cone in problem.cones:
            parts.append(np.atleast_1d(np.linalg.norm(cone.F @ x + cone.g) - (cone.h @ x + cone.d)))
    return float(np.max(np.concatenate([np.ravel(p) for p in parts])))


@pytest.mark.filterwarnings("ignore")  # solvers warn on the infeasible / unbounded cases
@pytest.mark.parametrize(("backend", "case_name"), _matrix_cases())
def test_backend_agrees(backend: str, case_name: str, request: pytest.FixtureRequest) -> None:
    reason = KNOWN_FAILURES.get((backend, case_name))
    if reason is not None:
        request.applymarker(pytest.mark.xfail(reason=reason, strict=True))
    case: Case = CASES[case_name]
    tol = TOLERANCES.get(backend, DEFAULT_TOLERANCE)
    problem = case.build()
    sol = solve(problem, backend)

    assert isinstance(sol, Solution)
    assert sol.backend == backend
    assert sol.solve_time >= 0.0
    assert sol.status == case.status, f"raw status {sol.raw_status!r}"
    if case.status != "optimal":
        assert not sol.found and sol.x is None and math.isnan(sol.objective)
        return
    assert sol.found and sol.x is not None
    scale = 1.0 + abs(case.objective)
    assert abs(sol.objective - case.objective) <= tol["obj"] * scale
    assert sol.objective == pytest.approx(float(problem.c @ sol.x))
    xmax = float(np.max(np.abs(sol.x)))
    assert _violation(problem, sol.x) <= tol["feas"] * (1.0 + xmax)
    if case.x is not None:
        expected = np.asarray(case.x)
        err = float(np.max(np.abs(sol.x - expected)))
        assert err <= tol["x"] * (1.0 + float(np.max(np.abs(expected))))


def test_known_failures_name_real_cases() -> None:
    for backend, case_name in KNOWN_FAILURES:
        assert case_name in CASES
        assert backend.partition(":")[0] in {
            "highs",
            "clarabel",
            "osqp",
            "daqp",
            "cvxpy",
            "qpsolvers",
        }


# --- registry ---------------------------------------------------------------------------------


def test_import_does_not_load_solvers() -> None:
    code = (
        "import icr_opt.backends, sys; "
        "bad = [m for m in ('cvxpy', 'qpsolvers', 'osqp', 'clarabel', 'daqp') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=60)


def test_defaults_dispatch_on_kind() -> None:
    assert solve(CASES["lp_unique"].build()).backend == backends.DEFAULT_LP == "highs"
    assert solve(CASES["socp_norm"].build()).backend == backends.DEFAULT_SOCP == "clarabel"


def test_available_and_kinds() -> None:
    names = available()
    assert {"highs", "clarabel"} <= set(names)
    assert set(available("lp")) == set(names)
    assert set(available("socp")) <= set(names)
    assert "clarabel" in available("socp") and "highs" not in available("socp")
    assert kinds("clarabel") == ("lp", "socp")
    assert kinds("highs") == ("lp",)
    for name in names:
        assert get_backend(name).name == name
    with pytest.raises(ProblemError):
        available("qp")


@pytest.mark.parametrize("name", ["nope", "cvxpy:NOPE", "qpsolvers:nope", "cvxpy"])
def test_unknown_backend_lists_installed(name: str) -> None:
    with pytest.raises(BackendNotFound) as info:
        solve(CASES["lp_unique"].build(), name)
    for installed in available():
        assert installed in str(info.value)


def test_missing_backend_names_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    real = backends._has
    monkeypatch.setattr(backends, "_has", lambda pkg: pkg != "daqp" and real(pkg))
    with pytest.raises(BackendNotFound, match=r"icr_opt\[fast\]"):
        get_backend("daqp")
    assert "daqp" not in available()


@pytest.mark.parametrize("name", [n for n in available() if "socp" not in kinds(n)])
def test_lp_only_backend_rejects_socp(name: str) -> None:
    with pytest.raises(ProblemError):
        solve(CASES["socp_norm"].build(), name)


def test_socp_without_cones_is_an_lp() -> None:
    problem = SecondOrderConeProgram(c=[1.0], lb=[2.0])
    sol = solve(problem, "highs")
    assert sol.found and sol.objective == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("highs", {"maxiter": 1}),
        ("clarabel", {"max_iter": 1}),
        ("osqp", {"max_iter": 1}),
        ("daqp", {"iter_limit": 1}),
    ],
)
def test_options_pass_through_iteration_limit(name: str, options: dict[str, int]) -> None:
    if name not in available():
        pytest.skip(f"{name} not installed")
    sol = solve(CASES["lp_unique"].build(), name, **options)
    assert sol.status == "max_iter" and sol.x is None


@pytest.mark.parametrize("name", ["clarabel", "osqp", "daqp"])
def test_bad_option_is_backend_error(name: str) -> None:
    if name not in available():
        pytest.skip(f"{name} not installed")
    with pytest.raises(BackendError):
        solve(CASES["lp_unique"].build(), name, no_such_option=1)


# --- containers -------------------------------------------------------------------------------


def test_status_set() -> None:
    assert STATUS == {
        "optimal",
        "infeasible",
        "unbounded",
        "max_iter",
        "time_limit",
        "inaccurate",
        "error",
    }
    assert {s for s in Status if s.answered} == {"optimal", "infeasible", "unbounded"}
    assert Status.OPTIMAL == "optimal"
    assert Solution(status="infeasible").found is False
    with pytest.raises(ProblemError):
        Solution(status="solved")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"c": [1.0, np.nan]},
        {"c": []},
        {"c": [1.0, 1.0], "A_ub": [[1.0, 1.0, 1.0]], "b_ub": [1.0]},
        {"c": [1.0, 1.0], "A_ub": [[1.0, 1.0]], "b_ub": [1.0, 2.0]},
        {"c": [1.0, 1.0], "A_ub": [[1.0, 1.0]]},
        {"c": [1.0, 1.0], "A_eq": [[1.0, np.inf]], "b_eq": [1.0]},
        {"c": [1.0, 1.0], "lb": [0.0, 2.0], "ub": [1.0, 1.0]},
        {"c": [1.0, 1.0], "lb": [np.inf, 0.0]},
        {"c": [1.0, 1.0], "ub": [1.0]},
    ],
)
def test_malformed_lp_is_problem_error(kwargs: dict[str, object]) -> None:
    with pytest.raises(ProblemError):
        LinearProgram(**kwargs)  # type: ignore[arg-type]


def test_malformed_cone_is_problem_error() -> None:
    with pytest.raises(ProblemError):
        SecondOrderConeProgram(c=[1.0, 0.0], cones=[SOCone(F=[[1.0]], g=[0.0], h=[1.0, 0.0])])
    with pytest.raises(ProblemError):
        SecondOrderConeProgram(c=[1.0], cones=["not a cone"])  # type: ignore[list-item]


def test_lp_normalises_fields() -> None:
    lp = LinearProgram(c=[1, 2], A_ub=[[1, 1]], b_ub=[1], lb=0.0)
    assert lp.n == 2
    assert lp.c.dtype == float and lp.A_ub is not None and lp.A_ub.shape == (1, 2)
    assert np.array_equal(lp.lower, [0.0, 0.0]) and np.all(np.isinf(lp.upper))


def test_installed_packages_are_remembered_and_missing_ones_looked_for_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # compute_regions checks its backend on every call; find_spec searches the path for a
    # package not yet imported (about 80 us), so a found package is remembered
    import importlib.util

    calls: list[str] = []
    real = importlib.util.find_spec

    def spy(name: str, *args: object) -> object:
        calls.append(name)
        return real(name, *args)

    monkeypatch.setattr(backends, "find_spec", spy)
    monkeypatch.setattr(backends, "_FOUND", set())
    assert backends._has("numpy") and backends._has("numpy")  # imported: no search at all
    assert not backends._has("no_such_package_xyz") and not backends._has("no_such_package_xyz")
    assert calls.count("no_such_package_xyz") == 2  # a missing package is looked for again
    assert "numpy" not in calls
