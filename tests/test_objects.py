"""Built-in objects: closed millimetre meshes and force-closure prototype grasps."""

from __future__ import annotations

import numpy as np
import pytest

from icr_opt.contact import compute_patches
from icr_opt.exceptions import InputError
from icr_opt.objects import (
    BUILTIN,
    grasp_quality,
    list_objects,
    load_builtin,
    make_cup,
    make_pencil,
    prototype_grasp,
    synthesize_grasp,
)
from icr_opt.surface import Surface

NAMES = sorted(BUILTIN)


def test_registry_names() -> None:
    assert NAMES == ["cup", "pencil"]


@pytest.mark.parametrize("name", NAMES)
def test_closed_outward_mesh(name: str) -> None:
    m = load_builtin(name)
    assert m.is_watertight
    assert m.is_winding_consistent
    assert m.volume > 0  # outward winding
    assert len(m.vertices) == len(np.unique(m.vertices, axis=0))  # no duplicated vertices
    assert np.degrees(m.face_angles.min()) > 10.0  # no slivers


@pytest.mark.parametrize("name", NAMES)
def test_surface_normals_point_inward(name: str) -> None:
    m = load_builtin(name)
    S = Surface.from_mesh(m, "paper")
    assert S.valid.all()
    # at every vertex on the outermost radius the inward normal points towards the axis
    rad = np.hypot(S.vertices[:, 0], S.vertices[:, 1])
    outer = np.abs(rad - rad[np.abs(S.vertices[:, 1]) > 0].max()) < 1e-6
    radial = np.column_stack([S.vertices[:, :2], np.zeros(len(rad))])
    assert outer.sum() > 0
    assert (np.einsum("ij,ij->i", S.normals[outer], radial[outer]) < 0).all()


def test_cup_size_mm() -> None:
    m = load_builtin("cup")
    lo, hi = m.bounds
    assert 75 < hi[2] - lo[2] < 90  # height
    assert 75 < hi[1] - lo[1] < 90  # body diameter (the handle is on +x)
    assert 55 < hi[0] < 75  # the handle sticks out 15-35 mm
    assert 2000 <= len(m.vertices) <= 6500
    e = m.edges_unique_length
    assert 2.0 < np.median(e) < 4.0
    assert np.percentile(e, 1) > 1.5 and e.max() < 5.0
    assert m.euler_number == 0  # one handle: genus 1


def test_pencil_size_mm() -> None:
    m = load_builtin("pencil")
    lo, hi = m.bounds
    assert 120 <= hi[2] - lo[2] <= 150
    assert np.isclose(hi[1] - lo[1], 7.0)  # across flats
    assert np.isclose(hi[0] - lo[0], 7.0 / np.cos(np.pi / 6))  # across corners
    assert m.euler_number == 2
    e = m.edges_unique_length
    body = np.all(
        (m.vertices[m.edges_unique][:, :, 2] > 1) & (m.vertices[m.edges_unique][:, :, 2] < 119),
        axis=1,
    )
    assert 1.0 <= e[body].min() and e[body].max() <= 2.0


@pytest.mark.parametrize("name", NAMES)
def test_prototype_force_closure(name: str) -> None:
    obj = BUILTIN[name]
    c = prototype_grasp(name)
    assert c.dtype == np.int64
    assert len(c) == len(obj.targets) and len(set(c.tolist())) == len(c)
    ws = grasp_quality(load_builtin(name), c, mu=1.0, L=8)
    assert ws.force_closure
    assert ws.inscribed_radius > 1e-3


@pytest.mark.parametrize("name", NAMES)
def test_prototype_near_targets(name: str) -> None:
    obj = BUILTIN[name]
    V = load_builtin(name).vertices
    for s, t in zip(prototype_grasp(name), obj.targets, strict=True):
        assert np.linalg.norm(V[s] - t.point()) <= obj.window + 2.0


@pytest.mark.parametrize("name", NAMES)
def test_deterministic(name: str) -> None:
    a, b = load_builtin(name), load_builtin(name)
    assert a is not b
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    fresh = {"cup": make_cup, "pencil": make_pencil}[name]()
    assert np.array_equal(fresh.vertices, a.vertices) and np.array_equal(fresh.faces, a.faces)
    assert np.array_equal(prototype_grasp(name), prototype_grasp(name))
    obj = BUILTIN[name]
    again, _ = synthesize_grasp(fresh, obj.targets, window=obj.window)
    assert np.array_equal(again, prototype_grasp(name))


def test_load_builtin_returns_a_copy() -> None:
    m = load_builtin("cup")
    m.vertices[0] = [1e3, 1e3, 1e3]
    assert not np.allclose(load_builtin("cup").vertices[0], 1e3)
    c = prototype_grasp("cup")
    c[0] = -1
    assert prototype_grasp("cup")[0] >= 0


@pytest.mark.parametrize("fn", [load_builtin, prototype_grasp])
def test_unknown_name(fn) -> None:
    with pytest.raises(InputError, match="cup, pencil"):
        fn("teapot")


def test_list_objects() -> None:
    infos = {i.name: i for i in list_objects()}
    assert set(infos) == set(NAMES)
    cup, pencil = infos["cup"], infos["pencil"]
    assert cup.units == pencil.units == "mm"
    assert cup.n_vertices == len(load_builtin("cup").vertices)
    assert cup.prototype == tuple(prototype_grasp("cup").tolist())
    assert cup.fingers == ("thumb", "index", "middle", "ring")
    assert pencil.fingers == ("thumb", "index", "middle")
    assert cup.defaults["mu"] == 1.0 and cup.defaults["alpha"] == 0.56 and cup.defaults["r"] == 6.0
    assert pencil.defaults["r"] == 3.0


@pytest.mark.parametrize("name", NAMES)
def test_default_patch_covers_several_vertices(name: str) -> None:
    m = load_builtin(name)
    S = Surface.from_mesh(m, "paper")
    r = BUILTIN[name].defaults["r"]
    P = compute_patches(S.graph, S.vertices, prototype_grasp(name), r)
    assert (P.sizes >= 7).all()


def test_pencil_patch_wraps_around_a_hex_edge() -> None:
    m = load_builtin("pencil")
    S = Surface.from_mesh(m, "paper")
    # a vertex on the corner line at azimuth 0, halfway along the body
    s = int(np.argmin(np.linalg.norm(S.vertices - [7.0 / np.sqrt(3), 0.0, 60.0], axis=1)))
    patch = compute_patches(S.graph, S.vertices, [s], 3.0)[0]
    n = S.normals[patch]
    assert (n[:, 1] > 0.4).any() and (n[:, 1] < -0.4).any()  # both faces meeting at the edge
