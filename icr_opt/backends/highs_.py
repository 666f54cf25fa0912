"""HiGHS through :func:`scipy.optimize.linprog` (``method="highs"``): LPs only.

Keyword arguments go unchanged into ``linprog(..., options=kwargs)`` (e.g. ``presolve``,
``time_limit``, ``dual_feasibility_tolerance``); ``method`` may be overridden
(``"highs-ds"``, ``"highs-ipm"``). scipy reports HiGHS's iteration and time limits both as
status 1; the message tells them apart (``"Time limit reached"``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import BackendError
from ._common import finish, require_lp, timer
from .problem import LinearProgram, Solution, Status

__all__ = ["STATUS_MAP", "solve_lp", "time_limit_options"]

NAME = "highs"

#: scipy ``OptimizeResult.status`` -> shared status. scipy folds HiGHS's
#: "unbounded or infeasible" into 4 (numerical difficulties), hence ERROR.
STATUS_MAP: dict[int, Status] = {
    0: Status.OPTIMAL,
    1: Status.MAX_ITER,  # iteration limit; a time limit is told apart by the message
    2: Status.INFEASIBLE,
    3: Status.UNBOUNDED,
    4: Status.ERROR,
}


def time_limit_options(seconds: float, solver: str | None = None) -> dict[str, Any]:
    """HiGHS's own ``time_limit`` option (seconds)."""
    return {"time_limit": float(seconds)}


def solve_lp(problem: LinearProgram, **kwargs: Any) -> Solution:
    """Solve an LP with HiGHS via scipy.

    Parameters
    ----------
    problem : LinearProgram
    **kwargs
        HiGHS options for ``linprog``; ``method`` selects the HiGHS variant.

    Returns
    -------
    Solution

    Raises
    ------
    ProblemError
        If ``problem`` has cones.
    BackendError
        If linprog raises.
    """
    from scipy.optimize import linprog

    require_lp(problem, NAME)
    start = timer()
    method = kwargs.pop("method", "highs")
    bounds = np.column_stack([problem.lower, problem.upper])
    try:
        res = linprog(
            problem.c,
            A_ub=problem.A_ub,
            b_ub=problem.b_ub,
            A_eq=problem.A_eq,
            b_eq=problem.b_eq,
            bounds=bounds,
            method=method,
            options=kwargs,
        )
    except Exception as exc:  # scipy raises ValueError/TypeError on bad options
        raise BackendError(f"highs (scipy.optimize.linprog) failed: {exc}") from exc
    key = int(res.status)
    status_map: dict[int, Status] = STATUS_MAP
    if key == 1 and "time limit" in str(res.message).lower():
        status_map = {**STATUS_MAP, 1: Status.TIME_LIMIT}
    return finish(NAME, problem, status_map, key, res.x, start, str(res.message))
