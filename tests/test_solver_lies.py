"""Solvers that lie: no answer is taken on trust.

A wrapper turns every backend family's real answers into a kind of lie (``optimal`` with a
missing, NaN, wrongly sized or infeasible ``x``, a NaN objective, ``infeasible`` on a feasible
problem, a raise). Region growth runs on the RedCup_5k ``exact`` point contacts with every LP
sent to the backend (``certify=False``): the regions never grow past the honest run's, and the
statistics say what happened. The quality LPs raise a ``SolverError`` naming the backend.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

import numpy as np
import pytest
from conftest import reference_surface, reference_vectors, requires_reference

from icr_opt.backends import available
from icr_opt.exceptions import SolverError
from icr_opt.regions import compute_regions

pytestmark = requires_reference

#: one backend of every family (the direct ones, cvxpy, qpsolvers) and its module
FAMILIES = {
    "highs": "highs_",
    "clarabel": "clarabel_",
    "daqp": "daqp_",
    "cvxpy:CLARABEL": "cvxpy_",
    "qpsolvers:highs": "qpsolvers_",
}
BACKENDS = [b for b in FAMILIES if b in available("lp")]


def _lie(kind: str, sol: Any) -> Any:
    if kind == "raises":
        raise RuntimeError("solver crashed (simulated)")
    if kind == "infeasible":
        return dataclasses.replace(sol, status="infeasible", x=None, objective=float("nan"))
    if sol.status != "optimal":
        return sol
    x = np.asarray(sol.x, dtype=float)
    if kind == "no_x":
        return dataclasses.replace(sol, x=None)
    if kind == "nan_x":
        return dataclasses.replace(sol, x=np.full_like(x, np.nan))
    if kind == "short_x":
        return dataclasses.replace(sol, x=x[:-1])
    if kind == "bad_x":  # off the simplex: the combined wrench is not a convex combination
        return dataclasses.replace(sol, x=np.zeros_like(x))
    if kind == "nan_objective":
        return dataclasses.replace(sol, objective=float("nan"))
    raise AssertionError(kind)


def _lying(monkeypatch: pytest.MonkeyPatch, backend: str, kind: str) -> None:
    mod = importlib.import_module(f"icr_opt.backends.{FAMILIES[backend]}")
    for name in ("solve_lp", "solve_inclusion"):  # DAQP's direct call too
        real = getattr(mod, name, None)
        if real is not None:
            monkeypatch.setattr(mod, name, lambda *a, _real=real, **k: _lie(kind, _real(*a, **k)))


def _vector(inclusion: str) -> dict:
    return next(
        v
        for v in reference_vectors()
        if v["model"] == "RedCup_5k" and v["patch_radius"] == 0 and v["inclusion"] == inclusion
    )


def _grow(backend: str, **kw: Any):
    v = _vector("exact")
    return compute_regions(
        reference_surface("RedCup_5k"), v["centers"], mu=v["mu"], cone_edges=v["cone_edges"],
        tws_radius=v["tws_radius"], inclusion="exact", solver=backend, certify=False,
        parallel=False, **kw,
    )  # fmt: skip


def _total(res, key: str) -> int:
    return sum(getattr(s, key) for s in res.stats)


LIES = ["no_x", "nan_x", "short_x", "bad_x", "nan_objective", "infeasible", "raises"]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("backend", BACKENDS)
def test_lies_never_grow_a_region_and_are_reported(monkeypatch, backend):
    honest = _grow(backend)
    assert [r.tolist() for r in honest.regions] == _vector("exact")["regions"]
    assert _total(honest, "rejected") == 0
    honest_feasible = _total(honest, "feasible")
    assert honest_feasible > 0
    for kind in LIES:
        with monkeypatch.context() as m:
            _lying(m, backend, kind)
            res = _grow(backend)
        for got, want in zip(res.regions, honest.regions, strict=True):
            assert set(got.tolist()) <= set(want.tolist()), (backend, kind)
        solved = _total(res, "solved")
        assert _total(res, "feasible") == 0, (backend, kind)  # no lie was believed
        if kind in ("no_x", "nan_x", "short_x", "bad_x", "nan_objective"):
            assert _total(res, "rejected") >= honest_feasible, (backend, kind)
            assert _total(res, "unsolved") >= honest_feasible
        elif kind == "infeasible":
            # every answer reads infeasible; a Farkas vector confirms only the true ones
            assert _total(res, "infeasible_trusted") >= honest_feasible
            assert _total(res, "infeasible_farkas") <= solved - honest_feasible
        else:
            assert _total(res, "unsolved") == solved
        assert res.to_json()["inclusion_stats"][0].keys() >= {"rejected", "infeasible_farkas"}


def test_a_lie_is_retried_on_the_fallback_and_then_gives_the_honest_regions(monkeypatch):
    _lying(monkeypatch, "highs", "bad_x")
    res = _grow("highs", fallback_solver="clarabel")
    assert [r.tolist() for r in res.regions] == _vector("exact")["regions"]
    assert _total(res, "rejected") > 0 and _total(res, "fallback") == _total(res, "rejected")
    assert _total(res, "unsolved") == 0


def test_honest_infeasible_answers_are_confirmed_by_farkas_vectors():
    res = _grow("highs")
    infeasible = _total(res, "infeasible_farkas") + _total(res, "infeasible_trusted")
    assert infeasible == _total(res, "solved") - _total(res, "feasible") > 0
    assert _total(res, "infeasible_farkas") > 0


@pytest.mark.parametrize("kind", ["no_x", "nan_x", "short_x", "bad_x", "nan_objective"])
def test_quality_lps_raise_a_solver_error_naming_the_backend(monkeypatch, kind):
    from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
    from icr_opt.hull import compute_wrench_space
    from icr_opt.quality import force_closure_lp, inscribed_ball, ray_distances_lp

    s = reference_surface("RedCup_5k")
    W = primitive_wrenches(s.points, s.normals, s.lam, ContactModel(0.8, 6, True))
    Wg = wrench_matrix(W, _vector("exact")["centers"])[0]
    ws = compute_wrench_space(Wg)
    _lying(monkeypatch, "highs", kind)
    with pytest.raises(SolverError, match="highs"):
        inscribed_ball(ws, "highs")
    with pytest.raises(SolverError, match="highs"):
        force_closure_lp(Wg, "highs")
    with pytest.raises(SolverError, match="highs"):
        ray_distances_lp(Wg, np.eye(6)[:1], "highs")


@pytest.mark.parametrize("kind", ["bad_x", "nan_x", "infeasible"])
def test_coulomb_socp_lies_never_grow_a_region(monkeypatch, kind):
    """The SOCP answers get the same check, on the cone and their own constraints."""
    v = _vector("exact")

    def run():
        return compute_regions(
            reference_surface("RedCup_5k"), v["centers"], mu=v["mu"],
            cone_edges=v["cone_edges"], tws_radius=v["tws_radius"], inclusion="coulomb",
            solver="clarabel", parallel=False,
        )  # fmt: skip

    honest = run()
    assert _total(honest, "rejected") == 0
    mod = importlib.import_module("icr_opt.backends.clarabel_")
    real = mod.solve_socp
    monkeypatch.setattr(mod, "solve_socp", lambda *a, **k: _lie(kind, real(*a, **k)))
    res = run()
    for got, want in zip(res.regions, honest.regions, strict=True):
        assert set(got.tolist()) <= set(want.tolist())
    socps = honest.to_json()["inclusion_stats"]
    if sum(s["by_status"].get("optimal", 0) for s in socps) and kind != "infeasible":
        assert _total(res, "rejected") > 0
