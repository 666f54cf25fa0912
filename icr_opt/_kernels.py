"""The compiled kernels, by the step each serves (Cython, compiled ahead of time by the build).

Each kernel module sits beside the step it speeds up; this module only gathers their names, for
the callers and tests that import them from one place:

- :mod:`icr_opt._hull_kernels` (:mod:`icr_opt.hull`): unit normals and hashes of the facets,
  coplanar groups, hull vertices and incidences, the full-rank test; and
  :mod:`icr_opt._smallhull`, the certified Quickhull of small wrench sets;
- :mod:`icr_opt._patch_kernels` (:mod:`icr_opt.contact`): the contact patches;
- :mod:`icr_opt._zone_kernels` (:mod:`icr_opt.zones`): the pair codes, which zones are each
  finger's, the facets by room and each finger's zones stored contiguously, the zone table;
- :mod:`icr_opt._lp_kernels` (:mod:`icr_opt.inclusion`): the certificates of Proposition 1's LP
  without a solver;
- :mod:`icr_opt._growth_kernels` (:mod:`icr_opt.regions`): the coverage test and the growth.

The per-zone state table's layout and the structures the kernels pass each other are declared
once, in ``icr_opt/_zone_table.pxd``. No kernel module imports a module that imports it back.
"""

from __future__ import annotations

from . import _lapack  # noqa: F401  (first: scipy's BLAS and LAPACK, see icr_opt._lapack)
from ._growth_kernels import (
    DONE,
    LEAD_ROWS,
    LEVEL,
    PENDING,
    SCAN_BLOCK,
    eval_pair,
    grow,
    grow_once,
    test_candidates,
)
from ._hull_kernels import (
    coplanar_groups,
    gram_full_rank,
    hull_vertices,
    merged_incidence,
    normalize_and_hash,
)
from ._lp_kernels import (
    LAZY_ROWS_PER_WRENCH,
    _combination_miss,
    _farkas_misses,
    _lazy_offsets,
    _lazy_pair,
    game_bounds,
    inclusion_rows,
    lp_workspace,
)
from ._patch_kernels import _isolated, edge_patches, euclidean_patches, keep_valid
from ._zone_kernels import (
    FILLS,
    LP,
    LP_FILLS,
    LP_INLINE,
    LP_MISSES,
    LP_NECESSARY,
    MISSES,
    NEEDS_LP,
    NUMPY_SORT_FACETS,
    SIMPLE,
    UNKNOWN,
    _facets_by_room,
    _room_keys,
    facets_by_room,
    finger_rooms,
    finger_zones,
    finger_zones_gather,
    room_order,
    vertex_rows,
    zone_fingers,
    zone_table,
    zone_table_columns,
)

__all__ = [
    "DONE",
    "FILLS",
    "LAZY_ROWS_PER_WRENCH",
    "LEAD_ROWS",
    "LEVEL",
    "LP",
    "LP_FILLS",
    "LP_INLINE",
    "LP_MISSES",
    "LP_NECESSARY",
    "MISSES",
    "NEEDS_LP",
    "NUMPY_SORT_FACETS",
    "PENDING",
    "SCAN_BLOCK",
    "SIMPLE",
    "UNKNOWN",
    "_combination_miss",
    "_facets_by_room",
    "_farkas_misses",
    "_isolated",
    "_lazy_offsets",
    "_lazy_pair",
    "_room_keys",
    "coplanar_groups",
    "edge_patches",
    "euclidean_patches",
    "eval_pair",
    "facets_by_room",
    "finger_rooms",
    "finger_zones",
    "finger_zones_gather",
    "game_bounds",
    "gram_full_rank",
    "grow",
    "grow_once",
    "hull_vertices",
    "inclusion_rows",
    "keep_valid",
    "lp_workspace",
    "merged_incidence",
    "normalize_and_hash",
    "room_order",
    "test_candidates",
    "vertex_rows",
    "zone_fingers",
    "zone_table",
    "zone_table_columns",
]
