"""One exception family for icr_opt (the qpsolvers ``exceptions.py`` pattern).

Every error raised on bad user input is an :class:`ICRError`; the command line turns it into one
line on stderr and exit code 2. Infeasibility and missing force closure are *answers*, never
exceptions.
"""

from __future__ import annotations

__all__ = [
    "ICRError",
    "InputError",
    "MeshError",
    "ProblemError",
    "BackendNotFound",
    "BackendError",
    "TaskNotContained",
    "NotForceClosure",
    "HullTooLarge",
    "WorkerLost",
]


class ICRError(Exception):
    """Base class of every icr_opt error."""


class InputError(ICRError, ValueError):
    """A parameter is out of range or inconsistent (mu <= 0, L < 3, r < 0, ...)."""


class MeshError(ICRError):
    """A mesh is missing, does not parse, is empty or has non-finite coordinates."""


class ProblemError(ICRError, ValueError):
    """An optimisation problem is malformed (shapes, NaNs, a kind a backend cannot solve)."""


class BackendNotFound(ICRError, LookupError):
    """The requested solver backend is unknown or not installed."""


class BackendError(ICRError, RuntimeError):
    """A solver failed in a way that is not an answer (raised from the solver's own error)."""


class NotForceClosure(ICRError):
    """The prototype grasp is not force closure, so no region can be grown from it."""


class TaskNotContained(ICRError):
    """The task wrench space is not contained in the prototype's grasp wrench space."""


class HullTooLarge(ICRError):
    """The estimated size of a grasp wrench space hull exceeds the ``max_facets`` limit.

    Raised before qhull starts (see :mod:`icr_opt.guard`).
    """


class WorkerLost(ICRError):
    """A batch job's worker process died under it more times than the retries allow."""
