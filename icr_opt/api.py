"""High-level library calls behind the CLI commands."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .grasp import grasp_spaces
from .surface import Surface

__all__ = ["grasp_quality"]


def grasp_quality(
    surface: Surface,
    centers: Sequence[int] | np.ndarray,
    *,
    mu: float = 1.0,
    cone_edges: int = 8,
    patch_radius: float = 0.0,
    solver: str | None = None,
    object_name: str | None = None,
    scale: float = 1.0,
    crosscheck: bool = True,
    max_facets: int | None = None,
    soft_mu: float | None = None,
) -> dict[str, Any]:
    """Quality of a (patch) grasp: the ``prototype``, ``gws``, ``conventions`` and ``parameters``
    keys of the contract's JSON, plus the LP cross-check report.

    ``surface`` is a :class:`~icr_opt.surface.Surface`, a ``trimesh.Trimesh`` or a mesh path (the
    last two with the default ``paper`` conventions).

    A grasp that is not force closure is an answer (``force_closure: false``, radius 0).
    ``soft_mu`` adds the soft-finger torsional wrenches (:class:`icr_opt.contact.ContactModel`).
    """
    from ._inputs import as_surface, check_region_options
    from .backends import DEFAULT_LP
    from .quality import crosscheck_hull, force_closure_lp, inscribed_ball

    surface = as_surface(surface)
    check_region_options(solver=solver, object_name=object_name, max_facets=max_facets)
    if solver is not None:
        from .backends import get_backend

        get_backend(solver)
    g = grasp_spaces(
        surface, centers, mu=mu, cone_edges=cone_edges, patch_radius=patch_radius,
        max_facets=max_facets, soft_mu=soft_mu,
    )  # fmt: skip
    I, pt, G, gws_I, gws = g.centers, g.patches, g.grasp, g.gws_I, g.gws
    conv = surface.conventions
    solver = solver or DEFAULT_LP
    ball = inscribed_ball(gws, solver)
    fc = force_closure_lp(gws.W, solver)
    cc = crosscheck_hull(gws, solver) if crosscheck else None
    c = conv.as_dict()
    c.update(origin=[float(x) for x in surface.origin], origin_spec=c["origin"],
             **{"lambda": float(surface.lam)})  # fmt: skip
    return {
        "object": object_name or surface.name,
        "conventions": c,
        "parameters": {
            "mu": float(mu),
            "cone_edges": int(cone_edges),
            "patch_radius": float(patch_radius),
            "solver": solver,
            "scale": float(scale),
            "soft_mu": None if soft_mu is None else float(soft_mu),
        },  # fmt: skip
        "centers": [int(x) for x in I],
        "patch_sizes": [len(pt[f]) for f in range(len(I))],
        "prototype": {
            "inscribed_radius": gws_I.inscribed_radius,
            "force_closure": gws_I.force_closure,
            "rank": gws_I.rank,
        },  # fmt: skip
        "gws": {
            "points": int(len(G)),
            "wrenches": int(len(gws.W)),
            "vertices": int(len(gws.vertices)),
            "facets": gws.n_facets,
            "simplicial_facets": gws.n_simplices,
            "inscribed_radius": gws.inscribed_radius,
            "epsilon_lp": ball.epsilon,
            "chebyshev_radius": ball.chebyshev_radius,
            "chebyshev_center": ball.chebyshev_center.tolist(),
            "force_closure": bool(fc.force_closure and gws.force_closure),
            "rank": fc.rank,
            "min_weight": fc.min_weight,
        },
        "crosscheck": cc.as_dict() if cc is not None else None,
    }
