"""OSQP (ADMM, first-order QP method) through its direct Python API: LPs only.

The LP is posed as the QP ``min 1/2 x'Px + c'x  s.t.  l <= A x <= u`` with ``P = 0`` and rows
``[A_eq; A_ub; I_bounded]``. Because OSQP is a first-order method its LP answers are only as
accurate as ``eps_abs`` / ``eps_rel`` (default 1e-3): expect objectives correct to about
1e-3 relative, and vertices that are not exact. Infeasibility and unboundedness are detected by
certificates (``eps_prim_inf`` / ``eps_dual_inf``), which on LPs may take many iterations; a
degenerate or badly scaled LP may instead stop at ``max_iter``.

Keyword arguments go unchanged into ``OSQP.setup`` as settings (``verbose`` defaults to False).
"""

from __future__ import annotations

from typing import Any

import scipy.sparse as sp

from ..exceptions import BackendError
from ._common import BIG, finish, require_lp, row_form, timer
from .problem import LinearProgram, Solution, Status

__all__ = ["STATUS_MAP", "solve_lp", "time_limit_options"]

NAME = "osqp"

#: ``osqp.SolverStatus`` member name -> shared status. The "inaccurate" variants (OSQP hit a
#: limit with only the loosened tolerances met) are INACCURATE; ``raw_status`` keeps OSQP's
#: string.
STATUS_MAP: dict[str, Status] = {
    "OSQP_SOLVED": Status.OPTIMAL,
    "OSQP_SOLVED_INACCURATE": Status.INACCURATE,
    "OSQP_PRIMAL_INFEASIBLE": Status.INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": Status.INACCURATE,
    "OSQP_DUAL_INFEASIBLE": Status.UNBOUNDED,
    "OSQP_DUAL_INFEASIBLE_INACCURATE": Status.INACCURATE,
    "OSQP_MAX_ITER_REACHED": Status.MAX_ITER,
    "OSQP_TIME_LIMIT_REACHED": Status.TIME_LIMIT,
    "OSQP_NON_CVX": Status.ERROR,
    "OSQP_SIGINT": Status.ERROR,
    "OSQP_UNSOLVED": Status.ERROR,
}


def time_limit_options(seconds: float, solver: str | None = None) -> dict[str, Any]:
    """OSQP's ``time_limit`` setting (seconds; OSQP reads 0 as no limit, so keep it positive)."""
    return {"time_limit": max(float(seconds), 1e-9)}


def solve_lp(problem: LinearProgram, **kwargs: Any) -> Solution:
    """Solve an LP with OSQP (``P = 0``; approximate, see the module docstring).

    Parameters
    ----------
    problem : LinearProgram
    **kwargs
        OSQP settings (``eps_abs``, ``eps_rel``, ``max_iter``, ``polishing``, ...).

    Returns
    -------
    Solution

    Raises
    ------
    ProblemError
        If ``problem`` has cones.
    BackendError
        On an unknown setting, or if OSQP raises.
    """
    import osqp

    require_lp(problem, NAME)
    start = timer()
    A, lo, hi = row_form(problem)
    lo = lo.clip(-BIG, BIG)
    hi = hi.clip(-BIG, BIG)
    n = problem.n
    settings: dict[str, Any] = {"verbose": False}
    settings.update(kwargs)
    try:
        solver = osqp.OSQP()
        solver.setup(sp.csc_matrix((n, n)), problem.c, A, lo, hi, **settings)
        res = solver.solve(raise_error=False)
    except Exception as exc:  # OSQP raises ValueError / OSQPException
        raise BackendError(f"osqp failed: {exc}") from exc
    try:
        key = osqp.SolverStatus(res.info.status_val).name
    except ValueError:
        key = str(res.info.status_val)
    return finish(NAME, problem, STATUS_MAP, key, res.x, start, str(res.info.status))
