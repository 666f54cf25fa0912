"""The bad-input corpus (``tests/data/bad/cases.json``), through the library and the CLI.

Every case must give a clear :class:`icr_opt.exceptions.ICRError` from the library, and from
every CLI command that takes a mesh (``quality``, ``regions`` and ``render``, which reads a
regions JSON naming the mesh) exit code 2, exactly one line on stderr, no traceback and no
output file. The CLI runs in-process through :func:`icr_opt.cli.main` so the whole corpus takes
seconds; a few real subprocess runs show that nothing else reaches a real terminal.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from icr_opt import exceptions
from icr_opt.cli import main

BAD = Path(__file__).parent / "data" / "bad"
CORPUS = json.loads((BAD / "cases.json").read_text())
CASES: list[dict[str, Any]] = CORPUS["cases"]
CONVENTION_KEYS = ("conventions", "origin", "normals", "patch_metric", "center_wrench")


def mesh_spec(case: dict[str, Any]) -> str:
    m = case["mesh"]
    return m if m.startswith(("builtin:", "ycb:")) else str(BAD / m)


def test_corpus_is_big_enough_and_its_files_are_small() -> None:
    assert len(CASES) >= 25
    assert len({c["id"] for c in CASES}) == len(CASES)
    for c in CASES:
        assert hasattr(exceptions, c["error"]), c
        assert issubclass(getattr(exceptions, c["error"]), exceptions.ICRError), c
        assert set(c["commands"]) <= {"quality", "regions", "render"}, c
    for f in BAD.iterdir():
        assert f.stat().st_size < 20_000, f
    kinds = {c["id"] for c in CASES}
    for need in ("empty-obj", "empty-stl", "empty-ply", "truncated-obj", "truncated-stl",
                 "truncated-ply", "garbage-obj", "garbage-stl", "garbage-ply", "nan-obj",
                 "missing-vertex-obj", "single-triangle-obj", "centre-duplicate",
                 "centre-out-of-range", "centre-negative", "mu-zero", "cone-edges-2",
                 "patch-radius-negative", "alpha-zero", "alpha-above-one", "unknown-profile",
                 "unknown-backend"):  # fmt: skip
        assert need in kinds, need


# -- library ---------------------------------------------------------------------------------


def _call(fn: Any, *args: Any, **kw: Any) -> Any:
    """Call ``fn`` with the keyword arguments it takes (a case lists them all at once)."""
    params = inspect.signature(fn).parameters
    return fn(*args, **{k: v for k, v in kw.items() if k in params})


def _library(case: dict[str, Any], command: str, tmp_path: Path) -> None:
    from icr_opt.api import grasp_quality
    from icr_opt.conventions import Conventions
    from icr_opt.datasets import load_surface
    from icr_opt.regions import compute_regions

    kw = dict(case["lib"])
    if command == "render":
        from icr_opt.demo import render_saved

        doc = {"object": mesh_spec(case), "centers": [0], "regions": [[0]], "parameters": {}}
        src = tmp_path / "regions.json"
        src.write_text(json.dumps(doc))
        render_saved(str(src), str(tmp_path / "out.png"), str(tmp_path / "out.ply"))
        return
    conv_kw = {k: kw.pop(k) for k in CONVENTION_KEYS if k in kw}
    profile = conv_kw.pop("conventions", "paper")
    conv = Conventions.from_profile(profile, **conv_kw)
    surf = load_surface(mesh_spec(case), conv, scale=kw.pop("scale", 1.0))
    centers = kw.pop("centers")
    if command == "regions":
        _call(compute_regions, surf, centers, **kw)
    else:
        _call(grasp_quality, surf, centers, **kw)


LIBRARY = [
    pytest.param(
        c,
        cmd,
        id=f"{c['id']}-{cmd}",
        marks=[pytest.mark.xfail(reason=c["lib_bug"], strict=False)] if c.get("lib_bug") else [],
    )
    for c in CASES
    for cmd in c.get("lib_commands", c["commands"])
]


@pytest.mark.parametrize("case, command", LIBRARY)
def test_library_raises_a_clear_icr_error(case: dict, command: str, tmp_path: Path) -> None:
    error = getattr(exceptions, case["error"])
    with pytest.raises(exceptions.ICRError) as info:
        _library(case, command, tmp_path)
    assert isinstance(info.value, error), (type(info.value), info.value)
    assert str(info.value).strip(), "an empty error message"
    assert not list(tmp_path.glob("out.*"))


# -- command line, in-process ----------------------------------------------------------------


def _argv(case: dict[str, Any], command: str, out: Path) -> list[str]:
    if command == "render":
        doc = {"object": mesh_spec(case), "centers": [0], "regions": [[0]], "parameters": {}}
        src = out.parent / "in" / "regions.json"
        src.parent.mkdir(exist_ok=True)
        src.write_text(json.dumps(doc))
        return ["render", str(src), "--png", str(out.with_suffix(".png")),
                "--ply", str(out.with_suffix(".ply"))]  # fmt: skip
    return [command, mesh_spec(case), *case["cli"], "--json", str(out), "--quiet"]


def _outputs(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.name != "in")


def test_every_mesh_command_on_the_whole_corpus(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each case, with each command it applies to: exit 2, one stderr line, no output file."""
    monkeypatch.delenv("ICR_OPT_DEBUG", raising=False)
    tried = failures = 0
    report = []
    for case in CASES:
        for command in case["commands"]:
            folder = tmp_path / f"{case['id']}-{command}"
            folder.mkdir()
            out = folder / "out.json"
            argv = _argv(case, command, out)
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse's own exits must not happen either
                rc = exc.code if isinstance(exc.code, int) else 1
            cap = capsys.readouterr()
            tried += 1
            lines = cap.err.splitlines()
            ok = (
                rc == 2
                and len(lines) == 1
                and lines[0].startswith("icr-opt: error: ")
                and "Traceback" not in cap.err + cap.out
                and not _outputs(folder)
            )
            if not ok:
                failures += 1
                report.append(f"{case['id']} {command}: rc {rc}, stderr {cap.err!r}, "
                              f"files {_outputs(folder)}")  # fmt: skip
    assert tried >= 100
    assert not failures, "\n".join(report)


# -- command line, real processes ------------------------------------------------------------


def _icr(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env.pop("ICR_OPT_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "icr_opt.cli", *args],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip


SUBPROCESS = ["garbage-stl", "nan-ply", "mu-not-a-number", "max-facets-exceeded"]


@pytest.mark.parametrize("case_id", SUBPROCESS)
def test_a_real_terminal_sees_one_line(case_id: str, tmp_path: Path) -> None:
    case = next(c for c in CASES if c["id"] == case_id)
    command = case["commands"][-1] if case_id == "garbage-stl" else case["commands"][0]
    out = tmp_path / "out.json"
    proc = _icr(*_argv(case, command, out))
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("icr-opt: error: "), proc.stderr
    assert not _outputs(tmp_path), _outputs(tmp_path)


def test_error_messages_say_what_is_wrong(capsys: pytest.CaptureFixture[str]) -> None:
    """A few messages, word for word where it matters."""
    expect = {
        "single-triangle-obj": "single triangle",
        "missing-vertex-obj": "does not exist",
        "nan-obj": "non-finite",
        "empty-stl": "empty",
        "centre-duplicate": "more than once",
        "alpha-above-one": "--alpha",
        "unknown-profile": "invalid choice",
        "max-facets-exceeded": "facets",
        "centre-with-undefined-normal": "undefined normal",
    }
    for case in CASES:
        if case["id"] in expect:
            rc = main([case["commands"][-1] if case["commands"] == ["regions"] else "regions",
                       mesh_spec(case), *case["cli"], "--quiet"])  # fmt: skip
            err = capsys.readouterr().err
            assert rc == 2 and expect[case["id"]] in err, (case["id"], err)


def test_nan_literals_survive_the_manifest() -> None:
    mu = next(c for c in CASES if c["id"] == "mu-nan")["lib"]["mu"]
    assert math.isnan(mu)
