"""icr_opt: independent contact regions with a patch contact model, as optimisation problems.

The pipeline, one module a step::

    surface -> contact (cones, patches) -> hull (H-rep, LP cross-check) -> quality
            -> task -> zones -> inclusion (simple | exact LP | SOCP) -> regions -> family

``import icr_opt`` is fast: cvxpy and the solvers are imported only when a backend is used, and
the public names below are loaded on first access.

Example
-------
>>> import icr_opt
>>> surf = icr_opt.Surface.load("cup.obj")                          # doctest: +SKIP
>>> res = icr_opt.compute_regions(surf, [11, 113, 531], mu=1.0, alpha=0.56,
...                               patch_radius=6.0)                 # doctest: +SKIP
>>> res.sizes, res.verify_family(100).held                          # doctest: +SKIP
>>> g = icr_opt.prototype(surf, fingers=4)      # a prototype with a large d_I  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import Any

from .exceptions import (
    BackendError,
    BackendNotFound,
    HullTooLarge,
    ICRError,
    InputError,
    MeshError,
    NotForceClosure,
    ProblemError,
    TaskNotContained,
)

__version__ = "0.1.0"

_LAZY = {
    "Conventions": "conventions",
    "Surface": "surface",
    "load_mesh": "surface",
    "ContactModel": "contact",
    "primitive_wrenches": "contact",
    "compute_patches": "contact",
    "WrenchSpace": "hull",
    "compute_wrench_space": "hull",
    "inscribed_ball": "quality",
    "force_closure_lp": "quality",
    "crosscheck_hull": "quality",
    "BallTask": "task",
    "PolytopeTask": "task",
    "SearchZones": "zones",
    "compute_search_zones": "zones",
    "Prototype": "regions",
    "Regions": "regions",
    "build_prototype": "regions",
    "compute_regions": "regions",
    "FamilyReport": "family",
    "verify_family": "family",
    "grasp_quality": "api",
    "load_object": "datasets",
    "prototype": "synthesis",
    "PrototypeGrasp": "synthesis",
    "compute_many": "batch",
}

__all__ = [
    "__version__",
    "ICRError",
    "InputError",
    "MeshError",
    "ProblemError",
    "BackendNotFound",
    "BackendError",
    "NotForceClosure",
    "TaskNotContained",
    "HullTooLarge",
    *sorted(_LAZY),
]


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'icr_opt' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
