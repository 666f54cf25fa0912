"""The command line for a user's own object: choosing the prototype, inspecting the mesh, safe
parameters, and the user's own task and fingertip.

- ``icr-opt prototype MESH``: a force-closure prototype with a large ``d_I``
  (:func:`icr_opt.synthesis.prototype`).
- ``icr-opt inspect MESH``: what was loaded (:mod:`icr_opt._inspect`).
- ``quality`` and ``regions`` take the centres as ``--centers`` (vertex indices), ``--points``
  (3-D points snapped to the nearest vertex), ``--near`` (approximate fingertips, refined) or
  ``--prototype auto`` (a global search), and run the checks of :mod:`icr_opt._safety` first.
- ``regions`` takes a TWS file (``--task``) or a physical task (``--task-gravity``,
  ``--task-disturbance``, ``--grip-force``); both take ``--soft-mu``.

Only argparse is imported at module level, so ``icr-opt --help`` stays fast.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from .exceptions import InputError

__all__ = [
    "add_center_args",
    "add_task_args",
    "add_commands",
    "resolve_centers",
    "preflight",
    "build_task",
    "annotate",
]


def _nonneg(name: str, value: float) -> float:
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"{name} must be >= 0, got {value}")
    return value


# -- arguments ---------------------------------------------------------------------------------


def add_center_args(p: argparse.ArgumentParser) -> None:
    """The other ways to give the prototype (besides ``--centers``), ``--force``, ``--soft-mu``."""
    p.add_argument(
        "--points", default=None, metavar="X,Y,Z;...",
        help="prototype centres as 3-D points (mesh units after --scale), each snapped to the "
        "nearest vertex with a defined normal; the index and distance are printed",
    )  # fmt: skip
    p.add_argument(
        "--near", default=None, metavar="X,Y,Z;...",
        help="approximate fingertip positions, one per finger: snapped, then refined within "
        "--window along the surface for a large d_I (see icr-opt prototype)",
    )  # fmt: skip
    p.add_argument(
        "--window", type=float, default=None, metavar="W",
        help="with --near: how far each finger may move along the surface (mesh units; "
        "default 5%% of the bounding-box diagonal)",
    )  # fmt: skip
    p.add_argument(
        "--prototype", choices=["auto"], default=None,
        help="auto: search the whole surface for a prototype with a large d_I (seed 0; "
        "--fingers sets the count)",
    )  # fmt: skip
    p.add_argument("--fingers", type=int, default=None, metavar="N",
                   help="with --prototype auto: number of fingers (default 4)")  # fmt: skip
    p.add_argument(
        "--soft-mu", type=float, default=None, metavar="MU_T",
        help="soft-finger torsional friction coefficient (two more wrenches a point, "
        "torque +-MU_T n; mesh units)",
    )  # fmt: skip
    p.add_argument(
        "--force", action="store_true",
        help="go on despite a patch radius larger than the object or a hull estimated above "
        "the available memory",
    )  # fmt: skip


def add_task_args(p: argparse.ArgumentParser) -> None:
    """``regions``: a TWS of one's own instead of the ball."""
    p.add_argument(
        "--task", default=None, metavar="FILE",
        help="task wrench space from a JSON or CSV file: wrenches (its convex hull) or A w <= b, "
        "in the result's wrench units (forces as a fraction of the total contact force, torques "
        "divided by lambda); see docs/cli.md",
    )  # fmt: skip
    p.add_argument(
        "--task-gravity", default=None, metavar="MASS[,DX,DY,DZ]",
        help="task: hold the object against its weight, MASS kg along DX,DY,DZ (mesh frame, "
        "default 0,0,-1), acting at the centre of mass; needs --grip-force",
    )  # fmt: skip
    p.add_argument(
        "--task-disturbance", default=None, metavar="FORCE,TORQUE",
        help="with --task-gravity: also resist any force up to FORCE newtons and any torque up "
        "to TORQUE newton x mesh unit",
    )  # fmt: skip
    p.add_argument(
        "--grip-force", type=float, default=None, metavar="NEWTONS",
        help="required with --task-gravity: the total contact force the fingers apply, in "
        "newtons. The result's forces are fractions of it, so it sets how large the weight and "
        "the disturbances are against the grasp (no default: it is a property of your hand)",
    )  # fmt: skip


def add_commands(sub: Any, raw: type[argparse.HelpFormatter]) -> None:
    """The ``prototype`` and ``inspect`` subcommands."""
    p = sub.add_parser(
        "prototype", help="find a force-closure prototype grasp with a large d_I on any mesh",
        formatter_class=raw,
        epilog="example:\n  icr-opt prototype tests/data/icrcpp/RedCup_5k.obj --fingers 4\n"
        "  icr-opt prototype builtin:cup --near \"0,40,50;0,-40,60;0,-40,44;0,-40,28\" "
        "--window 10 --json grasp.json",
    )  # fmt: skip
    _mesh_args(p)
    p.add_argument("--fingers", type=int, default=None, metavar="N",
                   help="number of fingers (default 4; with --near, one a point)")  # fmt: skip
    p.add_argument(
        "--near", default=None, metavar="X,Y,Z;...",
        help="approximate fingertip positions, one per finger, refined within --window",
    )  # fmt: skip
    p.add_argument(
        "--window", type=float, default=None, metavar="W",
        help="with --near: how far each finger may move along the surface (mesh units; "
        "default 5%% of the bounding-box diagonal)",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--samples", type=int, default=64, metavar="N",
                   help="global search: random grasps drawn (default 64, at most 1,000,000)")  # fmt: skip
    p.add_argument("--starts", type=int, default=64, metavar="N",
                   help="global search: how many of them, the best by a proxy score, climb "
                   "(default 64, at most 100,000)")  # fmt: skip
    p.add_argument("--mu", type=float, default=1.0, help="friction coefficient (default 1.0)")
    p.add_argument("--cone-edges", type=int, default=8, help="friction cone edges L (default 8)")
    p.add_argument("--soft-mu", type=float, default=None, metavar="MU_T",
                   help="soft-finger torsional friction coefficient")  # fmt: skip
    p.add_argument("--json", default=None, metavar="PATH",
                   help="write the JSON result ('-' = stdout)")  # fmt: skip
    p.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")

    i = sub.add_parser(
        "inspect", help="what was loaded: vertices, faces, components, units guess, edges",
        formatter_class=raw,
        epilog="example:\n  icr-opt inspect tests/data/icrcpp/sphere.obj --export loaded.ply",
    )  # fmt: skip
    _mesh_args(i)
    i.add_argument(
        "--export", default=None, metavar="PLY",
        help="write the mesh exactly as indexed (vertex order, after --scale) as PLY, so that "
        "indices can be picked in any viewer",
    )  # fmt: skip
    i.add_argument("--json", default=None, metavar="PATH",
                   help="write the report as JSON ('-' = stdout)")  # fmt: skip
    i.add_argument("--quiet", "-q", action="store_true", help="no warnings on stderr")


def _mesh_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", metavar="MESH", help="a mesh file, builtin:NAME or ycb:NAME")
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply coordinates, e.g. 1000 for metres -> millimetres")  # fmt: skip
    p.add_argument("--conventions", choices=["paper", "icrcpp"], default="paper",
                   help="convention profile (see docs/conventions.md)")  # fmt: skip
    p.add_argument("--origin", default=None, help="wrench origin: centroid, zero or x,y,z")
    p.add_argument("--normals", choices=["faces", "file"], default=None,
                   help="inward normals from the faces or as stored in the file")  # fmt: skip
    p.add_argument("--center-wrench", choices=["yes", "no"], default=None,
                   help="put a pure normal force before the cone edges")  # fmt: skip
    p.add_argument(
        "--fix-normals", action="store_true",
        help="repair inconsistent or inverted face winding (trimesh) before computing normals",
    )  # fmt: skip
    p.set_defaults(patch_metric=None)


# -- the centres -------------------------------------------------------------------------------


def _say(quiet: bool, msg: str) -> None:
    if not quiet:
        print(f"icr-opt: {msg}", file=sys.stderr, flush=True)


def resolve_centers(a: argparse.Namespace, surf: Any) -> list[int]:
    """The prototype's vertex indices from ``--centers``, ``--points``, ``--near`` or
    ``--prototype auto`` (at most one), or a built-in object's own; what was done is kept in
    ``a.prototype_info`` for the JSON document."""
    given = [
        name for name in ("centers", "points", "near", "prototype")
        if getattr(a, name, None) is not None
    ]  # fmt: skip
    a.prototype_info = None
    if getattr(a, "soft_mu", None) is not None:
        _nonneg("--soft-mu", a.soft_mu)
    if len(given) > 1:
        raise InputError(
            "give the prototype one way: " + " or ".join(f"--{g}" for g in given) + ", not both"
        )
    if getattr(a, "fingers", None) is not None and getattr(a, "prototype", None) is None:
        raise InputError("--fingers goes with --prototype auto")
    if getattr(a, "window", None) is not None and getattr(a, "near", None) is None:
        raise InputError("--window goes with --near")
    from ._safety import check_radius

    if a.patch_radius > 0:  # before any search: a radius for another unit stops here
        check_radius(surf, a.patch_radius, "--patch-radius", force=bool(getattr(a, "force", False)))
    if not given:
        if a.mesh.startswith("builtin:"):
            from .objects import prototype_grasp

            return [int(c) for c in prototype_grasp(a.mesh.split(":", 1)[1])]
        raise InputError(
            "--centers is required (vertex indices of the prototype grasp), or give --points "
            "X,Y,Z;..., --near X,Y,Z;... or --prototype auto (see icr-opt prototype and "
            "icr-opt inspect)"
        )
    if given == ["centers"]:
        return list(a.centers)
    from .synthesis import parse_points, prototype, snap_distinct

    if given == ["points"]:
        P = parse_points(a.points, "--points")
        idx, dist = snap_distinct(surf, P, "--points")
        for k, (p, i, d) in enumerate(zip(P, idx, dist, strict=True)):
            _say(a.quiet, f"point {k + 1} ({', '.join(f'{x:g}' for x in p)}) -> vertex {int(i)}"
                 f" at distance {d:.4g}")  # fmt: skip
        a.prototype_info = {
            "method": "points", "points": P.tolist(), "snapped": idx.tolist(),
            "snap_distances": dist.tolist(),
        }  # fmt: skip
        return [int(i) for i in idx]
    kw: dict[str, Any] = {
        "mu": a.mu, "cone_edges": a.cone_edges, "soft_mu": getattr(a, "soft_mu", None),
        "center_wrench": None if a.center_wrench is None else a.center_wrench == "yes",
    }  # fmt: skip
    if given == ["near"]:
        P = parse_points(a.near, "--near")
        if a.window is not None:
            _nonneg("--window", a.window)
            from ._safety import check_radius

            check_radius(surf, a.window, "--window", force=getattr(a, "force", False))
        _say(a.quiet, f"refining {len(P)} near points for a large d_I ...")
        g = prototype(surf, near=P, window=a.window, **kw)
    else:
        if a.fingers is not None and a.fingers < 2:
            raise InputError(f"--fingers must be >= 2, got {a.fingers}")
        _say(a.quiet, f"searching a {a.fingers or 4}-finger prototype with a large d_I ...")
        g = prototype(surf, fingers=a.fingers, **kw)
    _report(a, g, sys.stderr, a.quiet)
    a.prototype_info = g.as_dict()
    return [int(c) for c in g.centers]


def _report(a: argparse.Namespace, g: Any, out: Any, quiet: bool = False) -> None:
    if quiet:
        return
    print(f"prototype        {[int(c) for c in g.centers]}  d_I {g.inscribed_radius:.6g}  "
          f"force closure {g.force_closure}  ({g.method}, {g.seconds:.2f} s)", file=out)  # fmt: skip
    if g.snapped is not None:
        for f in range(len(g.centers)):
            p = ", ".join(f"{x:g}" for x in g.targets[f])
            print(f"  finger {f + 1}: near ({p}) -> vertex {int(g.snapped[f])} at distance "
                  f"{g.snap_distances[f]:.4g}, refined to {int(g.centers[f])}", file=out)  # fmt: skip


# -- checks before the work --------------------------------------------------------------------


def preflight(a: argparse.Namespace, surf: Any, centers: list[int]) -> None:
    """Memory refusal and coarse-mesh warning (see :mod:`icr_opt._safety`); the radius checks
    come first, in :func:`resolve_centers`."""
    from ._safety import check_hull_memory, check_patch_edges
    from .contact import ContactModel

    force = bool(getattr(a, "force", False))
    soft = getattr(a, "soft_mu", None)
    conv = surf.conventions
    cw = conv.center_wrench if a.center_wrench is None else a.center_wrench == "yes"
    model = ContactModel(a.mu, a.cone_edges, cw, soft)
    check_hull_memory(
        surf, centers, patch_radius=a.patch_radius, n_wrenches=model.n_wrenches,
        patch_metric=a.patch_metric, max_facets=a.max_facets, force=force,
    )  # fmt: skip
    check_patch_edges(surf, surf.check_indices(centers).tolist(), a.patch_radius)


# -- the task ----------------------------------------------------------------------------------


def _numbers(text: str, what: str, counts: tuple[int, ...]) -> list[float]:
    try:
        vals = [float(x) for x in str(text).replace(" ", "").split(",") if x != ""]
    except ValueError:
        vals = []
    if len(vals) not in counts or not all(math.isfinite(v) for v in vals):
        want = " or ".join(str(c) for c in counts)
        raise InputError(f"{what} takes {want} comma-separated numbers, got {text!r}")
    return vals


def build_task(a: argparse.Namespace, surf: Any) -> Any:
    """The TWS of ``--task`` or ``--task-gravity`` (None for the ball); checked before the work."""
    task_file = getattr(a, "task", None)
    grav = getattr(a, "task_gravity", None)
    dist = getattr(a, "task_disturbance", None)
    grip = getattr(a, "grip_force", None)
    a.task_info = None
    if task_file is None and grav is None:
        if dist is not None or grip is not None:
            raise InputError("--task-disturbance and --grip-force go with --task-gravity")
        return None
    if task_file is not None and grav is not None:
        raise InputError("give --task FILE or --task-gravity, not both")
    if a.alpha is not None or a.tws_radius is not None:
        raise InputError(
            "--alpha and --tws-radius set the ball TWS: not with --task/--task-gravity"
        )
    from .task import gravity_task, load_task

    if task_file is not None:
        if dist is not None or grip is not None:
            raise InputError("--task-disturbance and --grip-force go with --task-gravity")
        poly = load_task(task_file)
        a.task_info = {"source": "file", "file": task_file, "wrenches": len(poly.wrenches)}
        return poly
    g = _numbers(str(grav), "--task-gravity", (1, 4))
    direction = g[1:] if len(g) == 4 else [0.0, 0.0, -1.0]
    force = torque = 0.0
    if dist is not None:
        force, torque = _numbers(dist, "--task-disturbance", (2,))
        _nonneg("--task-disturbance FORCE", force)
        _nonneg("--task-disturbance TORQUE", torque)
    if not g[0] > 0:
        raise InputError(f"--task-gravity: the mass must be > 0 kg, got {g[0]}")
    if not any(direction):
        raise InputError("--task-gravity: the gravity direction DX,DY,DZ must not be zero")
    if grip is None:
        raise InputError(
            "--task-gravity needs --grip-force NEWTONS, the total contact force the fingers "
            "apply: the result's forces are fractions of it, so it sets the task's size"
        )
    if not (math.isfinite(grip) and grip > 0):
        raise InputError(f"--grip-force must be > 0, got {grip}")
    task = gravity_task(surf, g[0], direction, grip_force=grip, force=force, torque=torque)
    a.task_info = {"source": "gravity", **task.describe()}
    return task


def annotate(doc: dict[str, Any], a: argparse.Namespace) -> None:
    """This module's keys in the result JSON: how the prototype was chosen, the task, soft_mu."""
    info = getattr(a, "prototype_info", None)
    if info is not None:
        doc["prototype_search"] = info
    params = doc.setdefault("parameters", {})
    if hasattr(a, "soft_mu"):
        params["soft_mu"] = a.soft_mu
    if getattr(a, "task_info", None) is not None:
        params["task"] = a.task_info
    if hasattr(a, "force"):
        params["force"] = bool(a.force)


# -- commands ----------------------------------------------------------------------------------


def cmd_prototype(a: argparse.Namespace) -> Any:
    from .cli import _WARNINGS, _emit_json, _surface
    from .synthesis import parse_points, prototype

    if not (math.isfinite(a.mu) and a.mu > 0):
        raise InputError(f"--mu must be > 0, got {a.mu}")
    if a.cone_edges < 3:
        raise InputError(f"--cone-edges must be >= 3, got {a.cone_edges}")
    if not (math.isfinite(a.scale) and a.scale > 0):
        raise InputError(f"--scale must be > 0, got {a.scale}")
    if a.soft_mu is not None:
        _nonneg("--soft-mu", a.soft_mu)
    if a.samples < 1 or a.starts < 1:
        raise InputError("--samples and --starts must be >= 1")
    from ._limits import MAX_PROTOTYPE_SAMPLES, MAX_PROTOTYPE_STARTS, check_seed

    for opt, n, most in (("--samples", a.samples, MAX_PROTOTYPE_SAMPLES),
                         ("--starts", a.starts, MAX_PROTOTYPE_STARTS)):  # fmt: skip
        if n > most:
            raise InputError(f"{opt} must be at most {most}, got {n}")

    check_seed(a.seed, "--seed")
    if a.fingers is not None and a.fingers < 2:
        raise InputError(f"--fingers must be >= 2, got {a.fingers}")
    if a.window is not None and a.near is None:
        raise InputError("--window goes with --near")
    near = parse_points(a.near, "--near") if a.near is not None else None
    if near is not None and a.fingers is not None and a.fingers != len(near):
        raise InputError(f"--fingers {a.fingers} but {len(near)} --near points: give one each")
    _check_json_path(a.json)
    surf = _surface(a)
    if a.window is not None:
        from ._safety import check_radius

        _nonneg("--window", a.window)
        check_radius(surf, a.window, "--window")
    _say(a.quiet, "searching ..." if near is None else "refining the near points ...")
    g = prototype(
        surf, fingers=a.fingers, near=near, seed=a.seed, mu=a.mu, cone_edges=a.cone_edges,
        soft_mu=a.soft_mu, window=a.window, samples=a.samples, starts=a.starts,
        center_wrench=None if a.center_wrench is None else a.center_wrench == "yes",
    )  # fmt: skip
    c = surf.conventions.as_dict()
    c.update(origin=[float(x) for x in surf.origin], **{"lambda": float(surf.lam)})
    doc = {
        "object": a.mesh,
        "conventions": c,
        "parameters": {**g.parameters, "scale": a.scale},
        "centers": [int(x) for x in g.centers],
        "prototype": {"inscribed_radius": g.inscribed_radius, "force_closure": g.force_closure},
        "prototype_search": g.as_dict(),
        "mesh": dict(surf.diagnostics),
        "warnings": list(_WARNINGS.messages),
    }

    def finish() -> int:
        out = sys.stderr if a.json == "-" else sys.stdout
        print(f"object           {a.mesh}  ({surf.n_vertices} vertices)", file=out)
        _report(a, g, out)
        print(f"centres          {','.join(str(int(x)) for x in g.centers)}", file=out)
        _emit_json(a.json, doc)
        return 0

    return finish


def _check_json_path(path: str | None) -> None:
    import os

    if path not in (None, "-"):
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise InputError(f"--json: folder {folder} does not exist")


def cmd_inspect(a: argparse.Namespace) -> int:
    import os

    from ._inspect import describe_surface, export_ply, format_report
    from .cli import _emit_json, _surface

    if not (math.isfinite(a.scale) and a.scale > 0):
        raise InputError(f"--scale must be > 0, got {a.scale}")
    _check_json_path(a.json)
    if a.export is not None:
        folder = os.path.dirname(os.path.abspath(a.export))
        if not os.path.isdir(folder):
            raise InputError(f"--export: folder {folder} does not exist")
        if not a.export.lower().endswith(".ply"):
            raise InputError(f"--export writes PLY: give a path ending in .ply, not {a.export}")
    surf = _surface(a)
    doc = describe_surface(surf)
    doc["object"] = a.mesh
    doc["scale"] = a.scale
    out = sys.stderr if a.json == "-" else sys.stdout
    print(format_report(doc), file=out)
    if a.export is not None:
        export_ply(surf, a.export)
        print(f"exported         {a.export} (vertex order as indexed)", file=out)
    _emit_json(a.json, doc)
    return 0
