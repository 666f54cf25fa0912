"""What the tool loaded: a mesh's size, topology, units guess and edge lengths (``icr-opt inspect``).

Vertex indices everywhere in icr_opt refer to the mesh *as loaded* (see
:mod:`icr_opt.surface`); :func:`export_ply` writes exactly that mesh, in that vertex order, so
that indices picked in any viewer are the ones the tool uses.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

__all__ = ["describe_surface", "units_guess", "edge_lengths", "export_ply", "format_report"]


def units_guess(diagonal: float) -> str:
    """A guess of a mesh's length unit from its bounding-box diagonal.

    Hand-held objects are 2 cm to 1 m across: a diagonal under 1 looks like metres, 10 to 2000
    like millimetres, between them like centimetres (or inches).
    """
    if diagonal < 1.0:
        return "m"
    if diagonal < 10.0:
        return "cm"
    if diagonal <= 2000.0:
        return "mm"
    return "unknown"


def edge_lengths(surface: Any) -> np.ndarray:
    """Length of every mesh edge once (the upper triangle of the edge graph)."""
    import scipy.sparse as sp

    g = sp.triu(surface.graph, k=1).tocoo()
    return np.asarray(g.data, dtype=float)


def describe_surface(surface: Any) -> dict[str, Any]:
    """A JSON-able report of a loaded :class:`~icr_opt.surface.Surface` (coordinates after its
    scale)."""
    mesh = surface.mesh
    V = surface.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    e = edge_lengths(surface)
    e = e[np.isfinite(e)]
    d = dict(surface.diagnostics)
    watertight = bool(mesh.is_watertight) if mesh is not None else None
    q = np.percentile(e, [5, 50, 95]) if len(e) else [0.0, 0.0, 0.0]
    return {
        "object": surface.name,
        "vertices": int(surface.n_vertices),
        "faces": int(len(surface.faces)),
        "components": int(d.get("components", 0)),
        "watertight": watertight,
        "winding_consistent": bool(mesh.is_winding_consistent) if mesh is not None else None,
        "contact_vertices": int(surface.valid.sum()),
        "bounding_box": {"min": lo.tolist(), "max": hi.tolist(), "extents": (hi - lo).tolist()},
        "diagonal": diag,
        "units_guess": units_guess(diag),
        "edges": {
            "count": int(len(e)),
            "min": float(e.min()) if len(e) else 0.0,
            "p5": float(q[0]),
            "median": float(q[1]),
            "mean": float(e.mean()) if len(e) else 0.0,
            "p95": float(q[2]),
            "max": float(e.max()) if len(e) else 0.0,
        },
        "origin": [float(x) for x in surface.origin],
        "lambda": float(surface.lam),
        "degenerate": d,
    }


def format_report(doc: dict[str, Any]) -> str:
    """The report as the lines ``icr-opt inspect`` prints."""
    e, bb = doc["edges"], doc["bounding_box"]
    ext = " x ".join(f"{x:.4g}" for x in bb["extents"])
    guess = {"m": "metres", "cm": "centimetres", "mm": "millimetres"}.get(doc["units_guess"], "?")
    lines = [
        f"object           {doc['object']}",
        f"vertices         {doc['vertices']}  ({doc['contact_vertices']} with a defined normal)",
        f"faces            {doc['faces']}",
        f"components       {doc['components']}",
        f"watertight       {doc['watertight']}  (winding consistent {doc['winding_consistent']})",
        f"bounding box     {ext}  (diagonal {doc['diagonal']:.4g})",
        f"units guess      {guess}"
        + ("  (use --scale 1000 for millimetres)" if doc["units_guess"] == "m" else ""),
        f"edge lengths     min {e['min']:.3g}  median {e['median']:.3g}  mean {e['mean']:.3g}  "
        f"p95 {e['p95']:.3g}  max {e['max']:.3g}",
        f"wrench origin    {', '.join(f'{x:.4g}' for x in doc['origin'])}  "
        f"(lambda {doc['lambda']:.4g})",
    ]
    bad = {k: v for k, v in doc["degenerate"].items() if v and k != "components"}
    if bad:
        lines.append(
            "degenerate       " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in bad.items())
        )
    return "\n".join(lines)


def export_ply(surface: Any, path: str | os.PathLike[str]) -> None:
    """Write the surface's vertices (in index order, after its scale) and faces as a binary
    PLY, atomically."""
    import trimesh

    from .io import atomic_write

    mesh = trimesh.Trimesh(surface.vertices.copy(), surface.faces.copy(), process=False)

    def write(tmp: str) -> None:
        mesh.export(tmp, file_type="ply")

    atomic_write(path, write)
