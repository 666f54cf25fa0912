"""Helpers shared by the backend modules (not public)."""

from __future__ import annotations

import time
from collections.abc import Hashable, Mapping
from typing import Any, TypeVar

import numpy as np
import scipy.sparse as sp

from ..exceptions import ProblemError
from .problem import LinearProgram, Matrix, SecondOrderConeProgram, Solution, Status

K = TypeVar("K", bound=Hashable)

__all__ = ["as_csc", "as_dense", "finish", "require_lp", "row_form", "timer"]

#: Finite stand-in for infinity used by solvers that reject ``inf`` (DAQP, OSQP use 1e30).
BIG = 1e30


def timer() -> float:
    """Start time for :func:`finish`."""
    return time.perf_counter()


def as_csc(mat: Matrix) -> sp.csc_matrix:
    """Any matrix as float CSC."""
    return sp.csc_matrix(mat, dtype=float)


def as_dense(mat: Matrix) -> np.ndarray:
    """Any matrix as a dense float array."""
    if sp.issparse(mat):
        sparse: Any = mat
        return np.asarray(sparse.toarray(), dtype=float)
    return np.asarray(mat, dtype=float)


def require_lp(problem: LinearProgram, backend: str) -> None:
    """Raise ProblemError if ``problem`` has cones (an LP-only backend was given an SOCP)."""
    if not isinstance(problem, LinearProgram):
        raise ProblemError(f"expected a LinearProgram, got {type(problem).__name__}")
    if isinstance(problem, SecondOrderConeProgram) and problem.cones:
        raise ProblemError(f"backend {backend!r} cannot solve second-order cone programs")


def row_form(problem: LinearProgram) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
    """Stack everything as ``l <= A x <= u``: rows ``[A_eq; A_ub; I_bounded]``.

    Bound rows are emitted only for variables with a finite lower or upper bound.
    """
    n = problem.n
    blocks: list[sp.csc_matrix] = []
    lows: list[np.ndarray] = []
    ups: list[np.ndarray] = []
    if problem.A_eq is not None and problem.b_eq is not None:
        blocks.append(as_csc(problem.A_eq))
        lows.append(problem.b_eq)
        ups.append(problem.b_eq)
    if problem.A_ub is not None and problem.b_ub is not None:
        blocks.append(as_csc(problem.A_ub))
        lows.append(np.full(problem.b_ub.shape[0], -np.inf))
        ups.append(problem.b_ub)
    lo, hi = problem.lower, problem.upper
    bounded = np.flatnonzero(np.isfinite(lo) | np.isfinite(hi))
    if bounded.size:
        blocks.append(sp.identity(n, format="csc")[bounded])
        lows.append(lo[bounded])
        ups.append(hi[bounded])
    if not blocks:
        return sp.csc_matrix((0, n)), np.zeros(0), np.zeros(0)
    return sp.vstack(blocks, format="csc"), np.concatenate(lows), np.concatenate(ups)


def finish(
    backend: str,
    problem: LinearProgram,
    status_map: Mapping[K, Status],
    key: K,
    x: np.ndarray | None,
    start: float,
    raw_status: str | None = None,
) -> Solution:
    """Build a :class:`Solution`: map ``key`` through ``status_map`` (unknown keys: ERROR).

    ``x`` and the objective ``c @ x`` are kept only when the mapped status is OPTIMAL, so a
    regularised backend reports the LP objective, not its own.
    """
    status = status_map.get(key, Status.ERROR)
    if status is Status.OPTIMAL and (x is None or not np.all(np.isfinite(x))):
        status = Status.ERROR
    if status is Status.OPTIMAL and x is not None:
        xs: np.ndarray | None = np.asarray(x, dtype=float).copy()
        objective = float(problem.c @ xs)
    else:
        xs, objective = None, float("nan")
    return Solution(
        status=status,
        x=xs,
        objective=objective,
        backend=backend,
        solve_time=time.perf_counter() - start,
        raw_status=str(key) if raw_status is None else raw_status,
    )
