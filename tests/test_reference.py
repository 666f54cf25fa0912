"""Every icrcpp reference vector, reproduced exactly as vertex sets (``--conventions icrcpp``)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import reference_surface, reference_vectors, requires_reference, vector_id

from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
from icr_opt.hull import compute_wrench_space
from icr_opt.regions import compute_regions

pytestmark = requires_reference

VECTORS = reference_vectors()


def _run(v, **kw):
    return compute_regions(
        reference_surface(v["model"]),
        v["centers"],
        mu=v["mu"],
        cone_edges=v["cone_edges"],
        patch_radius=v["patch_radius"],
        tws_radius=v["tws_radius"],
        inclusion=v["inclusion"],
        **kw,
    )


@pytest.mark.parametrize(
    "v",
    [
        pytest.param(
            v, id=vector_id(v), marks=[pytest.mark.slow] if v["patch_radius"] >= 10 else []
        )
        for v in VECTORS
    ],
)
def test_reference_regions_exact(v):
    res = _run(v)
    for f, (got, want) in enumerate(zip(res.regions, v["regions"], strict=True)):
        got = [int(x) for x in got]
        extra, missing = sorted(set(got) - set(want)), sorted(set(want) - set(got))
        assert got == want, f"finger {f}: extra {extra[:10]}, missing {missing[:10]}"
    if "facets" in v:  # qhull versions may differ by a few simplices without changing a region
        assert abs(res.prototype.gws.n_simplices - v["facets"]) <= max(5, 1e-3 * v["facets"])


@pytest.mark.parametrize("model", sorted({v["model"] for v in VECTORS}))
def test_prototype_inscribed_radius(model):
    for v in VECTORS:
        if v["model"] != model or "prototype_inscribed_radius" not in v:
            continue
        s = reference_surface(model)
        W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(0.8, 6, True))
        d = compute_wrench_space(*wrench_matrix(W, v["centers"])).inscribed_radius
        assert d == pytest.approx(v["prototype_inscribed_radius"], rel=1e-5)


def _exact_lp_backends():
    from test_backends import TOLERANCES

    from icr_opt.backends import available

    return [b for b in available("lp") if TOLERANCES.get(b, {}).get("obj", 1.0) <= 1e-7]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("backend", _exact_lp_backends())
def test_exact_same_on_every_accepted_backend(backend):
    for v in VECTORS:
        if v["inclusion"] != "exact" or v["model"] != "RedCup_5k":
            continue
        res = _run(v, solver=backend, certify=False)  # every LP on the backend
        assert [r.tolist() for r in res.regions] == v["regions"], backend
        from test_backends import KNOWN_FAILURES

        if (backend, "lp_infeasible") not in KNOWN_FAILURES:  # qpsolvers cannot say infeasible
            assert sum(s.unsolved for s in res.stats) == 0
        assert sum(s.solved for s in res.stats) > 0  # the LP was really exercised


def test_vectors_cover_the_cases():
    kinds = {(v["patch_radius"] > 0, v["inclusion"]) for v in VECTORS}
    assert {(False, "simple"), (True, "simple"), (False, "exact")} <= kinds
    assert np.all([len(v["regions"]) == len(v["centers"]) for v in VECTORS])
