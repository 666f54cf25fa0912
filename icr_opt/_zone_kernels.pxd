# cython: language_level=3
from libc.stdint cimport int32_t, int64_t

cdef void zone_counts_scan(const int64_t* deg, Py_ssize_t nz, int64_t* zptr) noexcept nogil
cdef void zone_fill_scan(const int64_t* rptr, const int32_t* ridx, const int64_t* by_room,
                         Py_ssize_t nf, const int64_t* zone_local, const int64_t* zptr,
                         Py_ssize_t nz, const double* RA, const double* Rr, bint with_facets,
                         double* ZA, double* Zr, int64_t* Zf) noexcept nogil
cdef void zone_counts_gather(const int64_t* vptr, const int64_t* zsel, Py_ssize_t nz,
                             int64_t* zptr) noexcept nogil
cdef void zone_fill_gather(const int64_t* vptr, const int32_t* vrows, const int64_t* by_room,
                           const int64_t* zsel, const int64_t* zptr, Py_ssize_t nz,
                           const double* RA, const double* Rr, bint with_facets, double* ZA,
                           double* Zr, int64_t* Zf) noexcept nogil
