"""Camera views that show every finger: which centres a direction sees, and views chosen so.

A centre point is *seen* from a direction ``d`` (the orthographic camera looks along ``-d``) when
its outward vertex normal faces the camera (``n . d >= MIN_FACING``) and the ray from the point
towards the camera meets no face of the mesh (Moller-Trumbore, all faces at once in numpy).
:func:`choose_views` picks one view that sees every centre where there is one, else the fewest
views (greedy set cover, at most ``max_views``) that between them see every centre that any
candidate view sees. Candidate views are the ``(elev, azim)`` grid below, in degrees, as
mplot3d's ``view_init`` takes them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "MIN_FACING",
    "CANDIDATE_ELEVATIONS",
    "view_direction",
    "candidate_views",
    "vertex_normals",
    "seen_from",
    "Visibility",
    "visibility",
    "choose_views",
    "finger_view",
]

#: The smallest cosine between a centre's outward normal and the direction to the camera for the
#: centre to count as seen (about 75 degrees off the normal at most): grazing views hide a dot.
MIN_FACING = 0.25
#: Camera elevations tried, best-reading first (a slightly raised camera reads best).
CANDIDATE_ELEVATIONS = (15.0, 30.0, 0.0, 45.0, -15.0, 60.0, -30.0, 75.0, -45.0)
_AZIMUTH_STEP = 15.0


def view_direction(elev: float, azim: float) -> np.ndarray:
    """Unit vector from the scene towards mplot3d's camera at ``(elev, azim)`` (degrees)."""
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def candidate_views() -> tuple[list[tuple[float, float]], np.ndarray]:
    """The candidate cameras ``[(elev, azim), ...]`` and their unit directions ``(k, 3)``."""
    views = [
        (elev, float(azim))
        for elev in CANDIDATE_ELEVATIONS
        for azim in np.arange(-180.0, 180.0, _AZIMUTH_STEP)
    ]
    return views, np.array([view_direction(e, a) for e, a in views])


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Outward, area-weighted unit vertex normals (faces wound outward). (n, 3) float."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    vn = np.zeros_like(V)
    for k in range(3):
        np.add.at(vn, F[:, k], n)
    length = np.linalg.norm(vn, axis=1, keepdims=True)
    return np.divide(vn, length, out=np.zeros_like(vn), where=length > 0)


def seen_from(
    V: np.ndarray,
    F: np.ndarray,
    points: Sequence[int] | np.ndarray,
    dirs: np.ndarray,
    normals: np.ndarray | None = None,
    min_facing: float = MIN_FACING,
) -> np.ndarray:
    """``(p, k)`` bool: vertex ``points[i]`` is seen by an orthographic camera in direction ``k``.

    Seen means facing (``n . d >= min_facing``) and not occluded: the ray from the vertex,
    lifted off the surface by 0.1 % of the object's size along its normal, towards the camera
    hits no face.
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    idx = np.asarray(points, dtype=np.int64).ravel()
    D = np.atleast_2d(np.asarray(dirs, dtype=float))
    vn = vertex_normals(V, F) if normals is None else normals
    size = float(np.ptp(V, axis=0).max()) or 1.0
    N = vn[idx]
    facing = N @ D.T >= min_facing  # (p, k)
    P = V[idx] + 1e-3 * size * N  # (p, 3)
    V0 = V[F[:, 0]]
    e1, e2 = V[F[:, 1]] - V0, V[F[:, 2]] - V0  # (m, 3)
    C = (V0 + V[F[:, 1]] + V[F[:, 2]]) / 3.0
    R2 = np.max([((V[F[:, j]] - C) ** 2).sum(axis=1) for j in range(3)], axis=0)  # (m,)
    out = np.zeros_like(facing)
    eps = 1e-12 * size * size
    for i in range(len(idx)):
        rel = C - P[i]  # (m, 3)
        dist2 = (rel**2).sum(axis=1)
        ahead = rel @ D.T  # (m, k): a face can only occlude where its bounding ball meets the ray
        near = (ahead > -np.sqrt(R2)[:, None]) & (dist2[:, None] - ahead**2 <= R2[:, None])
        for k in np.flatnonzero(facing[i]):
            m = np.flatnonzero(near[:, k])
            if not m.size:
                out[i, k] = True
                continue
            d = D[k]
            a1, a2 = e1[m], e2[m]
            h = np.cross(d, a2)
            a = (a1 * h).sum(axis=1)
            ok = np.abs(a) > eps
            f = np.divide(1.0, a, out=np.zeros_like(a), where=ok)
            s = P[i] - V0[m]
            q = np.cross(s, a1)
            u = f * (s * h).sum(axis=1)
            v = f * (q @ d)
            t = f * (q * a2).sum(axis=1)
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9 * size)
            out[i, k] = not hit.any()
    return out


@dataclass(frozen=True)
class Visibility:
    """Which candidate views see which centres.

    views : list of (elev, azim); dirs : (k, 3) their unit directions; normals : (n, 3) the
    outward vertex normals; centers : (p,) int; seen : (p, k) bool (:func:`seen_from`);
    facing : (p, k) float, ``n . d`` of every centre and view.
    """

    views: list[tuple[float, float]]
    dirs: np.ndarray
    normals: np.ndarray
    centers: np.ndarray
    seen: np.ndarray
    facing: np.ndarray


def visibility(V: np.ndarray, F: np.ndarray, centers: Sequence[int] | np.ndarray) -> Visibility:
    """The :class:`Visibility` table of ``centers`` over the candidate views."""
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    c = np.asarray(centers, dtype=np.int64).ravel()
    views, D = candidate_views()
    vn = vertex_normals(V, F)
    seen = seen_from(V, F, c, D, vn)
    return Visibility(views, D, vn, c, seen, vn[c] @ D.T)


def choose_views(
    vis: Visibility, max_views: int = 2
) -> tuple[list[tuple[float, float]], np.ndarray]:
    """The fewest cameras that see every centre, and the ``(views, centres)`` bool table.

    One view when one sees all centres (the best-scoring such view); else views are added
    greedily, each the one that sees most of the centres not yet seen (the best score on a tie),
    up to ``max_views``. A view's score is the sum of ``sqrt(n . d)`` over the centres it sees
    minus ``0.01 |elev - 25|`` (a slightly raised camera reads best). A centre no candidate sees
    (inside a cavity) is left unseen. Deterministic.
    """
    seen = vis.seen
    if seen.shape[0] == 0:
        return [(20.0, -60.0)], np.zeros((1, 0), dtype=bool)
    elev = np.array([e for e, _ in vis.views])
    score = (np.sqrt(np.clip(vis.facing, 0.0, None)) * seen).sum(axis=0) - 0.01 * np.abs(
        elev - 25.0
    )
    chosen: list[int] = []
    covered = np.zeros(seen.shape[0], dtype=bool)
    reachable = seen.any(axis=1)
    while len(chosen) < max_views and not covered[reachable].all():
        gain = (seen & ~covered[:, None]).sum(axis=0)
        best = int(np.lexsort((-score, -gain))[0])
        chosen.append(best)
        covered |= seen[:, best]
    if not chosen:
        chosen = [int(np.argmax(score))]
    return [vis.views[k] for k in chosen], seen[:, chosen].T.copy()


def finger_view(
    vis: Visibility, finger: int, region: np.ndarray | Sequence[int] = ()
) -> tuple[float, float]:
    """The camera that looks most squarely at one finger's centre (and region) and sees it.

    The direction aimed at is the mean of the centre's normal and its region's mean normal;
    among the candidate views that see the centre, the one closest to it wins, less
    ``0.004 |elev - 20|`` (the closest overall if none sees it).
    """
    n = vis.normals[int(vis.centers[finger])].copy()
    reg = np.asarray(region, dtype=np.int64).ravel()
    if reg.size:
        n = n + vis.normals[reg].mean(axis=0)
    n = n / (np.linalg.norm(n) or 1.0)
    elev = np.array([e for e, _ in vis.views])
    closeness = vis.dirs @ n - 0.004 * np.abs(elev - 20.0)  # a slightly raised camera reads best
    pick = np.where(vis.seen[finger], closeness, closeness - 10.0)
    return vis.views[int(np.argmax(pick))]
