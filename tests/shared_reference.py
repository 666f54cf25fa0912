"""An independent, slow reference of icrcpp's rule for shared zones (``docs/conventions.md``).

Patches by icrcpp's own breadth-first search, the hull input in icrcpp's order with repeats,
scipy's qhull called directly, zones from the raw simplices, each zone owned by the finger whose
copy of the wrench qhull kept, and Algorithm 1 with the simple test, point by point in numpy.
It shares with icr_opt only the surface and its primitive wrenches.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def bfs_patch(surface, center: int, r: float) -> list[int]:
    """icrcpp's ``Patch``: breadth first from the centre, neighbours ascending, a vertex joins
    when it lies within Euclidean distance r of the centre."""
    g = surface.graph
    V = surface.vertices
    order, state = [center], {center: True}
    queue = deque([center])
    while queue:
        v = queue.popleft()
        for n in sorted(g.indices[g.indptr[v] : g.indptr[v + 1]].tolist()):
            if n in state:
                continue
            ok = bool(np.linalg.norm(V[center] - V[n]) <= r)
            state[n] = ok
            if ok:
                order.append(n)
                queue.append(n)
    return order


def hull_zones(W: np.ndarray, patches: list[list[int]], rho: float):
    """The hull of the patches' wrenches in icrcpp's order; per finger, its zones as
    ``(A, rho)`` constraint blocks ``A w >= rho``."""
    K = W.shape[1]
    rows = np.concatenate([W[p].reshape(-1, 6) for p in patches])
    finger = np.concatenate([np.full(len(p) * K, f) for f, p in enumerate(patches)])
    for opt in ("Q0", "Qx", "Qx Q12"):
        try:
            h = ConvexHull(rows, qhull_options=opt)
            break
        except QhullError:
            continue
    normals = h.equations[:, :6] / np.linalg.norm(h.equations[:, :6], axis=1, keepdims=True)
    flat = h.simplices.ravel()
    facet_of = np.repeat(np.arange(len(h.simplices)), h.simplices.shape[1])
    order = np.argsort(flat, kind="stable")
    verts, starts = np.unique(flat[order], return_index=True)
    zones: list[list[np.ndarray]] = [[] for _ in patches]
    for v, facets in zip(verts, np.split(facet_of[order], starts[1:]), strict=True):
        zones[int(finger[v])].append(normals[np.unique(facets)])
    return zones


def _fill_table(W: np.ndarray, zones: list[np.ndarray], rho: float):
    """``fill(s)``: which of the zones point ``s`` fills by Corollary 1 (some primitive wrench
    meets every constraint of the zone), as a boolean vector, memoised per point. Each zone's
    first row rejects most wrenches; the survivors are checked on every row."""
    first = np.array([z[0] for z in zones]).reshape(-1, 6)
    memo: dict[int, np.ndarray] = {}

    def fill(s: int) -> np.ndarray:
        if s not in memo:
            out = np.zeros(len(zones), bool)
            for z in np.flatnonzero(((first @ W[s].T - rho) >= 0).any(axis=1)):
                out[z] = bool(((W[s] @ zones[z].T - rho) >= 0).all(axis=1).any())
            memo[s] = out
        return memo[s]

    return fill


def regions(surface, W: np.ndarray, centers, r: float, rho: float) -> list[list[int]]:
    """Algorithm 1 with the simple test, icrcpp's rule for shared zones."""
    patches = [bfs_patch(surface, c, r) for c in centers]
    zones = hull_zones(W, patches, rho)
    g = surface.graph
    out = []
    for f, c in enumerate(centers):
        fill = _fill_table(W, zones[f], rho)

        def passes(z: int, fill=fill, nz: int = len(zones[f])) -> bool:
            covered = np.zeros(nz, bool)
            for s in bfs_patch(surface, z, r):
                covered |= fill(s)
            return bool(covered.all())

        region, seen, queue = [c], {c}, deque([c])
        while queue:
            v = queue.popleft()
            for n in g.indices[g.indptr[v] : g.indptr[v + 1]].tolist():
                if n not in seen:
                    seen.add(n)
                    if passes(n):
                        region.append(n)
                        queue.append(n)
        out.append(sorted(region))
    return out
