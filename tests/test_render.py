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
    describe_parameters,
    export_colored_mesh,
    face_fingers,
    finger_bitmask,
    render_comparison,
    render_grasp_figure,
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


def _panel(img: np.ndarray, x0: int, y0: int, size: int) -> np.ndarray:
    return img[y0 : y0 + size, x0 : x0 + size]


def _assert_in_frame(fig, ax, V: np.ndarray) -> None:
    """Every vertex projects inside the panel and below its title: the whole object in frame."""
    from mpl_toolkits.mplot3d import proj3d

    fig.canvas.draw()
    x, y, _ = proj3d.proj_transform(V[:, 0], V[:, 1], V[:, 2], ax.get_proj())
    px = ax.transData.transform(np.column_stack([x, y]))
    x0, y0, x1, y1 = ax.get_window_extent().extents
    assert px[:, 0].min() > x0 + 5 and px[:, 0].max() < x1 - 5, (px[:, 0].min(), x0, x1)
    assert px[:, 1].min() > y0 + 5, (px[:, 1].min(), y0)
    assert px[:, 1].max() < ax.title.get_window_extent().y0, "the title overlaps the object"


def test_comparison_png_shows_every_finger(tmp_path, cup_regions) -> None:
    import matplotlib.image as mpimg

    m, c, small, big = cup_regions
    path = tmp_path / "cup.png"
    out = render_comparison(m.vertices, m.faces, small, big, c, path, r=6.0)
    assert out == os.fspath(path) and path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["cup.png"]  # no temporary file left
    img = mpimg.imread(path)
    # index, middle and ring face one way: one overview view, then 3 finger panels (2 columns)
    assert abs(img.shape[1] - 2 * 520) <= 4 and abs(img.shape[0] - (2 * 520 + 0.65 * 120)) <= 4
    for row in (0, 1):
        overview = _panel(img, 0, 12 + row * 520, 520)
        for f in range(len(c)):
            assert _pixels_like(overview, PALETTE[f]) > 300, (row, f)
    point, patch = img[: 12 + 520], img[12 + 520 :]
    for f in range(len(c)):
        n_point, n_patch = _pixels_like(point, PALETTE[f]), _pixels_like(patch, PALETTE[f])
        assert n_patch > 2 * n_point, (f, n_point, n_patch)  # the bigger regions show bigger
    assert _pixels_like(img, MESH_GREY) > 50_000  # the mesh itself
    assert _pixels_like(img, PALETTE[4]) < 200  # an unused finger colour


@pytest.fixture(scope="module")
def cup_figure():
    m = load_builtin("cup")
    S = Surface.from_mesh(m, "paper")
    c = prototype_grasp("cup")
    P = compute_patches(S.graph, S.vertices, c, 6.0)
    regions = [P[i] for i in range(len(c))]
    fig = render_grasp_figure(m.vertices, m.faces, [("patches", regions)], c, title="cup")
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba()).astype(float) / 255.0
    return m, c, regions, fig, img


def test_figure_sees_every_centre(cup_figure) -> None:
    """The thumb opposes the other fingers: two views, and between them every centre shows."""
    m, c, regions, fig, img = cup_figure
    overviews = [
        ax for ax in fig.axes if hasattr(ax, "get_zlim") and ax.get_title().startswith("patches")
    ]
    assert [ax.get_title() for ax in overviews] == ["patches, view 1 of 2", "patches, view 2 of 2"]
    numbers = [t.get_text() for ax in overviews for t in ax.texts]  # numbered centres
    assert sorted(numbers) == ["1", "2", "3", "4"]
    for ax in overviews:
        _assert_in_frame(fig, ax, np.asarray(m.vertices))
    H = img.shape[0]
    head = int(round(0.45 * 120))
    both = img[head : head + 520, : 2 * 520]
    for f in range(len(c)):
        assert _pixels_like(both, PALETTE[f]) > 400, f  # every region shows in the overviews
    assert H == int(round(520 + 0.45 * 120 + 0.55 * 120))


def test_figure_has_a_panel_per_finger_and_the_legend_off_the_object(cup_figure) -> None:
    m, c, regions, fig, img = cup_figure
    panels = [ax for ax in fig.axes if ax.get_title().startswith("finger")]
    assert [ax.get_title() for ax in panels] == [
        f"finger {f + 1}: {len(regions[f])} vertices" for f in range(len(c))
    ]
    renderer = fig.canvas.get_renderer()
    legend = fig.legends[0].get_window_extent(renderer)
    for ax in fig.axes:
        assert not legend.overlaps(ax.get_window_extent(renderer))
    # each finger's own panel shows its region in its colour and no other finger's colour
    W = 2 * 520
    for f, ax in enumerate(panels):
        x0, y0, x1, y1 = ax.get_window_extent(renderer).extents
        crop = img[int(img.shape[0] - y1) : int(img.shape[0] - y0), int(x0) : int(x1)]
        assert x0 >= W - 2
        assert _pixels_like(crop, PALETTE[f]) > 100, f
        others = [_pixels_like(crop, PALETTE[g]) for g in range(len(c)) if g != f]
        assert max(others) < 30, (f, others)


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


def test_pencil_whole_and_close_up() -> None:
    m = load_builtin("pencil")
    S = Surface.from_mesh(m, "paper")
    c = prototype_grasp("pencil")
    P = compute_patches(S.graph, S.vertices, c, 3.0)
    regions = [P[i] for i in range(len(c))]
    fig = render_grasp_figure(m.vertices, m.faces, [("patches", regions)], c)
    overviews = [ax for ax in fig.axes if ax.get_title().startswith("patches")]
    for ax in overviews:
        _assert_in_frame(fig, ax, np.asarray(m.vertices))  # the whole pencil, not cropped
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba()).astype(float) / 255.0
    x_fingers = int(fig.axes[len(overviews)].get_window_extent().x0)
    seen = [_pixels_like(img[:, x_fingers:], PALETTE[f]) for f in range(len(c))]
    assert min(seen) > 150, seen  # the finger panels are close-ups of the grasp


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


def test_export_keeps_overlap_in_a_bitmask(tmp_path) -> None:
    import trimesh

    m = load_builtin("pencil")
    regions = [np.arange(0, 40), np.arange(30, 50), np.array([45])]
    bits = finger_bitmask(len(m.vertices), regions)
    assert bits[35] == 0b011 and bits[45] == 0b110 and bits[10] == 0b001 and bits[60] == 0
    ply, glb = tmp_path / "p.ply", tmp_path / "p.glb"
    export_colored_mesh(m.vertices, m.faces, regions, ply)
    export_colored_mesh(m.vertices, m.faces, regions, glb)
    back = trimesh.load(ply, process=False)
    data = back.metadata["_ply_raw"]["vertex"]["data"]
    assert (data["fingers"] == bits).all()
    col = np.asarray(back.visual.vertex_colors)[:, :3]
    assert (col[45] == np.round(_rgb(PALETTE[2]) * 255)).all()  # the smallest region on top
    assert (col[35] == np.round(_rgb(PALETTE[1]) * 255)).all()
    g = trimesh.load(glb, process=False, force="mesh")
    got = np.asarray(g.vertex_attributes["_fingers"]).ravel()
    assert len(got) == len(g.vertices)
    # the glTF may reorder vertices: match them by position
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(np.asarray(m.vertices)).query(np.asarray(g.vertices))
    assert dist.max() < 1e-3
    assert (got.astype(np.int64) == bits[idx]).all()
    assert np.asarray(g.visual.vertex_colors).shape == (len(g.vertices), 4)


def test_seen_from_occlusion_and_facing() -> None:
    from icr_opt._views import seen_from, vertex_normals

    box = trimesh_box()
    V, F = np.asarray(box.vertices), np.asarray(box.faces)
    top = int(np.argmax(V[:, 2] + 1e-3 * V[:, 0]))  # a corner on the top face
    up, side = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    seen = seen_from(V, F, [top], np.array([up, side]), vertex_normals(V, F))
    assert seen.tolist() == [[True, False]]
    # a plate above the corner hides it from above
    plate = np.array([[-2.0, -2.0, 3.0], [2.0, -2.0, 3.0], [0.0, 2.0, 3.0]])
    V2 = np.vstack([V, plate])
    F2 = np.vstack([F, [[len(V), len(V) + 1, len(V) + 2]]])
    assert not seen_from(V2, F2, [top], up[None, :])[0, 0]


def trimesh_box():
    import trimesh

    return trimesh.creation.box(extents=(2.0, 2.0, 2.0))


def test_choose_views_one_or_two() -> None:
    import trimesh

    from icr_opt._views import choose_views, visibility

    s = trimesh.creation.icosphere(3)
    V, F = np.asarray(s.vertices), np.asarray(s.faces)
    near = [
        int(np.argmin(np.linalg.norm(V - p, axis=1)))
        for p in ((0, -1, 0.2), (0.3, -1, 0), (0, 1, 0))
    ]
    one, seen1 = choose_views(visibility(V, F, near[:2]))
    assert len(one) == 1 and seen1.all()
    two, seen2 = choose_views(visibility(V, F, near))
    assert len(two) == 2 and seen2.any(axis=0).all()
    assert choose_views(visibility(V, F, near))[0] == two  # deterministic


def test_describe_parameters_shows_what_is_present() -> None:
    doc = {"object": "builtin:cup", "parameters": {"inclusion": "exact", "patch_radius": 6.0,
           "mu": 1.0, "cone_edges": 8, "alpha": 0.56, "tws_radius": 0.1}}  # fmt: skip
    assert describe_parameters(doc) == "builtin:cup: exact, r = 6, mu = 1, L = 8, alpha = 0.56"
    doc["parameters"].update(alpha=None, task={"kind": "polytope", "wrenches": [[0] * 6]},
                             soft_mu=0.2)  # fmt: skip
    title = describe_parameters(doc)
    assert "TWS radius 0.1" in title and "task polytope" in title and "soft mu = 0.2" in title
    doc["parameters"]["task"] = "gravity"
    assert "task gravity" in describe_parameters(doc)
    assert describe_parameters({"object": "x.obj"}) == "x.obj"


def test_cli_render_png_ply_glb(tmp_path) -> None:
    import json

    import matplotlib.image as mpimg

    from icr_opt.cli import main

    c = [int(x) for x in prototype_grasp("pencil")]
    doc = {"object": "builtin:pencil", "centers": c, "regions": [[x] for x in c],
           "parameters": {"inclusion": "simple", "patch_radius": 0.0, "mu": 1.0, "soft_mu": 0.3}}  # fmt: skip
    src = tmp_path / "r.json"
    src.write_text(json.dumps(doc))
    outs = [tmp_path / n for n in ("a.png", "a.ply", "a.glb")]
    argv = ["render", str(src), "--png", str(outs[0]), "--ply", str(outs[1]), "--glb", str(outs[2])]
    assert main(argv) == 0
    assert all(p.is_file() and p.stat().st_size > 0 for p in outs)
    img = mpimg.imread(outs[0])
    assert img.shape[0] > 500 and img.shape[1] > 1000
    with open(outs[2], "rb") as fh:
        assert fh.read(4) == b"glTF"
