"""A point-contact ``icr-opt regions`` run on a plain OBJ file with the ``icrcpp`` conventions
imports none of the libraries it does not use: the mesh is read without trimesh
(:mod:`icr_opt._plain_obj`) and its components labelled without ``scipy.sparse.csgraph``, the
hull is the compiled small hull (no qhull, so no ``scipy.spatial``), the ``simple`` inclusion
test needs no LP solver, and nothing is drawn. Checked in a fresh interpreter; ``python -m benchmarks.startup`` measures the time.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "icrcpp"

#: Not loaded by the run (numpy, scipy.sparse and scipy.linalg, whose BLAS and LAPACK the
#: compiled kernels call, are).
UNUSED = (
    "trimesh", "networkx", "scipy.spatial", "scipy.sparse.csgraph", "scipy.optimize", "cvxpy",
    "matplotlib", "clarabel", "highspy",
)  # fmt: skip


def test_point_contact_regions_run_imports_no_unused_library(tmp_path: Path) -> None:
    vector = next(
        v
        for v in json.loads((DATA / "vectors.json").read_text())["vectors"]
        if v["model"] == "RedCup_5k" and v["patch_radius"] == 0 and v["inclusion"] == "simple"
    )
    out = tmp_path / "regions.json"
    argv = [
        "regions", str(DATA / "RedCup_5k.obj"), "--conventions", "icrcpp",
        "--mu", str(vector["mu"]), "--cone-edges", str(vector["cone_edges"]),
        "--tws-radius", str(vector["tws_radius"]),
        "--centers", ",".join(str(c) for c in vector["centers"]), "--quiet", "--json", str(out),
    ]  # fmt: skip
    probe = (
        "import contextlib, io, json, sys\n"
        "from icr_opt.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    code = main({argv!r})\n"
        f"print(json.dumps([code, [m for m in {UNUSED!r} if m in sys.modules]]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    code, loaded = json.loads(done.stdout.strip().splitlines()[-1])
    assert code == 0 and loaded == []
    regions = json.loads(out.read_text())["regions"]
    assert [sorted(r) for r in regions] == vector["regions"]
