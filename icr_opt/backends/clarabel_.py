"""Clarabel (interior point, conic) through its direct Python API: LPs and SOCPs.

Clarabel solves ``min 1/2 x'Px + q'x  s.t.  A x + s = b,  s in K``. We pose ``P = 0``,
``q = c`` and stack the cones in this order: ``ZeroConeT`` (equalities), ``NonnegativeConeT``
(inequalities and finite bounds), then one ``SecondOrderConeT`` per :class:`SOCone`, for which
``s = (h'x + d, F x + g)`` means rows ``-h`` / ``-F`` of ``A`` with ``b = (d, g)``.

Keyword arguments are set unchanged as attributes of ``clarabel.DefaultSettings``
(``verbose`` defaults to False here).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from ..exceptions import BackendError
from ._common import as_csc, finish, timer
from .problem import LinearProgram, SecondOrderConeProgram, Solution, Status

__all__ = ["STATUS_MAP", "solve_lp", "solve_socp", "time_limit_options"]

NAME = "clarabel"

#: ``str(clarabel.SolverStatus)`` -> shared status. The "Almost" variants (only the reduced
#: tolerances were met) are INACCURATE: the solver stopped short of the requested accuracy.
STATUS_MAP: dict[str, Status] = {
    "Solved": Status.OPTIMAL,
    "AlmostSolved": Status.INACCURATE,
    "PrimalInfeasible": Status.INFEASIBLE,
    "AlmostPrimalInfeasible": Status.INACCURATE,
    "DualInfeasible": Status.UNBOUNDED,
    "AlmostDualInfeasible": Status.INACCURATE,
    "MaxIterations": Status.MAX_ITER,
    "MaxTime": Status.TIME_LIMIT,
    "NumericalError": Status.ERROR,
    "InsufficientProgress": Status.ERROR,
    "CallbackTerminated": Status.ERROR,
    "Unsolved": Status.ERROR,
}


def time_limit_options(seconds: float, solver: str | None = None) -> dict[str, Any]:
    """Clarabel's ``time_limit`` setting (seconds)."""
    return {"time_limit": float(seconds)}


def _solve(problem: LinearProgram, kwargs: dict[str, Any]) -> Solution:
    import clarabel

    start = timer()
    n = problem.n
    rows: list[sp.csc_matrix] = []
    rhs: list[np.ndarray] = []
    cones: list[Any] = []
    if problem.A_eq is not None and problem.b_eq is not None:
        rows.append(as_csc(problem.A_eq))
        rhs.append(problem.b_eq)
        cones.append(clarabel.ZeroConeT(problem.b_eq.shape[0]))
    nonneg_rows: list[sp.csc_matrix] = []
    nonneg_rhs: list[np.ndarray] = []
    if problem.A_ub is not None and problem.b_ub is not None:
        nonneg_rows.append(as_csc(problem.A_ub))
        nonneg_rhs.append(problem.b_ub)
    eye = sp.identity(n, format="csc")
    up = np.flatnonzero(np.isfinite(problem.upper))
    lo = np.flatnonzero(np.isfinite(problem.lower))
    if up.size:
        nonneg_rows.append(eye[up])
        nonneg_rhs.append(problem.upper[up])
    if lo.size:
        nonneg_rows.append(-eye[lo])
        nonneg_rhs.append(-problem.lower[lo])
    if nonneg_rows:
        rows.extend(nonneg_rows)
        rhs.extend(nonneg_rhs)
        cones.append(clarabel.NonnegativeConeT(int(sum(r.shape[0] for r in nonneg_rows))))
    if isinstance(problem, SecondOrderConeProgram):
        for cone in problem.cones:
            rows.append(sp.vstack([-sp.csc_matrix(cone.h[None, :]), -as_csc(cone.F)]))
            rhs.append(np.concatenate([[cone.d], cone.g]))
            cones.append(clarabel.SecondOrderConeT(cone.dim))
    A = sp.vstack(rows, format="csc") if rows else sp.csc_matrix((0, n))
    b = np.concatenate(rhs) if rhs else np.zeros(0)
    P = sp.csc_matrix((n, n))

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, value in kwargs.items():
        if not hasattr(settings, key):
            raise BackendError(f"clarabel has no setting {key!r}")
        setattr(settings, key, value)
    try:
        solver = clarabel.DefaultSolver(P, problem.c, A, b, cones, settings)
        sol = solver.solve()
    except Exception as exc:  # clarabel raises ValueError/RuntimeError/pyo3 panics
        raise BackendError(f"clarabel failed: {exc}") from exc
    return finish(NAME, problem, STATUS_MAP, str(sol.status), np.asarray(sol.x), start)


def solve_lp(problem: LinearProgram, **kwargs: Any) -> Solution:
    """Solve an LP with Clarabel.

    Parameters
    ----------
    problem : LinearProgram
    **kwargs
        ``clarabel.DefaultSettings`` attributes (``tol_gap_abs``, ``max_iter``, ...).

    Returns
    -------
    Solution

    Raises
    ------
    BackendError
        On an unknown setting, or if Clarabel raises.
    """
    return _solve(problem, kwargs)


def solve_socp(problem: SecondOrderConeProgram, **kwargs: Any) -> Solution:
    """Solve an SOCP with Clarabel; same parameters, returns and raises as :func:`solve_lp`."""
    return _solve(problem, kwargs)
