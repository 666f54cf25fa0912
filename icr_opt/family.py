"""Grasp families (eq. 10): sample members from the regions and certify each by LP.

A member takes one centre ``z_f`` from each region ``C^f``, forms the patches ``P(z_f)`` with the
prototype's radius and metric, builds its GWS and checks with the inscribed-ball LP that the GWS
contains the TWS. The margin is ``epsilon - rho`` for a ball task and
``min_j (b_j - h(a_j))`` for a polytope task.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .contact import compute_patches, wrench_matrix
from .hull import compute_wrench_space
from .task import BallTask
from .tolerances import tol

if TYPE_CHECKING:
    from .regions import Regions

__all__ = ["FamilyReport", "sample_family", "verify_family"]


@dataclass
class FamilyReport:
    """How many sampled members held the task, and by how much."""

    members: np.ndarray  # (n, F) centre indices
    margins: np.ndarray  # (n,)
    held: int
    tolerance: float

    @property
    def n(self) -> int:
        return len(self.margins)

    @property
    def min_margin(self) -> float:
        return float(self.margins.min()) if len(self.margins) else float("nan")

    @property
    def all_held(self) -> bool:
        return self.held == self.n

    def as_dict(self) -> dict[str, object]:
        return {"sampled": self.n, "held": self.held, "min_margin": self.min_margin}


def sample_family(regions: list[np.ndarray], n: int, seed: int = 0) -> np.ndarray:
    """``n`` members, each one centre drawn uniformly from every region; deterministic."""
    rng = np.random.default_rng(seed)
    cols = [rng.choice(np.asarray(r), size=n, replace=True) for r in regions]
    return np.stack(cols, axis=1).astype(np.int64) if cols else np.zeros((n, 0), np.int64)


def verify_family(
    result: Regions,
    n: int = 100,
    *,
    seed: int = 0,
    solver: str | None = None,
    tolerance: float = tol.lp_feasibility,
) -> FamilyReport:
    """Certify ``n`` sampled family members: each GWS must contain the TWS (quality LP)."""
    from .quality import inscribed_ball

    p = result.prototype
    surf = p.surface
    members = sample_family(result.regions, n, seed)
    margins = np.empty(n)
    for k, centres in enumerate(members):
        pt = compute_patches(
            surf.graph, surf.vertices, centres, p.patch_radius, p.patch_metric, surf.valid
        )
        G = np.unique(pt.matrix.indices)
        ws = compute_wrench_space(*wrench_matrix(p.W, G))
        if ws.flat:
            margins[k] = -np.inf
        elif isinstance(p.task, BallTask):
            margins[k] = inscribed_ball(ws, solver).epsilon - p.task.radius
        else:
            margins[k] = float((ws.b - p.task.support(ws.A)).min())
    held = int((margins >= -tolerance).sum())
    return FamilyReport(members, margins, held, tolerance)
