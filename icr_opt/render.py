"""Headless pictures of contact regions (like the paper's Figs. 6-7) and coloured mesh exports.

matplotlib is imported only inside the functions, and always through the Agg canvas
(``matplotlib.figure.Figure`` + ``FigureCanvasAgg``): nothing here needs a display, and importing
:mod:`icr_opt` never imports matplotlib.

Faces are shaded with a simple Lambert model from their normals (light from the camera, a little
above and to the left); faces of a finger's region take that finger's colour from a colour-blind
friendly palette (Okabe-Ito).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .exceptions import InputError

__all__ = [
    "PALETTE",
    "MESH_GREY",
    "finger_color",
    "face_fingers",
    "vertex_fingers",
    "auto_view",
    "auto_bounds",
    "render_regions",
    "render_comparison",
    "export_colored_mesh",
]

#: Okabe-Ito colours, in the order fingers get them (orange, blue, bluish green, reddish purple,
#: vermillion, sky blue, yellow).
PALETTE: tuple[str, ...] = (
    "#E69F00",
    "#0072B2",
    "#009E73",
    "#CC79A7",
    "#D55E00",
    "#56B4E9",
    "#F0E442",
)
#: The colour of the mesh outside every region.
MESH_GREY = "#C8C8C8"

_AMBIENT, _DIFFUSE = 0.45, 0.55
_REGION_AMBIENT = 0.65


def _rgb(color: str) -> np.ndarray:
    h = color.lstrip("#")
    return np.array([int(h[i : i + 2], 16) for i in (0, 2, 4)], dtype=float) / 255.0


def finger_color(i: int) -> str:
    """The palette colour of finger ``i`` (0-based; the palette repeats after 7 fingers)."""
    return PALETTE[i % len(PALETTE)]


# --------------------------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------------------------


def _check_mesh(vertices: ArrayLike, faces: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        raise InputError(f"vertices must be an (n, 3) array, not shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise InputError(f"faces must be an (m, 3) array, not shape {F.shape}")
    if F.min() < 0 or F.max() >= len(V):
        raise InputError("a face refers to a vertex that does not exist")
    return V, F


def _region_masks(regions: Sequence[ArrayLike], n: int) -> np.ndarray:
    """``(F, n)`` bool: vertex ``s`` is in finger ``f``'s region."""
    masks = np.zeros((len(regions), n), dtype=bool)
    for f, reg in enumerate(regions):
        r = np.asarray(reg)
        if r.dtype == bool:
            if r.shape != (n,):
                raise InputError(f"region {f + 1}: a boolean mask must have {n} entries")
            masks[f] = r
            continue
        r = r.astype(np.int64).ravel()
        if r.size and (r.min() < 0 or r.max() >= n):
            raise InputError(f"region {f + 1}: vertex index out of range 0..{n - 1}")
        masks[f, r] = True
    return masks


def vertex_fingers(n_vertices: int, regions: Sequence[ArrayLike]) -> np.ndarray:
    """For every vertex, the first finger whose region holds it, or ``-1``. (n,) int."""
    masks = _region_masks(regions, n_vertices)
    out = np.full(n_vertices, -1, dtype=np.int64)
    for f in range(len(masks) - 1, -1, -1):
        out[masks[f]] = f
    return out


def face_fingers(faces: ArrayLike, n_vertices: int, regions: Sequence[ArrayLike]) -> np.ndarray:
    """The finger each face is coloured with, or ``-1``. (m,) int.

    A face belongs to the finger holding the majority (2 or 3) of its vertices (the lower finger
    on a tie). A region vertex left with no face of its own colour (an isolated vertex) colours
    its still uncoloured incident faces, so that every region shows.
    """
    F = np.asarray(faces, dtype=np.int64)
    masks = _region_masks(regions, n_vertices)
    out = np.full(len(F), -1, dtype=np.int64)
    if len(masks) == 0:
        return out
    counts = masks[:, F].sum(axis=2)  # (fingers, m)
    best = np.argmax(counts, axis=0)
    out = np.where(counts.max(axis=0) >= 2, best, -1)
    for f in range(len(masks)):
        covered = np.zeros(n_vertices, dtype=bool)
        covered[F[out == f].ravel()] = True
        lonely = masks[f] & ~covered
        if lonely.any():
            out[(out == -1) & lonely[F].any(axis=1)] = f
    return out


def _face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Outward, area-weighted vertex normals (faces wound outward)."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    vn = np.zeros_like(V)
    for k in range(3):
        np.add.at(vn, F[:, k], n)
    length = np.linalg.norm(vn, axis=1, keepdims=True)
    return np.divide(vn, length, out=np.zeros_like(vn), where=length > 0)


def _view_dir(elev: float, azim: float) -> np.ndarray:
    """Unit vector from the scene towards mplot3d's camera at ``(elev, azim)`` (degrees)."""
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def auto_view(
    vertices: ArrayLike, faces: ArrayLike, centers: ArrayLike, regions: Sequence[ArrayLike] = ()
) -> tuple[float, float]:
    """A camera ``(elev, azim)`` in degrees that faces as many contact regions as it can.

    Every candidate view (elevation -30..60 by 15, azimuth by 15) scores
    ``sum_f sqrt(max(0, n_f . v))`` with ``n_f`` the mean outward normal of finger ``f``'s centre
    and region, minus ``0.01 |elev - 25|`` (a slightly raised camera reads best); the best one wins
    (deterministic).
    """
    V, F = _check_mesh(vertices, faces)
    c = np.asarray(centers, dtype=np.int64).ravel()
    if c.size == 0:
        return 20.0, -60.0
    vn = _vertex_normals(V, F)
    masks = _region_masks(regions, len(V)) if len(regions) else np.zeros((0, len(V)), bool)
    dirs = []
    for f, s in enumerate(c):
        n = vn[s].copy()
        if f < len(masks) and masks[f].any():
            n = n + vn[masks[f]].mean(axis=0)
        length = np.linalg.norm(n)
        dirs.append(n / length if length > 0 else n)
    D = np.asarray(dirs)
    best, best_score = (20.0, -60.0), -np.inf
    for elev in (15.0, 30.0, 0.0, 45.0, -15.0, 60.0, -30.0):
        for azim in np.arange(-180.0, 180.0, 15.0):
            v = _view_dir(elev, azim)
            score = np.sqrt(np.clip(D @ v, 0.0, None)).sum() - 0.01 * abs(elev - 25.0)
            if score > best_score + 1e-12:
                best, best_score = (elev, float(azim)), score
    return best


def auto_bounds(
    vertices: ArrayLike, regions: Sequence[ArrayLike], centers: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """The box ``(lo, hi)`` to show: the whole mesh, or a close-up of the grasp on a long object.

    When the centres and regions span less than about a third of the object (a pencil), the
    view is cropped to a cube around them (1.5 times their extent plus 8 % of the object's);
    otherwise it is the mesh's bounding box.
    """
    V = np.asarray(vertices, dtype=float)
    lo, hi = V.min(axis=0), V.max(axis=0)
    c = np.asarray(centers, dtype=np.int64).ravel()
    used = np.zeros(len(V), dtype=bool)
    if len(regions):
        used |= _region_masks(regions, len(V)).any(axis=0)
    used[c] = True
    if not used.any():
        return lo, hi
    P = V[used]
    mid = (P.min(axis=0) + P.max(axis=0)) / 2
    size = float((hi - lo).max())
    half = 0.75 * float((P.max(axis=0) - P.min(axis=0)).max()) + 0.04 * size
    if half >= 0.3 * size:
        return lo, hi
    return mid - half, mid + half


# --------------------------------------------------------------------------------------------
# drawing
# --------------------------------------------------------------------------------------------


def _new_figure(figsize: tuple[float, float], dpi: int) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def render_regions(
    vertices: ArrayLike,
    faces: ArrayLike,
    regions: Sequence[ArrayLike],
    centers: ArrayLike,
    *,
    title: str | None = None,
    ax: Any = None,
    view: tuple[float, float] | None = None,
    labels: Sequence[str] | None = None,
    legend: bool = True,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
) -> Any:
    """Draw the mesh with every finger's contact region in its colour and the centres as dots.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        Wound outward (as built-in and trimesh-loaded closed meshes are).
    regions : sequence of (k_f,) int or (n,) bool
        One vertex set per finger.
    centers : (F,) int
        The prototype's centre vertex of every finger.
    title : str, optional
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Draw into this axes; a new 700 x 700 px Agg figure is made if omitted.
    view : (elev, azim), optional
        Camera angles in degrees; :func:`auto_view` picks one if omitted.
    labels : sequence of str, optional
        Finger names for the legend (default ``finger 1..F``).
    legend : bool
        Draw the legend ``finger f (n vertices)``.
    bounds : (lo, hi), optional
        The box to show; faces not wholly inside it are left out. :func:`auto_bounds` if
        omitted (a close-up of the grasp on a long object such as the pencil).

    Returns
    -------
    The 3D axes (its figure is ``ax.figure``). Centres on the far side of the object are not
    drawn; the legend marks them ``back``.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    V, F = _check_mesh(vertices, faces)
    c = np.asarray(centers, dtype=np.int64).ravel()
    if c.size and (c.min() < 0 or c.max() >= len(V)):
        raise InputError(f"centre index out of range 0..{len(V) - 1}")
    n_fingers = max(len(regions), len(c))
    if ax is None:
        fig = _new_figure((700 / 120, 700 / 120), 120)
        ax = fig.add_subplot(1, 1, 1, projection="3d")
    elev, azim = view if view is not None else auto_view(V, F, c, regions)
    cam = _view_dir(elev, azim)

    fn = _face_normals(V, F)
    front = fn @ cam > 0.0  # orthographic projection: back faces can never show
    owner = face_fingers(F, len(V), regions)
    light = _view_dir(elev + 25.0, azim + 20.0)
    lambert = np.clip(fn @ light, 0.0, 1.0)
    # grey faces are shaded strongly (the shape reads), coloured ones gently (the colour reads)
    shade = np.where(owner >= 0, _REGION_AMBIENT + (1 - _REGION_AMBIENT) * lambert,
                     _AMBIENT + _DIFFUSE * lambert)  # fmt: skip
    base = np.tile(_rgb(MESH_GREY), (len(F), 1))
    for f in range(len(regions)):
        base[owner == f] = _rgb(finger_color(f))
    rgb = np.clip(base * shade[:, None], 0.0, 1.0)

    lo, hi = auto_bounds(V, regions, c) if bounds is None else bounds
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    inside = np.all((V >= lo - 1e-9) & (V <= hi + 1e-9), axis=1)
    keep = np.flatnonzero(front & inside[F].all(axis=1))
    poly = Poly3DCollection(
        V[F[keep]],
        facecolors=rgb[keep],
        edgecolors=rgb[keep],
        linewidths=0.15,
        zsort="average",
    )
    ax.add_collection3d(poly)

    ax.set_proj_type("ortho")
    ax.computed_zorder = False
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=1.25)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()

    vn = _vertex_normals(V, F)
    seen = vn[c] @ cam > 0.05 if c.size else np.zeros(0, bool)
    offset = 0.01 * half
    for f, s in enumerate(c):
        if seen[f] and inside[s]:  # centres on the far side are only named in the legend
            p = V[s] + offset * vn[s]
            ax.scatter(
                *p, s=110, c="white", edgecolors="black", linewidths=1.8,
                depthshade=False, zorder=5,
            )  # fmt: skip

    if legend and n_fingers:
        masks = _region_masks(regions, len(V))
        handles: list[Any] = []
        for f in range(n_fingers):
            name = labels[f] if labels is not None and f < len(labels) else f"finger {f + 1}"
            size = int(masks[f].sum()) if f < len(masks) else 0
            back = "" if f >= len(c) or seen[f] else ", back"
            handles.append(
                Patch(
                    facecolor=finger_color(f),
                    edgecolor="black",
                    label=f"{name} ({size} vertices{back})",
                )
            )
        handles.append(
            Line2D([], [], marker="o", ls="", mec="black", mfc="white", ms=9, label="centre")
        )
        ax.legend(handles=handles, loc="lower left", fontsize=9, frameon=True, framealpha=0.9)
    if title:
        ax.set_title(title, fontsize=13)
    return ax


def _atomic_write(path: str | os.PathLike[str], write: Callable[[str], None]) -> str:
    """Write through :func:`icr_opt.io.atomic_write` and return the path."""
    from .io import atomic_write

    atomic_write(path, write)
    return os.fspath(path)


def render_comparison(
    vertices: ArrayLike,
    faces: ArrayLike,
    left_regions: Sequence[ArrayLike],
    right_regions: Sequence[ArrayLike],
    centers: ArrayLike,
    path: str | os.PathLike[str],
    titles: tuple[str, str] | None = None,
    *,
    r: float | None = None,
    units: str = "mm",
    view: tuple[float, float] | None = None,
    labels: Sequence[str] | None = None,
    dpi: int = 120,
) -> str:
    """Two panels side by side (point-contact and patch-contact regions), saved as a PNG.

    Parameters
    ----------
    vertices, faces, centers
        As for :func:`render_regions`.
    left_regions, right_regions : sequence of vertex sets
        Usually ``ICR^0`` (left) and ``ICR^P`` (right).
    path : path-like
        Output PNG, written atomically (a temporary file in the same folder, then ``os.replace``).
    titles : (str, str), optional
        Default ``("ICR^0 point contact", "ICR^P patch contact, r = <r> <units>")``.
    r : float, optional
        Patch radius for the default right-hand title.
    view : (elev, azim), optional
        One camera for both panels; :func:`auto_view` on the right-hand regions if omitted.
    dpi : int
        The figure is 1400 x 700 px at 120 dpi.

    Returns
    -------
    str, the path written.
    """
    V, F = _check_mesh(vertices, faces)
    if titles is None:
        right = "ICR$^P$ patch contact" + (f", r = {r:g} {units}" if r is not None else "")
        titles = ("ICR$^0$ point contact", right)
    if view is None:
        view = auto_view(V, F, centers, right_regions)
    both = list(left_regions) + list(right_regions)
    bounds = auto_bounds(V, both, centers)
    fig = _new_figure((1400 / 120, 700 / 120), dpi)
    for k, (regs, ttl) in enumerate(((left_regions, titles[0]), (right_regions, titles[1]))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        render_regions(
            V, F, regs, centers, title=ttl, ax=ax, view=view, labels=labels, bounds=bounds
        )
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.93, wspace=0.0)
    return _atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def export_colored_mesh(
    vertices: ArrayLike,
    faces: ArrayLike,
    regions: Sequence[ArrayLike],
    path: str | os.PathLike[str],
) -> str:
    """Save the mesh with per-vertex colours: each finger's region in its colour, grey elsewhere.

    The format follows the extension (``.ply``, ``.glb``, ``.obj``, ``.off``, ... anything trimesh
    exports); the file is written atomically. A vertex in several regions takes the first
    finger's colour. Vertex order is kept.

    Returns
    -------
    str, the path written.
    """
    import trimesh

    V, F = _check_mesh(vertices, faces)
    owner = vertex_fingers(len(V), regions)
    table = np.vstack([_rgb(finger_color(f)) for f in range(max(len(regions), 1))])
    rgb = np.where((owner >= 0)[:, None], table[np.maximum(owner, 0)], _rgb(MESH_GREY))
    colors = np.column_stack([np.round(rgb * 255), np.full(len(V), 255)]).astype(np.uint8)
    mesh = trimesh.Trimesh(V, F, vertex_colors=colors, process=False)
    ext = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if not ext:
        raise InputError(f"cannot tell the mesh format of {os.fspath(path)!r}: no extension")
    try:
        data = mesh.export(file_type=ext)
    except (ValueError, NotImplementedError, KeyError) as exc:
        raise InputError(f"cannot export a mesh as .{ext}: {exc}") from exc

    if not isinstance(data, (bytes, str)):
        raise InputError(f"cannot export a mesh as .{ext}: it needs several files")
    blob = data if isinstance(data, bytes) else data.encode()

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(blob)

    return _atomic_write(path, write)


#: Mesh formats a coloured mesh can be written as: trimesh's single-file exporters.
MESH_FORMATS = ("ply", "obj", "off", "stl", "glb", "dae", "3mf")


def mesh_format(path: str | os.PathLike[str], what: str = "mesh output") -> str:
    """The export format of a coloured mesh named ``path``, from its extension.

    Raises
    ------
    InputError
        No extension, or one that is not a mesh format written as one file
        (:data:`MESH_FORMATS`). Checked before any work (``icr-opt render --ply``).
    """
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower().lstrip(".")
    if not ext:
        raise InputError(
            f"{what}: cannot tell the mesh format of {p}: no extension (use one of "
            f"{', '.join('.' + f for f in MESH_FORMATS)})"
        )
    if ext not in MESH_FORMATS:
        raise InputError(
            f"{what}: cannot write a mesh as .{ext} ({p}); use one of "
            f"{', '.join('.' + f for f in MESH_FORMATS)}"
        )
    return ext
