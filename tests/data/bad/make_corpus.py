"""Write the bad-input corpus: tiny mesh files and ``cases.json``.

Run ``python tests/data/bad/make_corpus.py`` from the repository root; the output is committed,
so the tests never run this. Every file is deterministic (no random seed is involved: the
"garbage" bytes come from a fixed formula) and a few kilobytes at most.

``hardening.json`` (written by ``make_hardening.py``, called from here) holds the cases of other
shapes: outputs, special files, signals, regions JSON read by ``render``, numbers, meshes and the
library API (see its docstring).

``cases.json`` lists each case:

- ``id``: a short name;
- ``mesh``: a file in this folder, ``builtin:NAME``, ``ycb:NAME`` or a path that does not exist;
- ``cli``: the arguments after ``icr-opt COMMAND MESH``;
- ``lib``: the same inputs as library keyword arguments (``centers``, ``mu``, ``conventions``...);
- ``error``: the :mod:`icr_opt.exceptions` class the library raises;
- ``commands``: the CLI commands the case is run with (``render`` reads a regions JSON whose
  ``object`` is the mesh);
- ``lib_commands`` (optional): where the library call differs, the calls it applies to;
- ``lib_bug`` (optional): the library does not yet raise an ``icr_opt`` error here (a bug in a
  module outside this corpus' reach); the CLI still answers with one line.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
GOOD = "ok_icosphere.obj"
#: a force-closure grasp of the good icosphere (tetrahedron directions), and an adjacent one
CENTERS = [28, 25, 33, 38]
ADJACENT = [28, 1, 9]
MESH_COMMANDS = ["quality", "regions", "render"]


def garbage(n: int, salt: int = 0) -> bytes:
    return bytes((i * 131 + salt * 17 + (i >> 3) * 7) % 256 for i in range(n))


def obj_text(V: np.ndarray, F: np.ndarray) -> str:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in V]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    return "\n".join(lines) + "\n"


def ply_ascii(V: np.ndarray, F: np.ndarray, n_vertices: int | None = None) -> str:
    head = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(V) if n_vertices is None else n_vertices}",
        "property float x",
        "property float y",
        "property float z",
        f"element face {len(F)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    body = [" ".join(f"{x:g}" for x in v) for v in V] + [f"3 {a} {b} {c}" for a, b, c in F]
    return "\n".join(head + body) + "\n"


def stl_binary(tris: np.ndarray, claimed: int | None = None) -> bytes:
    out = b"icr_opt bad-input corpus".ljust(80, b" ")
    out += struct.pack("<I", len(tris) if claimed is None else claimed)
    for t in tris:
        out += struct.pack("<12fH", 0, 0, 0, *t.ravel(), 0)
    return out


def stl_ascii(tris: np.ndarray) -> str:
    lines = ["solid bad"]
    for t in tris:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {x} {y} {z}" for x, y, z in t]
        lines += ["endloop", "endfacet"]
    return "\n".join(lines + ["endsolid bad"]) + "\n"


def files() -> dict[str, str | bytes]:
    ico = trimesh.creation.icosphere(subdivisions=1)
    V, F = np.round(ico.vertices, 6), np.asarray(ico.faces)
    tet_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    tet_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    good_obj = obj_text(V, F)
    tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    tet_tris = tet_V[tet_F]
    nan_V = tet_V.copy()
    nan_V[1, 0] = np.nan
    inf_tris = tet_tris.copy()
    inf_tris[2, 1, 2] = np.inf
    # vertex 42 sits on the edge (0, 1) and only in a zero-area face: its normal is undefined
    # (an unreferenced vertex would not do: trimesh's OBJ reader drops it)
    undefined = obj_text(np.vstack([V, (V[0] + V[1]) / 2]), np.vstack([F, [[0, 1, 42]]]))
    return {
        GOOD: good_obj,
        "empty.obj": "",
        "empty.stl": b"",
        "empty.ply": "",
        "truncated.obj": good_obj[: len(good_obj) // 3] + "f 1 2 40\nf 3 4 4",
        "truncated.stl": stl_binary(tet_tris, claimed=40)[: 84 + 50 * 2 + 17],
        "truncated.ply": ply_ascii(tet_V[:2], tet_F[:0], n_vertices=4),
        "truncated_ascii.stl": stl_ascii(tet_tris)[:150],
        "garbage.obj": garbage(1500, 1),
        "garbage.stl": garbage(1500, 2),
        "garbage.ply": garbage(1500, 3),
        "garbage_header.ply": b"ply\nformat ascii 1.0\n" + garbage(400, 4),
        "garbage.off": b"OFF\n" + garbage(400, 5),
        "nan.obj": obj_text(nan_V, tet_F),
        "inf.stl": stl_ascii(inf_tris),
        "nan.ply": ply_ascii(nan_V, tet_F),
        "missing_vertex.obj": obj_text(tet_V, tet_F).replace("f 2 3 4", "f 2 3 9"),
        "missing_vertex.ply": ply_ascii(tet_V, np.vstack([tet_F[:3], [[1, 2, 7]]])),
        "negative_index.ply": ply_ascii(tet_V, np.vstack([tet_F[:3], [[1, 2, -5]]])),
        "missing_vertex.off": "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 2 11\n",
        "single_triangle.obj": obj_text(tri[0], np.array([[0, 1, 2]])),
        "single_triangle.stl": stl_binary(tri),
        "vertices_only.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n",
        "faces_only.obj": "f 1 2 3\nf 1 3 4\n",
        "unknown_format.xyz": "0 0 0\n1 0 0\n0 1 0\n",
        "all_at_origin.obj": "v 0 0 0\nv 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\nf 1 3 4\n",
        "undefined_normal.obj": undefined,
        "huge_coordinates.obj": obj_text(tet_V * 1e300, tet_F),
        "large_coordinates.obj": obj_text(tet_V * 1e10, tet_F),
    }


def case(
    id: str, mesh: str, cli: list[str], lib: dict[str, Any], error: str, **extra: Any
) -> dict[str, Any]:
    return {
        "id": id, "mesh": mesh, "cli": cli, "lib": lib, "error": error,
        "commands": extra.pop("commands", MESH_COMMANDS), **extra,
    }  # fmt: skip


def cases() -> list[dict[str, Any]]:
    c3 = ["--centers", "0,1,2"]
    l3 = {"centers": [0, 1, 2]}
    good = ["--centers", ",".join(map(str, CENTERS))]
    lg = {"centers": CENTERS}
    qr = ["quality", "regions"]
    out = []
    for name, error in [
        ("empty.obj", "MeshError"), ("empty.stl", "MeshError"), ("empty.ply", "MeshError"),
        ("truncated.obj", "MeshError"), ("truncated.stl", "MeshError"),
        ("truncated.ply", "MeshError"), ("truncated_ascii.stl", "MeshError"),
        ("garbage.obj", "MeshError"), ("garbage.stl", "MeshError"), ("garbage.ply", "MeshError"),
        ("garbage_header.ply", "MeshError"), ("garbage.off", "MeshError"),
        ("nan.obj", "MeshError"), ("inf.stl", "MeshError"), ("nan.ply", "MeshError"),
        ("missing_vertex.obj", "MeshError"), ("missing_vertex.ply", "MeshError"),
        ("negative_index.ply", "MeshError"), ("missing_vertex.off", "MeshError"),
        ("single_triangle.obj", "MeshError"), ("single_triangle.stl", "MeshError"),
        ("vertices_only.obj", "MeshError"), ("faces_only.obj", "MeshError"),
        ("unknown_format.xyz", "MeshError"), ("all_at_origin.obj", "MeshError"),
        ("no_such_file.obj", "MeshError"), (".", "MeshError"),
        ("builtin:nosuch", "InputError"), ("ycb:nosuch", "InputError"),
    ]:  # fmt: skip
        id = {".": "a-folder", "no_such_file.obj": "missing-file"}.get(name, name)
        out.append(case(id.replace("_", "-").replace(".", "-"), name, c3, l3, error))
    out += [
        case("normals-from-file-but-none", GOOD, [*good, "--conventions", "icrcpp"],
             {**lg, "conventions": "icrcpp"}, "MeshError", commands=qr),
        case("centre-with-undefined-normal", "undefined_normal.obj", ["--centers", "28,25,42"],
             {"centers": [28, 25, 42]}, "InputError", commands=qr),
        case("centre-duplicate", GOOD, ["--centers", "28,25,33,33"],
             {"centers": [28, 25, 33, 33]}, "InputError", commands=qr),
        case("centre-out-of-range", GOOD, ["--centers", "28,25,33,42"],
             {"centers": [28, 25, 33, 42]}, "InputError", commands=qr),
        case("centre-negative", GOOD, ["--centers", "28,25,33,-1"],
             {"centers": [28, 25, 33, -1]}, "InputError", commands=qr),
        case("centre-huge", GOOD, ["--centers", "28,25,33,99999999999"],
             {"centers": [28, 25, 33, 99999999999]}, "InputError", commands=qr),
        case("centres-not-integers", GOOD, ["--centers", "a,b,c"], {"centers": ["a", "b", "c"]},
             "InputError", commands=qr),
        case("centres-fractional", GOOD, ["--centers", "28.5,25,33"],
             {"centers": [28.5, 25, 33]}, "InputError", commands=qr),
        case("centres-empty", GOOD, ["--centers", ","], {"centers": []}, "InputError",
             commands=qr),
        case("centres-missing", GOOD, [], {"centers": None}, "InputError", commands=qr),
        case("centres-booleans", GOOD, ["--centers", "true,false"],
             {"centers": [True, False, True]}, "InputError", commands=qr),
        case("mu-zero", GOOD, [*good, "--mu", "0"], {**lg, "mu": 0.0}, "InputError",
             commands=qr),
        case("mu-negative", GOOD, [*good, "--mu", "-1"], {**lg, "mu": -1.0}, "InputError",
             commands=qr),
        case("mu-nan", GOOD, [*good, "--mu", "nan"], {**lg, "mu": float("nan")}, "InputError",
             commands=qr),
        case("mu-not-a-number", GOOD, [*good, "--mu", "abc"], {**lg, "mu": "abc"}, "InputError",
             commands=qr),
        case("cone-edges-2", GOOD, [*good, "--cone-edges", "2"], {**lg, "cone_edges": 2},
             "InputError", commands=qr),
        case("cone-edges-fractional", GOOD, [*good, "--cone-edges", "3.5"],
             {**lg, "cone_edges": 3.5}, "InputError", commands=qr),
        case("patch-radius-negative", GOOD, [*good, "--patch-radius", "-1"],
             {**lg, "patch_radius": -1.0}, "InputError", commands=qr),
        case("patch-radius-inf", GOOD, [*good, "--patch-radius", "inf"],
             {**lg, "patch_radius": float("inf")}, "InputError", commands=qr),
        case("patch-radius-not-a-number", GOOD, [*good, "--patch-radius", "wide"],
             {**lg, "patch_radius": "wide"}, "InputError", commands=qr),
        case("alpha-zero", GOOD, [*good, "--alpha", "0"], {**lg, "alpha": 0.0}, "InputError",
             commands=["regions"]),
        case("alpha-above-one", GOOD, [*good, "--alpha", "1.5"], {**lg, "alpha": 1.5},
             "InputError", commands=["regions"]),
        case("alpha-negative", GOOD, [*good, "--alpha", "-0.5"], {**lg, "alpha": -0.5},
             "InputError", commands=["regions"]),
        case("alpha-nan", GOOD, [*good, "--alpha", "nan"], {**lg, "alpha": float("nan")},
             "InputError", commands=["regions"]),
        case("tws-radius-negative", GOOD, [*good, "--tws-radius", "-1"],
             {**lg, "tws_radius": -1.0}, "InputError", commands=["regions"]),
        case("tws-larger-than-gws", GOOD, [*good, "--tws-radius", "10"],
             {**lg, "tws_radius": 10.0}, "TaskNotContained", commands=["regions"]),
        case("not-force-closure", GOOD, ["--centers", ",".join(map(str, ADJACENT))],
             {"centers": ADJACENT}, "NotForceClosure", commands=["regions"]),
        case("unknown-profile", GOOD, [*good, "--conventions", "nosuch"],
             {**lg, "conventions": "nosuch"}, "InputError", commands=qr),
        case("unknown-backend", GOOD, [*good, "--solver", "nosuch", "--inclusion", "exact"],
             {**lg, "solver": "nosuch", "inclusion": "exact"}, "BackendNotFound",
             commands=["regions"]),
        case("unknown-backend-quality", GOOD, [*good, "--solver", "nosuch"],
             {**lg, "solver": "nosuch"}, "BackendNotFound", commands=["quality"]),
        case("unknown-inclusion", GOOD, [*good, "--inclusion", "magic"],
             {**lg, "inclusion": "magic"}, "InputError", commands=["regions"]),
        case("scale-zero", GOOD, [*good, "--scale", "0"], {**lg, "scale": 0.0}, "InputError",
             commands=qr),
        case("scale-not-a-number", GOOD, [*good, "--scale", "big"], {**lg, "scale": "big"},
             "InputError", commands=qr),
        case("origin-malformed", GOOD, [*good, "--origin", "1,2"], {**lg, "origin": "1,2"},
             "InputError", commands=qr),
        case("max-facets-zero", GOOD, [*good, "--patch-radius", "0.7", "--max-facets", "0"],
             {**lg, "patch_radius": 0.7, "max_facets": 0}, "InputError", commands=qr,
             lib_commands=["regions"]),
        case("max-facets-exceeded", GOOD, [*good, "--patch-radius", "0.7", "--max-facets", "10"],
             {**lg, "patch_radius": 0.7, "max_facets": 10}, "HullTooLarge", commands=qr,
             lib_commands=["regions"]),
    ]  # fmt: skip
    return out


def main() -> None:
    for old in HERE.iterdir():
        if old.name not in ("make_corpus.py", "make_hardening.py", "__pycache__"):
            old.unlink()
    for name, data in files().items():
        raw = data.encode() if isinstance(data, str) else data
        (HERE / name).write_bytes(raw)
    doc = {
        "about": "bad-input corpus of icr_opt; written by make_corpus.py (see its docstring)",
        "good_mesh": GOOD,
        "good_centers": CENTERS,
        "cases": cases(),
    }
    text = json.dumps(doc, indent=1, allow_nan=True) + "\n"
    (HERE / "cases.json").write_text(text)
    print(f"wrote {len(doc['cases'])} cases and {len(files())} files to {HERE}")
    from make_hardening import write_hardening

    write_hardening(HERE)


if __name__ == "__main__":
    main()
