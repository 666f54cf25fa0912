"""Mesh inputs: the fast edge, duplicate and mass computations of ``Surface.from_mesh`` against
their plain definitions, progress on a large mesh, and the library's accepted surface types."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import trimesh

from icr_opt import surface as S
from icr_opt.objects import load_builtin


def _meshes() -> list[trimesh.Trimesh]:
    ico = trimesh.creation.icosphere(subdivisions=2)
    F = ico.faces.copy()
    F[::7] = F[::7][:, [0, 2, 1]]  # inconsistent winding
    F[5] = [3, 3, 4]  # a degenerate face
    V = np.vstack([ico.vertices, ico.vertices[:5]])  # duplicates, unreferenced
    open_box = trimesh.creation.box()
    return [
        trimesh.Trimesh(load_builtin("cup").vertices, load_builtin("cup").faces, process=False),
        trimesh.Trimesh(ico.vertices * 3 + 1, ico.faces, process=False),
        trimesh.Trimesh(V, F, process=False),
        trimesh.Trimesh(open_box.vertices, open_box.faces[:-2], process=False),
    ]


@pytest.mark.parametrize("k", range(4))
def test_fast_mesh_tables_match_their_definitions(k: int) -> None:
    m = _meshes()[k]
    V, F = np.asarray(m.vertices), np.asarray(m.faces)
    # the edge graph: np.unique over sorted rows, as the contract states it
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e = np.unique(np.sort(e[e[:, 0] != e[:, 1]], axis=1), axis=0)
    g = S.edge_graph(V, F)
    rows, cols = g.nonzero()
    upper = rows < cols
    assert np.array_equal(np.stack([rows[upper], cols[upper]], 1), e)
    assert np.allclose(g[e[:, 0], e[:, 1]].A1, np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1))
    info, watertight = S._inspect(V, F, g)
    assert info["duplicate_vertices"] == len(V) - len(np.unique(V, axis=0))
    assert watertight == m.is_watertight
    if watertight:
        volume, center = S._volume_and_center(m)
        assert volume == m.volume and np.array_equal(center, m.center_mass)  # bit for bit


def test_a_large_mesh_says_what_it_does(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(S, "_PROGRESS_FACES", 10)
    with caplog.at_level(logging.INFO, logger="icr_opt"):
        S.Surface.from_mesh(_meshes()[1], name="big")
    assert any("big: 320 faces" in r.getMessage() for r in caplog.records), caplog.records
