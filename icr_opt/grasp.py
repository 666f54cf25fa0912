"""A prototype grasp's wrench spaces: the one place that validates centres and builds them.

Both :func:`icr_opt.regions.build_prototype` (Algorithm 1) and :func:`icr_opt.api.grasp_quality`
(the ``quality`` command) start here: check the centre indices and the contact parameters, form
the patches (eq. 7) and the grasp (eq. 8), and hull ``GWS_I`` (centre points) and the patch
grasp's GWS (eq. 6), with the size guard of :mod:`icr_opt.guard` before the big hull.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._shared import overlapping
from ._validate import real
from .contact import ContactModel, Patches, compute_patches, primitive_wrenches, wrench_matrix
from .exceptions import InputError, NotForceClosure
from .hull import WrenchSpace, compute_wrench_space
from .surface import Surface
from .tolerances import tol

__all__ = ["GraspSpaces", "grasp_spaces", "surface_wrenches"]


@dataclass
class GraspSpaces:
    """Centres, contact model, patches and the two wrench spaces of a prototype grasp."""

    centers: np.ndarray  # (F,) validated vertex indices
    model: ContactModel
    patch_radius: float
    patch_metric: str
    W: np.ndarray  # (S, K, 6) primitive wrenches of every vertex
    patches: Patches
    grasp: np.ndarray  # the union of the patches, ascending
    gws_I: WrenchSpace  # centre points only
    gws: WrenchSpace  # the patch grasp
    #: the finger of every row of ``gws.W`` where the hull input repeats shared points (the
    #: ``icrcpp`` rule for shared zones on overlapping patches, :mod:`icr_opt._shared`), else None
    row_finger: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)  # prepare_s (patches), hull_s


def surface_wrenches(surface: Surface, model: ContactModel) -> np.ndarray:
    """``W`` of every vertex under ``model``, computed once per surface and model (read-only)."""
    cache = surface.__dict__.setdefault("_wrench_cache", {})
    key = (model, id(surface.vertices), id(surface.normals), surface.origin.tobytes(), surface.lam)
    if key not in cache:
        W = primitive_wrenches(surface.points, surface.normals, surface.lam, model)
        W.setflags(write=False)
        cache.clear()
        cache[key] = W
    return cache[key]


#: ``GWS_I``'s hull overlaps the patch hull only when that is estimated at most this many facets:
#: past it ``GWS_I``'s hull is under 1 % of the run (``benchmarks.perf``).
OVERLAP_MAX_FACETS = 50_000


def _overlap_hulls(WI: np.ndarray, require_force_closure: bool) -> bool:
    """Whether ``GWS_I``'s hull may run beside the patch grasp's (on another CPU).

    With ``require_force_closure`` a prototype that is not force closure must fail before the
    patch hull is paid for, so the two overlap only when the centre wrenches ``WI`` carry a
    certificate that the origin is inside ``GWS_I``: weights ``lam > 0`` with ``WI.T @ lam = 0``
    (here the all-ones vector projected onto the null space of ``WI.T``) and rank 6 make the
    origin a strictly positive combination of wrenches spanning R^6. ``GWS_I``'s hull still
    decides; only when the two disagree (a prototype at the edge of force closure) does the
    error come after the patch hull instead of before it.
    """
    from ._threads import usable_cpus

    if usable_cpus() < 2:
        return False
    if not require_force_closure:
        return True
    if len(WI) < 7:
        return False
    G = WI.T @ WI
    s = np.linalg.eigvalsh(G)
    if not s[0] > tol.rank_relative**2 * s[-1]:
        return False
    one = np.ones(len(WI))
    lam = one - WI @ np.linalg.solve(G, WI.T @ one)
    return bool(lam.min() > 1e-6 and np.abs(WI.T @ lam).max() < 1e-9 * len(WI))


def grasp_spaces(
    surface: Surface,
    centers: Sequence[int] | np.ndarray,
    *,
    mu: float = 1.0,
    cone_edges: int = 8,
    patch_radius: float = 0.0,
    soft_mu: float | None = None,
    patch_metric: str | None = None,
    center_wrench: bool | None = None,
    max_facets: int | None = None,
    require_force_closure: bool = False,
) -> GraspSpaces:
    """Validate a prototype grasp and build its patches and wrench spaces.

    Raises
    ------
    InputError
        Bad centres (out of range, duplicated, undefined normal) or parameters.
    NotForceClosure
        Only with ``require_force_closure``: ``GWS_I`` is flat or misses the origin (raised
        before the patch grasp's hull is built).
    HullTooLarge
        The patch grasp's hull is estimated above ``max_facets``.
    """
    from ._limits import check_wrench_budget
    from .guard import check_max_facets

    t0 = time.perf_counter()
    check_max_facets(max_facets)  # also when no patch hull will be estimated (r = 0)
    conv = surface.conventions
    I = surface.check_indices(centers)
    vals = I.tolist()
    if len(set(vals)) != len(vals):
        dup = next(v for v in vals if vals.count(v) > 1)
        raise InputError(f"centre {dup} is given more than once")
    r = real("the patch radius r", patch_radius, minimum=0.0)
    model = ContactModel(
        mu, cone_edges, conv.center_wrench if center_wrench is None else center_wrench, soft_mu
    )
    metric = patch_metric or conv.patch_metric
    check_wrench_budget(surface.n_vertices, model.n_wrenches, len(I))  # before the table exists
    W = surface_wrenches(surface, model)
    # without the centre wrench, L >= 4 edge wrenches of a point lie on one circle of a 2-D
    # plane, and the hull's facets through it are not simplicial: the small hull would refuse
    small = (model.center_wrench or model.cone_edges == 3) and model.soft_mu is None

    def hull(WI: tuple[np.ndarray, ...], unique: bool = True) -> WrenchSpace:
        # repeated wrenches (``unique=False``) would make the certified small hull refuse
        return compute_wrench_space(*WI, qhull_options=conv.qhull, small_hull=small and unique)

    pt = compute_patches(
        surface.graph, surface.vertices, I, r, metric, surface.valid, symmetric=True
    )
    grasp = np.unique(pt.matrix.indices)
    if r > 0 and int(pt.sizes.max()) >= (n_valid := int(surface.valid.sum())):
        warnings.warn(
            f"patch radius {r:g} covers the whole object: a patch holds all {n_valid} contact "
            "vertices, so every grasp has the same GWS",
            UserWarning,
            stacklevel=3,
        )
    # the patch hull's input: the grasp's points once each, or with the icrcpp rule on
    # overlapping patches icrcpp's own input, each patch in breadth-first order, repeats kept
    hull_points, row_finger = grasp, None
    if conv.shared_zones == "icrcpp" and overlapping(pt.sizes, len(grasp)):
        from ._shared import breadth_first_patch

        blocks = [breadth_first_patch(surface.graph, I[f], pt[f]) for f in range(len(I))]
        hull_points = np.concatenate(blocks)
        sizes = np.array([len(b) * model.n_wrenches for b in blocks])
        row_finger = np.repeat(np.arange(len(I), dtype=np.int64), sizes)
    t1 = time.perf_counter()
    WI = wrench_matrix(W, I)
    same = r == 0 or len(grasp) == len(I)  # every patch is its centre alone: the same hull
    pending = None
    if same:  # GWS_I is the only hull: guard it too (many cone edges make it large)
        from .guard import check_hull_size

        check_hull_size(len(WI[0]), max_facets, what="the centre points' wrench space")
    if not same:  # say what the hull costs, refuse one over max_facets (guard.py)
        from .guard import check_hull_size

        est = check_hull_size(len(hull_points) * model.n_wrenches, max_facets)
        if est.facets <= OVERLAP_MAX_FACETS and _overlap_hulls(WI[0], require_force_closure):
            from ._threads import submit  # GWS_I beside the patch hull, on another CPU

            pending = submit(hull, WI)
    if pending is None:
        gws_I = hull(WI)
        gws = gws_I if same else None
    else:  # the patch hull here: its memory stays with this thread's allocator for what follows
        from ._threads import bound_to

        with bound_to(0):
            gws = hull(wrench_matrix(W, hull_points), row_finger is None)
        gws_I = pending.result()
    if require_force_closure and not gws_I.force_closure:
        why = (
            f"its wrenches are flat (affine rank < 6, linear rank {gws_I.rank})"
            if gws_I.flat
            else "the origin is not strictly inside its GWS"
        )
        raise NotForceClosure(f"the prototype grasp {I.tolist()} is not force closure: {why}")
    if gws is None:
        gws = hull(wrench_matrix(W, hull_points), row_finger is None)
    timings = {"prepare_s": t1 - t0, "hull_s": time.perf_counter() - t1}
    return GraspSpaces(I, model, r, metric, W, pt, grasp, gws_I, gws, row_finger, timings)
