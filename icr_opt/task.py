"""Task wrench spaces (TWS): an origin-centred ball, a polytope, or holding an object's weight.

A TWS enters the method only through its support function ``h(a) = max_{t in TWS} a . t`` on the
GWS facet normals: the offset to which each facet is parallel-shifted.

Units. A TWS lives in the units of the grasp's wrenches ``w = (f, (p x f) / lambda)``: every
primitive force has length 1, so a force is a fraction of the total contact force the fingers
apply (the GWS is the convex hull: the finger forces' magnitudes sum to at most 1), and a torque
is divided by the torque scale ``lambda`` (mesh units, in the result's ``conventions.lambda``),
about the wrench origin (``conventions.origin``). :func:`load_task` reads a TWS in those units;
:func:`gravity_task` builds one from a mass in kilograms and forces in newtons.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import InputError, TaskNotContained

__all__ = [
    "BallTask",
    "PolytopeTask",
    "GravityTask",
    "Task",
    "ball_task",
    "gravity_task",
    "load_task",
    "check_task_contained",
    "GRAVITY",
]

#: Standard gravity, m/s^2.
GRAVITY = 9.81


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


@dataclass(frozen=True)
class GravityTask:
    """Holding an object against its weight, plus bounded disturbances, in wrench units.

    ``{w0 + (df, dt) : ||df|| <= force, ||dt|| <= torque}``: the wrench ``w0`` that balances the
    weight, and every force disturbance up to ``force`` with every torque disturbance up to
    ``torque`` (two balls, so the support function is exact):

    .. math:: h(a) = a \\cdot w_0 + \\mathrm{force} \\|a_f\\| + \\mathrm{torque} \\|a_\\tau\\|

    Built by :func:`gravity_task`; ``info`` keeps the physical inputs.
    """

    wrench: np.ndarray
    force: float = 0.0
    torque: float = 0.0
    info: dict[str, object] | None = None

    def __post_init__(self) -> None:
        w = np.asarray(self.wrench, dtype=float).reshape(-1)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise InputError("a gravity task needs one finite 6-D wrench")
        for name in ("force", "torque"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"the disturbance {name} must be >= 0, not {v}")
        object.__setattr__(self, "wrench", w)

    def support(self, A: np.ndarray) -> np.ndarray:
        A = np.atleast_2d(A)
        return (
            A @ self.wrench
            + self.force * np.linalg.norm(A[:, :3], axis=1)
            + self.torque * np.linalg.norm(A[:, 3:], axis=1)
        )

    def describe(self) -> dict[str, object]:
        return {
            "kind": "gravity",
            "wrench": self.wrench.tolist(),
            "force": float(self.force),
            "torque": float(self.torque),
            **(self.info or {}),
        }


Task = BallTask | PolytopeTask | GravityTask


def gravity_task(
    surface: Any,
    mass: float,
    direction: object = (0.0, 0.0, -1.0),
    *,
    grip_force: float,
    force: float = 0.0,
    torque: float = 0.0,
) -> GravityTask:
    """The TWS of holding ``surface``'s object against its weight, with bounded disturbances.

    Parameters
    ----------
    surface : Surface
        Its centre of mass (of the closed mesh; the area centroid of an open one) is where the
        weight acts; the torque is taken about the surface's wrench origin and divided by its
        ``lambda``.
    mass : float
        Kilograms; the weight is ``mass * 9.81`` newtons along ``direction``.
    direction : (3,) float
        Gravity's direction in the mesh frame (normalised), default ``-z``.
    grip_force : float
        The total contact force the fingers apply, newtons; required, since it has no neutral
        value. The wrenches' forces are fractions of it (every primitive force has length 1),
        so the weight enters the TWS as ``mass * 9.81 / grip_force`` and a task that fits at
        20 N may not fit at 5 N.
    force : float
        Bound on the disturbance force, newtons.
    torque : float
        Bound on the disturbance torque, newton x mesh unit (N mm on a millimetre mesh).
    """
    from ._validate import real

    m = real("the mass", mass, minimum=0.0, open_minimum=True)
    g = real("the grip force", grip_force, minimum=0.0, open_minimum=True)
    fd = real("the disturbance force", force, minimum=0.0)
    td = real("the disturbance torque", torque, minimum=0.0)
    d = np.asarray(direction, dtype=float).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or not np.linalg.norm(d) > 0:
        raise InputError(f"the gravity direction must be a non-zero 3-vector, not {direction!r}")
    d = d / np.linalg.norm(d)
    import trimesh

    solid = trimesh.Trimesh(surface.vertices, surface.faces, process=False)  # after the scale
    if solid.is_watertight and abs(float(solid.volume)) > 0:
        com = np.asarray(solid.center_mass, dtype=float)
    else:
        com = np.asarray(solid.centroid, dtype=float)
    lam = float(surface.lam)
    weight = m * GRAVITY * d  # newtons
    # the grasp must supply the opposite of the weight's wrench about the origin
    f0 = -weight / g
    t0 = -np.cross(com - np.asarray(surface.origin, dtype=float), weight) / (g * lam)
    info = {
        "mass": m, "direction": d.tolist(), "grip_force": g, "gravity": GRAVITY,
        "center_of_mass": com.tolist(), "disturbance_force_N": fd,
        "disturbance_torque": td,
    }  # fmt: skip
    return GravityTask(np.concatenate([f0, t0]), fd / g, td / (g * lam), info)


def _halfspaces_to_vertices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Vertices of the bounded, full-dimensional ``{w : A w <= b}``."""
    from scipy.optimize import linprog
    from scipy.spatial import HalfspaceIntersection, QhullError

    norms = np.linalg.norm(A, axis=1)
    if not np.all(norms > 0):
        raise InputError("a task row of A is zero")
    A, b = A / norms[:, None], b / norms
    # Chebyshev centre: max t  s.t.  A w + t <= b (unit rows); bounded box keeps the LP bounded
    c = np.zeros(7)
    c[6] = -1.0
    res = linprog(c, A_ub=np.hstack([A, np.ones((len(A), 1))]), b_ub=b,
                  bounds=[(None, None)] * 6 + [(0, None)], method="highs")  # fmt: skip
    if res.status == 3:
        raise InputError("the task polytope A w <= b is unbounded: add rows that close it")
    if res.status != 0 or not res.x[6] > 1e-12:
        raise InputError(
            "the task polytope A w <= b is empty or flat: give a flat task as wrenches instead"
        )
    try:
        with np.errstate(all="ignore"):  # an open polytope's "vertices" at infinity
            hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), res.x[:6])
    except QhullError as exc:
        raise InputError(f"the task polytope A w <= b could not be converted: {exc}") from None
    V = hs.intersections
    if not np.all(np.isfinite(V)) or np.abs(V).max() > 1e12:
        raise InputError("the task polytope A w <= b is unbounded: add rows that close it")
    return np.unique(np.round(V, 12), axis=0)


def _read_task_rows(path: str) -> tuple[str, object]:
    import csv
    import json
    import os

    if not os.path.isfile(path):
        raise InputError(f"task file not found: {path}")
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    if path.lower().endswith(".json") or text.lstrip().startswith(("{", "[")):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"task file {path}: not valid JSON ({exc})") from None
        return "json", doc
    rows = []
    for row in csv.reader(line for line in text.splitlines() if not line.lstrip().startswith("#")):
        cells = [c.strip() for c in row if c.strip() != ""]
        if not cells:
            continue
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            if rows:
                raise InputError(f"task file {path}: a row is not numbers: {row}") from None
            continue  # a header line
    return "csv", rows


def load_task(path: str) -> PolytopeTask:
    """A polytope TWS from a JSON or CSV file, in the wrenches' units (see the module).

    - JSON ``{"wrenches": [[fx, fy, fz, tx, ty, tz], ...]}`` or a bare list of such rows: the
      TWS is their convex hull (V-representation).
    - JSON ``{"A": [[...6 numbers], ...], "b": [...]}``: the TWS is ``{w : A w <= b}``
      (H-representation; bounded and full-dimensional), converted to its vertices.
    - CSV: rows of 6 numbers are wrenches, rows of 7 are ``a_1 .. a_6, b``; a header line and
      ``#`` comments are skipped.

    Raises
    ------
    InputError
        A missing or malformed file, or an H-representation that is empty, flat or unbounded.
    """
    kind, doc = _read_task_rows(str(path))
    A = b = T = None
    if kind == "json":
        if isinstance(doc, dict) and "wrenches" in doc:
            T = doc["wrenches"]
        elif isinstance(doc, dict) and "A" in doc and "b" in doc:
            A, b = doc["A"], doc["b"]
        elif isinstance(doc, list):
            T = doc
        else:
            raise InputError(
                f'task file {path}: expected {{"wrenches": [...]}} or {{"A": ..., "b": ...}}'
            )
    else:
        rows: list[list[float]] = doc  # type: ignore[assignment]
        widths = {len(r) for r in rows}
        if widths == {6}:
            T = rows
        elif widths == {7}:
            M = np.asarray(rows, dtype=float)
            A, b = M[:, :6], M[:, 6]
        else:
            raise InputError(
                f"task file {path}: every row needs 6 numbers (a wrench) or 7 (a row of A, then b)"
            )
    try:
        if T is not None:
            return PolytopeTask(np.asarray(T, dtype=float))
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"task file {path}: the entries must be numbers") from None
    if A.ndim != 2 or A.shape[1] != 6 or len(A) != len(b) or len(A) < 7:
        raise InputError(f"task file {path}: A must be (k, 6) with k >= 7 rows and b (k,)")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        raise InputError(f"task file {path}: A and b must be finite")
    return PolytopeTask(_halfspaces_to_vertices(A, b))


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
