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
    "finger_bitmask",
    "auto_view",
    "auto_bounds",
    "render_regions",
    "render_comparison",
    "render_grasp_figure",
    "describe_parameters",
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


def vertex_fingers(
    n_vertices: int, regions: Sequence[ArrayLike], smallest_on_top: bool = False
) -> np.ndarray:
    """For every vertex, the first finger whose region holds it, or ``-1``. (n,) int.

    With ``smallest_on_top``, the finger with the smallest region holding it (the lower finger
    on a tie), as the pictures paint overlapping regions.
    """
    masks = _region_masks(regions, n_vertices)
    out = np.full(n_vertices, -1, dtype=np.int64)
    order = range(len(masks) - 1, -1, -1)
    if smallest_on_top:
        order = sorted(range(len(masks)), key=lambda f: (-int(masks[f].sum()), -f))  # type: ignore[assignment]
    for f in order:
        out[masks[f]] = f
    return out


def finger_bitmask(n_vertices: int, regions: Sequence[ArrayLike]) -> np.ndarray:
    """For every vertex, bit ``f`` set when finger ``f``'s region holds it. (n,) uint16 (uint32
    past 16 fingers), so that overlapping regions stay apart in an exported mesh."""
    masks = _region_masks(regions, n_vertices)
    dtype = np.uint16 if len(masks) <= 16 else np.uint32
    out = np.zeros(n_vertices, dtype=np.uint64)
    for f in range(len(masks)):
        out[masks[f]] |= np.uint64(1) << np.uint64(f)
    return out.astype(dtype)


def face_fingers(
    faces: ArrayLike,
    n_vertices: int,
    regions: Sequence[ArrayLike],
    smallest_on_top: bool = False,
) -> np.ndarray:
    """The finger each face is coloured with, or ``-1``. (m,) int.

    A face belongs to the finger holding the majority (2 or 3) of its vertices (the lower finger
    on a tie). A region vertex left with no face of its own colour (an isolated vertex) colours
    its still uncoloured incident faces, so that every region shows.

    With ``smallest_on_top`` the regions are painted one over another instead, largest first:
    a face takes the smallest region holding 2 or 3 of its vertices, so that a small region
    inside a large one stays visible.
    """
    F = np.asarray(faces, dtype=np.int64)
    masks = _region_masks(regions, n_vertices)
    out = np.full(len(F), -1, dtype=np.int64)
    if len(masks) == 0:
        return out
    if smallest_on_top:
        order = sorted(range(len(masks)), key=lambda f: (-int(masks[f].sum()), -f))
        for f in order:
            out[masks[f][F].sum(axis=1) >= 2] = f
        for f in order:
            covered = np.zeros(n_vertices, dtype=bool)
            covered[F[out == f].ravel()] = True
            lonely = masks[f] & ~covered
            if lonely.any():
                out[(out == -1) & lonely[F].any(axis=1)] = f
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
    """A camera ``(elev, azim)`` in degrees that sees as many centres as one camera can.

    The first view of :func:`icr_opt._views.choose_views`: among the candidate views (elevation
    -45..75 by 15, azimuth by 15) the one that sees most centres, a centre counting as seen
    when it faces the camera and nothing of the mesh hides it; ties go to the view that faces
    them most squarely (deterministic). ``regions`` is accepted for compatibility and unused.
    :func:`render_grasp_figure` adds a second view where one cannot see every centre.
    """
    from ._views import choose_views, visibility

    V, F = _check_mesh(vertices, faces)
    c = np.asarray(centers, dtype=np.int64).ravel()
    if c.size == 0:
        return 20.0, -60.0
    views, _ = choose_views(visibility(V, F, c), max_views=1)
    return views[0]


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


#: Zoom of a panel whose limits are the object's bounding sphere: the sphere fills about 80 % of
#: the panel's height, so the whole object is in frame from every direction, clear of the title.
_FRAME_ZOOM = 1.35


def _frame(ax: Any, lo: np.ndarray, hi: np.ndarray, V: np.ndarray | None = None) -> None:
    """Set a panel's limits to the bounding sphere of ``V``, or to the ball inscribed in the
    close-up box ``lo..hi``."""
    mid = (lo + hi) / 2
    if V is not None:
        radius = float(np.linalg.norm(V - mid, axis=1).max())
    else:
        radius = float((hi - lo).max()) / 2
    radius = radius or 1.0
    ax.set_xlim(mid[0] - radius, mid[0] + radius)
    ax.set_ylim(mid[1] - radius, mid[1] + radius)
    ax.set_zlim(mid[2] - radius, mid[2] + radius)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=_FRAME_ZOOM)


def _text_color(color: str) -> str:
    """Black or white, whichever reads on ``color`` (relative luminance)."""
    r, g, b = _rgb(color)
    return "black" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.45 else "white"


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
    only: int | None = None,
) -> Any:
    """Draw the mesh with every finger's contact region in its colour and the numbered centres.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        Wound outward (as built-in and trimesh-loaded closed meshes are).
    regions : sequence of (k_f,) int or (n,) bool
        One vertex set per finger. Where regions overlap, the smaller one is painted on top.
    centers : (F,) int
        The prototype's centre vertex of every finger, drawn as a dot in the finger's colour
        with its number, where the camera sees it (facing it and not hidden by the mesh).
    title : str, optional
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Draw into this axes; a new 700 x 700 px Agg figure is made if omitted.
    view : (elev, azim), optional
        Camera angles in degrees; :func:`auto_view` picks one if omitted.
    labels : sequence of str, optional
        Finger names for the legend (default ``finger 1..F``).
    legend : bool
        Draw the legend ``finger f (n vertices)`` beside the panel (off the object).
    bounds : (lo, hi), optional
        A close-up: the box to show, faces not wholly inside it left out. By default the whole
        object is in frame (the panel's limits are its bounding sphere).
    only : int, optional
        Colour only this finger's region and draw only its centre.

    Returns
    -------
    The 3D axes (its figure is ``ax.figure``). The legend marks a centre the camera does not
    see ``not seen``.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ._views import seen_from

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
    shown = list(regions)
    if only is not None:
        shown = [r if f == only else np.zeros(0, np.int64) for f, r in enumerate(regions)]
    owner = face_fingers(F, len(V), shown, smallest_on_top=True)
    light = _view_dir(elev + 25.0, azim + 20.0)
    lambert = np.clip(fn @ light, 0.0, 1.0)
    # grey faces are shaded strongly (the shape reads), coloured ones gently (the colour reads)
    shade = np.where(owner >= 0, _REGION_AMBIENT + (1 - _REGION_AMBIENT) * lambert,
                     _AMBIENT + _DIFFUSE * lambert)  # fmt: skip
    base = np.tile(_rgb(MESH_GREY), (len(F), 1))
    for f in range(len(regions)):
        base[owner == f] = _rgb(finger_color(f))
    rgb = np.clip(base * shade[:, None], 0.0, 1.0)

    if bounds is None:
        lo, hi = V.min(axis=0), V.max(axis=0)
        inside = np.ones(len(V), dtype=bool)
    else:
        lo, hi = np.asarray(bounds[0], dtype=float), np.asarray(bounds[1], dtype=float)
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
    _frame(ax, lo, hi, V if bounds is None else None)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()

    vn = _vertex_normals(V, F)
    seen = seen_from(V, F, c, cam[None, :], vn)[:, 0] if c.size else np.zeros(0, bool)
    size = float((hi - lo).max()) or 1.0
    for f, s in enumerate(c):
        if not (seen[f] and inside[s]) or (only is not None and f != only):
            continue
        color = finger_color(f)
        p = V[s] + 0.01 * size * vn[s]
        if only is not None:  # a finger's own panel: a ring, so that a small region shows
            ax.scatter(*p, s=90, facecolors="none", edgecolors="black", linewidths=1.2,
                       depthshade=False, zorder=5)  # fmt: skip
            continue
        ax.scatter(*p, s=150, c=color, edgecolors="black", linewidths=1.2, depthshade=False,
                   zorder=5)  # fmt: skip
        ax.text(*p, str(f + 1), ha="center", va="center", fontsize=7.5, fontweight="bold",
                color=_text_color(color), zorder=6)  # fmt: skip

    if legend and n_fingers:
        masks = _region_masks(regions, len(V))
        handles: list[Any] = []
        for f in range(n_fingers):
            name = labels[f] if labels is not None and f < len(labels) else f"finger {f + 1}"
            n = int(masks[f].sum()) if f < len(masks) else 0
            back = "" if f >= len(c) or seen[f] else ", not seen"
            handles.append(
                Patch(facecolor=finger_color(f), edgecolor="black",
                      label=f"{name} ({n} vertices{back})")
            )  # fmt: skip
        handles.append(
            Line2D([], [], marker="o", ls="", mec="black", mfc="white", ms=9,
                   label="centre (numbered)")
        )  # fmt: skip
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9,
                  frameon=False)  # fmt: skip
    if title:
        ax.set_title(title, fontsize=13)
    return ax


def _close_up(
    V: np.ndarray, regions: Sequence[ArrayLike], centers: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`auto_bounds` where it crops (a long object), else None (the whole object)."""
    lo, hi = auto_bounds(V, regions, centers)
    if np.allclose(lo, V.min(axis=0)) and np.allclose(hi, V.max(axis=0)):
        return None
    return lo, hi


def render_grasp_figure(
    vertices: ArrayLike,
    faces: ArrayLike,
    rows: Sequence[tuple[str, Sequence[ArrayLike]]],
    centers: ArrayLike,
    *,
    labels: Sequence[str] | None = None,
    title: str | None = None,
    views: Sequence[tuple[float, float]] | None = None,
    max_views: int = 3,
    panel_px: int = 520,
    dpi: int = 120,
) -> Any:
    """A figure that shows every finger: overview views and one small panel per finger.

    Each row is one set of regions (e.g. ``ICR^0`` and ``ICR^P``): first the overview panels,
    the whole object in frame from the views of :func:`icr_opt._views.choose_views` (one when
    one camera sees every centre, else two, or three where two cannot; chosen by the centres'
    visibility), every region in
    its finger's colour (the smaller on top where they overlap) and the centres numbered; then a
    small panel per finger, with only that finger's region and centre, from the view that looks
    most squarely at it (a close-up of the grasp on a long object). The legend is a strip below
    the panels.

    Parameters
    ----------
    vertices, faces, centers
        As for :func:`render_regions`.
    rows : sequence of (title, regions)
    labels : sequence of str, optional
        Finger names (default ``finger 1..F``).
    title : str, optional
        The figure's title (e.g. the parameters of the run).
    views : sequence of (elev, azim), optional
        The overview cameras; chosen from the centres' visibility if omitted.
    max_views : int
        At most this many overview views.
    panel_px : int
        The size of an overview panel in pixels (a finger's panel is half of it).

    Returns
    -------
    matplotlib.figure.Figure (Agg canvas).
    """
    from matplotlib.gridspec import GridSpec
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from ._views import choose_views, finger_view, visibility

    V, F = _check_mesh(vertices, faces)
    c = np.asarray(centers, dtype=np.int64).ravel()
    if c.size and (c.min() < 0 or c.max() >= len(V)):
        raise InputError(f"centre index out of range 0..{len(V) - 1}")
    if not rows:
        raise InputError("render_grasp_figure: no regions to draw")
    n_fingers = max(len(c), *(len(regs) for _, regs in rows))
    vis = visibility(V, F, c)
    if views is None:
        views, _ = choose_views(vis, max_views=max_views)
    views = list(views)
    k = len(views)
    ncf = max(1, -(-n_fingers // 2))  # finger panels: two rows of ncf columns
    head, foot = (0.45 if title else 0.1), 0.55  # inches for the title and the legend
    panel = panel_px / dpi
    width = panel * (k + ncf / 2)
    height = panel * len(rows) + head + foot
    fig = _new_figure((width, height), dpi)
    gs = GridSpec(
        2 * len(rows), 2 * k + ncf, figure=fig, left=0.0, right=1.0, wspace=0.0, hspace=0.12,
        top=1.0 - head / height, bottom=foot / height,
        width_ratios=[1.0] * (2 * k) + [1.0] * ncf,
    )  # fmt: skip
    all_regions = [r for _, regs in rows for r in regs]
    close = _close_up(V, all_regions, c)
    for i, (row_title, regs) in enumerate(rows):
        for j, view in enumerate(views):
            ax = fig.add_subplot(gs[2 * i : 2 * i + 2, 2 * j : 2 * j + 2], projection="3d")
            ttl = row_title if k == 1 else f"{row_title}, view {j + 1} of {k}"
            render_regions(V, F, regs, c, ax=ax, view=view, legend=False)
            ax.set_title(ttl, fontsize=11, y=0.99)
        masks = _region_masks(regs, len(V))
        for f in range(n_fingers):
            ax = fig.add_subplot(gs[2 * i + f // ncf, 2 * k + f % ncf], projection="3d")
            reg = np.flatnonzero(masks[f]) if f < len(masks) else np.zeros(0, np.int64)
            fv = finger_view(vis, f, reg) if f < len(c) else views[0]
            render_regions(V, F, regs, c, ax=ax, view=fv, legend=False, bounds=close, only=f)
            name = labels[f] if labels is not None and f < len(labels) else f"finger {f + 1}"
            hidden = f < len(c) and not vis.seen[f].any()  # e.g. inside a cavity
            ax.set_title(f"{name}: {len(reg)} vertices" + (" (centre hidden)" if hidden else ""),
                         fontsize=9, y=0.97)  # fmt: skip
    handles: list[Any] = [
        Patch(facecolor=finger_color(f), edgecolor="black",
              label=labels[f] if labels is not None and f < len(labels) else f"finger {f + 1}")
        for f in range(n_fingers)
    ]  # fmt: skip
    handles.append(Line2D([], [], marker="o", ls="", mec="black", mfc="white", ms=9,
                          label="centre (numbered, where the camera sees it)"))  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9,
               frameon=False, bbox_to_anchor=(0.5, 0.0))  # fmt: skip
    if title:
        fig.suptitle(title, fontsize=12, y=1.0 - 0.08 / height)
    return fig


def describe_parameters(doc: dict[str, Any]) -> str:
    """A one-line title from a regions JSON document: the object and the run's parameters.

    Shows what the document's ``parameters`` hold among the inclusion test, ``r``, ``mu``,
    ``L``, ``alpha`` or the TWS radius, the task (its ``kind`` where it is a mapping) and
    ``soft_mu``, and any other scalar ``task*`` key; absent or null keys are left out.
    """
    p = doc.get("parameters") or {}
    parts: list[str] = []

    def num(v: Any) -> str:
        return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)

    if p.get("inclusion"):
        parts.append(str(p["inclusion"]))
    if p.get("patch_radius") is not None:
        parts.append(f"r = {num(p['patch_radius'])}")
    if p.get("mu") is not None:
        parts.append(f"mu = {num(p['mu'])}")
    if p.get("cone_edges") is not None:
        parts.append(f"L = {num(p['cone_edges'])}")
    if p.get("alpha") is not None:
        parts.append(f"alpha = {num(p['alpha'])}")
    elif p.get("tws_radius") is not None:
        parts.append(f"TWS radius {num(p['tws_radius'])}")
    task = p.get("task")
    if isinstance(task, dict):
        kind = task.get("kind") or task.get("type") or task.get("name")
        if kind:
            parts.append(f"task {kind}")
    elif task is not None:
        parts.append(f"task {task}")
    for key in sorted(p):
        v = p[key]
        if key.startswith("task") and key != "task" and isinstance(v, (str, int, float)):
            if not isinstance(v, bool):
                parts.append(f"{key.replace('_', ' ')} {num(v)}")
    if p.get("soft_mu") is not None:
        parts.append(f"soft mu = {num(p['soft_mu'])}")
    name = doc.get("object") or ""
    return f"{name}: {', '.join(parts)}" if parts else str(name)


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
    title: str | None = None,
) -> str:
    """Point-contact and patch-contact regions, one row each (:func:`render_grasp_figure`), as PNG.

    Parameters
    ----------
    vertices, faces, centers
        As for :func:`render_regions`.
    left_regions, right_regions : sequence of vertex sets
        Usually ``ICR^0`` (first row) and ``ICR^P`` (second row).
    path : path-like
        Output PNG, written atomically (a temporary file in the same folder, then ``os.replace``).
    titles : (str, str), optional
        Default ``("ICR^0 point contact", "ICR^P patch contact, r = <r> <units>")``.
    r : float, optional
        Patch radius for the default second title.
    view : (elev, azim), optional
        One overview camera for both rows; chosen from the centres' visibility if omitted
        (two views where one cannot see every centre).
    title : str, optional
        The figure's title.

    Returns
    -------
    str, the path written.
    """
    V, F = _check_mesh(vertices, faces)
    if titles is None:
        right = "ICR$^P$ patch contact" + (f", r = {r:g} {units}" if r is not None else "")
        titles = ("ICR$^0$ point contact", right)
    rows = [(titles[0], left_regions), (titles[1], right_regions)]
    fig = render_grasp_figure(
        V, F, rows, centers, labels=labels, title=title,
        views=None if view is None else [view], dpi=dpi,
    )  # fmt: skip
    return _atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def export_colored_mesh(
    vertices: ArrayLike,
    faces: ArrayLike,
    regions: Sequence[ArrayLike],
    path: str | os.PathLike[str],
) -> str:
    """Save the mesh with per-vertex colours: each finger's region in its colour, grey elsewhere.

    The format follows the extension (``.ply``, ``.glb``, ``.obj``, ``.off``, ... anything trimesh
    exports); the file is written atomically. A vertex in several regions takes the colour of
    the smallest (as in the pictures), and PLY and glTF files also carry every vertex's finger
    bitmask (:func:`finger_bitmask`: bit ``f`` set for finger ``f``), so that no overlap is
    lost: the PLY vertex property ``fingers`` and the glTF vertex attribute ``_fingers``
    (glTF's name for an application-specific attribute; a float scalar there). Vertex order is kept in PLY (a glTF
    file may reorder vertices; the colours and the bitmask travel with them).

    Returns
    -------
    str, the path written.
    """
    import trimesh

    V, F = _check_mesh(vertices, faces)
    owner = vertex_fingers(len(V), regions, smallest_on_top=True)
    table = np.vstack([_rgb(finger_color(f)) for f in range(max(len(regions), 1))])
    rgb = np.where((owner >= 0)[:, None], table[np.maximum(owner, 0)], _rgb(MESH_GREY))
    colors = np.column_stack([np.round(rgb * 255), np.full(len(V), 255)]).astype(np.uint8)
    mesh = trimesh.Trimesh(V, F, vertex_colors=colors, process=False)
    bits = finger_bitmask(len(V), regions)
    kind = os.path.splitext(os.fspath(path))[1].lower()
    # glTF: a float scalar (exact to 24 fingers; trimesh writes smaller integers as vectors)
    mesh.vertex_attributes["fingers"] = (
        bits.astype(np.float32) if kind in (".glb", ".gltf") else bits
    )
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
