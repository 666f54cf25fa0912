# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled certificates of Proposition 1's LP (:mod:`icr_opt.inclusion`), without a solver.

For point ``s`` and zone ``u``, the LP ``exists lambda >= 0, 1' lambda = 1: C lambda >= rho``
(``C[t, l] = a_t . w_l``) is the matrix game ``v = max_lambda min_t (C lambda - rho)_t``:
:func:`game_bounds` brackets its value by a dense simplex on its dual (constraint generation on
the rows), :func:`inclusion_rows` runs the witnesses and that game on a pair, and the growth's
LP stage (:mod:`icr_opt._growth_kernels`) first tries the zone's last combination, the zone's
last Farkas vector (:func:`_farkas_misses`) and the lazy game on the zone's rows
(:func:`_lazy_pair`). Every answer is a certificate that holds by itself: a convex combination
meeting every facet (``FILLS``, ``LP_FILLS``), a Farkas vector (``LP_MISSES``), a facet every
wrench misses (``MISSES``); ``NEEDS_LP`` leaves the pair to a solver.

The arithmetic is the same, operation by operation, as the numba kernels it replaces (compiled
without floating-point contraction): the answers and the certificates are the same floats.
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport INFINITY, fabs
from libc.stdint cimport int64_t
from libc.stdlib cimport free, malloc

from icr_opt._zone_table cimport (
    COMB,
    FILLS,
    LP_FILLS,
    LP_MISSES,
    MISSES,
    NEEDS_LP,
    Cones,
    Workspace,
    Zones,
    dot6,
    farkas_rows,
    farkas_weights,
    has_comb,
    seeds,
)

cnp.import_array()

#: Rows :func:`_lazy_pair` may gather, per wrench of a point, before it leaves the pair to
#: :func:`inclusion_rows` (one row a round; the game's optimum has at most ``K`` basic rows).
LAZY_ROWS_PER_WRENCH = LAZY_ROWS_PER_WRENCH_C


# -- the game by a dense simplex on its dual ----------------------------------------------------


cdef bint _game_tableau(const double* C, const double* rho, Py_ssize_t K, const int64_t* idx,
                        Py_ssize_t q, Py_ssize_t max_pivots, double* lam,
                        double* y) noexcept nogil:
    """The game restricted to rows ``idx[:q]`` by a dense simplex on its dual, ``max 1'u :
    A'u <= 1, u >= 0`` with ``A = C - rho 1' + shift`` shifted positive (``K`` tableau rows, so
    a pivot costs ``O(K q)``; Dantzig's rule, Bland's after repeated degenerate pivots). Writes
    the row player's strategy to ``y[:q]`` (from ``u``) and the column player's to ``lam`` (from
    the reduced costs of the slacks), neither normalised. False when the pivot budget runs out.
    """
    cdef Py_ssize_t i, l, j, t, e, p, n = q + K, it, degenerate = 0
    cdef double lo_m = INFINITY, x, shift, best, ratio, r, piv, f
    cdef double eps = 1e-12
    cdef bint bland = False, done = False
    for i in range(q):
        t = idx[i]
        for l in range(K):
            x = C[t * K + l] - rho[t]
            if x < lo_m:
                lo_m = x
    shift = 1.0 - lo_m
    cdef double* T = <double*>malloc((K * n + K + n) * sizeof(double))
    cdef double* b = T + K * n
    cdef double* d = b + K  # reduced costs of the objective 1'u
    cdef int64_t* basis = <int64_t*>malloc(K * sizeof(int64_t))
    for l in range(K):
        for i in range(q):
            t = idx[i]
            T[l * n + i] = C[t * K + l] - rho[t] + shift
        for j in range(K):
            T[l * n + q + j] = 1.0 if j == l else 0.0
    for l in range(K):
        b[l] = 1.0
    for j in range(n):
        d[j] = 1.0 if j < q else 0.0
    for l in range(K):
        basis[l] = q + l
    for it in range(max_pivots):
        e = -1
        best = eps
        for j in range(n):
            if d[j] > best:
                e = j
                if bland:
                    break
                best = d[j]
        if e < 0:
            done = True
            break
        p = -1
        ratio = INFINITY
        for i in range(K):
            if T[i * n + e] > 1e-11:
                r = b[i] / T[i * n + e]
                if r < ratio - 1e-14 or (r <= ratio + 1e-14 and p >= 0 and basis[i] < basis[p]):
                    ratio = r
                    p = i
        if p < 0:  # unbounded: impossible for a positive A; give up
            break
        if ratio <= 1e-14:
            degenerate += 1
            if degenerate > 2 * K:
                bland = True
        piv = T[p * n + e]
        for j in range(n):
            T[p * n + j] /= piv
        b[p] /= piv
        for i in range(K):
            if i != p:
                f = T[i * n + e]
                if f != 0.0:
                    for j in range(n):
                        T[i * n + j] -= f * T[p * n + j]
                    b[i] -= f * b[p]
        f = d[e]
        for j in range(n):
            d[j] -= f * T[p * n + j]
        basis[p] = e
    if done:
        for l in range(K):
            x = -d[q + l]
            lam[l] = x if x > 0.0 else 0.0
        for i in range(q):
            y[i] = 0.0
        for i in range(K):
            if basis[i] < q and b[i] > 0.0:
                y[basis[i]] = b[i]
    free(T)
    free(basis)
    return done


cdef int game_bounds_core(const double* C, const double* rho, Py_ssize_t m, Py_ssize_t K,
                          Py_ssize_t max_pivots, double stop_lo, double stop_hi,
                          double* lam_best, double* y_best, double* lo_out,
                          double* hi_out) noexcept nogil:
    """:func:`game_bounds` on ``C : (m, K)`` (C order); ``lam_best``, ``y_best`` may be NULL."""
    cdef Py_ssize_t l, t, k, i, q = 0, at, added, rnd
    cdef double worst, x, tot, ytot, h, acc, low, lo = -INFINITY, hi = INFINITY
    if m == 0:
        if lam_best != NULL:
            for l in range(K):
                lam_best[l] = 1.0 / K
        lo_out[0] = 0.0
        hi_out[0] = INFINITY
        return 0
    cdef char* inset = <char*>malloc(m)
    cdef int64_t* idx = <int64_t*>malloc(m * sizeof(int64_t))
    cdef double* lam = <double*>malloc((K + 2 * m) * sizeof(double))
    cdef double* y = lam + K
    cdef double* val = y + m
    for t in range(m):
        inset[t] = 0
    for l in range(K + 1):  # each edge's worst row, and the centroid's
        worst = INFINITY
        at = 0
        for t in range(m):
            if l < K:
                x = C[t * K + l] - rho[t]
            else:
                x = 0.0
                for k in range(K):
                    x += C[t * K + k]
                x = x / K - rho[t]
            if x < worst:
                worst = x
                at = t
        if not inset[at]:
            inset[at] = 1
            idx[q] = at
            q += 1
    while True:
        if not _game_tableau(C, rho, K, idx, q, max_pivots, lam, y):
            lo, hi = -INFINITY, INFINITY
            break
        tot = 0.0
        for l in range(K):
            tot += lam[l]
        ytot = 0.0
        for i in range(q):
            ytot += y[i]
        if tot <= 0.0 or ytot <= 0.0:
            lo, hi = -INFINITY, INFINITY
            break
        h = -INFINITY
        for l in range(K):
            acc = 0.0
            for i in range(q):
                t = idx[i]
                acc += y[i] * (C[t * K + l] - rho[t])
            if acc / ytot > h:
                h = acc / ytot
        if h < hi:
            hi = h
            if y_best != NULL:
                for t in range(m):
                    y_best[t] = 0.0
                for i in range(q):
                    y_best[idx[i]] = y[i] / ytot
        low = INFINITY
        for t in range(m):
            acc = 0.0
            for l in range(K):
                acc += C[t * K + l] * lam[l]
            val[t] = acc / tot - rho[t]
            if val[t] < low:
                low = val[t]
        if low > lo:
            lo = low
            if lam_best != NULL:
                for l in range(K):
                    lam_best[l] = lam[l] / tot
        if lo >= hi - 1e-13 * (1.0 + fabs(hi)) or lo >= stop_lo or hi < stop_hi:
            break
        # add the K + 1 rows outside the subset that lambda misses most, below hi
        added = 0
        for rnd in range(K + 1):
            worst = hi
            at = -1
            for t in range(m):
                if not inset[t] and val[t] < worst:
                    worst = val[t]
                    at = t
            if at < 0:
                break
            inset[at] = 1
            idx[q] = at
            q += 1
            added += 1
        if added == 0:
            break
    free(inset)
    free(idx)
    free(lam)
    lo_out[0] = lo
    hi_out[0] = hi
    return 0


def game_bounds(C, rho, max_pivots, stop_lo=np.inf, stop_hi=-np.inf, lam_best=None,
                y_best=None):
    """Certified bounds ``lo <= v <= hi`` on ``v = max_{lambda in simplex} min_t (C lambda - rho)_t``,
    the value of Proposition 1's LP as a matrix game (``v >= 0``: the zone is met).

    By constraint generation: the game on a few rows (each cone edge's worst row and the
    centroid's worst) is solved exactly (a dense simplex on its dual), and the rows its
    ``lambda`` misses most are added until no row lowers the value. Each round gives a strategy
    for each side, and the bounds are *evaluated*, not taken from a tableau: ``lo = min_t (C
    lambda - rho)_t`` over every row is met by the convex combination ``lambda`` itself, and
    ``hi = max_l sum_t y_t (C_tl - rho_t)`` (``y`` on the subset, a mixed strategy over all
    rows) bounds every convex combination (a Farkas certificate when negative). Rounding in the
    simplex can only loosen them, never make them wrong. Returns ``(lo, hi)``; ``(-inf, inf)``
    when the pivot budget runs out. With ``stop_lo`` / ``stop_hi`` it returns as soon as ``lo
    >= stop_lo`` or ``hi < stop_hi`` (both bounds only tighten from round to round, so that
    decision is final). ``lam_best`` (optional, ``K`` entries) gets the convex combination that
    meets ``lo``, and ``y_best`` (optional, ``m`` entries) the mixed strategy over the rows that
    proves ``hi`` (weights summing to 1, at most ``K`` of them nonzero).
    """
    cdef const double[:, ::1] Cv = np.ascontiguousarray(C, dtype=np.float64)
    cdef const double[::1] rv = np.ascontiguousarray(rho, dtype=np.float64)
    cdef double[::1] lb, yb
    cdef double* plam = NULL
    cdef double* py = NULL
    cdef double lo = 0.0, hi = 0.0
    cdef Py_ssize_t m = Cv.shape[0], K = Cv.shape[1], mp = max_pivots
    cdef double slo = stop_lo, shi = stop_hi
    if lam_best is not None:
        lb = lam_best
        plam = &lb[0]
    if y_best is not None:
        yb = y_best
        if yb.shape[0] > 0:
            py = &yb[0]
    with nogil:
        game_bounds_core(&Cv[0, 0], &rv[0], m, K, mp, slo, shi, plam, py, &lo, &hi)
    return lo, hi


# -- a pair without a solver ---------------------------------------------------------------------


cdef int inclusion_core(const Cones* W, const Zones* Z, Py_ssize_t s, Py_ssize_t u,
                        double slack, double band, double* lam_out, double* far_out,
                        double* vals, int64_t* keep, double* rho,
                        Py_ssize_t* m_out) noexcept nogil:
    """:func:`inclusion_rows` into the caller's scratch (``vals``: ``n x K``, ``keep`` and
    ``rho``: ``n``, for the zone's ``n`` rows): ``C`` is ``vals[:m]`` with ``m`` in ``m_out``."""
    cdef Py_ssize_t K = W.K, a0 = Z.ptr[u], a1 = Z.ptr[u + 1], m = 0, t, l, i, l1, l2, j
    cdef const double* Ws = W.W + s * K * 6
    cdef double v, best, acc, lo = 0.0, hi = 0.0
    cdef bint viol, ok
    cdef double* y
    m_out[0] = 0
    for t in range(a0, a1):
        viol = False
        best = -INFINITY
        for l in range(K):
            v = dot6(Z.A + t * 6, Ws + l * 6)
            vals[m * K + l] = v
            if v < Z.r[t]:
                viol = True
            if v - Z.r[t] > best:
                best = v - Z.r[t]
        if best < slack:
            return MISSES
        if viol:
            keep[m] = t
            m += 1
    m_out[0] = m
    # the witnesses and the certificate do not depend on the row order: zone order here, the
    # facet order only for a solver
    for i in range(m):
        rho[i] = Z.r[keep[i]]
    # the centroid, then the midpoints: a . p is the same combination of the row's C values
    ok = True
    for i in range(m):
        acc = 0.0
        for l in range(K):
            acc += vals[i * K + l]
        if acc / K < rho[i]:
            ok = False
            break
    if ok:
        for l in range(K):
            lam_out[l] = 1.0 / K
        return FILLS
    for l1 in range(K):
        for l2 in range(l1 + 1, K):
            ok = True
            for i in range(m):
                if 0.5 * (vals[i * K + l1] + vals[i * K + l2]) < rho[i]:
                    ok = False
                    break
            if ok:
                for l in range(K):
                    lam_out[l] = 0.0
                lam_out[l1] = 0.5
                lam_out[l2] = 0.5
                return FILLS
    if band >= 0.0:
        y = <double*>malloc((m + 1) * sizeof(double))
        for i in range(m):
            y[i] = 0.0
        game_bounds_core(vals, rho, m, K, 50 * (m + K), 0.0, -band, lam_out, y, &lo, &hi)
        if lo >= 0.0:
            free(y)
            return LP_FILLS
        if hi < -band:
            for i in range(2 * K):
                far_out[i] = 0.0
            j = 0
            for i in range(m):
                if y[i] > 0.0 and j < K:
                    far_out[j] = keep[i] - a0
                    far_out[K + j] = y[i]
                    j += 1
            free(y)
            return LP_MISSES
        free(y)
    return NEEDS_LP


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


def inclusion_rows(const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
                   const int64_t[::1] Zf, const int64_t[::1] zptr, Py_ssize_t s, Py_ssize_t u,
                   double slack, double band, double[::1] lam_out, double[::1] far_out):
    """Proposition 1 for point ``s`` and finger zone ``u``, as far as it goes without a solver.

    Returns ``(answer, C, rho)``. ``answer`` is ``MISSES`` when the necessary test fails (some
    facet of the zone has every wrench of ``s`` on its wrong side: ``max_l a_t . w_l - rho_t <
    slack``), ``FILLS`` when a witness proves the zone met (the centroid or the midpoint of two
    wrenches meets every facet), ``LP_FILLS`` / ``LP_MISSES`` when :func:`game_bounds` (with
    ``band >= 0``) certifies it, and ``NEEDS_LP`` otherwise: then the LP over ``(C, rho)``
    decides, with ``C[t, l] = a_t . w_l`` for the facets that some wrench violates (``< rho_t``;
    the others hold for every convex combination), in ascending facet order (``Zf``: the facet
    of every row of ``ZA``). On ``FILLS`` and ``LP_FILLS`` the convex combination that meets
    the zone goes to ``lam_out[:K]`` (weights summing to 1); on ``LP_MISSES`` the Farkas vector
    goes to ``far_out`` (``2 K`` entries: zone-local rows, then their weights summing to 1;
    unused entries weigh 0), for :func:`_farkas_misses`.
    """
    cdef Cones c = _cones(W)
    cdef Zones z = _zones(ZA, Zr, Zf, zptr)
    cdef Py_ssize_t K = c.K, n = zptr[u + 1] - zptr[u], m = 0, i
    cdef cnp.ndarray vals = np.empty((max(n, 1), K), dtype=np.float64)
    cdef cnp.ndarray keep = np.empty(max(n, 1), dtype=np.int64)
    cdef cnp.ndarray rho = np.empty(max(n, 1), dtype=np.float64)
    cdef double* pv = <double*>cnp.PyArray_DATA(vals)
    cdef int64_t* pk = <int64_t*>cnp.PyArray_DATA(keep)
    cdef double* pr = <double*>cnp.PyArray_DATA(rho)
    cdef int answer
    cdef double* pf = &far_out[0] if far_out.shape[0] > 0 else NULL
    with nogil:
        answer = inclusion_core(&c, &z, s, u, slack, band, &lam_out[0], pf, pv, pk, pr, &m)
    if answer == MISSES:
        return MISSES, np.empty((0, K)), np.empty(0)
    if answer != NEEDS_LP:
        return answer, vals[:m], rho[:m]
    order = np.argsort(np.asarray(Zf)[keep[:m]])
    return NEEDS_LP, np.ascontiguousarray(vals[:m][order]), np.ascontiguousarray(rho[:m][order])


# -- the LP stage's quick certificates ----------------------------------------------------------


cdef Py_ssize_t combination_miss(const Cones* W, const Zones* Z, Py_ssize_t a0, Py_ssize_t a1,
                                 Py_ssize_t s, const double* row) noexcept nogil:
    """The first facet of a zone (rows ``a0 : a1``; returned zone-local) that the zone's last
    combination (``row[COMB : COMB + K]``, the zone's row of the table) of point ``s``'s wrenches
    misses, or -1 when it meets every one (the witness)."""
    cdef Py_ssize_t K = W.K, l, t
    cdef const double* Ws = W.W + s * K * 6
    cdef double x[6]
    cdef double g, v
    x[0] = x[1] = x[2] = x[3] = x[4] = x[5] = 0.0
    for l in range(K):
        g = row[COMB + l] / 1.0
        if g != 0.0:
            x[0] += g * Ws[l * 6 + 0]
            x[1] += g * Ws[l * 6 + 1]
            x[2] += g * Ws[l * 6 + 2]
            x[3] += g * Ws[l * 6 + 3]
            x[4] += g * Ws[l * 6 + 4]
            x[5] += g * Ws[l * 6 + 5]
    for t in range(a0, a1):
        v = dot6(Z.A + t * 6, x)
        if v < Z.r[t]:
            return t - a0
    return -1


cdef bint farkas_misses(const Cones* W, const Zones* Z, Py_ssize_t s, Py_ssize_t u,
                        const double* row, double band) noexcept nogil:
    """Whether the zone's last Farkas vector (``row``, the zone's row of the table) proves that
    no convex combination of point ``s``'s wrenches meets zone ``u``: with weights ``y_i``
    (summing to 1) on rows ``t_i``, ``max_l sum_i y_i (a_t_i . w_l - rho_t_i) < -band`` bounds
    ``sum_i y_i (a_t_i . x - rho_t_i)`` for every combination ``x``, so some facet is missed
    by more than ``band``: the test of :func:`game_bounds`'s ``hi``, on at most ``K`` rows."""
    cdef Py_ssize_t K = W.K, i, l, t, a0 = Z.ptr[u]
    cdef Py_ssize_t fr = farkas_rows(K), fy = farkas_weights(K)
    cdef const double* Ws = W.W + s * K * 6
    cdef double tot = 0.0, acc, y, v
    for i in range(K):
        tot += row[fy + i]
    if tot <= 0.0:
        return False
    for l in range(K):
        acc = 0.0
        for i in range(K):
            y = row[fy + i]
            if y > 0.0:
                t = a0 + <Py_ssize_t>row[fr + i]
                v = dot6(Z.A + t * 6, Ws + l * 6)
                acc += y * (v - Z.r[t])
        if acc / tot >= -band:
            return False
    return True


def _combination_miss(const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
                      Py_ssize_t a0, Py_ssize_t a1, Py_ssize_t s, const double[:, ::1] cen,
                      Py_ssize_t u, Py_ssize_t K):
    """The first facet of zone ``u`` (rows ``a0 : a1``; returned zone-local) that the
    combination ``cen[u, 8 : 8 + K]`` of point ``s``'s wrenches misses, or -1 when it meets
    every one (the witness). Rows are tightest first, so a miss usually shows at once."""
    cdef Cones c = _cones(W)
    cdef Zones z
    z.A = &ZA[0, 0]
    z.r = &Zr[0]
    return combination_miss(&c, &z, a0, a1, s, &cen[u, 0])


def _farkas_misses(const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
                   const int64_t[::1] zptr, Py_ssize_t s, Py_ssize_t u, const double[:, ::1] cen,
                   Py_ssize_t K, double band):
    """Whether the zone's last Farkas vector (``cen[u, 10 + K :]``, see
    :func:`icr_opt._zone_kernels.zone_table`) proves that no convex combination of point
    ``s``'s wrenches meets zone ``u`` (a neighbouring point's certificate often serves)."""
    cdef Cones c = _cones(W)
    cdef Zones z
    z.A = &ZA[0, 0]
    z.r = &Zr[0]
    z.ptr = &zptr[0]
    return bool(farkas_misses(&c, &z, s, u, &cen[u, 0], band))


# -- constraint generation on a zone's rows ------------------------------------------------------


cdef int workspace_alloc(Workspace* ws, Py_ssize_t K, const int64_t* zptr, Py_ssize_t nz,
                         const double* Zr, bint lp) noexcept nogil:
    """:func:`lp_workspace` in C memory (free it with :func:`workspace_free`)."""
    cdef Py_ssize_t cap, n = 1, u, t, nfw, niw
    cdef double zmax
    if not lp:
        ws.nfw = 0
        ws.niw = 1
        ws.fw = NULL
        ws.iw = <int64_t*>malloc(2 * sizeof(int64_t))
        ws.bw = ws.iw + 1
        ws.iw[0] = 0
        ws.bw[0] = 0
        return 0
    cap = LAZY_ROWS_PER_WRENCH_C * K + 2
    nfw = 2 * cap * K + K * K + 2 * cap + 8 * K + 8 + nz
    ws.fw = <double*>malloc(nfw * sizeof(double))
    ws.nfw = nfw
    for u in range(nz):
        if zptr[u + 1] - zptr[u] > n:
            n = zptr[u + 1] - zptr[u]
        zmax = 0.0
        for t in range(zptr[u], zptr[u + 1]):
            if fabs(Zr[t]) > zmax:
                zmax = fabs(Zr[t])
        ws.fw[nfw - nz + u] = zmax
    niw = cap + 2 * K + 2
    ws.iw = <int64_t*>malloc((niw + n) * sizeof(int64_t))
    ws.niw = niw
    ws.bw = ws.iw + niw
    for t in range(niw + n):
        ws.iw[t] = 0
    return 0


cdef void workspace_free(Workspace* ws) noexcept nogil:
    free(ws.fw)
    free(ws.iw)
    ws.fw = NULL
    ws.iw = NULL


def lp_workspace(Py_ssize_t K, const int64_t[::1] zptr, const double[::1] Zr, lp):
    """Scratch arrays of the compiled LP stage (:func:`_lazy_pair`) for ``K`` wrenches a point
    and the zones ``zptr``, allocated once per growth (``lp``; else empty): ``(fw, iw, bw)``:
    floats (the last ``nz`` each zone's largest ``|rho_t|``), integers (the last one a call
    counter) and one stamp a zone row."""
    cdef Py_ssize_t nz = zptr.shape[0] - 1, cap, n = 1, u, t
    cdef double zmax
    if not lp:
        return np.zeros(0), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    cap = LAZY_ROWS_PER_WRENCH_C * K + 2
    fw = np.empty(2 * cap * K + K * K + 2 * cap + 8 * K + 8 + nz, dtype=np.float64)
    cdef double[::1] f = fw
    for u in range(nz):
        if zptr[u + 1] - zptr[u] > n:
            n = zptr[u + 1] - zptr[u]
        zmax = 0.0
        for t in range(zptr[u], zptr[u + 1]):
            if fabs(Zr[t]) > zmax:
                zmax = fabs(Zr[t])
        f[f.shape[0] - nz + u] = zmax
    return fw, np.zeros(cap + 2 * K + 2, dtype=np.int64), np.zeros(n, dtype=np.int64)


cdef LazyOffsets lazy_offsets(Py_ssize_t K, Py_ssize_t cap) noexcept nogil:
    """Where :func:`_lazy_pair`'s arrays start in the scratch floats ``fw`` (row-major):
    ``C`` (``cap x K``, the subset's values ``a_t . w_l``), ``T`` (``K x cap``, the tableau's
    subset columns), ``B`` (``K x K``, its slack columns, ``B^-1``), ``r`` (the subset's
    offsets), ``dc`` and ``ds`` (reduced costs of the subset's columns and of the slacks),
    ``b`` (basic values), ``lam``, ``col`` (a pivot column), ``lo`` (``lam_out``, ``K + 1``)
    and ``far`` (``far_out``, ``2 K``)."""
    cdef LazyOffsets o
    o.C = 0
    o.T = o.C + cap * K
    o.B = o.T + K * cap
    o.r = o.B + K * K
    o.dc = o.r + cap
    o.ds = o.dc + cap
    o.b = o.ds + K
    o.lam = o.b + K
    o.col = o.lam + K
    o.lo = o.col + K
    o.far = o.lo + K + 1
    return o


def _lazy_offsets(Py_ssize_t K, Py_ssize_t cap):
    """:func:`lazy_offsets` as a tuple ``(C, T, B, r, dc, ds, b, lam, col, lo, far)``."""
    cdef LazyOffsets o = lazy_offsets(K, cap)
    return o.C, o.T, o.B, o.r, o.dc, o.ds, o.b, o.lam, o.col, o.lo, o.far


cdef inline bint _lazy_add(const Cones* W, const Zones* Z, Py_ssize_t t, Py_ssize_t s,
                           double slack, double shift, Py_ssize_t q, double* fw,
                           Py_ssize_t cap, const LazyOffsets* o) noexcept nogil:
    """Zone row ``t`` joins :func:`_lazy_pair`'s subset as its row ``q``: its ``K`` values
    ``a_t . w_l``, the necessary test on it (False when every wrench misses the facet), and
    its column of the game's tableau, ``B^-1 a`` with ``a_l = a_t . w_l - rho_t + shift``, and
    reduced cost ``1 - c_B' B^-1 a = 1 + ds . a``."""
    cdef Py_ssize_t K = W.K, l, i, c0 = o.C + q * K
    cdef const double* Ws = W.W + s * K * 6
    cdef double best = -INFINITY, v, off, dn, acc
    for l in range(K):
        v = dot6(Z.A + t * 6, Ws + l * 6)
        fw[c0 + l] = v
        if v - Z.r[t] > best:
            best = v - Z.r[t]
    if best < slack:
        return False
    fw[o.r + q] = Z.r[t]
    off = shift - Z.r[t]
    dn = 1.0
    for l in range(K):
        dn += fw[o.ds + l] * (fw[c0 + l] + off)
    for i in range(K):
        acc = 0.0
        for l in range(K):
            acc += fw[o.B + i * K + l] * (fw[c0 + l] + off)
        fw[o.T + i * cap + q] = acc
    fw[o.dc + q] = dn
    return True


cdef inline bint _lazy_simplex(Py_ssize_t K, Py_ssize_t q, Py_ssize_t cap, double* fw,
                               int64_t* iw, const LazyOffsets* o) noexcept nogil:
    """:func:`game_bounds`'s primal simplex on the dual of the game, from the current basis:
    ``K`` tableau rows, the subset's ``q`` columns (``T``) and the slacks' (``B``), in the
    scratch floats (:func:`lazy_offsets`); the basis is ``iw[cap : cap + K]`` (entries
    ``< cap`` are subset columns, ``cap + l`` slack ``l``). Dantzig's rule, Bland's after
    repeated degenerate pivots. False when the pivot budget runs out."""
    cdef bint bland = False
    cdef Py_ssize_t degenerate = 0, it, e, j, l, i, p
    cdef double best, ratio, ci, r, piv, f
    for it in range(50 * (q + K)):
        e = -1
        best = 1e-12
        for j in range(q):
            if fw[o.dc + j] > best:
                e = j
                if bland:
                    break
                best = fw[o.dc + j]
        if e < 0 or not bland:
            for l in range(K):
                if fw[o.ds + l] > best:
                    e = cap + l
                    if bland:
                        break
                    best = fw[o.ds + l]
        if e < 0:
            return True
        for i in range(K):
            fw[o.col + i] = fw[o.T + i * cap + e] if e < cap else fw[o.B + i * K + e - cap]
        p = -1
        ratio = INFINITY
        for i in range(K):
            ci = fw[o.col + i]
            if ci > 1e-11:
                r = fw[o.b + i] / ci
                if r < ratio - 1e-14 or (
                    r <= ratio + 1e-14 and p >= 0 and iw[cap + i] < iw[cap + p]
                ):
                    ratio = r
                    p = i
        if p < 0:  # unbounded: impossible for a positive matrix; give up
            return False
        if ratio <= 1e-14:
            degenerate += 1
            if degenerate > 2 * K:
                bland = True
        piv = fw[o.col + p]
        for j in range(q):
            fw[o.T + p * cap + j] /= piv
        for l in range(K):
            fw[o.B + p * K + l] /= piv
        fw[o.b + p] /= piv
        for i in range(K):
            if i != p:
                f = fw[o.col + i]
                if f != 0.0:
                    for j in range(q):
                        fw[o.T + i * cap + j] -= f * fw[o.T + p * cap + j]
                    for l in range(K):
                        fw[o.B + i * K + l] -= f * fw[o.B + p * K + l]
                    fw[o.b + i] -= f * fw[o.b + p]
        f = fw[o.dc + e] if e < cap else fw[o.ds + e - cap]
        for j in range(q):
            fw[o.dc + j] -= f * fw[o.T + p * cap + j]
        for l in range(K):
            fw[o.ds + l] -= f * fw[o.B + p * K + l]
        iw[cap + p] = e
    return False


cdef inline void _lazy_lead(double* row, Py_ssize_t seed, Py_ssize_t K,
                            Py_ssize_t r) noexcept nogil:
    """Zone row ``r``, which every wrench of a point missed, becomes the zone's only seed row:
    the next point is tried against it first."""
    cdef Py_ssize_t i
    row[seed] = r
    for i in range(1, K):
        row[seed + i] = -1.0


cdef inline void _lazy_seeds(double* row, Py_ssize_t seed, Py_ssize_t K, Py_ssize_t cap,
                             const double* fw, const int64_t* iw,
                             const LazyOffsets* o) noexcept nogil:
    """The subset rows basic in :func:`_lazy_pair`'s final game (at most ``K``) become the
    zone's seed rows, the rest of them -1."""
    cdef Py_ssize_t i, j = 0
    for i in range(K):
        if iw[cap + i] < cap and fw[o.b + i] > 0.0:
            row[seed + j] = iw[iw[cap + i]]
            j += 1
    for i in range(j, K):
        row[seed + i] = -1.0


cdef int lazy_pair(const Cones* W, const Zones* Z, Py_ssize_t a0, Py_ssize_t a1, double zmax,
                   Py_ssize_t s, double slack, double band, double* row,
                   Workspace* ws) noexcept nogil:
    """:func:`_lazy_pair` on the zone's row ``row`` of the table and the scratch ``ws``."""
    cdef Py_ssize_t K = W.K, cap = LAZY_ROWS_PER_WRENCH_C * K + 2
    cdef LazyOffsets o = lazy_offsets(K, cap)
    cdef double* fw = ws.fw
    cdef int64_t* iw = ws.iw
    cdef int64_t* bw = ws.bw
    cdef const double* Ws = W.W + s * K * 6
    cdef Py_ssize_t i, l, k, seed = seeds(K), n = a1 - a0, q = 0, first = -1, r, rnd, j, t
    cdef Py_ssize_t added
    cdef int64_t stamp
    cdef double wmax = 0.0, acc, shift, ytot, h, x, tot, v
    cdef double xs[6]
    cdef double g
    cdef bint have, missed
    for i in range(K * K):
        fw[o.B + i] = 0.0
    for l in range(K):
        fw[o.B + l * K + l] = 1.0
        iw[cap + l] = cap + l  # the basis: the slacks
        fw[o.b + l] = 1.0
        fw[o.ds + l] = 0.0
    iw[ws.niw - 1] += 1  # this call's stamp: zone row t is in the subset when bw[t - a0] is it
    stamp = iw[ws.niw - 1]
    for l in range(K):
        acc = 0.0
        for k in range(6):
            acc += fabs(Ws[l * 6 + k])
        if acc > wmax:
            wmax = acc
    shift = 1.0 + 1.01 * (wmax + zmax)
    if row[has_comb(K)] > 0.0:
        first = combination_miss(W, Z, a0, a1, s, row)
        if first < 0:  # it meets every facet: the witness, as the neighbour's
            for l in range(K):
                fw[o.lo + l] = row[COMB + l]
            return FILLS
    for i in range(K + 1):  # that facet, and the rows that decided the zone's last pair
        r = first if i == 0 else <Py_ssize_t>row[seed + i - 1]
        if r < 0:
            if i == 0:
                continue
            break
        if r >= n or bw[r] == stamp:
            continue
        if not _lazy_add(W, Z, a0 + r, s, slack, shift, q, fw, cap, &o):
            if i == 0:  # every wrench misses the facet the last combination missed: it leads
                _lazy_lead(row, seed, K, r)
            return MISSES  # (a seed row: the seeds stay)
        iw[q] = r
        bw[r] = stamp
        q += 1
    if q == 0:
        have = row[has_comb(K)] > 0.0
        for l in range(K):
            fw[o.lam + l] = row[COMB + l] if have else 1.0 / K
    for rnd in range(cap + 1):
        if q > 0:
            if not _lazy_simplex(K, q, cap, fw, iw, &o):
                return NEEDS_LP
            ytot = 0.0
            for i in range(K):
                if iw[cap + i] < cap and fw[o.b + i] > 0.0:
                    ytot += fw[o.b + i]
            if not ytot > 0.0:
                return NEEDS_LP
            # y can prove a miss only if the subset's game is worth less than -band: 1 / ytot
            # is the shifted game's value (h, evaluated below, bounds it from above)
            if 1.0 / ytot - shift < -0.5 * band:
                h = -INFINITY
                for l in range(K):
                    acc = 0.0
                    for i in range(K):
                        j = iw[cap + i]
                        if j < cap and fw[o.b + i] > 0.0:
                            acc += fw[o.b + i] * (fw[o.C + j * K + l] - fw[o.r + j])
                    if acc / ytot > h:
                        h = acc / ytot
                if h < -band:
                    for i in range(2 * K):
                        fw[o.far + i] = 0.0
                    j = 0
                    for i in range(K):
                        if iw[cap + i] < cap and fw[o.b + i] > 0.0:
                            fw[o.far + j] = iw[iw[cap + i]]
                            fw[o.far + K + j] = fw[o.b + i] / ytot
                            j += 1
                    _lazy_seeds(row, seed, K, cap, fw, iw, &o)
                    return LP_MISSES
            for l in range(K):
                x = -fw[o.ds + l]
                fw[o.lam + l] = x if x > 0.0 else 0.0
        tot = 0.0
        for l in range(K):
            tot += fw[o.lam + l]
        if not tot > 0.0:
            return NEEDS_LP
        xs[0] = xs[1] = xs[2] = xs[3] = xs[4] = xs[5] = 0.0
        for l in range(K):
            g = fw[o.lam + l] / tot
            if g != 0.0:
                xs[0] += g * Ws[l * 6 + 0]
                xs[1] += g * Ws[l * 6 + 1]
                xs[2] += g * Ws[l * 6 + 2]
                xs[3] += g * Ws[l * 6 + 3]
                xs[4] += g * Ws[l * 6 + 4]
                xs[5] += g * Ws[l * 6 + 5]
        # the first facet x misses outside the subset joins it
        missed = False
        added = -1
        for t in range(a0, a1):
            v = dot6(Z.A + t * 6, xs)
            if v < Z.r[t]:
                missed = True
                if bw[t - a0] != stamp:
                    added = t
                    break
        if not missed:  # every facet met: the witness
            for l in range(K):
                fw[o.lo + l] = fw[o.lam + l] / tot
            if q > 0:
                _lazy_seeds(row, seed, K, cap, fw, iw, &o)
            return FILLS
        if added < 0 or q == cap:  # missed only inside the subset, or too many rows
            return NEEDS_LP
        if not _lazy_add(W, Z, added, s, slack, shift, q, fw, cap, &o):
            _lazy_lead(row, seed, K, added - a0)  # every wrench misses this facet
            return MISSES
        iw[q] = added - a0
        bw[added - a0] = stamp
        q += 1
    return NEEDS_LP


def _lazy_pair(const double[:, :, ::1] W, const double[:, ::1] ZA, const double[::1] Zr,
               Py_ssize_t a0, Py_ssize_t a1, double zmax, Py_ssize_t s, double slack,
               double band, double[:, ::1] cen, Py_ssize_t u, double[::1] fw, int64_t[::1] iw,
               int64_t[::1] bw):
    """Proposition 1 for point ``s`` and zone ``u`` (rows ``a0 : a1``) by constraint generation
    on the rows themselves, without :func:`inclusion_rows`'s pass (``K`` dot products on every
    row).

    First the zone's last convex combination (``cen[u, 8 : 8 + K]``) is tried on the point's
    own wrenches, reading rows until one is missed: a neighbour's weights often serve (the
    witness, ``FILLS``). Otherwise the subset starts from the facet it missed and the rows that
    decided the zone's last pair (``cen[u, 10 + 3K :]``, see
    :func:`icr_opt._zone_kernels.zone_table`): a neighbouring point is usually decided by the
    same facets. Each round solves the game on the subset, which gives a convex combination
    ``lambda`` and a mixed strategy ``y`` over the subset's rows, then reads the rows with the
    combined wrench ``x = sum_l lambda_l w_l`` (one dot product a row; with an empty subset
    ``lambda`` is the zone's last combination, else the centroid):

    - ``x`` meets every facet: it is the witness (``FILLS``, the test
      :func:`_combination_miss` makes);
    - else the first facet ``x`` misses outside the subset joins it, with the necessary test
      on that row (``MISSES`` when every wrench misses it);
    - a subset's Farkas vector bounds the whole zone's value, so ``max_l sum_i y_i (a_i . w_l -
      rho_i) < -band`` proves the pair missed (``LP_MISSES``, :func:`game_bounds`'s ``hi``).

    The game is :func:`game_bounds`'s simplex on its dual, kept from round to round: a new row
    is a new column of the tableau, whose basis stays feasible, so a round takes a pivot or
    two. The shift that makes the game's matrix positive is fixed for the pair from ``|a_t| =
    1``: ``a_t . w_l - rho_t >= -(|w_l|_1 + zmax)``, ``zmax`` the zone's largest ``|rho_t|``.
    Every answer is one of :func:`inclusion_rows`'s certificates, checked the same way;
    ``NEEDS_LP`` (no certificate within :data:`LAZY_ROWS_PER_WRENCH` ``* K + 2`` rows) leaves
    the pair to it. The combination goes to the scratch floats at :func:`_lazy_offsets`'s
    ``lo`` on ``FILLS``, the Farkas vector (as :func:`inclusion_rows` writes it) at ``far`` on
    ``LP_MISSES``."""
    cdef Cones c = _cones(W)
    cdef Zones z
    cdef Workspace ws
    cdef int answer
    z.A = &ZA[0, 0]
    z.r = &Zr[0]
    ws.fw = &fw[0]
    ws.nfw = fw.shape[0]
    ws.iw = &iw[0]
    ws.niw = iw.shape[0]
    ws.bw = &bw[0]
    with nogil:
        answer = lazy_pair(&c, &z, a0, a1, zmax, s, slack, band, &cen[u, 0], &ws)
    return answer
