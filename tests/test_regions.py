"""Algorithm 1 and the inclusion tests: nesting, invariances, families, parallel = serial."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import reference_surface, reference_vectors, requires_reference
from hypothesis import given, settings
from hypothesis import strategies as st

from icr_opt.exceptions import InputError, NotForceClosure, TaskNotContained
from icr_opt.inclusion import simple_fill
from icr_opt.regions import build_prototype, compute_regions

pytestmark = requires_reference

POINT = {
    v["model"]: v
    for v in reference_vectors()
    if v["patch_radius"] == 0 and v["inclusion"] == "simple"
}


def _regions(model, **kw):
    v = POINT[model]
    args = dict(mu=v["mu"], cone_edges=v["cone_edges"], tws_radius=v["tws_radius"])
    args.update(kw)
    return compute_regions(reference_surface(model), v["centers"], **args)


def _subset(a, b):
    return all(set(x.tolist()) <= set(y.tolist()) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("model", sorted(POINT))
def test_inclusion_tests_nest_point_contacts(model):
    simple = _regions(model, inclusion="simple").regions
    exact = _regions(model, inclusion="exact").regions
    patch = _regions(model, inclusion="exact-patch").regions
    coulomb = _regions(model, inclusion="coulomb").regions
    assert _subset(simple, exact)
    assert _subset(exact, patch) and _subset(exact, coulomb)
    # with r = 0 the patch is the point: exact-patch is exact
    assert [r.tolist() for r in patch] == [r.tolist() for r in exact]
    # the circle is strictly larger than the hexagon: coulomb finds more somewhere
    assert sum(map(len, coulomb)) >= sum(map(len, exact))


def test_inclusion_tests_nest_with_patches():
    v = POINT["RedCup_5k"]
    kw = dict(patch_radius=0.004)
    simple = _regions("RedCup_5k", inclusion="simple", **kw).regions
    exact = _regions("RedCup_5k", inclusion="exact", **kw).regions
    patch = _regions("RedCup_5k", inclusion="exact-patch", **kw).regions
    assert _subset(simple, exact) and _subset(exact, patch)
    assert v["centers"] == [
        int(r[np.searchsorted(r, c)]) for r, c in zip(simple, v["centers"], strict=True)
    ]


@pytest.mark.parametrize("model", sorted(POINT))
def test_patch_radius_zero_equals_point_contact(model):
    a = _regions(model, patch_radius=0.0).regions
    assert [r.tolist() for r in a] == POINT[model]["regions"]


def test_parallel_equals_serial():
    a = _regions("beer_can", inclusion="exact", parallel=True).regions
    b = _regions("beer_can", inclusion="exact", parallel=False).regions
    assert [r.tolist() for r in a] == [r.tolist() for r in b]


def test_regions_contain_centres_and_are_connected():
    res = _regions("sphere")
    s = reference_surface("sphere")
    from scipy.sparse.csgraph import connected_components

    for c, r in zip(res.centers, res.regions, strict=True):
        assert c in r and np.all(np.diff(r) > 0)
        sub = s.graph[r][:, r]
        assert connected_components(sub, directed=False)[0] == 1


FAMILY_CASES = [("sphere", "simple"), ("beer_can", "simple"), ("RedCup_5k", "simple"),
                ("sphere", "exact"), ("beer_can", "exact"), ("RedCup_5k", "exact")]  # fmt: skip


@pytest.mark.parametrize(("model", "inclusion"), FAMILY_CASES)
def test_every_family_member_holds_the_task(model, inclusion):
    res = _regions(model, inclusion=inclusion)
    rep = res.verify_family(200, seed=1)
    assert rep.n == 200 and rep.all_held, rep.min_margin
    assert rep.min_margin >= -1e-9


PATCH_VECTORS = [v for v in reference_vectors() if v["patch_radius"] > 0]


@pytest.mark.parametrize("v", PATCH_VECTORS, ids=lambda v: f"{v['model']}-r{v['patch_radius']}")
def test_every_family_member_holds_the_task_with_patches(v):
    res = compute_regions(
        reference_surface(v["model"]), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=v["patch_radius"], tws_radius=v["tws_radius"],
    )  # fmt: skip
    rep = res.verify_family(200, seed=3)
    assert rep.n == 200 and rep.all_held, (rep.min_margin, rep.as_dict())
    assert rep.min_margin >= 0


def test_staged_family_certificate_is_a_lower_bound_of_the_full_one():
    # a stage hulls a subset of the member's wrenches, so its margin can only be smaller
    v = next(v for v in PATCH_VECTORS if v["model"] == "beer_can" and v["patch_radius"] == 5.0)
    res = compute_regions(
        reference_surface("beer_can"), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=5.0, tws_radius=v["tws_radius"],
    )  # fmt: skip
    staged = res.verify_family(12, seed=4)
    full = res.verify_family(12, seed=4, full=True)
    assert np.array_equal(staged.members, full.members)
    assert set(full.stages.tolist()) == {3}
    assert np.all(staged.margins <= full.margins + 1e-9)
    assert full.all_held


@given(st.floats(0.15, 0.9), st.floats(0.15, 0.9))
@settings(max_examples=5, deadline=None)
def test_larger_task_gives_smaller_regions(a1, a2):
    lo, hi = sorted((a1, a2))
    v = POINT["sphere"]
    kw = dict(mu=v["mu"], cone_edges=v["cone_edges"])
    s = reference_surface("sphere")
    big = compute_regions(s, v["centers"], alpha=lo, **kw).regions
    small = compute_regions(s, v["centers"], alpha=hi, **kw).regions
    assert _subset(small, big)


@given(st.permutations(range(4)))
@settings(max_examples=4, deadline=None)
def test_finger_order_does_not_matter(perm):
    v = POINT["RedCup_5k"]
    base = _regions("RedCup_5k").regions
    s = reference_surface("RedCup_5k")
    centers = [v["centers"][i] for i in perm]
    res = compute_regions(
        s, centers, mu=v["mu"], cone_edges=v["cone_edges"], tws_radius=v["tws_radius"]
    )
    assert [res.regions[k].tolist() for k in range(4)] == [base[i].tolist() for i in perm]


def test_simple_fill_matches_a_direct_check():
    p = build_prototype(reference_surface("beer_can"), POINT["beer_can"]["centers"], mu=0.8,
                        cone_edges=6, tws_radius=POINT["beer_can"]["tws_radius"])  # fmt: skip
    zs = np.arange(p.zones.n_zones)
    pts = np.arange(0, p.surface.n_vertices, 37)
    got = simple_fill(p.W[pts], p.zones, zs)
    for b, s in enumerate(pts):
        for z in zs:
            Az, rz = p.zones.constraints(int(z))
            want = bool(np.any(np.all(Az @ p.W[s].T - rz[:, None] >= 0, axis=0)))
            assert got[b, z] == want


def test_prototype_errors():
    s = reference_surface("sphere")
    v = POINT["sphere"]
    with pytest.raises(InputError):
        build_prototype(s, [227, 227, 972, 1119], tws_radius=0.01)
    with pytest.raises(NotForceClosure):
        build_prototype(s, [227, 274], tws_radius=0.01)
    with pytest.raises(TaskNotContained, match="by"):
        build_prototype(s, v["centers"], mu=0.8, cone_edges=6, tws_radius=10.0)
    with pytest.raises(InputError):
        build_prototype(s, v["centers"], alpha=1.5)
    with pytest.raises(InputError):
        compute_regions(s, v["centers"], alpha=0.3, inclusion="nope")
