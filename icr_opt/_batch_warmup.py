"""Warm-up for :mod:`icr_opt.batch` workers (not public; importing it does the work).

The forkserver imports this module once (through :mod:`icr_opt._batch_worker`), before it forks
any worker: it grows regions on a small icosphere with each inclusion test, by both growth paths
(and the small hull once), so the compiled kernels, the qhull and LP code paths and their
imports are loaded in the server and every forked worker starts warm. Any failure is ignored: a
worker that starts cold is only slower.
"""

from __future__ import annotations

__all__: list[str] = []


def warm_up() -> None:
    """Run the pipeline once on a tiny object (errors ignored)."""
    import warnings

    try:
        import numpy as np
        import trimesh

        from . import regions
        from ._smallhull import small_hull
        from .regions import compute_regions
        from .surface import Surface

        surf = Surface.from_mesh(trimesh.creation.icosphere(subdivisions=2), "paper")
        centers = [0, 13, 27, 150]
        small_hull(np.random.default_rng(0).standard_normal((12, 6)), 1e-10, 1000)
        fused = regions.FUSED_FACETS
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # both growth paths: one compiled call per finger (small hulls) and the resumable
            # one that patch hulls take (FUSED_FACETS = 0 sends this tiny one there too)
            for limit in (fused, 0):
                regions.FUSED_FACETS = limit
                for kw in ({}, {"patch_radius": 0.2}, {"inclusion": "exact"}):
                    compute_regions(surf, centers, alpha=0.5, parallel=False, **kw)  # type: ignore[arg-type]
            regions.FUSED_FACETS = fused
    except Exception:  # noqa: BLE001 - a cold worker is slower, not wrong
        pass


warm_up()
