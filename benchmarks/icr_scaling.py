"""The paper's Fig. 8: time of Algorithm 1 against the grasp size |G| on the built-in cup.

Five anthropomorphic 4-finger grasps on the cup (the built-in prototype and four more synthesised
the same way from shifted finger targets), patch radius r from 1 to 10 mm (mu = 1, alpha = 0.56,
L = 8). Every run is timed by phase as ``compute_regions`` reports it (prepare = cones and
patches, hull = qhull and the H-representation, zones, regions = Algorithm 1's growth), next to
the floor: qhull alone on the same wrench set with the pipeline's options (the cup's ``paper``
profile: ``Qt Qx``). Peak
memory is measured on a second, untimed pass of the first grasp (tracemalloc: numpy's buffers,
not qhull's own C heap), and the process's max RSS is recorded.

    python -m benchmarks.icr_scaling                  # 5 grasps x r = 1, 2, ..., 10 mm
    python -m benchmarks.icr_scaling --radii 2,4,6 --grasps 3
    python -m benchmarks.icr_scaling --quick          # 2 grasps x r in 1,3 mm
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import _common as C

NAME = "icr_scaling"
#: (height shift mm, azimuth shift degrees) of the finger targets; (0, 0) is the built-in grasp
SHIFTS = [(0.0, 0.0), (8.0, 0.0), (-8.0, 0.0), (0.0, 25.0), (0.0, -25.0)]
PHASES = ("prepare_s", "hull_s", "zones_s", "regions_s")
#: A run faster than this is repeated for about :data:`SHORT_BUDGET_S` and its medians kept
#: (with the median of as many qhull runs as the floor): one run of a few milliseconds, against
#: qhull's best of one, moved the |G| = 4 ratio by 10-20 %.
SHORT_S = 0.05
SHORT_BUDGET_S = 0.3


def cup_grasps(n: int) -> list[np.ndarray]:
    """The built-in cup prototype and ``n - 1`` more from shifted targets (public synthesis)."""
    from icr_opt.objects import BUILTIN, load_builtin, prototype_grasp, synthesize_grasp

    obj = BUILTIN["cup"]
    out = [prototype_grasp("cup")]
    mesh = load_builtin("cup")
    for dh, daz in SHIFTS[1:n]:
        targets = [
            dataclasses.replace(t, height=t.height + dh, azimuth=t.azimuth + daz)
            for t in obj.targets
        ]
        centers, _ = synthesize_grasp(mesh, targets, window=obj.window)
        out.append(centers)
    return out


def qhull_floor(
    W: np.ndarray, repeats: int = 1, options: str | None = None, stat: str = "best"
) -> float:
    """qhull alone on the wrench set (the least any hull-based method must spend), with the
    options the pipeline ends up using (``options``, default the profile-free default of
    :data:`icr_opt.hull.QHULL_OPTIONS`), or the retry options after a precision error
    (:data:`icr_opt.hull.RETRY_OPTIONS`), whose failed attempt is part of the floor too. The
    best of ``repeats`` runs, or with ``stat="median"`` their median."""
    from scipy.spatial import ConvexHull, QhullError

    from icr_opt.hull import QHULL_OPTIONS, RETRY_OPTIONS

    first = QHULL_OPTIONS if options is None else options

    def hull() -> None:
        for opts in dict.fromkeys((first, *RETRY_OPTIONS)):
            try:
                ConvexHull(W, qhull_options=f"Qt {opts}")
                return
            except QhullError:
                continue

    if stat == "median":
        return C.median(C.timed(hull)[1] for _ in range(repeats))
    return C.best_of(repeats, hull)[1]


def run(
    radii: list[float],
    n_grasps: int,
    *,
    inclusion: str = "simple",
    memory: bool = True,
    mu: float = 1.0,
    alpha: float = 0.56,
) -> list[dict[str, Any]]:
    from icr_opt.datasets import load_surface
    from icr_opt.exceptions import ICRError
    from icr_opt.regions import compute_regions

    C.warm_up()
    surf = load_surface("builtin:cup")
    grasps = cup_grasps(n_grasps)
    rows = []
    for g, centers in enumerate(grasps):
        for r in radii:
            try:
                res, wall = C.timed(
                    compute_regions, surf, centers, mu=mu, alpha=alpha, patch_radius=r,
                    inclusion=inclusion,
                )  # fmt: skip
            except ICRError as exc:  # recorded, not fatal: one refused grasp keeps the others
                rows.append(dict(grasp=g, centers=" ".join(str(int(c)) for c in centers),
                                 r_mm=r, inclusion=inclusion, error=f"{type(exc).__name__}: {exc}"))  # fmt: skip
                C.log(f"grasp {g} r={r:g}: refused: {exc}")
                continue
            p = res.prototype
            t = res.timings
            runs, floor = 1, None
            if wall < SHORT_S:  # milliseconds (|G| = 4): medians of many runs, not one
                runs = max(int(SHORT_BUDGET_S / wall), 3)
                again = [
                    C.timed(
                        compute_regions,
                        surf,
                        centers,
                        mu=mu,
                        alpha=alpha,
                        patch_radius=r,
                        inclusion=inclusion,
                    )  # fmt: skip
                    for _ in range(runs)
                ]
                # the phases of the run with the median total (independent medians of the
                # phases could add up to more than the median total)
                by_total = sorted(again, key=lambda x: x[0].timings["total_s"])
                t = dict(by_total[len(by_total) // 2][0].timings)
                wall = C.median(x[1] for x in again)
                floor = qhull_floor(
                    p.gws.W, runs, options=p.surface.conventions.qhull, stat="median"
                )
            row: dict[str, Any] = {
                "grasp": g,
                "centers": " ".join(str(int(c)) for c in centers),
                "r_mm": r,
                "inclusion": inclusion,
                "G": len(p.grasp),
                "wrenches": len(p.gws.W),
                "gws_vertices": len(p.gws.vertices),
                "facets": p.gws.n_facets,
                "region_total": sum(res.sizes),
                **{k: t[k] for k in PHASES},
                "total_s": t["total_s"],
                "wall_s": wall,
                "qhull_s": floor
                if floor is not None
                else qhull_floor(p.gws.W, options=p.surface.conventions.qhull),
                "runs": runs,
                "peak_mb": math.nan,
                "error": "",
            }
            if memory and g == 0:
                with C.peak_memory() as pm:
                    compute_regions(
                        surf, centers, mu=mu, alpha=alpha, patch_radius=r, inclusion=inclusion,
                    )  # fmt: skip
                row["peak_mb"] = pm.mb
            rows.append(row)
            C.log(
                f"grasp {g} r={r:g}: |G|={row['G']} facets={row['facets']} "
                f"total {row['total_s']:.2f} s (hull {row['hull_s']:.2f}, qhull {row['qhull_s']:.2f},"
                f" regions {row['regions_s']:.2f})"
            )
    return rows


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Medians over the grasps, per radius."""
    out = []
    for r in sorted({row["r_mm"] for row in rows}):
        sel = [row for row in rows if row["r_mm"] == r and not row["error"]]
        refused = sum(1 for row in rows if row["r_mm"] == r and row["error"])
        s: dict[str, Any] = {"r_mm": r, "grasps": len(sel), "refused": refused}
        if not sel:
            continue
        for k in ("G", "wrenches", "facets", *PHASES, "total_s", "qhull_s"):
            s[k] = C.median(row[k] for row in sel)
        s["hull_over_qhull"] = s["hull_s"] / s["qhull_s"] if s["qhull_s"] > 0 else math.nan
        s["total_over_qhull"] = s["total_s"] / s["qhull_s"] if s["qhull_s"] > 0 else math.nan
        s["qhull_share"] = s["qhull_s"] / s["total_s"] if s["total_s"] > 0 else math.nan
        s["peak_mb"] = C.median(row["peak_mb"] for row in sel)
        out.append(s)
    return out


def power_law(rows: list[dict[str, Any]], key: str) -> float:
    """Least-squares exponent k of ``time ~ |G|^k`` over the runs (NaN when too few)."""
    rows = ok_rows(rows)
    x = np.array([row["G"] for row in rows], float)
    y = np.array([row[key] for row in rows], float)
    ok = (x > 0) & (y > 0)
    if ok.sum() < 2 or len(np.unique(x[ok])) < 2:
        return math.nan
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def ok_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The runs that the library did not refuse."""
    return [row for row in rows if not row["error"]]


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = ok_rows(rows)
    G = np.array([row["G"] for row in rows])
    order = np.argsort(G, kind="stable")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    styles = {
        "total_s": ("total", "k", "o"),
        "regions_s": ("regions (Alg. 1 growth)", "C0", "s"),
        "hull_s": ("hull (qhull + H-rep)", "C1", "^"),
        "qhull_s": ("qhull alone (floor)", "C3", "v"),
        "zones_s": ("zones", "C2", "x"),
        "prepare_s": ("prepare (cones, patches)", "C4", "+"),
    }
    for key, (label, color, marker) in styles.items():
        y = np.array([row[key] for row in rows])[order]
        ax.plot(G[order], y, marker, color=color, label=label, ms=4)
        med = summarise(rows)
        ax.plot([m["G"] for m in med], [m[key] for m in med], "-", color=color, lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("grasp size |G| (contact points)")
    ax.set_ylabel("time (s)")
    ax.set_title("Fig. 8: ICR time against |G| (built-in cup, 5 grasps)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report(rows: list[dict[str, Any]], command: str, out: Path) -> str:
    summary = summarise(rows)
    table = C.markdown_table(
        summary,
        [
            ("r_mm", "r mm", "g"),
            ("grasps", "grasps"),
            ("G", "\\|G\\|", ".0f"),
            ("wrenches", "wrenches", ".0f"),
            ("facets", "facets", ".0f"),
            ("prepare_s", "prepare s", ".3f"),
            ("hull_s", "hull s", ".3f"),
            ("zones_s", "zones s", ".3f"),
            ("regions_s", "regions s", ".3f"),
            ("total_s", "total s", ".3f"),
            ("qhull_s", "qhull floor s", ".3f"),
            ("hull_over_qhull", "hull / qhull", ".2f"),
            ("total_over_qhull", "total / qhull", ".2f"),
            ("peak_mb", "peak MiB", ".0f"),
        ],
    )
    k_total, k_hull = power_law(rows, "total_s"), power_law(rows, "hull_s")
    k_reg = power_law(rows, "regions_s")
    n_g = len({row["grasp"] for row in rows})
    refused = [row for row in rows if row["error"]]
    text = (
        f"Medians over the {n_g} grasps per radius (inclusion `{rows[0]['inclusion']}`, one run "
        f"each, or for runs under {SHORT_S * 1e3:g} ms the run with the median total of about "
        f"{SHORT_BUDGET_S:g} s of runs and the median of as many qhull runs; fingers in threads as by "
        f"default). Fitted exponents of time ~ \\|G\\|^k: total "
        f"{k_total:.2f}, hull {k_hull:.2f}, regions {k_reg:.2f}. Process max RSS "
        f"{C.max_rss_mb():.0f} MiB."
    )
    if refused:
        text += (
            f" {len(refused)} runs were refused by the library (left out of the medians): "
            + "; ".join(
                f"grasp {row['grasp']} at r = {row['r_mm']:g} mm ({row['error']})"
                for row in refused
            )
            + "."
        )
    C.write_markdown(
        out, NAME, "ICR time against grasp size (paper Fig. 8)", command,
        [table, text, f"![Fig. 8]({NAME}.png)"],
    )  # fmt: skip
    return table + "\n\n" + text


def main(argv: list[str] | None = None) -> int:
    ap = C.parser(NAME, __doc__)
    ap.add_argument("--radii", default=None, help="comma-separated patch radii, mm")
    ap.add_argument("--grasps", type=int, default=None, help="number of grasps (at most 5)")
    ap.add_argument("--inclusion", default="simple")
    ap.add_argument("--no-memory", action="store_true", help="skip the tracemalloc pass")
    a = ap.parse_args(argv)
    radii = [float(x) for x in a.radii.split(",")] if a.radii else None
    if radii is None:
        radii = [1.0, 3.0] if a.quick else [float(r) for r in range(1, 11)]
    n = a.grasps or (2 if a.quick else 5)
    if not 1 <= n <= len(SHIFTS):
        ap.error(f"--grasps must be 1..{len(SHIFTS)}")
    rows = run(radii, n, inclusion=a.inclusion, memory=not a.no_memory)
    out = Path(a.out)
    command = C.command_line(NAME, argv)
    C.write_rows(out, NAME, rows, {"command": command, **C.machine()})
    plot(rows, out / f"{NAME}.png")
    print(report(rows, command, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
