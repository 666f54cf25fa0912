"""Quality LPs against the hull: epsilon, Chebyshev ball, force closure, H-rep cross-check."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import face_center_index, reference_surface, requires_reference

from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
from icr_opt.hull import compute_wrench_space
from icr_opt.quality import (
    crosscheck_hull,
    force_closure_lp,
    inscribed_ball,
    ray_epsilon_bound,
)

MODELS = ["sphere", "beer_can", "RedCup_5k"]


def _accepted_lp_backends():
    from test_backends import TOLERANCES

    from icr_opt.backends import available

    return [b for b in available("lp") if TOLERANCES.get(b, {}).get("obj", 1.0) <= 1e-7]


def random_fc_grasps(n_total=200, seed=7):
    """Random 4-finger point grasps on the reference models (mu 0.8, L 6), force closure only."""
    rng = np.random.default_rng(seed)
    out = []
    per = -(-n_total // len(MODELS))
    for model in MODELS:
        s = reference_surface(model)
        W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(0.8, 6, True))
        got = 0
        while got < per:
            ws = compute_wrench_space(*wrench_matrix(W, rng.choice(s.n_vertices, 4, replace=False)))
            if ws.force_closure:
                out.append(ws)
                got += 1
    return out[:n_total]


@requires_reference
@pytest.mark.parametrize("backend", _accepted_lp_backends())
def test_lp_epsilon_equals_hull_epsilon(backend):
    grasps = random_fc_grasps()
    assert len(grasps) == 200
    for ws in grasps:
        ball = inscribed_ball(ws, backend)
        assert abs(ball.epsilon - ws.inscribed_radius) <= 1e-7
        assert ball.chebyshev_radius >= ball.epsilon - 1e-7
        assert np.all(ws.A @ ball.chebyshev_center + ball.chebyshev_radius <= ws.b + 1e-6)


@requires_reference
def test_hrep_crosscheck_passes_on_random_grasps():
    for ws in random_fc_grasps()[::4]:
        rep = crosscheck_hull(ws, "highs", max_facets=40, max_vertices=28, n_directions=20)
        assert rep.ok, rep.as_dict()


@requires_reference
def test_crosscheck_detects_a_wrong_facet():
    ws = random_fc_grasps(3)[0]
    ws.b = ws.b.copy()
    ws.b[0] += 1e-3
    rep = crosscheck_hull(ws, "highs", max_facets=10**6, n_directions=5)
    assert not rep.ok and rep.support >= 1e-3 - 1e-12


def test_force_closure_lp_and_rank(box_surface):
    s = box_surface
    W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(0.5, 8))
    six = [face_center_index(s, a, g) for a in range(3) for g in (-1.0, 1.0)]
    two = six[:2]
    assert force_closure_lp(wrench_matrix(W, six)[0]).force_closure
    fc2 = force_closure_lp(wrench_matrix(W, two)[0])
    assert fc2.rank == 5 and not fc2.force_closure


def test_ray_bound_is_an_upper_bound(box_surface):
    s = box_surface
    W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(0.5, 8))
    idx = [face_center_index(s, a, g) for a in range(3) for g in (-1.0, 1.0)]
    ws = compute_wrench_space(*wrench_matrix(W, idx))
    assert ray_epsilon_bound(ws.W, 64) >= ws.inscribed_radius - 1e-9


def test_flat_wrench_space_has_quality_zero(box_surface):
    s = box_surface
    W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(0.5, 8))
    ws = compute_wrench_space(*wrench_matrix(W, [face_center_index(s, 0, 1.0)]))
    assert ws.flat and inscribed_ball(ws).epsilon == 0.0
