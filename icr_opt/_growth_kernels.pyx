# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled Algorithm 1 (:mod:`icr_opt.regions`): the Corollary-1 coverage test of candidate
patches with the cache of filled zones, its LP stage, and the level-synchronous growth of a
finger's region. The heavy loops hold no GIL, so that fingers grow in parallel threads
(:mod:`icr_opt._threads`).

The kernels read the finger's zones (:mod:`icr_opt._zone_kernels`), the certificates of
:mod:`icr_opt._lp_kernels` and the patches of :mod:`icr_opt._patch_kernels`; the per-zone state
table's layout is named in ``icr_opt/_zone_table.pxd``.
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport INFINITY, fabs, sqrt
from libc.stdint cimport int8_t, int32_t, int64_t
from libc.stdlib cimport free, malloc, realloc
from libc.string cimport memcpy, memset
from libcpp.algorithm cimport sort

from icr_opt._arrays cimport bool_data
from icr_opt._lp_kernels cimport (
    LAZY_ROWS_PER_WRENCH_C,
    LazyOffsets,
    farkas_misses,
    inclusion_core,
    lazy_offsets,
    lazy_pair,
    workspace_alloc,
    workspace_free,
)
from icr_opt._patch_kernels cimport (
    Graph,
    Patches,
    edge_core,
    euclidean_core,
    isolated_core,
    keep_valid_core,
    patches_free,
    patches_reserve,
)
from icr_opt._zone_kernels cimport (
    zone_counts_gather,
    zone_counts_scan,
    zone_fill_gather,
    zone_fill_scan,
)
from icr_opt._zone_table cimport (
    COMB,
    FILLS,
    HAS_CENTRE,
    LP_FILLS,
    LP_INLINE,
    LP_MISSES,
    LP_NECESSARY,
    MISSES,
    NEEDS_LP,
    SCALE,
    SIMPLE,
    UNKNOWN,
    Cones,
    Workspace,
    ZoneTable,
    Zones,
    dot6,
    farkas_rows,
    has_comb,
    last_wrench,
    seeds,
    table_width,
)

cnp.import_array()

#: Rows a fill confirmation reads between two looks at the zone centre's bound (see
#: :func:`test_candidates`): the bound costs a load and a compare, so checking it on every row
#: made the scan slower per row than the dot products alone.
SCAN_BLOCK = 16

#: Rows a wrench's scan reads one at a time, each with its own test, before the blocks of
#: :data:`SCAN_BLOCK`: on the sphere's point contacts, of the wrenches that miss a zone no
#: wrench of their point fills, 52 % miss its first row and 63 % one of its first four, 89 %
#: one of the first block's.
LEAD_ROWS = 4
cdef enum:
    _SCAN_BLOCK = 16
    _LEAD_ROWS = 4

#: ``grow`` statuses: the region is complete; some pairs of the current level need a solver.
#: ``LEVEL``: a level is committed and the caller asked to hear of each one (progress).
DONE, PENDING, LEVEL = 0, 1, 2
cdef enum:
    S_DONE = 0
    S_PENDING = 1
    S_LEVEL = 2
    S_ROWS = 3  # the cache needs more rows than the caller's table has (grow's wrapper grows it)


ctypedef struct Cache:
    # a finger's cache of pair codes: row row_of[s] of code (rows x nz) holds point s's codes;
    # witness[u] the last point found to fill zone u, order the zones' order of trial, mark /
    # stamp the points of the current candidate's patch
    int8_t* code
    Py_ssize_t rows
    Py_ssize_t n_rows
    bint owned  # code is C memory the growth may grow itself
    int64_t* row_of
    int64_t* witness
    int64_t* order
    int64_t* mark


ctypedef struct Candidates:
    # candidate c has seed seeds[c] and the patch pidx[pptr[c] : pptr[c + 1]]
    const int64_t* seeds
    const int64_t* pptr
    const int64_t* pidx
    Py_ssize_t n


ctypedef struct Outcome:
    # per candidate: the zones no point fills (n x nz), no LP can fill one, an LP filled one;
    # the pairs left to a solver (point, zone) and the counters of grow
    unsigned char* uncovered
    unsigned char* dead
    unsigned char* lp_filled
    int64_t* pend
    int64_t* counts


ctypedef struct Bfs:
    # the growth's state: visited points, the region, the current level (ascending) and
    # st = [n_region, n_level, n_tested, stamp, started]
    unsigned char* visited
    int64_t* region
    int64_t* level
    int64_t* st


cdef void _new_centre(const Zones* Z, Py_ssize_t a0, Py_ssize_t a1, Py_ssize_t u,
                      ZoneTable* T, const double* w) noexcept nogil:
    """Make ``w`` zone ``u``'s centre (rows ``a0 : a1``): its suffix margins go to ``suf`` and
    the wrench, with its scale for the rounding guard, to the zone's row of the table."""
    cdef double least = INFINITY, v, zmax = 0.0
    cdef Py_ssize_t t
    cdef double* row = T.cen + u * T.width
    for t in range(a1 - 1, a0 - 1, -1):
        v = dot6(Z.A + t * 6, w)
        if v - Z.r[t] < least:
            least = v - Z.r[t]
        T.suf[t] = least
    for t in range(6):
        row[t] = w[t]
    row[HAS_CENTRE] = 1.0
    row[SCALE] = fabs(w[0]) + fabs(w[1]) + fabs(w[2]) + fabs(w[3]) + fabs(w[4]) + fabs(w[5])
    for t in range(a0, a1):
        if fabs(Z.r[t]) > zmax:
            zmax = fabs(Z.r[t])
    row[SCALE] += zmax


cdef bint _necessary(const Cones* W, const Zones* Z, Py_ssize_t a0, Py_ssize_t a1,
                     Py_ssize_t s, double slack) noexcept nogil:
    """The necessary test of Proposition 1 for point ``s`` and the zone rows ``a0 : a1``: every
    row is met (``>= slack``) by some wrench of the point."""
    cdef Py_ssize_t K = W.K, t, l
    cdef const double* Ws = W.W + s * K * 6
    cdef double best, v
    for t in range(a0, a1):
        best = -INFINITY
        for l in range(K):
            v = dot6(Z.A + t * 6, Ws + l * 6)
            if v - Z.r[t] > best:
                best = v - Z.r[t]
        if best < slack:
            return False
    return True


cdef int _pair_code(const Cones* W, const Zones* Z, ZoneTable* T, Py_ssize_t s, Py_ssize_t u,
                    double slack, int mode) noexcept nogil:
    """The code of pair ``(s, u)``: FILLS, NEEDS_LP or MISSES (see :func:`test_candidates`),
    with the zone's centre, suffix margins and last filling wrench updated."""
    cdef Py_ssize_t K = W.K, a0 = Z.ptr[u], a1 = Z.ptr[u + 1], l0, j, l, b, i, e
    cdef const double* Ws = W.W + s * K * 6
    cdef double* row = T.cen + u * T.width
    cdef const double* w
    cdef const double* c = row
    cdef bint have = row[HAS_CENTRE] > 0.0, ok, full
    cdef double reach, d0, d1, d2, d3, d4, d5, dist, size, least, v
    cdef int k = MISSES
    l0 = <Py_ssize_t>row[last_wrench(K)] if T.width > last_wrench(K) else 0
    if l0 < 0 or l0 >= K:  # not a wrench index: start at the first
        l0 = 0
    for j in range(K):
        l = l0 + j
        if l >= K:
            l -= K
        w = Ws + l * 6
        # |w - c| plus the guard: rows with suf[i] >= slack + reach are met
        reach = INFINITY
        if have:
            d0 = w[0] - c[0]
            d1 = w[1] - c[1]
            d2 = w[2] - c[2]
            d3 = w[3] - c[3]
            d4 = w[4] - c[4]
            d5 = w[5] - c[5]
            dist = sqrt(d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5)
            size = fabs(w[0]) + fabs(w[1]) + fabs(w[2]) + fabs(w[3]) + fabs(w[4]) + fabs(w[5])
            reach = dist * (1.0 + 1e-12) + 1e-11 * (1.0 + size + row[SCALE])
        # the tightest facets one by one first: a wrench outside the zone misses the first one
        # about half the time (the sphere's point contacts), against a whole block of rows read
        ok = True
        least = INFINITY  # the least margin over the rows read
        for b in range(a0, min(a0 + _LEAD_ROWS, a1)):
            v = dot6(Z.A + b * 6, w) - Z.r[b]
            if v < slack:
                ok = False
                break
            if v < least:
                least = v
        if not ok:
            continue
        full = True
        i = min(a0 + _LEAD_ROWS, a1)
        while i < a1:  # blocks of rows; the centre's bound once per block
            e = min(i + _SCAN_BLOCK, a1)
            for b in range(i, e):  # no branch per row: faster
                v = dot6(Z.A + b * 6, w) - Z.r[b]
                least = v if v < least else least
            if least < slack:
                ok = False
                break
            if e < a1 and T.suf[e] - reach >= slack:  # rows e .. a1 - 1 met
                full = False
                break
            i = e
        if not ok:
            continue
        row[last_wrench(K)] = l
        if full and not (have and least <= T.suf[a0]):  # the new centre
            _new_centre(Z, a0, a1, u, T, w)
        k = FILLS
        break
    if k != FILLS and mode != SIMPLE:
        k = NEEDS_LP  # LP, LP_INLINE (whose LP stage runs the necessary test)
        if mode == LP_NECESSARY and not _necessary(W, Z, a0, a1, s, slack):
            k = MISSES
    return k


cdef int _lp_zone(const Cones* W, const Zones* Z, double slack, double band, Py_ssize_t c,
                  Py_ssize_t u, const Candidates* P, Cache* C, ZoneTable* T, Outcome* out,
                  Py_ssize_t* n_pend, Workspace* ws) noexcept nogil:
    """The LP stage of candidate ``c`` for zone ``u``, which no point of its patch fills by
    Corollary 1 (``exact``): some point's cone must meet the zone (Proposition 1), points in
    patch order, as :meth:`icr_opt.regions._FingerGrower._zone_fills` does. A pair decided here
    (necessary test, witness or certificate) is cached as ``LP_FILLS`` / ``LP_MISSES``; the
    first pair only a solver can settle goes to ``pend`` and leaves the zone undecided.
    Returns whether the zone is filled.

    A pair is tried first against the zone's last Farkas vector (at most ``K`` rows: a
    neighbour's certificate often serves), then by constraint generation on the zone's rows
    (from the zone's last combination and the rows that decided its last pair), and only when
    that finds no certificate by every row's ``K`` values, the witnesses and the game
    (:mod:`icr_opt._lp_kernels`)."""
    cdef Py_ssize_t K = W.K, nz = Z.nz, t, l, i, r, n, m
    cdef int64_t s
    cdef LazyOffsets o = lazy_offsets(K, LAZY_ROWS_PER_WRENCH_C * K + 2)
    cdef double* row = T.cen + u * T.width
    cdef int8_t* code
    cdef int answer
    cdef double zmax
    cdef double* vals
    cdef int64_t* keep
    for t in range(P.pptr[c], P.pptr[c + 1]):
        s = P.pidx[t]
        r = C.row_of[s]
        code = C.code + r * nz + u
        if code[0] != NEEDS_LP:
            continue
        if farkas_misses(W, Z, s, u, row, band):
            out.counts[5] += 1
            code[0] = LP_MISSES
            continue
        answer = NEEDS_LP
        if band >= 0.0:
            zmax = ws.fw[ws.nfw - nz + u]
            answer = lazy_pair(W, Z, Z.ptr[u], Z.ptr[u + 1], zmax, s, slack, band, row, ws)
        if answer == NEEDS_LP:
            n = Z.ptr[u + 1] - Z.ptr[u]
            vals = <double*>malloc((n * K + n + 1) * sizeof(double))
            keep = <int64_t*>malloc((n + 1) * sizeof(int64_t))
            answer = inclusion_core(W, Z, s, u, slack, band, ws.fw + o.lo, ws.fw + o.far, vals,
                                    keep, vals + n * K, &m)
            free(vals)
            free(keep)
        if answer == FILLS or answer == LP_FILLS:
            for l in range(K):
                row[COMB + l] = ws.fw[o.lo + l]
            row[has_comb(K)] = 1.0
        elif answer == LP_MISSES:
            for i in range(2 * K):  # the Farkas vector's rows, then its weights
                row[farkas_rows(K) + i] = ws.fw[o.far + i]
        if answer == NEEDS_LP:
            out.pend[2 * n_pend[0]] = s
            out.pend[2 * n_pend[0] + 1] = u
            n_pend[0] += 1
            return False
        if answer == MISSES:
            out.counts[3] += 1
        elif answer == FILLS:
            out.counts[4] += 1
        else:
            out.counts[5] += 1
        if answer == FILLS or answer == LP_FILLS:
            code[0] = LP_FILLS
            return True
        code[0] = LP_MISSES
    return False


cdef Py_ssize_t test_core(const Cones* W, const Zones* Z, double slack, int mode, double band,
                          const Candidates* P, Cache* C, ZoneTable* T, Outcome* out,
                          Workspace* ws, int64_t* stamp) noexcept nogil:
    """:func:`test_candidates`; returns the number of pending pairs."""
    cdef Py_ssize_t nz = Z.nz, c, q, u, t, p, r, n_pend = 0, n_before
    cdef int64_t w, s, found
    cdef int k
    cdef bint collect = mode != SIMPLE, hope, filled
    cdef int8_t* code = C.code
    for c in range(P.n):
        stamp[0] += 1
        for t in range(P.pptr[c], P.pptr[c + 1]):
            C.mark[P.pidx[t]] = stamp[0]
        q = 0
        while q < nz:
            u = C.order[q]
            w = C.witness[u]
            if w >= 0 and C.mark[w] == stamp[0]:
                out.counts[1] += 1
                q += 1
                continue
            found = -1
            for t in range(P.pptr[c], P.pptr[c + 1]):
                s = P.pidx[t]
                if code[C.row_of[s] * nz + u] >= FILLS:
                    found = s
                    break
            if found < 0:
                for t in range(P.pptr[c] - 1, P.pptr[c + 1]):
                    # the candidate's own point first: it lies in most of its neighbours'
                    # patches too, so it is the witness most likely to serve them
                    s = P.seeds[c] if t < P.pptr[c] else P.pidx[t]
                    if t >= P.pptr[c] and s == P.seeds[c]:
                        continue
                    r = C.row_of[s]
                    if code[r * nz + u] == UNKNOWN:
                        k = _pair_code(W, Z, T, s, u, slack, mode)
                        code[r * nz + u] = k
                        out.counts[0] += 1
                        if k == FILLS:
                            found = s
                            break
            if found >= 0:
                C.witness[u] = found
                q += 1
                continue
            if mode == LP_INLINE:
                hope = False
                for t in range(P.pptr[c], P.pptr[c + 1]):
                    if code[C.row_of[P.pidx[t]] * nz + u] == NEEDS_LP:
                        hope = True
                        break
                if hope:
                    n_before = n_pend
                    filled = _lp_zone(W, Z, slack, band, c, u, P, C, T, out, &n_pend, ws)
                    if n_pend > n_before:  # a solver must settle a pair: undecided
                        out.uncovered[c * nz + u] = 1
                        out.dead[c] = 1
                        break
                    if filled:
                        out.lp_filled[c] = 1
                        q += 1
                        continue
                out.uncovered[c * nz + u] = 1
                out.dead[c] = 1  # no LP fills this zone: the candidate fails
                if q > 0:
                    for p in range(q, 0, -1):
                        C.order[p] = C.order[p - 1]
                    C.order[0] = u
                break
            out.uncovered[c * nz + u] = 1
            if q > 0:  # move to front
                for p in range(q, 0, -1):
                    C.order[p] = C.order[p - 1]
                C.order[0] = u
            if not collect:
                break
            if mode == LP_NECESSARY:
                hope = False
                for t in range(P.pptr[c], P.pptr[c + 1]):
                    k = code[C.row_of[P.pidx[t]] * nz + u]
                    if k == NEEDS_LP or k == UNKNOWN:
                        hope = True
                        break
                if not hope:
                    out.dead[c] = 1
                    break
            q += 1
    return n_pend


cdef inline Cones _cones(const double[:, :, ::1] W) noexcept:
    cdef Cones c
    c.W = &W[0, 0, 0] if W.shape[0] > 0 else NULL
    c.S = W.shape[0]
    c.K = W.shape[1]
    return c


cdef inline Zones _zones(const double[:, ::1] ZA, const double[::1] Zr, const int64_t[::1] Zf,
                         const int64_t[::1] zptr) noexcept:
    cdef Zones z
    z.A = &ZA[0, 0]
    z.r = &Zr[0]
    z.f = &Zf[0]
    z.ptr = &zptr[0]
    z.nz = zptr.shape[0] - 1
    return z


def test_candidates(const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
                    const int64_t[::1] zptr, double slack, int mode, const int64_t[::1] seeds,
                    const int64_t[::1] pptr, const int64_t[::1] pidx, int64_t[::1] row_of,
                    int8_t[:, ::1] code, int64_t[::1] witness, int64_t[::1] order,
                    int64_t[::1] mark, int64_t stamp, uncovered, dead, int64_t[::1] counts,
                    double[:, ::1] cen, double[::1] suf, const int64_t[::1] Zf, double band,
                    int64_t[:, ::1] pend, lp_filled, double[::1] fw, int64_t[::1] iw,
                    int64_t[::1] bw):
    """Corollary-1 coverage of every candidate patch, with the cache of filled zones.

    Candidate ``c`` has the patch ``pidx[pptr[c] : pptr[c + 1]]`` (global point ids, rows of
    the ``code`` table given by ``row_of``). A zone is covered when some point of the patch fills
    it: first the zone's ``witness`` (the last point found to fill it), then points whose code is
    known, then the unknown ones, which are evaluated and cached. Zones are tried in ``order``; a
    zone that fails moves to the front, since it is likely to fail the next candidate too.

    A pair's code (:func:`eval_pair`: FILLS, NEEDS_LP or MISSES, see
    :mod:`icr_opt._zone_kernels`): a wrench fills the zone when it meets every facet row; rows
    are checked tightest first, so a wrench outside is usually rejected after a few. To confirm
    a fill without reading every row, each zone keeps a *centre*: a wrench ``c = cen[u, :6]``
    (when ``cen[u, 6] > 0``) known to fill the zone, and ``suf[t]``, the least margin ``a_t . c
    - rho_t`` over the rows from ``t`` to the zone's end. Since ``|a_t| = 1``, ``a_t . w - rho_t
    >= (a_t . c - rho_t) - |w - c|``: once ``suf[t] - |w - c|`` (less a rounding guard) is at
    least ``slack``, every remaining row is met and the scan stops with the answer it would have
    reached; the bound is looked at every :data:`SCAN_BLOCK` rows. A scan that reads every row
    keeps its least margin, and its wrench becomes the new centre when that is larger than the
    centre's (``suf`` at the zone's first row). The point's wrenches are tried from the one
    (index ``cen[u, 9 + K]``) that last filled the zone: neighbouring points fill a zone with the
    same primitive wrench, so the others are rarely read. The code does not depend on the order
    (any filling wrench gives FILLS). In ``LP_NECESSARY`` mode a pair no wrench fills gets
    MISSES when the necessary test fails (some row has every wrench on its wrong side), else
    NEEDS_LP; in ``LP`` and ``LP_INLINE`` mode NEEDS_LP (the LP stage runs the necessary test).

    ``uncovered[c]`` gets every zone no point of the patch fills, except that the search stops at
    the first one in ``SIMPLE`` mode (where one is enough), and in ``LP_NECESSARY`` mode at the
    first zone that every point of the patch fails by the necessary test: then ``dead[c]`` is set,
    since no LP can fill that zone and the candidate fails.

    ``LP_INLINE`` mode (the compiled ``exact`` growth) runs the LP stage on each uncovered zone
    as soon as it is found: a zone an LP fills is covered (and ``lp_filled[c]`` set), and the
    first zone no LP fills ends the candidate, so the zones after it are never evaluated. A pair
    only a solver can settle goes to ``pend`` and leaves the candidate undecided (``dead[c]``
    and ``uncovered[c]`` both set; the caller redoes it). Returns the next ``stamp`` and the
    number of pending pairs; ``counts`` accumulates pairs evaluated and zones covered by
    witnesses (and the LP stage's counts, see :func:`grow`).
    """
    cdef Cones cw = _cones(W)
    cdef Zones z = _zones(ZA, Zr, Zf, zptr)
    z.nz = order.shape[0]
    cdef Candidates P
    P.seeds = &seeds[0]
    P.pptr = &pptr[0]
    P.pidx = &pidx[0]
    P.n = pptr.shape[0] - 1
    cdef Cache C
    C.code = &code[0, 0]
    C.rows = code.shape[0]
    C.n_rows = 0
    C.owned = False
    C.row_of = &row_of[0]
    C.witness = &witness[0]
    C.order = &order[0]
    C.mark = &mark[0]
    cdef ZoneTable T
    T.cen = &cen[0, 0]
    T.width = cen.shape[1]
    T.suf = &suf[0]
    cdef Outcome out
    out.uncovered = bool_data(uncovered)
    out.dead = bool_data(dead)
    out.lp_filled = bool_data(lp_filled)
    out.pend = &pend[0, 0]
    out.counts = &counts[0]
    cdef Workspace ws
    ws.fw = &fw[0]
    ws.nfw = fw.shape[0]
    ws.iw = &iw[0]
    ws.niw = iw.shape[0]
    ws.bw = &bw[0]
    cdef Py_ssize_t n_pend
    with nogil:
        n_pend = test_core(&cw, &z, slack, mode, band, &P, &C, &T, &out, &ws, &stamp)
    return stamp, n_pend


def eval_pair(const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
              const int64_t[::1] zptr, Py_ssize_t s, Py_ssize_t u, double slack, int mode,
              double[:, ::1] cen, double[::1] suf):
    """The code of pair ``(s, u)``: FILLS, NEEDS_LP or MISSES (see :mod:`icr_opt._zone_kernels`),
    as :func:`test_candidates` finds it (the one implementation: this runs it on the one-point
    candidate ``s`` with every other zone known filled), with the zone table ``cen`` and ``suf``
    updated as the growth would update them (``mode`` SIMPLE, LP or LP_NECESSARY). For tests
    and tools; the growth itself never calls it."""
    nz = zptr.shape[0] - 1
    S = W.shape[0]
    seeds = np.array([s], dtype=np.int64)
    row_of = np.full(S, -1, dtype=np.int64)
    row_of[s] = 0
    code = np.full((1, nz), FILLS, dtype=np.int8)
    code[0, u] = UNKNOWN
    order = np.arange(nz, dtype=np.int64)
    order[0] = u
    order[u] = 0
    test_candidates(
        W, ZA, Zr, zptr, slack, mode, seeds, np.array([0, 1], dtype=np.int64), seeds.copy(),
        row_of, code, np.full(nz, -1, dtype=np.int64), order, np.zeros(S, dtype=np.int64), 0,
        np.zeros((1, nz), dtype=np.bool_), np.zeros(1, dtype=np.bool_),
        np.zeros(6, dtype=np.int64), cen, suf, np.zeros(0, dtype=np.int64), -1.0,
        np.zeros((1, 2), dtype=np.int64), np.zeros(1, dtype=np.bool_), np.zeros(0),
        np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64),
    )
    return int(code[0, u])


# -- the growth ----------------------------------------------------------------------------------


ctypedef struct Scratch:
    # a growth's per-level arrays (C memory, kept from level to level)
    int64_t* seeds
    int64_t* passed
    int64_t* pend
    unsigned char* lp_filled
    unsigned char* dead
    unsigned char* uncovered
    Py_ssize_t cap_uncovered
    int64_t* unit  # 0, 1, 2, ...: the patch pointers of one-point patches
    Patches raw
    Patches kept


cdef void _scratch_alloc(Scratch* x, Py_ssize_t S) noexcept nogil:
    cdef Py_ssize_t i
    x.seeds = <int64_t*>malloc((5 * S + 3) * sizeof(int64_t))
    x.passed = x.seeds + S
    x.pend = x.passed + S
    x.unit = x.pend + 2 * S
    for i in range(S + 1):
        x.unit[i] = i
    x.lp_filled = <unsigned char*>malloc(2 * S + 2)
    x.dead = x.lp_filled + S + 1
    x.uncovered = NULL
    x.cap_uncovered = 0
    x.raw = Patches(NULL, NULL, 0, 0, 0)
    x.kept = Patches(NULL, NULL, 0, 0, 0)


cdef void _scratch_free(Scratch* x) noexcept nogil:
    free(x.seeds)
    free(x.lp_filled)
    free(x.uncovered)
    patches_free(&x.raw)
    patches_free(&x.kept)


cdef Py_ssize_t _visit_neighbours(const Graph* g, unsigned char* visited, int64_t* level,
                                  Py_ssize_t nl, int64_t a) noexcept nogil:
    """Append the mesh neighbours of vertex ``a`` not visited yet to ``level[nl:]``, marking them
    visited; returns the new length of ``level``."""
    cdef Py_ssize_t t
    cdef int64_t z
    for t in range(g.indptr[a], g.indptr[a + 1]):
        z = g.indices[t]
        if not visited[z]:
            visited[z] = 1
            level[nl] = z
            nl += 1
    return nl


cdef int grow_core(const Graph* g, const unsigned char* valid, int64_t start, double r,
                   bint edge, const Cones* W, const Zones* Z, double slack, int mode,
                   double band, Cache* C, ZoneTable* T, Bfs* B, int64_t* counts, bint report,
                   Scratch* x, Workspace* ws, Py_ssize_t* n_pend_out) noexcept nogil:
    """:func:`grow` on C memory; ``S_ROWS`` when the caller's code table must grow (the level
    is redone on the next call, as after ``PENDING``)."""
    cdef Py_ssize_t nz = Z.nz, nl, ns, i, npass, n_pend, n_simple, t, c, u, rows
    cdef int64_t z
    cdef bint ok
    cdef int8_t* grown
    cdef Candidates P
    cdef Outcome out
    cdef int64_t* st = B.st
    n_pend_out[0] = 0
    if st[4] == 0:
        st[4] = 1
        B.visited[start] = 1
        B.region[0] = start
        st[0] = 1
        nl = _visit_neighbours(g, B.visited, B.level, 0, start)
        sort(B.level, B.level + nl)
        st[1] = nl
    while st[1] > 0:
        nl = st[1]
        ns = 0
        for i in range(nl):
            if valid[B.level[i]]:
                x.seeds[ns] = B.level[i]
                ns += 1
        npass = 0
        n_pend = 0
        n_simple = 0
        for i in range(ns):
            x.lp_filled[i] = 0
        if ns > 0:
            if r == 0.0 or isolated_core(g, x.seeds, ns, r, edge):
                P.pptr = x.unit
                P.pidx = x.seeds
            else:
                if edge:
                    edge_core(g, x.seeds, ns, r, &x.raw)
                else:
                    euclidean_core(g, x.seeds, ns, r, &x.raw)
                keep_valid_core(x.raw.ptr, x.raw.idx, x.seeds, ns, valid, &x.kept)
                P.pptr = x.kept.ptr
                P.pidx = x.kept.idx
            P.seeds = x.seeds
            P.n = ns
            # rows of the cache for points not seen before
            for t in range(P.pptr[ns]):
                z = P.pidx[t]
                if C.row_of[z] < 0:
                    if C.n_rows >= C.rows:
                        rows = max(2 * C.rows, 64)
                        if not C.owned:
                            return S_ROWS
                        grown = <int8_t*>malloc(rows * nz + 1)
                        if C.rows > 0:
                            memcpy(grown, C.code, C.rows * nz)
                        memset(grown + C.rows * nz, <int8_t>UNKNOWN, (rows - C.rows) * nz)
                        free(C.code)
                        C.code = grown
                        C.rows = rows
                    C.row_of[z] = C.n_rows
                    C.n_rows += 1
            if ns * nz > x.cap_uncovered:
                x.cap_uncovered = max(ns * nz, 2 * x.cap_uncovered)
                free(x.uncovered)
                x.uncovered = <unsigned char*>malloc(x.cap_uncovered + 1)
            memset(x.uncovered, 0, ns * nz)
            memset(x.dead, 0, ns)
            out.uncovered = x.uncovered
            out.dead = x.dead
            out.lp_filled = x.lp_filled
            out.pend = x.pend
            out.counts = counts
            n_pend = test_core(W, Z, slack, mode, band, &P, C, T, &out, ws, &st[3])
            for c in range(ns):
                ok = True
                for u in range(nz):
                    if x.uncovered[c * nz + u]:
                        ok = False
                        break
                if ok and not x.lp_filled[c]:
                    n_simple += 1
                if ok:
                    x.passed[npass] = x.seeds[c]
                    npass += 1
        if n_pend > 0:  # the level is redone once the caller has settled these pairs
            n_pend_out[0] = n_pend
            return S_PENDING
        counts[2] += n_simple
        st[2] += nl
        nl = 0
        for i in range(npass):
            B.region[st[0]] = x.passed[i]
            st[0] += 1
            nl = _visit_neighbours(g, B.visited, B.level, nl, x.passed[i])
        sort(B.level, B.level + nl)
        st[1] = nl
        if report and nl > 0:  # the caller reports progress, then calls again
            return S_LEVEL
    return S_DONE


cdef inline Graph _graph(const int64_t[::1] indptr, const int64_t[::1] indices,
                         const double[::1] data, const double[:, ::1] V) noexcept:
    cdef Graph g
    g.indptr = &indptr[0]
    g.indices = &indices[0]
    g.data = &data[0]
    g.V = &V[0, 0]
    g.S = indptr.shape[0] - 1
    return g


def grow(const int64_t[::1] indptr, const int64_t[::1] indices, const double[::1] data,
         const double[:, ::1] V, valid, int64_t start, double r, edge,
         const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
         const int64_t[::1] Zf, const int64_t[::1] zptr, double slack, int mode, double band,
         code, int64_t[::1] row_of, Py_ssize_t n_rows, int64_t[::1] witness,
         int64_t[::1] order, int64_t[::1] counts, double[:, ::1] cen, double[::1] suf, visited,
         int64_t[::1] region, int64_t[::1] level, int64_t[::1] mark, int64_t[::1] st, report):
    """Algorithm 1 for one finger in compiled code: the ``simple`` test (``mode == SIMPLE``) or
    ``exact`` (``mode == LP_INLINE``: the LP stage inside the coverage test, see
    :func:`test_candidates`).

    The same level-synchronous growth as :meth:`icr_opt.regions._FingerGrower._grow_levels`
    (each level's candidates ascending, the same patches and the same cache), for patches of
    radius 0 (``r == 0``), of the edge metric (``edge``, radius ``r`` already widened by the
    relative tolerance) or of the Euclidean one. ``code`` (rows allocated through ``row_of``)
    grows as needed.

    Resumable: the BFS state lives in ``visited``, ``region``, ``level`` (the current level,
    ascending), ``mark`` and ``st = [n_region, n_level, n_tested, stamp, started]``. When some
    candidates of a level need a solver, the call returns ``PENDING`` with those pairs
    ``(point, zone)`` *before* committing the level; the caller caches their answers in
    ``code`` and calls again, which redoes the level from the cache. With ``report``, the call
    also returns ``LEVEL`` after every committed level but the last (for a progress callback).
    ``counts`` gets pairs evaluated [0], zones covered by witnesses [1], candidates passed by
    Corollary 1 [2], and the LP stage's pairs settled by the necessary test [3], a witness [4]
    or a certificate [5]. Returns ``(status, code, n_rows, pending)``; the region is
    ``region[:st[0]]`` (unsorted).
    """
    cdef Graph g = _graph(indptr, indices, data, V)
    cdef const unsigned char* ok = bool_data(valid)
    cdef Cones cw = _cones(W)
    cdef Zones z = _zones(ZA, Zr, Zf, zptr)
    z.nz = order.shape[0]
    cdef int8_t[:, ::1] cv
    cdef Cache C
    C.n_rows = n_rows
    C.owned = False
    C.row_of = &row_of[0]
    C.witness = &witness[0]
    C.order = &order[0]
    C.mark = &mark[0]
    cdef ZoneTable T
    T.cen = &cen[0, 0]
    T.width = cen.shape[1]
    T.suf = &suf[0]
    cdef Bfs B
    B.visited = bool_data(visited)
    B.region = &region[0]
    B.level = &level[0]
    B.st = &st[0]
    cdef Scratch x
    cdef Workspace ws
    cdef int status
    cdef Py_ssize_t n_pend = 0, nz = z.nz, K = cw.K
    cdef bint e = bool(edge), rep = bool(report)
    cdef int64_t* pp
    with nogil:
        _scratch_alloc(&x, g.S)
        workspace_alloc(&ws, K, z.ptr, nz, z.r, mode == LP_INLINE)
    try:
        while True:
            cv = code
            C.code = &cv[0, 0]
            C.rows = cv.shape[0]
            with nogil:
                status = grow_core(&g, ok, start, r, e, &cw, &z, slack, mode, band, &C, &T, &B,
                                   &counts[0], rep, &x, &ws, &n_pend)
            if status != S_ROWS:
                break
            grown = np.full((max(2 * C.rows, 64), nz), UNKNOWN, dtype=np.int8)
            grown[: C.rows] = code
            code = grown
        pend = np.empty((n_pend, 2), dtype=np.int64)
        if n_pend:
            pp = <int64_t*>cnp.PyArray_DATA(pend)
            memcpy(pp, x.pend, 2 * n_pend * sizeof(int64_t))
    finally:
        _scratch_free(&x)
        workspace_free(&ws)
    return status, code, C.n_rows, pend


def grow_once(const int64_t[::1] indptr, const int64_t[::1] indices, const double[::1] data,
              const double[:, ::1] V, valid, int64_t start, double r, edge,
              const double[:, :, ::1] W, double slack, int mode, double band,
              const int64_t[::1] zsel, Py_ssize_t nv, const int64_t[::1] deg,
              const int64_t[::1] by_room, const int64_t[::1] rptr, const int32_t[::1] ridx,
              const double[:, ::1] RA, const double[::1] Rr, const int64_t[::1] vptr,
              const int32_t[::1] vrows, gather):
    """Algorithm 1 for one finger, its set-up included, in one call that holds no GIL: the
    finger's zones from the shared room order (by gathering through ``vptr, vrows`` with
    ``gather``, else by :func:`icr_opt._zone_kernels.finger_zones`'s scan), its state and
    :func:`grow` in ``mode`` ``SIMPLE`` or ``LP_INLINE`` (``exact``, every LP the compiled
    simplex settles). The same region and counts as the resumable calls of
    :meth:`icr_opt.regions._FingerGrower.grow`. Zone ``u`` is that of hull vertex ``zsel[u]``
    (``nv`` hull vertices, ``deg`` the zones' facet counts for the scan).

    Returns ``(status, region, tested, counts, necessary)``: :func:`grow`'s status, the region
    ascending, the points tested, :func:`grow`'s ``counts`` and the pairs the necessary test
    decided. ``status`` is ``PENDING`` when some LP needs a solver (never for ``SIMPLE``):
    the call then stops there, and the caller grows the finger the resumable way instead."""
    cdef Graph g = _graph(indptr, indices, data, V)
    cdef const unsigned char* ok = bool_data(valid)
    cdef Cones cw = _cones(W)
    cdef Py_ssize_t nz = zsel.shape[0], S = g.S, K = cw.K, n, i, u, necessary = 0
    cdef bint with_facets = mode != SIMPLE, e = bool(edge), ga = bool(gather)
    counts_a = np.zeros(6, dtype=np.int64)
    region_a = np.empty(S, dtype=np.int64)
    cdef int64_t[::1] counts = counts_a
    cdef int64_t[::1] region = region_a
    cdef int64_t st[5]
    cdef Zones z
    cdef Cache C
    cdef ZoneTable T
    cdef Bfs B
    cdef Scratch x
    cdef Workspace ws
    cdef int status
    cdef Py_ssize_t n_pend = 0
    cdef int64_t* zptr
    cdef int64_t* zone_local
    cdef double* ZA
    cdef double* Zr
    cdef int64_t* Zf
    with nogil:
        zptr = <int64_t*>malloc((nz + 1) * sizeof(int64_t))
        if ga:
            zone_counts_gather(&vptr[0], &zsel[0], nz, zptr)
        else:
            zone_counts_scan(&deg[0], nz, zptr)
        n = zptr[nz]
        ZA = <double*>malloc((6 * n + n + 1) * sizeof(double))
        Zr = ZA + 6 * n
        Zf = <int64_t*>malloc((n + 1) * sizeof(int64_t))
        if ga:
            zone_fill_gather(&vptr[0], &vrows[0], &by_room[0], &zsel[0], zptr, nz, &RA[0, 0],
                             &Rr[0], with_facets, ZA, Zr, Zf)
        else:
            zone_local = <int64_t*>malloc((nv + 1) * sizeof(int64_t))
            for i in range(nv):
                zone_local[i] = -1
            for u in range(nz):
                zone_local[zsel[u]] = u
            zone_fill_scan(&rptr[0], &ridx[0], &by_room[0], by_room.shape[0], zone_local, zptr,
                           nz, &RA[0, 0], &Rr[0], with_facets, ZA, Zr, Zf)
            free(zone_local)
        z.A = ZA
        z.r = Zr
        z.f = Zf
        z.ptr = zptr
        z.nz = nz
        # the finger's state: no rows, no witnesses, zones in their order, an empty zone table
        C.code = NULL
        C.rows = 0
        C.n_rows = 0
        C.owned = True
        C.row_of = <int64_t*>malloc((3 * S + 2 * nz + 1) * sizeof(int64_t))
        C.mark = C.row_of + S
        B.level = C.mark + S
        C.witness = B.level + S
        C.order = C.witness + nz
        for i in range(S):
            C.row_of[i] = -1
            C.mark[i] = 0
        for u in range(nz):
            C.witness[u] = -1
            C.order[u] = u
        T.width = table_width(K)
        T.cen = <double*>malloc((nz * T.width + n + 1) * sizeof(double))
        T.suf = T.cen + nz * T.width
        for u in range(nz):
            for i in range(T.width):
                T.cen[u * T.width + i] = -1.0 if i >= seeds(K) else 0.0
        B.visited = <unsigned char*>malloc(S + 1)
        memset(B.visited, 0, S)
        B.region = &region[0]
        for i in range(5):
            st[i] = 0
        B.st = st
        _scratch_alloc(&x, S)
        workspace_alloc(&ws, K, zptr, nz, Zr, mode == LP_INLINE)
        status = grow_core(&g, ok, start, r, e, &cw, &z, slack, mode, band, &C, &T, &B,
                           &counts[0], False, &x, &ws, &n_pend)
        if mode != SIMPLE:
            for i in range(C.n_rows * nz):
                if C.code[i] == MISSES:
                    necessary += 1
        sort(B.region, B.region + st[0])
        _scratch_free(&x)
        workspace_free(&ws)
        free(C.code)
        free(C.row_of)
        free(T.cen)
        free(B.visited)
        free(zptr)
        free(ZA)
        free(Zf)
    return status, region_a[: st[0]].copy(), st[2], counts_a, necessary
