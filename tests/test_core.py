"""Surfaces, contact models, patches and wrench spaces: analytic cases and contract details."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import trimesh
from conftest import face_center_index, reference_surface, requires_reference
from hypothesis import given, settings
from hypothesis import strategies as st

from icr_opt.contact import (
    ContactModel,
    compute_patches,
    cone_edges,
    normal_rotations,
    primitive_wrenches,
    wrench_matrix,
)
from icr_opt.conventions import Conventions
from icr_opt.exceptions import InputError, MeshError
from icr_opt.hull import compute_wrench_space
from icr_opt.surface import Surface, UndefinedNormalsWarning


def _gws(surface, idx, mu=0.5, L=8, center=False):
    W = primitive_wrenches(
        surface.points, surface.normals, surface.lam, ContactModel(mu, L, center)
    )
    return compute_wrench_space(*wrench_matrix(W, idx))


def test_box_face_centres_force_closure(box_surface):
    idx = [face_center_index(box_surface, a, s) for a in range(3) for s in (-1.0, 1.0)]
    ws = _gws(box_surface, idx)
    assert ws.force_closure and ws.rank == 6 and ws.inscribed_radius > 0


def test_antipodal_pair_rank5_not_force_closure(box_surface):
    idx = [face_center_index(box_surface, 0, -1.0), face_center_index(box_surface, 0, 1.0)]
    ws = _gws(box_surface, idx)  # no QhullError
    assert ws.rank == 5 and ws.flat and not ws.force_closure and ws.inscribed_radius == 0.0


def test_contacts_on_one_face_not_force_closure(box_surface):
    pts = box_surface.points
    on_face = np.flatnonzero(np.isclose(pts[:, 2], 1.0) & (np.abs(pts[:, :2]).max(1) < 0.99))
    ws = _gws(box_surface, on_face[:6])
    assert not ws.force_closure and ws.inscribed_radius == 0.0


def test_inward_normals_point_inside(box_surface):
    # paper profile: minus trimesh's area-weighted normals; on a box face centre, -outward
    i = face_center_index(box_surface, 2, 1.0)
    assert np.allclose(box_surface.normals[i], [0, 0, -1])


@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(0.1, 2.0), st.integers(3, 12))
@settings(max_examples=60, deadline=None)
def test_cone_edges_unit_and_angle(v, mu, L):
    n = np.asarray(v, float)
    if np.linalg.norm(n) < 1e-3:
        n = np.array([0.0, 0.0, 1.0])
    n = n / np.linalg.norm(n)
    R = normal_rotations(n[None])[0]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1)
    # the contract takes R = I below an angle of 1e-10 rad (and diag(1, -1, -1) within it of
    # pi), so R e_z may miss n by up to that angle there
    assert np.allclose(R @ [0, 0, 1], n, atol=1.01e-10)
    f = cone_edges(n[None], mu, L)[0]
    assert np.allclose(np.linalg.norm(f, axis=1), 1.0)
    assert np.allclose(f @ n, np.cos(np.arctan(mu)))


def test_rotation_special_cases():
    R = normal_rotations(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
    assert np.array_equal(R[0], np.eye(3)) and np.array_equal(R[1], np.diag([1.0, -1.0, -1.0]))


def test_cone_edge_order_and_centre_wrench():
    n = np.array([[0.0, 0.0, 1.0]])
    W = primitive_wrenches(np.array([[1.0, 0, 0]]), n, 2.0, ContactModel(1.0, 4, True))
    assert W.shape == (1, 5, 6)
    assert np.allclose(W[0, 0, :3], [0, 0, 1])  # the centre wrench comes first
    s = np.sin(np.pi / 4)
    assert np.allclose(W[0, 1, :3], [-s, 0, s])  # t_0 = -pi
    assert np.allclose(W[0, 0, 3:], np.cross([1.0, 0, 0], [0, 0, 1]) / 2.0)


def test_soft_finger_wrenches():
    n = np.array([[0.0, 0.0, 1.0]])
    W = primitive_wrenches(np.zeros((1, 3)), n, 1.0, ContactModel(1.0, 4, soft_mu=0.1))
    assert W.shape == (1, 6, 6)
    assert np.allclose(W[0, 4], [0, 0, 1, 0, 0, 0.1]) and np.allclose(
        W[0, 5], [0, 0, 1, 0, 0, -0.1]
    )


@pytest.mark.parametrize("bad", [dict(mu=0), dict(mu=-1), dict(cone_edges=2)])
def test_contact_model_rejects(bad):
    with pytest.raises(InputError):
        ContactModel(**{"mu": 1.0, "cone_edges": 8, **bad})


def test_patch_zero_radius_is_point(box_surface):
    P = compute_patches(box_surface.graph, box_surface.vertices, [0, 5, 9], 0.0)
    assert [P[i].tolist() for i in range(3)] == [[0], [5], [9]]


def test_patch_metrics(box_surface):
    s = face_center_index(box_surface, 2, 1.0)
    g, V = box_surface.graph, box_surface.vertices
    edge = compute_patches(g, V, [s], 0.6, "edge")[0]
    euc = compute_patches(g, V, [s], 0.6, "euclidean")[0]
    assert s in edge and s in euc
    assert np.all(np.linalg.norm(V[euc] - V[s], axis=1) <= 0.6)
    # edge paths are at least as long as straight lines: every edge-patch vertex is Euclidean-close
    assert set(edge.tolist()) <= set(euc.tolist())


def test_patches_are_sparse_and_monotone(box_surface):
    seeds = np.arange(0, box_surface.n_vertices, 7)
    small = compute_patches(box_surface.graph, box_surface.vertices, seeds, 0.3)
    large = compute_patches(box_surface.graph, box_surface.vertices, seeds, 0.6)
    assert small.matrix.nnz < small.matrix.shape[0] * small.matrix.shape[1]
    for i in range(len(seeds)):
        assert set(small[i].tolist()) <= set(large[i].tolist())


def test_edge_graph_weights(box_surface):
    g = box_surface.graph
    assert (g != g.T).nnz == 0
    i, j = g.nonzero()
    assert np.allclose(
        g[i, j].A1, np.linalg.norm(box_surface.vertices[i] - box_surface.vertices[j], axis=1)
    )


def test_mesh_validation(tmp_path):
    with pytest.raises(MeshError):
        Surface.load(tmp_path / "missing.obj")
    junk = tmp_path / "junk.stl"
    junk.write_bytes(b"\x00\x01garbage" * 10)
    with pytest.raises(MeshError):
        Surface.load(junk)
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\nv 1 0 0\n")
    with pytest.raises(MeshError):
        Surface.load(empty)
    m = trimesh.creation.icosphere(1)
    m.vertices[0] = np.nan
    with pytest.raises(MeshError):
        Surface.from_mesh(m)


def test_undefined_normals_are_excluded_with_a_warning():
    m = trimesh.creation.icosphere(1)
    V = np.vstack([m.vertices, [[5.0, 5.0, 5.0]]])  # an unreferenced vertex has no normal
    mesh = trimesh.Trimesh(V, m.faces, process=False)
    with pytest.warns(UndefinedNormalsWarning, match="1 vertices"):
        s = Surface.from_mesh(mesh)
    assert not s.valid[-1] and s.valid[:-1].all()
    with pytest.raises(InputError):
        s.check_indices([len(V) - 1])


def test_profiles_and_overrides():
    c = Conventions.from_profile("icrcpp", patch_metric="edge")
    assert (
        c.normals == "file" and c.center_wrench and c.patch_metric == "edge" and c.origin == "zero"
    )
    assert Conventions.from_profile("paper", origin="1,2,3").origin == (1.0, 2.0, 3.0)
    with pytest.raises(InputError):
        Conventions.from_profile("nope")


def test_scale_converts_units():
    m = trimesh.creation.icosphere(2, radius=0.05)
    s1 = Surface.from_mesh(m)
    s2 = Surface.from_mesh(m, scale=1000.0)
    assert np.isclose(s2.lam, 1000 * s1.lam)
    assert np.allclose(s1.normals, s2.normals)


@requires_reference
def test_file_normals_and_origin_icrcpp():
    s = reference_surface("sphere")
    assert np.allclose(s.origin, 0) and s.conventions.normals == "file"
    vn = np.loadtxt([ln[3:] for ln in open(s.name) if ln.startswith("vn ")], dtype=float)
    assert np.allclose(s.normals, vn / np.linalg.norm(vn, axis=1, keepdims=True))


def test_warning_free_import():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        import icr_opt  # noqa: F401


def test_qhull_topology_error_is_retried_not_called_flat():
    # this cup grasp's r = 6 mm wrench set (608 wrenches, rank 6) makes qhull stop with QH6271
    # "wide merge due to dupridge" under Qx; the retry with Q12 gives the full hull
    from icr_opt.datasets import load_surface
    from icr_opt.grasp import grasp_spaces

    g = grasp_spaces(
        load_surface("builtin:cup"), [1909, 2775, 1951, 1206], mu=1.0, cone_edges=8,
        patch_radius=6.0,
    )  # fmt: skip
    assert g.gws.rank == 6 and not g.gws.flat
    assert g.gws.n_facets > 50_000 and g.gws.force_closure
