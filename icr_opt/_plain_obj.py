"""A plain OBJ file read without trimesh, for the start-up of a command-line run.

A *plain* OBJ holds nothing but comment and blank lines, ``v x y z``, ``vn x y z`` and triangles
``f a b c`` (or ``f a//a b//b c//c``, each corner's normal the vertex's own), every vertex used
by a face. On such a file trimesh's loader (``trimesh.load(path, process=False, force="mesh")``,
then :func:`icr_opt.surface.load_mesh`'s file-order and file-normal rules) keeps the file's
vertices, faces and normals as they are, so reading them directly gives the same arrays.
Anything else (texture coordinates, groups, objects, materials, polygons, negative or missing
indices, unused vertices, CR line ends, continuation lines, odd tokens) is not plain: the
caller loads it through trimesh. ``tests/test_plain_obj.py`` holds the two readings equal.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PlainObj", "read_plain_obj"]

#: The mesh file size read this way; a larger one goes through trimesh (its faster parser).
_MAX_BYTES = 64 << 20

#: Byte strings that trimesh's OBJ reader rewrites before parsing, or splits the faces on,
#: wherever they stand (a comment included).
_NOT_PLAIN = (b"\r", b"\\", b"\t", b"+e", b"-e", b"mtllib", b"usemtl")


@dataclass(frozen=True)
class PlainObj:
    """A plain OBJ file's arrays in file order.

    vertices : (n, 3) float64
    faces : (m, 3) int64, 0-based
    normals : (n, 3) float64 or None (the ``vn`` lines, one per vertex)
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None


#: The rest of each ``v``, ``vn`` and ``f`` line (searched in the file after a newline).
_V = re.compile(rb"\nv ([^\n]*)")
_VN = re.compile(rb"\nvn ([^\n]*)")
_F = re.compile(rb"\nf ([^\n]*)")
#: Blocks of lines (each ended by a newline) with three tokens: coordinates, vertex indices,
#: or ``a//a`` corners.
_THREE = re.compile(rb"(?: *[^ \n]+ +[^ \n]+ +[^ \n]+ *\n)*")
_THREE_INDICES = re.compile(rb"(?: *[0-9]+ +[0-9]+ +[0-9]+ *\n)*")
_THREE_CORNERS = re.compile(rb"(?: *([0-9]+)//\1 +([0-9]+)//\2 +([0-9]+)//\3 *\n)*")


def _three(pattern: re.Pattern[bytes], lines: list[bytes]) -> bool:
    return pattern.fullmatch(b"\n".join(lines) + b"\n") is not None


def _numbers(lines: list[bytes], dtype: type, per_line: int, slashed: bool = False) -> Any:
    """The numbers of ``lines`` as trimesh's OBJ reader parses them (``np.fromstring`` of the
    lines joined by spaces, ``//`` read as a space where ``slashed``), ``(len(lines),
    per_line)``; None if some token is no number."""
    text = b" ".join(lines)
    if slashed:
        text = text.replace(b"//", b" ")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a bad token: older numpy warns and stops there
            flat: np.ndarray = np.fromstring(text.decode("ascii"), sep=" ", dtype=dtype)
    except ValueError:
        return None
    if flat.size != per_line * len(lines):
        return None
    return flat.reshape(len(lines), per_line)


def read_plain_obj(path: str | os.PathLike[str]) -> PlainObj | None:
    """The arrays of a plain OBJ file (see the module docstring), or None when it is not one
    (or cannot be read here); None asks the caller for trimesh's reading."""
    try:
        if os.path.getsize(path) > _MAX_BYTES:
            return None
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError:
        return None
    # what trimesh rewrites, or splits the faces on, even inside a comment: left to it
    if not data.isascii() or any(s in data for s in _NOT_PLAIN):
        return None
    lines = data.split(b"\n")
    text = b"\n" + data
    v, vn, f = _V.findall(text), _VN.findall(text), _F.findall(text)
    comments = text.count(b"\n#")
    if len(v) + len(vn) + len(f) + comments + lines.count(b"") != len(lines):
        return None  # some other line (or one of blanks)
    if not v or not f or not _three(_THREE, v) or (vn and not _three(_THREE, vn)):
        return None
    slashed = bool(vn)  # with normals, every corner ``a//a``; without, plain indices
    if not _three(_THREE_CORNERS if slashed else _THREE_INDICES, f):
        return None
    V = _numbers(v, np.float64, 3)
    if V is None or not np.isfinite(V).all():
        return None
    if slashed:
        refs = _numbers(f, np.int64, 6, slashed=True)
        F = None if refs is None else refs[:, ::2] - 1
    else:
        refs = _numbers(f, np.int64, 3)
        F = None if refs is None else refs - 1
    n = len(V)
    if F is None or F.min() < 0 or F.max() >= n:
        return None
    used = np.zeros(n, dtype=bool)
    used[F.ravel()] = True
    if not used.all():
        return None
    N = None
    if vn:
        N = _numbers(vn, np.float64, 3)
        if N is None or len(N) != n:
            return None
    return PlainObj(V, np.ascontiguousarray(F), N)
