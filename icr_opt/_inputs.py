"""Checks of what the library and the command line read: input files and library arguments.

- :func:`check_input_file`: a file to read must be a regular file (a FIFO or a device is refused
  as "not a regular file" rather than read forever or reported missing).
- :func:`as_surface`: what ``compute_regions`` and ``grasp_quality`` accept as the object.
- :func:`check_region_options`: the types and values of their options, before any work.
"""

from __future__ import annotations

import math
import numbers
import os
import stat
import sys
from collections.abc import Mapping
from typing import Any

from .exceptions import InputError

__all__ = ["check_input_file", "as_surface", "check_region_options", "check_solver_opts"]


def check_input_file(
    path: str, what: str = "file", error: type[Exception] = InputError
) -> os.stat_result:
    """Raise ``error`` unless ``path`` is an existing, readable regular file; return its stat."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except NotADirectoryError:
        raise error(f"{what} not found: {path} (a folder in the path is a file)") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {(exc.strerror or '').lower()}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{what} {path} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(st.st_mode)
            else "a device"
            if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
            else "a socket"
            if stat.S_ISSOCK(st.st_mode)
            else "a special file"
        )
        raise error(f"{what} {path} is not a regular file ({kind})")
    if not os.access(path, os.R_OK):
        raise error(f"cannot read {what} {path}: permission denied")
    return st


def as_surface(surface: Any, what: str = "surface") -> Any:
    """A :class:`~icr_opt.surface.Surface` from a Surface, a ``trimesh.Trimesh`` or a mesh path
    (the last two with the default ``paper`` conventions); anything else is an InputError
    naming its type."""
    from .surface import Surface

    if isinstance(surface, Surface):
        return surface
    if isinstance(surface, (str, os.PathLike)):
        from .datasets import load_surface

        return load_surface(os.fspath(surface))  # type: ignore[arg-type]
    kind = type(surface)
    trimesh = sys.modules.get("trimesh")  # a trimesh object means trimesh is imported
    if trimesh is not None and isinstance(surface, trimesh.Trimesh):
        return Surface.from_mesh(surface)
    if kind.__module__.split(".")[0] == "trimesh":
        raise InputError(
            f"{what} must be a Surface, a trimesh.Trimesh or a mesh path, not a "
            f"trimesh {kind.__name__} (for a Scene: scene.to_geometry() or trimesh.load(..., "
            "force='mesh'))"
        )
    raise InputError(
        f"{what} must be a Surface, a trimesh.Trimesh or a mesh path, not "
        f"{'None' if surface is None else kind.__name__}"
    )


def check_solver_opts(solver_opts: Any) -> dict[str, Any]:
    """``solver_opts``: None or a dict with string keys; ``time_limit`` positive seconds."""
    if solver_opts is None:
        return {}
    if not isinstance(solver_opts, Mapping):
        raise InputError(
            f"solver_opts must be a dict of solver options, not {type(solver_opts).__name__} "
            f"{solver_opts!r}"[:200]
        )
    for key in solver_opts:
        if not isinstance(key, str):
            raise InputError(f"solver_opts keys must be option names (strings), not {key!r}")
    if "time_limit" in solver_opts:
        t = solver_opts["time_limit"]
        if t is not None and (
            isinstance(t, bool)
            or not isinstance(t, numbers.Real)
            or math.isnan(float(t))
            or float(t) <= 0
        ):
            raise InputError(
                f"solver_opts['time_limit'] must be a positive number of seconds (or None), "
                f"not {t!r}"
            )
    return dict(solver_opts)


def _name_or_none(name: str, value: Any) -> None:
    if value is not None and not isinstance(value, str):
        raise InputError(f"{name} must be a string or None, not {type(value).__name__} {value!r}")


def _flag(name: str, value: Any, nullable: bool = False) -> None:
    if value is None and nullable:
        return
    if not isinstance(value, (bool,)) and not (
        isinstance(value, numbers.Integral) and value in (0, 1)
    ):
        raise InputError(f"{name} must be True or False, not {value!r}")


def check_region_options(
    *,
    alpha: Any = None,
    tws_radius: Any = None,
    task: Any = None,
    inclusion: Any = "simple",
    solver: Any = None,
    solver_opts: Any = None,
    fallback_solver: Any = None,
    soft_mu: Any = None,
    parallel: Any = None,
    progress: Any = None,
    object_name: Any = None,
    max_facets: Any = None,
    certify: Any = True,
) -> dict[str, Any]:
    """The options of :func:`icr_opt.regions.compute_regions` (and those of ``grasp_quality``
    it shares), checked up front; returns ``solver_opts`` as a dict."""
    from ._validate import real
    from .guard import check_max_facets
    from .task import BallTask, GravityTask, PolytopeTask

    if alpha is not None and tws_radius is not None:
        raise InputError(
            f"give alpha or tws_radius, not both (alpha={alpha!r}, tws_radius={tws_radius!r})"
        )
    if alpha is not None:
        real("alpha", alpha, minimum=0.0, maximum=1.0, open_minimum=True)
    if tws_radius is not None:
        real("tws_radius", tws_radius, minimum=0.0, open_minimum=True)
    if task is not None and not isinstance(task, (BallTask, PolytopeTask, GravityTask)):
        raise InputError(
            f"task must be a BallTask, PolytopeTask or GravityTask (icr_opt.task), not "
            f"{type(task).__name__} {task!r}"[:200]
        )
    if not isinstance(inclusion, str):
        raise InputError(f"inclusion must be a string, not {type(inclusion).__name__}")
    _name_or_none("solver", solver)
    _name_or_none("fallback_solver", fallback_solver)
    _name_or_none("object_name", object_name)
    if soft_mu is not None:
        real("soft_mu", soft_mu, minimum=0.0)
    _flag("parallel", parallel, nullable=True)
    _flag("certify", certify)
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be a callable or None, not {type(progress).__name__}")
    check_max_facets(max_facets)
    return check_solver_opts(solver_opts)
