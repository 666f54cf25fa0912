"""Built-in test objects (a cup with a handle and a hexagonal pencil) and their prototype grasps.

The meshes are generated here, deterministically and without downloads, in **millimetres**, as
single watertight triangle meshes with outward face winding (so :class:`icr_opt.surface.Surface`
gets inward normals). They are built from rings of vertices joined by "zipper" strips, which keeps
the edge lengths nearly uniform (about 3 mm on the cup, 1.2-1.4 mm on the pencil) and needs no
boolean library: the cup's handle is a swept elliptical tube whose flared ends are stitched into
elliptical holes cut in the outer wall.

Each object has a prototype grasp found by a documented synthesis (:func:`synthesize_grasp`):
human-like target locations given geometrically (height and azimuth on the object) are snapped to
the nearest vertex, then a deterministic steepest-ascent search over edge-neighbours, restricted to
a geodesic window around each target, maximises the inscribed radius ``d_I`` of the centre points'
grasp wrench space (paper conventions, ``mu = 1``, ``L = 8``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike
from scipy.sparse import csgraph

from .exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    import trimesh

__all__ = [
    "ObjectInfo",
    "FingerTarget",
    "BuiltinObject",
    "BUILTIN",
    "list_objects",
    "load_builtin",
    "prototype_grasp",
    "synthesize_grasp",
    "grasp_quality",
    "make_cup",
    "make_pencil",
]


# --------------------------------------------------------------------------------------------
# mesh construction from rings of vertices
# --------------------------------------------------------------------------------------------


class _Builder:
    """Collects vertices and faces; rings of vertices are joined by zipper strips.

    Winding convention: a strip from ring ``A`` to ring ``B`` (angles ascending in both) gets the
    normal ``d(angle) x (A -> B)``; the callers order rings so that this points out of the solid.
    """

    def __init__(self) -> None:
        self._verts: list[np.ndarray] = []
        self._faces: list[np.ndarray] = []
        self.n = 0

    def add(self, points: ArrayLike) -> np.ndarray:
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        idx = np.arange(self.n, self.n + len(pts), dtype=np.int64)
        self._verts.append(pts)
        self.n += len(pts)
        return idx

    def faces_add(self, faces: np.ndarray) -> None:
        self._faces.append(np.asarray(faces, dtype=np.int64).reshape(-1, 3))

    def zipper(self, a: np.ndarray, ang_a: np.ndarray, b: np.ndarray, ang_b: np.ndarray) -> None:
        """Triangulate the band between two closed loops ordered by ascending angle."""
        a, b = np.asarray(a), np.asarray(b)
        ang_a = np.asarray(ang_a, dtype=float)
        ang_b = np.asarray(ang_b, dtype=float)
        na, nb = len(a), len(b)
        if na == 1 or nb == 1:  # a pole: a fan
            if na == 1:
                tri = [(a[0], b[(j + 1) % nb], b[j]) for j in range(nb)]
            else:
                tri = [(a[i], a[(i + 1) % na], b[0]) for i in range(na)]
            self.faces_add(np.array(tri))
            return
        # unwrap both loops, starting B at the vertex angularly closest to A's first vertex
        ua = np.unwrap(ang_a)
        ua = np.append(ua, ua[0] + 2 * np.pi)
        diff = np.angle(np.exp(1j * (ang_b - ua[0])))
        j0 = int(np.argmin(np.abs(diff)))
        order = (np.arange(nb) + j0) % nb
        ub = np.unwrap(ang_b[order])
        ub = ub - (ub[0] - (ua[0] + diff[j0]))
        ub = np.append(ub, ub[0] + 2 * np.pi)
        i = j = 0
        tri = []
        while i < na or j < nb:
            if j == nb or (i < na and ua[i + 1] - ub[j] < ub[j + 1] - ua[i]):
                tri.append((a[i % na], a[(i + 1) % na], b[order[j % nb]]))
                i += 1
            else:
                tri.append((a[i % na], b[order[(j + 1) % nb]], b[order[j % nb]]))
                j += 1
        self.faces_add(np.array(tri))

    def mesh(self, name: str) -> trimesh.Trimesh:
        import trimesh

        V = np.concatenate(self._verts)
        F = np.concatenate(self._faces)
        m = trimesh.Trimesh(V, F, process=False)
        m.remove_unreferenced_vertices()
        m.metadata["name"] = name
        m.metadata["units"] = "mm"
        return m


def _segments(points: Sequence[tuple[float, float]], step: float) -> np.ndarray:
    """Resample a polyline so that its corners are kept and segments are at most ``step``."""
    P = np.asarray(points, dtype=float)
    out = [P[:1]]
    for p, q in zip(P[:-1], P[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(q - p) / step - 1e-9)))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(p + t * (q - p))
    return np.concatenate(out)


def _arc(center: tuple[float, float], radius: float, a0: float, a1: float, step: float) -> list:
    n = max(1, int(np.ceil(abs(a1 - a0) * radius / step - 1e-9)))
    a = np.linspace(a0, a1, n + 1)
    return list(zip(center[0] + radius * np.cos(a), center[1] + radius * np.sin(a), strict=True))


def _ring_count(r: float, h: float) -> int:
    return max(6, int(round(2 * np.pi * r / h)))


# --------------------------------------------------------------------------------------------
# the cup
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CupSpec:
    """Dimensions of the built-in cup, in millimetres."""

    radius: float = 40.0  #: outer radius of the body (80 mm diameter)
    height: float = 80.0
    wall: float = 4.0
    bottom: float = 5.0  #: thickness of the bottom
    fillet: float = 4.0  #: outer bottom edge and inner bottom corner radius
    edge: float = 3.0  #: target edge length
    handle_z: float = 42.0  #: height of the handle's centre
    handle_radius: float = 22.0  #: radius of the handle's centre line (a half torus)
    handle_half_width: float = 6.5  #: tube half-extent around the cup (along y)
    handle_half_thickness: float = 4.0  #: tube half-extent in the handle's plane
    flare: float = 3.0  #: the holes in the wall are this much larger than the tube


def _cup_profile(c: CupSpec) -> np.ndarray:
    """The closed half-profile ``(r, z)`` from the outer to the inner bottom centre."""
    h = c.edge * 0.87  # row spacing of near-equilateral triangles
    R, H, w, f = c.radius, c.height, c.wall, c.fillet
    Ri = R - w
    pts: list = []
    pts += list(_segments([(0.0, 0.0), (R - f, 0.0)], c.edge))
    pts += _arc((R - f, f), f, -np.pi / 2, 0.0, h)[1:]
    pts += list(_segments([(R, f), (R, H - w / 2)], h))[1:]
    pts += _arc((R - w / 2, H - w / 2), w / 2, 0.0, np.pi, h)[1:]
    pts += list(_segments([(Ri, H - w / 2), (Ri, c.bottom + f)], h))[1:]
    pts += _arc((Ri - f, c.bottom + f), f, 0.0, -np.pi / 2, h)[1:]
    pts += list(_segments([(Ri - f, c.bottom), (0.0, c.bottom)], c.edge))[1:]
    return np.asarray(pts, dtype=float)


def make_cup(spec: CupSpec | None = None) -> trimesh.Trimesh:
    """A cup with a half-torus handle on the ``+x`` side, axis ``+z``, bottom at ``z = 0`` (mm).

    The body is a surface of revolution (rings of ``round(2 pi r / edge)`` vertices, alternate
    rings offset by half a step so that the walls get near-equilateral triangles); the handle is
    an elliptical tube swept along a half circle in the ``x-z`` plane, whose two ends flare into
    elliptical holes cut in the outer wall.
    """
    c = spec or CupSpec()
    B = _Builder()
    prof = _cup_profile(c)
    rings: list[tuple[np.ndarray, np.ndarray]] = []
    for k, (r, z) in enumerate(prof):
        if r < 1e-9:
            rings.append((B.add([(0.0, 0.0, z)]), np.zeros(1)))
            continue
        n = _ring_count(r, c.edge)
        th = 2 * np.pi * (np.arange(n) + 0.5 * (k % 2)) / n
        idx = B.add(np.stack([r * np.cos(th), r * np.sin(th), np.full(n, z)], axis=1))
        rings.append((idx, np.mod(th, 2 * np.pi)))
    for (a, ta), (b, tb) in zip(rings[:-1], rings[1:], strict=True):
        B.zipper(a, ta, b, tb)
    V = np.concatenate(B._verts)
    F = np.concatenate(B._faces)

    # the handle: centre line c(t) = (R + d sin t, 0, zc + d cos t), t in [0, pi]
    R, d, zc = c.radius, c.handle_radius, c.handle_z
    au, bv = c.handle_half_width, c.handle_half_thickness
    ah, bh = au + c.flare, bv + c.flare
    on_wall = np.abs(np.hypot(V[:, 0], V[:, 1]) - R) < 1e-6
    remove = np.zeros(len(F), dtype=bool)
    loops = []
    for z_att, sign in ((zc + d, 1.0), (zc - d, -1.0)):
        U, Vv = V[:, 1], sign * (V[:, 2] - z_att)
        # delete the vertices well inside the hole, then snap the rim around them onto it
        sa, sb = ah - c.edge / 2, bh - c.edge / 2
        inside = on_wall & (V[:, 0] > 0) & ((U / sa) ** 2 + (Vv / sb) ** 2 < 1.0)
        hit = inside[F].any(axis=1)
        remove |= hit
        rim = np.setdiff1d(np.unique(F[hit]), np.flatnonzero(inside))
        ang = np.mod(np.arctan2(Vv[rim] / bh, U[rim] / ah), 2 * np.pi)
        o = np.argsort(ang, kind="stable")
        # snap the rim onto the ellipse (y, z) = (ah cos a, bh sin a), moving along the cylinder;
        # the rim must come out as one star-shaped loop: _mesh checks the result is watertight
        y, dz = ah * np.cos(ang), sign * bh * np.sin(ang)
        th = np.arcsin(y / R)
        V[rim] = np.stack([R * np.cos(th), R * np.sin(th), z_att + dz], axis=1)
        loops.append((rim[o], ang[o]))
    B._faces = [F[~remove]]
    B._verts = [V]

    ey = np.array([0.0, 1.0, 0.0])

    def section(t: float, grow: float, k: int) -> tuple[np.ndarray, np.ndarray]:
        """A tube cross-section at ``t``, its half-axes grown by ``grow``."""
        a, b = au + grow, bv + grow
        n = _ring_count(np.sqrt((a**2 + b**2) / 2), c.edge)
        phi = 2 * np.pi * (np.arange(n) + 0.5 * (k % 2)) / n
        cen = np.array([R + d * np.sin(t), 0.0, zc + d * np.cos(t)])
        nrm = np.array([np.sin(t), 0.0, np.cos(t)])
        P = cen + a * np.cos(phi)[:, None] * ey + b * np.sin(phi)[:, None] * nrm
        return B.add(P), np.mod(phi, 2 * np.pi)

    # a quarter-circle fillet of radius ``flare`` from the hole's rim to the tube proper, which
    # starts ``flare`` mm out from the wall
    f = c.flare
    n_fil = max(1, int(np.ceil(f * np.pi / 2 / (c.edge * 0.87))))
    beta = np.linspace(0.0, np.pi / 2, n_fil + 1)[1:-1]
    fillet = [(np.arcsin(f * (1 - np.cos(b_)) / d), f * (1 - np.sin(b_))) for b_ in beta]
    t0 = np.arcsin(f / d)
    n_st = max(2, int(np.ceil(d * (np.pi - 2 * t0) / (c.edge * 0.87))))
    stations = fillet + [(t, 0.0) for t in np.linspace(t0, np.pi - t0, n_st + 1)]
    stations += [(np.pi - t, g) for t, g in reversed(fillet)]
    tube = [section(t, g, k) for k, (t, g) in enumerate(stations)]
    B.zipper(*loops[0], *tube[0])
    for (a, ta), (b, tb) in zip(tube[:-1], tube[1:], strict=True):
        B.zipper(a, ta, b, tb)
    B.zipper(*tube[-1], *loops[1])
    return B.mesh("cup")


# --------------------------------------------------------------------------------------------
# the pencil
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PencilSpec:
    """Dimensions of the built-in pencil, in millimetres."""

    across_flats: float = 7.0
    body_length: float = 120.0  #: the hexagonal part, from ``z = 0``
    tip_length: float = 20.0  #: the sharpened cone, ending in a point at ``z = 140``
    per_side: int = 3  #: segments per hexagon side
    axial_step: float = 1.25


def _hex_ring(circum: float, per_side: int) -> tuple[np.ndarray, np.ndarray]:
    """Points of a hexagon (corners at 0, 60, ... degrees), ``per_side`` segments a side."""
    corners = circum * np.stack(
        [np.cos(np.arange(7) * np.pi / 3), np.sin(np.arange(7) * np.pi / 3)], axis=1
    )
    t = np.arange(per_side)[:, None] / per_side
    pts = np.concatenate([p + t * (q - p) for p, q in zip(corners[:-1], corners[1:], strict=True)])
    return pts, np.mod(np.arctan2(pts[:, 1], pts[:, 0]), 2 * np.pi)


def make_pencil(spec: PencilSpec | None = None) -> trimesh.Trimesh:
    """A sharpened hexagonal pencil along ``+z`` (flat end at ``z = 0``, point at the top), mm.

    The sharpened part is the real cut of a hexagonal prism by a cone: each cross-section is the
    hexagon intersected with a disc whose radius falls linearly to zero at the point.
    """
    p = spec or PencilSpec()
    B = _Builder()
    circum = p.across_flats / 2 / np.cos(np.pi / 6)
    seg = circum / p.per_side
    hexp, hexa = _hex_ring(circum, p.per_side)
    rings: list[tuple[np.ndarray, np.ndarray]] = [(B.add([(0.0, 0.0, 0.0)]), np.zeros(1))]
    for k in range(1, p.per_side):  # the flat end: concentric smaller hexagons
        pts, ang = _hex_ring(circum * k / p.per_side, k)
        rings.append((B.add(np.column_stack([pts, np.zeros(len(pts))])), ang))
    n_body = int(np.ceil(p.body_length / p.axial_step))
    for z in np.linspace(0.0, p.body_length, n_body + 1):
        rings.append((B.add(np.column_stack([hexp, np.full(len(hexp), z)])), hexa))
    n_tip = int(np.ceil(p.tip_length / p.axial_step))
    rh = np.hypot(hexp[:, 0], hexp[:, 1])
    z_end = p.body_length + p.tip_length
    for z in np.linspace(p.body_length, z_end, n_tip + 1)[1:-1]:
        rho = circum * (z_end - z) / p.tip_length
        if rho >= rh.min():  # hexagon with its corners cut round by the cone
            r = np.minimum(rh, rho)
            pts, ang = hexp * (r / rh)[:, None], hexa
        else:
            n = _ring_count(rho, seg)
            ang = 2 * np.pi * (np.arange(n) + 0.5) / n
            pts = rho * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        rings.append((B.add(np.column_stack([pts, np.full(len(pts), z)])), ang))
    rings.append((B.add([(0.0, 0.0, z_end)]), np.zeros(1)))
    for (a, ta), (b, tb) in zip(rings[:-1], rings[1:], strict=True):
        B.zipper(a, ta, b, tb)
    return B.mesh("pencil")


# --------------------------------------------------------------------------------------------
# prototype grasp synthesis
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FingerTarget:
    """A human-like contact location: a point on the object's surface described geometrically.

    Attributes
    ----------
    name : str
        ``"thumb"``, ``"index"``, ...
    height : float
        Height along the object's axis (``z``), mm.
    azimuth : float
        Angle about the axis from ``+x``, degrees.
    radius : float
        Distance from the axis, mm (a point on the outer surface; the nearest vertex is taken).
    """

    name: str
    height: float
    azimuth: float
    radius: float

    def point(self) -> np.ndarray:
        a = np.deg2rad(self.azimuth)
        return np.array([self.radius * np.cos(a), self.radius * np.sin(a), self.height])


def grasp_quality(mesh: trimesh.Trimesh, centers: Sequence[int], mu: float = 1.0, L: int = 8):
    """The centre points' grasp wrench space (paper conventions), a ``WrenchSpace``."""
    from .contact import ContactModel, primitive_wrenches, wrench_matrix
    from .hull import compute_wrench_space
    from .surface import Surface

    S = Surface.from_mesh(mesh, "paper")
    W = primitive_wrenches(S.points, S.normals, S.lam, ContactModel(mu, L))
    return compute_wrench_space(*wrench_matrix(W, np.asarray(centers, dtype=np.int64)))


def synthesize_grasp(
    mesh: trimesh.Trimesh,
    targets: Sequence[FingerTarget],
    *,
    window: float = 10.0,
    mu: float = 1.0,
    L: int = 8,
    max_iter: int = 50,
) -> tuple[np.ndarray, float]:
    """Snap geometric finger targets to vertices and refine them for a large ``d_I``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    targets : sequence of FingerTarget
        One per finger; each is snapped to its nearest vertex.
    window : float
        Each finger may move only to vertices within this edge-path (geodesic) distance of its
        snapped target, mm; the search never crosses through the object's wall.
    mu, L : float, int
        Friction coefficient and cone edges of the quality measure (paper conventions).
    max_iter : int
        Cap on steepest-ascent moves.

    Returns
    -------
    centers : (F,) int64
        Vertex indices, one per finger.
    d_I : float
        Inscribed radius of the centre points' grasp wrench space.

    Notes
    -----
    Steepest ascent (:func:`icr_opt.synthesis.steepest_ascent`): at every step all moves of one finger to an edge-neighbour of its current
    vertex (inside its window) are scored by the signed inscribed radius (``d_I`` when force
    closure, minus the origin's distance outside the hull when not, so a start that is not force
    closure is pulled towards one); the best strictly improving move is made (ties: lowest finger,
    then lowest vertex index). It stops when no move improves the score.
    """
    from .contact import ContactModel, primitive_wrenches, wrench_matrix
    from .hull import compute_wrench_space
    from .surface import Surface
    from .synthesis import _Scorer, steepest_ascent

    S = Surface.from_mesh(mesh, "paper")
    W = primitive_wrenches(S.points, S.normals, S.lam, ContactModel(mu, L))
    graph: sp.csr_matrix = S.graph
    pts = np.stack([t.point() for t in targets])
    d2 = ((S.vertices[None, :, :] - pts[:, None, :]) ** 2).sum(axis=2)
    d2[:, ~S.valid] = np.inf
    start = np.argmin(d2, axis=1).astype(np.int64)
    dist = csgraph.dijkstra(graph, directed=False, indices=start, limit=window)
    allowed = np.isfinite(dist) & S.valid[None, :]
    cur, _ = steepest_ascent(_Scorer(W, small=False), graph, start, allowed, max_iter)
    return cur, compute_wrench_space(*wrench_matrix(W, cur)).inscribed_radius


# --------------------------------------------------------------------------------------------
# registry
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectInfo:
    """What :func:`list_objects` reports about one built-in object."""

    name: str
    description: str
    units: str
    n_vertices: int
    prototype: tuple[int, ...]
    fingers: tuple[str, ...]
    defaults: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class BuiltinObject:
    """A built-in object: how to make it, the grasp targets and the paper's experiment defaults."""

    name: str
    description: str
    make: Callable[[], Any]
    targets: tuple[FingerTarget, ...]
    window: float
    defaults: dict[str, float]


_CUP, _PENCIL = CupSpec(), PencilSpec()
_APOTHEM = _PENCIL.across_flats / 2

BUILTIN: dict[str, BuiltinObject] = {
    "cup": BuiltinObject(
        name="cup",
        description=(
            "cup with a handle: 80 mm tall, 80 mm outer diameter, 4 mm wall, half-torus handle "
            "on +x; 4-finger grasp of the body, thumb opposing index/middle/ring"
        ),
        make=make_cup,
        targets=(
            # thumb on the +y side, the three fingers stacked on the -y side (handle on +x)
            FingerTarget("thumb", height=50.0, azimuth=90.0, radius=_CUP.radius),
            FingerTarget("index", height=60.0, azimuth=-80.0, radius=_CUP.radius),
            FingerTarget("middle", height=44.0, azimuth=-90.0, radius=_CUP.radius),
            FingerTarget("ring", height=28.0, azimuth=-100.0, radius=_CUP.radius),
        ),
        window=10.0,
        defaults={"mu": 1.0, "alpha": 0.56, "r": 6.0, "cone_edges": 8},
    ),
    "pencil": BuiltinObject(
        name="pencil",
        description=(
            "sharpened hexagonal pencil: 7 mm across flats, 120 mm body + 20 mm cone; "
            "3-finger precision (tripod) grasp near the point"
        ),
        make=make_pencil,
        targets=(
            # a tripod: three faces 120 degrees apart, about 28 mm from the point
            FingerTarget("thumb", height=112.0, azimuth=90.0, radius=_APOTHEM),
            FingerTarget("index", height=114.0, azimuth=210.0, radius=_APOTHEM),
            FingerTarget("middle", height=110.0, azimuth=330.0, radius=_APOTHEM),
        ),
        window=4.0,  # about one face's width: every finger stays on or next to its face
        defaults={"mu": 1.0, "alpha": 0.56, "r": 3.0, "cone_edges": 8},
    ),
}


def _get(name: str) -> BuiltinObject:
    try:
        return BUILTIN[name]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown built-in object {name!r}; use one of {', '.join(sorted(BUILTIN))}"
        ) from None


@functools.lru_cache(maxsize=8)
def _mesh(name: str) -> trimesh.Trimesh:
    mesh = _get(name).make()
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise AssertionError(f"built-in {name} is not a closed outward mesh")  # pragma: no cover
    return mesh


def load_builtin(name: str) -> trimesh.Trimesh:
    """A fresh copy of a built-in object's mesh (millimetres, watertight, outward winding).

    Parameters
    ----------
    name : str
        One of ``BUILTIN`` (``"cup"``, ``"pencil"``).

    Raises
    ------
    InputError
        For an unknown name.
    """
    return _mesh(name).copy()


@functools.lru_cache(maxsize=8)
def _prototype(name: str) -> tuple[int, ...]:
    obj = _get(name)
    centers, _ = synthesize_grasp(
        _mesh(name),
        obj.targets,
        window=obj.window,
        mu=obj.defaults["mu"],
        L=int(obj.defaults["cone_edges"]),
    )
    return tuple(int(x) for x in centers)


def prototype_grasp(name: str) -> np.ndarray:
    """The built-in object's prototype grasp: one vertex index per finger, (F,) int64.

    Found once by :func:`synthesize_grasp` from the object's finger targets and cached.
    """
    return np.array(_prototype(name), dtype=np.int64)


def list_objects() -> list[ObjectInfo]:
    """Every built-in object with its size, prototype and the paper's experiment defaults."""
    out = []
    for name, obj in BUILTIN.items():
        out.append(
            ObjectInfo(
                name=name,
                description=obj.description,
                units="mm",
                n_vertices=len(_mesh(name).vertices),
                prototype=_prototype(name),
                fingers=tuple(t.name for t in obj.targets),
                defaults=dict(obj.defaults),
            )
        )
    return out
