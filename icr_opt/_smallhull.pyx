# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""A compiled Quickhull for small point sets in general position, certified or refused.

qhull pays about 1.5 µs per facet on a small 6-D hull (1.2 ms for the 28 wrenches of a
four-finger point-contact grasp, 600 facets), most of the time of a point-contact ICR. This is
the same algorithm (Barber, Dobkin and Huhdanpaa 1996: the furthest outside point is added, its
visible facets are replaced by the cone over their horizon, the outside points of the visible
facets are reassigned to the new facets), without qhull's precision machinery: it only accepts a
point set whose hull is unambiguous at a margin ``eps``, and says so otherwise.

:func:`small_hull` refuses (status not ``OK``) when a facet's points are nearly affinely
dependent, when the new facets around a horizon do not pair up across their ridges, or when the
finished hull fails its certificate; :mod:`icr_opt.hull` then runs qhull. Points on an
intermediate facet's plane are allowed (a point-contact wrench set has them: each contact's
wrenches span only 3 of the 6 dimensions); the certificate is checked in full before any answer:
every point that is not a vertex of a facet lies more than ``eps`` below it (one matrix product
of all normals and points, BLAS ``dgemm``), and every facet's neighbours point back at it. A
closed complex of supporting simplicial facets is the whole boundary of the convex hull, so an
accepted answer is the unique simplicial hull: the simplices qhull finds on the same points.
Each new facet's normal is the positive combination of the two facets at its horizon ridge (a
pencil); its offset passes through its vertices' centroid. On the reference grasps the
equations agree with qhull's within 1e-13 (ill-conditioned facets), and ``eps`` is 1e-10 of
the largest coordinate (:data:`icr_opt.hull.SMALL_HULL_EPS`).
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport INFINITY, fabs, sqrt
from libc.stdint cimport int32_t, int64_t, uint64_t
from libc.stdlib cimport free, malloc
from scipy.linalg.cython_blas cimport dgemm

cnp.import_array()

#: ``small_hull`` status: accepted; refused (near-degenerate, run qhull); out of room.
OK, DEGENERATE, FULL = 0, 1, 2
cdef enum:
    H_OK = 0
    H_DEGENERATE = 1
    H_FULL = 2
#: The dimension (wrench space), a compile-time constant: loops of known length unroll.
D = 6
cdef enum:
    d = 6


cdef inline bint _plane(const double* X, const int64_t* vs, const double* inner, double eps,
                        double* A, double* b, Py_ssize_t j, double* M, int64_t* col,
                        double* y) noexcept nogil:
    """Unit normal and offset of the hyperplane through points ``X[vs]`` into ``A[j], b[j]``,
    oriented so that ``inner`` lies below it by more than ``eps``; False if degenerate.

    The normal is the null vector of the ``(d - 1, d)`` difference matrix, by Gaussian
    elimination with full pivoting (``M``, ``col``, ``y``: work space)."""
    cdef Py_ssize_t i, k, r, c, pi, pk
    cdef double scale = 0.0, best, t, f, s, n2, nrm, off, din
    cdef int64_t ti
    for i in range(d - 1):
        for k in range(d):
            M[i * d + k] = X[vs[i + 1] * d + k] - X[vs[0] * d + k]
    for k in range(d):
        col[k] = k
    for i in range(d - 1):
        for k in range(d):
            if fabs(M[i * d + k]) > scale:
                scale = fabs(M[i * d + k])
    if scale == 0.0:
        return False
    for i in range(d - 1):  # eliminate with the largest remaining entry as pivot
        pi, pk, best = i, i, -1.0
        for r in range(i, d - 1):
            for c in range(i, d):
                if fabs(M[r * d + c]) > best:
                    best, pi, pk = fabs(M[r * d + c]), r, c
        if best <= 1e-12 * scale:
            return False
        if pi != i:
            for c in range(d):
                t = M[i * d + c]
                M[i * d + c] = M[pi * d + c]
                M[pi * d + c] = t
        if pk != i:
            for r in range(d - 1):
                t = M[r * d + i]
                M[r * d + i] = M[r * d + pk]
                M[r * d + pk] = t
            ti = col[i]
            col[i] = col[pk]
            col[pk] = ti
        for r in range(i + 1, d - 1):
            f = M[r * d + i] / M[i * d + i]
            if f != 0.0:
                for c in range(i, d):
                    M[r * d + c] -= f * M[i * d + c]
    # the last (permuted) column is free: x_free = 1, back-substitute the pivots
    y[d - 1] = 1.0
    for i in range(d - 2, -1, -1):
        s = M[i * d + d - 1]
        for c in range(i + 1, d - 1):
            s += M[i * d + c] * y[c]
        y[i] = -s / M[i * d + i]
    n2 = 0.0
    for k in range(d):
        n2 += y[k] * y[k]
    nrm = sqrt(n2)
    for k in range(d):
        A[j * d + col[k]] = y[k] / nrm
    off = 0.0
    for k in range(d):
        off += A[j * d + k] * X[vs[0] * d + k]
    din = -off
    for k in range(d):
        din += A[j * d + k] * inner[k]
    if din > 0.0:
        for k in range(d):
            A[j * d + k] = -A[j * d + k]
        off = -off
        din = -din
    b[j] = off
    return din < -eps


cdef inline double _dist(const double* X, Py_ssize_t p, const double* A, const double* b,
                         Py_ssize_t j) noexcept nogil:
    cdef double s = -b[j]
    cdef Py_ssize_t k
    for k in range(d):
        s += A[j * d + k] * X[p * d + k]
    return s


cdef inline bint _same_subridge(const int64_t* V, int64_t e, Py_ssize_t j, Py_ssize_t c,
                                int64_t p) noexcept nogil:
    """Whether facet ``e // d`` without ``p`` and its vertex at ``e % d`` has the vertices of
    facet ``j`` without ``p`` and its vertex at ``c``."""
    cdef Py_ssize_t je = e // d, ce = e % d, a, k
    cdef int64_t x
    cdef bint found
    for a in range(d):
        x = V[je * d + a]
        if a == ce or x == p:
            continue
        found = False
        for k in range(d):
            if k != c and V[j * d + k] == x:
                found = True
        if not found:
            return False
    return True


cdef inline double _residual(const double* X, Py_ssize_t i, Py_ssize_t o, const double* Q,
                             Py_ssize_t nq, double* r, int passes) noexcept nogil:
    """``r = X[i] - X[o]`` less its projections on the orthonormal rows ``Q[:nq]`` (Gram-Schmidt,
    ``passes`` times); returns ``|r|^2``."""
    cdef Py_ssize_t k, q, it
    cdef double c, s
    for k in range(d):
        r[k] = X[i * d + k] - X[o * d + k]
    for it in range(passes):
        for q in range(nq):
            c = 0.0
            for k in range(d):
                c += Q[q * d + k] * r[k]
            for k in range(d):
                r[k] -= c * Q[q * d + k]
    s = 0.0
    for k in range(d):
        s += r[k] * r[k]
    return s


ctypedef struct Work:
    # every array the hull allocates (freed together), and the answer: simp (out x d), eq
    # (out x (d + 1))
    int64_t* V
    int64_t* N
    double* A
    double* b
    int32_t* alive  # flags as int32, not char: a char store may alias the pointers here
    int32_t* visible
    int64_t* stack
    int64_t* vis
    int64_t* new
    int64_t* owner
    double* odist
    int32_t* is_vertex
    int64_t* mix
    int64_t* tab
    int64_t* th
    int32_t* paired
    int64_t* used
    double* An
    double* Dx
    double* Xt
    int32_t* simp
    double* eq
    Py_ssize_t out


cdef void _ridge_table(Work* w, Py_ssize_t size) noexcept nogil:
    """An empty open-addressing table of ``size`` slots: entry (``-1``: free), hash, paired,
    and the list of used slots."""
    cdef Py_ssize_t i
    free(w.tab)
    free(w.paired)
    w.tab = <int64_t*>malloc(3 * size * sizeof(int64_t))
    w.th = w.tab + size
    w.used = w.th + size
    w.paired = <int32_t*>malloc(size * sizeof(int32_t))
    for i in range(size):
        w.tab[i] = -1
        w.paired[i] = 0
        w.used[i] = -1


cdef int _hull(const double* X, Py_ssize_t m, double eps_rel, Py_ssize_t cap,
               Work* w) noexcept nogil:
    """:func:`small_hull`'s status; on ``H_OK`` the answer in ``w.simp``, ``w.eq``."""
    cdef Py_ssize_t i, k, n, q, o, j, a, c, nf = 0, far, nvis, ns, nn, nu, size, mask, out
    cdef Py_ssize_t slot
    cdef double scale = 0.0, eps, best, s, nr, t, dj, dq, n2, nrm, bb
    cdef int64_t sim[7]
    cdef double Q[36]
    cdef double r[6]
    cdef double inner[6]
    cdef int64_t vs[6]
    cdef double M[30]
    cdef int64_t col[6]
    cdef double y[6]
    cdef int64_t p, hr, h, e
    cdef uint64_t z, x
    cdef bint back
    cdef char ta = b'n', tb = b'n'
    cdef int gm, gn, gk = d, glda, gldb = d, gldc
    cdef double one = 1.0, zero = 0.0
    for i in range(m):
        for k in range(d):
            if fabs(X[i * d + k]) > scale:
                scale = fabs(X[i * d + k])
    if m <= d or scale == 0.0:
        return H_DEGENERATE
    eps = eps_rel * scale
    # -- the initial simplex: d + 1 points, each the furthest from the span of those before
    far, best = 0, -1.0
    for i in range(m):  # the first: the point with the largest coordinate sum
        s = 0.0
        for k in range(d):
            s += X[i * d + k]
        if i == 0 or s > best:
            best, far = s, i
    sim[0] = far
    for i in range(36):  # orthonormal basis of the simplex's directions so far
        Q[i] = 0.0
    for n in range(1, d + 1):
        far, best = -1, -1.0
        for i in range(m):
            s = _residual(X, i, sim[0], Q, n - 1, r, 1)
            if s > best:
                best, far = s, i
        if best <= (1e3 * eps) * (1e3 * eps):
            return H_DEGENERATE
        nr = sqrt(_residual(X, far, sim[0], Q, n - 1, r, 2))  # reorthogonalised
        for k in range(d):
            Q[(n - 1) * d + k] = r[k] / nr
        sim[n] = far
    for k in range(d):
        inner[k] = 0.0
    for n in range(d + 1):
        for k in range(d):
            inner[k] += X[sim[n] * d + k] / (d + 1)
    # -- facet storage
    cap = max(cap, 2 * (d + 1))
    w.V = <int64_t*>malloc(cap * d * sizeof(int64_t))  # vertices
    # N[j, k]: the neighbour across the ridge without V[j, k]
    w.N = <int64_t*>malloc(cap * d * sizeof(int64_t))
    w.A = <double*>malloc(cap * (d + 1) * sizeof(double))
    w.b = w.A + cap * d
    w.alive = <int32_t*>malloc(2 * cap * sizeof(int32_t))
    w.visible = w.alive + cap
    for i in range(2 * cap):
        w.alive[i] = 0
    w.stack = <int64_t*>malloc(3 * cap * sizeof(int64_t))
    w.vis = w.stack + cap
    w.new = w.vis + cap
    for o in range(d + 1):  # facet o leaves out simplex point o
        n = 0
        for q in range(d + 1):
            if q != o:
                w.V[nf * d + n] = sim[q]
                n += 1
        for k in range(d):
            vs[k] = w.V[nf * d + k]
        if not _plane(X, vs, inner, eps, w.A, w.b, nf, M, col, y):
            return H_DEGENERATE
        w.alive[nf] = 1
        nf += 1
    for o in range(d + 1):  # across the ridge without V[o, k] lies the facet leaving out that point
        for k in range(d):
            for q in range(d + 1):
                if sim[q] == w.V[o * d + k]:
                    w.N[o * d + k] = q
    # -- outside sets: every point's facet (-1: inside the hull so far, or a vertex)
    w.owner = <int64_t*>malloc(2 * m * sizeof(int64_t))
    w.mix = w.owner + m
    w.odist = <double*>malloc(m * sizeof(double))
    w.is_vertex = <int32_t*>malloc(m * sizeof(int32_t))
    for i in range(m):
        w.owner[i] = -1
        w.odist[i] = 0.0
        w.is_vertex[i] = 0
    for n in range(d + 1):
        w.is_vertex[sim[n]] = 1
    for i in range(m):
        if w.is_vertex[i]:
            continue
        for j in range(nf):
            t = _dist(X, i, w.A, w.b, j)
            if t > eps:
                w.owner[i], w.odist[i] = j, t
                break
    size = 1  # the ridge-matching table (grown when a step would fill more than half of it)
    while size < 16 * m * (d - 1):
        size *= 2
    mask = size - 1
    _ridge_table(w, size)
    z = 0x9E3779B97F4A7C15ULL
    for i in range(m):  # splitmix64: a fixed random word per point
        z += 0x9E3779B97F4A7C15ULL
        x = z
        x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL
        x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL
        w.mix[i] = <int64_t>(x ^ (x >> 31))
    while True:
        p, best = -1, 0.0  # the furthest outside point
        for i in range(m):
            if w.owner[i] >= 0 and w.odist[i] > best:
                best, p = w.odist[i], i
        if p < 0:
            break
        # visible facets: a search from p's facet over neighbours that p is above
        nvis = 0
        ns = 1
        w.stack[0] = w.owner[p]
        w.visible[w.owner[p]] = 1
        while ns > 0:
            ns -= 1
            j = w.stack[ns]
            w.vis[nvis] = j
            nvis += 1
            for k in range(d):
                q = w.N[j * d + k]
                if w.visible[q]:
                    continue
                if _dist(X, p, w.A, w.b, q) > eps:
                    w.visible[q] = 1
                    w.stack[ns] = q
                    ns += 1
        # the cone over the horizon: a new facet per ridge between a visible and a hidden facet
        nn = 0
        for a in range(nvis):
            j = w.vis[a]
            dj = _dist(X, p, w.A, w.b, j)
            for k in range(d):
                q = w.N[j * d + k]
                if w.visible[q]:
                    continue
                if nf >= cap:
                    return H_FULL
                for c in range(d):
                    w.V[nf * d + c] = w.V[j * d + c]
                w.V[nf * d + k] = p
                # the hyperplanes through the ridge are the pencil of j's and q's; the one
                # through p is a positive combination (p is above j, not above q)
                dq = -_dist(X, p, w.A, w.b, q)
                n2 = 0.0
                for c in range(d):
                    t = dj * w.A[q * d + c] + dq * w.A[j * d + c]
                    w.A[nf * d + c] = t
                    n2 += t * t
                nrm = sqrt(n2)
                if nrm <= 1e-12 * (dj + dq):
                    return H_DEGENERATE
                for c in range(d):
                    w.A[nf * d + c] /= nrm
                w.b[nf] = (dj * w.b[q] + dq * w.b[j]) / nrm
                w.N[nf * d + k] = q
                for c in range(d):
                    if w.N[q * d + c] == j:
                        w.N[q * d + c] = nf
                w.alive[nf] = 1
                w.visible[nf] = 0
                w.new[nn] = nf
                nn += 1
                nf += 1
        # new facets meet across ridges through p: each (d - 2)-subset of a horizon ridge is
        # shared by exactly two of them; matched by an order-free hash (a sum of random words)
        if nn * (d - 1) * 2 > size:  # a larger table (every slot is free between steps)
            while nn * (d - 1) * 2 > size:
                size *= 2
            mask = size - 1
            _ridge_table(w, size)
        nu = 0
        for a in range(nn):
            j = w.new[a]
            hr = 0
            for c in range(d):
                if w.V[j * d + c] != p:
                    hr += w.mix[w.V[j * d + c]]
            for c in range(d):
                if w.V[j * d + c] == p:
                    continue
                h = hr - w.mix[w.V[j * d + c]]
                slot = (h ^ (h >> 29)) & mask
                while True:
                    e = w.tab[slot]
                    if e < 0:
                        w.tab[slot], w.th[slot], w.paired[slot] = j * d + c, h, 0
                        w.used[nu] = slot
                        nu += 1
                        break
                    if w.th[slot] == h and _same_subridge(w.V, e, j, c, p):
                        if w.paired[slot]:
                            return H_DEGENERATE
                        w.paired[slot] = 1
                        w.N[j * d + c] = e // d
                        w.N[(e // d) * d + e % d] = j
                        break
                    slot = (slot + 1) & mask
        for a in range(nu):
            if not w.paired[w.used[a]]:
                return H_DEGENERATE
            w.tab[w.used[a]] = -1
        # retire the visible facets; their outside points go to the new facets, or are inside
        w.is_vertex[p] = 1
        w.owner[p] = -1
        for a in range(nvis):
            w.alive[w.vis[a]] = 0
        for i in range(m):
            j = w.owner[i]
            if j < 0 or w.alive[j]:
                continue
            w.owner[i] = -1
            for a in range(nn):
                t = _dist(X, i, w.A, w.b, w.new[a])
                if t > eps:
                    w.owner[i], w.odist[i] = w.new[a], t
                    break
        for a in range(nvis):
            w.visible[w.vis[a]] = 0
    # -- certificate: every facet supports all points, and the neighbour links are symmetric
    out = 0
    for j in range(nf):
        if w.alive[j]:
            out += 1
    w.simp = <int32_t*>malloc((out * d + 1) * sizeof(int32_t))
    w.An = <double*>malloc((out * d + 1) * sizeof(double))
    n = 0
    for j in range(nf):
        if not w.alive[j]:
            continue
        for k in range(d):
            q = w.N[j * d + k]
            if not w.alive[q]:
                return H_DEGENERATE
            back = False
            for c in range(d):
                if w.N[q * d + c] == j:
                    back = True
            if not back:
                return H_DEGENERATE
            w.simp[n * d + k] = <int32_t>w.V[j * d + k]
            w.An[n * d + k] = w.A[j * d + k]
        n += 1
    # every facet's normal . every point: Dx = An @ X.T by BLAS, called as numpy's dot calls it
    # for C-ordered arrays (the transposed product in Fortran order)
    w.Xt = <double*>malloc((d * m + 1) * sizeof(double))
    for i in range(m):
        for k in range(d):
            w.Xt[k * m + i] = X[i * d + k]
    w.Dx = <double*>malloc((out * m + 1) * sizeof(double))
    if out > 0:
        gm = <int>m
        gn = <int>out
        glda = <int>m
        gldc = <int>m
        dgemm(&ta, &tb, &gm, &gn, &gk, &one, w.Xt, &glda, w.An, &gldb, &zero, w.Dx, &gldc)
    w.eq = <double*>malloc((out * (d + 1) + 1) * sizeof(double))
    for n in range(out):
        bb = 0.0  # the offset through the vertices' centroid (the normal is the pencil's)
        for k in range(d):
            bb += w.Dx[n * m + w.simp[n * d + k]]
            w.Dx[n * m + w.simp[n * d + k]] = -INFINITY
        bb /= d
        for i in range(m):
            if w.Dx[n * m + i] - bb >= -eps:
                return H_DEGENERATE
        for k in range(d):
            w.eq[n * (d + 1) + k] = w.An[n * d + k]
        w.eq[n * (d + 1) + d] = -bb
    w.out = out
    return H_OK


cdef void _work_free(Work* w) noexcept nogil:
    free(w.V)
    free(w.N)
    free(w.A)
    free(w.alive)
    free(w.stack)
    free(w.owner)
    free(w.odist)
    free(w.is_vertex)
    free(w.tab)
    free(w.paired)
    free(w.An)
    free(w.Dx)
    free(w.Xt)
    free(w.simp)
    free(w.eq)


def small_hull(X, double eps_rel, Py_ssize_t cap):
    """Simplicial convex hull of ``X : (m, d)`` (``m > d``), or a refusal.

    Returns ``(status, simplices (nf, d) int32, equations (nf, d + 1))`` with qhull's equation
    convention (``equations[:, :d] @ x + equations[:, d] <= 0`` inside, unit normals). ``eps``
    is ``eps_rel`` times the largest coordinate's magnitude; ``cap`` bounds the facets ever made
    (``FULL`` past it)."""
    cdef const double[:, ::1] Xv = np.ascontiguousarray(X, dtype=np.float64)
    cdef Py_ssize_t m = Xv.shape[0]
    cdef Work w
    cdef int status
    if Xv.shape[1] != d or m <= d:
        return DEGENERATE, np.zeros((0, d), dtype=np.int32), np.zeros((0, d + 1))
    memset_work(&w)
    try:
        with nogil:
            status = _hull(&Xv[0, 0], m, eps_rel, cap, &w)
        if status != H_OK:
            return status, np.zeros((0, d), dtype=np.int32), np.zeros((0, d + 1))
        simp = np.empty((w.out, d), dtype=np.int32)
        eq = np.empty((w.out, d + 1), dtype=np.float64)
        if w.out:
            copy_out(&w, simp, eq)
        return OK, simp, eq
    finally:
        _work_free(&w)


cdef void memset_work(Work* w) noexcept:
    w.V = NULL
    w.N = NULL
    w.A = NULL
    w.b = NULL
    w.alive = NULL
    w.visible = NULL
    w.stack = NULL
    w.vis = NULL
    w.new = NULL
    w.owner = NULL
    w.odist = NULL
    w.is_vertex = NULL
    w.mix = NULL
    w.tab = NULL
    w.th = NULL
    w.paired = NULL
    w.used = NULL
    w.An = NULL
    w.Dx = NULL
    w.Xt = NULL
    w.simp = NULL
    w.eq = NULL
    w.out = 0


cdef void copy_out(Work* w, int32_t[:, ::1] simp, double[:, ::1] eq) noexcept:
    cdef Py_ssize_t n, k
    for n in range(w.out):
        for k in range(d):
            simp[n, k] = w.simp[n * d + k]
        for k in range(d + 1):
            eq[n, k] = w.eq[n * (d + 1) + k]
