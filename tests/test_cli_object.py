"""The command line for one's own object: ``prototype``, ``inspect``, ``--points`` / ``--near`` /
``--prototype auto``, the checks before a run, ``--task*`` and ``--soft-mu``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, requires_reference

SPHERE = DATA / "sphere.obj"
ICRCPP = ["--conventions", "icrcpp", "--mu", "0.8", "--cone-edges", "6"]
CENTERS = ["--centers", "227,274,972,1119"]

pytestmark = requires_reference


def icr(*args: str | os.PathLike[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env.pop("ICR_OPT_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "icr_opt.cli", *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env=env,
    )  # fmt: skip


def in_process(capsys: pytest.CaptureFixture[str], *args: str | os.PathLike[str]) -> str:
    """Run the CLI in this process (no start-up cost) and return its one error line."""
    from icr_opt.cli import main

    capsys.readouterr()
    rc = main([str(x) for x in args])
    err = capsys.readouterr().err
    return error_line(subprocess.CompletedProcess([], rc, "", err))


def error_line(proc: subprocess.CompletedProcess[str]) -> str:
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("icr-opt: error:")]
    assert len(lines) == 1, proc.stderr
    return lines[0]


# -- inspect -----------------------------------------------------------------------------------


def test_inspect_reports_and_exports_as_indexed(tmp_path: Path) -> None:
    import trimesh

    from icr_opt.surface import Surface

    out = tmp_path / "loaded.ply"
    proc = icr("inspect", SPHERE, "--export", out, "--json", tmp_path / "i.json")
    assert proc.returncode == 0, proc.stderr
    assert "vertices         1178" in proc.stdout
    assert "units guess      millimetres" in proc.stdout
    assert "edge lengths" in proc.stdout
    doc = json.loads((tmp_path / "i.json").read_text())
    assert doc["vertices"] == 1178 and doc["faces"] == 2352 and doc["components"] == 1
    assert doc["watertight"] is True and doc["units_guess"] == "mm"
    e = doc["edges"]
    assert 0 < e["min"] <= e["median"] <= e["max"]
    again = trimesh.load(out, process=False)
    assert np.allclose(np.asarray(again.vertices), Surface.load(SPHERE, "icrcpp").vertices)


def test_inspect_metres_and_bad_export(tmp_path: Path) -> None:
    proc = icr("inspect", SPHERE, "--scale", "0.001")
    assert proc.returncode == 0 and "metres  (use --scale 1000" in proc.stdout
    assert "must end" not in error_line(icr("inspect", SPHERE, "--export", tmp_path / "x.obj"))
    assert not (tmp_path / "x.obj").exists()


# -- the centres -------------------------------------------------------------------------------


def test_points_are_snapped_and_reported(tmp_path: Path) -> None:
    from icr_opt.surface import Surface

    V = Surface.load(SPHERE, "icrcpp").vertices
    idx = [227, 274, 972, 1119]
    pts = ";".join(",".join(f"{x + 0.01:.6f}" for x in V[i]) for i in idx)
    proc = icr("quality", SPHERE, *ICRCPP, "--points", pts, "--json", tmp_path / "q.json")
    assert proc.returncode == 0, proc.stderr
    assert (
        proc.stderr.count("-> vertex") == 4 and "-> vertex 227 at distance 0.01732" in proc.stderr
    )
    doc = json.loads((tmp_path / "q.json").read_text())
    assert doc["centers"] == idx
    ps = doc["prototype_search"]
    assert ps["method"] == "points" and ps["snapped"] == idx
    assert np.allclose(ps["snap_distances"], 0.01 * np.sqrt(3), atol=1e-5)


@pytest.mark.parametrize(
    "args, match",
    [
        (["--centers", "1,2,3", "--near", "0,0,25"], "one way"),
        (["--points", "0,0,0;0,0,0.1"], "same vertex"),
        (["--points", "1,2"], "x,y,z"),
        (["--fingers", "3"], "--prototype auto"),
        (["--window", "3", *CENTERS], "--near"),
        (["--prototype", "auto", "--fingers", "1"], "--fingers"),
        ([], "--points"),
    ],
)
def test_prototype_choice_errors(capsys, args: list[str], match: str) -> None:
    line = in_process(capsys, "quality", SPHERE, *ICRCPP, *args)
    assert match in line


@pytest.mark.parametrize(
    "args, match",
    [
        (["--seed", "-1"], "--seed must be a non-negative integer, not -1"),
        (["--samples", "0"], "--samples and --starts must be >= 1"),
        (["--samples", "100000000000"], "--samples must be at most 1000000, got 100000000000"),
        (["--starts", "1000001"], "--starts must be at most 100000"),
    ],
)
def test_prototype_command_bad_numbers(capsys, args: list[str], match: str) -> None:
    assert match in in_process(capsys, "prototype", "builtin:cup", "--quiet", *args)


def test_prototype_command_global_and_near(tmp_path: Path) -> None:
    proc = icr("prototype", SPHERE, *ICRCPP, "--fingers", "3", "--samples", "60", "--starts", "1",
               "--json", tmp_path / "p.json")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["prototype"]["force_closure"] and len(doc["centers"]) == 3
    assert doc["prototype_search"]["method"] == "global"
    assert "d_I" in proc.stdout and "centres" in proc.stdout
    near = "0,0,25;0,0,-25;25,0,0"
    proc = icr("prototype", SPHERE, *ICRCPP, "--near", near, "--window", "8", "--json", "-")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    ps = doc["prototype_search"]
    assert ps["method"] == "near" and len(ps["snapped"]) == 3 and ps["window"] == 8
    assert proc.stderr.count("at distance") == 3


def test_regions_with_prototype_auto(tmp_path: Path) -> None:
    proc = icr("regions", SPHERE, *ICRCPP, "--prototype", "auto", "--fingers", "3",
               "--patch-radius", "4", "--json", tmp_path / "r.json", "-q")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["prototype_search"]["method"] == "global"
    assert doc["prototype"]["force_closure"] and len(doc["regions"]) == 3


# -- checks before the work --------------------------------------------------------------------


def test_radius_larger_than_object_refused_even_quiet() -> None:
    line = error_line(icr("quality", SPHERE, *ICRCPP, *CENTERS, "--patch-radius", "100", "-q"))
    assert "larger than the object" in line and "--force" in line
    line = error_line(
        icr("quality", SPHERE, *ICRCPP, *CENTERS, "--scale", "0.001", "--patch-radius", "3", "-q")
    )
    assert "--scale 1000" in line


def test_scale_hint_warning(capsys) -> None:
    # diagonal 0.86 and r = 0.6: the patches cover the sphere, so --max-facets stops the hull
    args = [*CENTERS, "--scale", "0.01", "--patch-radius", "0.6", "--max-facets", "1"]
    assert "max_facets = 1" in in_process(capsys, "quality", SPHERE, *ICRCPP, *args)
    capsys.readouterr()
    from icr_opt.cli import main

    main(["quality", str(SPHERE), *ICRCPP, *args])
    assert "warning: the mesh looks like metres" in capsys.readouterr().err


def test_hull_above_memory_refused_before_work() -> None:
    args = ["quality", SPHERE, *ICRCPP, *CENTERS, "--patch-radius", "80", "--cone-edges", "200"]
    line = error_line(icr(*args, "-q", timeout=60))
    assert "memory available" in line and "--max-facets" in line


def test_max_facets_guards_point_contacts() -> None:
    proc = icr("quality", SPHERE, *ICRCPP, *CENTERS, "--cone-edges", "200", "--max-facets", "10",
               timeout=60)  # fmt: skip
    assert "max_facets = 10" in error_line(proc)


def test_coarse_mesh_warning() -> None:
    proc = icr("quality", SPHERE, *ICRCPP, *CENTERS, "--patch-radius", "1")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("longer than the patch radius 1") >= 3


# -- task and fingertip ------------------------------------------------------------------------


def test_regions_task_file_and_soft_mu(tmp_path: Path) -> None:
    T = np.vstack([np.eye(6), -np.eye(6)]) * 0.002
    (tmp_path / "task.csv").write_text("\n".join(",".join(map(str, r)) for r in T))
    proc = icr("regions", SPHERE, *ICRCPP, *CENTERS, "--task", tmp_path / "task.csv",
               "--soft-mu", "0.3", "--json", tmp_path / "r.json", "-q")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["parameters"]["task"] == {"source": "file", "file": str(tmp_path / "task.csv"),
                                         "wrenches": 12}  # fmt: skip
    assert doc["task"]["kind"] == "polytope" and doc["task"]["margin"] > 0
    assert doc["parameters"]["soft_mu"] == 0.3
    assert doc["gws"]["wrenches"] == 4 * (6 + 1 + 2)  # L + centre + 2 soft
    assert "TWS polytope" in proc.stdout


def test_regions_task_gravity(tmp_path: Path) -> None:
    proc = icr("regions", SPHERE, *ICRCPP, *CENTERS, "--task-gravity", "0.01,0,1,0",
               "--task-disturbance", "0.01,0.1", "--grip-force", "20", "--json", "-", "-q")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    t = doc["parameters"]["task"]
    assert t["source"] == "gravity" and t["mass"] == 0.01 and t["direction"] == [0, 1, 0]
    assert t["grip_force"] == 20 and t["disturbance_force_N"] == 0.01
    assert doc["task"]["kind"] == "gravity" and doc["task"]["margin"] >= 0


@pytest.mark.parametrize(
    "args, match",
    [
        (["--task-gravity", "abc"], "--task-gravity"),
        (["--task-gravity", "1,0,0,0"], "direction"),
        (["--task-gravity", "-1"], "mass"),
        (["--task-gravity", "0.1"], "needs --grip-force NEWTONS"),
        (["--task-gravity", "0.1", "--grip-force", "0"], "--grip-force must be > 0"),
        (["--grip-force", "10"], "--task-gravity"),
        (["--task-disturbance", "1,1"], "--task-gravity"),
        (["--task-gravity", "0.1", "--alpha", "0.5"], "--alpha"),
        (["--task", "missing.json"], "not found"),
        (["--task", "missing.json", "--task-gravity", "1"], "not both"),
        (["--soft-mu", "-1"], "--soft-mu"),
    ],
)
def test_task_errors(capsys, args: list[str], match: str) -> None:
    assert match in in_process(capsys, "regions", SPHERE, *ICRCPP, *CENTERS, *args)


def test_help_mentions_the_new_options() -> None:
    out = icr("regions", "--help").stdout
    for opt in ("--points", "--near", "--prototype", "--task", "--task-gravity", "--soft-mu",
                "--force", "--grip-force"):  # fmt: skip
        assert opt in out
    assert "--export" in icr("inspect", "--help").stdout
    assert "--near" in icr("prototype", "--help").stdout
    # the grip force sets the task's scale: required with --task-gravity, never a silent default
    grip = " ".join(out.rsplit("--grip-force NEWTONS", 1)[1].split())
    assert grip.startswith("required with --task-gravity") and "no default" in grip
