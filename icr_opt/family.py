"""Grasp families (eq. 10): sample members from the regions and certify each by LP.

A member takes one centre ``z_f`` from each region ``C^f``, forms the patches ``P(z_f)`` with the
prototype's radius and metric, builds its GWS and checks with the inscribed-ball LP that the GWS
contains the TWS. The margin is ``epsilon - rho`` for a ball task and
``min_j (b_j - h(a_j))`` for a polytope task.

A patch grasp's GWS can have hundreds of thousands of facets, so a member is certified in stages,
each a *sufficient* condition, cheapest first:

1. the hull of the member's centre-point wrenches only (a subset of its grasp's wrenches, so its
   hull lies inside the member's GWS);
2. the hull of the centres plus every ``stride``-th point of each patch (again a subset), for
   ``stride`` in ``strides``, coarsest first;
3. the member's whole GWS (exact).

A member counts as held as soon as a stage's hull contains the TWS; only a member that fails the
full GWS fails. The reported margin is then the margin of the stage that certified it, a lower
bound on the member's true margin (``full=True`` skips stages 1-2 and gives true margins).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .contact import compute_patches, wrench_matrix
from .hull import compute_wrench_space
from .task import BallTask
from .tolerances import tol

__all__ = ["FamilyReport", "sample_family", "verify_family"]


@dataclass
class FamilyReport:
    """How many sampled members held the task, and by how much.

    ``margins[k]`` is the margin of the stage ``stages[k]`` that certified member ``k`` (1: its
    centres, 2: a subsample of its patches, 3: its whole GWS); for a member that failed, it is
    the (negative) margin of its whole GWS.
    """

    members: np.ndarray  # (n, F) centre indices
    margins: np.ndarray  # (n,)
    held: int
    tolerance: float
    stages: np.ndarray | None = None  # (n,) 1, 2 or 3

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
        out: dict[str, object] = {
            "sampled": self.n,
            "held": self.held,
            "min_margin": self.min_margin,
        }
        if self.stages is not None:
            out["certified_by"] = {
                name: int((self.stages == k).sum())
                for k, name in ((1, "centres"), (2, "patch_subsample"), (3, "full_gws"))
            }
        return out


def sample_family(regions: list[np.ndarray], n: int, seed: int = 0) -> np.ndarray:
    """``n`` members, each one centre drawn uniformly from every region; deterministic."""
    rng = np.random.default_rng(seed)
    cols = [rng.choice(np.asarray(r), size=n, replace=True) for r in regions]
    return np.stack(cols, axis=1).astype(np.int64) if cols else np.zeros((n, 0), np.int64)


def _margin(W: np.ndarray, task: object, solver: str | None) -> float:
    """Task margin of ``conv(W)``: ``epsilon - rho`` (ball, by LP) or ``min_j b_j - h(a_j)``."""
    from .quality import inscribed_ball

    ws = compute_wrench_space(W)
    if ws.flat:
        return -np.inf
    if isinstance(task, BallTask):
        return float(inscribed_ball(ws, solver).epsilon - task.radius)
    return float((ws.b - task.support(ws.A)).min())  # type: ignore[attr-defined]


def verify_family(
    result: Any,
    n: int = 100,
    *,
    seed: int = 0,
    solver: str | None = None,
    tolerance: float = tol.lp_feasibility,
    full: bool = False,
    strides: tuple[int, ...] = (16, 8, 4),
) -> FamilyReport:
    """Certify ``n`` sampled family members of ``result`` (a :class:`icr_opt.regions.Regions`,
    which this module does not import: ``regions`` depends on ``family``, not both ways): each
    GWS must contain the TWS (quality LP).

    See the module docstring for the stages; ``full=True`` certifies on the whole GWS only.
    """
    from ._limits import check_family_size, check_seed

    n = check_family_size(n)
    seed = check_seed(seed) or 0
    p = result.prototype
    surf = p.surface
    members = sample_family(result.regions, n, seed)
    margins = np.empty(n)
    stages = np.zeros(n, dtype=np.int64)
    for k, centres in enumerate(members):
        if p.patch_radius > 0 and not full:
            m = _margin(wrench_matrix(p.W, np.unique(centres))[0], p.task, solver)
            if m >= 0:
                margins[k], stages[k] = m, 1
                continue
        pt = compute_patches(
            surf.graph, surf.vertices, centres, p.patch_radius, p.patch_metric, surf.valid,
            symmetric=True,
        )  # fmt: skip
        done = False
        for stride in strides if p.patch_radius > 0 and not full else ():
            sub = np.unique(np.concatenate([centres] + [pt[f][::stride] for f in range(len(pt))]))
            m = _margin(wrench_matrix(p.W, sub)[0], p.task, solver)
            if m >= 0:
                margins[k], stages[k], done = m, 2, True
                break
        if done:
            continue
        margins[k] = _margin(wrench_matrix(p.W, np.unique(pt.matrix.indices))[0], p.task, solver)
        stages[k] = 3
    held = int((margins >= -tolerance).sum())
    return FamilyReport(members, margins, held, tolerance, stages)
