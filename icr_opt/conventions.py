"""The two convention profiles of the numerical contract (``docs/conventions.md``).

==================  ===============================  =====================================
choice              ``paper`` (default)              ``icrcpp``
==================  ===============================  =====================================
origin              centroid (``center_mass`` if     the mesh frame's origin ``(0, 0, 0)``
                    watertight, else ``centroid``)
normals             ``faces``: minus trimesh's       ``file``: the stored vertex normals,
                    area-weighted vertex normals     already pointing inward
centre wrench       no                               yes (the normal force comes first)
patch metric        ``edge`` (eq. 7)                 ``euclidean``
qhull options       ``Qx`` (scipy's default)         ``Q0`` (icrcpp's; ``Qx`` after a
                                                     precision error)
shared zones        ``nearest``: a zone whose point  ``icrcpp``: the finger of the copy
                    lies in several patches belongs  qhull keeps, with each finger's
                    to the finger with the nearest   patch hulled in finger order and
                    centre                           breadth-first order, repeats kept
==================  ===============================  =====================================

Every choice is also its own option: ``Conventions.from_profile("icrcpp", patch_metric="edge")``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any, Literal

import numpy as np

from .exceptions import InputError

__all__ = ["Conventions", "PROFILES", "SHARED_ZONES", "parse_origin"]

OriginSpec = Literal["centroid", "zero"] | tuple[float, float, float]
NormalsSpec = Literal["faces", "file"]
PatchMetric = Literal["edge", "euclidean"]

#: Who fills the zone of a GWS vertex whose contact point lies in several fingers' patches
#: (``docs/conventions.md``, "Shared points"): one finger, by the nearest centre (``nearest``) or by
#: icrcpp's hull input order (``icrcpp``), or every finger that holds the point (``every``,
#: sound but stricter than the guarantee needs).
SHARED_ZONES = ("nearest", "icrcpp", "every")


@dataclass(frozen=True)
class Conventions:
    """Every choice of the contract that changes a region."""

    profile: str = "paper"
    origin: Any = "centroid"  # "centroid", "zero" or a 3-vector
    normals: str = "faces"  # "faces" or "file"
    center_wrench: bool = False
    patch_metric: str = "edge"  # "edge" or "euclidean"
    qhull: str = "Qx"  # the GWS hull's qhull options (with "Qt"); see icr_opt.hull
    shared_zones: str = "nearest"  # one of SHARED_ZONES

    def __post_init__(self) -> None:
        if self.normals not in ("faces", "file"):
            raise InputError(f"normals must be 'faces' or 'file', not {self.normals!r}")
        if self.patch_metric not in ("edge", "euclidean"):
            raise InputError(
                f"patch metric must be 'edge' or 'euclidean', not {self.patch_metric!r}"
            )
        if self.shared_zones not in SHARED_ZONES:
            raise InputError(
                f"shared zones must be one of {list(SHARED_ZONES)}, not {self.shared_zones!r}"
            )
        if not isinstance(self.qhull, str):
            raise InputError(f"qhull options must be a string, not {self.qhull!r}")
        if not (isinstance(self.origin, str) and self.origin in ("centroid", "zero")):
            object.__setattr__(self, "origin", parse_origin(self.origin))

    @classmethod
    def from_profile(cls, profile: str = "paper", **overrides: Any) -> Conventions:
        """The named profile, with any choice overridden (``None`` keeps the profile's)."""
        if profile not in PROFILES:
            raise InputError(
                f"unknown conventions profile {profile!r}; use one of {sorted(PROFILES)}"
            )
        base = PROFILES[profile]
        overrides = {k: v for k, v in overrides.items() if v is not None}
        return replace(base, **overrides) if overrides else base

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if isinstance(self.origin, tuple):
            d["origin"] = list(self.origin)
        return d


def parse_origin(value: Any) -> Any:
    """``"centroid"``, ``"zero"``, a 3-sequence, or ``"x,y,z"`` -> a normalised origin spec."""
    if isinstance(value, str):
        v = value.strip().lower()
        if v in ("centroid", "zero"):
            return v
        if v in ("0", "origin"):
            return "zero"
        parts = v.split(",")
    else:
        parts = list(value)
    try:
        xyz = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        raise InputError(f"origin must be 'centroid', 'zero' or 'x,y,z', not {value!r}") from None
    if len(xyz) != 3 or not np.all(np.isfinite(xyz)):
        raise InputError(f"origin must be three finite numbers, not {value!r}")
    return xyz


PROFILES: dict[str, Conventions] = {
    "paper": Conventions("paper", "centroid", "faces", False, "edge", "Qx", "nearest"),
    "icrcpp": Conventions("icrcpp", "zero", "file", True, "euclidean", "Q0", "icrcpp"),
}
