"""Search zones by parallel shifting of the GWS facets (paper Sec. IV-A, [8]).

Every facet hyperplane ``a_j . w = b_j`` is shifted inward to ``a_j . w = rho_j`` (``rho_j = h(a_j)``,
tangent to the TWS). Each GWS vertex ``v`` owns the zone

.. math:: S(v) = \\{ w : a_j \\cdot w \\ge \\rho_j \\;\\forall j \\ni v \\}

and finger ``f`` owns the zones of the vertices that come from points of ``P(I_f)`` (eq. 9).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ._sparse import csr
from .contact import Patches
from .hull import WrenchSpace
from .task import Task

__all__ = ["SearchZones", "compute_search_zones"]


@dataclass
class SearchZones:
    """All search zones of a grasp, stored as sparse incidences.

    Attributes
    ----------
    A : (nf, 6) float
        Facet normals (shared by all zones).
    rho : (nf,) float
        Shifted offsets.
    point_of, edge_of : (nz,) int
        Contact point and cone edge of each zone's GWS vertex.
    fingers : (F, nz) CSR bool
        ``fingers[f, z]``: zone ``z`` belongs to ``S^f``.
    gws : WrenchSpace
        The hull the zones come from.
    facets : (nz, nf) CSR bool
        ``facets[z, j]``: zone ``z`` has the constraint ``a_j . w >= rho_j`` (a property: the
        hull's vertex -> facet incidence, built on first use; the compiled growth reads the
        facet -> vertex side instead).
    """

    A: np.ndarray
    rho: np.ndarray
    point_of: np.ndarray
    edge_of: np.ndarray
    fingers: sp.csr_matrix
    gws: WrenchSpace = field(repr=False)

    @property
    def facets(self) -> sp.csr_matrix:
        return self.gws.incidence

    @property
    def n_zones(self) -> int:
        return int(len(self.point_of))

    def degrees(self) -> np.ndarray:
        """``(nz,)`` int64: how many facet constraints each zone has."""
        return self.gws.vertex_degrees()

    def of_finger(self, f: int) -> np.ndarray:
        """Zone indices of ``S^f``, ascending."""
        m = self.fingers
        return m.indices[m.indptr[f] : m.indptr[f + 1]]

    def constraints(self, z: int) -> tuple[np.ndarray, np.ndarray]:
        """``(A_z, rho_z)`` of zone ``z``: the zone is ``A_z @ w >= rho_z``."""
        m = self.facets
        j = m.indices[m.indptr[z] : m.indptr[z + 1]]
        return self.A[j], self.rho[j]


def compute_search_zones(
    gws: WrenchSpace,
    task: Task,
    patches: list[np.ndarray] | Patches,
    owner: np.ndarray | None = None,
) -> SearchZones:
    """One zone per GWS vertex; zones assigned to fingers by the patch of their point.

    Parameters
    ----------
    gws : WrenchSpace
        The grasp's GWS (not flat).
    task : BallTask or PolytopeTask
    patches : list of (n_f,) int, or Patches
        ``P(I_f)`` per finger. Without ``owner``, a point in two patches gives its zones to both.
    owner : (nz,) int, optional
        The one finger each zone belongs to (a rule of :mod:`icr_opt._shared`).
    """
    rho = task.support(gws.A)
    pts = gws.point_of[gws.vertices]
    if owner is not None:
        from ._shared import fingers_of_owner

        fingers = fingers_of_owner(owner, len(patches))
        return SearchZones(gws.A, rho, pts, gws.edge_of[gws.vertices], fingers, gws)
    from ._zone_kernels import zone_fingers

    if isinstance(patches, Patches):  # already one CSR array pair
        pptr = patches.matrix.indptr.astype(np.int64)
        pidx = patches.matrix.indices.astype(np.int64)
    else:
        pptr = np.zeros(len(patches) + 1, dtype=np.int64)
        pptr[1:] = np.cumsum([len(p) for p in patches])
        parts = [np.asarray(p, dtype=np.int64).ravel() for p in patches]
        pidx = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    indptr, indices = zone_fingers(pts.astype(np.int64, copy=False), pptr, pidx)
    fingers = csr(np.ones(len(indices), bool), indices, indptr, (len(pptr) - 1, len(gws.vertices)))
    return SearchZones(gws.A, rho, pts, gws.edge_of[gws.vertices], fingers, gws)
