"""``icr_opt.surface._components`` labels a mesh's vertices as ``scipy.sparse.csgraph`` does."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.sparse import csgraph

from icr_opt.objects import load_builtin
from icr_opt.surface import _components, _edge_table, _graph_of, _inspect


def _meshes() -> dict[str, trimesh.Trimesh]:
    rng = np.random.default_rng(7)
    ball = trimesh.creation.icosphere(subdivisions=4)
    perm = rng.permutation(len(ball.vertices))
    shuffled = trimesh.Trimesh(ball.vertices[perm], np.argsort(perm)[ball.faces], process=False)
    parts = trimesh.util.concatenate(
        [trimesh.creation.box(), trimesh.creation.icosphere(2), trimesh.creation.cylinder(1, 2)]
    )
    perm = rng.permutation(len(parts.vertices))
    mixed = trimesh.Trimesh(parts.vertices[perm], np.argsort(perm)[parts.faces], process=False)
    # an isolated vertex between two parts
    V = np.vstack([parts.vertices, [[9.0, 9.0, 9.0]]])
    lonely = trimesh.Trimesh(V, parts.faces, process=False)
    return {
        "cup": load_builtin("cup"),
        "pencil": load_builtin("pencil"),
        "ball": ball,
        "shuffled ball": shuffled,
        "three parts shuffled": mixed,
        "isolated vertex": lonely,
    }


@pytest.mark.parametrize("name", list(_meshes()))
def test_components_match_csgraph(name: str) -> None:
    mesh = _meshes()[name]
    V, F = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    edges = _edge_table(F, len(V))
    graph = _graph_of(V, edges.keys)
    n_ref, label_ref = csgraph.connected_components(graph, directed=False)
    n, label = _components(len(V), edges.keys)
    assert n == n_ref
    np.testing.assert_array_equal(label, label_ref)
    # the diagnostics come out alike with either labelling
    assert _inspect(V, F, graph, edges) == _inspect(V, F, graph)
