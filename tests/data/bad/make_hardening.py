"""The hardening part of the bad-input corpus: ``hardening.json`` (written by make_corpus.py).

Each case is run by ``tests/test_corpus_hardening.py`` and must end in exit code 2 (the command
line) with exactly one line ``icr-opt: error: ...`` containing ``word``, no traceback and no file
left behind, or (the library) raise the :mod:`icr_opt.exceptions` class ``error``. Fields:

- ``id``; ``class``: ``outputs``, ``special-files``, ``render-json``, ``numbers``, ``meshes`` or
  ``api``;
- ``argv`` (command line cases): the arguments after ``icr-opt``, where ``{good}`` is the good
  mesh of the corpus, ``{bad}`` the corpus folder, ``{tmp}`` the case's own empty folder,
  ``{long}`` a 300-byte name and ``{deep}`` 17 nested 250-byte folder names (past PATH_MAX);
- ``setup``: what to make in ``{tmp}`` first, each ``[op, path, ...]``: ``mkdir``, ``file``
  (text), ``copy`` (a corpus file), ``doc`` (``render_doc``, a good regions document, with the
  changes given; ``{good}`` substituted), ``nested``
  (a JSON list nested ``n`` deep), ``fifo``, ``socket``, ``symlink`` (target), ``chmod`` (octal
  mode), ``device`` (major, minor; only as root);
- ``word``: text the error line must contain (the path, the field, the option);
- ``limits`` (optional): ``{"fsize": bytes}``, run in a subprocess under that file size limit;
- ``api`` (library cases): ``{"call": ..., "surface": ..., "kwargs": {...}}``, where
  ``surface`` is ``good`` (a Surface), ``path``, ``none``, ``scene``, ``int`` or ``list``, and
  ``error``: the exception class.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

CENTERS = "28,25,33,38"
Q = ["quality", "{good}", "--centers", CENTERS, "--quiet"]
R = ["regions", "{good}", "--centers", CENTERS, "--quiet"]
DOC: dict[str, Any] = {
    "object": "{good}",
    "centers": [28, 25, 33, 38],
    "regions": [[28], [25], [33], [38, 1]],
    "parameters": {"scale": 1.0, "inclusion": "simple", "patch_radius": 0.0},
}
RENDER = ["render", "{tmp}/in/r.json", "--png", "{tmp}/out.png", "--ply", "{tmp}/out.ply"]


def nest(depth: int) -> Any:
    x: Any = 1
    for _ in range(depth):
        x = [x]
    return x


def cli(
    id: str, cls: str, argv: list[str], word: str, setup: list | None = None, **kw: Any
) -> dict:
    return {"id": id, "class": cls, "argv": argv, "word": word, "setup": setup or [], **kw}


def render(id: str, word: str, **changes: Any) -> dict:
    """A render case on the good document (``render_doc``) with some fields changed: a key
    ``a.b`` is a field of ``a``, and null removes the field."""
    return cli(id, "render-json", RENDER, word, [["doc", "in/r.json", changes]])


def api(id: str, call: str, error: str, surface: str = "good", **kwargs: Any) -> dict:
    return {
        "id": id, "class": "api", "error": error,
        "api": {"call": call, "surface": surface, "kwargs": kwargs},
    }  # fmt: skip


def cases() -> list[dict[str, Any]]:
    ro = [["mkdir", "ro"], ["chmod", "ro", "555"]]
    out = [
        # -- outputs: checked before the work ----------------------------------------------
        cli("json-is-a-directory", "outputs", [*Q, "--json", "{tmp}"], "directory"),
        cli("json-empty-name", "outputs", [*Q, "--json", ""], "empty"),
        cli("json-missing-folder", "outputs", [*Q, "--json", "{tmp}/no/such/q.json"],
            "does not exist"),
        cli("json-parent-is-a-file", "outputs", [*Q, "--json", "{tmp}/in/f/q.json"], "file",
            [["file", "in/f", "x"]]),
        cli("json-read-only-folder", "outputs", [*Q, "--json", "{tmp}/ro/q.json"], "read-only",
            ro),
        cli("json-read-only-file", "outputs", [*Q, "--json", "{tmp}/in/q.json"], "read-only",
            [["file", "in/q.json", "{}"], ["chmod", "in/q.json", "444"]]),
        cli("json-name-too-long", "outputs", [*Q, "--json", "{tmp}/{long}.json"], "too long"),
        cli("json-path-too-long", "outputs",
            [*Q, "--json", "{tmp}/{deep}/q.json"], "too long"),
        cli("json-in-proc", "outputs", [*Q, "--json", "/proc/icr-opt-corpus.json"], "/proc"),
        cli("json-proc-file", "outputs", [*Q, "--json", "/proc/self/status"], "/proc/self"),
        cli("json-ends-with-slash", "outputs", [*Q, "--json", "{tmp}/q/"], "folder"),
        cli("regions-json-is-a-directory", "outputs", [*R, "--json", "{tmp}"], "directory"),
        cli("regions-json-read-only-folder", "outputs", [*R, "--json", "{tmp}/ro/r.json"],
            "read-only", ro),
        cli("render-png-is-a-directory", "outputs",
            ["render", "{tmp}/in/r.json", "--png", "{tmp}/in", "--ply", "{tmp}/out.ply"],
            "directory", [["doc", "in/r.json", {}]]),
        cli("render-ply-unsupported-extension", "outputs",
            ["render", "{tmp}/in/r.json", "--png", "{tmp}/out.png", "--ply", "{tmp}/out.xyz"],
            ".xyz", [["doc", "in/r.json", {}]]),
        cli("render-ply-no-extension", "outputs",
            ["render", "{tmp}/in/r.json", "--png", "{tmp}/out.png", "--ply", "{tmp}/out"],
            "extension", [["doc", "in/r.json", {}]]),
        cli("render-ply-is-a-directory", "outputs",
            ["render", "{tmp}/in/r.json", "--png", "{tmp}/out.png", "--ply", "{tmp}/in/d.ply"],
            "directory", [["doc", "in/r.json", {}], ["mkdir", "in/d.ply"]]),
        cli("render-png-missing-folder", "outputs",
            ["render", "{tmp}/in/r.json", "--png", "{tmp}/no/p.png", "--ply", "{tmp}/out.ply"],
            "does not exist", [["doc", "in/r.json", {}]]),
        cli("render-same-file-twice", "outputs",
            ["render", "{tmp}/in/r.json", "--png", "{tmp}/x.ply", "--ply", "{tmp}/x.ply"],
            "same file", [["doc", "in/r.json", {}]]),
        cli("demo-out-is-a-file", "outputs", ["demo", "--out", "{tmp}/in/f", "-q"], "not a folder",
            [["file", "in/f", "x"]]),
        cli("demo-out-read-only", "outputs", ["demo", "--out", "{tmp}/ro/demo", "-q"],
            "read-only", ro),
        cli("demo-out-empty", "outputs", ["demo", "--out", "", "-q"], "empty"),
        cli("demo-file-is-a-directory", "outputs", ["demo", "--out", "{tmp}/in", "-q"],
            "directory", [["mkdir", "in/cup.png"]]),
        cli("write-past-file-size-limit", "outputs", [*Q, "--json", "{tmp}/q.json"],
            "file too large", limits={"fsize": 1000}),
        cli("json-to-a-full-device", "outputs", [*Q, "--json", "{tmp}/dev/full"], "no space",
            [["mkdir", "dev"], ["device", "dev/full", 1, 7]]),
        # -- special files ---------------------------------------------------------------
        cli("json-is-a-socket", "special-files", [*Q, "--json", "{tmp}/in/sock"], "socket",
            [["socket", "in/sock"]]),
        cli("json-symlink-to-a-directory", "special-files", [*Q, "--json", "{tmp}/in/link"],
            "directory", [["mkdir", "in/d"], ["symlink", "in/link", "d"]]),
        cli("json-device-read-only", "special-files", [*Q, "--json", "{tmp}/dev/null"],
            "permission", [["mkdir", "dev"], ["device", "dev/null", 1, 3],
                           ["chmod", "dev/null", "444"]], non_root=True),
        # -- regions JSON read by render -------------------------------------------------
        render("render-centre-fractional", "centers[1]", centers=[28, 25.5, 33, 38]),
        render("render-centre-boolean", "centers[0]", centers=[True, 25, 33, 38]),
        render("render-centres-2d", "centers[0]", centers=[[28, 1], [25, 2], [33, 3], [38, 4]]),
        render("render-centres-empty", "centers", centers=[]),
        render("render-region-index-fractional", "regions[2][1]",
               regions=[[28], [25], [33, 5.5], [38]]),
        render("render-region-index-boolean", "regions[1][0]",
               regions=[[28], [True], [33], [38]]),
        render("render-region-index-negative", "regions[0][1]",
               regions=[[28, -3], [25], [33], [38]]),
        render("render-region-index-out-of-range", "regions[3][1]",
               regions=[[28], [25], [33], [38, 99999]]),
        render("render-region-not-a-list", "regions[0]", regions=[28, [25], [33], [38]]),
        render("render-regions-for-fewer-centres", "regions", regions=[[28], [25], [33]]),
        render("render-scale-negative", "parameters.scale", **{"parameters.scale": -1.0}),
        render("render-scale-nan", "parameters.scale", **{"parameters.scale": float("nan")}),
        render("render-scale-string", "parameters.scale", **{"parameters.scale": "1"}),
        render("render-cone-edges-string", "parameters.cone_edges",
               **{"parameters.cone_edges": "8"}),
        render("render-patch-radius-negative", "parameters.patch_radius",
               **{"parameters.patch_radius": -2}),
        render("render-parameters-a-string", "parameters", parameters="fast"),
        render("render-parameters-a-list", "parameters", parameters=[1, 2]),
        render("render-object-not-a-string", "object", object=5),
        render("render-object-missing", "object", object=None),
        render("render-nesting", "nested deeper",
               regions=[[28], [25], [33], [38]], mesh={"a": nest(20)}),
        cli("render-nesting-beyond-recursion", "render-json", RENDER, "nests too deeply",
            [["nested", "in/r.json", 200_000]]),
        cli("render-json-is-a-fifo", "render-json", RENDER, "not a regular file",
            [["fifo", "in/r.json"]]),
        cli("render-json-is-a-directory", "render-json", RENDER, "directory",
            [["mkdir", "in/r.json"]]),
        cli("render-json-not-utf8", "render-json", RENDER, "UTF-8",
            [["file", "in/r.json", "\udcff\udcfe{}"]]),
        cli("render-json-not-an-object", "render-json", RENDER, "object",
            [["file", "in/r.json", "[1, 2, 3]"]]),
        # -- numbers ---------------------------------------------------------------------
        cli("coordinates-overflow", "numbers",
            ["quality", "{bad}/huge_coordinates.obj", "--centers", "0,1,2", "-q"], "too large"),
        cli("scale-overflow", "numbers", [*Q, "--scale", "1e300"], "--scale"),
        cli("scale-overflow-regions", "numbers",
            ["regions", "{bad}/large_coordinates.obj", "--centers", "0,1,2", "-q", "--scale",
             "1e45"], "scale"),
        cli("scale-underflow", "numbers", [*Q, "--scale", "1e-300"], "scale"),
        cli("origin-overflow", "numbers", [*Q, "--origin", "1e300,0,0"], "origin"),
        cli("cone-edges-absurd", "numbers", [*Q, "--cone-edges", "100000000"], "--cone-edges"),
        cli("cone-edges-absurd-regions", "numbers", [*R, "--cone-edges", "20000"],
            "--cone-edges"),
        cli("verify-absurd", "numbers", [*R, "--verify", "1000000000"], "--verify"),
        cli("seed-negative", "numbers", [*R, "--verify", "5", "--seed", "-1"], "--seed"),
        cli("seed-fractional", "numbers", [*R, "--seed", "1.5"], "--seed"),
        cli("fallback-solver-unknown-simple", "numbers", [*R, "--fallback-solver", "nosuch"],
            "nosuch"),
        # -- meshes ----------------------------------------------------------------------
        cli("mesh-without-extension", "meshes", ["quality", "{tmp}/in/mesh", "--centers",
            CENTERS, "-q"], "in/mesh", [["copy", "in/mesh", "ok_icosphere.obj"]]),
        cli("mesh-is-a-fifo", "meshes", ["quality", "{tmp}/in/m.obj", "--centers", CENTERS,
            "-q"], "not a regular file", [["fifo", "in/m.obj"]]),
        cli("mesh-is-a-device", "meshes", ["quality", "{tmp}/in/zero.obj", "--centers", CENTERS,
            "-q"], "not a regular file", [["device", "in/zero.obj", 1, 5]]),
        cli("mesh-symlink-to-a-fifo", "meshes", ["regions", "{tmp}/in/m.stl", "--centers",
            CENTERS, "-q"], "not a regular file", [["fifo", "in/f"], ["symlink", "in/m.stl", "f"]]),
        cli("mesh-folder-named-obj", "meshes", ["quality", "{tmp}/in/d.obj", "--centers", CENTERS,
            "-q"], "directory", [["mkdir", "in/d.obj"]]),
        # -- the library API -------------------------------------------------------------
        api("api-surface-none", "compute_regions", "InputError", "none"),
        api("api-surface-scene", "compute_regions", "InputError", "scene"),
        api("api-surface-int", "compute_regions", "InputError", "int"),
        api("api-surface-list", "compute_regions", "InputError", "list"),
        api("api-quality-surface-none", "grasp_quality", "InputError", "none"),
        api("api-quality-surface-scene", "grasp_quality", "InputError", "scene"),
        api("api-task-a-string", "compute_regions", "InputError", task="ball"),
        api("api-task-a-dict", "compute_regions", "InputError", task={"radius": 0.1}),
        api("api-solver-opts-a-string", "compute_regions", "InputError", solver_opts="fast"),
        api("api-solver-opts-time-limit-zero", "compute_regions", "InputError",
            solver_opts={"time_limit": 0}),
        api("api-solver-opts-time-limit-negative", "compute_regions", "InputError",
            solver_opts={"time_limit": -5}, inclusion="exact"),
        api("api-solver-opts-time-limit-string", "compute_regions", "InputError",
            solver_opts={"time_limit": "1s"}),
        api("api-max-facets-zero-point-contact", "compute_regions", "InputError", max_facets=0),
        api("api-quality-max-facets-zero-point-contact", "grasp_quality", "InputError",
            max_facets=0),
        api("api-max-facets-a-string", "compute_regions", "InputError", max_facets="10"),
        api("api-alpha-and-tws-radius", "compute_regions", "InputError", alpha=0.5,
            tws_radius=0.1),
        api("api-parallel-a-string", "compute_regions", "InputError", parallel="yes"),
        api("api-progress-not-callable", "compute_regions", "InputError", progress=5),
        api("api-inclusion-not-a-string", "compute_regions", "InputError", inclusion=3),
        api("api-solver-not-a-string", "compute_regions", "InputError", solver=3,
            inclusion="exact"),
        api("api-fallback-solver-unknown-simple", "compute_regions", "BackendNotFound",
            fallback_solver="nosuch"),
        api("api-cone-edges-absurd", "compute_regions", "InputError", cone_edges=100_000_000),
        api("api-scale-overflow", "Surface.from_mesh", "InputError", "trimesh", scale=1e300),
        api("api-verify-family-seed-negative", "verify_family", "InputError", n=3, seed=-1),
        api("api-verify-family-absurd", "verify_family", "InputError", n=10**9),
    ]  # fmt: skip
    return out


def write_hardening(folder: Path) -> None:
    about = "hardening cases of the bad-input corpus; written by make_hardening.py"
    rows = ",\n".join(json.dumps(c, allow_nan=True) for c in cases())  # one case a line
    doc = json.dumps(DOC)
    text = f'{{"about": {json.dumps(about)},\n"render_doc": {doc},\n"cases": [\n{rows}\n]}}\n'
    (folder / "hardening.json").write_text(text)
    print(f"wrote {len(json.loads(text)['cases'])} hardening cases to {folder}")
