# cython: language_level=3
from libc.stdint cimport int8_t, int64_t

from icr_opt._zone_table cimport Cones, Workspace, Zones

cdef enum:
    LAZY_ROWS_PER_WRENCH_C = 2

ctypedef struct LazyOffsets:
    Py_ssize_t C, T, B, r, dc, ds, b, lam, col, lo, far

cdef LazyOffsets lazy_offsets(Py_ssize_t K, Py_ssize_t cap) noexcept nogil
cdef Py_ssize_t combination_miss(const Cones* W, const Zones* Z, Py_ssize_t a0, Py_ssize_t a1,
                                 Py_ssize_t s, const double* row) noexcept nogil
cdef bint farkas_misses(const Cones* W, const Zones* Z, Py_ssize_t s, Py_ssize_t u,
                        const double* row, double band) noexcept nogil
cdef int lazy_pair(const Cones* W, const Zones* Z, Py_ssize_t a0, Py_ssize_t a1, double zmax,
                   Py_ssize_t s, double slack, double band, double* row,
                   Workspace* ws) noexcept nogil
cdef int inclusion_core(const Cones* W, const Zones* Z, Py_ssize_t s, Py_ssize_t u,
                        double slack, double band, double* lam_out, double* far_out,
                        double* vals, int64_t* keep, double* rho,
                        Py_ssize_t* m_out) noexcept nogil
cdef int game_bounds_core(const double* C, const double* rho, Py_ssize_t m, Py_ssize_t K,
                          Py_ssize_t max_pivots, double stop_lo, double stop_hi,
                          double* lam_best, double* y_best, double* lo, double* hi) noexcept nogil
cdef int workspace_alloc(Workspace* ws, Py_ssize_t K, const int64_t* zptr, Py_ssize_t nz,
                         const double* Zr, bint lp) noexcept nogil
cdef void workspace_free(Workspace* ws) noexcept nogil
