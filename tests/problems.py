"""Shared LP / SOCP test problems with known answers (for backend and solver tests).

Each :class:`Case` builds a fresh problem (containers are mutable) and records the expected
shared status, optimal objective (``nan`` unless optimal) and, where the optimum is unique, x.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from icr_opt.backends.problem import LinearProgram, SecondOrderConeProgram, SOCone

__all__ = ["CASES", "LP_CASES", "SOCP_CASES", "Case"]


@dataclass(frozen=True)
class Case:
    """A problem with its known answer."""

    name: str
    build: Callable[[], LinearProgram]
    status: str
    objective: float = math.nan
    x: tuple[float, ...] | None = None

    @property
    def kind(self) -> str:
        """``"socp"`` or ``"lp"``."""
        return "socp" if self.name.startswith("socp_") else "lp"


def _lp_unique() -> LinearProgram:
    # max x + 2y on x + y <= 4, x + 3y <= 6, x, y >= 0: unique vertex (3, 1), value -5.
    return LinearProgram(
        c=[-1.0, -2.0], A_ub=[[1.0, 1.0], [1.0, 3.0]], b_ub=[4.0, 6.0], lb=[0.0, 0.0]
    )


def _lp_equality_sparse() -> LinearProgram:
    # sparse equality + upper bounds: x3 = 3, x1 = 4 (cheapest first), x2 = 3; 8 + 9 + 3 = 20.
    return LinearProgram(
        c=[2.0, 3.0, 1.0],
        A_eq=sp.csr_matrix([[1.0, 1.0, 1.0]]),
        b_eq=[10.0],
        lb=0.0,
        ub=[4.0, np.inf, 3.0],
    )


def _lp_infeasible() -> LinearProgram:
    # x + y <= 1 and x + y >= 3.
    return LinearProgram(
        c=[1.0, 1.0], A_ub=[[1.0, 1.0], [-1.0, -1.0]], b_ub=[1.0, -3.0], lb=[0.0, 0.0]
    )


def _lp_unbounded() -> LinearProgram:
    # min -x s.t. x - y <= 1, x, y >= 0: the ray (1, 1) is feasible and improving.
    return LinearProgram(c=[-1.0, 0.0], A_ub=[[1.0, -1.0]], b_ub=[1.0], lb=[0.0, 0.0])


def _lp_degenerate() -> LinearProgram:
    # min x + y s.t. x + y >= 1 (twice, the second redundant), 0 <= x, y <= 5: the whole edge
    # x + y = 1 is optimal (value 1) and each of its vertices is degenerate.
    return LinearProgram(
        c=[1.0, 1.0],
        A_ub=[[-1.0, -1.0], [-2.0, -2.0]],
        b_ub=[-1.0, -2.0],
        lb=[0.0, 0.0],
        ub=[5.0, 5.0],
    )


def _lp_feasibility() -> LinearProgram:
    # c = 0: any point with x + y == 1, x - 2y <= 0, x, y >= 0 is optimal, value 0.
    return LinearProgram(
        c=[0.0, 0.0],
        A_ub=[[1.0, -2.0]],
        b_ub=[0.0],
        A_eq=[[1.0, 1.0]],
        b_eq=[1.0],
        lb=[0.0, 0.0],
    )


def _lp_box() -> LinearProgram:
    # bounds only (no constraint rows): min x - y on [-1, 2]^2 at (-1, 2), value -3.
    return LinearProgram(c=[1.0, -1.0], lb=-1.0, ub=2.0)


def _lp_free() -> LinearProgram:
    # no constraints at all: min x - y over R^2 is unbounded.
    return LinearProgram(c=[1.0, -1.0])


def _socp_norm() -> SecondOrderConeProgram:
    # min x s.t. ||(y, z)|| <= x, y = 3, z = 4: x = 5.
    return SecondOrderConeProgram(
        c=[1.0, 0.0, 0.0],
        A_eq=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        b_eq=[3.0, 4.0],
        cones=[SOCone(F=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], g=[0.0, 0.0], h=[1.0, 0.0, 0.0])],
    )


def _socp_disc() -> SecondOrderConeProgram:
    # min y + z on the unit disc ||(y, z)|| <= 1: (y, z) = -(1, 1)/sqrt(2), value -sqrt(2).
    return SecondOrderConeProgram(
        c=[1.0, 1.0],
        cones=[SOCone(F=np.eye(2), g=[0.0, 0.0], h=[0.0, 0.0], d=1.0)],
    )


def _socp_infeasible() -> SecondOrderConeProgram:
    # ||y|| <= x with x <= 1 and y == 2.
    return SecondOrderConeProgram(
        c=[1.0, 0.0],
        A_eq=[[0.0, 1.0]],
        b_eq=[2.0],
        ub=[1.0, np.inf],
        cones=[SOCone(F=[[0.0, 1.0]], g=[0.0], h=[1.0, 0.0])],
    )


_R2 = math.sqrt(0.5)

CASES: dict[str, Case] = {
    c.name: c
    for c in [
        Case("lp_unique", _lp_unique, "optimal", -5.0, (3.0, 1.0)),
        Case("lp_equality_sparse", _lp_equality_sparse, "optimal", 20.0, (4.0, 3.0, 3.0)),
        Case("lp_infeasible", _lp_infeasible, "infeasible"),
        Case("lp_unbounded", _lp_unbounded, "unbounded"),
        Case("lp_degenerate", _lp_degenerate, "optimal", 1.0),
        Case("lp_feasibility", _lp_feasibility, "optimal", 0.0),
        Case("lp_box", _lp_box, "optimal", -3.0, (-1.0, 2.0)),
        Case("lp_free", _lp_free, "unbounded"),
        Case("socp_norm", _socp_norm, "optimal", 5.0, (5.0, 3.0, 4.0)),
        Case("socp_disc", _socp_disc, "optimal", -math.sqrt(2.0), (-_R2, -_R2)),
        Case("socp_infeasible", _socp_infeasible, "infeasible"),
    ]
}
LP_CASES = [name for name, c in CASES.items() if c.kind == "lp"]
SOCP_CASES = [name for name, c in CASES.items() if c.kind == "socp"]
