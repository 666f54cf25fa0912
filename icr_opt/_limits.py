"""Bounds that refuse absurd sizes before anything is allocated or run.

Each check says what the request would cost and why it is refused, in one line:

- coordinates (after ``scale``) beyond :data:`MAX_COORDINATE`, where squares and cubes of lengths
  (areas, volumes, the centre of mass) would overflow a float;
- more cone edges than :data:`MAX_CONE_EDGES`, or a wrench table or a centre-point hull that the
  machine's memory cannot hold (:func:`check_wrench_budget`);
- more family members to certify than :data:`MAX_FAMILY_SAMPLES`, or a prototype search of more
  random grasps or climbs than :data:`MAX_PROTOTYPE_SAMPLES` and :data:`MAX_PROTOTYPE_STARTS`;
- a seed that is not a non-negative integer.
"""

from __future__ import annotations

import math
import numbers
import os
from typing import Any

from .exceptions import InputError

__all__ = [
    "MAX_COORDINATE",
    "MAX_CONE_EDGES",
    "MAX_FAMILY_SAMPLES",
    "MAX_PROTOTYPE_SAMPLES",
    "MAX_PROTOTYPE_STARTS",
    "memory_bytes",
    "check_wrench_budget",
    "check_family_size",
    "check_seed",
    "check_cli_numbers",
]

#: Largest coordinate magnitude a mesh may have after scaling: its cube (volumes) stays far
#: below the float range (1e308), its inverse square far above the smallest float.
MAX_COORDINATE = 1e50
#: More friction cone edges than this describe no physical cone better than fewer do, and their
#: wrench tables and hulls would not fit in memory.
MAX_CONE_EDGES = 10_000
#: Certifying a family member takes a hull and an LP (a millisecond or more each).
MAX_FAMILY_SAMPLES = 1_000_000
#: A prototype search scores each random grasp on a small hull (a millisecond or so) and climbs
#: from the best ones (a hull per step, tens of steps): bounds far above any useful search.
MAX_PROTOTYPE_SAMPLES = 1_000_000
MAX_PROTOTYPE_STARTS = 100_000
#: Seconds a family member takes at least (stage 1: a small hull and one LP).
SECONDS_PER_MEMBER = 1e-3


def memory_bytes() -> int:
    """The machine's physical memory in bytes (16 GiB when it cannot be read)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 16 << 30


def _gib(n: float) -> str:
    return f"{n / (1 << 30):.3g} GiB"


def check_wrench_budget(n_points: int, wrenches_per_point: int, n_centres: int) -> None:
    """Refuse a wrench table ``(n_points, K, 6)`` or a centre-point hull too big for memory.

    The table holds every vertex's ``K`` primitive wrenches (48 bytes each, twice over while it
    is built); the centre-point hull ``GWS_I`` has ``n_centres * K`` wrenches, and its facet
    count and memory follow :func:`icr_opt.guard.estimate_hull`.
    """
    from .guard import estimate_hull

    total = memory_bytes()
    table = 2 * 48 * int(n_points) * int(wrenches_per_point)
    if table > total // 2:
        raise InputError(
            f"{wrenches_per_point} wrenches per point on {n_points} vertices need a wrench table "
            f"of about {_gib(table)}, more than half of this machine's {_gib(total)}: use fewer "
            "cone edges"
        )
    est = estimate_hull(int(n_centres) * int(wrenches_per_point))
    if est.memory_bytes > total:
        raise InputError(
            f"the centre-point hull of {est.n_wrenches} wrenches would need about "
            f"{_gib(est.memory_bytes)} (estimate), more than this machine's {_gib(total)}: use "
            "fewer cone edges"
        )


def check_family_size(n: Any, what: str = "the number of family members n") -> int:
    """``n`` as an int in ``0 .. MAX_FAMILY_SAMPLES``."""
    from ._validate import integer

    k = integer(what, n, minimum=0)
    if k > MAX_FAMILY_SAMPLES:
        hours = k * SECONDS_PER_MEMBER / 3600
        raise InputError(
            f"{what} = {k} is too many: at a millisecond or more each they would take over "
            f"{hours:.3g} hours; at most {MAX_FAMILY_SAMPLES}"
        )
    return k


def check_seed(seed: Any, what: str = "seed") -> int | None:
    """A random seed: None or a non-negative integer (not a bool, not a float)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InputError(f"{what} must be a non-negative integer, not {seed!r}")
    if seed < 0:
        raise InputError(f"{what} must be a non-negative integer, not {seed}")
    return int(seed)


def check_cli_numbers(a: Any) -> None:
    """The numeric options of ``quality`` and ``regions`` that need more than argparse checks:
    bounds, a seed, the backends named (checked even when no LP needs them)."""
    if a.cone_edges > MAX_CONE_EDGES:
        raise InputError(
            f"--cone-edges must be at most {MAX_CONE_EDGES}, got {a.cone_edges} (its wrench "
            "tables and hulls would not fit in memory)"
        )
    if not (math.isfinite(a.scale) and a.scale <= MAX_COORDINATE):
        raise InputError(f"--scale must be at most {MAX_COORDINATE:g}, got {a.scale:g}")
    verify = getattr(a, "verify", None)
    if verify is not None:
        if verify < 0:
            raise InputError(f"--verify must be >= 0, got {verify}")
        check_family_size(verify, "--verify")
    seed = getattr(a, "seed", None)
    if seed is not None:
        check_seed(seed, "--seed")
    if a.solver is not None:
        from .backends import get_backend

        get_backend(a.solver)
    fallback = getattr(a, "fallback_solver", None)
    if fallback is not None:
        from .backends import get_backend

        get_backend(fallback)
