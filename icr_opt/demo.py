"""``icr-opt demo``: the paper's two experiments (Sec. V) on the built-in cup and pencil.

For each object: ICR^0 (point contacts, ``r = 0``) and ICR^P (patches) with mu = 1, alpha = 0.56
and the paper's radii (cup 6 mm, pencil 3 mm), paper conventions, L = 8, ``simple`` inclusion as
in the paper. Writes, per experiment, the two regions JSON files, a side-by-side PNG like
Figs. 6 and 7 and a coloured PLY of the patch regions, and prints a comparison table that tests
the paper's finding (patch regions larger and more balanced) on the numbers.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import numpy as np

__all__ = ["EXPERIMENTS", "run_experiment", "run_demo", "render_saved", "balance"]

EXPERIMENTS = {
    "cup": {"mu": 1.0, "alpha": 0.56, "patch_radius": 6.0, "cone_edges": 8},
    "pencil": {"mu": 1.0, "alpha": 0.56, "patch_radius": 3.0, "cone_edges": 8},
}


def balance(sizes: list[int]) -> float:
    """Smallest over largest region size (1 = perfectly balanced)."""
    return float(min(sizes) / max(sizes)) if sizes and max(sizes) > 0 else 0.0


def run_experiment(name: str, quiet: bool = True) -> dict[str, Any]:
    """ICR^0 and ICR^P on ``builtin:name``; returns both results and the comparison."""
    from .datasets import load_surface
    from .objects import prototype_grasp
    from .regions import compute_regions

    p = EXPERIMENTS[name]
    surf = load_surface(f"builtin:{name}", "paper")
    centers = prototype_grasp(name)
    common = dict(
        mu=p["mu"], cone_edges=p["cone_edges"], alpha=p["alpha"], object_name=f"builtin:{name}"
    )
    point = compute_regions(surf, centers, patch_radius=0.0, **common)  # type: ignore[arg-type]
    patch = compute_regions(surf, centers, patch_radius=p["patch_radius"], **common)  # type: ignore[arg-type]
    s0, sp = point.sizes, patch.sizes
    finding = {
        "larger_total": sum(sp) > sum(s0),
        "larger_every_finger": all(b >= a for a, b in zip(s0, sp, strict=True)),
        "more_balanced": balance(sp) > balance(s0),
        "balance_point": balance(s0),
        "balance_patch": balance(sp),
    }
    return {"name": name, "surface": surf, "point": point, "patch": patch, "finding": finding}


def output_names(pictures: bool = True) -> list[str]:
    """The files ``run_demo`` writes into its folder."""
    names = []
    for name in EXPERIMENTS:
        names += [f"{name}-point.json", f"{name}-patch.json"]
        if pictures:
            names += [f"{name}.png", f"{name}-patch.ply"]
    return names + ["summary.json"]


def run_demo(out: str = "icr-demo", quiet: bool = False, pictures: bool = True) -> int:
    """Run both experiments, print the table, write JSON, PNG and PLY files under ``out``."""
    from ._outputs import check_output, check_output_folder
    from .exceptions import OutputError
    from .io import write_json

    t0 = time.perf_counter()
    check_output_folder(out, "demo output folder")
    if os.path.isdir(out):  # every file it will write, before the work
        for name in output_names(pictures):
            check_output(os.path.join(out, name), "demo output")
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot make the demo output folder {out}: {exc.strerror}") from None
    rows = []
    summary: dict[str, Any] = {}
    for name in EXPERIMENTS:
        if not quiet:
            print(f"icr-opt: {name}: ICR^0 and ICR^P ...", file=sys.stderr, flush=True)
        ex = run_experiment(name, quiet)
        point, patch, surf = ex["point"], ex["patch"], ex["surface"]
        for kind, res in (("point", point), ("patch", patch)):
            doc = res.to_json()
            doc["parameters"]["scale"] = 1.0
            write_json(os.path.join(out, f"{name}-{kind}.json"), doc)
        files = [f"{name}-point.json", f"{name}-patch.json"]
        if pictures:
            from .render import export_colored_mesh, render_comparison

            r = EXPERIMENTS[name]["patch_radius"]
            png = os.path.join(out, f"{name}.png")
            render_comparison(
                surf.vertices, surf.faces, point.regions, patch.regions, point.centers, png, r=r
            )
            ply = os.path.join(out, f"{name}-patch.ply")
            export_colored_mesh(surf.vertices, surf.faces, patch.regions, ply)
            files += [f"{name}.png", f"{name}-patch.ply"]
        rows.append((name, point, patch, ex["finding"]))
        summary[name] = {
            "centers": [int(c) for c in point.centers],
            "icr0": point.sizes,
            "icrP": patch.sizes,
            "d_I": point.prototype.gws_I.inscribed_radius,
            "patch_sizes": patch.patch_sizes,
            "finding": ex["finding"],
            "files": files,
            "seconds": point.timings["total_s"] + patch.timings["total_s"],
        }
    write_json(os.path.join(out, "summary.json"), summary)

    print(f"{'object':<8} {'finger':>6} {'centre':>7} {'patch':>6} {'ICR^0':>7} {'ICR^P':>7}")
    for name, point, patch, finding in rows:
        for f, c in enumerate(point.centers):
            print(f"{name:<8} {f + 1:>6} {int(c):>7} {patch.patch_sizes[f]:>6} "
                  f"{point.sizes[f]:>7} {patch.sizes[f]:>7}")  # fmt: skip
        print(f"{name:<8} {'total':>6} {'':>7} {sum(patch.patch_sizes):>6} "
              f"{sum(point.sizes):>7} {sum(patch.sizes):>7}")  # fmt: skip
        larger = "yes" if finding["larger_every_finger"] and finding["larger_total"] else "no"
        balanced = "yes" if finding["more_balanced"] else "no"
        print(f"{'':<8} ICR^P larger on every finger: {larger} (total {sum(point.sizes)} -> "
              f"{sum(patch.sizes)}); more balanced: {balanced} (min/max "
              f"{finding['balance_point']:.2f} -> {finding['balance_patch']:.2f})")  # fmt: skip
    print(f"wrote {out}/ ({time.perf_counter() - t0:.1f} s)")
    return 0


def read_regions_json(path: str) -> dict[str, Any]:
    """Read a regions JSON for ``icr-opt render`` and check it against the schema
    (:mod:`icr_opt._schema`); an InputError names the file and the field."""
    import json

    from ._inputs import check_input_file
    from ._schema import validate_regions_doc
    from .exceptions import InputError

    st = check_input_file(path, "regions file")
    if st.st_size > MAX_REGIONS_JSON_BYTES:
        raise InputError(
            f"regions file {path} is {st.st_size / 1e6:.0f} MB, more than any regions JSON "
            f"({MAX_REGIONS_JSON_BYTES / 1e6:.0f} MB)"
        )
    try:
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8")
        doc = json.loads(text)
    except UnicodeDecodeError:
        raise InputError(f"{path} is not an icr-opt regions JSON (not UTF-8 text)") from None
    except RecursionError:
        raise InputError(f"{path}: the JSON nests too deeply to be a regions JSON") from None
    except ValueError as exc:
        raise InputError(f"{path} is not an icr-opt regions JSON ({exc})") from None
    except OSError as exc:
        raise InputError(f"cannot read regions file {path}: {exc.strerror}") from None
    return validate_regions_doc(doc, path)


#: A regions JSON larger than this is refused unread (a 2-million-vertex mesh's regions fit).
MAX_REGIONS_JSON_BYTES = 1 << 30


def render_saved(path: str, png: str | None, ply: str | None, glb: str | None = None) -> None:
    """Redraw a saved regions JSON (``icr-opt render``), all or nothing.

    The document is checked field by field, every output path and the mesh format before the
    work; the pictures and meshes are then written in one transaction
    (:func:`icr_opt._outputs.transaction`): if any of them fails, none is left behind.
    """
    from ._outputs import check_output, transaction
    from ._schema import check_indices_fit
    from .datasets import load_object
    from .exceptions import InputError

    seen: dict[str, str] = {}
    for what, out in (("--png", png), ("--ply", ply), ("--glb", glb)):
        if out is not None:
            real = check_output(out, what).real
            if real in seen:
                raise InputError(f"{seen[real]} and {what} name the same file {out}")
            seen[real] = what
    if ply is not None:
        from .render import mesh_format

        mesh_format(ply, "--ply")
    doc = read_regions_json(path)
    spec = doc["object"]
    regions = [np.asarray(r, dtype=np.int64) for r in doc["regions"]]
    centers = np.asarray(doc["centers"], dtype=np.int64)
    p = doc.get("parameters", {})
    scale = float(p.get("scale", 1.0) or 1.0)
    mesh, _ = load_object(spec)
    V = np.asarray(mesh.vertices, dtype=float) * scale
    F = np.asarray(mesh.faces)
    check_indices_fit(doc, len(V), path, spec)
    with transaction():
        if png:
            from .io import atomic_write
            from .render import describe_parameters, render_grasp_figure

            r = p.get("patch_radius") or 0
            row = "ICR$^P$ patch contact" if r else "ICR$^0$ point contact"
            fig = render_grasp_figure(
                V, F, [(row, regions)], centers, title=describe_parameters(doc)
            )
            atomic_write(png, lambda tmp: fig.savefig(tmp, format="png"))
        for out in (ply, glb):
            if out:
                from .render import export_colored_mesh

                export_colored_mesh(V, F, regions, out)
