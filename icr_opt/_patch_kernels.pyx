# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled contact patches ``P(s, r)`` (:mod:`icr_opt.contact`, eq. 7): the vertices within
radius ``r`` of a seed, reached through such vertices, by the Euclidean metric (a breadth-first
search) or the edge metric (Dijkstra). Each patch comes back ascending, as a CSR ``(ptr, idx)``.
The growth (:mod:`icr_opt._growth_kernels`) calls the same code without the GIL.
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport INFINITY, sqrt
from libc.stdint cimport int64_t
from libc.stdlib cimport free, malloc, realloc
from libcpp.algorithm cimport sort

from icr_opt._arrays cimport bool_data

cnp.import_array()


cdef int patches_reserve(Patches* p, Py_ssize_t n, Py_ssize_t m) noexcept nogil:
    """Room for ``n`` patches of ``m`` entries in all (contents kept)."""
    cdef Py_ssize_t c
    if n + 1 > p.cap_ptr:
        c = max(n + 1, 2 * p.cap_ptr)
        p.ptr = <int64_t*>realloc(p.ptr, c * sizeof(int64_t))
        p.cap_ptr = c
    if m > p.cap_idx:
        c = max(m, 2 * p.cap_idx)
        p.idx = <int64_t*>realloc(p.idx, c * sizeof(int64_t))
        p.cap_idx = c
    return 0


cdef void patches_free(Patches* p) noexcept nogil:
    free(p.ptr)
    free(p.idx)
    p.ptr = NULL
    p.idx = NULL
    p.cap_ptr = 0
    p.cap_idx = 0


cdef int euclidean_core(const Graph* g, const int64_t* seeds, Py_ssize_t n, double r,
                        Patches* out) noexcept nogil:
    """:func:`euclidean_patches` into ``out``."""
    cdef Py_ssize_t S = g.S, i, head, tail, t, start
    cdef int64_t s, a, z
    cdef double cx, cy, cz, dx, dy, dz
    cdef int64_t* mark = <int64_t*>malloc((2 * S + 1) * sizeof(int64_t))
    cdef int64_t* queue = mark + S
    for i in range(S):
        mark[i] = -1
    patches_reserve(out, n, max(16, 8 * n))
    out.n = n
    out.ptr[0] = 0
    for i in range(n):
        s = seeds[i]
        cx, cy, cz = g.V[3 * s], g.V[3 * s + 1], g.V[3 * s + 2]
        head = 0
        tail = 1
        queue[0] = s
        mark[s] = i
        while head < tail:
            a = queue[head]
            head += 1
            for t in range(g.indptr[a], g.indptr[a + 1]):
                z = g.indices[t]
                if mark[z] == i:
                    continue
                dx, dy, dz = g.V[3 * z] - cx, g.V[3 * z + 1] - cy, g.V[3 * z + 2] - cz
                if sqrt(dx * dx + dy * dy + dz * dz) <= r:
                    mark[z] = i
                    queue[tail] = z
                    tail += 1
        start = out.ptr[i]
        patches_reserve(out, n, start + tail)
        sort(queue, queue + tail)
        for t in range(tail):
            out.idx[start + t] = queue[t]
        out.ptr[i + 1] = start + tail
    free(mark)
    return 0


cdef inline void _sift(double* heap_d, int64_t* heap_v, Py_ssize_t hn, Py_ssize_t k,
                       double key, int64_t val, bint up) noexcept nogil:
    """Place ``(key, val)`` at slot ``k`` of the binary min-heap ``heap_d[:hn]`` (values in
    ``heap_v``), moving it toward the root (``up``, a push at ``k = hn``) or toward the leaves
    (a pop, with the last entry placed at the root)."""
    cdef Py_ssize_t c
    while True:
        if up:
            if k == 0:
                break
            c = (k - 1) // 2
            if not heap_d[c] > key:
                break
        else:
            c = 2 * k + 1
            if c >= hn:
                break
            if c + 1 < hn and heap_d[c + 1] < heap_d[c]:
                c += 1
            if not heap_d[c] < key:
                break
        heap_d[k] = heap_d[c]
        heap_v[k] = heap_v[c]
        k = c
    heap_d[k] = key
    heap_v[k] = val


cdef int edge_core(const Graph* g, const int64_t* seeds, Py_ssize_t n, double limit,
                   Patches* out) noexcept nogil:
    """:func:`edge_patches` into ``out``."""
    cdef Py_ssize_t S = g.S, i, nt, hn, inside, t, start, m, q, cap = 64
    cdef int64_t s, a, z
    cdef double d, nd
    cdef double* dist = <double*>malloc(S * sizeof(double))
    cdef char* done = <char*>malloc(S)
    cdef int64_t* touched = <int64_t*>malloc(S * sizeof(int64_t))
    # the heap holds at most one entry per edge looked at: it starts small and doubles
    cdef double* heap_d = <double*>malloc(cap * sizeof(double))
    cdef int64_t* heap_v = <int64_t*>malloc(cap * sizeof(int64_t))
    for i in range(S):
        dist[i] = INFINITY
        done[i] = 0
    patches_reserve(out, n, max(16, 8 * n))
    out.n = n
    out.ptr[0] = 0
    for i in range(n):
        s = seeds[i]
        nt = 0
        dist[s] = 0.0
        touched[nt] = s
        nt += 1
        heap_d[0] = 0.0
        heap_v[0] = s
        hn = 1
        inside = 0
        while hn > 0:
            d = heap_d[0]
            a = heap_v[0]
            hn -= 1  # pop: the last entry sifts down from the root
            if hn > 0:
                _sift(heap_d, heap_v, hn, 0, heap_d[hn], heap_v[hn], False)
            if done[a] or d > dist[a]:
                continue
            done[a] = 1
            inside += 1
            for t in range(g.indptr[a], g.indptr[a + 1]):
                z = g.indices[t]
                if done[z]:
                    continue
                nd = d + g.data[t]
                if nd <= limit and nd < dist[z]:
                    if dist[z] == INFINITY:
                        touched[nt] = z
                        nt += 1
                    dist[z] = nd
                    if hn >= cap:
                        cap *= 2
                        heap_d = <double*>realloc(heap_d, cap * sizeof(double))
                        heap_v = <int64_t*>realloc(heap_v, cap * sizeof(int64_t))
                    _sift(heap_d, heap_v, hn, hn, nd, z, True)  # push: sift up
                    hn += 1
        start = out.ptr[i]
        patches_reserve(out, n, start + inside)
        m = 0
        for q in range(nt):
            z = touched[q]
            if done[z]:
                out.idx[start + m] = z
                m += 1
            dist[z] = INFINITY
            done[z] = 0
        sort(out.idx + start, out.idx + start + m)
        out.ptr[i + 1] = start + m
    free(dist)
    free(done)
    free(touched)
    free(heap_d)
    free(heap_v)
    return 0


cdef int keep_valid_core(const int64_t* ptr, const int64_t* idx, const int64_t* seeds,
                         Py_ssize_t n, const unsigned char* valid, Patches* out) noexcept nogil:
    """:func:`keep_valid` into ``out`` (which must not be the input)."""
    cdef Py_ssize_t i, t, m = 0
    cdef int64_t z
    patches_reserve(out, n, ptr[n])
    out.n = n
    out.ptr[0] = 0
    for i in range(n):
        for t in range(ptr[i], ptr[i + 1]):
            z = idx[t]
            if valid[z] or z == seeds[i]:
                out.idx[m] = z
                m += 1
        out.ptr[i + 1] = m
    return 0


cdef bint isolated_core(const Graph* g, const int64_t* seeds, Py_ssize_t n, double r,
                        bint edge) noexcept nogil:
    """:func:`_isolated`."""
    cdef Py_ssize_t i, t
    cdef int64_t s, z
    cdef double dx, dy, dz
    for i in range(n):
        s = seeds[i]
        for t in range(g.indptr[s], g.indptr[s + 1]):
            if edge:
                if g.data[t] <= r:
                    return False
            else:
                z = g.indices[t]
                dx = g.V[3 * z] - g.V[3 * s]
                dy = g.V[3 * z + 1] - g.V[3 * s + 1]
                dz = g.V[3 * z + 2] - g.V[3 * s + 2]
                if sqrt(dx * dx + dy * dy + dz * dz) <= r:
                    return False
    return True


cdef object _csr(Patches* p):
    """``(ptr, idx)`` as numpy arrays (copies); frees ``p``."""
    cdef Py_ssize_t n = p.n, i, m = p.ptr[p.n]
    ptr = np.empty(n + 1, dtype=np.int64)
    idx = np.empty(m, dtype=np.int64)
    cdef int64_t[::1] a = ptr, b = idx
    for i in range(n + 1):
        a[i] = p.ptr[i]
    for i in range(m):
        b[i] = p.idx[i]
    patches_free(p)
    return ptr, idx


cdef inline Graph _graph(const int64_t[::1] indptr, const int64_t[::1] indices, const double* data,
                         const double* V) noexcept:
    cdef Graph g
    g.indptr = &indptr[0]
    g.indices = &indices[0]
    g.data = data
    g.V = V
    g.S = indptr.shape[0] - 1
    return g


def euclidean_patches(const int64_t[::1] indptr, const int64_t[::1] indices,
                      const double[:, ::1] V, const int64_t[::1] seeds, double r):
    """``P(s, r)`` for the Euclidean metric: the vertices within distance ``r`` of ``s`` that are
    reached from ``s`` through such vertices. Returns a CSR ``(ptr, idx)``, each row ascending."""
    cdef Graph g = _graph(indptr, indices, NULL, &V[0, 0])
    cdef Patches p = Patches(NULL, NULL, 0, 0, 0)
    cdef Py_ssize_t n = seeds.shape[0]
    with nogil:
        euclidean_core(&g, &seeds[0], n, r, &p)
    return _csr(&p)


def edge_patches(const int64_t[::1] indptr, const int64_t[::1] indices, const double[::1] data,
                 const int64_t[::1] seeds, double limit):
    """``P(s, r)`` for the edge metric: the vertices whose shortest edge path from ``s`` is at most
    ``limit`` long, by Dijkstra on the symmetric edge graph ``(indptr, indices, data)``. Path
    lengths are summed as scipy's ``csgraph.dijkstra`` sums them (``d[a] + w(a, z)`` along the
    path), so the sets are the same. Returns a CSR ``(ptr, idx)``, each row ascending."""
    cdef Graph g = _graph(indptr, indices, &data[0], NULL)
    cdef Patches p = Patches(NULL, NULL, 0, 0, 0)
    cdef Py_ssize_t n = seeds.shape[0]
    with nogil:
        edge_core(&g, &seeds[0], n, limit, &p)
    return _csr(&p)


def keep_valid(const int64_t[::1] ptr, const int64_t[::1] idx, const int64_t[::1] seeds, valid):
    """The patches ``idx[ptr[i] : ptr[i + 1]]`` without their invalid vertices, each seed
    ``seeds[i]`` kept in its own: new ``(ptr, idx)``, in the same order."""
    cdef Patches p = Patches(NULL, NULL, 0, 0, 0)
    cdef const unsigned char* ok = bool_data(valid)
    cdef Py_ssize_t n = seeds.shape[0]
    with nogil:
        keep_valid_core(&ptr[0], &idx[0], &seeds[0], n, ok, &p)
    return _csr(&p)


def _isolated(const int64_t[::1] indptr, const int64_t[::1] indices, const double[::1] data,
              const double[:, ::1] V, const int64_t[::1] seeds, double r, edge):
    """Whether every seed's patch of radius ``r`` is the seed alone: no neighbour lies within
    ``r``, measured as :func:`edge_patches` (the edge's length, its path from the seed) or
    :func:`euclidean_patches` (the distance, computed the same way) measures it. Every other
    vertex is reached through a neighbour, so then no other vertex is in the patch."""
    cdef Graph g = _graph(indptr, indices, &data[0], &V[0, 0])
    return bool(isolated_core(&g, &seeds[0], seeds.shape[0], r, bool(edge)))
