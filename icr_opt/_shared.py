"""Who fills a shared zone: the rules of ``docs/conventions.md``, "Shared points".

Where the patches of several fingers overlap, a shared point's wrenches enter the grasp once per
finger, but the guarantee of parallel shifting asks only that every search zone hold *some*
wrench of the new grasp, whichever finger supplies it. So each zone may be given to one finger:

- ``nearest`` (``paper``): the finger whose centre is nearest (Euclidean) to the zone's contact
  point, among the fingers whose patch holds it; ties go to the lower finger index.
- ``icrcpp``: icrcpp's rule. The hull input is each finger's patch in finger order, each patch in
  the breadth-first order in which it was found (neighbours in ascending index, as icrcpp sorts
  them), repeats included; the zone of a vertex belongs to the finger whose copy qhull kept.
- ``every``: every finger whose patch holds the point (sound, but stricter than needed).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import scipy.sparse as sp

from ._sparse import csr

__all__ = ["breadth_first_patch", "overlapping", "nearest_owner", "fingers_of_owner"]


def breadth_first_patch(graph: sp.csr_matrix, center: int, members: np.ndarray) -> np.ndarray:
    """The patch ``members`` of ``center`` in breadth-first order from the centre, through
    members only, neighbours in ascending index (icrcpp's ``Patch`` constructor)."""
    inside = set(int(m) for m in members)
    order = [int(center)]
    seen = {int(center)}
    queue = deque(order)
    ptr, idx = graph.indptr, graph.indices
    while queue:
        v = queue.popleft()
        for n in sorted(idx[ptr[v] : ptr[v + 1]].tolist()):
            if n in inside and n not in seen:
                seen.add(n)
                order.append(n)
                queue.append(n)
    if len(order) != len(inside):  # a patch is connected through its members by construction
        raise AssertionError("a patch is not connected through its own vertices")
    return np.asarray(order, dtype=np.int64)


def overlapping(sizes: np.ndarray, n_grasp: int) -> bool:
    """Whether patches of these sizes, whose union has ``n_grasp`` points, share a point."""
    return int(np.sum(sizes)) > int(n_grasp)


def nearest_owner(
    vertices: np.ndarray, centers: np.ndarray, membership: sp.csr_matrix, pts: np.ndarray
) -> np.ndarray:
    """``(len(pts),)`` int64: for each contact point ``pts[z]``, the finger of the nearest centre
    among the fingers whose patch holds it (``membership[f, s]``), ties to the lower index."""
    holds = membership[:, pts].toarray().astype(bool)  # (F, nz)
    d = np.linalg.norm(vertices[pts][None, :, :] - vertices[centers][:, None, :], axis=2)
    d[~holds] = np.inf
    owner = np.argmin(d, axis=0)  # the first of equal distances: the lower finger
    if not holds[owner, np.arange(len(pts))].all():
        raise AssertionError("a zone's point lies in no patch")
    return owner.astype(np.int64)


def fingers_of_owner(owner: np.ndarray, n_fingers: int) -> sp.csr_matrix:
    """The ``(F, nz)`` boolean finger -> zone incidence where zone ``z`` belongs to ``owner[z]``
    alone; each finger's zones ascending."""
    owner = np.asarray(owner, dtype=np.int64)
    order = np.argsort(owner, kind="stable").astype(np.int64)
    indptr = np.zeros(n_fingers + 1, dtype=np.int64)
    indptr[1:] = np.cumsum(np.bincount(owner, minlength=n_fingers))
    return csr(np.ones(len(order), bool), order, indptr, (n_fingers, len(owner)))
