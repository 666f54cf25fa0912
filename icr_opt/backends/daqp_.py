"""DAQP (dual active-set, dense) through ``daqp.solve``: LPs only.

DAQP solves ``min 1/2 x'Hx + f'x  s.t.  blower <= [x; A x] <= bupper`` with a dense ``H``. We
pose the LP with ``H = 0`` rather than the usual tiny regulariser ``H = eps * I``: for a
singular ``H`` DAQP switches on its proximal-point outer iteration (setting ``eps_prox``;
negative = automatic, the default), which solves the *LP itself*. A regulariser was tried and
rejected: ``H = 1e-8 I`` turns an unbounded LP into a bounded QP (reported optimal at
``x ~ -c / eps``) and moves the optimum by up to ``primal_tol``. Pass ``eps_prox=...`` to
control the proximal weight.

Bounds go in the first ``n`` entries of ``blower``/``bupper`` (``+-1e30`` for infinity) when any
is finite; rows of ``A`` are ``[A_ub; A_eq]`` with ``sense = 0`` (inequality) / ``5``
(equality). Dense only: sparse input is densified. Keyword arguments go unchanged into
``daqp.solve`` as settings (``primal_tol``, ``iter_limit``, ``eps_prox``, ...). DAQP has no
time limit of its own: a ``time_limit`` given to :func:`icr_opt.backends.solve` is only checked
after the call returns.
"""

from __future__ import annotations

from ctypes import c_int
from typing import Any

import numpy as np

from ..exceptions import BackendError
from ._common import BIG, as_dense, finish, require_lp, timer
from .problem import LinearProgram, Solution, Status

__all__ = ["STATUS_MAP", "solve_lp", "time_limit_options"]

NAME = "daqp"

#: DAQP ``exitflag`` -> shared status (flags from daqp's ``constants.h``).
STATUS_MAP: dict[int, Status] = {
    2: Status.OPTIMAL,  # EXIT_SOFT_OPTIMAL (soft constraints only; none are posed here)
    1: Status.OPTIMAL,  # EXIT_OPTIMAL
    -1: Status.INFEASIBLE,  # EXIT_INFEASIBLE
    -2: Status.ERROR,  # EXIT_CYCLE
    -3: Status.UNBOUNDED,  # EXIT_UNBOUNDED
    -4: Status.MAX_ITER,  # EXIT_ITERLIMIT
    -5: Status.ERROR,  # EXIT_NONCONVEX
    -6: Status.ERROR,  # EXIT_OVERDETERMINED_INITIAL
}

_FLAG_NAMES = {
    2: "EXIT_SOFT_OPTIMAL",
    1: "EXIT_OPTIMAL",
    -1: "EXIT_INFEASIBLE",
    -2: "EXIT_CYCLE",
    -3: "EXIT_UNBOUNDED",
    -4: "EXIT_ITERLIMIT",
    -5: "EXIT_NONCONVEX",
    -6: "EXIT_OVERDETERMINED_INITIAL",
}


def time_limit_options(seconds: float, solver: str | None = None) -> dict[str, Any]:
    """None: DAQP has no time limit (the registry checks the elapsed time afterwards)."""
    return {}


def solve_lp(problem: LinearProgram, **kwargs: Any) -> Solution:
    """Solve an LP with DAQP (``H = 0``, proximal-point mode; see the module docstring).

    Parameters
    ----------
    problem : LinearProgram
    **kwargs
        DAQP settings.

    Returns
    -------
    Solution

    Raises
    ------
    ProblemError
        If ``problem`` has cones.
    BackendError
        If DAQP raises (e.g. on an unknown setting).
    """
    import daqp

    require_lp(problem, NAME)
    start = timer()
    n = problem.n
    mats: list[np.ndarray] = []
    ups: list[np.ndarray] = []
    lows: list[np.ndarray] = []
    senses: list[np.ndarray] = []
    lo, hi = problem.lower, problem.upper
    if np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)):
        ups.append(hi.clip(-BIG, BIG))
        lows.append(lo.clip(-BIG, BIG))
        senses.append(np.zeros(n, dtype=c_int))
    if problem.A_ub is not None and problem.b_ub is not None:
        m = problem.b_ub.shape[0]
        mats.append(as_dense(problem.A_ub))
        ups.append(problem.b_ub)
        lows.append(np.full(m, -BIG))
        senses.append(np.zeros(m, dtype=c_int))
    if problem.A_eq is not None and problem.b_eq is not None:
        m = problem.b_eq.shape[0]
        mats.append(as_dense(problem.A_eq))
        ups.append(problem.b_eq)
        lows.append(problem.b_eq)
        senses.append(np.full(m, 5, dtype=c_int))
    A = np.ascontiguousarray(np.vstack(mats)) if mats else np.zeros((0, n))
    bupper = np.concatenate(ups) if ups else np.zeros(0)
    blower = np.concatenate(lows) if lows else np.zeros(0)
    sense = np.concatenate(senses) if senses else np.zeros(0, dtype=c_int)
    try:
        x, _fval, exitflag, _info = daqp.solve(
            np.zeros((n, n)), problem.c, A, bupper, blower, sense, **kwargs
        )
    except Exception as exc:  # TypeError on unknown settings, ValueError on shapes
        raise BackendError(f"daqp failed: {exc}") from exc
    flag = int(exitflag)
    return finish(NAME, problem, STATUS_MAP, flag, x, start, _FLAG_NAMES.get(flag, str(flag)))


def solve_inclusion(C: np.ndarray, rho: np.ndarray) -> Solution:
    """The Proposition 1 LP ``exists lambda in [0, 1]^K, 1' lambda = 1: C lambda >= rho`` with
    DAQP, posed exactly as :func:`solve_lp` poses :func:`icr_opt.inclusion.build_inclusion_lp`'s
    problem (the same arrays reach ``daqp.solve``), without building a :class:`LinearProgram`.

    Region growth calls this for its many small LPs when DAQP is the backend and no settings are
    given.
    """
    import daqp

    start = timer()
    m, n = C.shape
    A = np.empty((m + 1, n))
    np.negative(C, out=A[:m])
    A[m] = 1.0
    bupper = np.empty(n + m + 1)
    bupper[:n] = 1.0
    np.negative(rho, out=bupper[n : n + m])
    bupper[n + m] = 1.0
    blower = np.empty(n + m + 1)
    blower[:n] = 0.0
    blower[n : n + m] = -BIG
    blower[n + m] = 1.0
    sense = np.zeros(n + m + 1, dtype=c_int)
    sense[n + m] = 5
    problem = _InclusionLP(np.zeros(n))
    try:
        x, _fval, exitflag, _info = daqp.solve(
            np.zeros((n, n)), problem.c, A, bupper, blower, sense
        )
    except Exception as exc:  # noqa: BLE001 - reported as a failed solve by the caller
        raise BackendError(f"daqp failed: {exc}") from exc
    flag = int(exitflag)
    return finish(NAME, problem, STATUS_MAP, flag, x, start, _FLAG_NAMES.get(flag, str(flag)))  # type: ignore[arg-type]


class _InclusionLP:
    """The objective ``c = 0`` that :func:`finish` reads (all it needs of the problem)."""

    __slots__ = ("c",)

    def __init__(self, c: np.ndarray) -> None:
        self.c = c
