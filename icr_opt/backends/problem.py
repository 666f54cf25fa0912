"""Solver-independent problem and solution containers (the qpsolvers ``Problem`` pattern).

A :class:`LinearProgram` is

.. math::

    \\min_x\\; c^T x \\quad\\text{s.t.}\\quad A_{ub} x \\le b_{ub},\\; A_{eq} x = b_{eq},\\;
    lb \\le x \\le ub,

and a :class:`SecondOrderConeProgram` adds cones :math:`\\|F x + g\\|_2 \\le h^T x + d`.
Every backend returns a :class:`Solution` whose ``status`` is one of :data:`STATUS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, TypeAlias

import numpy as np
import scipy.sparse as sp

from ..exceptions import ProblemError

__all__ = [
    "STATUS",
    "LinearProgram",
    "Matrix",
    "SOCone",
    "SecondOrderConeProgram",
    "Solution",
    "Status",
]

#: A constraint matrix: dense 2-D array or any scipy.sparse matrix/array.
Matrix: TypeAlias = np.ndarray | sp.spmatrix | sp.sparray


class Status(str, Enum):
    """The shared status set; members compare equal to their plain strings.

    ``OPTIMAL``
        A solution was found to the solver's requested accuracy.
    ``INFEASIBLE``
        The solver certified primal infeasibility.
    ``UNBOUNDED``
        The solver certified that the objective is unbounded below (dual infeasibility).
    ``MAX_ITER``
        The solver stopped at its iteration limit.
    ``TIME_LIMIT``
        The solver stopped at its time limit, or the call ran past the ``time_limit`` given to
        :func:`icr_opt.backends.solve` (whatever the solver then said).
    ``INACCURATE``
        A reduced-accuracy answer: the "inaccurate" / "almost" statuses, whatever they claim
        (solved, infeasible or unbounded; :attr:`Solution.raw_status` says which). It is never
        read as infeasible.
    ``ERROR``
        Anything else: numerical failure, a solver that raised (see
        :func:`icr_opt.backends.try_solve`), or a failure whose cause the backend cannot tell.

    Only ``OPTIMAL``, ``INFEASIBLE`` and ``UNBOUNDED`` are answers (:attr:`answered`).
    """

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    MAX_ITER = "max_iter"
    TIME_LIMIT = "time_limit"
    INACCURATE = "inaccurate"
    ERROR = "error"

    @property
    def answered(self) -> bool:
        """True for the certified answers: optimal, infeasible, unbounded."""
        return self in (Status.OPTIMAL, Status.INFEASIBLE, Status.UNBOUNDED)

    def __str__(self) -> str:
        return self.value


#: The shared status strings: ``optimal``, ``infeasible``, ``unbounded``, ``max_iter``,
#: ``time_limit``, ``inaccurate`` and ``error``.
STATUS: frozenset[str] = frozenset(s.value for s in Status)


def _vector(name: str, value: Any, size: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be a numeric vector") from exc
    if arr.ndim == 0 and size is not None:
        arr = np.full(size, float(arr))
    if arr.ndim != 1:
        raise ProblemError(f"{name} must be 1-D, got shape {arr.shape}")
    if size is not None and arr.shape[0] != size:
        raise ProblemError(f"{name} has length {arr.shape[0]}, expected {size}")
    return arr


def _matrix(name: str, value: Any, n: int) -> Matrix:
    if sp.issparse(value):
        mat: Matrix = sp.csc_matrix(value, dtype=float)
        data = mat.data
    else:
        try:
            mat = np.atleast_2d(np.asarray(value, dtype=float))
        except (TypeError, ValueError) as exc:
            raise ProblemError(f"{name} must be a numeric matrix") from exc
        data = mat
    if mat.ndim != 2 or mat.shape[1] != n:
        raise ProblemError(f"{name} has shape {mat.shape}, expected (m, {n})")
    if not np.all(np.isfinite(data)):
        raise ProblemError(f"{name} has non-finite entries")
    return mat


def _pair(
    a_name: str, a: Any, b_name: str, b: Any, n: int
) -> tuple[Matrix | None, np.ndarray | None]:
    if a is None and b is None:
        return None, None
    if a is None or b is None:
        raise ProblemError(f"{a_name} and {b_name} must be given together")
    mat = _matrix(a_name, a, n)
    vec = _vector(b_name, b, mat.shape[0])
    if not np.all(np.isfinite(vec)):
        raise ProblemError(f"{b_name} has non-finite entries")
    return mat, vec


@dataclass
class LinearProgram:
    """``minimize c @ x  s.t.  A_ub @ x <= b_ub,  A_eq @ x == b_eq,  lb <= x <= ub``.

    Parameters
    ----------
    c : array_like, shape (n,)
        Cost vector (finite).
    A_ub, b_ub : matrix (m_ub, n) and vector (m_ub,), optional
        Inequality constraints; dense or scipy.sparse; finite. Given together or not at all.
    A_eq, b_eq : matrix (m_eq, n) and vector (m_eq,), optional
        Equality constraints, as above.
    lb, ub : array_like (n,) or scalar, optional
        Variable bounds; ``None`` means unbounded (``-inf`` / ``+inf``). Entries may be
        ``-inf`` (lb) and ``+inf`` (ub), never NaN; ``lb <= ub`` is required.

    Raises
    ------
    ProblemError
        On a shape mismatch, a non-finite coefficient or inconsistent bounds.

    Notes
    -----
    The fields are normalised on construction (float arrays, sparse matrices to CSC); call
    :meth:`check` again after mutating a field.
    """

    c: np.ndarray
    A_ub: Matrix | None = None
    b_ub: np.ndarray | None = None
    A_eq: Matrix | None = None
    b_eq: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.check()

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.c.shape[0])

    def check(self) -> None:
        """Validate and normalise the fields in place.

        Raises
        ------
        ProblemError
            If the problem is malformed.
        """
        self.c = _vector("c", self.c)
        if self.c.shape[0] == 0:
            raise ProblemError("c must have at least one entry")
        if not np.all(np.isfinite(self.c)):
            raise ProblemError("c has non-finite entries")
        n = self.n
        self.A_ub, self.b_ub = _pair("A_ub", self.A_ub, "b_ub", self.b_ub, n)
        self.A_eq, self.b_eq = _pair("A_eq", self.A_eq, "b_eq", self.b_eq, n)
        if self.lb is not None:
            self.lb = _vector("lb", self.lb, n)
            if np.any(np.isnan(self.lb)) or np.any(self.lb == np.inf):
                raise ProblemError("lb has NaN or +inf entries")
        if self.ub is not None:
            self.ub = _vector("ub", self.ub, n)
            if np.any(np.isnan(self.ub)) or np.any(self.ub == -np.inf):
                raise ProblemError("ub has NaN or -inf entries")
        if np.any(self.lower > self.upper):
            raise ProblemError("lb > ub for some variable")

    def violation(self, x: np.ndarray) -> float:
        """The worst constraint violation at ``x`` (0 when ``x`` is feasible)."""
        parts = [np.zeros(1), self.lower - x, x - self.upper]
        if self.A_ub is not None:
            parts.append(np.ravel(self.A_ub @ x - self.b_ub))
        if self.A_eq is not None:
            parts.append(np.ravel(np.abs(self.A_eq @ x - self.b_eq)))
        return float(np.max(np.concatenate(parts)))

    def answer_fault(self, sol: Solution, tolerance: float) -> str | None:
        """Why an ``optimal`` answer does not check against the data, or None when it does:
        ``x`` must be finite and of length :attr:`n`, meet every constraint within
        ``tolerance * (1 + max |x|)``, and the objective must be ``c @ x``."""
        x = sol.x
        if x is None:
            return "no x"
        x = np.asarray(x)
        if x.shape != (self.n,):
            return f"x of shape {x.shape}, not ({self.n},)"
        if not np.all(np.isfinite(x)):
            return "x is not finite"
        scale = 1.0 + float(np.max(np.abs(x)))
        v = self.violation(x)
        if not v <= tolerance * scale:
            return f"x violates a constraint by {v:.3g}"
        obj = float(self.c @ x)
        if not abs(sol.objective - obj) <= tolerance * (scale + abs(obj)):
            return f"the objective {sol.objective!r} is not c @ x = {obj:.6g}"
        return None

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds as a length-n array, ``-inf`` where unbounded."""
        return np.full(self.n, -np.inf) if self.lb is None else self.lb

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds as a length-n array, ``+inf`` where unbounded."""
        return np.full(self.n, np.inf) if self.ub is None else self.ub


@dataclass
class SOCone:
    """One second-order cone constraint ``||F @ x + g||_2 <= h @ x + d``.

    Parameters
    ----------
    F : matrix, shape (k, n)
        Dense or scipy.sparse, finite.
    g : array_like, shape (k,)
    h : array_like, shape (n,)
    d : float
    """

    F: Matrix
    g: np.ndarray
    h: np.ndarray
    d: float = 0.0

    def check(self, n: int) -> None:
        """Validate and normalise against ``n`` variables; raise ProblemError if malformed."""
        self.F = _matrix("SOCone.F", self.F, n)
        self.g = _vector("SOCone.g", self.g, self.F.shape[0])
        self.h = _vector("SOCone.h", self.h, n)
        try:
            self.d = float(self.d)
        except (TypeError, ValueError) as exc:
            raise ProblemError("SOCone.d must be a number") from exc
        if not (np.all(np.isfinite(self.g)) and np.all(np.isfinite(self.h))):
            raise ProblemError("SOCone g/h have non-finite entries")
        if not math.isfinite(self.d):
            raise ProblemError("SOCone.d is not finite")

    @property
    def dim(self) -> int:
        """Cone dimension ``k + 1``."""
        return int(self.F.shape[0]) + 1


@dataclass
class SecondOrderConeProgram(LinearProgram):
    """A :class:`LinearProgram` plus second-order cones (a list of :class:`SOCone`)."""

    cones: list[SOCone] = field(default_factory=list)

    def check(self) -> None:
        """Validate and normalise the fields and every cone; raise ProblemError if malformed."""
        super().check()
        self.cones = list(self.cones)
        for i, cone in enumerate(self.cones):
            if not isinstance(cone, SOCone):
                raise ProblemError(f"cones[{i}] is not an SOCone")
            cone.check(self.n)

    def violation(self, x: np.ndarray) -> float:
        """The worst violation at ``x`` of the linear constraints and of every cone."""
        worst = super().violation(x)
        for cone in self.cones:
            worst = max(worst, float(np.linalg.norm(cone.F @ x + cone.g) - (cone.h @ x + cone.d)))
        return worst


@dataclass
class Solution:
    """What a backend returns.

    Attributes
    ----------
    status : Status
        One of :data:`STATUS` (a ``str`` Enum; compares equal to the plain string).
    x : ndarray or None
        Primal solution; ``None`` unless ``status == "optimal"``.
    objective : float
        ``c @ x`` at the solution; ``nan`` unless ``status == "optimal"``.
    backend : str
        Registry name of the backend that produced it.
    solve_time : float
        Wall-clock seconds spent in the backend call (including problem assembly).
    raw_status : str
        The solver's own status, unmapped.
    """

    status: Status
    x: np.ndarray | None = None
    objective: float = math.nan
    backend: str = ""
    solve_time: float = 0.0
    raw_status: str = ""

    def __post_init__(self) -> None:
        try:
            self.status = Status(self.status)
        except ValueError as exc:
            raise ProblemError(f"unknown status {self.status!r}; expected one of {STATUS}") from exc

    @property
    def found(self) -> bool:
        """True when ``status == "optimal"``."""
        return self.status is Status.OPTIMAL

    @classmethod
    def failed(cls, backend: str, exc: BaseException, solve_time: float = 0.0) -> Solution:
        """An ``ERROR`` solution for a solver that raised ``exc`` (the message is kept)."""
        cause = exc.__cause__ if exc.__cause__ is not None else exc
        return cls(
            status=Status.ERROR,
            backend=backend,
            solve_time=solve_time,
            raw_status=f"raised {type(cause).__name__}: {exc}",
        )
