"""Every numerical tolerance of icr_opt, named, in one place (trimesh ``constants.tol`` pattern).

Tolerances are passed explicitly to the functions that use them; nothing reads this module at a
distance except as a default value.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Tolerances", "tol"]


@dataclass(frozen=True)
class Tolerances:
    #: Rodrigues rotation: angle below which R = I, or within which of pi R = diag(1, -1, -1).
    rotation_angle: float = 1e-10
    #: A normal shorter than this is undefined.
    normal_length: float = 1e-12
    #: Edge-metric patch: relative slack, ``delta <= r (1 + patch_relative)``.
    patch_relative: float = 1e-9
    #: Singular values below ``rank_relative * s_max`` count as zero in the rank test.
    rank_relative: float = 1e-9
    #: Two facet hyperplanes are the same when normals and offsets agree to this.
    facet_merge: float = 1e-9
    #: Zone constraint ``a . w - rho >= zone_slack`` counts as met (0: none, as in icrcpp).
    zone_slack: float = 0.0
    #: Feasibility tolerance used when reading LP answers (slack on a . w >= rho).
    lp_feasibility: float = 1e-9
    #: The compiled LP (``certify``) settles a Proposition 1 LP as infeasible only when its Farkas
    #: vector shows every convex combination missing a facet by more than this; closer calls go
    #: to the solver, whose own feasibility tolerance (1e-6 for DAQP and Gurobi) decides them.
    lp_certificate: float = 1e-5
    #: A solver's ``optimal`` counts only when its ``x`` meets every constraint of the problem
    #: within this, relative to ``1 + max |x|``: DAQP's (and Gurobi's) own primal feasibility
    #: tolerance. First-order solvers at their default accuracy (OSQP 1e-3) do not meet it.
    lp_answer: float = 1e-6
    #: Cross-check: a discrepancy above this between hull and LP fails the check.
    crosscheck: float = 1e-7


tol = Tolerances()
