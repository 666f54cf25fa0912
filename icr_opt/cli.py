"""The ``icr-opt`` command line.

Every bad input ends with one line on stderr, ``icr-opt: error: ...``, and exit code 2, with no
output file written. Heavy modules (cvxpy, the solvers, matplotlib) load only when a command
needs them, so ``icr-opt --help`` is fast.

Warnings (a degenerate mesh, a huge hull ahead) are one line each, ``icr-opt: warning: ...``,
unless ``--quiet``. The long commands (``quality``, ``regions``, ``demo``) compute in a worker
thread while the main thread waits, so Ctrl-C is answered at once even while qhull or a solver
runs in C: one line ``icr-opt: interrupted``, exit code 130, and no output file (JSON is written
by the main thread after the computation, atomically). Worker threads die with the process.

Output paths (``--json``, ``--png``, ``--ply``, ``demo --out``) are checked when the command line
is read, before any work (:func:`icr_opt._outputs.check_output`); every file is written through
:mod:`icr_opt._outputs`: atomically for regular files, directly for devices and FIFOs, and its
temporary file removed on SIGTERM (exit 143) and Ctrl-C. A closed stdout (``| head``) ends the
command quietly (exit 141).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from . import _cli_object
from .exceptions import ICRError, InputError

__all__ = ["main", "build_parser"]

PROG = "icr-opt"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        raise InputError(message)


def _fmt(text: str) -> str:
    return text.strip("\n")


def _positive_int(value: str) -> int:
    try:
        v = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {value!r}") from None
    return v


def _output(what: str, allow_stdout: bool = False) -> Callable[[str], str]:
    """An argparse ``type`` for an output file: checked when the command line is read, before
    any work (see :func:`icr_opt._outputs.check_output`); the path itself is kept."""

    def check(value: str) -> str:
        from ._outputs import check_output

        try:
            check_output(value, what, allow_stdout=allow_stdout)
        except ICRError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{what}: ")) from None
        return value

    return check


def _output_folder(value: str) -> str:
    """An argparse ``type`` for an output folder (``demo --out``), checked up front."""
    from ._outputs import check_output_folder

    try:
        return check_output_folder(value, "--out")
    except ICRError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--out: ")) from None


def _centers(value: str) -> list[int]:
    try:
        out = [int(x) for x in value.replace(" ", "").split(",") if x != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--centers takes comma-separated vertex indices, e.g. 11,113,531; got {value!r}"
        ) from None
    if not out:
        raise argparse.ArgumentTypeError("--centers needs at least one vertex index")
    return out


def _add_mesh_args(p: argparse.ArgumentParser, centers: bool = True) -> None:
    p.add_argument("mesh", metavar="MESH", help="a mesh file, builtin:NAME or ycb:NAME")
    if centers:
        p.add_argument(
            "--centers", type=_centers, default=None,
            help="prototype centre points, vertex indices I,J,K (default for builtin: objects: "
            "their demonstrated grasp)",
        )  # fmt: skip
        _cli_object.add_center_args(p)
    p.add_argument("--mu", type=float, default=1.0, help="friction coefficient (default 1.0)")
    p.add_argument("--cone-edges", type=int, default=8, help="friction cone edges L (default 8)")
    p.add_argument(
        "--patch-radius", type=float, default=0.0,
        help="patch radius r in the mesh's units after --scale (0 = point contact)",
    )  # fmt: skip
    p.add_argument("--conventions", choices=["paper", "icrcpp"], default="paper",
                   help="convention profile (see docs/conventions.md)")  # fmt: skip
    p.add_argument("--origin", default=None, help="wrench origin: centroid, zero or x,y,z")
    p.add_argument(
        "--normals", choices=["faces", "file"], default=None,
        help="inward normals: faces = minus trimesh's area-weighted vertex normals, file = the "
        "file's vertex normals, taken as pointing inward (default: the profile's)",
    )  # fmt: skip
    p.add_argument(
        "--patch-metric", choices=["edge", "euclidean"], default=None,
        help="patch distance: edge = shortest edge path (eq. 7), euclidean = connected ball "
        "(default: the profile's)",
    )  # fmt: skip
    p.add_argument(
        "--center-wrench", choices=["yes", "no"], default=None,
        help="add each contact's pure normal force to its wrenches (default: the profile's)",
    )  # fmt: skip
    p.add_argument(
        "--shared-zones", choices=["nearest", "icrcpp", "every"], default=None,
        help="who fills a zone whose point lies in several patches: the finger with the nearest "
        "centre (paper), icrcpp's hull order (icrcpp), or every such finger",
    )  # fmt: skip
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply coordinates, e.g. 1000 for metres -> millimetres")  # fmt: skip
    p.add_argument("--solver", default=None, help="LP/SOCP backend (see icr-opt backends)")
    p.add_argument(
        "--fix-normals", action="store_true",
        help="repair inconsistent or inverted face winding (trimesh) before computing normals",
    )  # fmt: skip
    p.add_argument(
        "--max-facets", type=_positive_int, default=None, metavar="N",
        help="refuse a grasp whose GWS hull is estimated to have more than N facets "
        "(the estimate is printed for grasps of over 5000 wrenches)",
    )  # fmt: skip
    p.add_argument(
        "--json", default=None, metavar="PATH", type=_output("--json", allow_stdout=True),
        help="write the JSON result ('-' = stdout)",
    )  # fmt: skip
    p.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")


def build_parser() -> argparse.ArgumentParser:
    root = _Parser(
        prog=PROG,
        description="Independent contact regions with a patch contact model "
        "(Charusta et al., ICRA 2012), every step an optimisation problem.",
        epilog="example:\n  icr-opt demo\n  icr-opt regions builtin:cup --patch-radius 6 "
        "--alpha 0.56 --verify 50",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    root.add_argument("--version", action="store_true", help="print the version and exit")
    sub = root.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    raw = argparse.RawDescriptionHelpFormatter

    q = sub.add_parser(
        "quality", help="force closure, epsilon (hull and LP), Chebyshev ball, cross-check",
        formatter_class=raw,
        epilog="example:\n  icr-opt quality builtin:cup --patch-radius 6\n"
        "  icr-opt quality tests/data/icrcpp/sphere.obj --centers 227,274,972,1119 "
        "--conventions icrcpp --mu 0.8 --cone-edges 6",
    )  # fmt: skip
    _add_mesh_args(q)

    r = sub.add_parser(
        "regions", help="grow the independent contact regions (Algorithm 1)",
        formatter_class=raw,
        epilog="example:\n  icr-opt regions builtin:cup --patch-radius 6 --alpha 0.56 "
        "--json cup.json\n  icr-opt regions tests/data/icrcpp/beer_can.obj "
        "--centers 2842,3254,4411,5702 --conventions icrcpp --mu 0.8 --cone-edges 6 --tws-radius 0.024974 --inclusion exact",
    )  # fmt: skip
    _add_mesh_args(r)
    g = r.add_mutually_exclusive_group()
    g.add_argument("--alpha", type=float, default=None,
                   help="TWS ball radius as a fraction of d_I, in (0, 1] (default 0.5)")  # fmt: skip
    g.add_argument("--tws-radius", type=float, default=None, help="absolute TWS ball radius")
    r.add_argument("--inclusion", choices=["simple", "exact", "exact-patch", "coulomb"],
                   default="simple", help="inclusion test (default simple)")  # fmt: skip
    r.add_argument("--verify", type=_positive_int, default=0, metavar="N",
                   help="sample N family members and certify each by LP")  # fmt: skip
    r.add_argument("--seed", type=int, default=0, help="seed of --verify sampling")
    r.add_argument("--no-parallel", action="store_true", help="grow fingers one after another")
    r.add_argument(
        "--fallback-solver", default=None, metavar="NAME",
        help="backend that retries the LPs/SOCPs the solver gives no answer for",
    )  # fmt: skip
    r.add_argument(
        "--no-certify", action="store_true",
        help="send every Proposition 1 LP to the solver (by default a compiled simplex settles "
        "those it can prove either way)",
    )  # fmt: skip
    _cli_object.add_task_args(r)
    _cli_object.add_commands(sub, raw)

    sub.add_parser(
        "backends", help="list the solver backends and the problem kinds each solves",
        formatter_class=raw, epilog="example:\n  icr-opt backends",
    )  # fmt: skip
    sub.add_parser(
        "objects", help="list the built-in objects",
        formatter_class=raw, epilog="example:\n  icr-opt objects",
    )  # fmt: skip

    d = sub.add_parser(
        "demo", help="the paper's two experiments on the built-in cup and pencil",
        formatter_class=raw, epilog="example:\n  icr-opt demo --out icr-demo",
    )  # fmt: skip
    d.add_argument("--out", default="icr-demo", type=_output_folder,
                   help="output folder (default ./icr-demo)")  # fmt: skip
    d.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    d.add_argument("--no-pictures", action="store_true", help="skip PNG/PLY output")

    v = sub.add_parser(
        "render", help="redraw a saved regions JSON as PNG, coloured PLY and/or GLB",
        formatter_class=raw,
        epilog="example:\n  icr-opt render icr-demo/cup-patch.json --png cup.png --ply cup.ply "
        "--glb cup.glb",
    )  # fmt: skip
    v.add_argument("regions_json", metavar="REGIONS.json",
                   help="a regions JSON written by icr-opt regions --json or icr-opt demo")  # fmt: skip
    v.add_argument(
        "--png", default=None, metavar="PATH", type=_output("--png"),
        help="picture: views that see every centre, numbered centres, one small panel a finger",
    )  # fmt: skip
    v.add_argument(
        "--ply", default=None, metavar="PATH", type=_output("--ply"),
        help="mesh with per-vertex finger colours and a per-vertex finger bitmask 'fingers' "
        "(the format follows the extension: .ply, .obj, .off, .glb, ...)",
    )  # fmt: skip
    v.add_argument(
        "--glb", default=None, metavar="PATH", type=_output("--glb"),
        help="glTF binary with per-vertex finger colours (any glTF viewer) and bitmask '_fingers'",
    )  # fmt: skip

    from .sweep import add_batch_parser  # light: argparse only until the command runs

    add_batch_parser(sub)
    return root


# -- helpers -------------------------------------------------------------------------------


def _check_params(a: argparse.Namespace) -> None:
    import math

    if not (math.isfinite(a.mu) and a.mu > 0):
        raise InputError(f"--mu must be > 0, got {a.mu}")
    if a.cone_edges < 3:
        raise InputError(f"--cone-edges must be >= 3, got {a.cone_edges}")
    if not (math.isfinite(a.patch_radius) and a.patch_radius >= 0):
        raise InputError(f"--patch-radius must be >= 0, got {a.patch_radius}")
    if not (math.isfinite(a.scale) and a.scale > 0):
        raise InputError(f"--scale must be > 0, got {a.scale}")
    alpha = getattr(a, "alpha", None)
    if alpha is not None and not (0 < alpha <= 1):
        raise InputError(f"--alpha must lie in (0, 1], got {alpha}")
    tws = getattr(a, "tws_radius", None)
    if tws is not None and not (math.isfinite(tws) and tws > 0):
        raise InputError(f"--tws-radius must be > 0, got {tws}")
    if a.max_facets is not None and a.max_facets < 1:
        raise InputError(f"--max-facets must be >= 1, got {a.max_facets}")
    from ._limits import check_cli_numbers

    check_cli_numbers(a)


def _surface(a: argparse.Namespace) -> Any:
    from .conventions import Conventions
    from .datasets import load_surface

    conv = Conventions.from_profile(
        a.conventions,
        origin=a.origin,
        normals=a.normals,
        patch_metric=a.patch_metric,
        center_wrench=None if a.center_wrench is None else a.center_wrench == "yes",
        shared_zones=getattr(a, "shared_zones", None),
    )
    return load_surface(a.mesh, conv, scale=a.scale, fix_normals=a.fix_normals)


def _centers_for(a: argparse.Namespace, surf: Any) -> list[int]:
    """The prototype (see :func:`icr_opt._cli_object.resolve_centers`), then the checks made
    before the work (:mod:`icr_opt._safety`)."""
    centers = _cli_object.resolve_centers(a, surf)
    _cli_object.preflight(a, surf, centers)
    return centers


def _annotate(doc: dict[str, Any], a: argparse.Namespace, surf: Any) -> None:
    """The CLI's own keys: mesh diagnostics, warnings, --fix-normals and --max-facets."""
    doc.setdefault("parameters", {})
    doc["parameters"]["fix_normals"] = bool(a.fix_normals)
    doc["parameters"]["max_facets"] = a.max_facets
    doc["mesh"] = {**doc.get("mesh", {}), **dict(getattr(surf, "diagnostics", {}))}
    doc["warnings"] = list(_WARNINGS.messages)
    _cli_object.annotate(doc, a)


def _emit_json(path: str | None, doc: dict[str, Any]) -> None:
    if path is None:
        return
    from .io import to_jsonable, write_json

    if path == "-":
        json.dump(to_jsonable(doc), sys.stdout, indent=2)
        sys.stdout.write("\n")
        sys.stdout.flush()
    else:
        write_json(path, doc)


class _Progress:
    """One tqdm bar per finger on stderr (points tested, region size)."""

    def __init__(self, n: int, quiet: bool, label: str = "") -> None:
        self.bars: list[Any] = []
        self.lock = threading.Lock()
        if quiet:
            return
        from tqdm import tqdm

        self.bars = [
            tqdm(total=None, position=f, desc=f"{label}finger {f + 1}", unit="pt",
                 file=sys.stderr, leave=True, dynamic_ncols=True, disable=None)
            for f in range(n)
        ]  # fmt: skip

    def __call__(self, f: int, tested: int, size: int, done: bool) -> None:
        if not self.bars:
            return
        with self.lock:
            bar = self.bars[f]
            bar.n = tested
            bar.set_postfix_str(f"region {size}", refresh=True)

    def close(self) -> None:
        for b in self.bars:
            b.close()


def _say(quiet: bool, msg: str) -> None:
    if not quiet:
        print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


# -- commands ------------------------------------------------------------------------------


#: A command either finishes at once (an exit code) or computes in the worker thread and hands
#: back what the main thread must print and write (a callable that returns the exit code).
Finish = Callable[[], int]


def cmd_quality(a: argparse.Namespace) -> Finish:
    from .api import grasp_quality

    _check_params(a)
    surf = _surface(a)
    centers = _centers_for(a, surf)
    _say(a.quiet, "computing the grasp wrench space hull ...")
    doc = grasp_quality(
        surf, centers, mu=a.mu, cone_edges=a.cone_edges, patch_radius=a.patch_radius,
        solver=a.solver, object_name=a.mesh, scale=a.scale, max_facets=a.max_facets,
        soft_mu=a.soft_mu,
    )  # fmt: skip
    _annotate(doc, a, surf)
    return lambda: _print_quality(a, surf, centers, doc)


def _print_quality(a: argparse.Namespace, surf: Any, centers: list[int], doc: dict) -> int:
    g, pr, cc = doc["gws"], doc["prototype"], doc["crosscheck"]
    out = sys.stderr if a.json == "-" else sys.stdout
    print(f"object           {a.mesh}  ({surf.n_vertices} vertices)", file=out)
    print(f"centres          {centers}  patch sizes {doc['patch_sizes']}", file=out)
    print(f"prototype (I)    force closure {pr['force_closure']}  d_I {pr['inscribed_radius']:.6g}",
          file=out)  # fmt: skip
    print(f"grasp GWS        force closure {g['force_closure']} (rank {g['rank']}, min-weight LP "
          f"{g['min_weight']:.3g})", file=out)  # fmt: skip
    print(f"epsilon          hull {g['inscribed_radius']:.9g}   LP {g['epsilon_lp']:.9g}   "
          f"ray bound {cc['epsilon_bound']:.6g}", file=out)  # fmt: skip
    print(f"Chebyshev ball   radius {g['chebyshev_radius']:.6g}", file=out)
    print(f"hull             {g['facets']} facets, {g['vertices']} vertices, "
          f"{g['wrenches']} wrenches from {g['points']} points", file=out)  # fmt: skip
    print(f"cross-check      support {cc['support']:.2e}  ray {cc['ray']:.2e}  non-extreme "
          f"{cc['extreme']}  -> {'ok' if cc['ok'] else 'MISMATCH'}", file=out)  # fmt: skip
    _emit_json(a.json, doc)
    return 0


def cmd_regions(a: argparse.Namespace) -> Finish:
    from .regions import build_prototype, compute_regions  # noqa: F401

    _check_params(a)
    surf = _surface(a)
    task = _cli_object.build_task(a, surf)
    centers = _centers_for(a, surf)
    alpha = a.alpha if (a.alpha is not None or a.tws_radius is not None) else 0.5
    if task is not None:
        alpha = None
    _say(
        a.quiet, f"building the prototype: patches, GWS hull, search zones ({len(centers)} fingers)"
    )
    progress = _Progress(len(centers), a.quiet)
    try:
        res = compute_regions(
            surf, centers, mu=a.mu, cone_edges=a.cone_edges, patch_radius=a.patch_radius,
            alpha=None if a.tws_radius is not None else alpha, tws_radius=a.tws_radius,
            inclusion=a.inclusion, solver=a.solver, parallel=not a.no_parallel,
            progress=progress, object_name=a.mesh, max_facets=a.max_facets,
            fallback_solver=a.fallback_solver, certify=not a.no_certify,
            task=task, soft_mu=a.soft_mu,
        )  # fmt: skip
    finally:
        progress.close()
    doc = res.to_json()
    doc["parameters"]["scale"] = a.scale
    if a.verify:
        _say(a.quiet, f"certifying {a.verify} sampled family members by LP ...")
        rep = res.verify_family(a.verify, seed=a.seed, solver=None)
        doc["family"] = rep.as_dict()
    _annotate(doc, a, surf)
    return lambda: _print_regions(a, res, doc)


def _print_regions(a: argparse.Namespace, res: Any, doc: dict) -> int:
    out = sys.stderr if a.json == "-" else sys.stdout
    p = res.prototype
    tws = doc["parameters"]["tws_radius"]
    tws_text = f"TWS radius {tws:.6g}" if tws is not None else f"TWS {doc['task']['kind']}"
    print(f"{a.mesh}: d_I {p.gws_I.inscribed_radius:.6g}, {tws_text} (margin "
          f"{doc['task']['margin']:.3g}), GWS {p.gws.n_facets} facets / "
          f"{len(p.gws.vertices)} vertices, inclusion {a.inclusion}", file=out)  # fmt: skip
    print(f"{'finger':>6} {'centre':>8} {'patch':>6} {'zones':>6} {'region':>7}", file=out)
    for f, c in enumerate(res.centers):
        print(f"{f + 1:>6} {int(c):>8} {res.patch_sizes[f]:>6} {doc['zones'][f]:>6} "
              f"{res.sizes[f]:>7}", file=out)  # fmt: skip
    print(f"{'total':>6} {'':>8} {sum(res.patch_sizes):>6} {sum(doc['zones']):>6} "
          f"{sum(res.sizes):>7}   ({doc['timings']['total_s']:.2f} s)", file=out)  # fmt: skip
    if a.verify:
        fam = doc["family"]
        by = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in fam.get("certified_by", {}).items())
        print(f"family: {fam['held']} of {fam['sampled']} sampled members hold the task "
              f"(smallest margin {fam['min_margin']:.3g}; certified by {by})",
              file=out)  # fmt: skip
    _emit_json(a.json, doc)
    return 0


def cmd_backends(a: argparse.Namespace) -> int:
    from .backends import available, kinds

    names = available()
    print(f"{'backend':<22} kinds")
    # the first solver every inclusion LP meets: it settles the LPs it can prove
    print(f"{'(compiled certificates)':<22} lp: Proposition 1 only, first; --no-certify skips it")
    for n in names:
        print(f"{n:<22} {', '.join(kinds(n))}")
    print(
        "\nEvery Proposition 1 LP (exact, and the polygon LP before each coulomb SOCP) goes first "
        "to the compiled\ncertificate simplex, which settles it when it finds a convex "
        "combination in the zone or a Farkas\nvector with margin 1e-5; only the closer calls "
        "reach the named backend (--solver, default daqp\nwhere installed, else highs). Every "
        "backend answer is checked against the problem's data."
    )
    return 0


def cmd_objects(a: argparse.Namespace) -> int:
    from .objects import list_objects

    for info in list_objects():
        d = ", ".join(f"{k}={v:g}" for k, v in info.defaults.items())
        print(f"builtin:{info.name:<8} {info.description} [{info.units}, {info.n_vertices} "
              f"vertices] prototype {list(info.prototype)}; paper: {d}")  # fmt: skip
    return 0


def cmd_demo(a: argparse.Namespace) -> int:
    from .demo import run_demo

    return run_demo(a.out, quiet=a.quiet, pictures=not a.no_pictures)


class _Warnings:
    """Every warning becomes one line ``icr-opt: warning: ...`` (none with --quiet), and is kept
    for the JSON document."""

    def __init__(self) -> None:
        self.quiet = False
        self.messages: list[str] = []

    def show(self, message: Warning | str, category: type[Warning], *args: Any, **kw: Any) -> None:
        text = " ".join(str(message).split())
        self.messages.append(text)
        if not self.quiet:
            print(f"{PROG}: warning: {text}", file=sys.stderr, flush=True)


_WARNINGS = _Warnings()

#: Commands run in a worker thread, the main thread waiting: Ctrl-C is answered at once, and
#: never raised inside a library that swallows it (trimesh catches BaseException in places).
LONG = {"quality", "regions", "demo", "prototype", "render", "inspect"}


def _run(a: argparse.Namespace) -> int:
    """Run a command with the library's progress lines (logger ``icr_opt``, INFO) shown as
    ``icr-opt: ...`` unless --quiet."""
    import logging

    class Lines(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            print(f"{PROG}: {record.getMessage()}", file=sys.stderr, flush=True)

    log = logging.getLogger("icr_opt")
    handler, level = Lines(logging.INFO), log.level
    if not getattr(a, "quiet", False):
        log.addHandler(handler)
        log.setLevel(logging.INFO)
    try:
        return _run_command(a)
    finally:
        log.removeHandler(handler)
        log.setLevel(level)


def _run_command(a: argparse.Namespace) -> int:
    """Run a command; the long ones in a daemon worker thread, the main thread waiting."""
    fn = COMMANDS[a.command]
    if a.command not in LONG:
        rc = fn(a)
        return rc() if callable(rc) else int(rc)
    box: dict[str, Any] = {}
    done = threading.Event()  # not Thread.is_alive: an interrupted join() marks it stopped

    def work() -> None:
        try:
            box["rc"] = fn(a)
        except BaseException as exc:  # handed to the main thread
            box["exc"] = exc
        finally:
            done.set()

    worker = threading.Thread(target=work, name=f"icr-opt-{a.command}", daemon=True)
    worker.start()
    try:
        while not done.wait(0.1):
            pass
    except KeyboardInterrupt:
        from ._outputs import remove_live_temporaries

        remove_live_temporaries()  # the worker may be inside an atomic write (demo)
        raise _Abandoned(done) from None
    if "exc" in box:
        raise box["exc"]
    rc = box["rc"]
    return rc() if callable(rc) else int(rc)  # output: here, on the main thread


class _Abandoned(KeyboardInterrupt):
    """Ctrl-C while a worker thread still computes: the process must end without joining it."""

    def __init__(self, done: threading.Event) -> None:
        super().__init__()
        self.done = done


def cmd_render(a: argparse.Namespace) -> int:
    from .demo import render_saved

    if a.png is None and a.ply is None and a.glb is None:
        raise InputError("render: give --png OUT, --ply OUT and/or --glb OUT")
    if a.ply is not None:
        from .render import mesh_format

        mesh_format(a.ply, "--ply")  # an unsupported extension, before the work
    render_saved(a.regions_json, a.png, a.ply, a.glb)
    return 0


def cmd_batch(a: argparse.Namespace) -> int:
    from .sweep import cmd_batch as run_batch

    return run_batch(a)


COMMANDS: dict[str, Callable[[argparse.Namespace], Any]] = {
    "quality": cmd_quality,
    "regions": cmd_regions,
    "backends": cmd_backends,
    "objects": cmd_objects,
    "demo": cmd_demo,
    "render": cmd_render,
    "prototype": _cli_object.cmd_prototype,
    "inspect": _cli_object.cmd_inspect,
    "batch": cmd_batch,
}


def _quiet_stdout() -> None:
    """After a broken pipe: send what is left of stdout to /dev/null, so that the flush at exit
    raises nothing either."""
    try:
        fd = sys.stdout.fileno()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    except (AttributeError, OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    from ._outputs import signal_cleanup

    with signal_cleanup(PROG):
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    _WARNINGS.messages.clear()
    _WARNINGS.quiet = False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.filterwarnings("ignore", category=DeprecationWarning)
            warnings.filterwarnings("ignore", category=PendingDeprecationWarning)
            warnings.showwarning = _WARNINGS.show
            a = parser.parse_args(argv)
            _WARNINGS.quiet = bool(getattr(a, "quiet", False))
            if a.version:
                from . import __version__

                print(__version__)
                return 0
            if not a.command:
                parser.print_help()
                return 0
            rc = _run(a)
            sys.stdout.flush()  # a broken pipe shows here, not at exit
            return rc
    except BrokenPipeError:  # the reader went away (| head): end quietly, as Unix tools do
        _quiet_stdout()
        return 141
    except ICRError as exc:
        msg = " ".join(str(exc).split())
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        from ._outputs import remove_live_temporaries

        remove_live_temporaries()
        print(f"{PROG}: interrupted", file=sys.stderr, flush=True)
        if isinstance(exc, _Abandoned) and not exc.done.is_set():
            # the worker (and any thread pool under it) cannot be stopped from here, and the
            # interpreter would wait for it at exit: end the process now; nothing was written
            try:
                sys.stdout.flush()
            finally:
                os._exit(130)
        return 130
    except Exception as exc:  # a bug, not bad input: still one line unless debugging
        if os.environ.get("ICR_OPT_DEBUG"):
            raise
        msg = " ".join(f"{type(exc).__name__}: {exc}".split())
        print(
            f"{PROG}: internal error: {msg} (set ICR_OPT_DEBUG=1 for a traceback)", file=sys.stderr
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
