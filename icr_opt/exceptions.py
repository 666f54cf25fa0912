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
    "FaceIndexError",
    "ProblemError",
    "BackendNotFound",
    "BackendError",
    "SolverError",
    "TaskNotContained",
    "NotForceClosure",
    "HullTooLarge",
    "OutputError",
    "WorkerLost",
]


class ICRError(Exception):
    """Base class of every icr_opt error."""


class InputError(ICRError, ValueError):
    """A parameter is out of range or inconsistent (mu <= 0, L < 3, r < 0, ...)."""


class MeshError(ICRError):
    """A mesh is missing, does not parse, is empty or has non-finite coordinates."""


class FaceIndexError(MeshError, InputError):
    """A mesh file's face refers to a vertex the file does not have (a 0-based OBJ, say)."""


class ProblemError(ICRError, ValueError):
    """An optimisation problem is malformed (shapes, NaNs, a kind a backend cannot solve)."""


class BackendNotFound(ICRError, LookupError):
    """The requested solver backend is unknown or not installed."""


class BackendError(ICRError, RuntimeError):
    """A solver failed in a way that is not an answer (raised from the solver's own error)."""


class SolverError(BackendError):
    """A solver's answer did not check against the problem's data (a quality LP's ``optimal``
    whose ``x`` is missing, not finite, of the wrong length or infeasible); names the backend."""


class NotForceClosure(ICRError):
    """The prototype grasp is not force closure, so no region can be grown from it."""


class TaskNotContained(ICRError):
    """The task wrench space is not contained in the prototype's grasp wrench space."""


class HullTooLarge(ICRError):
    """The estimated size of a grasp wrench space hull exceeds the ``max_facets`` limit.

    Raised before qhull starts (see :mod:`icr_opt.guard`).
    """


class OutputError(ICRError, OSError):
    """An output file cannot be written: its path is unusable (a folder, a missing or read-only
    folder, a name too long) or the write failed (disk full, a file size limit, a broken pipe).

    Raised before the work when the path is checked up front (see :mod:`icr_opt._outputs`).
    """


class WorkerLost(ICRError):
    """A batch job's worker process died under it more times than the retries allow."""
