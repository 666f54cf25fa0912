"""Task wrench spaces (TWS): an origin-centred ball or a polytope given by wrenches.

A TWS enters the method only through its support function ``h(a) = max_{t in TWS} a . t`` on the
GWS facet normals: the offset to which each facet is parallel-shifted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import InputError, TaskNotContained

__all__ = ["BallTask", "PolytopeTask", "Task", "ball_task", "check_task_contained"]


@dataclass(frozen=True)
class BallTask:
    """Origin-centred ball of radius ``radius`` (``alpha * d_I`` or absolute)."""

    radius: float
    alpha: float | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius) and self.radius >= 0):
            raise InputError(f"task radius must be >= 0, not {self.radius}")

    def support(self, A: np.ndarray) -> np.ndarray:
        """``h(a_j) = rho ||a_j|| = rho`` for unit rows ``A : (nf, 6)``."""
        return np.full(len(A), float(self.radius))

    def describe(self) -> dict[str, float | None]:
        return {"kind": "ball", "radius": float(self.radius), "alpha": self.alpha}  # type: ignore[dict-item]


@dataclass(frozen=True)
class PolytopeTask:
    """Convex hull of task wrenches ``T : (k, 6)``."""

    wrenches: np.ndarray

    def __post_init__(self) -> None:
        T = np.atleast_2d(np.asarray(self.wrenches, dtype=float))
        if T.ndim != 2 or T.shape[1] != 6 or len(T) == 0 or not np.all(np.isfinite(T)):
            raise InputError("a polytope task needs a non-empty (k, 6) array of finite wrenches")
        object.__setattr__(self, "wrenches", T)

    def support(self, A: np.ndarray) -> np.ndarray:
        """``h(a_j) = max_k a_j . t_k``."""
        return (A @ self.wrenches.T).max(axis=1)

    def describe(self) -> dict[str, object]:
        return {"kind": "polytope", "wrenches": self.wrenches.tolist()}


Task = BallTask | PolytopeTask


def ball_task(d_I: float, alpha: float | None = None, tws_radius: float | None = None) -> BallTask:
    """The ball TWS of the paper: ``rho = alpha d_I`` or an absolute ``tws_radius``."""
    from ._validate import real

    if tws_radius is not None and alpha is not None:
        raise InputError(
            f"give alpha or tws_radius, not both (alpha={alpha!r}, tws_radius={tws_radius!r})"
        )
    if tws_radius is not None:
        return BallTask(real("the TWS radius", tws_radius, minimum=0.0, open_minimum=True), None)
    if alpha is None:
        raise InputError("give alpha in (0, 1] or an absolute TWS radius > 0")
    if not (isinstance(alpha, (int, float, np.floating)) and np.isfinite(alpha) and 0 < alpha <= 1):
        raise InputError(f"alpha must lie in (0, 1], not {alpha!r}")
    return BallTask(float(alpha) * float(d_I), float(alpha))


def check_task_contained(A: np.ndarray, b: np.ndarray, task: Task, what: str = "GWS") -> float:
    """Margin ``min_j (b_j - h(a_j))`` by which the TWS lies inside ``{A w <= b}``.

    Raises
    ------
    TaskNotContained
        When the margin is negative, saying by how much.
    """
    if len(A) == 0:
        raise TaskNotContained(f"the {what} is flat (rank < 6): it contains no task")
    margin = float((b - task.support(A)).min())
    if margin < 0:
        extra = ""
        if isinstance(task, BallTask):
            extra = f" (TWS radius {task.radius:.6g} > inscribed radius {float(b.min()):.6g})"
        raise TaskNotContained(
            f"the task wrench space sticks out of the {what} by {-margin:.6g}{extra}"
        )
    return margin
