"""The hardening part of the bad-input corpus (``tests/data/bad/hardening.json``).

Outputs, special files, regions JSON read by ``render``, numbers, meshes and the library API
(see ``tests/data/bad/make_hardening.py`` for the manifest's fields). A command line case must
end with exit code 2, exactly one line ``icr-opt: error: ...`` naming what is wrong, no traceback
and no file left behind (nothing in its folder but what the case set up, no temporary file); an
API case must raise its exception class at the call. The command line runs in-process through
:func:`icr_opt.cli.main`, except the cases with a file size limit (a subprocess each).
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest

from icr_opt import exceptions
from icr_opt.cli import main

BAD = Path(__file__).parent / "data" / "bad"
MANIFEST = json.loads((BAD / "hardening.json").read_text())
CASES: list[dict[str, Any]] = MANIFEST["cases"]
GOOD = BAD / "ok_icosphere.obj"
CLASSES = {"outputs", "special-files", "render-json", "numbers", "meshes", "api"}
ROOT = os.geteuid() == 0


def test_the_manifest_covers_every_class() -> None:
    assert len(CASES) >= 40
    assert len({c["id"] for c in CASES}) == len(CASES)
    assert {c["class"] for c in CASES} == CLASSES
    for c in CASES:
        if c["class"] == "api":
            assert issubclass(getattr(exceptions, c["error"]), exceptions.ICRError), c
        else:
            assert c["argv"] and c["word"], c


# -- set-up --------------------------------------------------------------------------------


def _fill(x: Any, tmp: Path) -> Any:
    """Substitute the manifest's placeholders in every string of ``x``."""
    if isinstance(x, str):
        return (
            x.replace("{good}", str(GOOD))
            .replace("{bad}", str(BAD))
            .replace("{tmp}", str(tmp))
            .replace("{long}", "n" * 300)
            .replace("{deep}", "/".join(["d" * 250] * 17))
        )
    if isinstance(x, list):
        return [_fill(v, tmp) for v in x]
    if isinstance(x, dict):
        return {k: _fill(v, tmp) for k, v in x.items()}
    return x


def _doc(changes: dict[str, Any], tmp: Path) -> dict[str, Any]:
    doc = _fill(json.loads(json.dumps(MANIFEST["render_doc"])), tmp)
    for key, value in changes.items():
        top, _, sub = key.partition(".")
        if sub:
            doc[top][sub] = value
        elif value is None:
            doc.pop(top)
        else:
            doc[top] = value
    return doc


def _setup(case: dict[str, Any], tmp: Path, keep: list[Any]) -> None:
    for op, rel, *args in case.get("setup", []):
        p = tmp / rel
        if op != "chmod":
            p.parent.mkdir(parents=True, exist_ok=True)
        if op == "mkdir":
            p.mkdir(parents=True, exist_ok=True)
        elif op == "file":
            p.write_bytes(os.fsencode(args[0]))
        elif op == "copy":
            shutil.copy(BAD / args[0], p)
        elif op == "doc":
            p.write_text(json.dumps(_doc(args[0], tmp), allow_nan=True))
        elif op == "nested":
            p.write_text("[" * args[0] + "]" * args[0])
        elif op == "fifo":
            os.mkfifo(p)
        elif op == "socket":
            s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            s.bind(str(p))
            keep.append(s)
        elif op == "symlink":
            p.symlink_to(args[0])
        elif op == "chmod":
            p.chmod(int(args[0], 8))
        elif op == "device":
            if not ROOT:
                pytest.skip("making a device node needs root")
            os.mknod(p, stat.S_IFCHR | 0o666, os.makedev(args[0], args[1]))
        else:  # pragma: no cover
            raise AssertionError(op)


def _tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _our_temporaries() -> set[str]:
    """Temporary files of this process in the system temp folder (special-file buffers)."""
    prefix = f".icr-{os.getpid()}-"
    return {n for n in os.listdir(tempfile.gettempdir()) if n.startswith(prefix)}


def _unlock(folder: Path) -> None:
    for p in [folder, *folder.rglob("*")]:
        if p.is_dir() and not p.is_symlink():
            p.chmod(0o755)


# -- command line ----------------------------------------------------------------------------

CLI = [c for c in CASES if c["class"] != "api"]


@pytest.mark.parametrize("case", CLI, ids=[c["id"] for c in CLI])
def test_a_bad_command_line_is_one_error_line(
    case: dict[str, Any],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if case.get("non_root") and ROOT:
        pytest.skip("root may write a read-only device")
    monkeypatch.delenv("ICR_OPT_DEBUG", raising=False)
    monkeypatch.chdir(tmp_path)
    keep: list[Any] = []
    _setup(case, tmp_path, keep)
    before, temps = _tree(tmp_path), _our_temporaries()
    argv = _fill(case["argv"], tmp_path)
    try:
        if "limits" in case:
            rc, out, err = _subprocess(argv, case["limits"])
        else:
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse's own exits must not happen either
                rc = exc.code if isinstance(exc.code, int) else 1
            cap = capsys.readouterr()
            out, err = cap.out, cap.err
        lines = err.splitlines()
        assert "Traceback" not in out + err, err
        assert rc == 2, (rc, err)
        assert len(lines) == 1 and lines[0].startswith("icr-opt: error: "), err
        assert case["word"].lower() in lines[0].lower(), (case["word"], lines[0])
        _unlock(tmp_path)
        assert _tree(tmp_path) == before, sorted(_tree(tmp_path) - before)
        assert _our_temporaries() == temps
    finally:
        for s in keep:
            s.close()
        _unlock(tmp_path)


def _subprocess(argv: list[str], limits: dict[str, int]) -> tuple[int, str, str]:
    def limit() -> None:
        n = limits["fsize"]
        resource.setrlimit(resource.RLIMIT_FSIZE, (n, n))

    env = {k: v for k, v in os.environ.items() if k != "ICR_OPT_DEBUG"}
    proc = subprocess.run(
        [sys.executable, "-m", "icr_opt.cli", *argv],
        capture_output=True, text=True, timeout=120, env=env, preexec_fn=limit,
    )  # fmt: skip
    return proc.returncode, proc.stdout, proc.stderr


# -- the library API -------------------------------------------------------------------------

API = [c for c in CASES if c["class"] == "api"]


@pytest.fixture(scope="module")
def good_surface() -> Any:
    from icr_opt.surface import Surface

    return Surface.load(GOOD)


@pytest.fixture(scope="module")
def good_regions(good_surface: Any) -> Any:
    from icr_opt.regions import compute_regions

    return compute_regions(good_surface, [28, 25, 33, 38])


def _surface(kind: str, good: Any) -> Any:
    import trimesh

    return {
        "good": good,
        "path": str(GOOD),
        "none": None,
        "scene": trimesh.Scene([trimesh.creation.box()]),
        "int": 7,
        "list": [[0, 0, 0], [1, 0, 0]],
        "trimesh": trimesh.load(GOOD, process=False, force="mesh"),
    }[kind]


@pytest.mark.parametrize("case", API, ids=[c["id"] for c in API])
def test_a_bad_library_call_raises_at_the_call(
    case: dict[str, Any], good_surface: Any, request: pytest.FixtureRequest
) -> None:
    from icr_opt.api import grasp_quality
    from icr_opt.regions import compute_regions
    from icr_opt.surface import Surface

    spec = case["api"]
    error = getattr(exceptions, case["error"])
    kw = dict(spec["kwargs"])
    surface = _surface(spec["surface"], good_surface)
    centers = [28, 25, 33, 38]
    with pytest.raises(exceptions.ICRError) as info:
        if spec["call"] == "compute_regions":
            compute_regions(surface, centers, **kw)
        elif spec["call"] == "grasp_quality":
            grasp_quality(surface, centers, **kw)
        elif spec["call"] == "Surface.from_mesh":
            Surface.from_mesh(surface, **kw)
        elif spec["call"] == "verify_family":
            request.getfixturevalue("good_regions").verify_family(**kw)
        else:  # pragma: no cover
            raise AssertionError(spec["call"])
    assert isinstance(info.value, error), (type(info.value), info.value)
    assert str(info.value).strip()


def test_the_library_accepts_a_surface_a_trimesh_and_a_path(good_surface: Any) -> None:
    import trimesh

    from icr_opt.api import grasp_quality
    from icr_opt.regions import compute_regions

    centers = [28, 25, 33, 38]
    sizes = {
        kind: compute_regions(surface, centers).sizes
        for kind, surface in (
            ("surface", good_surface),
            ("trimesh", trimesh.load(GOOD, process=False, force="mesh")),
            ("path", str(GOOD)),
            ("pathlike", GOOD),
        )
    }
    assert len({tuple(s) for s in sizes.values()}) == 1, sizes
    assert grasp_quality(str(GOOD), centers)["prototype"]["force_closure"] is True
