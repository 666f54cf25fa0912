"""Headless rendering of regions and coloured mesh export."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from icr_opt.contact import compute_patches
from icr_opt.exceptions import InputError
from icr_opt.objects import load_builtin, prototype_grasp
from icr_opt.render import (
    MESH_GREY,
    PALETTE,
    auto_view,
    export_colored_mesh,
    face_fingers,
    render_comparison,
    render_regions,
    vertex_fingers,
)
from icr_opt.surface import Surface


def _rgb(color: str) -> np.ndarray:
    return np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)]) / 255.0


def _pixels_like(img: np.ndarray, color: str) -> int:
    """Pixels that are a Lambert-shaded version ``s * color`` of a palette colour."""
    p = img[..., :3].reshape(-1, 3).astype(float)
    q = _rgb(color)
    s = p @ q / (q @ q)
    resid = np.linalg.norm(p - s[:, None] * q, axis=1)
    return int(((resid < 0.05) & (s > 0.4) & (s < 1.05)).sum())


@pytest.fixture(scope="module")
def cup_regions():
    m = load_builtin("cup")
    S = Surface.from_mesh(m, "paper")
    c = prototype_grasp("cup")[1:]  # index, middle, ring: all on the side the camera faces
    small = compute_patches(S.graph, S.vertices, c, 6.0)
    big = compute_patches(S.graph, S.vertices, c, 12.0)
    return m, c, [small[i] for i in range(len(c))], [big[i] for i in range(len(c))]


def test_comparison_png_shows_every_finger(tmp_path, cup_regions) -> None:
    import matplotlib.image as mpimg

    m, c, small, big = cup_regions
    path = tmp_path / "cup.png"
    out = render_comparison(m.vertices, m.faces, small, big, c, path, r=6.0)
    assert out == os.fspath(path) and path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["cup.png"]  # no temporary file left
    img = mpimg.imread(path)
    assert abs(img.shape[1] - 1400) <= 4 and abs(img.shape[0] - 700) <= 4
    left, right = img[:, :700], img[:, 700:]
    for f in range(len(c)):
        n_left, n_right = _pixels_like(left, PALETTE[f]), _pixels_like(right, PALETTE[f])
        assert n_left > 800, (f, n_left)
        assert n_right > 2 * n_left, (f, n_left, n_right)  # the bigger regions show bigger
    assert _pixels_like(img, MESH_GREY) > 50_000  # the mesh itself
    assert _pixels_like(img, PALETTE[4]) < 200  # an unused finger colour


def test_render_regions_axes_and_view(cup_regions) -> None:
    m, c, small, _ = cup_regions
    ax = render_regions(m.vertices, m.faces, small, c, title="t", view=(30.0, -60.0))
    assert (ax.elev, ax.azim) == (30.0, -60.0)
    assert ax.get_title() == "t"
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts[0] == f"finger 1 ({len(small[0])} vertices)"


def test_auto_view_faces_the_fingers(cup_regions) -> None:
    m, c, small, _ = cup_regions
    elev, azim = auto_view(m.vertices, m.faces, c, small)
    assert 0.0 <= elev <= 45.0
    assert abs(azim - (-90.0)) <= 30.0  # the fingers are on the -y side


def test_pencil_close_up(tmp_path) -> None:
    import matplotlib.image as mpimg

    m = load_builtin("pencil")
    S = Surface.from_mesh(m, "paper")
    c = prototype_grasp("pencil")
    P = compute_patches(S.graph, S.vertices, c, 3.0)
    regions = [P[i] for i in range(len(c))]
    path = tmp_path / "pencil.png"
    render_comparison(m.vertices, m.faces, [[s] for s in c], regions, c, path)
    img = mpimg.imread(path)
    seen = [_pixels_like(img, PALETTE[f]) for f in range(len(c))]
    assert sum(n > 300 for n in seen) >= 2, seen  # a close-up, not a thin stick


def test_face_fingers_majority() -> None:
    faces = np.array([[0, 1, 2], [1, 2, 3], [3, 4, 5]])
    owner = face_fingers(faces, 6, [np.array([0, 1]), np.array([2, 3])])
    assert owner.tolist() == [0, 1, -1]
    # an isolated region vertex colours its incident faces
    assert face_fingers(faces, 6, [np.array([5])]).tolist() == [-1, -1, 0]
    assert vertex_fingers(6, [np.array([0, 1]), np.array([1, 5])]).tolist() == [0, 0, -1, -1, -1, 1]


@pytest.mark.parametrize("ext", ["ply", "glb"])
def test_export_colored_mesh(tmp_path, cup_regions, ext) -> None:
    import trimesh

    m, _, small, _ = cup_regions
    path = tmp_path / f"cup.{ext}"
    export_colored_mesh(m.vertices, m.faces, small, path)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]
    back = trimesh.load(path, process=False, force="mesh")
    assert len(back.vertices) == len(m.vertices)
    col = np.asarray(back.visual.vertex_colors)
    assert col.shape == (len(m.vertices), 4)
    if ext == "ply":  # PLY keeps the vertex order
        for f, reg in enumerate(small):
            assert (col[reg, :3] == np.round(_rgb(PALETTE[f]) * 255)).all()
        rest = np.setdiff1d(np.arange(len(m.vertices)), np.concatenate(small))
        assert (col[rest, :3] == np.round(_rgb(MESH_GREY) * 255)).all()
    else:
        n_colored = sum(len(r) for r in small)
        assert (col[:, :3] != np.round(_rgb(MESH_GREY) * 255)).any(axis=1).sum() == n_colored


def test_bad_inputs(tmp_path) -> None:
    V = np.eye(3)
    F = np.array([[0, 1, 2]])
    with pytest.raises(InputError):
        render_regions(V, F, [np.array([7])], [0])
    with pytest.raises(InputError):
        export_colored_mesh(V, F, [], tmp_path / "mesh")


def test_no_matplotlib_at_import() -> None:
    code = "import sys, icr_opt.render, icr_opt.objects; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=os.getcwd())
