"""The icrcpp profile on every reference vector: exact agreement and time per case.

Each vector of ``vectors.json`` (``$ICR_REFERENCE_DATA``, else ``tests/data/icrcpp``) is run
with ``compute_regions`` on its model loaded with ``--conventions icrcpp``, and its regions are
compared with the reference as vertex sets, finger by finger.

    python -m benchmarks.reference                 # every vector
    python -m benchmarks.reference --quick         # the point-contact vectors of the sphere
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmarks import _common as C

NAME = "reference"


def run(vectors: list[dict[str, Any]], data: Path, repeats: int) -> list[dict[str, Any]]:
    from icr_opt.regions import compute_regions
    from icr_opt.surface import Surface

    C.warm_up()
    surfaces: dict[str, Any] = {}
    rows = []
    for i, v in enumerate(vectors):
        model = v["model"]
        if model not in surfaces:
            surfaces[model], t_load = C.timed(Surface.load, data / f"{model}.obj", "icrcpp")
        surf = surfaces[model]
        kw = dict(mu=v["mu"], cone_edges=v["cone_edges"], patch_radius=v["patch_radius"],
                  tws_radius=v["tws_radius"], inclusion=v["inclusion"])  # fmt: skip
        res, best = C.best_of(repeats, compute_regions, surf, v["centers"], **kw)
        got = [[int(x) for x in r] for r in res.regions]
        want = [list(r) for r in v["regions"]]
        same = [g == w for g, w in zip(got, want, strict=True)]
        rows.append(dict(
            case=i, model=model, vertices=surf.n_vertices, patch_radius=v["patch_radius"],
            inclusion=v["inclusion"], source=v.get("source", ""), fingers=len(want),
            reference_sizes=" ".join(str(len(w)) for w in want),
            sizes=" ".join(str(len(g)) for g in got),
            fingers_equal=sum(same), exact=all(same),
            missing=sum(len(set(w) - set(g)) for g, w in zip(got, want, strict=True)),
            extra=sum(len(set(g) - set(w)) for g, w in zip(got, want, strict=True)),
            G=len(res.prototype.grasp), facets=res.prototype.gws.n_facets,
            lps=sum(s.solved for s in res.stats),
            **{k: res.timings[k] for k in ("prepare_s", "hull_s", "zones_s", "regions_s")},
            total_s=best,
        ))  # fmt: skip
        C.log(
            f"{model:10} r={v['patch_radius']:<6g} {v['inclusion']:7} exact={all(same)} {best:.2f} s"
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = C.parser(NAME, __doc__)
    ap.add_argument("--repeats", type=int, default=1, help="best of this many runs per case")
    a = ap.parse_args(argv)
    data = C.reference_data()
    vectors = json.loads((data / "vectors.json").read_text())["vectors"]
    if a.quick:
        vectors = [v for v in vectors if v["model"] == "sphere" and v["patch_radius"] == 0]
    rows = run(vectors, data, a.repeats)
    out = Path(a.out)
    command = C.command_line(NAME, argv)
    C.write_rows(out, NAME, rows, {"command": command, "data": str(data), **C.machine()})
    md = C.markdown_table(rows, [
        ("model", "model"), ("vertices", "vertices"), ("patch_radius", "r"),
        ("inclusion", "inclusion"), ("reference_sizes", "reference sizes"), ("sizes", "sizes"),
        ("exact", "exact match"), ("G", "\\|G\\|"), ("facets", "facets"), ("lps", "LPs"),
        ("hull_s", "hull s", ".2f"), ("regions_s", "regions s", ".2f"), ("total_s", "total s", ".2f"),
    ])  # fmt: skip
    n_exact = sum(r["exact"] for r in rows)
    note = (
        f"{n_exact} of {len(rows)} cases reproduce the reference exactly (every finger's vertex "
        f"set), total {sum(r['total_s'] for r in rows):.1f} s"
        + (f" (best of {a.repeats} per case)" if a.repeats > 1 else "")
        + "."
    )
    C.write_markdown(out, NAME, "icrcpp reference vectors", command, [md, note])
    print(md + "\n\n" + note)
    return 0 if n_exact == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
