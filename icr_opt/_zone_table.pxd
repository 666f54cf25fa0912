# cython: language_level=3
"""The compiled kernels' shared declarations: the named structures they pass and the layout of
a finger's per-zone state table (``cen``, :func:`icr_opt._zone_kernels.zone_table`), in one
place. Declarations only (no module): every kernel module that reads them cimports them.

The zone table has one row a zone and ``10 + 4 K`` columns for ``K`` wrenches a point:

==========================  =================================================================
``CENTRE : CENTRE + 6``     the zone's centre wrench (one known to fill it)
``HAS_CENTRE``              1.0 when there is one
``SCALE``                   its scale, for the rounding guard of the centre's bound
``COMB : COMB + K``         the last convex combination that met the zone
``has_comb(K)``             1.0 when there is one
``last_wrench(K)``          the primitive wrench that last filled the zone (tried first)
``farkas_rows(K) : + K``    the last Farkas vector's rows (zone-local), at most ``K``
``farkas_weights(K) : + K`` their weights (all 0: none)
``seeds(K) : + K``          the rows that decided the zone's last LP-stage pair (-1: none)
==========================  =================================================================
"""

from libc.stdint cimport int8_t, int32_t, int64_t

cdef enum:
    CENTRE = 0
    HAS_CENTRE = 6
    SCALE = 7
    COMB = 8


cdef inline Py_ssize_t has_comb(Py_ssize_t K) noexcept nogil:
    return 8 + K


cdef inline Py_ssize_t last_wrench(Py_ssize_t K) noexcept nogil:
    return 9 + K


cdef inline Py_ssize_t farkas_rows(Py_ssize_t K) noexcept nogil:
    return 10 + K


cdef inline Py_ssize_t farkas_weights(Py_ssize_t K) noexcept nogil:
    return 10 + 2 * K


cdef inline Py_ssize_t seeds(Py_ssize_t K) noexcept nogil:
    return 10 + 3 * K


cdef inline Py_ssize_t table_width(Py_ssize_t K) noexcept nogil:
    return 10 + 4 * K


# Codes of a (point, zone) pair in a finger's table (icr_opt._zone_kernels documents them).
cdef enum:
    LP_MISSES = -3
    UNKNOWN = -2
    MISSES = -1
    NEEDS_LP = 0
    FILLS = 1
    LP_FILLS = 2

# ``mode`` of the coverage test.
cdef enum:
    SIMPLE = -1
    LP = 0
    LP_NECESSARY = 1
    LP_INLINE = 2


ctypedef struct Cones:
    # every point's primitive wrenches, W : (S, K, 6) C order
    const double* W
    Py_ssize_t S
    Py_ssize_t K


ctypedef struct Zones:
    # a finger's zones stored contiguously: zone u is A[t] . w - r[t] >= slack for t in
    # ptr[u] : ptr[u + 1]; f[t] the facet of row t (NULL without the LPs' facet order)
    const double* A
    const double* r
    const int64_t* f
    const int64_t* ptr
    Py_ssize_t nz


ctypedef struct ZoneTable:
    # the per-zone state (rows of ``width`` columns, the layout above) and the suffix margins
    # of every zone row from its centre
    double* cen
    Py_ssize_t width
    double* suf


ctypedef struct Workspace:
    # the LP stage's scratch (icr_opt._lp_kernels.lp_workspace): floats (the last nz each
    # zone's largest |rho_t|), integers (the last one a call counter), one stamp a zone row
    double* fw
    Py_ssize_t nfw
    int64_t* iw
    Py_ssize_t niw
    int64_t* bw


cdef inline double dot6(const double* a, const double* w) noexcept nogil:
    """``a . w`` over six entries, summed left to right."""
    return a[0] * w[0] + a[1] * w[1] + a[2] * w[2] + a[3] * w[3] + a[4] * w[4] + a[5] * w[5]
