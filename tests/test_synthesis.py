"""Prototype synthesis (:func:`icr_opt.prototype`), the safety checks and the task constructors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import icr_opt
from icr_opt.exceptions import HullTooLarge, InputError, TaskNotContained


@pytest.fixture(scope="module")
def ball():
    """A 30 mm icosphere (642 vertices), paper conventions."""
    import trimesh

    from icr_opt.surface import Surface

    return Surface.from_mesh(trimesh.creation.icosphere(3, radius=30.0), "paper", name="ball")


@pytest.fixture(scope="module")
def capsule():
    """A capsule, 642 vertices along z: an object with a preferred grasp direction."""
    import trimesh

    from icr_opt.surface import Surface

    m = trimesh.creation.capsule(height=60.0, radius=15.0, count=[24, 24])
    return Surface.from_mesh(m, "paper", name="capsule")


def test_exported_lazily() -> None:
    import subprocess
    import sys

    code = "import icr_opt, sys; icr_opt.prototype; print('scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"  # loaded on first access
    code = "import icr_opt, sys; print('scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_global_search_force_closure_and_beats_random(capsule) -> None:
    from icr_opt.contact import ContactModel, primitive_wrenches, wrench_matrix
    from icr_opt.hull import compute_wrench_space

    g = icr_opt.prototype(capsule, fingers=4, seed=0, samples=150, starts=2)
    assert g.force_closure and g.inscribed_radius > 0
    assert g.method == "global" and len(set(g.centers.tolist())) == 4
    W = primitive_wrenches(capsule.points, capsule.normals, capsule.lam, ContactModel(1.0, 8))
    # the reported d_I is the grasp's own
    assert compute_wrench_space(wrench_matrix(W, g.centers)[0]).inscribed_radius == pytest.approx(
        g.inscribed_radius, abs=1e-12
    )
    rng = np.random.default_rng(123)
    best = max(
        compute_wrench_space(wrench_matrix(W, rng.choice(capsule.n_vertices, 4, replace=False))[0])
        .inscribed_radius
        for _ in range(100)
    )  # fmt: skip
    assert g.inscribed_radius >= best


@pytest.fixture(scope="module")
def pencil():
    from icr_opt.datasets import load_surface

    return load_surface("builtin:pencil")


def _best_random(surface, fingers: int, n: int, seed: int) -> float:
    """The best d_I of ``n`` random force-closure grasps, vertices drawn uniformly."""
    from icr_opt.contact import ContactModel
    from icr_opt.grasp import surface_wrenches
    from icr_opt.synthesis import signed_radius

    W = surface_wrenches(surface, ContactModel(1.0, 8))
    rng = np.random.default_rng(seed)
    valid = np.flatnonzero(surface.valid)
    best, found = 0.0, 0
    while found < n:
        d = signed_radius(W[rng.choice(valid, fingers, replace=False)].reshape(-1, 6), joggle=True)
        if d > 0:
            best, found = max(best, d), found + 1
    return best


@pytest.mark.parametrize("name, fingers", [("pencil", 3), ("capsule", 4)])
def test_global_search_at_least_random_sampling(request, name: str, fingers: int) -> None:
    # the pencil's best grasps lie on one of its three pairs of opposite hexagon edges, the one
    # lined up with the 8-edge cones; a search that misses it falls below random sampling
    surface = request.getfixturevalue(name)
    best = _best_random(surface, fingers, 200, seed=99)
    for seed in (0, 1):
        assert icr_opt.prototype(surface, fingers=fingers, seed=seed).inscribed_radius >= best


def test_deterministic_by_seed(ball) -> None:
    a = icr_opt.prototype(ball, fingers=3, seed=7, samples=60, starts=1, polish=1)
    b = icr_opt.prototype(ball, fingers=3, seed=7, samples=60, starts=1, polish=1)
    assert a.centers.tolist() == b.centers.tolist()
    assert a.inscribed_radius == b.inscribed_radius
    c = icr_opt.prototype(ball, fingers=3, seed=8, samples=60, starts=1, polish=1)
    assert c.force_closure  # another seed: another search, still a force-closure grasp


def test_near_snaps_and_stays_in_window(ball) -> None:
    from scipy.sparse import csgraph

    from icr_opt.synthesis import snap_points

    near = np.array([[0, 0, 31.0], [0, 0, -29.0], [30.5, 0, 0], [-30, 0.5, 0]])
    idx, dist = snap_points(ball, near)
    assert np.allclose(dist, np.linalg.norm(ball.vertices[idx] - near, axis=1))
    assert np.all(dist < 3.0)
    g = icr_opt.prototype(ball, near=near, window=6.0)
    assert g.method == "near" and g.snapped.tolist() == idx.tolist()
    assert np.allclose(g.snap_distances, dist)
    assert g.force_closure
    geo = csgraph.dijkstra(ball.graph, indices=idx)
    for f, c in enumerate(g.centers):
        assert geo[f, c] <= 6.0 + 1e-9
    # window 0 keeps the snapped vertices
    assert icr_opt.prototype(ball, near=near, window=0.0).centers.tolist() == idx.tolist()


def test_prototype_bad_input(ball) -> None:
    with pytest.raises(InputError, match="fingers"):
        icr_opt.prototype(ball, fingers=1)
    with pytest.raises(InputError, match="near points for 4 fingers"):
        icr_opt.prototype(ball, fingers=4, near=[[0, 0, 30], [0, 0, -30]])
    with pytest.raises(InputError, match="same vertex"):
        icr_opt.prototype(ball, near=[[0, 0, 30], [0, 0, 30.1]])
    with pytest.raises(InputError):
        icr_opt.prototype(ball, near=[[0, 0, np.nan]])
    with pytest.raises(InputError, match="the seed must be >= 0, not -1"):
        icr_opt.prototype(ball, fingers=3, seed=-1)  # numpy's ValueError, an internal error


def test_builtin_synthesis_shares_the_ascent() -> None:
    from icr_opt.objects import BUILTIN, load_builtin, prototype_grasp, synthesize_grasp

    obj = BUILTIN["pencil"]
    c, _ = synthesize_grasp(load_builtin("pencil"), obj.targets, window=obj.window)
    assert c.tolist() == prototype_grasp("pencil").tolist()


def test_parse_points() -> None:
    from icr_opt.synthesis import parse_points

    assert parse_points("1,2,3; 4,5,6;").tolist() == [[1, 2, 3], [4, 5, 6]]
    for bad in ("1,2", "a,b,c", "", "1,2,3,4", "1,2,inf"):
        with pytest.raises(InputError):
            parse_points(bad)


# -- safety ------------------------------------------------------------------------------------


def test_radius_checks(ball) -> None:
    import warnings

    from icr_opt._safety import ScaleHintWarning, check_radius
    from icr_opt.surface import Surface

    with pytest.raises(InputError, match="larger than the object"):
        check_radius(ball, 200.0)
    check_radius(ball, 200.0, force=True)
    metres = Surface.from_mesh(ball.mesh, "paper", scale=0.001)
    with pytest.raises(InputError, match="--scale 1000"):
        check_radius(metres, 3.0)
    with pytest.warns(ScaleHintWarning, match="--scale 1000"):
        check_radius(metres, 3.0, force=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_radius(metres, 0.003)  # a metre-sized radius on a metre mesh: no hint


def test_memory_refusal(ball) -> None:
    from icr_opt._safety import available_memory, check_hull_memory

    assert available_memory() is None or available_memory() > 0
    c = [0, 100, 200, 300]
    with pytest.raises(HullTooLarge, match="memory available"):
        check_hull_memory(ball, c, patch_radius=20.0, n_wrenches=8, available=1000)
    check_hull_memory(ball, c, patch_radius=20.0, n_wrenches=8, available=1000, force=True)
    check_hull_memory(ball, c, patch_radius=20.0, n_wrenches=8, available=1000, max_facets=10)
    est = check_hull_memory(ball, c, patch_radius=0.0, n_wrenches=8, available=10**12)
    assert est.n_wrenches == 32


def test_max_facets_guards_point_contacts(ball) -> None:
    from icr_opt.api import grasp_quality

    with pytest.raises(HullTooLarge, match="max_facets"):
        grasp_quality(ball, [0, 100, 200, 300], cone_edges=200, max_facets=10)


def test_coarse_mesh_warning(ball) -> None:
    from icr_opt._safety import CoarseMeshWarning, check_patch_edges

    with pytest.warns(CoarseMeshWarning, match="longer than the patch radius"):
        assert check_patch_edges(ball, [0, 5], 0.5) == [0, 5]
    assert check_patch_edges(ball, [0, 5], 10.0) == []


# -- tasks -------------------------------------------------------------------------------------


def test_gravity_task_support(ball) -> None:
    from icr_opt.task import GRAVITY, gravity_task

    t = gravity_task(ball, 0.2, (0, 0, -2), grip_force=20.0, force=1.0, torque=30.0)
    # weight 0.2 * 9.81 N down; the grasp pushes up, a fraction of the 20 N grip
    assert t.wrench[:3] == pytest.approx([0, 0, 0.2 * GRAVITY / 20.0])
    assert np.abs(t.wrench[3:]).max() < 1e-9  # the origin is the centre of mass
    assert t.force == pytest.approx(1.0 / 20.0)
    assert t.torque == pytest.approx(30.0 / (20.0 * ball.lam))
    rng = np.random.default_rng(0)
    A = rng.normal(size=(50, 6))
    A /= np.linalg.norm(A, axis=1)[:, None]
    # the support function is the max over the set: compare with sampled members
    u = rng.normal(size=(4000, 3))
    v = rng.normal(size=(4000, 3))
    members = np.hstack(
        [u / np.linalg.norm(u, axis=1)[:, None] * t.force,
         v / np.linalg.norm(v, axis=1)[:, None] * t.torque]
    ) + t.wrench  # fmt: skip
    assert np.all((members @ A.T).max(axis=0) <= t.support(A) + 1e-12)
    assert json.dumps(t.describe())
    with pytest.raises(InputError):
        gravity_task(ball, 0.0, grip_force=10.0)
    with pytest.raises(InputError):
        gravity_task(ball, 1.0, (0, 0, 0), grip_force=10.0)
    with pytest.raises(InputError, match="grip force"):
        gravity_task(ball, 1.0, grip_force=0.0)
    with pytest.raises(TypeError, match="grip_force"):
        gravity_task(ball, 1.0)  # type: ignore[call-arg]  # required: no neutral value
    # the grip force is the task's unit: half the grip, twice the weight against the grasp
    half = gravity_task(ball, 0.2, (0, 0, -2), grip_force=10.0, force=1.0, torque=30.0)
    assert np.allclose(half.wrench, 2 * t.wrench) and half.force == pytest.approx(2 * t.force)


def test_regions_with_gravity_task(ball) -> None:
    from icr_opt.task import gravity_task

    g = icr_opt.prototype(ball, fingers=4, samples=80, starts=1)
    task = gravity_task(ball, 0.05, grip_force=10.0, force=0.1)
    res = icr_opt.compute_regions(ball, g.centers, task=task, soft_mu=0.5)
    doc = res.to_json()
    assert doc["task"]["kind"] == "gravity" and doc["task"]["margin"] >= 0
    assert min(res.sizes) >= 1
    with pytest.raises(TaskNotContained):
        icr_opt.compute_regions(ball, g.centers, task=gravity_task(ball, 5.0, grip_force=1.0))


def test_load_task_formats(tmp_path, ball) -> None:
    from icr_opt.task import load_task

    T = np.vstack([np.eye(6), -np.eye(6)]) * 0.01
    (tmp_path / "v.json").write_text(json.dumps({"wrenches": T.tolist()}))
    (tmp_path / "v.csv").write_text(
        "fx,fy,fz,tx,ty,tz\n" + "\n".join(",".join(map(str, r)) for r in T)
    )
    A = np.vstack([np.eye(6), -np.eye(6)])
    b = np.full(12, 0.01)
    (tmp_path / "h.json").write_text(json.dumps({"A": A.tolist(), "b": b.tolist()}))
    (tmp_path / "h.csv").write_text(
        "# a box\n" + "\n".join(",".join(map(str, [*a, bb])) for a, bb in zip(A, b, strict=True))
    )
    rng = np.random.default_rng(1)
    D = rng.normal(size=(40, 6))
    D /= np.linalg.norm(D, axis=1)[:, None]
    v1, v2 = load_task(tmp_path / "v.json"), load_task(tmp_path / "v.csv")
    assert np.allclose(v1.support(D), v2.support(D))
    h1, h2 = load_task(tmp_path / "h.json"), load_task(tmp_path / "h.csv")
    assert len(h1.wrenches) == 64  # the cube's corners
    assert np.allclose(h1.support(D), h2.support(D))
    assert np.allclose(h1.support(D), 0.01 * np.abs(D).sum(axis=1))
    for name, text in {
        "open.json": json.dumps({"A": A[:7].tolist(), "b": b[:7].tolist()}),
        "empty.json": json.dumps({"A": A.tolist(), "b": (-b).tolist()}),
        "bad.csv": "1,2,3\n",
        "bad.json": "{not json",
        "keys.json": json.dumps({"x": 1}),
    }.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(InputError):
            load_task(tmp_path / name)
    with pytest.raises(InputError, match="not found"):
        load_task(tmp_path / "missing.json")


def test_prototype_refuses_an_absurd_search_before_it_starts(ball) -> None:
    with pytest.raises(icr_opt.InputError, match="samples must be <= 1000000"):
        icr_opt.prototype(ball, samples=10**12)
    with pytest.raises(icr_opt.InputError, match="starts must be <= 100000"):
        icr_opt.prototype(ball, starts=10**6)
