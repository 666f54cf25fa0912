"""The ``icr-opt`` command line, driven through a real subprocess.

Every bad input must end as exit code 2 with one line ``icr-opt: error: ...`` on stderr, no
traceback and no output file. The good paths check the JSON documents, the help pages and that
the command line starts without cvxpy.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DATA, requires_reference

SPHERE = DATA / "sphere.obj"
CENTERS = "227,274,972,1119"
#: the sphere's reference vector (point contacts), as in vectors.json
GOOD = [
    "--centers", CENTERS, "--conventions", "icrcpp", "--mu", "0.8", "--cone-edges", "6",
]  # fmt: skip
TWS = ["--tws-radius", "0.038291"]


def icr(*args: str | os.PathLike[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env.pop("ICR_OPT_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "icr_opt.cli", *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env=env,
    )  # fmt: skip


def assert_one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, f"expected one stderr line, got {len(lines)}:\n{proc.stderr}"
    line = lines[0]
    assert line.startswith("icr-opt: error:") and line[len("icr-opt: error:") :].strip(), line
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    return line


# -- bad input -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bad_meshes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("meshes")
    junk = bytes(range(256)) * 8 + b"\x00\xff garbage \x89PNG\r\n"
    (d / "junk.obj").write_bytes(junk)
    (d / "junk.stl").write_bytes(junk)
    (d / "badface.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    (d / "vertices_only.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    (d / "empty.obj").write_text("")
    return d


def _sphere(*extra: str) -> tuple[str, ...]:
    return ("regions", str(SPHERE), *GOOD, *extra)


def case(id: str, argv: tuple[str, ...], word: str, **kw: object) -> object:
    """A bad-input case: ``argv`` after ``icr-opt`` (``{d}`` = the bad-mesh folder) and a word
    the error message must contain."""
    return pytest.param(argv, word, id=id, **kw)


def sphere_with(centers: str) -> tuple[str, ...]:
    return ("regions", str(SPHERE), *GOOD[2:], *TWS, "--centers", centers)


NO_DEMO = pytest.mark.skipif(
    importlib.util.find_spec("icr_opt.demo") is None, reason="icr_opt.demo not written yet"
)

BAD_INPUT = [
    case("missing-file", ("regions", "{d}/no_such_mesh.obj", "--centers", "0,1,2"), "not found"),
    case("garbage-obj", ("regions", "{d}/junk.obj", "--centers", "0,1,2"), "junk.obj"),
    case("garbage-stl", ("regions", "{d}/junk.stl", "--centers", "0,1,2"), "junk.stl"),
    case("face-past-last-vertex", ("regions", "{d}/badface.obj", "--centers", "0,1,2"), "badface"),
    case("vertices-only", ("regions", "{d}/vertices_only.obj", "--centers", "0,1,2"), "empty"),
    case("empty-file", ("regions", "{d}/empty.obj", "--centers", "0,1,2"), "empty"),
    case("centre-out-of-range", sphere_with("227,274,972,5000"), "out of range"),
    case("centre-negative", sphere_with("227,274,972,-1"), "out of range"),
    case("centre-duplicate", sphere_with("227,274,972,972"), "more than once"),
    case("centres-not-integers", ("regions", str(SPHERE), "--centers", "a,b"), "centers"),
    case("centres-missing", ("regions", str(SPHERE)), "centers"),
    case("two-fingers-not-fc", sphere_with("227,274"), "force closure"),
    case("adjacent-fingers-not-fc", sphere_with("0,1,2,3"), "force closure"),
    case("mu-zero", _sphere("--mu", "0"), "--mu"),
    case("mu-negative", _sphere("--mu", "-1"), "--mu"),
    case("mu-nan", _sphere("--mu", "nan"), "--mu"),
    case("cone-edges-2", _sphere("--cone-edges", "2"), "--cone-edges"),
    case("patch-radius-negative", _sphere("--patch-radius", "-1"), "--patch-radius"),
    case("alpha-zero", _sphere("--alpha", "0"), "--alpha"),
    case("alpha-too-big", _sphere("--alpha", "1.5"), "--alpha"),
    case("alpha-and-tws", _sphere("--alpha", "0.5", *TWS), "--alpha"),
    case("tws-radius-zero", _sphere("--tws-radius", "0"), "--tws-radius"),
    case("tws-larger-than-gws", _sphere("--tws-radius", "10"), "grasp wrench space"),
    case("unknown-solver", _sphere(*TWS, "--solver", "nosuch"), "highs"),
    case(
        "unknown-solver-exact", _sphere(*TWS, "--solver", "nosuch", "--inclusion", "exact"), "highs"
    ),
    case("verify-negative", _sphere(*TWS, "--verify", "-1"), "--verify"),
    case("json-folder-missing", _sphere(*TWS, "--json", "{d}/no/such/dir/out.json"), "folder"),
    case("unknown-option", _sphere(*TWS, "--bogus"), "--bogus"),
    case("unknown-inclusion", _sphere(*TWS, "--inclusion", "magic"), "inclusion"),
    case("unknown-command", ("nosuchcommand",), "nosuchcommand"),
    case("quality-missing-file", ("quality", "{d}/nothing.obj", "--centers", "0,1,2"), "not found"),
    case("quality-mu-zero", ("quality", str(SPHERE), *GOOD, "--mu", "0"), "--mu"),
    case(
        "quality-centre-out-of-range", ("quality", str(SPHERE), "--centers", "1,2,99999"), "range"
    ),
    case("render-needs-an-output", ("render", "{d}/whatever.json"), "--png", marks=NO_DEMO),
]


@requires_reference
@pytest.mark.parametrize("argv, word", BAD_INPUT)
def test_bad_input_is_one_error_line(
    argv: tuple[str, ...], word: str, bad_meshes: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out.json"
    args = [a.replace("{d}", str(bad_meshes)) for a in argv]
    if "--json" not in args and args[0] in ("regions", "quality"):
        args += ["--json", str(out)]
    if args[0] in ("regions", "quality"):
        args += ["--quiet"]  # progress lines are not part of the error contract
    proc = icr(*args)
    line = assert_one_error_line(proc)
    assert word.lower() in line.lower(), line
    assert not out.exists()
    assert not any(tmp_path.iterdir()), list(tmp_path.iterdir())  # no stray temporary file


@requires_reference
@pytest.mark.parametrize(
    "centers, extra",
    [
        pytest.param("227,274,972,5000", TWS, id="centre-out-of-range"),
        pytest.param("227,274", TWS, id="not-force-closure"),
        pytest.param(CENTERS, ["--tws-radius", "10"], id="tws-larger-than-gws"),
    ],
)
def test_error_after_progress_is_the_last_line(
    centers: str, extra: list[str], tmp_path: Path
) -> None:
    """Without --quiet a progress line may come first; the error is still one, and last."""
    out = tmp_path / "out.json"
    proc = icr("regions", SPHERE, *GOOD[2:], "--centers", centers, *extra, "--json", out)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines and lines[-1].startswith("icr-opt: error:"), proc.stderr
    assert sum("error" in ln for ln in lines) == 1, proc.stderr
    assert all(ln.startswith("icr-opt: ") for ln in lines), proc.stderr
    assert not out.exists()


# -- good paths ------------------------------------------------------------------------------

SUBCOMMANDS = ["quality", "regions", "backends", "objects", "demo", "render"]


@pytest.mark.parametrize("command", [None, *SUBCOMMANDS])
def test_help_has_an_example(command: str | None) -> None:
    proc = icr(*([command] if command else []), "--help")
    assert proc.returncode == 0, proc.stderr
    assert "example" in proc.stdout
    assert proc.stderr == ""


@requires_reference
def test_regions_json_on_stdout() -> None:
    proc = icr("regions", SPHERE, *GOOD, *TWS, "--inclusion", "simple", "--json", "-")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # stdout holds the JSON only; the table goes to stderr
    for key in (
        "object", "conventions", "parameters", "centers", "patch_sizes", "prototype", "gws",
        "regions", "timings",
    ):  # fmt: skip
        assert key in doc, key
    assert doc["centers"] == [227, 274, 972, 1119]
    assert doc["parameters"]["mu"] == 0.8 and doc["parameters"]["cone_edges"] == 6
    assert doc["prototype"]["force_closure"] is True
    assert len(doc["regions"]) == 4
    for c, region in zip(doc["centers"], doc["regions"], strict=True):
        assert c in region and region == sorted(region)
    # the icrcpp reference (simple inclusion, point contacts) on the sphere
    assert [len(r) for r in doc["regions"]] == [101, 33, 62, 26]


@requires_reference
def test_exact_regions_with_and_without_certificates() -> None:
    # the sphere's exact reference vector, with the compiled certificates (the default) and with
    # every LP on the solver (--no-certify): the same regions; the JSON says which ran
    docs = []
    for extra in ((), ("--no-certify",)):
        proc = icr("regions", SPHERE, *GOOD, *TWS, "--inclusion", "exact", "--json", "-", *extra)
        assert proc.returncode == 0, proc.stderr
        docs.append(json.loads(proc.stdout))
    on, off = docs
    assert on["regions"] == off["regions"]
    assert [len(r) for r in on["regions"]] == [137, 43, 86, 33]
    stats_on, stats_off = on["inclusion_stats"], off["inclusion_stats"]
    assert sum(s["certified"] for s in stats_on) > 0 and sum(s["solved"] for s in stats_on) == 0
    assert sum(s["certified"] for s in stats_off) == 0 and sum(s["solved"] for s in stats_off) > 0
    assert "certify" not in on["parameters"] and off["parameters"]["certify"] is False


@requires_reference
def test_quality_json_file(tmp_path: Path) -> None:
    out = tmp_path / "quality.json"
    proc = icr("quality", SPHERE, *GOOD, "--json", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    doc = json.loads(out.read_text())
    for key in ("prototype", "gws", "conventions", "parameters"):
        assert key in doc, key
    assert doc["prototype"]["force_closure"] is True
    assert [p.name for p in tmp_path.iterdir()] == ["quality.json"]  # atomic: no temp left


@requires_reference
@pytest.mark.parametrize(
    "centers",
    [
        pytest.param("227,274", id="flat"),
        pytest.param("0,1,2,3", id="origin-outside"),
    ],
)
def test_quality_of_a_grasp_without_force_closure_is_an_answer(
    centers: str, tmp_path: Path
) -> None:
    """STYLE.md: a grasp that is not force closure returns quality 0, force_closure false."""
    out = tmp_path / "quality.json"
    proc = icr("quality", SPHERE, *GOOD[2:], "--centers", centers, "--json", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["prototype"]["force_closure"] is False
    assert doc["gws"]["force_closure"] is False and doc["gws"]["epsilon_lp"] == 0


def test_backends_lists_highs_and_clarabel() -> None:
    proc = icr("backends")
    assert proc.returncode == 0, proc.stderr
    names = {line.split()[0] for line in proc.stdout.splitlines()[1:] if line.strip()}
    assert {"highs", "clarabel"} <= names, proc.stdout


def test_version() -> None:
    proc = icr("--version")
    assert proc.returncode == 0 and proc.stdout.strip()


# -- start-up cost ---------------------------------------------------------------------------


def test_import_is_light() -> None:
    code = (
        "import icr_opt, sys; "
        "assert 'cvxpy' not in sys.modules and 'scipy.spatial' not in sys.modules, "
        "sorted(m for m in sys.modules if m.startswith(('cvxpy', 'scipy')))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def test_help_does_not_import_cvxpy() -> None:
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "icr_opt.cli", "--help"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0
    imported = [ln.rsplit("|", 1)[-1].strip() for ln in proc.stderr.splitlines() if "|" in ln]
    assert "icr_opt" in imported  # the import log is really there
    assert not any(m.split(".")[0] == "cvxpy" for m in imported), "cvxpy imported by --help"


# -- warnings and the reliability options -----------------------------------------------------


def test_warnings_are_one_line_each_and_quiet_silences_them(tmp_path: Path) -> None:
    """A degenerate mesh is answered with one ``icr-opt: warning:`` line per finding."""
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=1)
    mid = (m.vertices[0] + m.vertices[1]) / 2  # only in a zero-area face: no normal
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in [*m.vertices, mid]]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in [*m.faces, (0, 1, 42)]]
    mesh = tmp_path / "stray.obj"
    mesh.write_text("\n".join(lines) + "\n")
    out = tmp_path / "q.json"
    proc = icr("quality", mesh, "--centers", "28,25,33,38", "--json", out)
    assert proc.returncode == 0, proc.stderr
    warn = [ln for ln in proc.stderr.splitlines() if ln.startswith("icr-opt: warning:")]
    assert len(warn) == 2, proc.stderr
    assert "zero area" in warn[0] and "undefined normals" in warn[1], proc.stderr
    assert all(ln.startswith("icr-opt: ") for ln in proc.stderr.splitlines()), proc.stderr
    doc = json.loads(out.read_text())
    assert doc["mesh"]["undefined_normals"] == 1 and len(doc["warnings"]) == 2
    quiet = icr("quality", mesh, "--centers", "28,25,33,38", "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr


@pytest.mark.parametrize("command", ["quality", "regions"])
def test_reliability_options_are_documented(command: str) -> None:
    proc = icr(command, "--help")
    assert "--fix-normals" in proc.stdout and "--max-facets" in proc.stdout


def test_backends_shows_the_compiled_certificate_stage_first() -> None:
    lines = icr("backends").stdout.splitlines()
    assert lines[1].startswith("(compiled certificates)")
    assert "Farkas" in "\n".join(lines) and "checked against the problem's data" in "\n".join(lines)
