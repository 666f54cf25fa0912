"""Checks made before a run starts: parameters that fit the mesh, and a hull that fits in memory.

- A mesh that looks like metres (bounding-box diagonal under 1) with a radius that looks like
  millimetres (0.5 or more) gets a hint to use ``--scale 1000``.
- A patch radius larger than the object (its bounding-box diagonal) is refused: every patch
  would cover it all.
- A grasp whose hull is estimated (:func:`icr_opt.guard.estimate_hull`) to need more memory than
  the machine has available is refused.
- A centre whose edges are longer than the patch radius gets a warning: its patch is a single
  point or a sliver.

Each refusal is an :class:`~icr_opt.exceptions.ICRError` that ``force=True`` (``--force``)
turns off; an explicit ``max_facets`` replaces the memory check by its own limit. Messages
name the options as the caller spells them: ``style="cli"`` (``--force``) or ``"job"`` (a
batch job's field, ``force``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from .exceptions import HullTooLarge, InputError

__all__ = [
    "available_memory",
    "check_radius",
    "check_hull_memory",
    "check_patch_edges",
    "ScaleHintWarning",
    "CoarseMeshWarning",
]

#: A radius at least this large on a metres-looking mesh looks like millimetres.
MM_LOOKING_RADIUS = 0.5


class ScaleHintWarning(UserWarning):
    """The mesh looks like metres but a radius looks like millimetres."""


class CoarseMeshWarning(UserWarning):
    """Edges around a centre are longer than the patch radius."""


def available_memory() -> int | None:
    """Bytes of memory available now: ``MemAvailable`` of ``/proc/meminfo``, lowered to the
    cgroup's remaining limit where one is set; None where neither can be read."""
    found: list[int] = []
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ),
    ):
        try:
            with open(limit_file, encoding="ascii") as fh:
                text = fh.read().strip()
            if text == "max":
                continue
            with open(usage_file, encoding="ascii") as fh:
                used = int(fh.read().strip())
            limit = int(text)
            if limit < 1 << 60:  # cgroup v1 writes a huge number for "no limit"
                found.append(max(0, limit - used))
        except (OSError, ValueError):
            continue
    if not found and hasattr(os, "sysconf"):
        try:
            found.append(int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE")))
        except (OSError, ValueError):
            pass
    return min(found) if found else None


def _option(name: str, style: str) -> str:
    """Option ``name`` (``max_facets``) as the caller spells it: ``--max-facets`` on the
    command line, ``max_facets`` in a batch job."""
    return "--" + name.replace("_", "-") if style == "cli" else name


def _diagonal(surface: Any) -> float:
    return float(np.linalg.norm(np.ptp(surface.vertices, axis=0)))


def check_radius(
    surface: Any,
    radius: float,
    what: str = "--patch-radius",
    force: bool = False,
    style: str = "cli",
) -> None:
    """The scale hint and the refusal of a radius larger than the object (see the module)."""
    if not radius > 0:
        return
    diag = _diagonal(surface)
    metres = diag < 1.0
    scale, forced = f"{_option('scale', style)} 1000", _option("force", style)
    hint = (
        f"the mesh looks like metres (bounding-box diagonal {diag:.3g}) and {what} {radius:g} "
        f"like millimetres: use {scale}"
    )
    if radius > diag and not force:
        raise InputError(
            f"{what} {radius:g} is larger than the object (bounding-box diagonal {diag:.3g}): "
            + (
                f"the mesh looks like metres and the radius like millimetres: use {scale}, or "
                if metres
                else "give a smaller radius, or "
            )
            + f"{forced} to go on anyway"
        )
    if metres and radius >= MM_LOOKING_RADIUS:
        warnings.warn(hint, ScaleHintWarning, stacklevel=2)


def check_patch_edges(surface: Any, centers: Sequence[int], radius: float) -> list[int]:
    """Warn for every centre whose incident edges are mostly longer than ``radius`` (> 0); returns
    those centres."""
    if not radius > 0:
        return []
    g = surface.graph
    coarse = []
    for f, c in enumerate(centers):
        lengths = g.data[g.indptr[c] : g.indptr[c + 1]]
        if len(lengths) and float(np.median(lengths)) > radius:
            coarse.append(int(c))
            warnings.warn(
                f"finger {f + 1} (vertex {int(c)}): the edges around it are {np.median(lengths):.3g} "
                f"long (median), longer than the patch radius {radius:g}: its patch is a single "
                "point or a sliver; remesh finer or raise the patch radius",
                CoarseMeshWarning,
                stacklevel=2,
            )
    return coarse


def check_hull_memory(
    surface: Any,
    centers: Sequence[int],
    *,
    patch_radius: float,
    n_wrenches: int,
    patch_metric: str | None = None,
    max_facets: int | None = None,
    force: bool = False,
    available: int | None = None,
    style: str = "cli",
) -> Any:
    """Refuse a grasp whose GWS hull is estimated above the available memory.

    ``n_wrenches`` is the number of primitive wrenches per point. The patches are formed here
    (cheap) to count the grasp's points. With ``max_facets`` the library's own limit applies
    instead (:func:`icr_opt.guard.check_hull_size`); with ``force`` nothing is refused.

    Returns
    -------
    HullEstimate of the patch grasp's hull.

    Raises
    ------
    HullTooLarge
    """
    from .contact import compute_patches
    from .guard import _bytes, estimate_hull

    I = surface.check_indices(centers)
    r = float(patch_radius)
    metric = patch_metric or surface.conventions.patch_metric
    if r > 0:
        pt = compute_patches(
            surface.graph, surface.vertices, I, r, metric, surface.valid, symmetric=True
        )
        points = len(np.unique(pt.matrix.indices))
    else:
        points = len(I)
    est = estimate_hull(points * int(n_wrenches))
    if force or max_facets is not None:
        return est
    avail = available_memory() if available is None else available
    if avail is not None and est.memory_bytes > avail:
        raise HullTooLarge(
            f"the grasp wrench space: {est.describe()}, more than the {_bytes(avail)} of memory "
            f"available; use a smaller patch radius or fewer cone edges (is "
            f"{_option('scale', style)} right?), or {_option('max_facets', style)} N / "
            f"{_option('force', style)} to go on"
        )
    return est
