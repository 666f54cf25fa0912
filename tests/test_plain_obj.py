"""The plain OBJ reader (:mod:`icr_opt._plain_obj`) gives what trimesh's loading gives.

For every OBJ file in ``tests/data``, the built-in objects written as OBJ in several forms, and
variants that trimesh reads in its own ways: where the reader takes a file, its vertices, faces
and normals equal :func:`icr_opt.surface.load_mesh`'s bit for bit, and the surface that
:func:`icr_opt.datasets.load_surface` builds from them equals the one built through trimesh.
Files that are not plain are left to trimesh.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from icr_opt._plain_obj import read_plain_obj
from icr_opt.conventions import Conventions
from icr_opt.datasets import load_object, load_surface
from icr_opt.exceptions import ICRError
from icr_opt.objects import load_builtin
from icr_opt.surface import FILE_NORMALS_KEY, Surface, _DeferredMesh, load_mesh

DATA = Path(__file__).resolve().parent / "data"
DATA_OBJ = sorted(DATA.rglob("*.obj"))
REFERENCE = sorted((DATA / "icrcpp").glob("*.obj"))


def _bits(a: np.ndarray) -> np.ndarray:
    """The float64 array's bit patterns (tells -0.0 from 0.0)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _assert_same_reading(path: Path) -> bool:
    """True where the plain reader takes ``path``, after checking its arrays equal trimesh's."""
    plain = read_plain_obj(path)
    if plain is None:
        return False
    try:
        mesh = load_mesh(path)
    except ICRError as exc:
        # refused by the checks after loading: the plain path refuses it alike
        with pytest.raises(type(exc), match="^" + re.escape(str(exc)) + "$"):
            load_surface(str(path), "icrcpp")
        return True
    np.testing.assert_array_equal(_bits(plain.vertices), _bits(mesh.vertices))
    assert plain.vertices.dtype == np.asarray(mesh.vertices).dtype == np.float64
    np.testing.assert_array_equal(plain.faces, mesh.faces)
    assert plain.faces.dtype == np.asarray(mesh.faces).dtype == np.int64
    stored = mesh.metadata.get(FILE_NORMALS_KEY)
    if plain.normals is None:
        assert stored is None
    else:
        np.testing.assert_array_equal(_bits(plain.normals), _bits(stored))
    return True


def _assert_same_surface(path: Path, conventions: Conventions) -> Surface | None:
    """``load_surface`` (the plain path where it applies) equals the surface built from trimesh's
    mesh, or fails with the same error; returns the former (None after an error)."""
    try:
        mesh, name = load_object(str(path))
        slow = Surface.from_mesh(mesh, conventions, name=name)
    except ICRError as exc:
        with pytest.raises(type(exc), match="^" + re.escape(str(exc)) + "$"):
            load_surface(str(path), conventions)
        return None
    fast = load_surface(str(path), conventions)
    for key in ("vertices", "faces", "normals", "valid", "origin", "points"):
        a, b = getattr(fast, key), getattr(slow, key)
        assert a.dtype == b.dtype, key
        np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8), err_msg=key)
    assert fast.lam == slow.lam and fast.name == slow.name
    assert fast.diagnostics == slow.diagnostics
    g, h = fast.graph, slow.graph
    for key in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(g, key), getattr(h, key))
    return fast


@pytest.mark.parametrize("path", DATA_OBJ, ids=lambda p: str(p.relative_to(DATA)))
@pytest.mark.filterwarnings("ignore")
def test_data_files_read_alike(path: Path) -> None:
    if _assert_same_reading(path):
        _assert_same_surface(path, Conventions.from_profile("icrcpp"))


@pytest.mark.parametrize("path", REFERENCE, ids=lambda p: p.name)
def test_reference_models_take_the_plain_path(path: Path) -> None:
    assert read_plain_obj(path) is not None
    surf = _assert_same_surface(path, Conventions.from_profile("icrcpp"))
    assert surf is not None and isinstance(surf.__dict__["_mesh"], _DeferredMesh)


def test_the_mesh_of_a_plain_surface_is_trimesh_s_on_first_use() -> None:
    import trimesh

    path = REFERENCE[0]
    surf = load_surface(str(path), "icrcpp")
    assert surf._mesh_metadata() == {}
    mesh = surf.mesh
    assert isinstance(mesh, trimesh.Trimesh) and surf.mesh is mesh
    ref = load_mesh(path)
    np.testing.assert_array_equal(mesh.vertices, ref.vertices)
    np.testing.assert_array_equal(mesh.faces, ref.faces)
    assert set(mesh.metadata) == set(ref.metadata)


def _write_obj(path: Path, V: np.ndarray, F: np.ndarray, N: np.ndarray | None) -> Path:
    lines = ["# written by the test", ""]
    for k, v in enumerate(V):
        if N is not None:
            lines.append("vn {:.6f} {:.6f} {:.6f}".format(*N[k]))
        lines.append("v {!r} {!r} {!r}".format(*map(float, v)))
    for a, b, c in F + 1:
        lines.append(f"f {a}//{a} {b}//{b} {c}//{c}" if N is not None else f"f {a} {b} {c}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("name", ["cup", "pencil"])
def test_builtin_objects_written_as_obj_read_alike(tmp_path: Path, name: str) -> None:
    mesh = load_builtin(name)
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    N = -np.asarray(mesh.vertex_normals)
    # trimesh's own export (its "o" line removed: an object line is not plain), and ours
    exported = "\n".join(
        ln for ln in mesh.export(file_type="obj").splitlines() if not ln.startswith("o ")
    )
    (tmp_path / "export.obj").write_text(exported + "\n")
    files = {
        "export": tmp_path / "export.obj",
        "plain": _write_obj(tmp_path / "plain.obj", V, F, None),
        "normals": _write_obj(tmp_path / "normals.obj", V, F, N),
    }
    for label, path in files.items():
        assert _assert_same_reading(path), label
    for origin in ("zero", (1.0, -2.0, 3.0)):
        conv = Conventions.from_profile("icrcpp", origin=origin)
        surf = _assert_same_surface(files["normals"], conv)
        assert surf is not None and isinstance(surf.__dict__["_mesh"], _DeferredMesh)
    _assert_same_surface(files["plain"], Conventions.from_profile("paper"))


def _tetra(tmp_path: Path, text: str, name: str = "m.obj") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


_V = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
_VN = "vn -0.5 -0.5 -0.5\nvn 1 0 0\nvn 0 1 0\nvn 0 0 1\n"
_F = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
_FN = "f 1//1 3//3 2//2\nf 1//1 2//2 4//4\nf 1//1 4//4 3//3\nf 2//2 3//3 4//4\n"

#: Files the plain reader takes, each read by trimesh the same way.
PLAIN = {
    "faces": _V + _F,
    "normals": _V + _VN + _FN,
    "comments and blanks": "# a\n\n" + _V + "# b\n" + _F + "\n\n",
    "no final newline": (_V + _F).rstrip("\n"),
    "signed zeros and exponents": _V.replace("v 0 0 0", "v -0.0 0e0 -1.5e-3") + _F,
    "extra spaces": _V.replace("v 1 0 0", "v  1   0 0  ") + _F.replace("f 1 3 2", "f  1  3 2 "),
    "duplicate vertices": _V + "v 1 0 0\n" + _F + "f 5 3 4\n",
    "faces before vertices": _F + _V,
    "degenerate face": _V + _F + "f 1 1 2\n",
}

#: Files it leaves to trimesh.
NOT_PLAIN = {
    "texture": _V + "vt 0 0\n" + _F,
    "object": "o thing\n" + _V + _F,
    "group": _V + "g part\n" + _F,
    "material": "mtllib m.mtl\n" + _V + "usemtl x\n" + _F,
    "smoothing": _V + "s 1\n" + _F,
    "quad": _V + "f 1 2 3 4\n" + _F,
    "negative index": _V + _F + "f -1 -2 -3\n",
    "unused vertex": _V + "v 5 5 5\n" + _F,
    "crlf": (_V + _F).replace("\n", "\r\n"),
    "tabs": _V.replace("v 1 0 0", "v\t1 0 0") + _F,
    "colours": _V.replace("v 1 0 0", "v 1 0 0 1 0 0") + _F,
    "normals, plain faces": _V + _VN + _F,
    "faces with normals, none given": _V + _FN,
    "corner normal differs": _V + _VN + _FN.replace("1//1 3//3 2//2", "1//2 3//3 2//1"),
    "fewer normals": _V + _VN.split("\n", 1)[1] + _FN,
    "comment after data": _V.replace("v 1 0 0", "v 1 0 0 # x") + _F,
    "indented": _V.replace("v 1 0 0", " v 1 0 0") + _F,
    "continuation": _V.replace("v 1 0 0", "v 1 \\\n0 0") + _F,
    "whitespace-only line": _V + "  \n" + _F,
    "zero-based": _V + _F.replace("f 2 3 4", "f 0 1 2"),
    "not a number": _V.replace("v 1 0 0", "v 1 x 0") + _F,
    "odd exponent": _V.replace("v 1 0 0", "v 1-e5 0 0") + _F,
}


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize("label", sorted(PLAIN))
def test_plain_variants_read_alike(tmp_path: Path, label: str) -> None:
    path = _tetra(tmp_path, PLAIN[label])
    assert _assert_same_reading(path)
    # without vn lines both ways refuse file normals alike
    surf = _assert_same_surface(path, Conventions.from_profile("icrcpp"))
    assert (surf is not None) == (label == "normals")
    if surf is not None:
        assert isinstance(surf.__dict__["_mesh"], _DeferredMesh)


@pytest.mark.parametrize("label", sorted(NOT_PLAIN))
def test_other_files_are_left_to_trimesh(tmp_path: Path, label: str) -> None:
    path = _tetra(tmp_path, NOT_PLAIN[label])
    assert read_plain_obj(path) is None


@pytest.mark.filterwarnings("ignore")
def test_conventions_that_need_trimesh_load_through_it() -> None:
    import trimesh

    path = REFERENCE[0]
    for conv in (
        Conventions.from_profile("icrcpp", origin="centroid"),
        Conventions.from_profile("icrcpp", normals="faces"),
        Conventions.from_profile("paper"),
    ):
        surf = _assert_same_surface(path, conv)
        assert surf is not None and isinstance(surf.__dict__["_mesh"], trimesh.Trimesh)


def test_bad_options_give_the_same_error_either_way(tmp_path: Path) -> None:
    path = str(REFERENCE[0])
    with pytest.raises(ICRError, match="scale must be a positive number"):
        load_surface(path, "icrcpp", scale=-1.0)
    with pytest.raises(ICRError, match="mesh file not found"):
        load_surface(str(tmp_path / "missing.obj"), "icrcpp")
