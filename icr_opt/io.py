"""Atomic output: every file is written to a temporary file beside it, then renamed.

The mechanism (path checks, special files, signals, transactions) is :mod:`icr_opt._outputs`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["atomic_write", "write_json", "to_jsonable"]


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` and move the result onto ``path``; nothing half-written stays.

    A regular (or new) file is replaced by a rename; a device, FIFO or ``/proc/self/fd/N`` is
    written through (see :func:`icr_opt._outputs.atomic_write`). Raises
    :class:`~icr_opt.exceptions.OutputError` when ``path`` cannot be written.
    """
    from ._outputs import atomic_write as _write

    _write(path, write)


def to_jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if np.isfinite(v) else None
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def write_json(path: str | os.PathLike[str], doc: Any) -> None:
    """Write ``doc`` as indented JSON, atomically."""
    text = json.dumps(to_jsonable(doc), indent=2) + "\n"

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    atomic_write(path, write)
