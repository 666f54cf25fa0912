"""Any solver installed under qpsolvers, as backends ``qpsolvers:<solver>``: LPs only.

The LP is posed as the QP ``min 1/2 x'Px + c'x`` with ``G = [A_ub; I_ub; -I_lb]`` (finite bounds
only; qpsolvers gets ``lb = ub = None``) and ``A = A_eq``. ``P = 0`` for the solvers in
:data:`ZERO_P_OK`, which accept a zero Hessian (checked here: clarabel, highs, osqp, scs handle
LPs natively; daqp switches to its proximal-point mode); any other solver gets
``P = EPS * I`` with ``EPS = 1e-8``, a regulariser that leaves the optimal objective of a
bounded LP unchanged to about ``EPS * ||x||^2`` but makes an unbounded LP bounded.

Statuses: qpsolvers reports only ``found``. ``found`` True maps to ``"optimal"``; ``found``
False maps to ``"error"``, because qpsolvers does not say *why* (infeasible, unbounded and
iteration limit all look alike), and we do not guess. Use a direct backend when the reason
matters. Keyword arguments go unchanged into ``qpsolvers.solve_problem`` (solver settings,
``verbose``, ``initvals``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from ..exceptions import BackendError
from ._common import as_csc, as_dense, finish, require_lp, timer
from .problem import LinearProgram, Solution, Status

__all__ = [
    "EPS",
    "STATUS_MAP",
    "TIME_LIMIT_KEYS",
    "ZERO_P_OK",
    "installed",
    "solve_lp",
    "time_limit_options",
]

#: Regulariser ``P = EPS * I`` for solvers outside :data:`ZERO_P_OK`.
EPS = 1e-8

#: qpsolvers solvers verified to solve LPs with ``P = 0``.
ZERO_P_OK: frozenset[str] = frozenset({"clarabel", "daqp", "highs", "osqp", "scs"})

#: ``Solution.found`` -> shared status (see the module docstring for why False is ERROR).
STATUS_MAP: dict[bool, Status] = {True: Status.OPTIMAL, False: Status.ERROR}


#: qpsolvers solver -> the solver setting for its time limit (seconds); qpsolvers passes
#: solver settings through. DAQP has none.
TIME_LIMIT_KEYS: dict[str, str] = {
    "clarabel": "time_limit",
    "highs": "time_limit",
    "osqp": "time_limit",
    "scs": "time_limit_secs",
    "gurobi": "TimeLimit",
}


def time_limit_options(seconds: float, solver: str | None = None) -> dict[str, Any]:
    """The solver setting that sets ``solver``'s time limit, if it has one."""
    key = TIME_LIMIT_KEYS.get((solver or "").lower())
    return {} if key is None else {key: float(seconds)}


def installed() -> list[str]:
    """``qpsolvers.available_solvers`` (imports qpsolvers)."""
    import qpsolvers

    return list(qpsolvers.available_solvers)


def solve_lp(problem: LinearProgram, *, solver: str, **kwargs: Any) -> Solution:
    """Solve an LP through qpsolvers.

    Parameters
    ----------
    problem : LinearProgram
    solver : str
        A name from ``qpsolvers.available_solvers`` (the registry binds it).
    **kwargs
        Passed to ``qpsolvers.solve_problem``.

    Returns
    -------
    Solution
        ``status`` is only ever ``"optimal"`` or ``"error"``.

    Raises
    ------
    ProblemError
        If ``problem`` has cones.
    BackendError
        If qpsolvers raises (QPError, or the solver's own exception).
    """
    import qpsolvers

    name = f"qpsolvers:{solver}"
    require_lp(problem, name)
    start = timer()
    n = problem.n
    use_sparse = solver in qpsolvers.sparse_solvers
    conv = as_csc if use_sparse else as_dense
    eye = sp.identity(n, format="csc")
    lo, hi = problem.lower, problem.upper
    ihi = np.flatnonzero(np.isfinite(hi))
    ilo = np.flatnonzero(np.isfinite(lo))
    g_rows: list[Any] = []
    h_rows: list[np.ndarray] = []
    if problem.A_ub is not None and problem.b_ub is not None:
        g_rows.append(as_csc(problem.A_ub))
        h_rows.append(problem.b_ub)
    if ihi.size:
        g_rows.append(eye[ihi])
        h_rows.append(hi[ihi])
    if ilo.size:
        g_rows.append(-eye[ilo])
        h_rows.append(-lo[ilo])
    G = conv(sp.vstack(g_rows, format="csc")) if g_rows else None
    h = np.concatenate(h_rows) if h_rows else None
    A = conv(problem.A_eq) if problem.A_eq is not None else None
    scale = 0.0 if solver in ZERO_P_OK else EPS
    P = conv(scale * eye)
    try:
        qp = qpsolvers.Problem(P, problem.c, G, h, A, problem.b_eq)
        res = qpsolvers.solve_problem(qp, solver=solver, **kwargs)
    except Exception as exc:  # qpsolvers.QPError or whatever the solver raises
        raise BackendError(f"{name} failed: {exc}") from exc
    found = bool(res.found)
    raw = "found" if found else "not found"
    return finish(name, problem, STATUS_MAP, found, res.x, start, raw)
