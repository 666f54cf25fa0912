"""``icr-opt batch``: JOBS files (JSON Lines and grids), the output folder, resuming (issue 25).

Jobs run in this process (``--processes 1``) unless a test is about the pool: point contacts on
the RedCup_5k reference model, a few ms each.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DATA, reference_surface, reference_vectors, requires_reference

from icr_opt.cli import main
from icr_opt.sweep import job_id, normalise, read_jobs

PATH = str(DATA / "RedCup_5k.obj")
ROOT = Path(__file__).resolve().parents[1]


def _centers() -> list[int]:
    return next(v["centers"] for v in reference_vectors() if v["model"] == "RedCup_5k")


def _job(**kw: object) -> dict:
    return {"surface": PATH, "centers": _centers(), "conventions": "icrcpp", "mu": 0.8,
            "cone_edges": 6, **kw}  # fmt: skip


def _write(path: Path, jobs: list) -> Path:
    path.write_text("".join((j if isinstance(j, str) else json.dumps(j)) + "\n" for j in jobs))
    return path


def _serial(job: dict) -> list[list[int]]:
    from icr_opt.regions import compute_regions

    kw = {k: job[k] for k in ("mu", "cone_edges", "alpha", "patch_radius", "inclusion") if k in job}
    res = compute_regions(reference_surface("RedCup_5k"), job["centers"], parallel=False, **kw)
    return [r.tolist() for r in res.regions]


def _batch(capsys, *argv: str) -> tuple[int, str]:
    rc = main(["batch", *argv])
    return rc, capsys.readouterr().err


def test_job_id_is_stable_and_fills_defaults(tmp_path: Path) -> None:
    spec = normalise({"surface": "builtin:cup", "centers": [1, 2, 3]}, str(tmp_path))
    assert spec == {
        "surface": "builtin:cup", "centers": [1, 2, 3], "alpha": 0.5, "conventions": "paper",
        "scale": 1.0, "mu": 1.0, "cone_edges": 8, "patch_radius": 0.0, "inclusion": "simple",
    }  # fmt: skip
    same = normalise(
        {"surface": "builtin:cup", "centers": [1, 2, 3], "mu": 1, "patch_radius": 0, "alpha": 0.5},
        str(tmp_path),
    )
    assert job_id(same) == job_id(spec) == "2aebecd32951da91"  # a change here orphans old results
    other = normalise({"surface": "builtin:cup", "centers": [1, 2, 4]}, str(tmp_path))
    assert job_id(other) != job_id(spec)
    unforced = normalise({"surface": "builtin:cup", "centers": [1, 2, 3], "force": False}, ".")
    assert job_id(unforced) == job_id(spec)  # force: false is the default, not a new job
    forced = normalise({"surface": "builtin:cup", "centers": [1, 2, 3], "force": True}, ".")
    assert job_id(forced) != job_id(spec)


def test_a_byte_order_mark_is_skipped(tmp_path: Path) -> None:
    """A JOBS file saved with a UTF-8 BOM (Windows editors) reads as without it."""
    lines = tmp_path / "jobs.jsonl"
    lines.write_bytes(
        b'\xef\xbb\xbf{"surface": "builtin:cup"}\r\n{"surface": "builtin:cup", "mu": 0.5}\r\n'
    )
    assert [e.spec["mu"] for e in read_jobs(str(lines))] == [1.0, 0.5]
    grid = tmp_path / "grid.json"
    text = json.dumps({"objects": ["builtin:cup"], "grid": {"mu": [0.5, 0.7]}}, indent=2)
    grid.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert [e.spec["mu"] for e in read_jobs(str(grid))] == [0.5, 0.7]


def test_grid_expands_objects_then_fields_last_fastest(tmp_path: Path) -> None:
    grid = {
        "objects": ["builtin:cup", {"surface": "RedCup_5k.obj", "centers": [1, 2, 3, 4]}],
        "grid": {"patch_radius": [0, 3], "inclusion": ["simple", "exact"]},
        "mu": 0.9,
    }
    (tmp_path / "RedCup_5k.obj").write_text((DATA / "RedCup_5k.obj").read_text())
    path = tmp_path / "grid.json"
    path.write_text(json.dumps(grid, indent=2))
    entries = read_jobs(str(path))
    got = [(e.spec["surface"], e.spec["patch_radius"], e.spec["inclusion"]) for e in entries]
    assert got == [
        ("builtin:cup", 0.0, "simple"), ("builtin:cup", 0.0, "exact"),
        ("builtin:cup", 3.0, "simple"), ("builtin:cup", 3.0, "exact"),
        ("RedCup_5k.obj", 0.0, "simple"), ("RedCup_5k.obj", 0.0, "exact"),
        ("RedCup_5k.obj", 3.0, "simple"), ("RedCup_5k.obj", 3.0, "exact"),
    ]  # fmt: skip
    assert all(e.spec["mu"] == 0.9 for e in entries)
    assert entries[5].source == 'grid job 6 (objects[1], patch_radius=0, inclusion="exact")'
    assert entries[4].job.surface == str(tmp_path / "RedCup_5k.obj")  # beside the JOBS file
    assert entries[4].job.name == "RedCup_5k.obj"


@pytest.mark.parametrize(
    ("lines", "needle"),
    [
        (['{"surface": "builtin:cup"', "{}"], "JOBS line 1: not valid JSON"),
        (["", "# a comment", '{"surface": "builtin:cup", "frobnicate": 1}'],
         "JOBS line 3, field frobnicate: unknown field"),
        (['{"surface": "builtin:cup"}', '{"surface": "builtin:cup", "mu": -1}'],
         "JOBS line 2, field mu: must be > 0, not -1"),
        (['{"surface": "builtin:cup", "cone_edges": 2.5}'], "line 1, field cone_edges: must be an integer"),
        (['{"surface": "builtin:cup", "inclusion": "exactly"}'], "field inclusion: must be one of"),
        (['{"surface": "builtin:cup", "force": "yes"}'], "field force: must be true or false"),
        (['{"surface": "builtin:cup", "alpha": 0.5, "tws_radius": 1}'], "field alpha: give alpha"),
        (['{"surface": "builtin:mug"}'], "line 1, field surface: unknown built-in object"),
        (['{"surface": "nowhere.obj", "centers": [1, 2, 3]}'], "field surface: no such mesh file"),
        (['{"surface": "ycb:no_such_object", "centers": [1, 2, 3]}'], "line 1, field surface: "),
        (['{"mu": 1}'], "line 1, field surface: is required"),
        ([json.dumps({"surface": PATH})], "line 1, field centers: is required"),
        ([json.dumps({"surface": PATH, "centers": 5})], "field centers: must be a non-empty list"),
        (['{"surface": "builtin:cup", "centers": [1, 2], "prototype": "auto"}'],
         "field prototype: give the prototype one way: centers or prototype"),
        (['{"surface": "builtin:cup", "points": "0,0,0", "near": "0,0,0"}'],
         "field near: give the prototype one way"),
        (['{"surface": "builtin:cup", "fingers": 3}'], "field fingers: goes with prototype"),
        (['{"surface": "builtin:cup", "points": "0,0,0", "window": 2}'], "field window: goes with"),
        (['{"surface": "builtin:cup", "prototype": "auto", "fingers": 1}'], "field fingers: must be"),
        (['{"surface": "builtin:cup", "prototype": "manual"}'], "field prototype: must be one of"),
        (['{"surface": "builtin:cup", "points": [[0, 1]]}'], "field points: must be a list of"),
        (['{"surface": "builtin:cup", "near": "0,0;1"}'], "field near: takes points x,y,z"),
        (['{"surface": "builtin:cup", "near": "0,0,0", "window": -1}'], "field window: must be"),
        (['{"surface": "builtin:cup", "shared_zones": "first"}'], "field shared_zones: must be"),
        (['{"surface": "builtin:cup", "task_gravity": 0.2}'], "field grip_force: is required"),
        (['{"surface": "builtin:cup", "grip_force": 10}'], "field grip_force: goes with task_"),
        (['{"surface": "builtin:cup", "task_disturbance": [1, 1]}'], "field task_disturbance: goes"),
        (['{"surface": "builtin:cup", "task_gravity": 0, "grip_force": 10}'],
         "field task_gravity: the mass must be > 0"),
        (['{"surface": "builtin:cup", "task_gravity": [1, 2], "grip_force": 10}'],
         "field task_gravity: must be 1 or 4 numbers"),
        (['{"surface": "builtin:cup", "task_gravity": 1, "grip_force": 10, '
          '"task_disturbance": "1,-1"}'], "field task_disturbance: the force and torque"),
        (['{"surface": "builtin:cup", "task_gravity": 1, "grip_force": 10, "alpha": 0.5}'],
         "field alpha: sets the ball TWS: not with task_gravity"),
        (['{"surface": "builtin:cup", "task": "nowhere.json", "task_gravity": 1}'],
         "field task_gravity: give task (a file) or task_gravity"),
        (['{"surface": "builtin:cup", "task": "nowhere.json"}'], "field task: "),
        (['{"surface": "builtin:cup", "solver": "nosuch"}'], "line 1, field solver:"),
        (['{"surface": "builtin:cup"}', '{"surface": "builtin:cup", "mu": 1.0}'],
         "JOBS line 2: the same job as line 1"),
        (["[1, 2]"], "line 1: a job is a JSON object"),
        (['{"surface": "builtin:cup"}', '{"surface": "builtin:cup", "mu": 1, "mu": 2}'],
         "JOBS line 2, field mu: given twice"),
        (['{"surface": "builtin:cup", "mu": 1, "mu": 1}', '{"surface": "builtin:cup"}'],
         "JOBS line 1, field mu: given twice"),
        ([json.dumps({"objects": ["builtin:cup"]})[:-1] + ', "mu": 1, "mu": 2}'],
         "JOBS grid, field mu: given twice"),
        (["", "  "], "holds no job"),
        ([json.dumps({"objects": [], "grid": {}})], "JOBS grid, field objects"),
        ([json.dumps({"objects": ["builtin:cup"], "grid": {"mu": 1}})], "field grid.mu: must be"),
        ([json.dumps({"objects": ["builtin:cup"], "grid": {"mu": [1, -1]}})],
         "JOBS grid job 2 (objects[0], mu=-1), field mu"),
        (['{"surface": "builtin:cup", "solver_opts": ' + "[" * 100000 + "]" * 100000 + "}"],
         "JOBS line 1: not valid JSON (nested too deeply)"),
        (['{"objects": ["builtin:cup"], "x": ' + "[" * 100000 + "]" * 100000 + "}"],
         "JOBS line 1: not valid JSON (nested too deeply)"),
        (['{"surface": "builtin:cup", "cone_edges": 1e20}'], "field cone_edges: must be <= 10000"),
        (['{"surface": "builtin:cup", "scale": 1e200}'], "field scale: must be <= 1e+50"),
        (['{"surface": "builtin:cup", "verify": 100000000}'], "field verify: must be <= 1000000"),
        (['{"surface": "builtin:cup", "seed": -1}'], "field seed: must be >= 0, not -1"),
        (['{"surface": "builtin:cup", "name": "a\\ud800b"}'],
         "JOBS line 1, field name: holds text that is not valid Unicode"),
        (['{"surface": "builtin:cup", "solver_opts": {"x": ["\\udc80"]}}'],
         "JOBS line 1, field solver_opts: holds text that is not valid Unicode"),
    ],
)  # fmt: skip
def test_bad_jobs_exit_2_naming_line_and_field(
    capsys, tmp_path: Path, lines: list[str], needle: str
) -> None:
    jobs = _write(tmp_path / "jobs.jsonl", lines)
    rc, err = _batch(capsys, str(jobs), "--out", str(tmp_path / "out"), "--processes", "1")
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("icr-opt: error: JOBS"), err
    assert needle in err
    assert not (tmp_path / "out").exists()  # checked before any work


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--processes", "0"], "--processes must be >= 1"),
        (["--retries", "-1"], "--retries must be >= 0"),
        (["--scheduler", "localhost"], "tcp://HOST:PORT"),
        (["--processes", "1", "--dask-local", "2"], "not allowed with"),
    ],
)
def test_bad_options_exit_2(capsys, tmp_path: Path, args: list[str], needle: str) -> None:
    jobs = _write(tmp_path / "jobs.jsonl", [{"surface": "builtin:cup"}])
    rc, err = _batch(capsys, str(jobs), "--out", str(tmp_path / "out"), *args)
    assert rc == 2 and needle in err and err.startswith("icr-opt: error:")
    (tmp_path / "file").write_text("x")
    rc, err = _batch(capsys, str(jobs), "--out", str(tmp_path / "file"))
    assert rc == 2 and "is not a folder" in err


@pytest.mark.parametrize(
    ("layout", "needle"),
    [
        ({}, "the folder name is empty"),
        ({"results": "file"}, "is not a folder"),
        ({"summary.csv": "dir"}, "summary.csv: it is a directory"),
        ({"errors.jsonl": "dir"}, "errors.jsonl: it is a directory"),
        ({".lock": "dir"}, ".lock: it is a directory"),
        ({".": "read-only"}, "is read-only"),
        ({"results": "read-only"}, "is read-only"),
    ],
)
def test_an_out_folder_that_cannot_be_written_is_exit_2_before_any_work(
    capsys, monkeypatch, tmp_path: Path, layout: dict, needle: str
) -> None:
    monkeypatch.chdir(tmp_path)  # --out "" was this folder
    jobs = _write(tmp_path / "jobs.jsonl", [{"surface": "builtin:cup"}])
    out = tmp_path / "out"
    out.mkdir()
    for name, kind in layout.items():
        if kind == "file":
            (out / name).write_text("x")
        elif kind == "dir":
            (out / name).mkdir()
        else:
            (out / name).mkdir(exist_ok=True)
    before = sorted(p.name for p in out.iterdir())
    for name, kind in layout.items():
        if kind == "read-only":
            (out / name).chmod(0o555)
    try:
        rc, err = _batch(capsys, str(jobs), "--out", str(out) if layout else "", "--quiet")
    finally:
        for name in layout:
            (out / name).chmod(0o755)
    assert rc == 2 and err.count("\n") == 1 and err.startswith("icr-opt: error: --out"), err
    assert needle in err
    assert sorted(p.name for p in out.iterdir()) == before
    assert not (tmp_path / "summary.csv").exists() and not (tmp_path / "results").exists()


def test_an_out_folder_inside_new_folders_is_made(capsys, tmp_path: Path) -> None:
    jobs = _write(tmp_path / "jobs.jsonl", [{"surface": "builtin:cup"}])
    out = tmp_path / "a" / "b" / "out"
    assert _batch(capsys, str(jobs), "--out", str(out), "--quiet", "--processes", "1")[0] == 0
    assert len(_results(out / "results")) == 1


def _rows(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@requires_reference
def test_results_summary_errors_and_resume(capsys, tmp_path: Path) -> None:
    good = [_job(alpha=0.5), _job(alpha=0.3, inclusion="exact"), _job(alpha=0.4)]
    no_fc = _job(centers=_centers()[:2])
    fraction = _job(centers=[_centers()[0] + 0.5, *_centers()[1:]])
    jobs = _write(tmp_path / "jobs.jsonl", [good[0], no_fc, good[1], fraction, good[2]])
    out = tmp_path / "out"
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1")
    assert rc == 1
    assert "2 of 5 jobs failed" in err.splitlines()[-1]
    entries = read_jobs(str(jobs))
    files = sorted(p.name for p in (out / "results").iterdir())
    assert files == sorted(f"{entries[k].id}.json" for k in (0, 2, 4))
    for k, job in zip((0, 2, 4), good, strict=True):
        doc = json.loads((out / "results" / f"{entries[k].id}.json").read_text())
        assert doc["regions"] == _serial(job)
        assert doc["job"]["id"] == entries[k].id and doc["job"]["source"] == f"line {k + 1}"
        assert doc["parameters"]["inclusion"] == job.get("inclusion", "simple")
        assert doc["object"] == PATH and "mesh" in doc and "warnings" in doc  # regions --json
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["ok", "failed", "ok", "failed", "ok"]
    assert [r["source"] for r in rows] == [f"line {k}" for k in range(1, 6)]
    assert rows[0]["region_sizes"] == " ".join(str(len(r)) for r in _serial(good[0]))
    assert rows[1]["error"] == "NotForceClosure" and rows[3]["error"] == "InputError"
    errors = [json.loads(x) for x in (out / "errors.jsonl").read_text().splitlines()]
    assert [(e["source"], e["error"]) for e in errors] == [
        ("line 2", "NotForceClosure"), ("line 4", "InputError"),
    ]  # fmt: skip
    assert "never rounded" in errors[1]["message"]

    before = {p.name: p.stat().st_mtime_ns for p in (out / "results").iterdir()}
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1")
    assert rc == 1 and "3 already done, 2 failed before, 0 to run" in err
    assert {p.name: p.stat().st_mtime_ns for p in (out / "results").iterdir()} == before
    assert len(_rows(out)) == 5 and len((out / "errors.jsonl").read_text().splitlines()) == 2

    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1", "--retry-failed")
    assert rc == 1 and "2 to run" in err
    assert len(_rows(out)) == 5 and len((out / "errors.jsonl").read_text().splitlines()) == 2

    # a job fixed in JOBS gets a new id and runs; the removed failure leaves the logs
    _write(jobs, [good[0], good[1], good[2], _job(alpha=0.6)])
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1", "--quiet")
    assert rc == 0 and err == ""
    assert [r["status"] for r in _rows(out)] == ["ok"] * 4
    assert (out / "errors.jsonl").read_text() == ""


@requires_reference
def test_a_killed_run_is_repaired(capsys, tmp_path: Path) -> None:
    """What SIGKILL can leave (a temporary file, a cut log line, a result without its row) is
    cleaned up or rebuilt, and only the missing job runs."""
    jobs = _write(tmp_path / "jobs.jsonl", [_job(alpha=0.5), _job(alpha=0.4)])
    out = tmp_path / "out"
    assert _batch(capsys, str(jobs), "--out", str(out), "--processes", "1")[0] == 0
    a, b = read_jobs(str(jobs))
    os.unlink(out / "results" / f"{b.id}.json")
    (out / "results" / ".icr-abc123.json").write_text('{"regions": [[1, 2')  # a cut write
    with open(out / "summary.csv", "w") as fh:  # header only, then a cut row
        fh.write(",".join(_rows_header()) + "\n" + b.id)
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1")
    assert rc == 0 and "1 already done, 0 failed before, 1 to run" in err
    assert sorted(os.listdir(out / "results")) == sorted([f"{a.id}.json", f"{b.id}.json"])
    rows = _rows(out)
    assert [r["id"] for r in rows] == [a.id, b.id] and all(r["status"] == "ok" for r in rows)
    assert rows[0]["region_sizes"]  # rebuilt from the result file


@requires_reference
def test_a_result_that_does_not_read_back_is_run_again(capsys, tmp_path: Path) -> None:
    """An empty result file (what a crash can leave of a rename whose data never reached the
    disk) or one that is not JSON is not a done job, whatever summary.csv says."""
    jobs = _write(tmp_path / "jobs.jsonl", [_job(alpha=0.5), _job(alpha=0.4), _job(alpha=0.3)])
    out = tmp_path / "out"
    assert _batch(capsys, str(jobs), "--out", str(out), "--processes", "1")[0] == 0
    a, b, c = read_jobs(str(jobs))
    want = json.loads((out / "results" / f"{a.id}.json").read_text())["regions"]
    (out / "results" / f"{a.id}.json").write_text("")  # its row still says ok
    (out / "results" / f"{b.id}.json").write_text('{"regions": [[1, 2')
    rows = [r for r in _rows(out) if r["id"] != b.id]
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=_rows_header())
        w.writeheader()
        w.writerows(rows)
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1")
    assert rc == 0 and "1 already done, 0 failed before, 2 to run" in err, err
    assert json.loads((out / "results" / f"{a.id}.json").read_text())["regions"] == want
    assert json.loads((out / "results" / f"{b.id}.json").read_text())["job"]["id"] == b.id
    assert [r["status"] for r in _rows(out)] == ["ok"] * 3


def test_a_radius_larger_than_the_object_fails_its_job_as_regions_refuses_it(
    capsys, tmp_path: Path
) -> None:
    """``patch_radius`` or ``window`` beyond the object's size: the job fails at once with the
    refusal of ``icr-opt regions`` (it used to run for as long as every patch covering the whole
    object takes); ``force`` is ``--force``."""
    near = "0,40,50;0,-40,50;40,0,20"
    lines = [{"surface": "builtin:cup", "patch_radius": 1e300},
             {"surface": "builtin:cup", "near": near, "window": 1e300}]  # fmt: skip
    jobs = _write(tmp_path / "jobs.jsonl", lines)
    out = tmp_path / "out"
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1", "--quiet")
    assert rc == 1, err
    errors = [json.loads(x) for x in (out / "errors.jsonl").read_text().splitlines()]
    assert [e["error"] for e in errors] == ["InputError"] * 2
    assert "patch_radius 1e+300 is larger than the object" in errors[0]["message"]
    assert "window 1e+300 is larger than the object" in errors[1]["message"]
    spec = normalise({"surface": "builtin:cup", "force": True}, str(tmp_path))
    assert spec["force"] is True


def _rows_header() -> list[str]:
    from icr_opt.sweep import SUMMARY_COLUMNS

    return list(SUMMARY_COLUMNS)


@requires_reference
def test_pool_and_a_second_run_on_the_same_folder(capsys, tmp_path: Path) -> None:
    jobs = _write(tmp_path / "jobs.jsonl", [_job(alpha=a) for a in (0.3, 0.4, 0.5)])
    out = tmp_path / "out"
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "2")
    assert rc == 0, err
    assert "local pool (2 workers)" in err
    docs = [json.loads(p.read_text()) for p in (out / "results").iterdir()]
    assert len(docs) == 3 and all(d["job"]["worker"] for d in docs)
    import fcntl

    fd = os.open(out / ".lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        rc, err = _batch(capsys, str(jobs), "--out", str(out))
        assert rc == 2 and "in use by another icr-opt batch" in err
    finally:
        os.close(fd)


def test_batch_help_is_light() -> None:
    code = (
        "import contextlib, io, sys\n"
        "from icr_opt.cli import main\n"
        "import icr_opt.batch, icr_opt.executors, icr_opt.sweep\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        main(['batch', '--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        "heavy = ('dask', 'distributed', 'numba', 'trimesh', 'cvxpy', 'scipy.spatial')\n"
        "print([m for m in heavy if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


def _results(folder: Path) -> list[Path]:
    """The result files (pathlib's ``*`` also matches the hidden temporary of a write)."""
    return [p for p in folder.glob("*.json") if not p.name.startswith(".")]


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def _family_until_a_result(proc: subprocess.Popen, out: Path) -> set[int]:
    """Watch batch ``proc`` until its first result is in ``out`` (or 120 s, or it ends): the
    pids of its children and grandchildren seen meanwhile (its workers, their forkserver)."""
    import time

    family: set[int] = set()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        for c in _children(proc.pid):
            family |= {c, *_children(c)}
        if (out / "results").is_dir() and _results(out / "results"):
            break
        time.sleep(0.01)
    return family


@requires_reference
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the workers")
def test_sigkill_of_a_pool_batch_leaves_no_worker_and_no_partial_result(tmp_path: Path) -> None:
    import signal
    import time

    jobs = _write(tmp_path / "jobs.jsonl",
                  [_job(alpha=round(0.3 + 0.02 * k, 2), patch_radius=0.002) for k in range(16)])  # fmt: skip
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()  # SIGKILL leaves multiprocessing's pymp-* folder: here, not in /tmp
    proc = subprocess.Popen(
        [sys.executable, "-m", "icr_opt.cli", "batch", str(jobs), "--out", str(out),
         "--processes", "2", "--quiet"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "TMPDIR": str(tmp)},
    )  # fmt: skip
    family = _family_until_a_result(proc, out)
    proc.send_signal(signal.SIGKILL)
    try:  # the batch stays a zombie (not waited for) while its workers must see it has ended
        done = _results(out / "results")
        assert 0 < len(done) < 16, "the kill came too late to test anything"
        assert all(json.loads(p.read_text())["regions"] for p in done)
        assert len(family) >= 3  # the forkserver and two workers
        deadline = time.monotonic() + 30
        while any(_alive(p) for p in family) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [p for p in family if _alive(p)]
    finally:
        proc.wait()


@requires_reference
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the workers")
@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_sigterm_of_a_pool_batch_ends_it_as_ctrl_c_does(tmp_path: Path, signame: str) -> None:
    """SIGTERM (or SIGHUP) stops the workers, rewrites the logs (a row a job) and removes the
    pool's temporary folder, then exits 128 + the signal; the next run does only the rest."""
    import signal
    import time

    jobs = _write(tmp_path / "jobs.jsonl",
                  [_job(alpha=round(0.3 + 0.02 * k, 2), patch_radius=0.002) for k in range(16)])  # fmt: skip
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    argv = [sys.executable, "-m", "icr_opt.cli", "batch", str(jobs), "--out", str(out),
            "--processes", "2", "--quiet"]  # fmt: skip
    env = {**os.environ, "TMPDIR": str(tmp)}
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=env)  # fmt: skip
    family = _family_until_a_result(proc, out)
    sig = getattr(signal, signame)
    proc.send_signal(sig)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 128 + sig, err
    assert err == f"icr-opt: terminated by signal {int(sig)}\n"
    done = _results(out / "results")
    assert 0 < len(done) < 16, "the signal came too late to test anything"
    rows = _rows(out)
    assert len(rows) == 16 and sum(r["status"] == "ok" for r in rows) == len(done)
    assert len(family) >= 3  # the forkserver and two workers
    deadline = time.monotonic() + 30  # the forkserver and resource tracker end on their own
    while any(_alive(p) for p in family) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in family if _alive(p)]
    assert os.listdir(tmp) == []  # multiprocessing's pymp-* folder
    out2 = subprocess.run(argv[:-1], cwd=ROOT, capture_output=True, text=True, env=env)
    assert out2.returncode == 0, out2.stderr
    assert f"{len(done)} already done, 0 failed before, {16 - len(done)} to run" in out2.stderr


@pytest.mark.skipif(
    not (sys.platform.startswith("linux") and "glibc" in (os.confstr("CS_GNU_LIBC_VERSION") or "")),
    reason="the job is held in glibc's pthread_mutex_timedlock",
)
@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_a_signal_ends_a_serial_batch_at_once_while_a_job_is_in_c_code(
    tmp_path: Path, signame: str
) -> None:
    """With ``--processes 1`` the jobs run in this process: a signal that comes while a job is
    inside long C code (here a call that holds its thread for a minute, signals or not) ends
    the batch at once, as on the pool: 128 + the signal, the logs rewritten with the jobs done,
    no partial result, no temporary file; the job in flight is lost, and the next run does it."""
    import signal
    import time

    from _batch_faults import STUCK_S

    marker = tmp_path / "job.stuck"
    jobs = _write(tmp_path / "jobs.jsonl", [
        {"surface": "builtin:cup", "mu": 1.0},
        {"surface": "builtin:cup", "mu": 0.8, "name": str(marker)},  # held in C the first time
        {"surface": "builtin:cup", "mu": 0.6},
    ])  # fmt: skip
    out = tmp_path / "out"
    code = (
        "import signal, sys\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)  # whatever pytest's parent\n"
        "import icr_opt.executors as ex\n"
        "from _batch_faults import stuck_in_c\n"
        "ex.runner_for = lambda *a, **k: ex.SerialRunner(stuck_in_c)\n"
        "from icr_opt.cli import main\n"
        f"sys.exit(main(['batch', {str(jobs)!r}, '--out', {str(out)!r}, '--processes', '1']"
        " + sys.argv[1:]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}
    env.pop("ICR_OPT_DEBUG", None)
    argv = [sys.executable, "-c", code]
    proc = subprocess.Popen([*argv, "--quiet"], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not marker.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert marker.exists(), proc.communicate()[1]
        time.sleep(0.5)  # inside the C call now
        sig = getattr(signal, signame)
        t = time.monotonic()
        proc.send_signal(sig)
        try:
            err = proc.communicate(timeout=STUCK_S / 2)[1]
        except subprocess.TimeoutExpired:
            pytest.fail(f"{signame} waited for the job's C code to return")
        took = time.monotonic() - t
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == (130 if sig == signal.SIGINT else 128 + sig), err
    assert took < 10, took
    want = "interrupted" if sig == signal.SIGINT else f"terminated by signal {int(sig)}"
    assert err == f"icr-opt: {want}\n"
    done = _results(out / "results")
    assert len(done) == 1 and json.loads(done[0].read_text())["regions"]
    assert [r["status"] for r in _rows(out)] == ["ok", "pending", "pending"]
    assert (out / "errors.jsonl").read_text() == ""
    temporaries = [
        f for d in (out, out / "results") for f in d.iterdir() if f.name.startswith(".icr-")
    ]
    assert temporaries == []
    again = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    assert again.returncode == 0, again.stderr
    assert "1 already done, 0 failed before, 2 to run" in again.stderr


def test_batch_help_has_an_example(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["batch", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "example" in out and "--dask-local" in out and "--scheduler" in out


def test_jobs_choose_their_prototype_as_regions_does(capsys, tmp_path: Path) -> None:
    """``points``, ``near`` / ``window`` and ``prototype: auto`` / ``fingers`` instead of
    centres: the centres :mod:`icr_opt.synthesis` gives (as ``icr-opt regions`` does), the
    regions at them, the search in the document and the centres in summary.csv."""
    import numpy as np

    from icr_opt.datasets import load_surface
    from icr_opt.regions import compute_regions
    from icr_opt.synthesis import prototype, snap_points

    P = [[0.0, 40.0, 50.0], [0.0, -40.0, 50.0], [40.0, 0.0, 20.0]]
    lines = [
        {"surface": "builtin:cup", "prototype": "auto", "fingers": 3},
        {"surface": "builtin:cup", "near": "0,40,50;0,-40,50;40,0,20", "window": 5},
        {"surface": "builtin:cup", "points": P, "shared_zones": "every"},
    ]
    jobs = _write(tmp_path / "jobs.jsonl", lines)
    out = tmp_path / "out"
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1", "--quiet")
    assert rc == 0, err
    surf = load_surface("builtin:cup")
    expected = [
        [int(c) for c in prototype(surf, fingers=3).centers],
        [int(c) for c in prototype(surf, near=np.array(P), window=5.0).centers],
        [int(c) for c in snap_points(surf, np.array(P))[0]],
    ]
    entries = read_jobs(str(jobs))
    assert entries[0].spec["fingers"] == 3 and "centers" not in entries[0].spec
    for e, want, method in zip(entries, expected, ("global", "near", "points"), strict=True):
        doc = json.loads((out / "results" / f"{e.id}.json").read_text())
        assert doc["centers"] == want
        assert doc["prototype_search"]["method"] == method
        res = compute_regions(surf, want, alpha=0.5, parallel=False)
        assert doc["regions"] == [r.tolist() for r in res.regions]
    assert doc["conventions"]["shared_zones"] == "every"
    assert [r["centers"] for r in _rows(out)] == [" ".join(map(str, c)) for c in expected]


def test_jobs_take_the_tasks_of_regions(capsys, tmp_path: Path) -> None:
    """``task_gravity`` (with ``grip_force`` and ``task_disturbance``) gives the regions and
    the task of ``icr-opt regions --task-gravity``; ``task`` reads a task file as ``--task``
    does, relative to the JOBS file."""
    from icr_opt.datasets import load_surface
    from icr_opt.regions import compute_regions
    from icr_opt.task import load_task

    (tmp_path / "tasks").mkdir()
    rows = [[0.05 * s if k == i else 0.0 for k in range(6)] for i in range(6) for s in (1, -1)]
    (tmp_path / "tasks" / "small.json").write_text(json.dumps({"wrenches": rows}))
    lines = [
        {"surface": "builtin:cup", "task_gravity": "0.2,0,0,-1", "grip_force": 10,
         "task_disturbance": [0.5, 5]},
        {"surface": "builtin:cup", "task": "tasks/small.json"},
    ]  # fmt: skip
    jobs = _write(tmp_path / "jobs.jsonl", lines)
    out = tmp_path / "out"
    rc, err = _batch(capsys, str(jobs), "--out", str(out), "--processes", "1", "--quiet")
    assert rc == 0, err
    e = read_jobs(str(jobs))
    assert "alpha" not in e[0].spec and "alpha" not in e[1].spec
    docs = [json.loads((out / "results" / f"{x.id}.json").read_text()) for x in e]
    ref = tmp_path / "regions.json"
    assert main(["regions", "builtin:cup", "--task-gravity", "0.2,0,0,-1", "--grip-force", "10",
                 "--task-disturbance", "0.5,5", "--quiet", "--json", str(ref)]) == 0  # fmt: skip
    capsys.readouterr()
    want = json.loads(ref.read_text())
    assert docs[0]["regions"] == want["regions"]
    assert docs[0]["parameters"]["task"] == want["parameters"]["task"]
    surf = load_surface("builtin:cup")
    task = load_task(str(tmp_path / "tasks" / "small.json"))
    res = compute_regions(surf, docs[1]["centers"], task=task, parallel=False)
    assert docs[1]["regions"] == [r.tolist() for r in res.regions]
    assert docs[1]["parameters"]["task"]["source"] == "file"


def test_a_job_id_follows_its_mesh_and_task_files_contents(capsys, tmp_path: Path) -> None:
    """Two JOBS files in two folders that both name ``mesh.obj`` share one ``--out``: the second
    mesh's jobs are computed, not skipped as done; an edited mesh is a new job too; the same
    bytes are the same job."""
    import shutil

    out = tmp_path / "out"
    sizes = []
    for name, model in (("a", "RedCup_5k"), ("b", "sphere"), ("c", "sphere")):
        folder = tmp_path / name
        folder.mkdir()
        shutil.copy(DATA / f"{model}.obj", folder / "mesh.obj")
        centres = next(v["centers"] for v in reference_vectors() if v["model"] == model)
        job = {**_job(), "surface": "mesh.obj", "centers": centres}
        rc, err = _batch(capsys, str(_write(folder / "jobs.jsonl", [job])), "--out", str(out),
                         "--processes", "1", "--quiet")  # fmt: skip
        assert rc == 0, err
        sizes.append(len(_results(out / "results")))
    assert sizes == [1, 2, 2]  # c holds b's bytes: already done
    with open(tmp_path / "c" / "mesh.obj", "a") as fh:
        fh.write("# edited\n")
    rc, err = _batch(capsys, str(tmp_path / "c" / "jobs.jsonl"), "--out", str(out),
                     "--processes", "1", "--quiet")  # fmt: skip
    assert rc == 0 and len(_results(out / "results")) == 3
