"""Shared fixtures: the icrcpp reference models and vectors, and small analytic grasps."""

from __future__ import annotations

import functools
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

#: The icrcpp reference models and vectors: $ICR_REFERENCE_DATA, else the copy in tests/data.
DATA = Path(os.environ.get("ICR_REFERENCE_DATA", Path(__file__).parent / "data" / "icrcpp"))


def have_reference() -> bool:
    return (DATA / "vectors.json").is_file()


requires_reference = pytest.mark.skipif(
    not have_reference(), reason=f"reference data not found at {DATA}"
)


@functools.cache
def reference_vectors() -> list[dict]:
    if not have_reference():
        return []
    return json.loads((DATA / "vectors.json").read_text())["vectors"]


@functools.cache
def reference_surface(model: str, profile: str = "icrcpp"):
    from icr_opt.surface import Surface

    return Surface.load(DATA / f"{model}.obj", profile)


def vector_id(v: dict) -> str:
    return f"{v['model']}-r{v['patch_radius']:g}-{v['inclusion']}"


@pytest.fixture(scope="session")
def box_surface():
    """A 2 x 2 x 2 box (subdivided), paper conventions, origin at its centre."""
    import trimesh

    from icr_opt.surface import Surface

    mesh = trimesh.creation.box(extents=(2.0, 2.0, 2.0)).subdivide().subdivide()
    return Surface.from_mesh(mesh, "paper", name="box")


def face_center_index(surface, axis: int, sign: float) -> int:
    target = np.zeros(3)
    target[axis] = sign
    return int(np.argmin(np.linalg.norm(surface.points - target, axis=1)))
