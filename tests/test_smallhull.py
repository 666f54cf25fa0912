"""The compiled Quickhull (:mod:`icr_opt._smallhull`) against qhull: the same hull, or a refusal.

Every accepted hull must be qhull's (the same simplices, equations within 1e-12 of the
coordinates' scale); near-degenerate sets must be refused, never answered wrongly; and the ICRs
grown on either hull must be the same vertex sets.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import reference_surface, reference_vectors, requires_reference
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

import icr_opt.hull as hull_mod
from icr_opt._smallhull import DEGENERATE, FULL, OK, small_hull
from icr_opt.contact import wrench_matrix
from icr_opt.grasp import ContactModel, surface_wrenches
from icr_opt.hull import SMALL_HULL_EPS, compute_wrench_space
from icr_opt.regions import compute_regions


def _facet_map(simp: np.ndarray) -> dict[tuple[int, ...], int]:
    return {tuple(sorted(s)): i for i, s in enumerate(np.asarray(simp).tolist())}


def assert_same_as_qhull(X: np.ndarray, simp: np.ndarray, eq: np.ndarray) -> None:
    h = ConvexHull(X, qhull_options="Q0 Qt")
    ours, theirs = _facet_map(simp), _facet_map(h.simplices)
    assert ours.keys() == theirs.keys()
    idx = [theirs[k] for k in ours]
    scale = float(np.abs(X).max())
    np.testing.assert_allclose(eq, h.equations[idx], rtol=0, atol=1e-12 * max(scale, 1.0))
    np.testing.assert_allclose(np.linalg.norm(eq[:, :6], axis=1), 1.0, rtol=0, atol=1e-14)
    d = eq[:, :6] @ X.T + eq[:, 6:]  # every point on or below every facet
    assert d.max() <= 1e-12 * max(scale, 1.0)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(7, 90), st.integers(0, 2**32 - 1), st.floats(1e-3, 1e3), st.floats(-5, 5))
def test_general_position_sets_are_qhulls_hull(m, seed, scale, shift) -> None:
    """Gaussian points (scaled, shifted): accepted, and the very hull qhull finds."""
    X = np.random.default_rng(seed).standard_normal((m, 6)) * scale + shift * scale
    status, simp, eq = small_hull(X, SMALL_HULL_EPS, 400 * m)
    assert status == OK
    assert_same_as_qhull(X, simp, eq)


def test_interior_points_are_left_out() -> None:
    rng = np.random.default_rng(3)
    outer = rng.standard_normal((20, 6))
    X = np.vstack([outer, 0.01 * rng.standard_normal((30, 6))])  # deep inside
    status, simp, eq = small_hull(X, SMALL_HULL_EPS, 20000)
    assert status == OK
    assert simp.max() < 20
    assert_same_as_qhull(X, simp, eq)


@pytest.mark.parametrize(
    "kind", ["cube", "cross-polytope", "duplicate", "flat", "on-a-facet", "too-few", "zero"]
)
def test_degenerate_sets_are_refused(kind: str) -> None:
    """Non-simplicial facets, repeated or coplanar points and flat sets: DEGENERATE, never a
    wrong hull (qhull then decides, with its merging)."""
    rng = np.random.default_rng(7)
    if kind == "cube":  # every facet holds 32 points
        X = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T.copy()
    elif kind == "cross-polytope":  # simplicial, but the centre's point is on no facet: fine
        X = np.vstack([np.eye(6), -np.eye(6), np.zeros((1, 6))])
    elif kind == "duplicate":
        X = rng.standard_normal((20, 6))
        X = np.vstack([X, X[:3]])
    elif kind == "flat":
        X = np.hstack([rng.standard_normal((20, 5)), np.zeros((20, 1))])
    elif kind == "on-a-facet":  # a point 1e-13 off a facet's plane, inside it
        X = rng.standard_normal((20, 6))
        h = ConvexHull(X)
        j = int(np.argmax(h.equations[:, 6]))
        c = X[h.simplices[j]].mean(axis=0)
        c = c - (h.equations[j, :6] @ c + h.equations[j, 6] + 1e-13) * h.equations[j, :6]
        X = np.vstack([X, c])
    elif kind == "too-few":
        X = rng.standard_normal((6, 6))
    else:
        X = np.zeros((10, 6))
    status, simp, eq = small_hull(np.ascontiguousarray(X), SMALL_HULL_EPS, 20000)
    if kind == "cross-polytope":  # a simplicial hull with an interior point: accepted
        assert status == OK
        assert_same_as_qhull(X, simp, eq)
    else:
        assert status == DEGENERATE
        assert len(simp) == 0


def test_room_runs_out_then_retried() -> None:
    X = np.random.default_rng(5).standard_normal((40, 6))
    assert small_hull(X, SMALL_HULL_EPS, 50)[0] == FULL
    got = hull_mod._certified_hull(X, "Q0")  # retries with more room
    assert got is not None
    assert_same_as_qhull(X, *got)


def test_other_options_and_large_sets_go_to_qhull() -> None:
    X = np.random.default_rng(6).standard_normal((30, 6))
    assert hull_mod._certified_hull(X, "Qt Qx Q12") is None
    big = np.random.default_rng(6).standard_normal((hull_mod.SMALL_HULL_WRENCHES + 1, 6))
    assert hull_mod._certified_hull(big, "Q0") is None


def _wrench_space_both_ways(W: np.ndarray, options: str):
    ours = compute_wrench_space(W, qhull_options=options, small_hull=True)
    theirs = compute_wrench_space(W, qhull_options=options)  # qhull (the default)
    return ours, theirs


def _facet_rows(ws) -> dict[tuple[int, ...], int]:
    fv = ws.facet_vertices
    return {
        tuple(sorted(ws.vertices[fv.indices[fv.indptr[j] : fv.indptr[j + 1]]].tolist())): j
        for j in range(ws.n_facets)
    }


def assert_same_wrench_space(ours, theirs) -> None:
    assert ours.n_simplices == theirs.n_simplices
    assert np.array_equal(ours.vertices, theirs.vertices)
    assert np.array_equal(ours.vertex_degrees(), theirs.vertex_degrees())
    a, b = _facet_rows(ours), _facet_rows(theirs)
    assert a.keys() == b.keys()
    i = [a[k] for k in a]
    j = [b[k] for k in a]
    np.testing.assert_allclose(ours.A[i], theirs.A[j], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.b[i], theirs.b[j], rtol=0, atol=1e-12)
    assert ours.force_closure == theirs.force_closure


@requires_reference
@pytest.mark.parametrize("model", ["RedCup_5k", "beer_can", "sphere"])
def test_reference_point_contact_wrench_spaces(model: str) -> None:
    """The reference prototypes' GWS (28 wrenches, 7 per contact in one plane each): the
    small hull's WrenchSpace is qhull's, facet for facet."""
    v = next(x for x in reference_vectors() if x["model"] == model and x["patch_radius"] == 0)
    s = reference_surface(model)
    W = surface_wrenches(s, ContactModel(v["mu"], v["cone_edges"], True))
    Wm = wrench_matrix(W, np.asarray(v["centers"]))
    assert hull_mod._certified_hull(np.ascontiguousarray(Wm[0]), "Q0") is not None
    assert_same_wrench_space(*_wrench_space_both_ways(Wm[0], "Q0"))


def _random_centres(s, W, rng, fingers: int = 4, tries: int = 200) -> list[int]:
    for _ in range(tries):
        I = rng.choice(np.flatnonzero(s.valid), fingers, replace=False)
        Wm = wrench_matrix(W, I)
        with np.errstate(all="ignore"):
            if compute_wrench_space(*Wm, qhull_options="Q0").force_closure:
                return [int(i) for i in I]
    raise AssertionError("no force-closure grasp drawn")


@requires_reference
@pytest.mark.parametrize("model", ["RedCup_5k", "beer_can", "sphere"])
def test_regions_on_random_prototypes_match_qhull(monkeypatch, model: str) -> None:
    """ICR^0 of random prototypes, simple and exact: the same vertex sets on either hull."""
    v = next(x for x in reference_vectors() if x["model"] == model and x["patch_radius"] == 0)
    s = reference_surface(model)
    W = surface_wrenches(s, ContactModel(v["mu"], v["cone_edges"], True))
    rng = np.random.default_rng(11)
    kw = dict(mu=v["mu"], cone_edges=v["cone_edges"], alpha=0.5)
    sizes = 0
    for fingers in (3, 4, 4, 4, 5, 6):
        I = _random_centres(s, W, rng, fingers)
        for inclusion in ("simple", "exact"):
            ours = compute_regions(s, I, inclusion=inclusion, **kw)
            with monkeypatch.context() as mp:
                mp.setattr(hull_mod, "SMALL_HULL_WRENCHES", -1)
                theirs = compute_regions(s, I, inclusion=inclusion, **kw)
            assert [r.tolist() for r in ours.regions] == [r.tolist() for r in theirs.regions]
            sizes += sum(ours.sizes)
    assert sizes > 100  # regions, not just their centres


@requires_reference
def test_patch_regions_on_random_prototypes_match_qhull(monkeypatch) -> None:
    """Patch ICRs (beer_can, r = 4: 100-300 wrenches, above the size the pipeline hands the
    small hull) on random prototypes, with the small hull allowed on them: the same vertex sets
    as with qhull, and some accepted (the others, flat patches on the can's ends, refused)."""
    v = next(x for x in reference_vectors() if x["model"] == "beer_can" and x["patch_radius"] == 0)
    s = reference_surface("beer_can")
    W = surface_wrenches(s, ContactModel(v["mu"], v["cone_edges"], True))
    rng = np.random.default_rng(12)
    kw = dict(mu=v["mu"], cone_edges=v["cone_edges"], alpha=0.5, patch_radius=4.0)
    accepted = 0
    for _ in range(3):
        I = _random_centres(s, W, rng, 4)
        with monkeypatch.context() as mp:
            mp.setattr(hull_mod, "SMALL_HULL_WRENCHES", 2000)
            ours = compute_regions(s, I, **kw)
            accepted += hull_mod._certified_hull(ours.prototype.gws.W, "Q0") is not None
        with monkeypatch.context() as mp:
            mp.setattr(hull_mod, "SMALL_HULL_WRENCHES", -1)
            theirs = compute_regions(s, I, **kw)
        assert ours.prototype.gws.n_simplices == theirs.prototype.gws.n_simplices
        assert ours.prototype.gws.n_facets == theirs.prototype.gws.n_facets
        assert [r.tolist() for r in ours.regions] == [r.tolist() for r in theirs.regions]
    assert accepted >= 1


@requires_reference
@pytest.mark.filterwarnings("ignore:.*wound inward")
def test_pipeline_uses_the_small_hull_where_it_can(monkeypatch) -> None:
    """icrcpp point contacts (centre wrench) take the small hull; the paper profile's (edge
    wrenches only, non-simplicial facets through each contact's circle) go straight to qhull."""
    calls: list[bool] = []
    real = hull_mod._certified_hull

    def spy(W, options):
        got = real(W, options)
        calls.append(got is not None)
        return got

    monkeypatch.setattr(hull_mod, "_certified_hull", spy)
    v = next(x for x in reference_vectors() if x["model"] == "beer_can" and x["patch_radius"] == 0)
    kw = dict(mu=v["mu"], cone_edges=v["cone_edges"], tws_radius=v["tws_radius"])
    compute_regions(reference_surface("beer_can"), v["centers"], **kw)
    assert calls == [True]
    calls.clear()
    compute_regions(reference_surface("beer_can", "paper"), v["centers"], **kw)
    assert calls == []


def test_unchecked_csr_is_scipys_matrix() -> None:
    """:func:`icr_opt._sparse.csr` gives the matrix scipy's checked constructor gives."""
    import scipy.sparse as sp

    from icr_opt._sparse import csr

    rng = np.random.default_rng(2)
    for dtype in (np.int32, np.int64):
        indptr = np.concatenate([[0], np.cumsum(rng.integers(0, 4, 6))]).astype(dtype)
        indices = rng.integers(0, 9, indptr[-1]).astype(dtype)
        data = np.ones(len(indices), bool)
        ours, theirs = (
            csr(data, indices, indptr, (6, 9)),
            sp.csr_matrix((data, indices, indptr), shape=(6, 9)),
        )
        ours.check_format(full_check=True)
        assert type(ours) is type(theirs) and ours.shape == theirs.shape
        assert np.array_equal(ours.toarray(), theirs.toarray())
        assert np.array_equal(ours.T.tocsr().toarray(), theirs.T.tocsr().toarray())
    mixed = csr(np.ones(2, bool), np.array([0, 1]), np.array([0, 1, 2], np.int32), (2, 2))
    assert np.array_equal(mixed.toarray(), np.eye(2, dtype=bool))  # scipy's path


@pytest.mark.parametrize("kind", ["cube", "cup"])
def test_merged_incidence_is_scipys(kind: str) -> None:
    """The compiled incidences of a hull with merged facets equal scipy's COO -> CSR build
    (the 6-cube: 64 points, every facet 32 of them; the built-in cup's point contacts, L = 8,
    whose cone edges make non-simplicial facets)."""
    import scipy.sparse as sp

    from icr_opt._kernels import coplanar_groups, hull_vertices, normalize_and_hash

    if kind == "cube":
        W = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T.copy()
    else:
        from icr_opt.datasets import load_surface
        from icr_opt.objects import prototype_grasp

        s = load_surface("builtin:cup")
        W = wrench_matrix(surface_wrenches(s, ContactModel(1.0, 8)), prototype_grasp("cup"))[0]
    ws = compute_wrench_space(W, qhull_options="Qx", small_hull=False)
    h = ConvexHull(W, qhull_options="Qx")
    eq, simp = np.ascontiguousarray(h.equations), np.ascontiguousarray(h.simplices)
    hh, clash, _, _ = normalize_and_hash(eq, 1e-9, hull_mod._MIX)
    verts, local, _ = hull_vertices(simp, len(W))
    inverse, ng = coplanar_groups(eq, 1e-9, hh)
    assert clash and ng < len(simp)  # merged
    nf, d = simp.shape
    inc = sp.csr_matrix(
        (np.ones(nf * d, bool), (local, np.repeat(inverse, d))), shape=(len(verts), ng)
    )
    inc.sum_duplicates()
    inc.sort_indices()
    fv = inc.T.tocsr()
    for ours, theirs in ((ws.facet_vertices, fv), (ws.incidence, inc)):
        assert ours.shape == theirs.shape
        assert np.array_equal(ours.indptr, theirs.indptr)
        assert np.array_equal(ours.indices, theirs.indices)
    assert np.array_equal(ws.vertex_degrees(), np.bincount(fv.indices, minlength=len(verts)))
    first = np.full(ng, nf)
    np.minimum.at(first, inverse, np.arange(nf))
    np.testing.assert_array_equal(ws.A, eq[first, :6])


def test_merged_incidence_paths_agree() -> None:
    """Both ways :func:`icr_opt._kernels.merged_incidence` builds the facet -> vertex lists (a
    word of bits per facet up to 64 vertices, marking and sorting past it) give the same
    incidences, on random merges of random simplices (the general path forced by a vertex
    count of 65, whose extra vertex lies on no facet)."""
    from icr_opt._kernels import merged_incidence

    rng = np.random.default_rng(7)
    for trial in range(200):
        nv, d = int(rng.integers(7, 65)), 6
        nf = int(rng.integers(1, 300))
        local = np.concatenate([rng.choice(nv, d, replace=False) for _ in range(nf)])
        raw = rng.integers(0, int(rng.integers(1, nf + 1)), nf)
        _, first_at, inv = np.unique(raw, return_index=True, return_inverse=True)
        rank = np.empty(len(first_at), dtype=np.int64)  # groups in order of first appearance
        rank[np.argsort(first_at, kind="stable")] = np.arange(len(first_at))
        inverse = rank[inv.ravel()]
        ng = len(first_at)
        small = merged_incidence(local.astype(np.int32), inverse, ng, nv, d)
        general = merged_incidence(local.astype(np.int32), inverse, ng, 65, d)
        for k in (0, 1, 2, 4):  # first, fptr, fidx, vidx
            assert np.array_equal(small[k], general[k]), (trial, k)
        assert np.array_equal(small[3], general[3][: nv + 1])  # vptr
        assert np.array_equal(small[5], general[5][:nv])  # degrees
        assert general[5][nv] == 0
