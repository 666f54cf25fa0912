"""Shared zones of overlapping patches (``docs/conventions.md``, "Shared points").

``icrcpp``: icrcpp's rule, checked against the independent slow reference of
``shared_reference.py`` on grasps whose patches overlap, on the three icrcpp models.
``nearest`` (the ``paper`` profile): each new region contains the old every-finger rule's,
members drawn from the gained vertices are certified by the inscribed-ball LP, and a grasp
without overlap is unchanged.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import DATA, reference_vectors, requires_reference
from shared_reference import regions as reference_regions

from icr_opt._shared import fingers_of_owner, nearest_owner
from icr_opt.contact import ContactModel
from icr_opt.conventions import Conventions
from icr_opt.exceptions import InputError
from icr_opt.grasp import surface_wrenches
from icr_opt.regions import compute_regions
from icr_opt.surface import Surface

pytestmark = requires_reference

#: each model's patch vector of the smallest radius
PATCH = {
    v["model"]: v
    for v in sorted(reference_vectors(), key=lambda v: -v["patch_radius"])
    if v["patch_radius"] > 0 and v["inclusion"] == "simple"
}


@cache
def _surface(model: str, profile: str = "icrcpp", shared: str | None = None) -> Surface:
    conv = Conventions.from_profile(profile, shared_zones=shared)
    return Surface.load(DATA / f"{model}.obj", conv)


def _overlap_centres(model: str, case: str) -> list[int]:
    """The vector's centres with finger 2 moved next to finger 1: the vertex farthest from it
    within one patch radius (``edge``: each patch holds the other's centre), or its nearest
    neighbour (``inside``: deep inside finger 1's patch)."""
    v = PATCH[model]
    s = _surface(model)
    c = list(v["centers"])
    d = np.linalg.norm(s.vertices - s.vertices[c[1]], axis=1)
    if case == "edge":
        u = int(np.argmax(np.where(d <= v["patch_radius"], d, -1.0)))
    else:
        d[c[1]] = np.inf
        u = int(np.argmin(d))
        assert d[u] < 0.7 * v["patch_radius"]
    return [c[0], c[1], u, c[3]]


def _run(model: str, centres, profile: str = "icrcpp", shared: str | None = None, **kw):
    v = PATCH[model]
    # the vector's absolute TWS radius is icrcpp's; the paper profile's frame takes alpha
    task = {"tws_radius": v["tws_radius"]} if profile == "icrcpp" else {"alpha": 0.5}
    return compute_regions(
        _surface(model, profile, shared), centres, mu=v["mu"], cone_edges=v["cone_edges"],
        patch_radius=v["patch_radius"], **task, **kw,
    )  # fmt: skip


def _lists(res) -> list[list[int]]:
    return [[int(x) for x in r] for r in res.regions]


def _patches_overlap(res) -> bool:
    P = [set(p.tolist()) for p in res.prototype.patches]
    return bool(P[1] & P[2]) and res.prototype.centers[2] in P[1]


CASES = [
    pytest.param("sphere", "edge", id="sphere-edge"),
    pytest.param("beer_can", "edge", id="beer_can-edge"),
    pytest.param("beer_can", "inside", id="beer_can-inside"),
    pytest.param("RedCup_5k", "edge", id="RedCup_5k-edge", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("model, case", CASES)
def test_icrcpp_rule_matches_the_slow_reference(model, case):
    centres = _overlap_centres(model, case)
    res = _run(model, centres)
    assert _patches_overlap(res)
    assert res.to_json()["conventions"]["shared_zones"] == "icrcpp"
    v = PATCH[model]
    s = _surface(model)
    W = surface_wrenches(s, ContactModel(v["mu"], v["cone_edges"], True))
    want = reference_regions(s, W, centres, v["patch_radius"], v["tws_radius"])
    assert _lists(res) == want


def test_the_rule_decides_something_on_these_grasps():
    """The test above is not vacuous: giving shared zones to every finger shrinks a region."""
    centres = _overlap_centres("beer_can", "edge")
    icrcpp = _lists(_run("beer_can", centres))
    every = _lists(_run("beer_can", centres, shared="every"))
    assert all(set(e) <= set(i) for e, i in zip(every, icrcpp, strict=True))
    assert every != icrcpp


@pytest.mark.parametrize("model", ["sphere", "beer_can", "RedCup_5k"])
def test_nearest_rule_contains_every_finger_rule_and_is_certified(model):
    centres = _overlap_centres(model, "inside")  # within one edge: overlap in the edge metric
    new = _run(model, centres, "paper")
    old = _run(model, centres, "paper", shared="every")
    assert new.to_json()["conventions"]["shared_zones"] == "nearest"
    assert _patches_overlap(new)
    for a, b in zip(old.regions, new.regions, strict=True):
        assert set(a.tolist()) <= set(b.tolist())
    # members drawn from the vertices the rule gained (where a finger gained any) all hold
    gained = [
        np.setdiff1d(b, a) if len(np.setdiff1d(b, a)) else b
        for a, b in zip(old.regions, new.regions, strict=True)
    ]
    rep = dataclasses.replace(new, regions=gained).verify_family(n=12, seed=1)
    assert rep.all_held, rep.as_dict()


@pytest.mark.parametrize("model", sorted(PATCH))
def test_without_overlap_every_rule_gives_the_same_regions(model):
    centres = PATCH[model]["centers"]
    base = _lists(_run(model, centres, shared="every"))
    assert _lists(_run(model, centres)) == PATCH[model]["regions"] == base
    assert _lists(_run(model, centres, shared="nearest")) == base


def test_nearest_owner_takes_the_nearest_centre_and_the_lower_finger_on_ties():
    V = np.array([[0.0, 0, 0], [2.0, 0, 0], [1.0, 0, 0], [1.5, 0, 0], [-1.0, 0, 0]])
    centres = np.array([0, 1])
    # point 2 is in both patches at equal distance, point 3 in both nearer finger 1,
    # point 4 only in finger 1's patch although finger 0's centre is nearer
    member = sp.csr_matrix(np.array([[1, 0, 1, 1, 0], [0, 1, 1, 1, 1]], dtype=bool))
    owner = nearest_owner(V, centres, member, np.array([0, 1, 2, 3, 4]))
    assert owner.tolist() == [0, 1, 0, 1, 1]
    m = fingers_of_owner(owner, 2)
    assert m.indices[m.indptr[0] : m.indptr[1]].tolist() == [0, 2]
    assert m.indices[m.indptr[1] : m.indptr[2]].tolist() == [1, 3, 4]


def test_an_unknown_rule_is_an_input_error():
    with pytest.raises(InputError, match="shared zones"):
        Conventions.from_profile("paper", shared_zones="first")
