"""Compiled inner loops of Algorithm 1 (numba, ``nogil`` so fingers run in parallel threads).

Imported lazily by :mod:`icr_opt.regions`; ``import icr_opt`` never loads numba. Compiled code
is cached on disk (``cache=True``), so only the first run on a machine pays for compilation.

A finger's zones are stored contiguously: zone ``u`` is ``ZA[t] . w - Zr[t] >= slack`` for ``t``
in ``zptr[u] : zptr[u + 1]`` (one row per facet of the zone, copied from the GWS so that a zone is
read sequentially). Each zone's rows are tightest first (least room ``b_j - rho_j``), so a wrench
outside the zone is usually rejected after a few dot products.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Codes of a (point, zone) pair in a finger's table.
LP_MISSES = -3  # the LP / SOCP test found the zone not filled (or gave no answer)
UNKNOWN = -2  # not evaluated yet
MISSES = -1  # not filled: the simple test fails (and the necessary test, in ``exact`` mode)
NEEDS_LP = 0  # no primitive wrench lies in the zone; only an LP / SOCP can tell
FILLS = 1  # some primitive wrench lies in the zone (Corollary 1)
LP_FILLS = 2  # the LP / SOCP test found the zone filled

#: ``mode`` of the kernels: the simple test; an LP test; an LP test after the necessary test.
#: ``LP_INLINE``: each uncovered zone's LP stage at once, the necessary test first (compiled).
SIMPLE, LP, LP_NECESSARY, LP_INLINE = -1, 0, 1, 2


def zone_table(nz: int, K: int) -> np.ndarray:
    """The per-zone state ``cen`` of :func:`test_candidates` and :func:`_lp_zone` for ``nz``
    zones and ``K`` wrenches per point, empty (no centre, no combination, no Farkas vector,
    wrench 0 first): columns ``0:6`` the centre wrench, ``6`` whether there is one, ``7`` its scale,
    ``8 : 8 + K`` the last convex combination, ``8 + K`` whether there is one, ``9 + K`` the
    primitive wrench that last filled the zone, then the last Farkas vector (at most ``K``
    rows, see :func:`_farkas_misses`): ``10 + K : 10 + 2K`` its rows (zone-local) and
    ``10 + 2K : 10 + 3K`` their weights (all 0: none); last, ``10 + 3K : 10 + 4K``, the rows
    that decided the zone's last LP-stage pair (zone-local, -1: none), which seed
    :func:`_lazy_pair`'s next subset."""
    table = np.zeros((nz, 10 + 4 * K), dtype=np.float64)
    table[:, 10 + 3 * K :] = -1.0
    return table


#: Rows a fill confirmation reads between two looks at the zone centre's bound (see
#: :func:`test_candidates`): the bound costs a load and a compare, so checking it on every row
#: made the scan about 25 % slower per row than the dot products alone.
SCAN_BLOCK = 16

#: Rows a wrench's scan reads one at a time, each with its own test, before the blocks of
#: :data:`SCAN_BLOCK`: on the sphere's point contacts, of the wrenches that miss a zone no
#: wrench of their point fills, 52 % miss its first row and 63 % one of its first four, 89 %
#: one of the first block's.
LEAD_ROWS = 4


@njit(cache=True, nogil=True)
def eval_pair(W, ZA, Zr, zptr, s, u, slack, mode, cen, suf):  # type: ignore[no-untyped-def]
    """The code of pair ``(s, u)``: FILLS, NEEDS_LP or MISSES (see the module constants), as
    :func:`test_candidates` finds it (the one implementation: this runs it on the one-point
    candidate ``s`` with every other zone known filled), with the zone table ``cen`` and
    ``suf`` updated as the growth would update them (``mode`` SIMPLE, LP or LP_NECESSARY). For
    tests and tools; the growth itself never calls it."""
    nz = len(zptr) - 1
    S = W.shape[0]
    seeds = np.array([s], dtype=np.int64)
    pptr = np.array([0, 1], dtype=np.int64)
    row_of = np.full(S, -1, dtype=np.int64)
    row_of[s] = 0
    code = np.full((1, nz), FILLS, dtype=np.int8)
    code[0, u] = UNKNOWN
    order = np.arange(nz)
    order[0] = u
    order[u] = 0
    fw, iw, bw = lp_workspace(W.shape[1], zptr, Zr, False)  # no LP stage: not LP_INLINE
    test_candidates(
        W, ZA, Zr, zptr, slack, mode, seeds, pptr, seeds.copy(), row_of, code,
        np.full(nz, -1, dtype=np.int64), order, np.zeros(S, dtype=np.int64), 0,
        np.zeros((1, nz), dtype=np.bool_), np.zeros(1, dtype=np.bool_),
        np.zeros(6, dtype=np.int64), cen, suf, np.zeros(0, dtype=np.int64), -1.0,
        np.zeros((1, 2), dtype=np.int64), np.zeros(1, dtype=np.bool_), fw, iw, bw,
    )  # fmt: skip
    return code[0, u]


@njit(cache=True, nogil=True)
def _new_centre(ZA, Zr, a0, a1, u, cen, suf, w0, w1, w2, w3, w4, w5):  # type: ignore[no-untyped-def]
    """Make ``w`` zone ``u``'s centre (rows ``a0 : a1``): its suffix margins go to ``suf`` and
    the wrench, with its scale for the rounding guard, to ``cen[u, :8]`` (see
    :func:`test_candidates`)."""
    least = np.inf
    for t in range(a1 - 1, a0 - 1, -1):
        v = ZA[t, 0] * w0 + ZA[t, 1] * w1 + ZA[t, 2] * w2 + ZA[t, 3] * w3
        v = v + ZA[t, 4] * w4 + ZA[t, 5] * w5
        if v - Zr[t] < least:
            least = v - Zr[t]
        suf[t] = least
    cen[u, 0] = w0
    cen[u, 1] = w1
    cen[u, 2] = w2
    cen[u, 3] = w3
    cen[u, 4] = w4
    cen[u, 5] = w5
    cen[u, 6] = 1.0
    cen[u, 7] = abs(w0) + abs(w1) + abs(w2) + abs(w3) + abs(w4) + abs(w5)
    zmax = 0.0
    for t in range(a0, a1):
        zmax = max(zmax, abs(Zr[t]))
    cen[u, 7] += zmax


@njit(cache=True, nogil=True)
def _necessary(W, ZA, Zr, a0, a1, s, slack):  # type: ignore[no-untyped-def]
    """The necessary test of Proposition 1 for point ``s`` and the zone rows ``a0 : a1``: every
    row is met (``>= slack``) by some wrench of the point."""
    K = W.shape[1]
    for t in range(a0, a1):
        best = -np.inf
        for l in range(K):
            v = ZA[t, 0] * W[s, l, 0] + ZA[t, 1] * W[s, l, 1] + ZA[t, 2] * W[s, l, 2]
            v = v + ZA[t, 3] * W[s, l, 3] + ZA[t, 4] * W[s, l, 4] + ZA[t, 5] * W[s, l, 5]
            if v - Zr[t] > best:
                best = v - Zr[t]
        if best < slack:
            return False
    return True


@njit(cache=True, nogil=True)
def test_candidates(  # type: ignore[no-untyped-def]
    W, ZA, Zr, zptr, slack, mode, seeds, pptr, pidx, row_of, code, witness, order, mark,
    stamp, uncovered, dead, counts, cen, suf, Zf, band, pend, lp_filled, fw, iw, bw,
):  # fmt: skip
    """Corollary-1 coverage of every candidate patch, with the cache of filled zones.

    Candidate ``c`` has the patch ``pidx[pptr[c] : pptr[c + 1]]`` (global point ids, rows of
    the ``code`` table given by ``row_of``). A zone is covered when some point of the patch fills
    it: first the zone's ``witness`` (the last point found to fill it), then points whose code is
    known, then the unknown ones, which are evaluated and cached. Zones are tried in ``order``; a
    zone that fails moves to the front, since it is likely to fail the next candidate too.

    A pair's code (:func:`eval_pair`: FILLS, NEEDS_LP or MISSES, see the module constants): a
    wrench fills the zone when it meets every facet row; rows are checked tightest first, so a
    wrench outside is usually rejected after a few. To confirm a fill without reading every row,
    each zone keeps a *centre*: a wrench ``c = cen[u, :6]`` (when ``cen[u, 6] > 0``) known to fill
    the zone, and ``suf[t]``, the least margin ``a_t . c - rho_t`` over the rows from ``t`` to the
    zone's end. Since ``|a_t| = 1``, ``a_t . w - rho_t >= (a_t . c - rho_t) - |w - c|``: once
    ``suf[t] - |w - c|`` (less a rounding guard) is at least ``slack``, every remaining row is met
    and the scan stops with the answer it would have reached; the bound is looked at every
    :data:`SCAN_BLOCK` rows. A scan that reads every row keeps its least margin, and its wrench
    becomes the new centre when that is larger than the centre's (``suf`` at the zone's first
    row). The point's wrenches are tried from the one (index ``cen[u, 9 + K]``) that last filled
    the zone: neighbouring points fill a zone with the same primitive wrench, so the others are
    rarely read. The code does not depend on the order (any filling wrench gives FILLS). In
    ``LP_NECESSARY`` mode a pair no wrench fills gets MISSES when the necessary test fails
    (some row has every wrench on its wrong side), else NEEDS_LP; in ``LP`` and ``LP_INLINE``
    mode NEEDS_LP (the LP stage runs the necessary test).

    ``uncovered[c]`` gets every zone no point of the patch fills, except that the search stops at
    the first one in ``SIMPLE`` mode (where one is enough), and in ``LP_NECESSARY`` mode at the
    first zone that every point of the patch fails by the necessary test: then ``dead[c]`` is set,
    since no LP can fill that zone and the candidate fails.

    ``LP_INLINE`` mode (the compiled ``exact`` growth) runs the LP stage (:func:`_lp_zone`) on
    each uncovered zone as soon as it is found: a zone an LP fills is covered (and
    ``lp_filled[c]`` set), and the first zone no LP fills ends the candidate, so the zones after
    it are never evaluated. A pair only a solver can settle goes to ``pend`` and leaves the
    candidate undecided (``dead[c]`` and ``uncovered[c]`` both set; the caller redoes it).
    Returns the next ``stamp`` and the number of pending pairs; ``counts`` accumulates pairs
    evaluated and zones covered by witnesses (and the LP stage's counts, see :func:`grow`).
    """
    nc = len(pptr) - 1
    nz = len(order)
    K = W.shape[1]
    collect = mode != SIMPLE
    n_pend = 0
    for c in range(nc):
        stamp += 1
        for t in range(pptr[c], pptr[c + 1]):
            mark[pidx[t]] = stamp
        q = 0
        while q < nz:
            u = order[q]
            w = witness[u]
            if w >= 0 and mark[w] == stamp:
                counts[1] += 1
                q += 1
                continue
            found = -1
            for t in range(pptr[c], pptr[c + 1]):
                s = pidx[t]
                if code[row_of[s], u] >= FILLS:
                    found = s
                    break
            if found < 0:
                for t in range(pptr[c] - 1, pptr[c + 1]):
                    # the candidate's own point first: it lies in most of its neighbours'
                    # patches too, so it is the witness most likely to serve them
                    s = seeds[c] if t < pptr[c] else pidx[t]
                    if t >= pptr[c] and s == seeds[c]:
                        continue
                    r = row_of[s]
                    if code[r, u] == UNKNOWN:
                        # the pair's code (see the docstring), written out here: as a function
                        # of its own, numba counted references to its five arrays on every
                        # call, which cost a growth of point contacts 13 % of its time
                        k = MISSES
                        a0 = zptr[u]
                        a1 = zptr[u + 1]
                        have = cen[u, 6] > 0.0
                        l0 = int(cen[u, 9 + K]) if cen.shape[1] > 9 + K else 0
                        if l0 < 0 or l0 >= K:  # not a wrench index: start at the first
                            l0 = 0
                        for j in range(K):
                            l = l0 + j
                            if l >= K:
                                l -= K
                            w0, w1, w2, w3, w4, w5 = (
                                W[s, l, 0],
                                W[s, l, 1],
                                W[s, l, 2],
                                W[s, l, 3],
                                W[s, l, 4],
                                W[s, l, 5],
                            )
                            # |w - c| plus the guard: rows with suf[i] >= slack + reach are met
                            reach = np.inf
                            if have:
                                d0 = w0 - cen[u, 0]
                                d1 = w1 - cen[u, 1]
                                d2 = w2 - cen[u, 2]
                                d3 = w3 - cen[u, 3]
                                d4 = w4 - cen[u, 4]
                                d5 = w5 - cen[u, 5]
                                dist = np.sqrt(
                                    d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5
                                )
                                size = abs(w0) + abs(w1) + abs(w2) + abs(w3) + abs(w4) + abs(w5)
                                reach = dist * (1.0 + 1e-12) + 1e-11 * (1.0 + size + cen[u, 7])
                            # the tightest facets one by one first: a wrench outside the
                            # zone misses the first one about half the time (the sphere's
                            # point contacts), against a whole block of rows read
                            ok = True
                            least = np.inf  # the least margin over the rows read
                            for b in range(a0, min(a0 + LEAD_ROWS, a1)):
                                v = ZA[b, 0] * w0 + ZA[b, 1] * w1 + ZA[b, 2] * w2
                                v = v + ZA[b, 3] * w3 + ZA[b, 4] * w4
                                v = v + ZA[b, 5] * w5 - Zr[b]
                                if v < slack:
                                    ok = False
                                    break
                                least = min(least, v)
                            if not ok:
                                continue
                            full = True
                            i = min(a0 + LEAD_ROWS, a1)
                            while i < a1:  # blocks of rows; the centre's bound once per block
                                e = min(i + SCAN_BLOCK, a1)
                                for b in range(i, e):  # no branch per row: faster
                                    v = ZA[b, 0] * w0 + ZA[b, 1] * w1 + ZA[b, 2] * w2
                                    v = v + ZA[b, 3] * w3 + ZA[b, 4] * w4
                                    v = v + ZA[b, 5] * w5 - Zr[b]
                                    least = min(least, v)
                                if least < slack:
                                    ok = False
                                    break
                                if e < a1 and suf[e] - reach >= slack:  # rows e .. a1 - 1 met
                                    full = False
                                    break
                                i = e
                            if not ok:
                                continue
                            cen[u, 9 + K] = l
                            if full and not (have and least <= suf[a0]):  # the new centre
                                _new_centre(ZA, Zr, a0, a1, u, cen, suf, w0, w1, w2, w3, w4, w5)
                            k = FILLS
                            break
                        if k != FILLS and mode != SIMPLE:
                            k = NEEDS_LP  # LP, LP_INLINE (whose LP stage runs the necessary test)
                            if mode == LP_NECESSARY and not _necessary(W, ZA, Zr, a0, a1, s, slack):
                                k = MISSES
                        code[r, u] = k
                        counts[0] += 1
                        if k == FILLS:
                            found = s
                            break
            if found >= 0:
                witness[u] = found
                q += 1
                continue
            if mode == LP_INLINE:
                hope = False
                for t in range(pptr[c], pptr[c + 1]):
                    k = code[row_of[pidx[t]], u]
                    if k == NEEDS_LP:
                        hope = True
                        break
                if hope:
                    filled, n_new = _lp_zone(
                        W, ZA, Zr, Zf, zptr, slack, band, c, u, pptr, pidx, row_of, code, pend,
                        n_pend, counts, cen, fw, iw, bw,
                    )  # fmt: skip
                    if n_new > n_pend:  # a solver must settle a pair: undecided
                        n_pend = n_new
                        uncovered[c, u] = True
                        dead[c] = True
                        break
                    if filled:
                        lp_filled[c] = True
                        q += 1
                        continue
                uncovered[c, u] = True
                dead[c] = True  # no LP fills this zone: the candidate fails
                if q > 0:
                    for p in range(q, 0, -1):
                        order[p] = order[p - 1]
                    order[0] = u
                break
            uncovered[c, u] = True
            if q > 0:  # move to front
                for p in range(q, 0, -1):
                    order[p] = order[p - 1]
                order[0] = u
            if not collect:
                break
            if mode == LP_NECESSARY:
                hope = False
                for t in range(pptr[c], pptr[c + 1]):
                    k = code[row_of[pidx[t]], u]
                    if k == NEEDS_LP or k == UNKNOWN:
                        hope = True
                        break
                if not hope:
                    dead[c] = True
                    break
            q += 1
    return stamp, n_pend


@njit(cache=True, nogil=True)
def euclidean_patches(indptr, indices, V, seeds, r):  # type: ignore[no-untyped-def]
    """``P(s, r)`` for the Euclidean metric: the vertices within distance ``r`` of ``s`` that are
    reached from ``s`` through such vertices. Returns a CSR ``(ptr, idx)``, each row ascending."""
    S = len(indptr) - 1
    n = len(seeds)
    mark = np.full(S, -1, dtype=np.int64)
    queue = np.empty(S, dtype=np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    idx = np.empty(max(16, 8 * n), dtype=np.int64)
    for i in range(n):
        s = seeds[i]
        cx, cy, cz = V[s, 0], V[s, 1], V[s, 2]
        head = 0
        tail = 1
        queue[0] = s
        mark[s] = i
        while head < tail:
            a = queue[head]
            head += 1
            for t in range(indptr[a], indptr[a + 1]):
                z = indices[t]
                if mark[z] == i:
                    continue
                dx, dy, dz = V[z, 0] - cx, V[z, 1] - cy, V[z, 2] - cz
                if np.sqrt(dx * dx + dy * dy + dz * dz) <= r:
                    mark[z] = i
                    queue[tail] = z
                    tail += 1
        start = ptr[i]
        if start + tail > len(idx):
            grown = np.empty(max(2 * len(idx), start + tail), dtype=np.int64)
            grown[:start] = idx[:start]
            idx = grown
        idx[start : start + tail] = np.sort(queue[:tail])
        ptr[i + 1] = start + tail
    return ptr, idx[: ptr[n]]


# -- hull post-processing and finger set-up ------------------------------------------------------


@njit(cache=True, nogil=True)
def normalize_and_hash(eq, merge_tol, mix):  # type: ignore[no-untyped-def]
    """Scale every facet equation ``eq : (nf, 7)`` in place to a unit normal, copy it out as the
    H-representation ``A @ w <= b``, and hash each row's key (the row rounded to ``merge_tol``,
    as :func:`icr_opt.hull._coplanar_groups` rounds it) to one int64.

    The arithmetic is numpy's (``eq / norm`` with the norm summed in row order, ``rint(x /
    merge_tol)``), so the scaled equations are the same floats. The hash covers the key's first
    three normal components and its offset only: equal keys still hash alike, and
    :func:`coplanar_groups` compares whole keys within a hash. Returns the hashes, whether two
    of them are equal (only then can two rows share a key), ``A`` and ``b``.
    """
    nf = eq.shape[0]
    h = np.empty(nf, dtype=np.int64)
    A = np.empty((nf, 6), dtype=np.float64)
    b = np.empty(nf, dtype=np.float64)
    for j in range(nf):
        s = 0.0
        for k in range(6):
            s += eq[j, k] * eq[j, k]
        nrm = np.sqrt(s)
        if nrm != 1.0:  # qhull's normal is exactly unit for about 2 in 3 facets: x / 1 = x
            for k in range(7):
                eq[j, k] = eq[j, k] / nrm
        for k in range(6):
            A[j, k] = eq[j, k]
        b[j] = -eq[j, 6]
        acc = np.int64(0)
        for k in (0, 1, 2, 6):
            acc += np.int64(np.rint(eq[j, k] / merge_tol)) * mix[k]
        h[j] = acc
    # duplicates among the hashes, by open addressing (no sort)
    size = 1
    while size < 2 * nf + 2:
        size *= 2
    table = np.full(size, -1, dtype=np.int64)
    mask = size - 1
    for j in range(nf):
        slot = (h[j] ^ (h[j] >> 29)) & mask
        while table[slot] >= 0:
            if h[table[slot]] == h[j]:
                return h, True, A, b
            slot = (slot + 1) & mask
        table[slot] = j
    return h, False, A, b


@njit(cache=True, nogil=True)
def coplanar_groups(eq, merge_tol, h):  # type: ignore[no-untyped-def]
    """Group id of every facet equation ``eq : (nf, 7)`` (already unit-normal), numbered in order
    of first appearance: rows whose entries round to the same multiples of ``merge_tol`` share
    one (the grouping of :func:`icr_opt.hull._coplanar_groups`). ``h`` is every row's hash from
    :func:`normalize_and_hash`; rows are compared exactly within a hash, by open addressing.
    Returns ``(inverse, n_groups)``."""
    nf = eq.shape[0]
    size = 1
    while size < 2 * nf + 2:
        size *= 2
    table = np.full(size, -1, dtype=np.int64)
    mask = size - 1
    inverse = np.empty(nf, dtype=np.int64)
    ng = 0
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
                    if np.rint(eq[i, k] / merge_tol) != np.rint(eq[j, k] / merge_tol):
                        same = False
                        break
                if same:
                    inverse[j] = inverse[i]
                    break
            slot = (slot + 1) & mask
    return inverse, ng


@njit(cache=True, nogil=True)
def hull_vertices(simp, m):  # type: ignore[no-untyped-def]
    """Vertices of a simplicial hull ``simp : (nf, d)`` over ``m`` points.

    Returns ``verts`` (the points on the hull, ascending), ``local`` (``simp`` in vertex
    numbers, flattened: the facet -> vertex incidence) and ``deg``, every vertex's number of
    simplices.
    """
    nf, d = simp.shape
    loc = np.full(m, -1, dtype=np.int64)
    for j in range(nf):
        for k in range(d):
            loc[simp[j, k]] = 0
    verts = np.empty(m, dtype=np.int64)
    nv = 0
    for i in range(m):
        if loc[i] == 0:
            loc[i] = nv
            verts[nv] = i
            nv += 1
    local = np.empty(nf * d, dtype=np.int32)  # scipy's own index type: no conversion there
    deg = np.zeros(nv, dtype=np.int64)
    for j in range(nf):
        for k in range(d):
            i = loc[simp[j, k]]
            local[j * d + k] = np.int32(i)
            deg[i] += 1
    return verts[:nv], local, deg


#: A de Bruijn sequence: ``((x & -x) * _DEBRUIJN) >> 58`` is distinct for each of the 64 bits
#: ``x & -x`` may be (uint64 arithmetic), and :data:`_BIT_OF` maps it back to the bit's index.
_DEBRUIJN = 0x03F79D71B4CB0A89
_BIT_OF = np.zeros(64, dtype=np.int32)
for _i in range(64):
    _BIT_OF[(((1 << _i) * _DEBRUIJN) & (2**64 - 1)) >> 58] = _i
assert len(set(_BIT_OF.tolist())) == 64
del _i


@njit(cache=True, nogil=True)
def _merged_vertices_small(local, inverse, n_groups, d, fptr, fidx):  # type: ignore[no-untyped-def]
    """The facet -> vertex CSR of :func:`merged_incidence` on a hull of at most 64 vertices:
    each facet's vertices as the bits of one word, read back in ascending order (lowest set
    bit first), without marking or sorting. Returns the number of entries."""
    bits = np.zeros(n_groups, dtype=np.uint64)
    one = np.uint64(1)
    for j in range(len(inverse)):
        g = inverse[j]
        acc = bits[g]
        for k in range(d):
            acc |= one << np.uint64(local[j * d + k])
        bits[g] = acc
    magic = np.uint64(_DEBRUIJN)
    shift = np.uint64(58)
    n = 0
    for g in range(n_groups):
        x = bits[g]
        while x != np.uint64(0):
            low = x & (~x + one)
            fidx[n] = _BIT_OF[(low * magic) >> shift]
            n += 1
            x ^= low
        fptr[g + 1] = n
    return n


@njit(cache=True, nogil=True)
def merged_incidence(local, inverse, n_groups, nv, d):  # type: ignore[no-untyped-def]
    """The facet -> vertex and vertex -> facet incidences of a hull whose ``nf`` simplices
    (``local``: their vertices, flattened, ``d`` each) merge into ``n_groups`` facets
    (``inverse``: every simplex's facet).

    Returns ``first`` (every facet's first simplex), the facet -> vertex CSR ``(fptr, fidx)``
    (each facet's distinct vertices, ascending), the vertex -> facet CSR ``(vptr, vidx)``
    (facets ascending) and every vertex's facet count: what scipy's COO -> CSR conversion,
    duplicate sum and transpose give, without them (0.3-0.5 ms on a 1,000-simplex hull). Up
    to 64 vertices each facet's vertex set is one word of bits
    (:func:`_merged_vertices_small`); on more, the simplices are sorted by facet and each
    facet's vertices marked, then sorted.
    """
    nf = len(inverse)
    first = np.full(n_groups, nf, dtype=np.int64)
    fptr = np.zeros(n_groups + 1, dtype=np.int32)
    fidx = np.empty(nf * d, dtype=np.int32)
    if nv <= 64:  # one word of bits per facet: 72 -> 29 us on the cup's point contacts
        for j in range(nf - 1, -1, -1):
            first[inverse[j]] = j
        n = _merged_vertices_small(local, inverse, n_groups, d, fptr, fidx)
        return _vertex_facets(first, fptr, fidx, n, nv, n_groups)
    cnt = np.zeros(n_groups + 1, dtype=np.int64)
    for j in range(nf):
        g = inverse[j]
        if j < first[g]:
            first[g] = j
        cnt[g + 1] += 1
    for g in range(n_groups):
        cnt[g + 1] += cnt[g]
    order = np.empty(nf, dtype=np.int64)  # the simplices by facet (a counting sort)
    pos = cnt[:-1].copy()
    for j in range(nf):
        g = inverse[j]
        order[pos[g]] = j
        pos[g] += 1
    mark = np.full(nv, -1, dtype=np.int64)
    n = 0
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
        fptr[g + 1] = n
    return _vertex_facets(first, fptr, fidx, n, nv, n_groups)


@njit(cache=True, nogil=True)
def _vertex_facets(first, fptr, fidx, n, nv, n_groups):  # type: ignore[no-untyped-def]
    """:func:`merged_incidence`'s result from its facet -> vertex CSR (``n`` entries): the
    vertex -> facet CSR by a counting transpose, and every vertex's facet count."""
    deg = np.zeros(nv, dtype=np.int64)
    for t in range(n):
        deg[fidx[t]] += 1
    vptr = np.zeros(nv + 1, dtype=np.int32)
    for v in range(nv):
        vptr[v + 1] = vptr[v] + deg[v]
    fill = vptr[:-1].copy()
    vidx = np.empty(n, dtype=np.int32)
    for g in range(n_groups):  # facets in order: every vertex's list comes out ascending
        for t in range(fptr[g], fptr[g + 1]):
            v = fidx[t]
            vidx[fill[v]] = g
            fill[v] += 1
    return first, fptr, fidx[:n].copy(), vptr, vidx, deg


@njit(cache=True, nogil=True)
def gram_full_rank(W, ratio):  # type: ignore[no-untyped-def]
    """Whether both ``W^T W`` and ``D^T D`` (``D = W[1:] - W[0]``, the affine directions) have
    ``lambda_min > ratio * lambda_max > 0`` (see :func:`icr_opt.hull.surely_full_rank`)."""
    m = W.shape[0]
    G = np.zeros((6, 6))
    H = np.zeros((6, 6))
    for i in range(m):
        for a in range(6):
            wa = W[i, a]
            da = W[i, a] - W[0, a]
            for c in range(a, 6):
                G[a, c] += wa * W[i, c]
                H[a, c] += da * (W[i, c] - W[0, c])
    for a in range(6):
        for c in range(a):
            G[a, c] = G[c, a]
            H[a, c] = H[c, a]
    lg = np.linalg.eigvalsh(G)
    lh = np.linalg.eigvalsh(H)
    return lg[5] > 0 and lg[0] > ratio * lg[5] and lh[5] > 0 and lh[0] > ratio * lh[5]


@njit(cache=True, nogil=True)
def zone_fingers(pts, pptr, pidx):  # type: ignore[no-untyped-def]
    """Every finger's zones, as CSR ``(indptr, indices)``: zone ``z`` (a hull vertex, of the
    point ``pts[z]``) is finger ``f``'s when its point lies in the patch
    ``pidx[pptr[f] : pptr[f + 1]]``; each finger's zones ascending."""
    F = len(pptr) - 1
    nz = len(pts)
    n = 0
    for z in range(nz):
        n = max(n, pts[z] + 1)
    for t in range(len(pidx)):
        n = max(n, pidx[t] + 1)
    mark = np.full(n, -1, dtype=np.int64)
    indptr = np.zeros(F + 1, dtype=np.int64)
    for f in range(F):  # count
        for t in range(pptr[f], pptr[f + 1]):
            mark[pidx[t]] = f
        c = 0
        for z in range(nz):
            if mark[pts[z]] == f:
                c += 1
        indptr[f + 1] = indptr[f] + c
    mark[:] = -1
    indices = np.empty(indptr[F], dtype=np.int64)
    for f in range(F):  # fill
        for t in range(pptr[f], pptr[f + 1]):
            mark[pidx[t]] = f
        p = indptr[f]
        for z in range(nz):
            if mark[pts[z]] == f:
                indices[p] = z
                p += 1
    return indptr, indices


#: Hulls of more facets than this have their facets sorted by room (:func:`facets_by_room`)
#: by numpy's sort, whose vectorised quicksort took 0.48 ms for beer_can r = 5's 30,146 keys
#: against 2.2 ms for numba's; below it, one compiled call costs less than several numpy ones.
NUMPY_SORT_FACETS = 4096


def facets_by_room(b: np.ndarray, rho: np.ndarray) -> np.ndarray:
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


@njit(cache=True, nogil=True)
def _facets_by_room(b, rho):  # type: ignore[no-untyped-def]
    """:func:`facets_by_room` in compiled code (numba's sort)."""
    key, mask = _room_keys(b, rho)
    key.sort()
    for j in range(len(key)):
        key[j] &= mask
    return key


@njit(cache=True, nogil=True)
def _room_keys(b, rho):  # type: ignore[no-untyped-def]
    """The unsorted keys of :func:`facets_by_room` and the mask of their facet bits."""
    nf = len(b)
    bits = 1
    while (1 << bits) <= nf:  # int(nf).bit_length(), at least 1
        bits += 1
    room = np.empty(nf, dtype=np.float64)
    top = 0.0
    for j in range(nf):
        room[j] = max(b[j] - rho[j], 0.0)
        top = max(top, room[j])
    levels = float(2 ** (62 - bits) - 1)
    scale = levels / top if top > 0 else 0.0
    key = np.empty(nf, dtype=np.int64)
    for j in range(nf):
        key[j] = (np.int64(room[j] * scale) << bits) | j
    return key, (np.int64(1) << bits) - 1


@njit(cache=True, nogil=True)
def vertex_rows(rptr, ridx, deg):  # type: ignore[no-untyped-def]
    """Every hull vertex's facets in room order, from :func:`room_order`'s vertex lists: vertex
    ``v`` lies on the room positions ``vrows[vptr[v] : vptr[v + 1]]``, ascending (``deg``: each
    vertex's number of facets). For :func:`finger_zones_gather`."""
    nv = len(deg)
    vptr = np.zeros(nv + 1, dtype=np.int64)
    for v in range(nv):
        vptr[v + 1] = vptr[v] + deg[v]
    pos = vptr[:nv].copy()
    vrows = np.empty(vptr[nv], dtype=np.int32)
    for t in range(len(rptr) - 1):
        for q in range(rptr[t], rptr[t + 1]):
            v = ridx[q]
            vrows[pos[v]] = np.int32(t)
            pos[v] += 1
    return vptr, vrows


@njit(cache=True, nogil=True)
def room_order(b, rho, by_room, fptr, fidx, A, deg, gather):  # type: ignore[no-untyped-def]
    """The facets in the order of :func:`facets_by_room` (``by_room``, or when it is empty
    computed here; returned first), as contiguous copies: their vertex lists (CSR ``rptr,
    ridx``), normals and shifted offsets.
    Built once per growth and shared by the fingers, so that each finger's
    :func:`finger_zones` reads them in sequence instead of gathering rows at random. With
    ``gather``, also every hull vertex's facets in that order (``vptr, vrows``, see
    :func:`vertex_rows`; ``deg``: each vertex's number of facets), else those are empty."""
    if len(by_room) == 0 and len(b) > 0:
        by_room = _facets_by_room(b, rho)
    nf = len(by_room)
    rptr = np.zeros(nf + 1, dtype=np.int64)
    for t in range(nf):
        j = by_room[t]
        rptr[t + 1] = rptr[t] + fptr[j + 1] - fptr[j]
    ridx = np.empty(rptr[nf], dtype=np.int32)  # vertex numbers: half the memory of int64
    RA = np.empty((nf, 6), dtype=np.float64)
    Rr = np.empty(nf, dtype=np.float64)
    for t in range(nf):
        j = by_room[t]
        p = rptr[t]
        for q in range(fptr[j], fptr[j + 1]):
            ridx[p] = np.int32(fidx[q])
            p += 1
        for k in range(6):
            RA[t, k] = A[j, k]
        Rr[t] = rho[j]
    if gather:
        vptr, vrows = vertex_rows(rptr, ridx, deg)
    else:
        vptr, vrows = np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int32)
    return by_room, rptr, ridx, RA, Rr, vptr, vrows


@njit(cache=True, nogil=True)
def finger_rooms(b, rho, by_room, vptr, vrows, fptr, fidx):  # type: ignore[no-untyped-def]
    """Every finger's least room ``b_j - rho_j`` over the facets of its zones (finger ``f``
    owns the zones ``fidx[fptr[f] : fptr[f + 1]]``), read from each zone's first row in room
    order (:func:`room_order`'s ``vptr, vrows``: its tightest facet); ``inf`` for a finger
    without zones. For :func:`icr_opt.regions.finger_order`."""
    F = len(fptr) - 1
    out = np.full(F, np.inf)
    for f in range(F):
        for q in range(fptr[f], fptr[f + 1]):
            v = fidx[q]
            if vptr[v + 1] > vptr[v]:
                j = by_room[vrows[vptr[v]]]
                out[f] = min(out[f], b[j] - rho[j])
    return out


@njit(cache=True, nogil=True, inline="always")
def _zone_tables(n, with_facets):  # type: ignore[no-untyped-def]
    """Empty zone tables of ``n`` rows: normals, offsets and (``with_facets``) facet numbers."""
    Zf = np.empty(n if with_facets else 0, dtype=np.int64)
    return np.empty((n, 6), dtype=np.float64), np.empty(n, dtype=np.float64), Zf


@njit(cache=True, nogil=True, inline="always")
def _put_row(ZA, Zr, Zf, p, RA, Rr, by_room, t, with_facets):  # type: ignore[no-untyped-def]
    """Row ``p`` of a finger's zone tables: the ``t``-th facet by room (:func:`room_order`)."""
    for k in range(6):
        ZA[p, k] = RA[t, k]
    Zr[p] = Rr[t]
    if with_facets:
        Zf[p] = by_room[t]


@njit(cache=True, nogil=True)
def finger_zones(rptr, ridx, by_room, zone_local, deg, RA, Rr, with_facets):  # type: ignore[no-untyped-def]
    """A finger's zones stored contiguously, each zone's facets tightest first (module docstring).

    The facets come in the order ``by_room`` (:func:`room_order`): the ``t``-th has the hull
    vertices ``ridx[rptr[t] : rptr[t + 1]]``, normal ``RA[t]`` and offset ``Rr[t]``. Zone
    ``zone_local[v]`` (``-1``: not this finger's) is that of vertex ``v`` and has ``deg``
    facets; appending each facet, in order, to its vertices' zones sorts every zone at once.
    With ``with_facets``, ``Zf`` gives the facet of every row (for the LPs), else it is empty.
    """
    nz = len(deg)
    zptr = np.zeros(nz + 1, dtype=np.int64)
    for u in range(nz):
        zptr[u + 1] = zptr[u] + deg[u]
    pos = zptr[:nz].copy()
    ZA, Zr, Zf = _zone_tables(zptr[nz], with_facets)
    for t in range(len(by_room)):
        for q in range(rptr[t], rptr[t + 1]):
            u = zone_local[ridx[q]]
            if u >= 0:
                _put_row(ZA, Zr, Zf, pos[u], RA, Rr, by_room, t, with_facets)
                pos[u] += 1
    return zptr, ZA, Zr, Zf


@njit(cache=True, nogil=True)
def finger_zones_gather(vptr, vrows, by_room, zsel, RA, Rr, with_facets):  # type: ignore[no-untyped-def]
    """:func:`finger_zones` by gathering each zone's rows through :func:`vertex_rows` instead of
    scanning every facet: the same arrays. Faster while ``RA`` stays in cache (it reads only
    the finger's rows, but at random); zone ``u`` is that of hull vertex ``zsel[u]``."""
    nz = len(zsel)
    zptr = np.zeros(nz + 1, dtype=np.int64)
    for u in range(nz):
        v = zsel[u]
        zptr[u + 1] = zptr[u] + vptr[v + 1] - vptr[v]
    ZA, Zr, Zf = _zone_tables(zptr[nz], with_facets)
    for u in range(nz):
        v = zsel[u]
        p = zptr[u]
        for q in range(vptr[v], vptr[v + 1]):
            _put_row(ZA, Zr, Zf, p, RA, Rr, by_room, vrows[q], with_facets)
            p += 1
    return zptr, ZA, Zr, Zf


@njit(cache=True, nogil=True)
def finger_state(S, nz, K, n_zone_rows):  # type: ignore[no-untyped-def]
    """A finger's growth state, allocated in one call (each numpy call from Python costs
    microseconds): ``row_of`` (all -1), the empty cache ``code``, ``witness`` (-1),
    ``order`` (0..nz-1), ``mark``, the two counters of :func:`test_candidates`, the zone table
    ``cen`` (:func:`zone_table`), ``suf`` and the BFS arrays ``visited``, ``region``,
    ``level``, ``st`` and ``counts`` of :func:`grow`."""
    row_of = np.full(S, -1, dtype=np.int64)
    code = np.zeros((0, nz), dtype=np.int8)
    witness = np.full(nz, -1, dtype=np.int64)
    order = np.arange(nz)
    mark = np.zeros(S, dtype=np.int64)
    tested = np.zeros(2, dtype=np.int64)
    cen = np.zeros((nz, 10 + 4 * K), dtype=np.float64)
    cen[:, 10 + 3 * K :] = -1.0
    suf = np.empty(n_zone_rows, dtype=np.float64)
    visited = np.zeros(S, dtype=np.bool_)
    region = np.empty(S, dtype=np.int64)
    level = np.empty(S, dtype=np.int64)
    st = np.zeros(5, dtype=np.int64)
    counts = np.zeros(6, dtype=np.int64)
    return row_of, code, witness, order, mark, tested, cen, suf, visited, region, level, st, counts


@njit(cache=True, nogil=True)
def inclusion_rows(W, ZA, Zr, Zf, zptr, s, u, slack, band, lam_out, far_out):  # type: ignore[no-untyped-def]
    """Proposition 1 for point ``s`` and finger zone ``u``, as far as it goes without a solver.

    Returns ``(answer, C, rho)``. ``answer`` is ``MISSES`` when the necessary test fails (some
    facet of the zone has every wrench of ``s`` on its wrong side: ``max_l a_t . w_l - rho_t <
    slack``), ``FILLS`` when a witness proves the zone met (the centroid or the midpoint of two
    wrenches meets every facet), and ``NEEDS_LP`` otherwise: then the LP over ``(C, rho)``
    decides, with ``C[t, l] = a_t . w_l`` for the facets that some wrench violates (``< rho_t``;
    the others hold for every convex combination), in ascending facet order (``Zf``: the facet
    of every row of ``ZA``). On ``FILLS`` and ``LP_FILLS`` the convex combination that meets
    the zone goes to ``lam_out[:K]`` (weights summing to 1); on ``LP_MISSES`` the Farkas vector
    goes to ``far_out`` (``2 K`` entries: zone-local rows, then their weights summing to 1;
    unused entries weigh 0), for :func:`_farkas_misses`.
    """
    K = W.shape[1]
    a0 = zptr[u]
    a1 = zptr[u + 1]
    n = a1 - a0
    vals = np.empty((n, K), dtype=np.float64)
    keep = np.empty(n, dtype=np.int64)
    m = 0
    for t in range(a0, a1):
        viol = False
        best = -np.inf
        for l in range(K):
            v = ZA[t, 0] * W[s, l, 0] + ZA[t, 1] * W[s, l, 1] + ZA[t, 2] * W[s, l, 2]
            v = v + ZA[t, 3] * W[s, l, 3] + ZA[t, 4] * W[s, l, 4] + ZA[t, 5] * W[s, l, 5]
            vals[m, l] = v
            if v < Zr[t]:
                viol = True
            if v - Zr[t] > best:
                best = v - Zr[t]
        if best < slack:
            return MISSES, np.empty((0, K)), np.empty(0)
        if viol:
            keep[m] = t
            m += 1
    # the witnesses and the certificate do not depend on the row order: zone order here, the
    # facet order only for a solver
    C = vals[:m]
    rho = np.empty(m, dtype=np.float64)
    for i in range(m):
        rho[i] = Zr[keep[i]]
    # the centroid, then the midpoints: a . p is the same combination of the row's C values
    ok = True
    for i in range(m):
        acc = 0.0
        for l in range(K):
            acc += C[i, l]
        if acc / K < rho[i]:
            ok = False
            break
    if ok:
        lam_out[:K] = 1.0 / K
        return FILLS, C, rho
    for l1 in range(K):
        for l2 in range(l1 + 1, K):
            ok = True
            for i in range(m):
                if 0.5 * (C[i, l1] + C[i, l2]) < rho[i]:
                    ok = False
                    break
            if ok:
                lam_out[:K] = 0.0
                lam_out[l1] = 0.5
                lam_out[l2] = 0.5
                return FILLS, C, rho
    if band >= 0.0:
        y = np.zeros(m, dtype=np.float64)
        lo, hi = game_bounds(C, rho, 50 * (m + K), 0.0, -band, lam_out[:K], y)
        if lo >= 0.0:
            return LP_FILLS, C, rho
        if hi < -band:
            far_out[:] = 0.0
            j = 0
            for i in range(m):
                if y[i] > 0.0 and j < K:
                    far_out[j] = keep[i] - a0
                    far_out[K + j] = y[i]
                    j += 1
            return LP_MISSES, C, rho
    order = np.argsort(Zf[keep[:m]])
    Cs = np.empty((m, K), dtype=np.float64)
    rs = np.empty(m, dtype=np.float64)
    for i in range(m):
        Cs[i, :] = C[order[i], :]
        rs[i] = rho[order[i]]
    return NEEDS_LP, Cs, rs


@njit(cache=True, nogil=True)
def keep_valid(ptr, idx, seeds, valid):  # type: ignore[no-untyped-def]
    """The patches ``idx[ptr[i] : ptr[i + 1]]`` without their invalid vertices, each seed
    ``seeds[i]`` kept in its own: new ``(ptr, idx)``, in the same order."""
    n = len(seeds)
    out_ptr = np.zeros(n + 1, dtype=np.int64)
    out = np.empty(len(idx), dtype=np.int64)
    m = 0
    for i in range(n):
        for t in range(ptr[i], ptr[i + 1]):
            z = idx[t]
            if valid[z] or z == seeds[i]:
                out[m] = z
                m += 1
        out_ptr[i + 1] = m
    return out_ptr, out[:m].copy()


@njit(cache=True, nogil=True)
def _sift(heap_d, heap_v, hn, k, key, val, up):  # type: ignore[no-untyped-def]
    """Place ``(key, val)`` at slot ``k`` of the binary min-heap ``heap_d[:hn]`` (values in
    ``heap_v``), moving it toward the root (``up``, a push at ``k = hn``) or toward the leaves
    (a pop, with the last entry placed at the root)."""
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


@njit(cache=True, nogil=True)
def edge_patches(indptr, indices, data, seeds, limit):  # type: ignore[no-untyped-def]
    """``P(s, r)`` for the edge metric: the vertices whose shortest edge path from ``s`` is at most
    ``limit`` long, by Dijkstra on the symmetric edge graph ``(indptr, indices, data)``. Path
    lengths are summed as scipy's ``csgraph.dijkstra`` sums them (``d[a] + w(a, z)`` along the
    path), so the sets are the same. Returns a CSR ``(ptr, idx)``, each row ascending."""
    S = len(indptr) - 1
    n = len(seeds)
    dist = np.full(S, np.inf)
    done = np.zeros(S, dtype=np.bool_)
    touched = np.empty(S, dtype=np.int64)
    # the heap holds at most one entry per edge looked at: it starts small and doubles
    heap_d = np.empty(64, dtype=np.float64)
    heap_v = np.empty(64, dtype=np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    idx = np.empty(max(16, 8 * n), dtype=np.int64)
    for i in range(n):
        s = seeds[i]
        nt = 0
        hn = 0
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
            done[a] = True
            inside += 1
            for t in range(indptr[a], indptr[a + 1]):
                z = indices[t]
                if done[z]:
                    continue
                nd = d + data[t]
                if nd <= limit and nd < dist[z]:
                    if dist[z] == np.inf:
                        touched[nt] = z
                        nt += 1
                    dist[z] = nd
                    if hn >= len(heap_d):
                        heap_d = np.concatenate((heap_d, np.empty(len(heap_d))))
                        heap_v = np.concatenate((heap_v, np.empty(len(heap_v), np.int64)))
                    _sift(heap_d, heap_v, hn, hn, nd, z, True)  # push: sift up
                    hn += 1
        start = ptr[i]
        if start + inside > len(idx):
            grown = np.empty(max(2 * len(idx), start + inside), dtype=np.int64)
            grown[:start] = idx[:start]
            idx = grown
        m = 0
        for q in range(nt):
            z = touched[q]
            if done[z]:
                idx[start + m] = z
                m += 1
            dist[z] = np.inf
            done[z] = False
        idx[start : start + m] = np.sort(idx[start : start + m])
        ptr[i + 1] = start + m
    return ptr, idx[: ptr[n]]


#: ``grow`` statuses: the region is complete; some pairs of the current level need a solver.
#: ``LEVEL``: a level is committed and the caller asked to hear of each one (progress).
DONE, PENDING, LEVEL = 0, 1, 2


@njit(cache=True, nogil=True, inline="always")
def _combine(W, s, c, o, K, tot):  # type: ignore[no-untyped-def]
    """The combined wrench ``sum_l (c[o + l] / tot) w_l`` of point ``s``, as six numbers."""
    x0 = x1 = x2 = x3 = x4 = x5 = 0.0
    for l in range(K):
        g = c[o + l] / tot
        if g != 0.0:
            x0 += g * W[s, l, 0]
            x1 += g * W[s, l, 1]
            x2 += g * W[s, l, 2]
            x3 += g * W[s, l, 3]
            x4 += g * W[s, l, 4]
            x5 += g * W[s, l, 5]
    return x0, x1, x2, x3, x4, x5


@njit(cache=True, nogil=True, inline="always")
def _combination_miss(W, ZA, Zr, a0, a1, s, cen, u, K):  # type: ignore[no-untyped-def]
    """The first facet of zone ``u`` (rows ``a0 : a1``; returned zone-local) that the
    combination ``cen[u, 8 : 8 + K]`` of point ``s``'s wrenches misses, or -1 when it meets
    every one (the witness). Rows are tightest first, so a miss usually shows at once."""
    x0, x1, x2, x3, x4, x5 = _combine(W, s, cen[u], 8, K, 1.0)
    for t in range(a0, a1):
        v = ZA[t, 0] * x0 + ZA[t, 1] * x1 + ZA[t, 2] * x2
        v = v + ZA[t, 3] * x3 + ZA[t, 4] * x4 + ZA[t, 5] * x5
        if v < Zr[t]:
            return t - a0
    return -1


@njit(cache=True, nogil=True, inline="always")
def _farkas_misses(W, ZA, Zr, zptr, s, u, cen, K, band):  # type: ignore[no-untyped-def]
    """Whether the zone's last Farkas vector (``cen[u, 10 + K :]``, see :func:`zone_table`)
    proves that no convex combination of point ``s``'s wrenches meets zone ``u``: with weights
    ``y_i`` (summing to 1) on rows ``t_i``, ``max_l sum_i y_i (a_t_i . w_l - rho_t_i) < -band``
    bounds ``sum_i y_i (a_t_i . x - rho_t_i)`` for every combination ``x``, so some facet is
    missed by more than ``band``: the test of :func:`game_bounds`'s ``hi``, on at most ``K``
    rows (a neighbouring point's certificate often serves)."""
    tot = 0.0
    for i in range(K):
        tot += cen[u, 10 + 2 * K + i]
    if tot <= 0.0:
        return False
    a0 = zptr[u]
    for l in range(K):
        acc = 0.0
        for i in range(K):
            y = cen[u, 10 + 2 * K + i]
            if y > 0.0:
                t = a0 + int(cen[u, 10 + K + i])
                v = ZA[t, 0] * W[s, l, 0] + ZA[t, 1] * W[s, l, 1] + ZA[t, 2] * W[s, l, 2]
                v = v + ZA[t, 3] * W[s, l, 3] + ZA[t, 4] * W[s, l, 4] + ZA[t, 5] * W[s, l, 5]
                acc += y * (v - Zr[t])
        if acc / tot >= -band:
            return False
    return True


#: Rows :func:`_lazy_pair` may gather, per wrench of a point, before it leaves the pair to
#: :func:`inclusion_rows` (one row a round; the game's optimum has at most ``K`` basic rows).
LAZY_ROWS_PER_WRENCH = 2


@njit(cache=True, nogil=True)
def lp_workspace(K, zptr, Zr, lp):  # type: ignore[no-untyped-def]
    """Scratch arrays of the compiled LP stage (:func:`_lp_zone`, :func:`_lazy_pair`) for ``K``
    wrenches a point and the zones ``zptr``, allocated once per growth (``lp``; else empty):
    an allocation costs about as much as a scan of a zone's rows. ``(fw, iw, bw)``: floats
    (the last ``nz`` each zone's largest ``|rho_t|``), integers (the last one a call
    counter) and one stamp a zone row."""
    nz = len(zptr) - 1
    if not lp:
        return np.zeros(0), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    cap = LAZY_ROWS_PER_WRENCH * K + 2
    fw = np.empty(2 * cap * K + K * K + 2 * cap + 8 * K + 8 + nz, dtype=np.float64)
    n = 1
    for u in range(nz):
        n = max(n, zptr[u + 1] - zptr[u])
        zmax = 0.0
        for t in range(zptr[u], zptr[u + 1]):
            zmax = max(zmax, abs(Zr[t]))
        fw[len(fw) - nz + u] = zmax
    iw = np.zeros(cap + 2 * K + 2, dtype=np.int64)
    bw = np.zeros(n, dtype=np.int64)
    return fw, iw, bw


@njit(cache=True, nogil=True, inline="always")
def _lazy_offsets(K, cap):  # type: ignore[no-untyped-def]
    """Where :func:`_lazy_pair`'s arrays start in the scratch floats ``fw`` (row-major):
    ``Cs`` (``cap x K``, the subset's values ``a_t . w_l``), ``Tc`` (``K x cap``, the tableau's
    subset columns), ``Bi`` (``K x K``, its slack columns, ``B^-1``), ``rs`` (the subset's
    offsets), ``dc`` and ``ds`` (reduced costs of the subset's columns and of the slacks),
    ``b`` (basic values), ``lam``, ``col`` (a pivot column), ``lam_out`` (``K + 1``) and
    ``far_out`` (``2 K``)."""
    oC = 0
    oT = oC + cap * K
    oB = oT + K * cap
    orr = oB + K * K
    odc = orr + cap
    ods = odc + cap
    ob = ods + K
    olam = ob + K
    ocol = olam + K
    olo = ocol + K
    ofar = olo + K + 1
    return oC, oT, oB, orr, odc, ods, ob, olam, ocol, olo, ofar


@njit(cache=True, nogil=True, inline="always")
def _lazy_add(W, ZA, Zr, t, s, slack, shift, q, fw, cap):  # type: ignore[no-untyped-def]
    """Zone row ``t`` joins :func:`_lazy_pair`'s subset as its row ``q``: its ``K`` values
    ``a_t . w_l``, the necessary test on it (False when every wrench misses the facet), and
    its column of the game's tableau, ``B^-1 a`` with ``a_l = a_t . w_l - rho_t + shift``, and
    reduced cost ``1 - c_B' B^-1 a = 1 + ds . a``."""
    K = W.shape[1]
    oC, oT, oB, orr, odc, ods, _, _, _, _, _ = _lazy_offsets(K, cap)
    best = -np.inf
    c0 = oC + q * K
    for l in range(K):
        v = ZA[t, 0] * W[s, l, 0] + ZA[t, 1] * W[s, l, 1] + ZA[t, 2] * W[s, l, 2]
        v = v + ZA[t, 3] * W[s, l, 3] + ZA[t, 4] * W[s, l, 4] + ZA[t, 5] * W[s, l, 5]
        fw[c0 + l] = v
        if v - Zr[t] > best:
            best = v - Zr[t]
    if best < slack:
        return False
    fw[orr + q] = Zr[t]
    off = shift - Zr[t]
    dn = 1.0
    for l in range(K):
        dn += fw[ods + l] * (fw[c0 + l] + off)
    for i in range(K):
        acc = 0.0
        for l in range(K):
            acc += fw[oB + i * K + l] * (fw[c0 + l] + off)
        fw[oT + i * cap + q] = acc
    fw[odc + q] = dn
    return True


@njit(cache=True, nogil=True, inline="always")
def _lazy_simplex(K, q, cap, fw, iw):  # type: ignore[no-untyped-def]
    """:func:`_game_tableau`'s primal simplex on the dual of the game, from the current basis:
    ``K`` tableau rows, the subset's ``q`` columns (``Tc``) and the slacks' (``Bi``), in the
    scratch floats (:func:`_lazy_offsets`); the basis is ``iw[cap : cap + K]`` (entries
    ``< cap`` are subset columns, ``cap + l`` slack ``l``). Dantzig's rule, Bland's after
    repeated degenerate pivots. False when the pivot budget runs out."""
    _, oT, oB, _, odc, ods, ob, _, ocol, _, _ = _lazy_offsets(K, cap)
    bland = False
    degenerate = 0
    for _ in range(50 * (q + K)):
        e = -1
        best = 1e-12
        for j in range(q):
            if fw[odc + j] > best:
                e = j
                if bland:
                    break
                best = fw[odc + j]
        if e < 0 or not bland:
            for l in range(K):
                if fw[ods + l] > best:
                    e = cap + l
                    if bland:
                        break
                    best = fw[ods + l]
        if e < 0:
            return True
        for i in range(K):
            fw[ocol + i] = fw[oT + i * cap + e] if e < cap else fw[oB + i * K + e - cap]
        p = -1
        ratio = np.inf
        for i in range(K):
            ci = fw[ocol + i]
            if ci > 1e-11:
                r = fw[ob + i] / ci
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
        piv = fw[ocol + p]
        for j in range(q):
            fw[oT + p * cap + j] /= piv
        for l in range(K):
            fw[oB + p * K + l] /= piv
        fw[ob + p] /= piv
        for i in range(K):
            if i != p:
                f = fw[ocol + i]
                if f != 0.0:
                    for j in range(q):
                        fw[oT + i * cap + j] -= f * fw[oT + p * cap + j]
                    for l in range(K):
                        fw[oB + i * K + l] -= f * fw[oB + p * K + l]
                    fw[ob + i] -= f * fw[ob + p]
        f = fw[odc + e] if e < cap else fw[ods + e - cap]
        for j in range(q):
            fw[odc + j] -= f * fw[oT + p * cap + j]
        for l in range(K):
            fw[ods + l] -= f * fw[oB + p * K + l]
        iw[cap + p] = e
    return False


@njit(cache=True, nogil=True)
def _lazy_pair(W, ZA, Zr, a0, a1, zmax, s, slack, band, cen, u, fw, iw, bw):  # type: ignore[no-untyped-def]
    """Proposition 1 for point ``s`` and zone ``u`` (rows ``a0 : a1``) by constraint generation
    on the rows themselves, without :func:`inclusion_rows`'s pass (``K`` dot products on every
    row).

    First the zone's last convex combination (``cen[u, 8 : 8 + K]``) is tried on the point's
    own wrenches, reading rows until one is missed: a neighbour's weights often serve (the
    witness, ``FILLS``). Otherwise the subset starts from the facet it missed and the rows that
    decided the zone's last pair (``cen[u, 10 + 3K :]``, see :func:`zone_table`): a
    neighbouring point is usually decided by the same facets. Each
    round solves the game on the subset, which gives a convex combination ``lambda`` and a
    mixed strategy ``y`` over the subset's rows, then reads the rows with the combined wrench
    ``x = sum_l lambda_l w_l`` (one dot product a row; with an empty subset ``lambda`` is the
    zone's last combination, else the centroid):

    - ``x`` meets every facet: it is the witness (``FILLS``, the test
      :func:`_combination_miss` makes);
    - else the first facet ``x`` misses outside the subset joins it, with the necessary test
      on that row (``MISSES`` when every wrench misses it);
    - a subset's Farkas vector bounds the whole zone's value, so ``max_l sum_i y_i (a_i . w_l -
      rho_i) < -band`` proves the pair missed (``LP_MISSES``, :func:`game_bounds`'s ``hi``).

    The game is :func:`_game_tableau`'s simplex on its dual, kept from round to round: a new
    row is a new column of the tableau (:func:`_lazy_add`), whose basis stays feasible, so a
    round takes a pivot or two. The shift that makes the game's matrix positive is fixed for
    the pair from ``|a_t| = 1``: ``a_t . w_l - rho_t >= -(|w_l|_1 + zmax)``, ``zmax`` the
    zone's largest ``|rho_t|``. Every answer is one of :func:`inclusion_rows`'s certificates,
    checked the same way; ``NEEDS_LP`` (no certificate within
    :data:`LAZY_ROWS_PER_WRENCH` ``* K + 2`` rows) leaves the pair to it. The combination
    goes to the scratch floats at :func:`_lazy_offsets`'s ``lam_out`` on ``FILLS``, the
    Farkas vector (as :func:`inclusion_rows` writes it) at ``far_out`` on ``LP_MISSES``.

    The scratch arrays (:func:`lp_workspace`) are read by offset, not through views of them:
    a dozen views cost 0.13-0.4 us a call, as much as a scan of the zone."""
    K = W.shape[1]
    cap = LAZY_ROWS_PER_WRENCH * K + 2
    oC, _, oB, orr, _, ods, ob, olam, _, olo, ofar = _lazy_offsets(K, cap)
    for i in range(K * K):
        fw[oB + i] = 0.0
    for l in range(K):
        fw[oB + l * K + l] = 1.0
        iw[cap + l] = cap + l  # the basis: the slacks
        fw[ob + l] = 1.0
        fw[ods + l] = 0.0
    iw[-1] += 1  # this call's stamp: zone row t is in the subset when bw[t - a0] is it
    stamp = iw[-1]
    wmax = 0.0
    for l in range(K):
        acc = 0.0
        for k in range(6):
            acc += abs(W[s, l, k])
        wmax = max(wmax, acc)
    shift = 1.0 + 1.01 * (wmax + zmax)
    seed = 10 + 3 * K
    n = a1 - a0
    q = 0
    first = -1  # the first facet the zone's last combination misses
    if cen[u, 8 + K] > 0.0:
        first = _combination_miss(W, ZA, Zr, a0, a1, s, cen, u, K)
        if first < 0:  # it meets every facet: the witness, as the neighbour's
            for l in range(K):
                fw[olo + l] = cen[u, 8 + l]
            return FILLS
    for i in range(K + 1):  # that facet, and the rows that decided the zone's last pair
        r = first if i == 0 else int(cen[u, seed + i - 1])
        if r < 0:
            if i == 0:
                continue
            break
        if r >= n or bw[r] == stamp:
            continue
        if not _lazy_add(W, ZA, Zr, a0 + r, s, slack, shift, q, fw, cap):
            if i == 0:  # every wrench misses the facet the last combination missed: it leads
                _lazy_lead(cen, u, seed, K, r)
            return MISSES  # (a seed row: the seeds stay)
        iw[q] = r
        bw[r] = stamp
        q += 1
    if q == 0:
        have = cen[u, 8 + K] > 0.0
        for l in range(K):
            fw[olam + l] = cen[u, 8 + l] if have else 1.0 / K
    for _ in range(cap + 1):
        if q > 0:
            if not _lazy_simplex(K, q, cap, fw, iw):
                return NEEDS_LP
            ytot = 0.0
            for i in range(K):
                if iw[cap + i] < cap and fw[ob + i] > 0.0:
                    ytot += fw[ob + i]
            if not ytot > 0.0:
                return NEEDS_LP
            # y can prove a miss only if the subset's game is worth less than -band: 1 / ytot
            # is the shifted game's value (h, evaluated below, bounds it from above)
            if 1.0 / ytot - shift < -0.5 * band:
                h = -np.inf
                for l in range(K):
                    acc = 0.0
                    for i in range(K):
                        j = iw[cap + i]
                        if j < cap and fw[ob + i] > 0.0:
                            acc += fw[ob + i] * (fw[oC + j * K + l] - fw[orr + j])
                    h = max(h, acc / ytot)
                if h < -band:
                    for i in range(2 * K):
                        fw[ofar + i] = 0.0
                    j = 0
                    for i in range(K):
                        if iw[cap + i] < cap and fw[ob + i] > 0.0:
                            fw[ofar + j] = iw[iw[cap + i]]
                            fw[ofar + K + j] = fw[ob + i] / ytot
                            j += 1
                    _lazy_seeds(cen, u, seed, K, cap, fw, iw)
                    return LP_MISSES
            for l in range(K):
                x = -fw[ods + l]
                fw[olam + l] = x if x > 0.0 else 0.0
        tot = 0.0
        for l in range(K):
            tot += fw[olam + l]
        if not tot > 0.0:
            return NEEDS_LP
        x0, x1, x2, x3, x4, x5 = _combine(W, s, fw, olam, K, tot)
        # the first facet x misses outside the subset joins it
        missed = False
        added = -1
        for t in range(a0, a1):
            v = ZA[t, 0] * x0 + ZA[t, 1] * x1 + ZA[t, 2] * x2
            v = v + ZA[t, 3] * x3 + ZA[t, 4] * x4 + ZA[t, 5] * x5
            if v < Zr[t]:
                missed = True
                if bw[t - a0] != stamp:
                    added = t
                    break
        if not missed:  # every facet met: the witness
            for l in range(K):
                fw[olo + l] = fw[olam + l] / tot
            if q > 0:
                _lazy_seeds(cen, u, seed, K, cap, fw, iw)
            return FILLS
        if added < 0 or q == cap:  # missed only inside the subset, or too many rows
            return NEEDS_LP
        if not _lazy_add(W, ZA, Zr, added, s, slack, shift, q, fw, cap):
            _lazy_lead(cen, u, seed, K, added - a0)  # every wrench misses this facet
            return MISSES
        iw[q] = added - a0
        bw[added - a0] = stamp
        q += 1
    return NEEDS_LP


@njit(cache=True, nogil=True, inline="always")
def _lazy_lead(cen, u, seed, K, r):  # type: ignore[no-untyped-def]
    """Zone row ``r``, which every wrench of a point missed, becomes zone ``u``'s only seed row:
    the next point is tried against it first."""
    cen[u, seed] = r
    for i in range(1, K):
        cen[u, seed + i] = -1.0


@njit(cache=True, nogil=True, inline="always")
def _lazy_seeds(cen, u, seed, K, cap, fw, iw):  # type: ignore[no-untyped-def]
    """The subset rows basic in :func:`_lazy_pair`'s final game (at most ``K``) become zone
    ``u``'s seed rows, the rest of them -1."""
    ob = _lazy_offsets(K, cap)[6]
    j = 0
    for i in range(K):
        if iw[cap + i] < cap and fw[ob + i] > 0.0:
            cen[u, seed + j] = iw[iw[cap + i]]
            j += 1
    for i in range(j, K):
        cen[u, seed + i] = -1.0


@njit(cache=True, nogil=True, inline="always")
def _lp_zone(W, ZA, Zr, Zf, zptr, slack, band, c, u, pptr, pidx, row_of, code, pend, n_pend,
             counts, cen, fw, iw, bw):  # fmt: skip
    """The LP stage of candidate ``c`` for zone ``u``, which no point of its patch fills by
    Corollary 1 (``exact``): some point's cone must meet the zone (Proposition 1), points in
    patch order, as :meth:`icr_opt.regions._FingerGrower._zone_fills` does. A pair decided here
    (necessary test, witness or certificate) is cached as ``LP_FILLS`` / ``LP_MISSES``; the
    first pair only a solver can settle goes to ``pend`` and leaves the zone undecided.
    Returns ``(filled, n_pend)``.

    A pair is tried first against the zone's last Farkas vector (:func:`_farkas_misses`, at
    most ``K`` rows: a neighbour's certificate often serves), then by :func:`_lazy_pair`
    (constraint generation on the zone's rows, from the zone's last combination and the rows
    that decided its last pair), and only when that finds no certificate by
    :func:`inclusion_rows` (every row's ``K`` values, its witnesses and :func:`game_bounds`).
    On the sphere's point contacts (310 LP-stage pairs, 4 fingers) the first two took the LP
    stage from 5.2 to about 2 us a pair, with the same answers. ``fw, iw, bw``:
    :func:`lp_workspace`. Inlined into :func:`test_candidates`, its one caller: a call passed
    some twenty arguments, and the sphere's serial ``exact`` growth took 2-3 % longer
    (inlining :func:`_lazy_pair` as well made it slower again)."""
    K = W.shape[1]
    nz = len(zptr) - 1
    olo, ofar = _lazy_offsets(K, LAZY_ROWS_PER_WRENCH * K + 2)[9:]
    for t in range(pptr[c], pptr[c + 1]):
        s = pidx[t]
        r = row_of[s]
        if code[r, u] != NEEDS_LP:
            continue
        if _farkas_misses(W, ZA, Zr, zptr, s, u, cen, K, band):
            counts[5] += 1
            code[r, u] = LP_MISSES
            continue
        answer = NEEDS_LP
        if band >= 0.0:
            zmax = fw[len(fw) - nz + u]
            answer = _lazy_pair(
                W, ZA, Zr, zptr[u], zptr[u + 1], zmax, s, slack, band, cen, u, fw, iw, bw
            )
        if answer == NEEDS_LP:
            lam = fw[olo : olo + K + 1]
            far = fw[ofar : ofar + 2 * K]
            answer, _C, _rho = inclusion_rows(W, ZA, Zr, Zf, zptr, s, u, slack, band, lam, far)
        if answer == FILLS or answer == LP_FILLS:
            for l in range(K):
                cen[u, 8 + l] = fw[olo + l]
            cen[u, 8 + K] = 1.0
        elif answer == LP_MISSES:
            for i in range(2 * K):
                cen[u, 10 + K + i] = fw[ofar + i]
        if answer == NEEDS_LP:
            pend[n_pend, 0] = s
            pend[n_pend, 1] = u
            return False, n_pend + 1
        if answer == MISSES:
            counts[3] += 1
        elif answer == FILLS:
            counts[4] += 1
        else:
            counts[5] += 1
        if answer == FILLS or answer == LP_FILLS:
            code[r, u] = LP_FILLS
            return True, n_pend
        code[r, u] = LP_MISSES
    return False, n_pend


@njit(cache=True, nogil=True)
def _isolated(indptr, indices, data, V, seeds, r, edge):  # type: ignore[no-untyped-def]
    """Whether every seed's patch of radius ``r`` is the seed alone: no neighbour lies within
    ``r``, measured as :func:`edge_patches` (the edge's length, its path from the seed) or
    :func:`euclidean_patches` (the distance, computed the same way) measures it. Every other
    vertex is reached through a neighbour, so then no other vertex is in the patch. On the
    built-in cup's point contacts (r = 1-2 mm against edges of about 3 mm) this skips a
    search whose set-up alone (arrays as long as the mesh) cost 5.8 us a call even for one
    seed: one call per BFS level, 250 of the 850 us of the largest finger's growth."""
    for i in range(len(seeds)):
        s = seeds[i]
        for t in range(indptr[s], indptr[s + 1]):
            if edge:
                if data[t] <= r:
                    return False
            else:
                z = indices[t]
                dx, dy, dz = V[z, 0] - V[s, 0], V[z, 1] - V[s, 1], V[z, 2] - V[s, 2]
                if np.sqrt(dx * dx + dy * dy + dz * dz) <= r:
                    return False
    return True


@njit(cache=True, nogil=True)
def _visit_neighbours(indptr, indices, visited, level, nl, a):  # type: ignore[no-untyped-def]
    """Append the mesh neighbours of vertex ``a`` not visited yet to ``level[nl:]``, marking them
    visited; returns the new length of ``level``."""
    for t in range(indptr[a], indptr[a + 1]):
        z = indices[t]
        if not visited[z]:
            visited[z] = True
            level[nl] = z
            nl += 1
    return nl


@njit(cache=True, nogil=True)
def grow(  # type: ignore[no-untyped-def]
    indptr, indices, data, V, valid, start, r, edge, W, ZA, Zr, Zf, zptr, slack, mode, band,
    code, row_of, n_rows, witness, order, counts, cen, suf, visited, region, level, mark, st,
    report,
):  # fmt: skip
    """Algorithm 1 for one finger in compiled code: the ``simple`` test (``mode == SIMPLE``) or
    ``exact`` (``mode == LP_INLINE``: the LP stage of :func:`_lp_zone` inside the coverage
    test, see :func:`test_candidates`).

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
    also returns ``LEVEL`` after every committed level but the last (for a progress callback). ``counts`` gets pairs
    evaluated [0], zones covered by witnesses [1], candidates passed by Corollary 1 [2], and
    the LP stage's pairs settled by the necessary test [3], a witness [4] or a certificate [5].
    Returns ``(status, code, n_rows, pending)``; the region is ``region[:st[0]]`` (unsorted).
    """
    nz = len(order)
    fw, iw, bw = lp_workspace(W.shape[1], zptr, Zr, mode == LP_INLINE)
    if st[4] == 0:
        st[4] = 1
        visited[start] = True
        region[0] = start
        st[0] = 1
        nl = _visit_neighbours(indptr, indices, visited, level, 0, start)
        level[:nl] = np.sort(level[:nl])
        st[1] = nl
    while st[1] > 0:
        nl = st[1]
        seeds = np.empty(nl, dtype=np.int64)
        ns = 0
        for i in range(nl):
            if valid[level[i]]:
                seeds[ns] = level[i]
                ns += 1
        seeds = seeds[:ns]
        passed = np.empty(ns, dtype=np.int64)
        npass = 0
        pend = np.empty((ns, 2), dtype=np.int64)
        n_pend = 0
        n_simple = 0
        lp_filled = np.zeros(ns, dtype=np.bool_)
        if ns > 0:
            if r == 0.0 or _isolated(indptr, indices, data, V, seeds, r, edge):
                pptr = np.arange(ns + 1, dtype=np.int64)
                pidx = seeds.copy()
            else:
                if edge:
                    ptr0, idx0 = edge_patches(indptr, indices, data, seeds, r)
                else:
                    ptr0, idx0 = euclidean_patches(indptr, indices, V, seeds, r)
                pptr, pidx = keep_valid(ptr0, idx0, seeds, valid)
            # rows of the cache for points not seen before
            for t in range(len(pidx)):
                z = pidx[t]
                if row_of[z] < 0:
                    if n_rows >= code.shape[0]:
                        grown = np.full((max(2 * code.shape[0], 64), nz), UNKNOWN, dtype=np.int8)
                        grown[: code.shape[0]] = code
                        code = grown
                    row_of[z] = n_rows
                    n_rows += 1
            uncovered = np.zeros((ns, nz), dtype=np.bool_)
            dead = np.zeros(ns, dtype=np.bool_)
            st[3], n_pend = test_candidates(
                W, ZA, Zr, zptr, slack, mode, seeds, pptr, pidx, row_of, code, witness,
                order, mark, st[3], uncovered, dead, counts, cen, suf, Zf, band, pend,
                lp_filled, fw, iw, bw,
            )  # fmt: skip
            for c in range(ns):
                ok = True
                for u in range(nz):
                    if uncovered[c, u]:
                        ok = False
                        break
                if ok and not lp_filled[c]:
                    n_simple += 1
                if ok:
                    passed[npass] = seeds[c]
                    npass += 1
        if n_pend > 0:  # the level is redone once the caller has settled these pairs
            return PENDING, code, n_rows, pend[:n_pend]
        counts[2] += n_simple
        st[2] += nl
        nl = 0
        for i in range(npass):
            region[st[0]] = passed[i]
            st[0] += 1
            nl = _visit_neighbours(indptr, indices, visited, level, nl, passed[i])
        level[:nl] = np.sort(level[:nl])
        st[1] = nl
        if report and nl > 0:  # the caller reports progress, then calls again
            return LEVEL, code, n_rows, np.empty((0, 2), dtype=np.int64)
    return DONE, code, n_rows, np.empty((0, 2), dtype=np.int64)


@njit(cache=True, nogil=True)
def grow_once(  # type: ignore[no-untyped-def]
    indptr, indices, data, V, valid, start, r, edge, W, slack, mode, band, zsel, nv, deg,
    by_room, rptr, ridx, RA, Rr, vptr, vrows, gather,
):  # fmt: skip
    """Algorithm 1 for one finger, its set-up included, in one call that holds no GIL: the
    finger's zones from the shared room order (by gathering through ``vptr, vrows`` with
    ``gather``, else by :func:`finger_zones`'s scan), its state (:func:`finger_state`) and
    :func:`grow` in ``mode`` ``SIMPLE`` or ``LP_INLINE`` (``exact``, every LP the compiled
    simplex settles). The same region and counts as the resumable calls of
    :meth:`icr_opt.regions._FingerGrower.grow`, without the microseconds each numpy call from
    Python costs. Zone ``u`` is that of hull vertex ``zsel[u]`` (``nv`` hull vertices,
    ``deg`` the zones' facet counts for the scan).

    Returns ``(status, region, tested, counts, necessary)``: :func:`grow`'s status, the region
    ascending, the points tested, :func:`grow`'s ``counts`` and the pairs the necessary test
    decided. ``status`` is ``PENDING`` when some LP needs a solver (never for ``SIMPLE``):
    the call then stops there, and the caller grows the finger the resumable way instead."""
    nz = len(zsel)
    with_facets = mode != SIMPLE
    if gather:
        zptr, ZA, Zr, Zf = finger_zones_gather(vptr, vrows, by_room, zsel, RA, Rr, with_facets)
    else:
        zone_local = np.full(nv, -1, dtype=np.int64)
        for u in range(nz):
            zone_local[zsel[u]] = u
        zptr, ZA, Zr, Zf = finger_zones(rptr, ridx, by_room, zone_local, deg, RA, Rr, with_facets)
    row_of, code, witness, order, mark, _, cen, suf, visited, region, level, st, counts = (
        finger_state(len(indptr) - 1, nz, W.shape[1], len(Zr))
    )
    status, code, n_rows, _ = grow(
        indptr, indices, data, V, valid, start, r, edge, W, ZA, Zr, Zf, zptr, slack, mode,
        band, code, row_of, 0, witness, order, counts, cen, suf, visited, region, level, mark,
        st, False,
    )  # fmt: skip
    necessary = 0
    if mode != SIMPLE:
        for i in range(n_rows):
            for u in range(nz):
                if code[i, u] == MISSES:
                    necessary += 1
    return status, np.sort(region[: st[0]]), st[2], counts, necessary


@njit(cache=True, nogil=True)
def _game_tableau(C, rho, idx, q, max_pivots, lam, y):  # type: ignore[no-untyped-def]
    """The game restricted to rows ``idx[:q]`` by a dense simplex on its dual, ``max 1'u :
    A'u <= 1, u >= 0`` with ``A = C - rho 1' + shift`` shifted positive (``K`` tableau rows, so
    a pivot costs ``O(K q)``; Dantzig's rule, Bland's after repeated degenerate pivots). Writes
    the row player's strategy to ``y[:q]`` (from ``u``) and the column player's to ``lam`` (from
    the reduced costs of the slacks), neither normalised. False when the pivot budget runs out.
    """
    K = C.shape[1]
    lo_m = np.inf
    for i in range(q):
        t = idx[i]
        for l in range(K):
            x = C[t, l] - rho[t]
            if x < lo_m:
                lo_m = x
    shift = 1.0 - lo_m
    n = q + K
    T = np.empty((K, n), dtype=np.float64)
    for l in range(K):
        for i in range(q):
            t = idx[i]
            T[l, i] = C[t, l] - rho[t] + shift
        for j in range(K):
            T[l, q + j] = 1.0 if j == l else 0.0
    b = np.ones(K, dtype=np.float64)
    d = np.zeros(n, dtype=np.float64)  # reduced costs of the objective 1'u
    d[:q] = 1.0
    basis = np.empty(K, dtype=np.int64)
    for l in range(K):
        basis[l] = q + l
    eps = 1e-12
    bland = False
    degenerate = 0
    done = False
    for _ in range(max_pivots):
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
        ratio = np.inf
        for i in range(K):
            if T[i, e] > 1e-11:
                r = b[i] / T[i, e]
                if r < ratio - 1e-14 or (r <= ratio + 1e-14 and p >= 0 and basis[i] < basis[p]):
                    ratio = r
                    p = i
        if p < 0:  # unbounded: impossible for a positive A; give up
            break
        if ratio <= 1e-14:
            degenerate += 1
            if degenerate > 2 * K:
                bland = True
        piv = T[p, e]
        for j in range(n):
            T[p, j] /= piv
        b[p] /= piv
        for i in range(K):
            if i != p:
                f = T[i, e]
                if f != 0.0:
                    for j in range(n):
                        T[i, j] -= f * T[p, j]
                    b[i] -= f * b[p]
        f = d[e]
        for j in range(n):
            d[j] -= f * T[p, j]
        basis[p] = e
    if not done:
        return False
    for l in range(K):
        x = -d[q + l]
        lam[l] = x if x > 0.0 else 0.0
    y[:q] = 0.0
    for i in range(K):
        if basis[i] < q and b[i] > 0.0:
            y[basis[i]] = b[i]
    return True


@njit(cache=True, nogil=True)
def game_bounds(C, rho, max_pivots, stop_lo=np.inf, stop_hi=-np.inf, lam_best=None, y_best=None):  # type: ignore[no-untyped-def]
    """Certified bounds ``lo <= v <= hi`` on ``v = max_{lambda in simplex} min_t (C lambda - rho)_t``,
    the value of Proposition 1's LP as a matrix game (``v >= 0``: the zone is met).

    By constraint generation: the game on a few rows (each cone edge's worst row and the
    centroid's worst) is solved exactly (:func:`_game_tableau`), and the rows its ``lambda``
    misses most are added until no row lowers the value. Each round gives a strategy for each
    side, and the bounds are *evaluated*, not taken from a tableau: ``lo = min_t (C lambda -
    rho)_t`` over every row is met by the convex combination ``lambda`` itself, and ``hi =
    max_l sum_t y_t (C_tl - rho_t)`` (``y`` on the subset, a mixed strategy over all rows)
    bounds every convex combination (a Farkas certificate when negative). Rounding in the
    simplex can only loosen them, never make them wrong. Returns ``(lo, hi)``; ``(-inf, inf)``
    when the pivot budget runs out. With ``stop_lo`` / ``stop_hi`` it returns as soon as ``lo
    >= stop_lo`` or ``hi < stop_hi`` (both bounds only tighten from round to round, so that
    decision is final). ``lam_best`` (optional, ``K`` entries) gets the convex combination that
    meets ``lo``, and ``y_best`` (optional, ``m`` entries) the mixed strategy over the rows that
    proves ``hi`` (weights summing to 1, at most ``K`` of them nonzero).
    """
    m, K = C.shape
    if m == 0:
        if lam_best is not None:
            lam_best[:] = 1.0 / K
        return 0.0, np.inf
    inset = np.zeros(m, dtype=np.bool_)
    idx = np.empty(m, dtype=np.int64)
    q = 0
    for l in range(K + 1):  # each edge's worst row, and the centroid's
        worst = np.inf
        at = 0
        for t in range(m):
            if l < K:
                x = C[t, l] - rho[t]
            else:
                x = 0.0
                for k in range(K):
                    x += C[t, k]
                x = x / K - rho[t]
            if x < worst:
                worst = x
                at = t
        if not inset[at]:
            inset[at] = True
            idx[q] = at
            q += 1
    lam = np.empty(K, dtype=np.float64)
    y = np.empty(m, dtype=np.float64)
    val = np.empty(m, dtype=np.float64)
    lo = -np.inf
    hi = np.inf
    while True:
        if not _game_tableau(C, rho, idx, q, max_pivots, lam, y):
            return -np.inf, np.inf
        tot = 0.0
        for l in range(K):
            tot += lam[l]
        ytot = 0.0
        for i in range(q):
            ytot += y[i]
        if tot <= 0.0 or ytot <= 0.0:
            return -np.inf, np.inf
        h = -np.inf
        for l in range(K):
            acc = 0.0
            for i in range(q):
                t = idx[i]
                acc += y[i] * (C[t, l] - rho[t])
            h = max(h, acc / ytot)
        if h < hi:
            hi = h
            if y_best is not None:
                y_best[:] = 0.0
                for i in range(q):
                    y_best[idx[i]] = y[i] / ytot
        low = np.inf
        for t in range(m):
            acc = 0.0
            for l in range(K):
                acc += C[t, l] * lam[l]
            val[t] = acc / tot - rho[t]
            low = min(low, val[t])
        if low > lo:
            lo = low
            if lam_best is not None:
                for l in range(K):
                    lam_best[l] = lam[l] / tot
        if lo >= hi - 1e-13 * (1.0 + abs(hi)) or lo >= stop_lo or hi < stop_hi:
            return lo, hi
        # add the K + 1 rows outside the subset that lambda misses most, below hi
        added = 0
        for _ in range(K + 1):
            worst = hi
            at = -1
            for t in range(m):
                if not inset[t] and val[t] < worst:
                    worst = val[t]
                    at = t
            if at < 0:
                break
            inset[at] = True
            idx[q] = at
            q += 1
            added += 1
        if added == 0:
            return lo, hi
