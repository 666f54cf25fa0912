"""The compiled shortcuts of the set-up (issue 6) against the numpy code they replaced.

Each shortcut must give exactly what the code before it gave: the facets' room order
(:func:`icr_opt._kernels.facets_by_room`), the fingers' zone lists
(:func:`icr_opt._kernels.zone_fingers`), and the rank tests (:func:`icr_opt.hull.surely_full_rank`
may only say "full" where both SVD ranks are 6).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from icr_opt._kernels import facets_by_room, zone_fingers
from icr_opt.hull import GRAM_RANK_WRENCHES, affine_rank, linear_rank, surely_full_rank
from icr_opt.zones import compute_search_zones

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True)


def _by_room_numpy(b: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """The numpy order that :func:`facets_by_room` replaced (``Prototype.facets_by_room``)."""
    room = np.maximum(b - rho, 0.0)
    nf = len(room)
    bits = max(int(nf).bit_length(), 1)
    top = float(room.max()) if nf else 0.0
    levels = float(2 ** (62 - bits) - 1)
    q = (room * (levels / top) if top > 0 else np.zeros(nf)).astype(np.int64)
    key = np.sort((q << bits) | np.arange(nf, dtype=np.int64))
    return key & ((1 << bits) - 1)


@SETTINGS
@given(
    st.integers(0, 3000),
    st.integers(0, 2**32 - 1),
    st.sampled_from(["spread", "ties", "zeros", "one"]),
)
def test_room_order_equals_the_numpy_order(nf, seed, kind):
    rng = np.random.default_rng(seed)
    b = rng.uniform(0.5, 2.0, nf)
    rho = rng.uniform(0.0, 1.0, nf)
    if kind == "ties":  # many equal rooms: the facet number breaks the tie
        rho = b - rng.integers(0, 4, nf) * 0.25
    elif kind == "zeros":  # rooms clipped at 0 (a shifted facet past the hull)
        rho = b + rng.uniform(0.0, 1.0, nf)
    elif kind == "one":
        rho = b - 1.0
    got = facets_by_room(b, rho)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, _by_room_numpy(b, rho))


@pytest.mark.parametrize("nf", [4096, 4097, 20000])
def test_room_order_is_the_same_from_either_sort(nf: int) -> None:
    """Past :data:`icr_opt._kernels.NUMPY_SORT_FACETS` facets the keys are sorted by numpy, below
    it in compiled code: the same order either way (the keys are distinct), and the numpy
    reference's; ties included."""
    from icr_opt._kernels import _facets_by_room

    rng = np.random.default_rng(nf)
    b = rng.uniform(0.5, 2.0, nf)
    rho = b - rng.integers(0, 50, nf) * 0.01  # many ties
    got = facets_by_room(b, rho)
    np.testing.assert_array_equal(got, _by_room_numpy(b, rho))
    np.testing.assert_array_equal(got, _facets_by_room(b, rho))


def _zone_fingers_numpy(pts: np.ndarray, patches: list[np.ndarray]) -> list[np.ndarray]:
    """The numpy zone lists that :func:`zone_fingers` replaced (``compute_search_zones``)."""
    n = int(max([pts.max(initial=-1)] + [int(np.max(p, initial=-1)) for p in patches])) + 1
    out = []
    for patch in patches:
        inside = np.zeros(n, dtype=bool)
        inside[np.asarray(patch, dtype=np.int64)] = True
        out.append(np.flatnonzero(inside[pts]))
    return out


@SETTINGS
@given(st.integers(1, 400), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_zone_fingers_equal_the_numpy_lists(n_points, F, seed):
    rng = np.random.default_rng(seed)
    pts = rng.integers(0, n_points, rng.integers(0, 300))  # repeated points: several wrenches
    patches = [
        np.unique(rng.integers(0, n_points + 5, rng.integers(0, 40))) for _ in range(F)
    ]  # overlapping patches, some empty, some beyond every zone's point
    pptr = np.zeros(F + 1, dtype=np.int64)
    pptr[1:] = np.cumsum([len(p) for p in patches])
    pidx = np.concatenate(patches).astype(np.int64)
    indptr, indices = zone_fingers(pts.astype(np.int64), pptr, pidx)
    want = _zone_fingers_numpy(pts, patches)
    for f in range(F):
        np.testing.assert_array_equal(indices[indptr[f] : indptr[f + 1]], want[f])


def test_search_zones_take_patches_or_lists(box_surface):
    """``compute_search_zones`` gives the same fingers from a ``Patches`` object and a list."""
    from icr_opt.grasp import grasp_spaces
    from icr_opt.task import BallTask

    s = box_surface
    I = [int(np.argmax(s.vertices @ d)) for d in np.eye(3)] + [int(np.argmin(s.vertices[:, 0]))]
    g = grasp_spaces(s, I, mu=0.8, cone_edges=6, patch_radius=0.3)
    task = BallTask(1e-3, None)
    a = compute_search_zones(g.gws, task, g.patches)
    b = compute_search_zones(g.gws, task, [g.patches[f] for f in range(len(I))])
    assert a.fingers.shape == b.fingers.shape == (4, len(g.gws.vertices))
    assert (a.fingers != b.fingers).nnz == 0 and a.fingers.nnz > 0


def _sets(seed: int, m: int, kind: str) -> np.ndarray:
    rng = np.random.default_rng(seed)
    W = rng.standard_normal((m, 6))
    if kind == "flat":  # a 5-D linear subspace
        W[:, 5] = W[:, :5] @ rng.standard_normal(5)
    elif kind == "affine-flat":  # a 5-D affine plane off the origin: linear rank 6
        W[:, 5] = 1.0 + W[:, :5] @ rng.standard_normal(5)
    elif kind == "thin":  # full rank, but only just (s_min / s_max about 1e-8)
        W[:, 5] *= 1e-8
    elif kind == "far":  # a small cluster far from the origin
        W = 1e6 + W
    elif kind == "scaled":
        W *= 10.0 ** rng.uniform(-6, 6)
    return W


@SETTINGS
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 80),
    st.sampled_from(["general", "flat", "affine-flat", "thin", "far", "scaled"]),
)
def test_surely_full_rank_only_where_both_svd_ranks_are_six(seed, m, kind):
    W = _sets(seed, m, kind)
    full = surely_full_rank(W)
    if full:
        assert linear_rank(W) == 6 and affine_rank(W) == 6
    if kind == "general" and m >= 12:  # well-conditioned sets take the shortcut
        assert full
    if kind in ("flat", "affine-flat", "thin") or m < 7:
        assert not full


def test_surely_full_rank_leaves_large_sets_to_the_svds():
    W = np.random.default_rng(1).standard_normal((GRAM_RANK_WRENCHES + 1, 6))
    assert not surely_full_rank(W) and linear_rank(W) == 6


@pytest.mark.parametrize("bad", [[0, -1], [0, 10**9], [1.5, 2], [True, False], ["a"], []])
def test_check_indices_still_refuses(box_surface, bad):
    from icr_opt.exceptions import InputError

    with pytest.raises(InputError):
        box_surface.check_indices(bad)


@pytest.mark.parametrize(
    "W",
    [
        np.full((10, 6), np.nan),
        np.vstack([np.eye(6), -np.eye(6), [[np.inf, 0, 0, 0, 0, 0]]]),
        np.zeros((6, 5)),
        np.zeros((2, 7, 6)),
        [["a"] * 6] * 8,
    ],
    ids=["nan", "inf", "rows-of-five", "three-axes", "strings"],
)
def test_wrench_space_refuses_bad_wrenches(W):
    # an icr_opt error, not numpy's LinAlgError from the rank test
    from icr_opt.exceptions import InputError
    from icr_opt.hull import compute_wrench_space

    with pytest.raises(InputError):
        compute_wrench_space(W)


def _keep_valid_numpy(ptr, idx, seeds, valid):
    """The numpy filter that :func:`icr_opt._kernels.keep_valid` replaced in ``patch_lists``."""
    lens = np.diff(ptr)
    keep = valid[idx] | (idx == np.repeat(seeds, lens))
    ptr = np.concatenate([[0], np.cumsum(np.add.reduceat(keep, ptr[:-1]) if len(idx) else lens)])
    return ptr.astype(np.int64), idx[keep]


@SETTINGS
@given(st.integers(1, 300), st.integers(0, 8), st.integers(0, 2**32 - 1))
def test_keep_valid_equals_the_numpy_filter(S, n, seed):
    from icr_opt._kernels import keep_valid

    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, S, n).astype(np.int64)
    rows = [np.unique(np.r_[s, rng.integers(0, S, rng.integers(0, 30))]) for s in seeds]
    ptr = np.zeros(n + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(r) for r in rows])
    idx = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, np.int64)
    valid = rng.random(S) < rng.random()
    got = keep_valid(ptr, idx, seeds, valid)
    want = _keep_valid_numpy(ptr, idx, seeds, valid)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)


def test_patch_graph_arrays_are_cached_only_for_a_surface_graph(box_surface):
    # a Surface's graph (symmetric=True) keeps its int64 copies; any other graph is read
    # afresh, so changing its lengths in place changes the patches
    import scipy.sparse as sp

    from icr_opt.contact import patch_lists

    s = box_surface
    seeds = [0, 1]
    a = patch_lists(s.graph, s.vertices, seeds, 1.2, "edge", s.valid, symmetric=True)
    assert "_csr64" in s.graph.__dict__
    b = patch_lists(s.graph, s.vertices, seeds, 1.2, "edge", s.valid, symmetric=True)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    g = sp.csr_matrix(s.graph, copy=True)
    far = patch_lists(g, s.vertices, seeds, 1.2, "euclidean", s.valid)
    assert "_csr64" not in g.__dict__
    near = patch_lists(g, s.vertices, seeds, 1.2, "edge", s.valid)
    g.data *= 1e3  # every edge far longer: each patch shrinks to its seed
    assert patch_lists(g, s.vertices, seeds, 1.2, "edge", s.valid)[1].tolist() == seeds
    assert len(near[1]) > len(seeds) and len(far[1]) > len(seeds)
