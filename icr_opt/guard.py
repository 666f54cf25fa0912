"""Resource guard: how big a grasp wrench space hull will be, said before qhull starts.

A patch grasp with large patches has many primitive wrenches, and the number of facets of their
6-D convex hull grows faster than linearly. qhull keeps every facet in memory, so a grasp of a
few thousand wrenches can take minutes and gigabytes. :func:`estimate_hull` gives the expected
facet count, memory and time from the wrench count alone; :func:`check_hull_size` warns when the
wrench set is large and raises :class:`~icr_opt.exceptions.HullTooLarge` when the estimate
exceeds a ``max_facets`` limit.

Calibration
-----------
Measured with :func:`icr_opt.hull.compute_wrench_space` on the icrcpp sphere
(``tests/data/icrcpp/sphere.obj``, profile ``icrcpp``, centres 227, 274, 972, 1119, ``L = 6``),
growing the patch radius, each run in a fresh process (peak RSS from ``getrusage``), on the
2-core development machine:

=====  ========  ==========  =========  ==============  =========
r      wrenches  facets      seconds    peak RSS - base  B / facet
=====  ========  ==========  =========  ==============  =========
5      560       113 205     1.8        61 MB           563
10     1 960     777 254     17         399 MB          538
15     3 647     2 214 067   45         1 132 MB        536
20     5 740     5 051 700   92         2 584 MB        536
25     7 315     8 124 503   182        4 155 MB        536
=====  ========  ==========  =========  ==============  =========

A least-squares fit of ``log facets`` on ``log wrenches`` gives ``facets = 3.02 m^1.655``
(every run within 10 %). Memory is ``540`` bytes per facet (qhull's facets and ridges, scipy's
``simplices``, ``equations`` and ``neighbors`` and the facet merging in :mod:`icr_opt.hull`),
time about 20 microseconds per facet on that machine. The sphere is the pessimistic case: every
wrench of a patch on a curved surface is a hull vertex. On flatter patches (the built-in cup,
``r`` = 3, 6, 9 mm, ``L = 8``: 88, 288, 624 wrenches) the formula over-estimates by a factor of
1 to 3. Run ``python -m icr_opt.guard`` to repeat the measurement on another machine.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from .exceptions import HullTooLarge, InputError

__all__ = [
    "HullEstimate",
    "HullSizeWarning",
    "estimate_hull",
    "check_hull_size",
    "check_max_facets",
    "LARGE_WRENCH_SET",
    "FACETS_COEFFICIENT",
    "FACETS_EXPONENT",
    "BYTES_PER_FACET",
    "SECONDS_PER_FACET",
]

#: Above this many wrenches, :func:`check_hull_size` says what the hull will cost.
LARGE_WRENCH_SET = 5000
#: ``facets = FACETS_COEFFICIENT * m ** FACETS_EXPONENT`` for ``m`` wrenches in 6-D (see above).
FACETS_COEFFICIENT = 3.02
FACETS_EXPONENT = 1.655
#: Peak memory per facet, bytes, and time per facet, seconds (2-core development machine).
BYTES_PER_FACET = 540
SECONDS_PER_FACET = 20e-6


class HullSizeWarning(UserWarning):
    """A wrench set is large: the hull will take long and need much memory."""


@dataclass(frozen=True)
class HullEstimate:
    """Expected size of the convex hull of ``n_wrenches`` wrenches."""

    n_wrenches: int
    dim: int
    facets: int
    memory_bytes: int
    seconds: float

    def describe(self) -> str:
        return (
            f"{self.n_wrenches} wrenches: the hull will have about {_count(self.facets)} facets "
            f"and need about {_bytes(self.memory_bytes)} of memory and {_seconds(self.seconds)} "
            "(estimate)"
        )


def _count(n: int) -> str:
    return f"{n:.2g}" if n >= 10_000 else str(n)


def _bytes(n: int) -> str:
    for unit, size in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} B"


def _seconds(s: float) -> str:
    if s >= 120:
        return f"{s / 60:.0f} min"
    return f"{s:.2g} s"


def estimate_hull(n_wrenches: int, dim: int = 6) -> HullEstimate:
    """Expected facet count, peak memory and time of the hull of ``n_wrenches`` points.

    .. math:: n_\\mathrm{facets} \\approx 3.02\\, m^{1.655}

    fitted in 6-D (see the module docstring). For ``dim != 6`` the exponent is scaled as
    ``1.655 (dim - 1) / 5`` (``m^1`` in the plane, as a polygon has as many edges as vertices), a
    rough guide only. Fewer than ``dim + 1`` wrenches give no full-dimensional hull: 0 facets.
    """
    m = int(n_wrenches)
    d = int(dim)
    if m < 0 or d < 2:
        raise InputError(f"estimate_hull needs n_wrenches >= 0 and dim >= 2, not {m}, {d}")
    if m < d + 1:
        return HullEstimate(m, d, 0, 0, 0.0)
    exponent = FACETS_EXPONENT * (d - 1) / 5
    facets = max(d + 1, int(math.ceil(FACETS_COEFFICIENT * m**exponent)))
    return HullEstimate(m, d, facets, facets * BYTES_PER_FACET, facets * SECONDS_PER_FACET)


def check_max_facets(max_facets: int | None) -> int | None:
    """Validate a ``max_facets`` limit: None (no limit) or a positive integer."""
    if max_facets is None:
        return None
    if isinstance(max_facets, bool) or not isinstance(max_facets, int) or max_facets < 1:
        raise InputError(f"max_facets must be a positive integer or None, not {max_facets!r}")
    return max_facets


def check_hull_size(
    n_wrenches: int,
    max_facets: int | None = None,
    *,
    what: str = "the grasp wrench space",
    dim: int = 6,
    warn_above: int = LARGE_WRENCH_SET,
) -> HullEstimate:
    """Say what a hull will cost before it is computed, and refuse one that is too big.

    Warns (:class:`HullSizeWarning`) when ``n_wrenches > warn_above``.

    Raises
    ------
    HullTooLarge
        The estimated facet count exceeds ``max_facets``.
    """
    limit = check_max_facets(max_facets)
    est = estimate_hull(n_wrenches, dim)
    if limit is not None and est.facets > limit:
        raise HullTooLarge(
            f"{what}: {est.describe()}, more than max_facets = {limit}; use a smaller patch "
            "radius or fewer cone edges, or raise the limit"
        )
    if est.n_wrenches > warn_above:
        warnings.warn(f"{what}: {est.describe()}", HullSizeWarning, stacklevel=2)
    return est


def _calibrate(radii: tuple[float, ...] = (5.0, 10.0, 15.0)) -> None:  # pragma: no cover
    """Repeat the calibration on the icrcpp sphere, one fresh process per radius."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    sphere = Path(__file__).resolve().parent.parent / "tests" / "data" / "icrcpp" / "sphere.obj"
    code = """
import json, resource, sys, time
import numpy as np
from icr_opt.contact import ContactModel, compute_patches, primitive_wrenches, wrench_matrix
from icr_opt.hull import compute_wrench_space
from icr_opt.surface import Surface
s = Surface.load(sys.argv[1], "icrcpp")
W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(1.0, 6, True))
pt = compute_patches(s.graph, s.vertices, np.array([227, 274, 972, 1119]), float(sys.argv[2]),
                     "euclidean", s.valid)
Wm = wrench_matrix(W, np.unique(pt.matrix.indices))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
ws = compute_wrench_space(*Wm)
dt = time.perf_counter() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps([len(ws.W), ws.n_simplices, dt, (peak - base) * 1024]))
"""
    print(f"{'r':>5} {'wrenches':>9} {'facets':>10} {'estimate':>10} {'s':>7} {'B/facet':>8}")
    for r in radii:
        out = subprocess.run(
            [sys.executable, "-c", code, str(sphere), str(r)],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        m, facets, dt, mem = json.loads(out.stdout)
        est = estimate_hull(m)
        print(f"{r:>5g} {m:>9} {facets:>10} {est.facets:>10} {dt:>7.2f} {mem / facets:>8.0f}")


if __name__ == "__main__":  # pragma: no cover
    _calibrate()
