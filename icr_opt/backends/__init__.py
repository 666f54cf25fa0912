"""Interchangeable LP / SOCP solver backends (the qpsolvers pattern).

Each backend is a module ``<name>_.py`` exposing ``solve_lp(problem, **kwargs)`` (and
``solve_socp`` where the solver does cones) that returns a :class:`Solution` with a status from
the shared set :data:`STATUS`, and ``time_limit_options(seconds, solver)``, the solver's own
settings for a time limit (empty where it has none). The registry below only *looks* for solvers
(:func:`importlib.util.find_spec`); a solver module is imported when its backend is first used,
so ``import icr_opt.backends`` stays fast and never imports cvxpy, qpsolvers, osqp or clarabel.

Backends
--------
``highs``
    scipy.optimize.linprog(method="highs"); LP.
``clarabel``
    Clarabel's direct API; LP and SOCP.
``osqp``
    OSQP's direct API (first-order, approximate); LP.
``daqp``
    DAQP's direct API (dense active set); LP.
``cvxpy:<SOLVER>``
    Every solver in ``cvxpy.installed_solvers()``; SOCP where cvxpy says it handles SOC.
``qpsolvers:<solver>``
    Every solver in ``qpsolvers.available_solvers``; LP.

Examples
--------
>>> from icr_opt.backends import LinearProgram, solve
>>> sol = solve(LinearProgram(c=[1.0], lb=[2.0]))
>>> sol.status, round(sol.objective, 6)
(<Status.OPTIMAL: 'optimal'>, 2.0)

Faults
------
:func:`solve` raises :class:`BackendError` when a solver crashes; :func:`try_solve` returns an
``"error"`` :class:`Solution` instead, which is what region growth uses. ``time_limit=seconds``
is understood by both: it is handed to the solver as its own time-limit setting where it has
one (highs, clarabel, osqp, and the cvxpy / qpsolvers solvers listed in their modules), and a
call that runs past it is reported as ``"time_limit"`` whatever the solver answered, so a
solver without a limit of its own (daqp) is held to it too, after the fact.
"""

from __future__ import annotations

import functools
import importlib
import math
import sys
import time
from dataclasses import dataclass
from importlib.util import find_spec
from types import ModuleType
from typing import Any

from ..exceptions import BackendError, BackendNotFound, ProblemError
from .problem import STATUS, LinearProgram, SecondOrderConeProgram, SOCone, Solution, Status

__all__ = [
    "DEFAULT_LP",
    "DEFAULT_SOCP",
    "KINDS",
    "STATUS",
    "Backend",
    "BackendError",
    "BackendNotFound",
    "LinearProgram",
    "ProblemError",
    "SOCone",
    "SecondOrderConeProgram",
    "Solution",
    "Status",
    "available",
    "get_backend",
    "kinds",
    "problem_kind",
    "solve",
    "try_solve",
]

#: Backend used by :func:`solve` for LPs when none is named.
DEFAULT_LP = "highs"
#: Backend used by :func:`solve` for SOCPs when none is named.
DEFAULT_SOCP = "clarabel"
#: Problem kinds a backend may support.
KINDS: tuple[str, ...] = ("lp", "socp")

# name -> (module under icr_opt.backends, top-level package it needs, kinds)
_DIRECT: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "highs": ("highs_", "scipy", ("lp",)),
    "clarabel": ("clarabel_", "clarabel", ("lp", "socp")),
    "osqp": ("osqp_", "osqp", ("lp",)),
    "daqp": ("daqp_", "daqp", ("lp",)),
}
# family prefix -> module under icr_opt.backends (the package has the prefix's name)
_FAMILIES: dict[str, str] = {"cvxpy": "cvxpy_", "qpsolvers": "qpsolvers_"}
# package -> how to install it
_INSTALL: dict[str, str] = {
    "daqp": "pip install 'icr_opt[fast]' (or pip install daqp)",
    "highspy": "pip install 'icr_opt[fast]' (or pip install highspy)",
    "scipy": "pip install scipy",
    "clarabel": "pip install clarabel",
    "osqp": "pip install osqp",
    "cvxpy": "pip install cvxpy",
    "qpsolvers": "pip install 'qpsolvers[open_source_solvers]'",
}


@dataclass(frozen=True)
class Backend:
    """A registered backend: a name, what it solves, and the module that does it.

    Attributes
    ----------
    name : str
        Registry name (``"highs"``, ``"cvxpy:SCS"``, ...).
    kinds : tuple of str
        Subset of :data:`KINDS`.
    module : str
        Module name under ``icr_opt.backends`` (imported on first use).
    solver : str or None
        For ``cvxpy:`` / ``qpsolvers:`` backends, the solver name passed as ``solver=``.
    """

    name: str
    kinds: tuple[str, ...]
    module: str
    solver: str | None = None

    def load(self) -> ModuleType:
        """Import and return the backend module."""
        return importlib.import_module(f"{__name__}.{self.module}")

    def _call(self, func: str, problem: LinearProgram, kwargs: dict[str, Any]) -> Solution:
        module = self.load()
        fn = getattr(module, func)
        kwargs = dict(kwargs)
        limit = _time_limit(kwargs.pop("time_limit", None))
        if limit is not None:
            native = getattr(module, "time_limit_options", None)
            if native is not None:
                kwargs = {**native(limit, self.solver), **kwargs}  # the caller's own keys win
        if self.solver is not None:
            kwargs = {"solver": self.solver, **kwargs}
        start = time.perf_counter()
        sol: Solution = fn(problem, **kwargs)
        elapsed = time.perf_counter() - start
        sol.backend = self.name
        if limit is not None and elapsed > limit and sol.status is not Status.TIME_LIMIT:
            sol = Solution(
                status=Status.TIME_LIMIT,
                backend=self.name,
                solve_time=elapsed,
                raw_status=(
                    f"returned {sol.status.value} ({sol.raw_status}) after {elapsed:.3g} s, "
                    f"past time_limit={limit:g} s"
                ),
            )
        return sol

    def solve_lp(self, problem: LinearProgram, **kwargs: Any) -> Solution:
        """Solve an LP (see :func:`solve`)."""
        if problem_kind(problem) != "lp":
            raise ProblemError(f"backend {self.name!r}: solve_lp was given a cone program")
        return self._call("solve_lp", problem, kwargs)

    def solve_socp(self, problem: SecondOrderConeProgram, **kwargs: Any) -> Solution:
        """Solve an SOCP (see :func:`solve`); ProblemError if the backend cannot."""
        if "socp" not in self.kinds:
            raise ProblemError(
                f"backend {self.name!r} cannot solve SOCPs; SOCP backends: "
                f"{', '.join(available('socp')) or 'none installed'}"
            )
        return self._call("solve_socp", problem, kwargs)

    def solve(self, problem: LinearProgram, **kwargs: Any) -> Solution:
        """Dispatch on :func:`problem_kind`."""
        if problem_kind(problem) == "socp":
            return self.solve_socp(problem, **kwargs)  # type: ignore[arg-type]
        return self.solve_lp(problem, **kwargs)


def _time_limit(value: Any) -> float | None:
    """``time_limit`` as positive seconds; None (or +inf) for no limit."""
    if value is None:
        return None
    try:
        seconds = float(value)
    except (TypeError, ValueError):
        raise ProblemError(f"time_limit must be a number of seconds, not {value!r}") from None
    if math.isnan(seconds) or seconds <= 0:
        raise ProblemError(f"time_limit must be a positive number of seconds, not {value!r}")
    return None if math.isinf(seconds) else seconds


def problem_kind(problem: LinearProgram) -> str:
    """``"socp"`` for a :class:`SecondOrderConeProgram` with cones, else ``"lp"``.

    Raises
    ------
    ProblemError
        If ``problem`` is not a :class:`LinearProgram`.
    """
    if not isinstance(problem, LinearProgram):
        raise ProblemError(f"expected a LinearProgram, got {type(problem).__name__}")
    if isinstance(problem, SecondOrderConeProgram) and problem.cones:
        return "socp"
    return "lp"


#: Packages found installed so far: :func:`find_spec` searches the path on every call for a
#: package not yet imported (about 80 us; the ``exact`` growth on point contacts takes about
#: 1.3 ms and imports no solver when the compiled certificates settle every LP), and an
#: installed package stays installed. A missing one is looked for again on the next call.
_FOUND: set[str] = set()


def _has(package: str) -> bool:
    if package in _FOUND or sys.modules.get(package) is not None:
        return True
    try:
        found = find_spec(package) is not None
    except (ImportError, ValueError):
        return False
    if found:
        _FOUND.add(package)
    return found


@functools.cache
def _family(prefix: str) -> tuple[Backend, ...]:
    """Backends of one family; imports the family package (cached)."""
    if not _has(prefix):
        return ()
    module = _FAMILIES[prefix]
    try:
        mod = importlib.import_module(f"{__name__}.{module}")
        names = mod.installed()
    except (ImportError, OSError, RuntimeError, AttributeError):
        # a broken install lists nothing rather than breaking available()
        return ()
    out = []
    for solver in names:
        socp = prefix == "cvxpy" and mod.supports_socp(solver)
        out.append(
            Backend(f"{prefix}:{solver}", ("lp", "socp") if socp else ("lp",), module, solver)
        )
    return tuple(out)


def _direct() -> list[Backend]:
    return [
        Backend(name, kinds_, module)
        for name, (module, package, kinds_) in _DIRECT.items()
        if _has(package)
    ]


def available(kind: str | None = None) -> list[str]:
    """Names of the installed backends, optionally only those that solve ``kind``.

    Parameters
    ----------
    kind : {None, "lp", "socp"}

    Returns
    -------
    list of str
        Direct backends first, then ``cvxpy:*`` and ``qpsolvers:*``. Listing those imports
        cvxpy / qpsolvers once (cached).

    Raises
    ------
    ProblemError
        On an unknown ``kind``.
    """
    if kind is not None and kind not in KINDS:
        raise ProblemError(f"unknown problem kind {kind!r}; expected one of {KINDS} or None")
    backends = _direct() + [b for prefix in _FAMILIES for b in _family(prefix)]
    return [b.name for b in backends if kind is None or kind in b.kinds]


def _not_found(name: str, package: str | None) -> BackendNotFound:
    installed = ", ".join(available()) or "none"
    if package is None:
        msg = f"unknown backend {name!r}; installed backends: {installed}"
    else:
        hint = _INSTALL.get(package, f"pip install {package}")
        msg = (
            f"backend {name!r} is not installed (needs {package!r}: {hint}); "
            f"installed backends: {installed}"
        )
    return BackendNotFound(msg)


def get_backend(name: str) -> Backend:
    """The :class:`Backend` registered as ``name``.

    Raises
    ------
    BackendNotFound
        If ``name`` is unknown or its solver is not installed; the message lists the installed
        backends and how to install the missing one.
    """
    if name in _DIRECT:
        module, package, kinds_ = _DIRECT[name]
        if not _has(package):
            raise _not_found(name, package)
        return Backend(name, kinds_, module)
    prefix, sep, solver = name.partition(":")
    if sep and prefix in _FAMILIES:
        if not _has(prefix):
            raise _not_found(name, prefix)
        for backend in _family(prefix):
            if backend.solver is not None and backend.solver.lower() == solver.lower():
                return backend
        raise _not_found(name, None)
    raise _not_found(name, None)


def kinds(name: str) -> tuple[str, ...]:
    """Problem kinds (subset of :data:`KINDS`) backend ``name`` solves; BackendNotFound if none."""
    return get_backend(name).kinds


def _chosen(problem: Any, backend: str | None) -> Backend:
    """The named backend, or the default one for the problem's kind."""
    if backend is None:
        backend = DEFAULT_SOCP if problem_kind(problem) == "socp" else DEFAULT_LP
    return get_backend(backend)


def solve(problem: LinearProgram, backend: str | None = None, **kwargs: Any) -> Solution:
    """Solve an LP or SOCP with the named backend.

    Parameters
    ----------
    problem : LinearProgram or SecondOrderConeProgram
        Dispatched on :func:`problem_kind` (an SOCP without cones is solved as an LP).
    backend : str, optional
        Registry name; default :data:`DEFAULT_LP` for LPs, :data:`DEFAULT_SOCP` for SOCPs.
    **kwargs
        Passed unchanged to the solver, except ``time_limit`` (seconds, see the module
        docstring): a run past it comes back as ``"time_limit"``.

    Returns
    -------
    Solution

    Raises
    ------
    BackendNotFound
        If ``backend`` is unknown or not installed.
    ProblemError
        If the backend cannot solve this kind of problem, or ``time_limit`` is not positive.
    BackendError
        If the solver crashes (:func:`try_solve` returns an ``"error"`` Solution instead).
    """
    return _chosen(problem, backend).solve(problem, **kwargs)


def try_solve(problem: LinearProgram, backend: str | None = None, **kwargs: Any) -> Solution:
    """:func:`solve`, with a solver that raises turned into an ``"error"`` :class:`Solution`.

    Whatever the solver raises (:class:`BackendError`, or its own exception escaping the backend
    module) comes back as ``status="error"`` with ``raw_status`` naming the exception, so the
    caller can count it, retry on another backend, or treat it as "no answer". It is never an
    infeasibility certificate. Mistakes of the caller still raise before any solver runs.

    Raises
    ------
    BackendNotFound
        If ``backend`` is unknown or not installed.
    ProblemError
        If the backend cannot solve this kind of problem, or ``time_limit`` is not positive.
    """
    chosen = _chosen(problem, backend)
    if problem_kind(problem) not in chosen.kinds:
        chosen.solve(problem, **kwargs)  # raises the ProblemError that names the capable ones
    _time_limit(kwargs.get("time_limit"))
    start = time.perf_counter()
    try:
        return chosen.solve(problem, **kwargs)
    except Exception as exc:  # noqa: BLE001 - every solver fault becomes a status
        return Solution.failed(chosen.name, exc, time.perf_counter() - start)
