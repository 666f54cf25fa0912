# cython: language_level=3
from libc.stdint cimport int64_t


ctypedef struct Graph:
    # the symmetric edge graph (CSR indptr, indices, edge lengths) and the vertices V : (S, 3)
    const int64_t* indptr
    const int64_t* indices
    const double* data
    const double* V
    Py_ssize_t S


ctypedef struct Patches:
    # patches as a growable CSR: patch i is idx[ptr[i] : ptr[i + 1]]
    int64_t* ptr
    int64_t* idx
    Py_ssize_t n
    Py_ssize_t cap_ptr
    Py_ssize_t cap_idx


cdef int patches_reserve(Patches* p, Py_ssize_t n, Py_ssize_t m) noexcept nogil
cdef void patches_free(Patches* p) noexcept nogil
cdef int euclidean_core(const Graph* g, const int64_t* seeds, Py_ssize_t n, double r,
                        Patches* out) noexcept nogil
cdef int edge_core(const Graph* g, const int64_t* seeds, Py_ssize_t n, double limit,
                   Patches* out) noexcept nogil
cdef int keep_valid_core(const int64_t* ptr, const int64_t* idx, const int64_t* seeds,
                         Py_ssize_t n, const unsigned char* valid, Patches* out) noexcept nogil
cdef bint isolated_core(const Graph* g, const int64_t* seeds, Py_ssize_t n, double r,
                        bint edge) noexcept nogil
