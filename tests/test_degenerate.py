"""Degenerate geometry is answered, not crashed: in the library and on the command line.

Each test builds a small mesh that is degenerate in one way and checks the answer: not force
closure for flat wrench sets, a warning for what is excluded or suspicious, regions that stay in
their component, a repair on request for bad winding, and a size estimate with a guard before a
huge hull. The last tests interrupt long CLI runs with SIGINT.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import DATA, requires_reference

from icr_opt.api import grasp_quality
from icr_opt.cli import main
from icr_opt.contact import compute_patches
from icr_opt.conventions import Conventions
from icr_opt.exceptions import HullTooLarge, InputError, NotForceClosure
from icr_opt.guard import HullSizeWarning, check_hull_size, estimate_hull
from icr_opt.hull import compute_wrench_space
from icr_opt.regions import compute_regions
from icr_opt.surface import MeshWarning, Surface, UndefinedNormalsWarning, WindingWarning

TETRA = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)


def ico(subdivisions: int = 1, offset: float = 0.0) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    return trimesh.Trimesh(m.vertices + [offset, 0, 0], m.faces, process=False)


def tetra_centers(V: np.ndarray, offset: float = 0.0) -> list[int]:
    """The vertices closest to the four tetrahedron directions: a force-closure grasp."""
    return [int(np.argmax((V - [offset, 0, 0]) @ d)) for d in TETRA]


def surface(mesh: trimesh.Trimesh, **kw: object) -> Surface:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        return Surface.from_mesh(mesh, **kw)  # type: ignore[arg-type]


def write_obj(path: Path, V: np.ndarray, F: np.ndarray) -> Path:
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in V]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    path.write_text("\n".join(lines) + "\n")
    return path


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str], str]:
    rc = main(list(argv))
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return rc, cap.err.splitlines(), cap.out


# -- flat wrench sets ------------------------------------------------------------------------


def plate() -> trimesh.Trimesh:
    """A flat, one-sided square, subdivided: every normal is the same."""
    V = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    m = trimesh.Trimesh(V, [[0, 1, 2], [0, 2, 3]], process=False)
    return m.subdivide().subdivide()


def test_flat_object_is_not_force_closure() -> None:
    surf = surface(plate())
    q = grasp_quality(surf, [0, 1, 2, 3], crosscheck=False)
    assert q["prototype"]["force_closure"] is False and q["gws"]["force_closure"] is False
    assert q["gws"]["inscribed_radius"] == 0 and q["gws"]["epsilon_lp"] == 0
    with pytest.raises(NotForceClosure, match="not force closure"):
        compute_regions(surf, [0, 1, 2, 3])


def test_zero_thickness_box_is_answered() -> None:
    """A closed box of zero height: watertight with no volume, so the origin is the centroid."""
    box = trimesh.creation.box(extents=(2.0, 2.0, 0.0))
    with pytest.warns(MeshWarning, match="zero area"):
        surf = Surface.from_mesh(box)
    assert np.all(np.isfinite(surf.origin)) and surf.lam > 0
    q = grasp_quality(surf, [0, 1, 2, 3], crosscheck=False)
    assert q["prototype"]["force_closure"] is False


def test_collinear_contacts_are_flat_not_force_closure() -> None:
    """Two antipodal contacts: no torque about their axis, rank 5."""
    m = ico(2)
    surf = surface(m)
    a, b = int(np.argmax(m.vertices[:, 0])), int(np.argmin(m.vertices[:, 0]))
    q = grasp_quality(surf, [a, b], crosscheck=False)
    assert q["prototype"]["force_closure"] is False and q["prototype"]["rank"] == 5
    with pytest.raises(NotForceClosure, match="flat"):
        compute_regions(surf, [a, b])


@pytest.mark.parametrize("eps", [0.0, 1e-13, 1e-10, 1e-8, 1e-6])
def test_nearly_flat_wrench_sets_never_raise_qhull_errors(eps: float) -> None:
    """qhull's "initial simplex is flat" is an answer (a flat wrench space), never a QhullError."""
    rng = np.random.default_rng(7)
    W = rng.normal(size=(60, 6))
    W[:, 5] = eps * rng.normal(size=60)
    ws = compute_wrench_space(W)
    if ws.flat:
        assert not ws.force_closure and ws.inscribed_radius == 0
    else:
        assert ws.rank == 6 and ws.n_facets > 0
    # the same points, duplicated and all coplanar with the origin
    ws = compute_wrench_space(np.vstack([W[:, :5], W[:, :5]]) @ rng.normal(size=(5, 6)))
    assert ws.flat and not ws.force_closure


def test_flat_object_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = plate()
    mesh = write_obj(tmp_path / "plate.obj", m.vertices, m.faces)
    out = tmp_path / "q.json"
    rc, err, _ = run_cli(capsys, "quality", str(mesh), "--centers", "0,1,2,3", "--json",
                         str(out), "--quiet")  # fmt: skip
    assert rc == 0, err
    doc = json.loads(out.read_text())
    assert doc["prototype"]["force_closure"] is False and doc["gws"]["force_closure"] is False
    rc, err, _ = run_cli(capsys, "regions", str(mesh), "--centers", "0,1,2,3", "--quiet")
    assert rc == 2 and len(err) == 1 and "not force closure" in err[0], err


# -- zero-area faces, undefined normals, duplicates, non-manifold edges ------------------------


def test_zero_area_faces_and_undefined_normals_are_excluded_with_a_warning() -> None:
    m = ico(1)
    n = len(m.vertices)
    mid = (m.vertices[0] + m.vertices[1]) / 2  # on an edge: its only face has zero area
    V = np.vstack([m.vertices, mid, [[3.0, 3.0, 3.0]]])  # and an unreferenced vertex
    F = np.vstack([m.faces, [[0, 1, n]], [[2, 2, 3]]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        surf = Surface.from_mesh(trimesh.Trimesh(V, F, process=False))
    kinds = {type(w.message) for w in caught}
    assert MeshWarning in kinds and UndefinedNormalsWarning in kinds
    assert any("2 faces have zero area" in str(w.message) for w in caught)
    assert surf.diagnostics["zero_area_faces"] == 2
    assert surf.diagnostics["undefined_normals"] == 2
    assert not surf.valid[n] and not surf.valid[n + 1] and surf.valid[:n].all()
    # the vertices of the zero-area faces keep the normals of their other faces
    clean = surface(m)
    assert np.allclose(surf.normals[:n], clean.normals, atol=1e-12)
    c = tetra_centers(m.vertices)
    res = compute_regions(surf, c, alpha=0.3)
    assert not any(n in r or n + 1 in r for r in res.regions)
    with pytest.raises(InputError, match="undefined normal"):
        compute_regions(surf, [*c[:3], n])


def test_duplicate_vertices_are_reported_and_kept() -> None:
    m = ico(1)
    V = np.vstack([m.vertices, m.vertices[:1]])
    F = m.faces.copy()
    F[F[:, 0] == 0, 0] = len(V) - 1  # some faces use the copy of vertex 0
    with pytest.warns(MeshWarning, match="1 vertices coincide"):
        surf = Surface.from_mesh(trimesh.Trimesh(V, F, process=False))
    assert surf.diagnostics["duplicate_vertices"] == 1 and surf.n_vertices == len(V)
    res = compute_regions(surf, tetra_centers(m.vertices), alpha=0.3)
    assert all(len(r) >= 1 for r in res.regions)


def test_stl_soup_is_merged_so_it_has_no_duplicates(tmp_path: Path) -> None:
    m = ico(1)
    soup = trimesh.Trimesh(m.vertices[m.faces].reshape(-1, 3),
                           np.arange(3 * len(m.faces)).reshape(-1, 3), process=False)  # fmt: skip
    path = tmp_path / "soup.stl"
    soup.export(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)
        surf = Surface.load(path)
    assert surf.n_vertices == len(m.vertices) and surf.diagnostics["duplicate_vertices"] == 0


def test_non_manifold_edges_are_reported_and_answered() -> None:
    m = ico(1)
    a, b = m.faces[0][:2]
    fin_tip = (m.vertices[a] + m.vertices[b]) / 2 * 1.8  # a fin on the edge (a, b)
    V = np.vstack([m.vertices, fin_tip])
    F = np.vstack([m.faces, [[a, b, len(V) - 1]]])
    with pytest.warns(MeshWarning, match="non-manifold"):
        surf = Surface.from_mesh(trimesh.Trimesh(V, F, process=False))
    assert surf.diagnostics["non_manifold_edges"] == 1
    res = compute_regions(surf, tetra_centers(m.vertices), alpha=0.3)
    assert all(len(r) >= 1 for r in res.regions)


# -- several components -------------------------------------------------------------------


def two_spheres() -> tuple[trimesh.Trimesh, np.ndarray]:
    a, b = ico(2, -1.5), ico(2, 1.5)
    n = len(a.vertices)
    m = trimesh.Trimesh(np.vstack([a.vertices, b.vertices]),
                        np.vstack([a.faces, b.faces + n]), process=False)  # fmt: skip
    comp = np.r_[np.zeros(n, int), np.ones(n, int)]
    return m, comp


@pytest.mark.parametrize("metric", ["edge", "euclidean"])
def test_regions_never_jump_between_components(metric: str) -> None:
    m, comp = two_spheres()
    with pytest.warns(MeshWarning, match="2 connected components"):
        surf = Surface.from_mesh(m, Conventions.from_profile("paper", patch_metric=metric))
    assert surf.diagnostics["components"] == 2
    V = m.vertices
    ca, cb = tetra_centers(V[comp == 0], -1.5), tetra_centers(V[comp == 1], 1.5)
    n = int((comp == 0).sum())
    centers = [ca[0], ca[1], cb[2] + n, cb[3] + n]
    res = compute_regions(surf, centers, alpha=0.05, patch_radius=0.5)
    for c, region, patch in zip(centers, res.regions, res.prototype.patches, strict=True):
        assert set(comp[region]) == {comp[c]}, (c, region)
        assert set(comp[patch]) == {comp[c]}, (c, patch)
    assert max(res.sizes) > 10  # the regions did grow, up to the gap
    # a patch radius wider than the gap (1 between the spheres) still stays on its own sphere
    big = compute_patches(surf.graph, surf.vertices, np.array(centers), 4.0, metric, surf.valid)
    for f, c in enumerate(centers):
        assert set(comp[big[f]]) == {comp[c]} and len(big[f]) == n


# -- face winding ------------------------------------------------------------------------------


def flipped(m: trimesh.Trimesh, every: int) -> trimesh.Trimesh:
    F = m.faces.copy()
    F[::every] = F[::every, ::-1]
    return trimesh.Trimesh(m.vertices, F, process=False)


@pytest.mark.parametrize("every", [1, 3], ids=["inverted", "inconsistent"])
def test_bad_winding_is_detected_and_fixed_on_request(every: int) -> None:
    good = surface(ico(2))
    bad_mesh = flipped(ico(2), every)
    with pytest.warns(WindingWarning, match="fix_normals"):
        bad = Surface.from_mesh(bad_mesh)
    assert not np.allclose(bad.normals, good.normals)
    with warnings.catch_warnings():
        warnings.simplefilter("error", WindingWarning)
        fixed = Surface.from_mesh(bad_mesh, fix_normals=True)
    assert np.allclose(fixed.normals, good.normals, atol=1e-9)
    assert np.array_equal(fixed.vertices, good.vertices)  # contact indices unchanged
    assert np.array_equal(bad_mesh.faces, flipped(ico(2), every).faces)  # input not modified


def test_fix_normals_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = flipped(ico(2), 3)
    mesh = write_obj(tmp_path / "wound.obj", m.vertices, m.faces)
    good = write_obj(tmp_path / "good.obj", ico(2).vertices, ico(2).faces)
    c = ",".join(map(str, tetra_centers(m.vertices)))
    args = ["--centers", c, "--alpha", "0.3"]
    rc, err, _ = run_cli(capsys, "regions", str(mesh), *args, "--json", str(tmp_path / "a.json"))
    assert rc == 0 or rc == 2, err
    assert any("inconsistent face winding" in ln and "--fix-normals" in ln for ln in err), err
    rc, err, _ = run_cli(capsys, "regions", str(mesh), *args, "--fix-normals",
                         "--json", str(tmp_path / "b.json"))  # fmt: skip
    assert rc == 0, err
    assert not any("winding" in ln for ln in err), err
    rc, err, _ = run_cli(capsys, "regions", str(good), *args, "--json", str(tmp_path / "c.json"))
    assert rc == 0, err
    fixed, ref = (json.loads((tmp_path / f"{k}.json").read_text()) for k in "bc")
    assert fixed["regions"] == ref["regions"]
    assert fixed["parameters"]["fix_normals"] is True and fixed["mesh"]["inconsistent_edges"] == 0


# -- a patch that swallows the object, and huge wrench sets ------------------------------------


def test_patch_radius_larger_than_the_object_gives_an_answer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = ico(1)
    surf = surface(m)
    c = tetra_centers(m.vertices)
    res = compute_regions(surf, c, patch_radius=100.0, cone_edges=4, alpha=0.5)
    n = surf.n_vertices
    assert res.patch_sizes == [n] * 4
    assert all(len(r) == n for r in res.regions)  # every patch holds the whole object
    mesh = write_obj(tmp_path / "ico.obj", m.vertices, m.faces)
    out = tmp_path / "r.json"
    rc, err, _ = run_cli(capsys, "regions", str(mesh), "--centers", ",".join(map(str, c)),
                         "--patch-radius", "100", "--cone-edges", "4", "--force", "--json", str(out))  # fmt: skip
    assert rc == 0, err
    assert any("covers the whole object" in ln for ln in err), err
    assert json.loads(out.read_text())["regions"] == [r.tolist() for r in res.regions]


def test_hull_estimate_follows_the_calibration() -> None:
    # the measured sphere runs of icr_opt.guard's docstring, within 15 %
    for m, facets in [(560, 113205), (1960, 777254), (3647, 2214067), (7315, 8124503)]:
        est = estimate_hull(m)
        assert abs(est.facets / facets - 1) < 0.15, (m, est.facets, facets)
        assert est.memory_bytes == est.facets * 540
    assert estimate_hull(6).facets == 0 and estimate_hull(5000).facets > estimate_hull(4999).facets
    with pytest.raises(InputError):
        estimate_hull(-1)
    # a real hull: the estimate is pessimistic but of the right size
    surf = surface(ico(1))
    res = compute_regions(surf, tetra_centers(surf.vertices), patch_radius=100.0, cone_edges=4)
    actual = res.prototype.gws.n_simplices
    assert actual / 3 < estimate_hull(len(res.prototype.gws.W)).facets < actual * 3


def test_check_hull_size_warns_and_guards() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_hull_size(100).facets > 0  # small: silent
    with pytest.warns(HullSizeWarning, match=r"5001 wrenches: the hull will have about .* facets"):
        check_hull_size(5001)
    with pytest.raises(HullTooLarge, match=r"max_facets = 1000"):
        check_hull_size(5001, max_facets=1000)
    for bad in (0, -5, 2.5, "10", True):
        with pytest.raises(InputError):
            check_hull_size(10, max_facets=bad)  # type: ignore[arg-type]


def big_sphere() -> tuple[Surface, list[int]]:
    m = ico(3)  # 642 vertices: with r = 100 and L = 8, 5136 wrenches
    return surface(m), tetra_centers(m.vertices)


def test_huge_wrench_set_is_refused_before_the_hull() -> None:
    surf, c = big_sphere()
    t = time.perf_counter()
    with pytest.raises(HullTooLarge, match=r"5136 wrenches.*GB"):
        compute_regions(surf, c, patch_radius=100.0, max_facets=100_000)
    assert time.perf_counter() - t < 20  # the hull (minutes, gigabytes) never started


def test_max_facets_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    m = ico(3)
    mesh = write_obj(tmp_path / "ico3.obj", m.vertices, m.faces)
    c = ",".join(map(str, tetra_centers(m.vertices)))
    for command in ("quality", "regions"):
        out = tmp_path / f"{command}.json"
        rc, err, _ = run_cli(capsys, command, str(mesh), "--centers", c, "--patch-radius", "100",
                             "--force", "--max-facets", "100000", "--json", str(out), "--quiet")  # fmt: skip
        assert rc == 2 and len(err) == 1, err
        assert "5136 wrenches" in err[0] and "max_facets = 100000" in err[0], err
        assert not out.exists()


# -- Ctrl-C --------------------------------------------------------------------------------


def _interrupt(
    args: list[str], wait_for: str, tmp_path: Path, settle: float = 0.5
) -> tuple[int, list[str], float]:
    """Start ``icr-opt ARGS``, send SIGINT ``settle`` s after stderr shows ``wait_for``."""
    env = dict(os.environ)
    env.pop("ICR_OPT_DEBUG", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "icr_opt.cli", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
    )  # fmt: skip
    assert proc.stderr is not None
    seen: list[str] = []
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break
            seen.append(line.rstrip("\n"))
            if wait_for in line:
                break
        assert any(wait_for in ln for ln in seen), seen
        time.sleep(settle)  # well inside the long computation now
        t = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rest, out = proc.communicate(timeout=30)[::-1]
        took = time.monotonic() - t
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "Traceback" not in rest + out, rest
    return proc.returncode, rest.splitlines(), took


@pytest.mark.parametrize("command", ["regions", "quality"])
def test_ctrl_c_during_a_huge_hull(command: str, tmp_path: Path) -> None:
    m = ico(3)
    mesh = write_obj(tmp_path / "ico3.obj", m.vertices, m.faces)
    c = ",".join(map(str, tetra_centers(m.vertices)))
    out = tmp_path / "out" / "result.json"
    out.parent.mkdir()
    last_line = "5136 wrenches: the hull will have about"  # said just before the hull starts
    rc, rest, took = _interrupt(
        [command, str(mesh), "--centers", c, "--patch-radius", "100", "--force", "--json", str(out)],
        last_line, tmp_path,
    )  # fmt: skip
    assert rc == 130, rest
    assert rest == ["icr-opt: interrupted"], rest
    assert took < 10, took  # answered at once, not after qhull
    assert list(out.parent.iterdir()) == []


def test_ctrl_c_during_the_demo(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    rc, rest, took = _interrupt(["demo", "--out", str(out), "--no-pictures"], "cup:", tmp_path)
    assert rc == 130 and rest == ["icr-opt: interrupted"], rest
    assert took < 10, took
    for f in out.iterdir() if out.exists() else []:
        assert not f.name.startswith(".icr-"), f  # no temporary file left
        json.loads(f.read_text())  # whatever was written is whole


@requires_reference
def test_ctrl_c_while_the_fingers_grow_in_worker_threads(tmp_path: Path) -> None:
    """The growth runs in a thread pool under the command's worker thread: Ctrl-C must not wait
    for it (the interpreter would join the pool at exit) and must leave no file."""
    out = tmp_path / "out" / "result.json"
    out.parent.mkdir()
    args = [
        "regions", str(DATA / "beer_can.obj"), "--centers", "2842,3254,4411,5702",
        "--conventions", "icrcpp", "--mu", "0.8", "--cone-edges", "6", "--tws-radius", "0.02",
        "--patch-radius", "8", "--inclusion", "exact-patch", "--json", str(out),
    ]  # fmt: skip
    rc, rest, took = _interrupt(args, "building the prototype", tmp_path, settle=5.0)
    assert rc == 130, f"the run ended before SIGINT came ({rest}); pick a longer case"
    assert rest == ["icr-opt: interrupted"], rest
    assert took < 10, took
    assert list(out.parent.iterdir()) == []
