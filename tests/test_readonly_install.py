"""The CLI runs from a read-only installation as a user without a home folder (issue 22): the
compiled kernels need no cache, and a run writes nothing but the output it was asked for.

The installed package (its Python files and its compiled kernels) is copied to a folder that is
then made read-only; ``icr-opt regions`` runs from it with ``HOME`` unset, the working
directory and the temp folder empty, and no bytecode written. The regions must be icrcpp's,
and the only new file anywhere under the test's folder must be the requested JSON (that check is
what proves it for a user who may write anywhere, such as root, whom the permissions do not
stop: the numba kernels before issue 22 wrote their cache beside the package then).
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

from conftest import DATA, reference_vectors, requires_reference

import icr_opt


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every file under ``root``: size and modification time."""
    out = {}
    for p in root.rglob("*"):
        if p.is_file():
            s = p.stat()
            out[str(p.relative_to(root))] = (s.st_size, s.st_mtime_ns)
    return out


def _read_only(root: Path) -> None:
    for p in [root, *root.rglob("*")]:
        mode = p.stat().st_mode
        p.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def _writable(root: Path) -> None:
    for p in [root, *root.rglob("*")]:
        p.chmod(p.stat().st_mode | stat.S_IWUSR)


@requires_reference
def test_cli_runs_from_a_read_only_install_without_home(tmp_path: Path) -> None:
    v = next(
        v for v in reference_vectors()
        if v["model"] == "RedCup_5k" and v["patch_radius"] == 0 and v["inclusion"] == "simple"
    )  # fmt: skip
    site = tmp_path / "site"
    pkg = Path(icr_opt.__file__).resolve().parent
    shutil.copytree(pkg, site / "icr_opt", ignore=shutil.ignore_patterns("__pycache__"))
    mesh = tmp_path / "mesh" / f"{v['model']}.obj"
    mesh.parent.mkdir()
    shutil.copy(DATA / mesh.name, mesh)
    for d in ("cwd", "tmp", "out"):
        (tmp_path / d).mkdir()
    _read_only(site)
    _read_only(mesh.parent)
    env = {
        k: val for k, val in os.environ.items()
        if k not in ("HOME", "XDG_CACHE_HOME", "XDG_CONFIG_HOME", "PYTHONPYCACHEPREFIX")
    }  # fmt: skip
    env.update(PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1", TMPDIR=str(tmp_path / "tmp"))
    out = tmp_path / "out" / "cup.json"
    before = _snapshot(tmp_path)
    code = (
        "import sys, icr_opt; from icr_opt.cli import main\n"
        f"assert icr_opt.__file__.startswith({str(site)!r}), icr_opt.__file__\n"
        "sys.exit(main(sys.argv[1:]))"
    )
    centers = ",".join(str(c) for c in v["centers"])
    args = [
        "regions", str(mesh), "--conventions", "icrcpp", "--mu", str(v["mu"]),
        "--cone-edges", str(v["cone_edges"]), "--tws-radius", str(v["tws_radius"]),
        "--centers", centers, "--quiet", "--json", str(out),
    ]  # fmt: skip
    try:
        run = subprocess.run(
            [sys.executable, "-c", code, *args], cwd=tmp_path / "cwd", env=env,
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
    finally:
        _writable(site)
        _writable(mesh.parent)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    doc = json.loads(out.read_text())
    assert doc["regions"] == v["regions"]
    after = _snapshot(tmp_path)
    new = sorted(set(after) - set(before))
    changed = sorted(k for k in before if k in after and after[k] != before[k])
    assert new == ["out/cup.json"], new
    assert changed == [], changed
