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
of all normals and points), and every facet's neighbours point back at it. A closed complex of
supporting simplicial facets is the whole boundary of the convex hull, so an accepted answer is
the unique simplicial hull: the simplices qhull finds on the same points. Each new facet's
normal is the positive combination of the two facets at its horizon ridge (a pencil); its offset
passes through its vertices' centroid. On the reference grasps the equations agree with qhull's
within 1e-13 (ill-conditioned facets), and ``eps`` is 1e-10 of the largest coordinate
(:data:`icr_opt.hull.SMALL_HULL_EPS`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: ``small_hull`` status: accepted; refused (near-degenerate, run qhull); out of room.
OK, DEGENERATE, FULL = 0, 1, 2
#: The dimension, a compile-time constant (wrench space): loops of known length unroll.
D = 6


@njit(cache=True, nogil=True, inline="always")
def _plane(X, vs, d, inner, eps, A, b, j, M, col, y):  # type: ignore[no-untyped-def]
    """Unit normal and offset of the hyperplane through points ``X[vs]`` into ``A[j], b[j]``,
    oriented so that ``inner`` lies below it by more than ``eps``; False if degenerate.

    The normal is the null vector of the ``(d - 1, d)`` difference matrix, by Gaussian
    elimination with full pivoting (``M``, ``col``, ``y``: work space)."""
    for i in range(d - 1):
        for k in range(d):
            M[i, k] = X[vs[i + 1], k] - X[vs[0], k]
    for k in range(d):
        col[k] = k
    scale = 0.0
    for i in range(d - 1):
        for k in range(d):
            scale = max(scale, abs(M[i, k]))
    if scale == 0.0:
        return False
    for i in range(d - 1):  # eliminate with the largest remaining entry as pivot
        pi, pk, best = i, i, -1.0
        for r in range(i, d - 1):
            for c in range(i, d):
                if abs(M[r, c]) > best:
                    best, pi, pk = abs(M[r, c]), r, c
        if best <= 1e-12 * scale:
            return False
        if pi != i:
            for c in range(d):
                M[i, c], M[pi, c] = M[pi, c], M[i, c]
        if pk != i:
            for r in range(d - 1):
                M[r, i], M[r, pk] = M[r, pk], M[r, i]
            col[i], col[pk] = col[pk], col[i]
        for r in range(i + 1, d - 1):
            f = M[r, i] / M[i, i]
            if f != 0.0:
                for c in range(i, d):
                    M[r, c] -= f * M[i, c]
    # the last (permuted) column is free: x_free = 1, back-substitute the pivots
    y[d - 1] = 1.0
    for i in range(d - 2, -1, -1):
        s = M[i, d - 1]
        for c in range(i + 1, d - 1):
            s += M[i, c] * y[c]
        y[i] = -s / M[i, i]
    n2 = 0.0
    for k in range(d):
        n2 += y[k] * y[k]
    nrm = np.sqrt(n2)
    for k in range(d):
        A[j, col[k]] = y[k] / nrm
    off = 0.0
    for k in range(d):
        off += A[j, k] * X[vs[0], k]
    din = -off
    for k in range(d):
        din += A[j, k] * inner[k]
    if din > 0.0:
        for k in range(d):
            A[j, k] = -A[j, k]
        off = -off
        din = -din
    b[j] = off
    return din < -eps


@njit(cache=True, nogil=True, inline="always")
def _dist(X, p, A, b, j, d):  # type: ignore[no-untyped-def]
    s = -b[j]
    for k in range(d):
        s += A[j, k] * X[p, k]
    return s


@njit(cache=True, nogil=True, inline="always")
def _same_subridge(V, e, j, c, p, d):  # type: ignore[no-untyped-def]
    """Whether facet ``e // d`` without ``p`` and its vertex at ``e % d`` has the vertices of
    facet ``j`` without ``p`` and its vertex at ``c``."""
    je, ce = e // d, e % d
    for a in range(d):
        x = V[je, a]
        if a == ce or x == p:
            continue
        found = False
        for k in range(d):
            if k != c and V[j, k] == x:
                found = True
        if not found:
            return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _residual(X, i, o, Q, nq, r, d, passes):  # type: ignore[no-untyped-def]
    """``r = X[i] - X[o]`` less its projections on the orthonormal rows ``Q[:nq]`` (Gram-Schmidt,
    ``passes`` times); returns ``|r|^2``."""
    for k in range(d):
        r[k] = X[i, k] - X[o, k]
    for _ in range(passes):
        for q in range(nq):
            c = 0.0
            for k in range(d):
                c += Q[q, k] * r[k]
            for k in range(d):
                r[k] -= c * Q[q, k]
    s = 0.0
    for k in range(d):
        s += r[k] * r[k]
    return s


@njit(cache=True, nogil=True)
def _ridge_table(size):  # type: ignore[no-untyped-def]
    """An empty open-addressing table of ``size`` slots: entry (``-1``: free), hash, paired,
    and the list of used slots."""
    tab = np.full(size, -1, dtype=np.int64)
    return tab, np.empty(size, dtype=np.int64), np.zeros(size, dtype=np.bool_), tab.copy()


@njit(cache=True, nogil=True)
def small_hull(X, eps_rel, cap):  # type: ignore[no-untyped-def]
    """Simplicial convex hull of ``X : (m, d)`` (``m > d``), or a refusal.

    Returns ``(status, simplices (nf, d) int32, equations (nf, d + 1))`` with qhull's equation
    convention (``equations[:, :d] @ x + equations[:, d] <= 0`` inside, unit normals). ``eps``
    is ``eps_rel`` times the largest coordinate's magnitude; ``cap`` bounds the facets ever made
    (``FULL`` past it)."""
    m = X.shape[0]
    d = D
    empty_s = np.zeros((0, d), dtype=np.int32)
    empty_e = np.zeros((0, d + 1))
    scale = 0.0
    for i in range(m):
        for k in range(d):
            scale = max(scale, abs(X[i, k]))
    if X.shape[1] != D or m <= d or scale == 0.0:
        return DEGENERATE, empty_s, empty_e
    eps = eps_rel * scale
    # -- the initial simplex: d + 1 points, each the furthest from the span of those before
    sim = np.empty(d + 1, dtype=np.int64)
    far, best = 0, -1.0
    for i in range(m):  # the first: the point with the largest coordinate sum
        s = 0.0
        for k in range(d):
            s += X[i, k]
        if i == 0 or s > best:
            best, far = s, i
    sim[0] = far
    Q = np.zeros((d, d))  # orthonormal basis of the simplex's directions so far
    r = np.empty(d)
    for n in range(1, d + 1):
        far, best = -1, -1.0
        for i in range(m):
            s = _residual(X, i, sim[0], Q, n - 1, r, d, 1)
            if s > best:
                best, far = s, i
        if best <= (1e3 * eps) ** 2:
            return DEGENERATE, empty_s, empty_e
        nr = np.sqrt(_residual(X, far, sim[0], Q, n - 1, r, d, 2))  # reorthogonalised
        for k in range(d):
            Q[n - 1, k] = r[k] / nr
        sim[n] = far
    inner = np.zeros(d)
    for n in range(d + 1):
        for k in range(d):
            inner[k] += X[sim[n], k] / (d + 1)
    # -- facet storage
    cap = max(cap, 2 * (d + 1))
    V = np.empty((cap, d), dtype=np.int64)  # vertices
    # N[j, k]: the neighbour across the ridge without V[j, k]
    N = np.empty((cap, d), dtype=np.int64)
    A = np.empty((cap, d))
    b = np.empty(cap)
    alive = np.zeros(cap, dtype=np.bool_)
    vs = np.empty(d, dtype=np.int64)
    M = np.empty((d - 1, d))
    col = np.empty(d, dtype=np.int64)
    y = np.empty(d)
    nf = 0
    for o in range(d + 1):  # facet o leaves out simplex point o
        n = 0
        for q in range(d + 1):
            if q != o:
                V[nf, n] = sim[q]
                n += 1
        for k in range(d):
            vs[k] = V[nf, k]
        if not _plane(X, vs, d, inner, eps, A, b, nf, M, col, y):
            return DEGENERATE, empty_s, empty_e
        alive[nf] = True
        nf += 1
    for o in range(d + 1):  # across the ridge without V[o, k] lies the facet leaving out that point
        for k in range(d):
            for q in range(d + 1):
                if sim[q] == V[o, k]:
                    N[o, k] = q
    # -- outside sets: every point's facet (-1: inside the hull so far, or a vertex)
    owner = np.full(m, -1, dtype=np.int64)
    odist = np.zeros(m)
    is_vertex = np.zeros(m, dtype=np.bool_)
    for n in range(d + 1):
        is_vertex[sim[n]] = True
    for i in range(m):
        if is_vertex[i]:
            continue
        for j in range(nf):
            t = _dist(X, i, A, b, j, d)
            if t > eps:
                owner[i], odist[i] = j, t
                break
    visible = np.zeros(cap, dtype=np.bool_)
    stack = np.empty(cap, dtype=np.int64)
    vis = np.empty(cap, dtype=np.int64)
    new = np.empty(cap, dtype=np.int64)
    size = 1  # the ridge-matching table (grown when a step would fill more than half of it)
    while size < 16 * m * (d - 1):
        size *= 2
    mask = size - 1
    tab, th, paired, used = _ridge_table(size)
    mix = np.empty(m, dtype=np.int64)
    z = np.uint64(0x9E3779B97F4A7C15)
    for i in range(m):  # splitmix64: a fixed random word per point
        z += np.uint64(0x9E3779B97F4A7C15)
        x = z
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        mix[i] = np.int64(x ^ (x >> np.uint64(31)))
    while True:
        p, best = -1, 0.0  # the furthest outside point
        for i in range(m):
            if owner[i] >= 0 and odist[i] > best:
                best, p = odist[i], i
        if p < 0:
            break
        # visible facets: a search from p's facet over neighbours that p is above
        nvis = 0
        ns = 1
        stack[0] = owner[p]
        visible[owner[p]] = True
        while ns > 0:
            ns -= 1
            j = stack[ns]
            vis[nvis] = j
            nvis += 1
            for k in range(d):
                q = N[j, k]
                if visible[q]:
                    continue
                if _dist(X, p, A, b, q, d) > eps:
                    visible[q] = True
                    stack[ns] = q
                    ns += 1
        # the cone over the horizon: a new facet per ridge between a visible and a hidden facet
        nn = 0
        for a in range(nvis):
            j = vis[a]
            dj = _dist(X, p, A, b, j, d)
            for k in range(d):
                q = N[j, k]
                if visible[q]:
                    continue
                if nf >= cap:
                    return FULL, empty_s, empty_e
                for c in range(d):
                    V[nf, c] = V[j, c]
                V[nf, k] = p
                # the hyperplanes through the ridge are the pencil of j's and q's; the one
                # through p is a positive combination (p is above j, not above q)
                dq = -_dist(X, p, A, b, q, d)
                n2 = 0.0
                for c in range(d):
                    t = dj * A[q, c] + dq * A[j, c]
                    A[nf, c] = t
                    n2 += t * t
                nrm = np.sqrt(n2)
                if nrm <= 1e-12 * (dj + dq):
                    return DEGENERATE, empty_s, empty_e
                for c in range(d):
                    A[nf, c] /= nrm
                b[nf] = (dj * b[q] + dq * b[j]) / nrm
                N[nf, k] = q
                for c in range(d):
                    if N[q, c] == j:
                        N[q, c] = nf
                alive[nf] = True
                visible[nf] = False
                new[nn] = nf
                nn += 1
                nf += 1
        # new facets meet across ridges through p: each (d - 2)-subset of a horizon ridge is
        # shared by exactly two of them; matched by an order-free hash (a sum of random words)
        if nn * (d - 1) * 2 > size:  # a larger table (every slot is free between steps)
            while nn * (d - 1) * 2 > size:
                size *= 2
            mask = size - 1
            tab, th, paired, used = _ridge_table(size)
        nu = 0
        for a in range(nn):
            j = new[a]
            hr = np.int64(0)
            for c in range(d):
                if V[j, c] != p:
                    hr += mix[V[j, c]]
            for c in range(d):
                if V[j, c] == p:
                    continue
                h = hr - mix[V[j, c]]
                slot = (h ^ (h >> 29)) & mask
                while True:
                    e = tab[slot]
                    if e < 0:
                        tab[slot], th[slot], paired[slot] = j * d + c, h, False
                        used[nu] = slot
                        nu += 1
                        break
                    if th[slot] == h and _same_subridge(V, e, j, c, p, d):
                        if paired[slot]:
                            return DEGENERATE, empty_s, empty_e
                        paired[slot] = True
                        N[j, c] = e // d
                        N[e // d, e % d] = j
                        break
                    slot = (slot + 1) & mask
        for a in range(nu):
            if not paired[used[a]]:
                return DEGENERATE, empty_s, empty_e
            tab[used[a]] = -1
        # retire the visible facets; their outside points go to the new facets, or are inside
        is_vertex[p] = True
        owner[p] = -1
        for a in range(nvis):
            alive[vis[a]] = False
        for i in range(m):
            j = owner[i]
            if j < 0 or alive[j]:
                continue
            owner[i] = -1
            for a in range(nn):
                t = _dist(X, i, A, b, new[a], d)
                if t > eps:
                    owner[i], odist[i] = new[a], t
                    break
        for a in range(nvis):
            visible[vis[a]] = False
    # -- certificate: every facet supports all points, and the neighbour links are symmetric
    out = 0
    for j in range(nf):
        if alive[j]:
            out += 1
    simp = np.empty((out, d), dtype=np.int32)
    An = np.empty((out, d))
    n = 0
    for j in range(nf):
        if not alive[j]:
            continue
        for k in range(d):
            q = N[j, k]
            if not alive[q]:
                return DEGENERATE, empty_s, empty_e
            back = False
            for c in range(d):
                if N[q, c] == j:
                    back = True
            if not back:
                return DEGENERATE, empty_s, empty_e
            simp[n, k] = np.int32(V[j, k])
            An[n, k] = A[j, k]
        n += 1
    Dx = np.dot(An, np.ascontiguousarray(X.T))  # every facet's normal . every point
    eq = np.empty((out, d + 1))
    for n in range(out):
        bb = 0.0  # the offset through the vertices' centroid (the normal is the pencil's)
        for k in range(d):
            bb += Dx[n, simp[n, k]]
            Dx[n, simp[n, k]] = -np.inf
        bb /= d
        for i in range(m):
            if Dx[n, i] - bb >= -eps:
                return DEGENERATE, empty_s, empty_e
        for k in range(d):
            eq[n, k] = An[n, k]
        eq[n, d] = -bb
    return OK, simp, eq
