"""Any solver installed under cvxpy, as backends ``cvxpy:<SOLVER>``: LPs, and SOCPs where cvxpy
declares the solver supports ``SOC`` constraints (:func:`supports_socp`).

The cvxpy problem is rebuilt from the container on every call (no parameter caching): this
backend is for cross-checking and for solvers with no direct backend, not for speed. Keyword
arguments go unchanged into ``cvxpy.Problem.solve`` (``verbose``, ``max_iters``, solver
options, ...). A ``cvxpy.error.SolverError`` (cvxpy's "solver failed") becomes BackendError.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import BackendError
from ._common import finish, require_lp, timer
from .problem import LinearProgram, SecondOrderConeProgram, Solution, Status

__all__ = [
    "STATUS_MAP",
    "TIME_LIMIT_KEYS",
    "installed",
    "solve_lp",
    "solve_socp",
    "supports_socp",
    "time_limit_options",
]

#: cvxpy status string -> shared status. "_inaccurate" variants (the solver stopped short of
#: its tolerances, e.g. SCS at ``max_iters``) are INACCURATE; ``infeasible_or_unbounded`` cannot
#: be told apart, hence ERROR. ``user_limit`` (an iteration or time limit; cvxpy does not say
#: which) is MAX_ITER, and TIME_LIMIT when the call ran past the ``time_limit`` it was given.
STATUS_MAP: dict[str, Status] = {
    "optimal": Status.OPTIMAL,
    "optimal_inaccurate": Status.INACCURATE,
    "infeasible": Status.INFEASIBLE,
    "infeasible_inaccurate": Status.INACCURATE,
    "unbounded": Status.UNBOUNDED,
    "unbounded_inaccurate": Status.INACCURATE,
    "infeasible_or_unbounded": Status.ERROR,
    "user_limit": Status.MAX_ITER,
    "solver_error": Status.ERROR,
}

#: cvxpy solver name -> the keyword of ``Problem.solve`` that sets its time limit (seconds).
#: SCIPY takes it inside ``scipy_options`` (its default method is HiGHS); DAQP and ECOS have none.
TIME_LIMIT_KEYS: dict[str, str] = {
    "CLARABEL": "time_limit",
    "HIGHS": "time_limit",
    "OSQP": "time_limit",
    "SCS": "time_limit_secs",
    "GUROBI": "TimeLimit",
    "MOSEK": "mosek_params",
}


def installed() -> list[str]:
    """``cvxpy.installed_solvers()`` (imports cvxpy)."""
    import cvxpy

    return list(cvxpy.installed_solvers())


def time_limit_options(seconds: float, solver: str | None = None) -> dict[str, Any]:
    """The ``Problem.solve`` keyword that sets ``solver``'s time limit, if it has one."""
    name = (solver or "").upper()
    if name == "SCIPY":
        return {"scipy_options": {"time_limit": float(seconds)}}
    if name == "MOSEK":
        return {"mosek_params": {"MSK_DPAR_OPTIMIZER_MAX_TIME": float(seconds)}}
    key = TIME_LIMIT_KEYS.get(name)
    return {} if key is None else {key: float(seconds)}


def supports_socp(solver: str) -> bool:
    """Whether cvxpy's conic interface to ``solver`` accepts SOC constraints."""
    from cvxpy.constraints import SOC
    from cvxpy.reductions.solvers.defines import SOLVER_MAP_CONIC

    iface = SOLVER_MAP_CONIC.get(solver.upper())
    return iface is not None and SOC in iface.SUPPORTED_CONSTRAINTS


def _solve(problem: LinearProgram, solver: str, kwargs: dict[str, Any]) -> Solution:
    import cvxpy as cp

    start = timer()
    x = cp.Variable(problem.n)
    cons: list[Any] = []
    if problem.A_ub is not None:
        cons.append(problem.A_ub @ x <= problem.b_ub)
    if problem.A_eq is not None:
        cons.append(problem.A_eq @ x == problem.b_eq)
    lo, hi = problem.lower, problem.upper
    ilo = np.flatnonzero(np.isfinite(lo))
    ihi = np.flatnonzero(np.isfinite(hi))
    if ilo.size:
        cons.append(x[ilo] >= lo[ilo])
    if ihi.size:
        cons.append(x[ihi] <= hi[ihi])
    if isinstance(problem, SecondOrderConeProgram):
        for cone in problem.cones:
            cons.append(cp.SOC(cone.h @ x + cone.d, cone.F @ x + cone.g))
    prob = cp.Problem(cp.Minimize(problem.c @ x), cons)
    try:
        prob.solve(solver=solver, **kwargs)
    except (cp.error.SolverError, ValueError, TypeError) as exc:
        raise BackendError(f"cvxpy:{solver} failed: {exc}") from exc
    name = f"cvxpy:{solver}"
    return finish(name, problem, STATUS_MAP, str(prob.status), x.value, start)


def solve_lp(problem: LinearProgram, *, solver: str, **kwargs: Any) -> Solution:
    """Solve an LP through cvxpy.

    Parameters
    ----------
    problem : LinearProgram
    solver : str
        A name from ``cvxpy.installed_solvers()`` (the registry binds it).
    **kwargs
        Passed to ``cvxpy.Problem.solve``.

    Returns
    -------
    Solution

    Raises
    ------
    ProblemError
        If ``problem`` has cones.
    BackendError
        If cvxpy raises SolverError (or rejects an option).
    """
    require_lp(problem, f"cvxpy:{solver}")
    return _solve(problem, solver, kwargs)


def solve_socp(problem: SecondOrderConeProgram, *, solver: str, **kwargs: Any) -> Solution:
    """Solve an SOCP through cvxpy; as :func:`solve_lp`, for SOC-capable solvers."""
    return _solve(problem, solver, kwargs)
