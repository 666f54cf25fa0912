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

#: Not loaded by the run (numpy and scipy.sparse are, and of scipy.linalg only the BLAS and
#: LAPACK modules the compiled kernels call: see icr_opt._lapack).
UNUSED = (
    "trimesh", "networkx", "scipy.spatial", "scipy.sparse.csgraph", "scipy.linalg",
    "scipy.optimize", "cvxpy", "matplotlib", "clarabel", "highspy",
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


def test_kernels_use_scipy_s_blas_without_scipy_linalg() -> None:
    """The kernels load scipy's BLAS and LAPACK modules without scipy.linalg
    (:mod:`icr_opt._lapack`) and give the reference regions; scipy.linalg imported afterwards
    (here by qhull's scipy.spatial) keeps those very modules, and the regions stay exact."""
    probe = (
        "import json, sys\n"
        "from icr_opt.datasets import load_surface\n"
        "from icr_opt.regions import compute_regions\n"
        f"D = {str(DATA)!r}\n"
        "vectors = json.load(open(D + '/vectors.json'))['vectors']\n"
        "cases = [v for v in vectors if v['inclusion'] == 'simple' and v['patch_radius'] == 0]\n"
        "cases += [v for v in vectors if v['inclusion'] == 'simple' and v['model'] == 'beer_can'\n"
        "          and v['patch_radius'] == 5]\n"
        "out = []\n"
        "for v in cases:\n"
        "    s = load_surface(D + '/' + v['model'] + '.obj', 'icrcpp')\n"
        "    r = compute_regions(s, v['centers'], mu=v['mu'], cone_edges=v['cone_edges'],\n"
        "                        patch_radius=v['patch_radius'], tws_radius=v['tws_radius'])\n"
        "    out.append([[sorted(int(i) for i in g) for g in r.regions] == v['regions'],\n"
        "                'scipy.linalg' in sys.modules])\n"
        "from scipy.linalg import cython_blas, cython_lapack\n"
        "same = [cython_blas is sys.modules['scipy.linalg.cython_blas'],\n"
        "        cython_lapack is sys.modules['scipy.linalg.cython_lapack']]\n"
        "print(json.dumps([out, same]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    out, same = json.loads(done.stdout.strip().splitlines()[-1])
    # point contacts: exact, scipy.linalg not loaded; the patch case: exact, loaded by qhull
    assert out == [[True, False]] * (len(out) - 1) + [[True, True]] and len(out) == 4
    assert same == [True, True]
