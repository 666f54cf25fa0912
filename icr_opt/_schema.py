"""The schema of a regions JSON document (``icr-opt regions --json``), checked field by field.

``icr-opt render`` reads such a document back; :func:`validate_regions_doc` refuses anything that
does not follow the schema with one :class:`~icr_opt.exceptions.InputError` naming the field's
path (``regions[2][5]``, ``parameters.scale``) and what is wrong with it. Keys the schema does not
know are allowed (newer writers may add some) but, like every value, may not nest deeper than
:data:`MAX_DEPTH`.

The schema, in short:

- ``object`` (required): a non-empty string, the mesh spec;
- ``centers`` (required): a non-empty list of vertex indices (integers >= 0; not booleans, not
  fractions);
- ``regions`` (required): one list of vertex indices per centre;
- ``parameters``: an object; where present ``scale`` > 0 finite, ``mu`` > 0, ``cone_edges`` an
  integer >= 3, ``patch_radius`` >= 0, ``alpha`` in (0, 1] or null, ``tws_radius`` > 0 or null,
  ``inclusion``/``solver``/``fallback_solver`` strings (``solver`` may be null),
  ``fix_normals``/``certify`` booleans, ``max_facets`` an integer >= 1 or null;
- ``conventions``, ``prototype``, ``gws``, ``task``, ``timings``, ``mesh``, ``family``: objects;
  ``patch_sizes``, ``zones``, ``region_sizes``, ``tested``: lists of integers >= 0 (one per
  centre); ``inclusion_stats``: a list of objects; ``warnings``: a list of strings.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .exceptions import InputError

__all__ = ["MAX_DEPTH", "validate_regions_doc", "json_type"]

#: No value of a regions document nests deeper than this (the schema itself needs 4).
MAX_DEPTH = 16

Check = Callable[[Any, str], None]


def json_type(x: Any) -> str:
    """The JSON name of a decoded value's type."""
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "a boolean"
    if isinstance(x, int):
        return "an integer"
    if isinstance(x, float):
        return "a number"
    if isinstance(x, str):
        return "a string"
    if isinstance(x, list):
        return "a list"
    if isinstance(x, dict):
        return "an object"
    return type(x).__name__


def _bad(path: str, want: str, x: Any) -> InputError:
    shown = repr(x) if isinstance(x, (bool, int, float, str)) and len(repr(x)) < 40 else ""
    got = f"{json_type(x)} {shown}".strip()
    return InputError(f"{path}: expected {want}, got {got}")


def index(x: Any, path: str) -> None:
    """A vertex index: an integer >= 0 (JSON booleans and fractional numbers are refused)."""
    if isinstance(x, bool) or not isinstance(x, int):
        raise _bad(path, "a vertex index (an integer >= 0)", x)
    if x < 0:
        raise InputError(f"{path}: a vertex index must be >= 0, got {x}")


def count(x: Any, path: str) -> None:
    if isinstance(x, bool) or not isinstance(x, int) or x < 0:
        raise _bad(path, "an integer >= 0", x)


def string(x: Any, path: str) -> None:
    if not isinstance(x, str):
        raise _bad(path, "a string", x)


def boolean(x: Any, path: str) -> None:
    if not isinstance(x, bool):
        raise _bad(path, "true or false", x)


def obj(x: Any, path: str) -> None:
    if not isinstance(x, dict):
        raise _bad(path, "an object", x)


def number(
    minimum: float | None = None,
    maximum: float | None = None,
    *,
    open_minimum: bool = False,
    nullable: bool = False,
) -> Check:
    """A finite number within the bounds (or null when ``nullable``)."""

    def check(x: Any, path: str) -> None:
        if x is None and nullable:
            return
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise _bad(path, "a number" + (" or null" if nullable else ""), x)
        v = float(x)
        if not math.isfinite(v):
            raise InputError(f"{path}: expected a finite number, got {x}")
        if minimum is not None and (v < minimum or (open_minimum and v == minimum)):
            raise InputError(
                f"{path}: must be {'>' if open_minimum else '>='} {minimum:g}, got {x}"
            )
        if maximum is not None and v > maximum:
            raise InputError(f"{path}: must be <= {maximum:g}, got {x}")

    return check


def integer(minimum: int, *, nullable: bool = False) -> Check:
    def check(x: Any, path: str) -> None:
        if x is None and nullable:
            return
        if isinstance(x, bool) or not isinstance(x, int):
            raise _bad(path, f"an integer >= {minimum}" + (" or null" if nullable else ""), x)
        if x < minimum:
            raise InputError(f"{path}: must be >= {minimum}, got {x}")

    return check


def nullable_string(x: Any, path: str) -> None:
    if x is not None and not isinstance(x, str):
        raise _bad(path, "a string or null", x)


def list_of(item: Check, *, non_empty: bool = False) -> Check:
    def check(x: Any, path: str) -> None:
        if not isinstance(x, list):
            raise _bad(path, "a list", x)
        if non_empty and not x:
            raise InputError(f"{path}: the list is empty")
        for i, v in enumerate(x):
            item(v, f"{path}[{i}]")

    return check


def fields(spec: dict[str, Check]) -> Check:
    """An object whose known keys follow ``spec`` (other keys are allowed)."""

    def check(x: Any, path: str) -> None:
        obj(x, path)
        for key, sub in spec.items():
            if key in x:
                sub(x[key], f"{path}.{key}")

    return check


def _depth(x: Any, path: str, level: int = 0) -> None:
    """Refuse values that nest deeper than :data:`MAX_DEPTH`, naming where."""
    if level > MAX_DEPTH:
        raise InputError(f"{path}: nested deeper than {MAX_DEPTH} levels")
    if isinstance(x, list):
        for i, v in enumerate(x):
            if isinstance(v, (list, dict)):
                _depth(v, f"{path}[{i}]", level + 1)
    elif isinstance(x, dict):
        for k, v in x.items():
            if isinstance(v, (list, dict)):
                _depth(v, f"{path}.{k}" if path else str(k), level + 1)


_PARAMETERS = fields(
    {
        "mu": number(0.0, open_minimum=True),
        "cone_edges": integer(3),
        "patch_radius": number(0.0),
        "alpha": number(0.0, 1.0, open_minimum=True, nullable=True),
        "tws_radius": number(0.0, open_minimum=True, nullable=True),
        "inclusion": string,
        "solver": nullable_string,
        "fallback_solver": nullable_string,
        "scale": number(0.0, 1e50, open_minimum=True),
        "fix_normals": boolean,
        "certify": boolean,
        "max_facets": integer(1, nullable=True),
    }
)

_TOP: dict[str, Check] = {
    "conventions": obj,
    "parameters": _PARAMETERS,
    "patch_sizes": list_of(count),
    "prototype": obj,
    "gws": obj,
    "task": obj,
    "zones": list_of(count),
    "region_sizes": list_of(count),
    "tested": list_of(count),
    "inclusion_stats": list_of(obj),
    "timings": obj,
    "mesh": obj,
    "warnings": list_of(string),
    "family": obj,
}


def validate_regions_doc(doc: Any, source: str = "regions JSON") -> dict[str, Any]:
    """Check a decoded regions document against the schema; return it unchanged.

    Raises
    ------
    InputError
        ``"<source>: <field path>: <what is wrong>"`` for the first field that does not follow
        the schema (see the module docstring).
    """
    try:
        if not isinstance(doc, dict):
            raise _bad("the document", "an object", doc)
        _depth(doc, "")
        for key in ("object", "centers", "regions"):
            if key not in doc:
                raise InputError(f"{key}: missing (a regions JSON has object, centers, regions)")
        if not isinstance(doc["object"], str) or not doc["object"].strip():
            raise _bad("object", "a mesh name (a non-empty string)", doc["object"])
        list_of(index, non_empty=True)(doc["centers"], "centers")
        list_of(list_of(index))(doc["regions"], "regions")
        if len(doc["regions"]) != len(doc["centers"]):
            raise InputError(
                f"regions: {len(doc['regions'])} regions for {len(doc['centers'])} centres "
                "(one region per centre)"
            )
        for key, check in _TOP.items():
            if key in doc:
                check(doc[key], key)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    return doc


def check_indices_fit(doc: dict[str, Any], n_vertices: int, source: str, mesh: str) -> None:
    """Every centre and region index must name a vertex of the mesh (``0 .. n - 1``)."""
    for key in ("centers", "regions"):
        rows = [doc[key]] if key == "centers" else doc[key]
        for i, row in enumerate(rows):
            for j, v in enumerate(row):
                if v >= n_vertices:
                    where = f"centers[{j}]" if key == "centers" else f"regions[{i}][{j}]"
                    raise InputError(
                        f"{source}: {where}: vertex {v} is out of range: the mesh {mesh} has "
                        f"{n_vertices} vertices (0..{n_vertices - 1})"
                    )
