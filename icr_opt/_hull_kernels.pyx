# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled post-processing of a GWS hull (:mod:`icr_opt.hull`): unit normals and the hash of
every facet's rounded key, the coplanar groups, the hull's vertices and its merged facet <->
vertex incidences, and the full-rank test of a wrench set. The arithmetic is numpy's where
:mod:`icr_opt.hull` states the step in numpy (``eq / norm``, ``rint(x / merge_tol)``), so the
results are the same floats.
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport copysign, fabs, sqrt
from libc.stdint cimport int32_t, int64_t, uint64_t
from libc.stdlib cimport free, malloc
from scipy.linalg.cython_lapack cimport dsyevd

cnp.import_array()


cdef inline double rint(double x) noexcept nogil:
    """``x`` rounded to the nearest integer, ties to even: numpy's ``rint``, without a call into
    libm (baseline x86-64 has no instruction for it). Below ``2**52`` adding and subtracting
    ``2**52`` rounds ``|x|`` in the current (nearest-even) mode, and the sign is put back; from
    there on every double is an integer."""
    if fabs(x) < 4503599627370496.0:
        return copysign((fabs(x) + 4503599627370496.0) - 4503599627370496.0, x)
    return x


def normalize_and_hash(double[:, ::1] eq, double merge_tol, const int64_t[::1] mix):
    """Scale every facet equation ``eq : (nf, 7)`` in place to a unit normal, copy it out as the
    H-representation ``A @ w <= b``, and hash each row's key (the row rounded to ``merge_tol``,
    as :func:`icr_opt.hull._coplanar_groups` rounds it) to one int64.

    The arithmetic is numpy's (``eq / norm`` with the norm summed in row order, ``rint(x /
    merge_tol)``), so the scaled equations are the same floats. The hash covers the key's first
    three normal components and its offset only: equal keys still hash alike, and
    :func:`coplanar_groups` compares whole keys within a hash. Returns the hashes, whether two
    of them are equal (only then can two rows share a key), ``A`` and ``b``.
    """
    cdef Py_ssize_t nf = eq.shape[0], j, k, i, size = 1, slot, mask
    cdef double s, nrm
    cdef int64_t acc
    h_a = np.empty(nf, dtype=np.int64)
    A_a = np.empty((nf, 6), dtype=np.float64)
    b_a = np.empty(nf, dtype=np.float64)
    cdef int64_t[::1] h = h_a
    cdef double[:, ::1] A = A_a
    cdef double[::1] b = b_a
    cdef bint dup = False
    cdef int64_t* table
    with nogil:
        for j in range(nf):
            s = 0.0
            for k in range(6):
                s += eq[j, k] * eq[j, k]
            nrm = sqrt(s)
            if nrm != 1.0:  # qhull's normal is exactly unit for about 2 in 3 facets: x / 1 = x
                for k in range(7):
                    eq[j, k] = eq[j, k] / nrm
            for k in range(6):
                A[j, k] = eq[j, k]
            b[j] = -eq[j, 6]
            acc = <int64_t>rint(eq[j, 0] / merge_tol) * mix[0]
            acc += <int64_t>rint(eq[j, 1] / merge_tol) * mix[1]
            acc += <int64_t>rint(eq[j, 2] / merge_tol) * mix[2]
            acc += <int64_t>rint(eq[j, 6] / merge_tol) * mix[6]
            h[j] = acc
        # duplicates among the hashes, by open addressing (no sort)
        while size < 2 * nf + 2:
            size *= 2
        table = <int64_t*>malloc(size * sizeof(int64_t))
        for i in range(size):
            table[i] = -1
        mask = size - 1
        for j in range(nf):
            slot = (h[j] ^ (h[j] >> 29)) & mask
            while table[slot] >= 0:
                if h[table[slot]] == h[j]:
                    dup = True
                    break
                slot = (slot + 1) & mask
            if dup:
                break
            table[slot] = j
        free(table)
    return h_a, dup, A_a, b_a


def coplanar_groups(const double[:, ::1] eq, double merge_tol, const int64_t[::1] h):
    """Group id of every facet equation ``eq : (nf, 7)`` (already unit-normal), numbered in order
    of first appearance: rows whose entries round to the same multiples of ``merge_tol`` share
    one (the grouping of :func:`icr_opt.hull._coplanar_groups`). ``h`` is every row's hash from
    :func:`normalize_and_hash`; rows are compared exactly within a hash, by open addressing.
    Returns ``(inverse, n_groups)``."""
    cdef Py_ssize_t nf = eq.shape[0], size = 1, mask, j, k, slot, ng = 0
    cdef int64_t i
    cdef bint same
    inverse_a = np.empty(nf, dtype=np.int64)
    cdef int64_t[::1] inverse = inverse_a
    cdef int64_t* table
    with nogil:
        while size < 2 * nf + 2:
            size *= 2
        table = <int64_t*>malloc(size * sizeof(int64_t))
        for j in range(size):
            table[j] = -1
        mask = size - 1
        for j in range(nf):
            slot = (h[j] ^ (h[j] >> 29)) & mask
            while True:
                i = table[slot]
                if i < 0:
                    table[slot] = j
                    inverse[j] = ng
                    ng += 1
                    break
                if h[i] == h[j]:
                    same = True
                    for k in range(7):
                        if rint(eq[i, k] / merge_tol) != rint(eq[j, k] / merge_tol):
                            same = False
                            break
                    if same:
                        inverse[j] = inverse[i]
                        break
                slot = (slot + 1) & mask
        free(table)
    return inverse_a, ng


def hull_vertices(simp, Py_ssize_t m):
    """Vertices of a simplicial hull ``simp : (nf, d)`` over ``m`` points.

    Returns ``verts`` (the points on the hull, ascending), ``local`` (``simp`` in vertex
    numbers, flattened: the facet -> vertex incidence) and ``deg``, every vertex's number of
    simplices.
    """
    cdef const int32_t[:, ::1] sv = np.ascontiguousarray(simp, dtype=np.int32)
    cdef Py_ssize_t nf = sv.shape[0], d = sv.shape[1], j, k, i, nv = 0
    loc_a = np.full(m, -1, dtype=np.int64)
    verts_a = np.empty(m, dtype=np.int64)
    cdef int64_t[::1] loc = loc_a
    cdef int64_t[::1] verts = verts_a
    for j in range(nf):
        for k in range(d):
            loc[sv[j, k]] = 0
    for i in range(m):
        if loc[i] == 0:
            loc[i] = nv
            verts[nv] = i
            nv += 1
    local_a = np.empty(nf * d, dtype=np.int32)  # scipy's own index type: no conversion there
    deg_a = np.zeros(nv, dtype=np.int64)
    cdef int32_t[::1] local = local_a
    cdef int64_t[::1] deg = deg_a
    for j in range(nf):
        for k in range(d):
            i = loc[sv[j, k]]
            local[j * d + k] = <int32_t>i
            deg[i] += 1
    return verts_a[:nv], local_a, deg_a


#: A de Bruijn sequence: ``((x & -x) * _DEBRUIJN) >> 58`` is distinct for each of the 64 bits
#: ``x & -x`` may be (uint64 arithmetic), and the table of bits maps it back to the bit's index.
_DEBRUIJN = 0x03F79D71B4CB0A89
cdef uint64_t DEBRUIJN = 0x03F79D71B4CB0A89ULL
cdef int32_t BIT_OF[64]


cdef void _bit_table() noexcept:
    cdef int i
    for i in range(64):
        BIT_OF[(((<uint64_t>1) << i) * DEBRUIJN) >> 58] = i


_bit_table()


cdef Py_ssize_t _merged_vertices_small(const int32_t* local, const int64_t* inverse,
                                       Py_ssize_t nf, Py_ssize_t n_groups, Py_ssize_t d,
                                       int32_t* fptr, int32_t* fidx) noexcept nogil:
    """The facet -> vertex CSR of :func:`merged_incidence` on a hull of at most 64 vertices:
    each facet's vertices as the bits of one word, read back in ascending order (lowest set
    bit first), without marking or sorting. Returns the number of entries."""
    cdef uint64_t* bits = <uint64_t*>malloc((n_groups + 1) * sizeof(uint64_t))
    cdef uint64_t acc, x, low, one = 1
    cdef Py_ssize_t j, k, g, n = 0
    for g in range(n_groups):
        bits[g] = 0
    for j in range(nf):
        g = inverse[j]
        acc = bits[g]
        for k in range(d):
            acc |= one << <uint64_t>local[j * d + k]
        bits[g] = acc
    for g in range(n_groups):
        x = bits[g]
        while x != 0:
            low = x & (~x + one)
            fidx[n] = BIT_OF[(low * DEBRUIJN) >> 58]
            n += 1
            x ^= low
        fptr[g + 1] = n
    free(bits)
    return n


cdef object _vertex_facets(first, fptr_a, fidx_a, Py_ssize_t n, Py_ssize_t nv,
                           Py_ssize_t n_groups):
    """:func:`merged_incidence`'s result from its facet -> vertex CSR (``n`` entries): the
    vertex -> facet CSR by a counting transpose, and every vertex's facet count."""
    cdef int32_t[::1] fptr = fptr_a
    cdef int32_t[::1] fidx = fidx_a
    cdef Py_ssize_t t, v, g
    deg_a = np.zeros(nv, dtype=np.int64)
    cdef int64_t[::1] deg = deg_a
    for t in range(n):
        deg[fidx[t]] += 1
    vptr_a = np.zeros(nv + 1, dtype=np.int32)
    cdef int32_t[::1] vptr = vptr_a
    for v in range(nv):
        vptr[v + 1] = <int32_t>(vptr[v] + deg[v])
    fill_a = vptr_a[:nv].copy()
    cdef int32_t[::1] fill = fill_a
    vidx_a = np.empty(n, dtype=np.int32)
    cdef int32_t[::1] vidx = vidx_a
    for g in range(n_groups):  # facets in order: every vertex's list comes out ascending
        for t in range(fptr[g], fptr[g + 1]):
            v = fidx[t]
            vidx[fill[v]] = <int32_t>g
            fill[v] += 1
    return first, fptr_a, fidx_a[:n].copy(), vptr_a, vidx_a, deg_a


def merged_incidence(const int32_t[::1] local, const int64_t[::1] inverse, Py_ssize_t n_groups,
                     Py_ssize_t nv, Py_ssize_t d):
    """The facet -> vertex and vertex -> facet incidences of a hull whose ``nf`` simplices
    (``local``: their vertices, flattened, ``d`` each) merge into ``n_groups`` facets
    (``inverse``: every simplex's facet).

    Returns ``first`` (every facet's first simplex), the facet -> vertex CSR ``(fptr, fidx)``
    (each facet's distinct vertices, ascending), the vertex -> facet CSR ``(vptr, vidx)``
    (facets ascending) and every vertex's facet count: what scipy's COO -> CSR conversion,
    duplicate sum and transpose give, without them. Up to 64 vertices each facet's vertex set
    is one word of bits; on more, the simplices are sorted by facet and each facet's vertices
    marked, then sorted.
    """
    cdef Py_ssize_t nf = inverse.shape[0], j, g, t, k, n = 0, start, a, b
    cdef int32_t v, x
    first_a = np.full(n_groups, nf, dtype=np.int64)
    fptr_a = np.zeros(n_groups + 1, dtype=np.int32)
    fidx_a = np.empty(nf * d, dtype=np.int32)
    cdef int64_t[::1] first = first_a
    cdef int32_t[::1] fptr = fptr_a
    cdef int32_t[::1] fidx = fidx_a
    if nv <= 64:  # one word of bits per facet
        for j in range(nf - 1, -1, -1):
            first[inverse[j]] = j
        n = _merged_vertices_small(&local[0], &inverse[0], nf, n_groups, d, &fptr[0], &fidx[0])
        return _vertex_facets(first_a, fptr_a, fidx_a, n, nv, n_groups)
    cnt_a = np.zeros(n_groups + 1, dtype=np.int64)
    cdef int64_t[::1] cnt = cnt_a
    for j in range(nf):
        g = inverse[j]
        if j < first[g]:
            first[g] = j
        cnt[g + 1] += 1
    for g in range(n_groups):
        cnt[g + 1] += cnt[g]
    order_a = np.empty(nf, dtype=np.int64)  # the simplices by facet (a counting sort)
    pos_a = cnt_a[:n_groups].copy()
    mark_a = np.full(nv, -1, dtype=np.int64)
    cdef int64_t[::1] order = order_a
    cdef int64_t[::1] pos = pos_a
    cdef int64_t[::1] mark = mark_a
    for j in range(nf):
        g = inverse[j]
        order[pos[g]] = j
        pos[g] += 1
    for g in range(n_groups):
        start = n
        for t in range(cnt[g], cnt[g + 1]):
            j = order[t]
            for k in range(d):
                v = local[j * d + k]
                if mark[v] != g:
                    mark[v] = g
                    fidx[n] = v
                    n += 1
        for a in range(start + 1, n):  # ascending (insertion sort: a facet has few vertices)
            x = fidx[a]
            b = a
            while b > start and fidx[b - 1] > x:
                fidx[b] = fidx[b - 1]
                b -= 1
            fidx[b] = x
        fptr[g + 1] = <int32_t>n
    return _vertex_facets(first_a, fptr_a, fidx_a, n, nv, n_groups)


cdef void _eigvalsh6(double* G, double* w) noexcept nogil:
    """The eigenvalues of the symmetric 6 x 6 ``G`` (overwritten), ascending: LAPACK's
    ``dsyevd`` on the lower triangle after a workspace query, as numpy-style ``eigvalsh``."""
    cdef char jobz = b'N', uplo = b'L'
    cdef int n = 6, lda = 6, lwork = -1, liwork = -1, info = 0, iq = 0
    cdef double wq = 0.0
    dsyevd(&jobz, &uplo, &n, G, &lda, w, &wq, &lwork, &iq, &liwork, &info)
    lwork = <int>wq
    liwork = iq
    cdef double* work = <double*>malloc(lwork * sizeof(double))
    cdef int* iwork = <int*>malloc(liwork * sizeof(int))
    dsyevd(&jobz, &uplo, &n, G, &lda, w, work, &lwork, iwork, &liwork, &info)
    free(work)
    free(iwork)


def gram_full_rank(const double[:, ::1] W, double ratio):
    """Whether both ``W^T W`` and ``D^T D`` (``D = W[1:] - W[0]``, the affine directions) have
    ``lambda_min > ratio * lambda_max > 0`` (see :func:`icr_opt.hull.surely_full_rank`)."""
    cdef Py_ssize_t m = W.shape[0], i, a, c
    cdef double G[36]
    cdef double H[36]
    cdef double lg[6]
    cdef double lh[6]
    cdef double wa, da
    with nogil:
        for i in range(36):
            G[i] = 0.0
            H[i] = 0.0
        for i in range(m):
            for a in range(6):
                wa = W[i, a]
                da = W[i, a] - W[0, a]
                for c in range(a, 6):
                    G[a * 6 + c] += wa * W[i, c]
                    H[a * 6 + c] += da * (W[i, c] - W[0, c])
        for a in range(6):
            for c in range(a):
                G[a * 6 + c] = G[c * 6 + a]
                H[a * 6 + c] = H[c * 6 + a]
        _eigvalsh6(G, lg)
        _eigvalsh6(H, lh)
    return bool(lg[5] > 0 and lg[0] > ratio * lg[5] and lh[5] > 0 and lh[0] > ratio * lh[5])
