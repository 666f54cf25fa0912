# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled set-up of the search zones (:mod:`icr_opt.zones`) for the growth: which zones are
each finger's, the facets in order of least room, and each finger's zones stored contiguously.

A finger's zones are stored contiguously: zone ``u`` is ``ZA[t] . w - Zr[t] >= slack`` for ``t``
in ``zptr[u] : zptr[u + 1]`` (one row per facet of the zone, copied from the GWS so that a zone is
read sequentially). Each zone's rows are tightest first (least room ``b_j - rho_j``), so a wrench
outside the zone is usually rejected after a few dot products. The growth keeps a per-zone state
table beside them (:func:`zone_table`; its layout is named in ``icr_opt/_zone_table.pxd``).
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport INFINITY
from libc.stdint cimport int32_t, int64_t
from libc.stdlib cimport free, malloc
from libcpp.algorithm cimport sort

from icr_opt cimport _zone_table as layout

cnp.import_array()

#: Codes of a (point, zone) pair in a finger's table.
LP_MISSES = layout.LP_MISSES  # the LP / SOCP test found the zone not filled (or gave no answer)
UNKNOWN = layout.UNKNOWN  # not evaluated yet
MISSES = layout.MISSES  # not filled: the simple test fails (and the necessary test, in ``exact`` mode)
NEEDS_LP = layout.NEEDS_LP  # no primitive wrench lies in the zone; only an LP / SOCP can tell
FILLS = layout.FILLS  # some primitive wrench lies in the zone (Corollary 1)
LP_FILLS = layout.LP_FILLS  # the LP / SOCP test found the zone filled

#: ``mode`` of the kernels: the simple test; an LP test; an LP test after the necessary test.
#: ``LP_INLINE``: each uncovered zone's LP stage at once, the necessary test first (compiled).
SIMPLE, LP, LP_NECESSARY, LP_INLINE = layout.SIMPLE, layout.LP, layout.LP_NECESSARY, layout.LP_INLINE


def zone_table_columns(Py_ssize_t K):
    """The zone table's columns for ``K`` wrenches a point, by name (``icr_opt/_zone_table.pxd``):
    slices for the vectors, indices for the scalars."""
    return {
        "centre": slice(layout.CENTRE, layout.CENTRE + 6),
        "has_centre": layout.HAS_CENTRE,
        "scale": layout.SCALE,
        "combination": slice(layout.COMB, layout.COMB + K),
        "has_combination": layout.has_comb(K),
        "last_wrench": layout.last_wrench(K),
        "farkas_rows": slice(layout.farkas_rows(K), layout.farkas_rows(K) + K),
        "farkas_weights": slice(layout.farkas_weights(K), layout.farkas_weights(K) + K),
        "seeds": slice(layout.seeds(K), layout.seeds(K) + K),
    }


def zone_table(nz, K):
    """The per-zone state of the coverage test and its LP stage for ``nz`` zones and ``K``
    wrenches per point, empty (no centre, no combination, no Farkas vector, wrench 0 first, no
    seed rows): ``(nz, 10 + 4 K)`` floats, the columns of :func:`zone_table_columns`."""
    table = np.zeros((nz, layout.table_width(K)), dtype=np.float64)
    table[:, layout.seeds(K) :] = -1.0
    return table


def zone_fingers(const int64_t[::1] pts, const int64_t[::1] pptr, const int64_t[::1] pidx):
    """Every finger's zones, as CSR ``(indptr, indices)``: zone ``z`` (a hull vertex, of the
    point ``pts[z]``) is finger ``f``'s when its point lies in the patch
    ``pidx[pptr[f] : pptr[f + 1]]``; each finger's zones ascending."""
    cdef Py_ssize_t F = pptr.shape[0] - 1, nz = pts.shape[0], n = 0, z, t, f, c, p
    for z in range(nz):
        if pts[z] + 1 > n:
            n = pts[z] + 1
    for t in range(pidx.shape[0]):
        if pidx[t] + 1 > n:
            n = pidx[t] + 1
    mark_a = np.full(n, -1, dtype=np.int64)
    cdef int64_t[::1] mark = mark_a
    indptr_a = np.zeros(F + 1, dtype=np.int64)
    cdef int64_t[::1] indptr = indptr_a
    for f in range(F):  # count
        for t in range(pptr[f], pptr[f + 1]):
            mark[pidx[t]] = f
        c = 0
        for z in range(nz):
            if mark[pts[z]] == f:
                c += 1
        indptr[f + 1] = indptr[f] + c
    mark_a[:] = -1
    indices_a = np.empty(indptr[F], dtype=np.int64)
    cdef int64_t[::1] indices = indices_a
    for f in range(F):  # fill
        for t in range(pptr[f], pptr[f + 1]):
            mark[pidx[t]] = f
        p = indptr[f]
        for z in range(nz):
            if mark[pts[z]] == f:
                indices[p] = z
                p += 1
    return indptr_a, indices_a


#: Hulls of more facets than this have their facets sorted by room (:func:`facets_by_room`)
#: by numpy's sort, whose vectorised quicksort is faster on long arrays; below it, one
#: compiled call costs less than several numpy ones.
NUMPY_SORT_FACETS = 4096


def facets_by_room(b, rho):
    """The facets in order of least room ``b_j - rho_j`` first (rooms clipped at 0), by one sort
    of int64 keys: the room quantised to ``62 - bits`` bits above the facet number (``bits`` to
    hold it). Ties and rooms within about ``1e-9`` of the largest room come in facet order: the
    order only speeds up the rejection of a wrench, it decides nothing. The keys are distinct,
    so every sort gives the same order: compiled for small hulls, numpy's past
    :data:`NUMPY_SORT_FACETS` facets."""
    b = np.ascontiguousarray(b, dtype=np.float64)
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    if len(b) <= NUMPY_SORT_FACETS:
        return _facets_by_room(b, rho)
    key, mask = _room_keys(b, rho)
    key.sort()
    key &= mask
    return key


cdef int64_t _keys(const double* b, const double* rho, Py_ssize_t nf,
                   int64_t* key) noexcept nogil:
    """The unsorted keys of :func:`facets_by_room` into ``key``; returns the mask of their facet
    bits."""
    cdef Py_ssize_t bits = 1, j
    cdef double top = 0.0, levels, scale, x
    cdef double* room = <double*>malloc((nf + 1) * sizeof(double))
    while (<int64_t>1 << bits) <= nf:  # int(nf).bit_length(), at least 1
        bits += 1
    for j in range(nf):
        x = b[j] - rho[j]
        room[j] = 0.0 if 0.0 > x else x
        if room[j] > top:
            top = room[j]
    levels = <double>((<int64_t>1 << (62 - bits)) - 1)
    scale = levels / top if top > 0 else 0.0
    for j in range(nf):
        key[j] = (<int64_t>(room[j] * scale) << bits) | j
    free(room)
    return (<int64_t>1 << bits) - 1


def _room_keys(const double[::1] b, const double[::1] rho):
    """The unsorted keys of :func:`facets_by_room` and the mask of their facet bits."""
    key = np.empty(b.shape[0], dtype=np.int64)
    cdef int64_t[::1] k = key
    cdef int64_t mask = _keys(&b[0], &rho[0], b.shape[0], &k[0])
    return key, mask


cdef void _sorted_keys(const double* b, const double* rho, Py_ssize_t nf,
                       int64_t* key) noexcept nogil:
    cdef int64_t mask = _keys(b, rho, nf, key)
    cdef Py_ssize_t j
    sort(key, key + nf)
    for j in range(nf):
        key[j] &= mask


def _facets_by_room(const double[::1] b, const double[::1] rho):
    """:func:`facets_by_room` in compiled code (one sort of the keys)."""
    key = np.empty(b.shape[0], dtype=np.int64)
    cdef int64_t[::1] k = key
    _sorted_keys(&b[0], &rho[0], b.shape[0], &k[0])
    return key


def vertex_rows(const int64_t[::1] rptr, const int32_t[::1] ridx, const int64_t[::1] deg):
    """Every hull vertex's facets in room order, from :func:`room_order`'s vertex lists: vertex
    ``v`` lies on the room positions ``vrows[vptr[v] : vptr[v + 1]]``, ascending (``deg``: each
    vertex's number of facets). For :func:`finger_zones_gather`."""
    cdef Py_ssize_t nv = deg.shape[0], v, t, q, w
    vptr_a = np.zeros(nv + 1, dtype=np.int64)
    cdef int64_t[::1] vptr = vptr_a
    for v in range(nv):
        vptr[v + 1] = vptr[v] + deg[v]
    pos_a = vptr_a[:nv].copy()
    cdef int64_t[::1] pos = pos_a
    vrows_a = np.empty(vptr[nv], dtype=np.int32)
    cdef int32_t[::1] vrows = vrows_a
    for t in range(rptr.shape[0] - 1):
        for q in range(rptr[t], rptr[t + 1]):
            w = ridx[q]
            vrows[pos[w]] = <int32_t>t
            pos[w] += 1
    return vptr_a, vrows_a


def room_order(b, rho, by_room, fptr, fidx, A, deg, gather):
    """The facets in the order of :func:`facets_by_room` (``by_room``, or when it is empty
    computed here; returned first), as contiguous copies: their vertex lists (CSR ``rptr,
    ridx``), normals and shifted offsets.
    Built once per growth and shared by the fingers, so that each finger's
    :func:`finger_zones` reads them in sequence instead of gathering rows at random. With
    ``gather``, also every hull vertex's facets in that order (``vptr, vrows``, see
    :func:`vertex_rows`; ``deg``: each vertex's number of facets), else those are empty."""
    cdef const double[::1] bv = np.ascontiguousarray(b, dtype=np.float64)
    cdef const double[::1] rv = np.ascontiguousarray(rho, dtype=np.float64)
    cdef const int64_t[::1] fp = np.ascontiguousarray(fptr, dtype=np.int64)
    cdef const int32_t[::1] fi = np.ascontiguousarray(fidx, dtype=np.int32)
    cdef const double[:, ::1] Av = np.ascontiguousarray(A, dtype=np.float64)
    by_room = np.ascontiguousarray(by_room, dtype=np.int64)
    if len(by_room) == 0 and len(b) > 0:
        by_room = _facets_by_room(bv, rv)
    cdef const int64_t[::1] br = by_room
    cdef Py_ssize_t nf = br.shape[0], t, j, p, q, k
    rptr_a = np.zeros(nf + 1, dtype=np.int64)
    cdef int64_t[::1] rptr = rptr_a
    for t in range(nf):
        j = br[t]
        rptr[t + 1] = rptr[t] + fp[j + 1] - fp[j]
    ridx_a = np.empty(rptr[nf], dtype=np.int32)  # vertex numbers: half the memory of int64
    RA_a = np.empty((nf, 6), dtype=np.float64)
    Rr_a = np.empty(nf, dtype=np.float64)
    cdef int32_t[::1] ridx = ridx_a
    cdef double[:, ::1] RA = RA_a
    cdef double[::1] Rr = Rr_a
    for t in range(nf):
        j = br[t]
        p = rptr[t]
        for q in range(fp[j], fp[j + 1]):
            ridx[p] = fi[q]
            p += 1
        for k in range(6):
            RA[t, k] = Av[j, k]
        Rr[t] = rv[j]
    if gather:
        vptr, vrows = vertex_rows(rptr_a, ridx_a, np.ascontiguousarray(deg, dtype=np.int64))
    else:
        vptr, vrows = np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int32)
    return by_room, rptr_a, ridx_a, RA_a, Rr_a, vptr, vrows


def finger_rooms(const double[::1] b, const double[::1] rho, const int64_t[::1] by_room,
                 const int64_t[::1] vptr, const int32_t[::1] vrows, const int64_t[::1] fptr,
                 const int64_t[::1] fidx):
    """Every finger's least room ``b_j - rho_j`` over the facets of its zones (finger ``f``
    owns the zones ``fidx[fptr[f] : fptr[f + 1]]``), read from each zone's first row in room
    order (:func:`room_order`'s ``vptr, vrows``: its tightest facet); ``inf`` for a finger
    without zones. For :func:`icr_opt.regions.finger_order`."""
    cdef Py_ssize_t F = fptr.shape[0] - 1, f, q, v, j
    out_a = np.full(F, np.inf)
    cdef double[::1] out = out_a
    for f in range(F):
        for q in range(fptr[f], fptr[f + 1]):
            v = fidx[q]
            if vptr[v + 1] > vptr[v]:
                j = by_room[vrows[vptr[v]]]
                if b[j] - rho[j] < out[f]:
                    out[f] = b[j] - rho[j]
    return out_a


# -- a finger's zones, contiguous -----------------------------------------------------------------


cdef void zone_counts_scan(const int64_t* deg, Py_ssize_t nz, int64_t* zptr) noexcept nogil:
    """:func:`finger_zones`'s ``zptr`` from the zones' facet counts."""
    cdef Py_ssize_t u
    zptr[0] = 0
    for u in range(nz):
        zptr[u + 1] = zptr[u] + deg[u]


cdef inline void _put_row(double* ZA, double* Zr, int64_t* Zf, Py_ssize_t p, const double* RA,
                          const double* Rr, const int64_t* by_room, Py_ssize_t t,
                          bint with_facets) noexcept nogil:
    """Row ``p`` of a finger's zone tables: the ``t``-th facet by room (:func:`room_order`)."""
    cdef Py_ssize_t k
    for k in range(6):
        ZA[p * 6 + k] = RA[t * 6 + k]
    Zr[p] = Rr[t]
    if with_facets:
        Zf[p] = by_room[t]


cdef void zone_fill_scan(const int64_t* rptr, const int32_t* ridx, const int64_t* by_room,
                         Py_ssize_t nf, const int64_t* zone_local, const int64_t* zptr,
                         Py_ssize_t nz, const double* RA, const double* Rr, bint with_facets,
                         double* ZA, double* Zr, int64_t* Zf) noexcept nogil:
    """:func:`finger_zones`'s rows, by one scan of the facets in room order."""
    cdef Py_ssize_t t, q, u
    cdef int64_t* pos = <int64_t*>malloc((nz + 1) * sizeof(int64_t))
    for u in range(nz):
        pos[u] = zptr[u]
    for t in range(nf):
        for q in range(rptr[t], rptr[t + 1]):
            u = zone_local[ridx[q]]
            if u >= 0:
                _put_row(ZA, Zr, Zf, pos[u], RA, Rr, by_room, t, with_facets)
                pos[u] += 1
    free(pos)


cdef void zone_counts_gather(const int64_t* vptr, const int64_t* zsel, Py_ssize_t nz,
                             int64_t* zptr) noexcept nogil:
    """:func:`finger_zones_gather`'s ``zptr``."""
    cdef Py_ssize_t u
    cdef int64_t v
    zptr[0] = 0
    for u in range(nz):
        v = zsel[u]
        zptr[u + 1] = zptr[u] + vptr[v + 1] - vptr[v]


cdef void zone_fill_gather(const int64_t* vptr, const int32_t* vrows, const int64_t* by_room,
                           const int64_t* zsel, const int64_t* zptr, Py_ssize_t nz,
                           const double* RA, const double* Rr, bint with_facets, double* ZA,
                           double* Zr, int64_t* Zf) noexcept nogil:
    """:func:`finger_zones_gather`'s rows, gathered through every zone's vertex rows."""
    cdef Py_ssize_t u, p, q
    cdef int64_t v
    for u in range(nz):
        v = zsel[u]
        p = zptr[u]
        for q in range(vptr[v], vptr[v + 1]):
            _put_row(ZA, Zr, Zf, p, RA, Rr, by_room, vrows[q], with_facets)
            p += 1


def finger_zones(const int64_t[::1] rptr, const int32_t[::1] ridx, const int64_t[::1] by_room,
                 const int64_t[::1] zone_local, const int64_t[::1] deg, const double[:, ::1] RA,
                 const double[::1] Rr, with_facets):
    """A finger's zones stored contiguously, each zone's facets tightest first (module docstring).

    The facets come in the order ``by_room`` (:func:`room_order`): the ``t``-th has the hull
    vertices ``ridx[rptr[t] : rptr[t + 1]]``, normal ``RA[t]`` and offset ``Rr[t]``. Zone
    ``zone_local[v]`` (``-1``: not this finger's) is that of vertex ``v`` and has ``deg``
    facets; appending each facet, in order, to its vertices' zones sorts every zone at once.
    With ``with_facets``, ``Zf`` gives the facet of every row (for the LPs), else it is empty.
    Returns ``(zptr, ZA, Zr, Zf)``.
    """
    cdef Py_ssize_t nz = deg.shape[0]
    cdef bint wf = bool(with_facets)
    zptr_a = np.empty(nz + 1, dtype=np.int64)
    cdef int64_t[::1] zptr = zptr_a
    zone_counts_scan(&deg[0], nz, &zptr[0])
    cdef Py_ssize_t n = zptr[nz]
    ZA_a = np.empty((n, 6), dtype=np.float64)
    Zr_a = np.empty(n, dtype=np.float64)
    Zf_a = np.empty(n if wf else 0, dtype=np.int64)
    cdef double[:, ::1] ZA = ZA_a
    cdef double[::1] Zr = Zr_a
    cdef int64_t[::1] Zf = Zf_a
    with nogil:
        zone_fill_scan(&rptr[0], &ridx[0], &by_room[0], by_room.shape[0], &zone_local[0],
                       &zptr[0], nz, &RA[0, 0], &Rr[0], wf, &ZA[0, 0], &Zr[0], &Zf[0])
    return zptr_a, ZA_a, Zr_a, Zf_a


def finger_zones_gather(const int64_t[::1] vptr, const int32_t[::1] vrows,
                        const int64_t[::1] by_room, const int64_t[::1] zsel,
                        const double[:, ::1] RA, const double[::1] Rr, with_facets):
    """:func:`finger_zones` by gathering each zone's rows through :func:`vertex_rows` instead of
    scanning every facet: the same arrays. Faster while ``RA`` stays in cache (it reads only
    the finger's rows, but at random); zone ``u`` is that of hull vertex ``zsel[u]``."""
    cdef Py_ssize_t nz = zsel.shape[0]
    cdef bint wf = bool(with_facets)
    zptr_a = np.empty(nz + 1, dtype=np.int64)
    cdef int64_t[::1] zptr = zptr_a
    zone_counts_gather(&vptr[0], &zsel[0], nz, &zptr[0])
    cdef Py_ssize_t n = zptr[nz]
    ZA_a = np.empty((n, 6), dtype=np.float64)
    Zr_a = np.empty(n, dtype=np.float64)
    Zf_a = np.empty(n if wf else 0, dtype=np.int64)
    cdef double[:, ::1] ZA = ZA_a
    cdef double[::1] Zr = Zr_a
    cdef int64_t[::1] Zf = Zf_a
    with nogil:
        zone_fill_gather(&vptr[0], &vrows[0], &by_room[0], &zsel[0], &zptr[0], nz, &RA[0, 0],
                         &Rr[0], wf, &ZA[0, 0], &Zr[0], &Zf[0])
    return zptr_a, ZA_a, Zr_a, Zf_a
