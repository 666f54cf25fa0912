"""Meshes read as written: OBJ face indices are checked, and vertex indices mean the file's.

A 0-based or out-of-range face index is refused with the file and the first bad line; a file
whose faces give a vertex different texture coordinates keeps the file's numbering; where
vertices are dropped (unused by any face, or outside the largest component) a warning names the
count and the result JSON maps loaded indices back to the file's.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import trimesh
from test_cli import assert_one_error_line, icr

from icr_opt.datasets import load_object
from icr_opt.exceptions import InputError
from icr_opt.regions import compute_regions
from icr_opt.surface import FILE_INDEX_KEY, MeshWarning, Surface, load_mesh


def _obj(path, V, F, extra: str = "", one_based: bool = True) -> None:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in V]
    lines += [extra] if extra else []
    k = 1 if one_based else 0
    lines += [f"f {a + k} {b + k} {c + k}" for a, b, c in F]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def ico():
    m = trimesh.creation.icosphere(subdivisions=2, radius=10.0)
    return np.asarray(m.vertices), np.asarray(m.faces)


def test_zero_based_obj_is_refused_with_file_and_line(tmp_path, ico):
    p = tmp_path / "zero.obj"
    _obj(p, *ico, one_based=False)
    with pytest.raises(InputError, match=r"zero\.obj, line \d+: .*vertex 0.*start at 1"):
        load_mesh(p)
    line = assert_one_error_line(icr("regions", p, "--centers", "1,2,3"))
    assert "zero.obj" in line and "line" in line


@pytest.mark.parametrize("bad", ["f 1 2 9999", "f 1 -500 2", "f 1/1 0/2 3/3"])
def test_a_face_index_that_does_not_exist_is_refused(tmp_path, ico, bad):
    V, F = ico
    p = tmp_path / "bad.obj"
    p.write_text(
        "\n".join(
            [f"v {x} {y} {z}" for x, y, z in V] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
        )
        + f"\n{bad}\n"
    )
    n_lines = len(V) + len(F) + 1
    with pytest.raises(InputError, match=rf"bad\.obj, line {n_lines}: face '{bad}'"):
        load_mesh(p)


def test_relative_indices_are_read(tmp_path):
    p = tmp_path / "rel.obj"
    p.write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf -4 -3 -2\nf -4 -3 -1\nf -4 -2 -1\nf -3 -2 -1\n"
    )
    assert load_mesh(p).faces.tolist() == [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]


def test_texture_coordinates_keep_the_file_numbering(tmp_path, ico):
    V, F = ico
    p = tmp_path / "vt.obj"
    rows = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in V] + ["vt 0 0", "vt 1 0", "vt 0 1"]
    # each face gives its vertices texture coordinates of its own: trimesh splits them
    rows += [
        f"f {a + 1}/{1 + i % 3} {b + 1}/{1 + (i + 1) % 3} {c + 1}/1"
        for i, (a, b, c) in enumerate(F)
    ]
    p.write_text("\n".join(rows) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)  # no renumbering to warn about
        m = load_mesh(p)
    assert len(m.vertices) == len(V)
    assert np.allclose(m.vertices, np.round(V, 6)) and m.faces.tolist() == F.tolist()
    assert FILE_INDEX_KEY not in m.metadata


def test_unused_vertices_shift_indices_with_a_warning_and_a_map(tmp_path, ico):
    V, F = ico
    extra = np.array([[50.0, 50.0, 50.0]])
    V2 = np.vstack([V[:5], extra, V[5:]])  # file vertex 5 is used by no face
    F2 = np.where(F >= 5, F + 1, F)
    p = tmp_path / "unused.obj"
    _obj(p, V2, F2)
    with pytest.warns(MeshWarning, match="1 vertices of the file belong to no face"):
        m = load_mesh(p)
    fmap = m.metadata[FILE_INDEX_KEY]
    assert len(m.vertices) == len(V) and fmap.tolist() == [i for i in range(len(V2)) if i != 5]
    assert np.allclose(V2[fmap], m.vertices)
    out = tmp_path / "r.json"
    proc = icr("regions", p, "--centers", "0,40,80,120", "--json", out, "-q")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["mesh"]["file_index"] == fmap.tolist()


def test_largest_component_records_the_map(tmp_path, ico):
    V, F = ico
    small = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    Vs = np.asarray(small.vertices) + 100.0
    V2 = np.vstack([Vs, V])
    F2 = np.vstack([np.asarray(small.faces), F + len(Vs)])
    p = tmp_path / "two.obj"
    _obj(p, V2, F2)
    with pytest.warns(MeshWarning, match="largest component"):
        mesh, _ = load_object(str(p), largest_component=True)
    fmap = mesh.metadata[FILE_INDEX_KEY]
    assert fmap.tolist() == list(range(len(Vs), len(V2)))
    s = Surface.from_mesh(mesh, "paper", name=str(p))
    res = compute_regions(s, [0, 40, 80, 120], alpha=0.3)
    assert res.to_json()["mesh"]["file_index"] == fmap.tolist()


def test_reference_models_load_in_file_order():
    from conftest import DATA

    for name in ("sphere", "beer_can", "RedCup_5k"):
        m = load_mesh(DATA / f"{name}.obj")
        assert FILE_INDEX_KEY not in m.metadata
        n_v = sum(
            1 for ln in (DATA / f"{name}.obj").read_text().splitlines() if ln.startswith("v ")
        )
        assert len(m.vertices) == n_v
