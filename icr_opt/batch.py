"""Many prototype grasps at once, on a process pool or a Dask cluster.

Each job is one prototype grasp: a surface spec (a mesh path, ``builtin:NAME`` or ``ycb:NAME``,
read by :func:`icr_opt.datasets.load_surface`), its centre points and the keyword arguments of
:func:`icr_opt.regions.compute_regions`. :func:`compute_many` returns one :class:`JobResult`
per job, in the order the jobs were given; :func:`iter_results` yields them as they finish.
Where they run is an executor (:mod:`icr_opt.executors`): this process, the local process pool
(the default), any :class:`concurrent.futures.Executor`, or a ``distributed.Client``.

- Workers receive jobs, never meshes: each worker loads a surface the first time a job needs
  it and keeps it (the :data:`SURFACE_CACHE` most recently used), so a worker loads each mesh
  once when the jobs come object by object.
- Inside a worker the fingers grow serially (``parallel=False`` unless a job says otherwise), so
  ``N`` workers use ``N`` cores.
- A job's document is the ``icr-opt regions --json`` one: :meth:`icr_opt.regions.Regions.to_json`
  with the command's own keys (``mesh``, ``warnings``, ``parameters.scale``, ``family`` when the
  job asks ``verify``).
- Centres must be vertex indices: a fractional, boolean or out-of-range centre is that job's
  :class:`~icr_opt.exceptions.InputError`, never rounded.
- Instead of centres a job may choose its prototype as ``icr-opt regions`` does
  (:data:`PROTOTYPE_KEYS`): ``points`` (3-D points, each snapped to its nearest vertex),
  ``near`` (fingertip hints refined within ``window`` for a large ``d_I``) or
  ``prototype="auto"`` (a search of the whole surface for ``fingers`` fingers, seed 0), all by
  :mod:`icr_opt.synthesis` in the worker (one search for the jobs that share it); the document
  then has a ``prototype_search`` key.
- ``errors="return"`` turns every failure of a job into a result with its error, whatever the
  exception, and a job whose worker died more than ``retries`` times into a
  :class:`~icr_opt.exceptions.WorkerLost` result.
- A script that uses the local pool needs the usual ``if __name__ == "__main__":`` guard, as
  for any spawn/forkserver pool.

Example
-------
>>> from icr_opt.batch import Job, compute_many                             # doctest: +SKIP
>>> jobs = [Job("builtin:cup", c, {"patch_radius": 2.0}) for c in centre_sets]  # doctest: +SKIP
>>> results = compute_many(jobs, processes=2, alpha=0.5)                    # doctest: +SKIP
>>> [r.sizes for r in results]                                              # doctest: +SKIP
"""

from __future__ import annotations

import numbers
import os
import socket
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .surface import Surface

__all__ = ["Job", "JobResult", "compute_many", "iter_results", "run_job"]

#: Keyword arguments of :func:`icr_opt.regions.compute_regions` a job may set.
JOB_PARAMETERS = frozenset(
    {
        "mu",
        "cone_edges",
        "patch_radius",
        "alpha",
        "tws_radius",
        "task",
        "inclusion",
        "solver",
        "solver_opts",
        "soft_mu",
        "parallel",
        "fallback_solver",
        "certify",
        "max_facets",
    }
)
#: Job keys that build the task from the object, as ``icr-opt regions --task-gravity`` does
#: (a ``task`` that is a path is read as ``--task FILE`` is).
TASK_KEYS = frozenset({"task_gravity", "task_disturbance", "grip_force"})
#: Job keys that act after the regions: sample and certify ``verify`` family members.
FAMILY_PARAMETERS = frozenset({"verify", "seed"})
#: Job keys of the checks before the work, as ``icr-opt regions --force``: ``force`` runs a job
#: whose ``patch_radius`` or ``window`` is larger than the object, or whose hull is estimated
#: beyond the worker's available memory (:func:`_preflight`).
CHECK_PARAMETERS = frozenset({"force"})
#: Convention choices that override the profile's (as ``icr-opt regions --origin`` etc.).
SURFACE_OPTIONS = frozenset(
    {"origin", "normals", "patch_metric", "center_wrench", "shared_zones", "fix_normals"}
)
#: Job keys that choose the prototype instead of ``centers`` (``icr-opt regions --points``,
#: ``--near`` / ``--window``, ``--prototype auto`` / ``--fingers``).
PROTOTYPE_KEYS = frozenset({"points", "near", "window", "prototype", "fingers"})
#: Job keys that choose the surface rather than a compute_regions argument.
SURFACE_KEYS = frozenset({"surface", "centers", "conventions", "scale", "name"}) | SURFACE_OPTIONS

#: Surfaces a worker keeps loaded (least recently used dropped first).
SURFACE_CACHE = 16

ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True)
class Job:
    """One prototype grasp to compute.

    Attributes
    ----------
    surface : str
        Mesh path, ``builtin:NAME`` or ``ycb:NAME`` (see :mod:`icr_opt.datasets`).
    centers : tuple
        Prototype centre points, vertex indices (checked by the worker, never rounded).
    params : dict
        Keyword arguments of :func:`icr_opt.regions.compute_regions` (:data:`JOB_PARAMETERS`),
        and ``verify``, ``seed`` (:data:`FAMILY_PARAMETERS`).
    conventions : str
        Profile name (``"paper"`` or ``"icrcpp"``).
    scale : float
        Mesh scale factor.
    name : str, optional
        A label kept in the result (default: the surface spec).
    options : dict
        Overrides of the profile (:data:`SURFACE_OPTIONS`: ``origin``, ``normals``,
        ``patch_metric``, ``center_wrench``, ``shared_zones``) and ``fix_normals``.
    choose : dict
        How the worker chooses the prototype when ``centers`` is empty
        (:data:`PROTOTYPE_KEYS`: ``points``; ``near`` and ``window``; ``prototype`` and
        ``fingers``).
    """

    surface: str
    centers: tuple[Any, ...]
    params: Mapping[str, Any] = field(default_factory=dict)
    conventions: str = "paper"
    scale: float = 1.0
    name: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    choose: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, spec: Job | Mapping[str, Any], common: Mapping[str, Any] | None = None) -> Job:
        """A Job from a Job or a mapping (``surface``, ``centers`` and parameters), with
        ``common`` parameters under the job's own.

        Only the shape is checked here; values (a centre, ``mu``) are checked by the job.

        Raises
        ------
        InputError
            On a missing surface or centres, centres that are not a list, or an unknown
            parameter.
        """
        common = dict(common or {})
        if isinstance(spec, Job):
            fields = {
                "surface": spec.surface,
                "centers": spec.centers,
                "conventions": spec.conventions,
                "scale": spec.scale,
                "name": spec.name,
                **dict(spec.options),
                **dict(spec.choose),
                **dict(spec.params),
            }
        elif isinstance(spec, Mapping):
            fields = dict(spec)
            fields.update(fields.pop("params", None) or {})
        else:
            raise InputError(f"a job must be a Job or a mapping, not {type(spec).__name__}")
        surf_keys = {k: common.pop(k) for k in list(common) if k in SURFACE_KEYS - {"centers"}}
        for k, v in surf_keys.items():
            fields.setdefault(k, v)
        choose = {k: fields.pop(k) for k in list(fields) if k in PROTOTYPE_KEYS}
        if "centers" not in fields and choose:
            fields["centers"] = ()
        if "surface" not in fields or "centers" not in fields:
            raise InputError(
                "a job needs a 'surface' (path or builtin:NAME) and 'centers' (or 'points', "
                "'near' or 'prototype')"
            )
        surface = fields.pop("surface")
        if not isinstance(surface, (str, os.PathLike)):
            raise InputError(f"a job's surface must be a path or spec string, not {surface!r}")
        centers = fields.pop("centers")
        if isinstance(centers, (str, bytes, Mapping)) or not isinstance(centers, Iterable):
            raise InputError(f"a job's centers must be a list of vertex indices, not {centers!r}")
        centers = tuple(centers)
        conventions = fields.pop("conventions", "paper")
        scale = fields.pop("scale", 1.0)
        name = fields.pop("name", None)
        options = {k: fields.pop(k) for k in list(fields) if k in SURFACE_OPTIONS}
        if {"alpha", "tws_radius", "task", *TASK_KEYS} & set(fields):  # the job's own TWS wins
            common = {k: v for k, v in common.items() if k not in ("alpha", "tws_radius")}
        params = {**common, **fields}
        known = JOB_PARAMETERS | FAMILY_PARAMETERS | TASK_KEYS | CHECK_PARAMETERS
        unknown = sorted(set(params) - known)
        if unknown:
            allowed = sorted(known | SURFACE_KEYS)
            raise InputError(f"unknown job parameter(s) {unknown}; use {allowed}")
        return cls(os.fspath(surface), centers, params, conventions, scale, name, options, choose)

    @property
    def surface_key(self) -> tuple[Any, ...]:
        """What identifies the loaded surface in a worker's cache."""
        opts = tuple(sorted((k, _hashable(v)) for k, v in self.options.items()))
        return (self.surface, self.conventions, self.scale, opts)


def _hashable(v: Any) -> Any:
    try:
        hash(v)
    except TypeError:
        return repr(v.tolist() if hasattr(v, "tolist") else v)
    return v


@dataclass
class JobResult:
    """The outcome of one job.

    Attributes
    ----------
    index : int
        Position of the job in the input.
    job : Job
    regions : list of (n_f,) int arrays, or None on error
    document : dict or None
        The ``icr-opt regions --json`` document of the result.
    error : str or None
        ``"ErrorType: message"`` when the job failed and ``errors="return"``.
    seconds : float
        Wall-clock time of the job inside its worker.
    cpu_seconds : float
        CPU time of the worker process during the job (``time.process_time``).
    attempts : int
        Times the job was started (more than 1 when a worker died under it).
    worker : str
        ``host:pid`` of the process that ran it (empty when none finished it).
    """

    index: int
    job: Job
    regions: list[np.ndarray] | None
    document: dict[str, Any] | None
    error: str | None
    seconds: float
    cpu_seconds: float = 0.0
    attempts: int = 1
    worker: str = ""

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def error_type(self) -> str | None:
        """The class name of the error (``"NotForceClosure"``, ``"WorkerLost"``, ...)."""
        return None if self.error is None else self.error.split(":", 1)[0]

    @property
    def sizes(self) -> list[int]:
        return [] if self.regions is None else [len(r) for r in self.regions]


def failed(index: int, job: Job, exc: BaseException | str, attempts: int = 1) -> JobResult:
    """A result that records ``exc`` as the job's error."""
    why = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
    return JobResult(index, job, None, None, " ".join(why.split()), 0.0, 0.0, attempts)


# -- the worker side ---------------------------------------------------------------------------

_SURFACES: OrderedDict[tuple[Any, ...], Surface] = OrderedDict()
#: Prototype searches a worker has done, by surface, choice and contact model (the search is
#: deterministic, so the jobs of a grid over radii or tests share one), most recent last.
_SEARCHES: OrderedDict[tuple[Any, ...], Any] = OrderedDict()


def _surface(job: Job) -> Surface:
    key = job.surface_key
    surf = _SURFACES.get(key)
    if surf is not None:
        _SURFACES.move_to_end(key)
        return surf
    from .conventions import Conventions
    from .datasets import load_surface

    opts = dict(job.options)
    fix_normals = opts.pop("fix_normals", False)
    if not isinstance(fix_normals, bool):
        raise InputError(f"fix_normals must be true or false, not {fix_normals!r}")
    if not isinstance(job.conventions, str):
        raise InputError(f"conventions must be a profile name, not {job.conventions!r}")
    if isinstance(opts.get("origin"), list):
        opts["origin"] = tuple(opts["origin"])
    from ._validate import real

    scale = real("scale", job.scale, minimum=0.0, open_minimum=True)
    conv = Conventions.from_profile(job.conventions, **opts)
    surf = load_surface(job.surface, conv, scale=scale, fix_normals=fix_normals)
    _SURFACES[key] = surf
    while len(_SURFACES) > SURFACE_CACHE:
        _SURFACES.popitem(last=False)
    return surf


def check_centers(values: Sequence[Any]) -> list[int]:
    """The job's centres as ints: an integer (or a float with no fractional part) each.

    Raises
    ------
    InputError
        On a boolean, a fraction, a non-number or an empty list; nothing is rounded.
    """
    if len(values) == 0:
        raise InputError("centers is empty: give one vertex index per finger")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise InputError(f"centre {v!r} is not a vertex index")
        if not isinstance(v, numbers.Integral):
            x = float(v)
            if not x.is_integer():
                raise InputError(f"centre {v!r} is not an integer vertex index (never rounded)")
            v = int(x)
        out.append(int(v))
    return out


def _points(v: Any, what: str) -> np.ndarray:
    """A job's ``points`` or ``near``: ``[[x, y, z], ...]`` or the CLI's ``"x,y,z;..."``."""
    import numpy as np

    from .synthesis import parse_points

    if isinstance(v, str):
        return parse_points(v, what)
    try:
        P = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        P = np.empty((0, 0))
    if P.ndim != 2 or P.shape[0] == 0 or P.shape[1] != 3 or not np.all(np.isfinite(P)):
        raise InputError(f"{what} must be a list of finite points [x, y, z], not {v!r}")
    return P


def _chosen_centres(surf: Surface, job: Job) -> tuple[list[int], dict[str, Any]]:
    """The prototype a job chooses by ``points``, ``near`` or ``prototype="auto"`` (as
    ``icr-opt regions`` does), and what was done, for the document's ``prototype_search``."""
    from .synthesis import prototype, snap_distinct

    c = dict(job.choose)
    ways = [k for k in ("points", "near", "prototype") if c.get(k) is not None]
    if job.centers:
        ways.insert(0, "centers")
    if len(ways) != 1:
        raise InputError(
            "give a job's prototype one way: centers, points, near or prototype"
            + (f", not {' and '.join(ways)}" if ways else "")
        )
    if c.get("fingers") is not None and ways != ["prototype"]:
        raise InputError("fingers goes with prototype: auto")
    if c.get("window") is not None and ways != ["near"]:
        raise InputError("window goes with near")
    if ways == ["points"]:
        P = _points(c["points"], "points")
        idx, dist = snap_distinct(surf, P, "points")
        info = {"method": "points", "points": P.tolist(), "snapped": idx.tolist(),
                "snap_distances": dist.tolist()}  # fmt: skip
        return [int(i) for i in idx], info
    cw = job.options.get("center_wrench")
    kw: dict[str, Any] = {
        "mu": job.params.get("mu", 1.0), "cone_edges": job.params.get("cone_edges", 8),
        "soft_mu": job.params.get("soft_mu"), "center_wrench": None if cw is None else bool(cw),
    }  # fmt: skip
    if ways == ["prototype"] and c["prototype"] != "auto":
        raise InputError(f"prototype must be 'auto', not {c['prototype']!r}")
    key = (job.surface_key, _hashable(sorted((k, _hashable(v)) for k, v in c.items())),
           _hashable(sorted(kw.items())))  # fmt: skip
    window = c.get("window")
    if ways == ["near"] and isinstance(window, numbers.Real):  # regions' refusal, before the search
        from ._safety import check_radius

        force = bool(job.params.get("force"))
        check_radius(surf, float(window), "window", force=force, style="job")
    g = _SEARCHES.get(key)
    if g is None:
        if ways == ["near"]:
            g = prototype(surf, near=_points(c["near"], "near"), window=c.get("window"), **kw)
        else:
            g = prototype(surf, fingers=c.get("fingers"), **kw)
        _SEARCHES[key] = g
        while len(_SEARCHES) > 4 * SURFACE_CACHE:
            _SEARCHES.popitem(last=False)
    _SEARCHES.move_to_end(key)
    return [int(i) for i in g.centers], g.as_dict()


def _task_of(surf: Surface, params: dict[str, Any]) -> dict[str, Any] | None:
    """Replace a job's task fields in ``params`` by the task they give (a file's path or the
    object's weight, as ``icr-opt regions`` builds them); what was built, for the document."""
    import argparse

    spec = {k: params.pop(k) for k in TASK_KEYS if k in params}
    path = params.get("task")
    if not spec and not isinstance(path, (str, os.PathLike)):
        return None
    from ._cli_object import build_task

    def text(v: Any) -> Any:
        return ",".join(str(x) for x in v) if isinstance(v, (list, tuple)) else v

    a = argparse.Namespace(
        task=os.fspath(path) if isinstance(path, (str, os.PathLike)) else None,
        task_gravity=text(spec.get("task_gravity")),
        task_disturbance=text(spec.get("task_disturbance")),
        grip_force=spec.get("grip_force"),
        alpha=params.get("alpha"), tws_radius=params.get("tws_radius"),
    )  # fmt: skip
    params["task"] = build_task(a, surf)
    return a.task_info


def _preflight(
    surf: Surface, centres: Sequence[int], params: Mapping[str, Any], force: bool
) -> None:
    """The memory check ``icr-opt regions`` makes before the work (:mod:`icr_opt._safety`): a
    grasp whose hull is estimated beyond this worker's available memory fails the job before
    qhull takes the memory; ``force`` (or a ``max_facets`` of the job's own) lets it run. The
    radius checks come first, before any prototype search (:func:`_compute`)."""
    from ._safety import check_hull_memory
    from .contact import ContactModel

    r = float(params.get("patch_radius", 0.0) or 0.0)
    model = ContactModel(
        params.get("mu", 1.0), params.get("cone_edges", 8), surf.conventions.center_wrench,
        params.get("soft_mu"),
    )  # fmt: skip
    check_hull_memory(
        surf, centres, patch_radius=r, n_wrenches=model.n_wrenches,
        max_facets=params.get("max_facets"), force=force, style="job",
    )  # fmt: skip


def _compute(job: Job) -> tuple[list[np.ndarray], dict[str, Any]]:
    import warnings

    from .regions import compute_regions

    params = dict(job.params)
    verify = params.pop("verify", 0) or 0
    seed = params.pop("seed", 0)
    force = bool(params.pop("force", False))
    params.setdefault("parallel", False)
    from . import _threads
    from ._safety import check_radius

    with _threads.unpinned():  # one worker of many: no CPU of its own to bind to
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            surf = _surface(job)
            r = params.get("patch_radius", 0.0)
            if isinstance(r, numbers.Real) and float(r) > 0:  # before any search, as regions does
                check_radius(surf, float(r), "patch_radius", force=force, style="job")
            task = _task_of(surf, params)
            search = None
            if job.choose:
                centres, search = _chosen_centres(surf, job)
            else:
                centres = check_centers(job.centers)
            surf.check_indices(centres)
            _preflight(surf, centres, params, force)
            res = compute_regions(surf, centres, object_name=job.name or job.surface, **params)
            doc = res.to_json()
            if search is not None:
                doc["prototype_search"] = search
            if task is not None:
                doc["parameters"]["task"] = task
            if verify:
                doc["family"] = res.verify_family(int(verify), seed=seed).as_dict()
    doc["parameters"]["scale"] = float(job.scale)
    doc["parameters"]["fix_normals"] = bool(job.options.get("fix_normals", False))
    doc["parameters"]["max_facets"] = params.get("max_facets")
    doc["parameters"]["force"] = force
    doc["mesh"] = dict(getattr(surf, "diagnostics", {}))
    doc["warnings"] = list(dict.fromkeys(" ".join(str(w.message).split()) for w in caught))
    return res.regions, doc


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_job(index: int, job: Job, errors: str = "raise") -> JobResult:
    """Compute one job in this process (what a worker runs); surfaces are cached.

    With ``errors="return"`` any exception of the job (an :class:`~icr_opt.ICRError` or not)
    becomes the result's ``error``; with ``"raise"`` it propagates.
    """
    t, c = time.perf_counter(), time.process_time()
    try:
        regions, doc = _compute(job)
    except Exception as exc:
        if errors == "raise":
            raise
        res = failed(index, job, exc)
        res.seconds, res.cpu_seconds = time.perf_counter() - t, time.process_time() - c
        res.worker = _worker_name()
        return res
    return JobResult(
        index, job, regions, doc, None, time.perf_counter() - t, time.process_time() - c,
        worker=_worker_name(),
    )  # fmt: skip


# -- the caller side ---------------------------------------------------------------------------


class _Progress:
    def __init__(self, total: int, progress: bool | ProgressCallback) -> None:
        self.total = total
        self.done = 0
        self.callback: ProgressCallback | None = progress if callable(progress) else None
        self.bar: Any = None
        if progress is True and sys.stderr is not None and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="grasps", unit="grasp", file=sys.stderr)

    def step(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        if self.callback is not None:
            self.callback(self.done, self.total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_errors(errors: str) -> None:
    if errors not in ("raise", "return"):
        raise InputError(f"errors must be 'raise' or 'return', not {errors!r}")


def iter_results(
    jobs: Iterable[Job | Mapping[str, Any]],
    executor: Any = None,
    *,
    processes: int | None = None,
    errors: str = "raise",
    retries: int = 2,
    **common: Any,
) -> Generator[JobResult, None, None]:
    """Yield each job's :class:`JobResult` as it finishes (any order; ``index`` says which).

    ``executor`` and ``processes`` choose where the jobs run (see :func:`compute_many`). Closing
    the iterator early (or an exception while it runs) cancels the jobs not yet finished and,
    for the local pool, stops its workers.
    """
    from .executors import runner_for

    _check_errors(errors)
    specs = [Job.of(j, common) for j in jobs]
    runner = runner_for(executor, processes, len(specs), retries)
    return runner.run(list(enumerate(specs)), errors)


def compute_many(
    jobs: Iterable[Job | Mapping[str, Any]],
    processes: int | None = None,
    progress: bool | ProgressCallback = True,
    *,
    executor: Any = None,
    errors: str = "raise",
    retries: int = 2,
    **common: Any,
) -> list[JobResult]:
    """Compute the regions of many prototype grasps, on a process pool or a cluster.

    Parameters
    ----------
    jobs : iterable of Job or mapping
        Each a :class:`Job`, or a mapping with ``surface``, ``centers`` and optionally
        ``conventions``, ``scale``, ``name``, :data:`SURFACE_OPTIONS`, ``verify``, ``seed``
        and :func:`icr_opt.regions.compute_regions` keyword arguments.
    processes : int, optional
        Workers of the local process pool; default ``os.cpu_count()``, never more than the
        number of jobs. With 1 the jobs run in this process, one after another (no pool).
    progress : bool or callable
        A tqdm bar on stderr when true and stderr is a terminal; a callable gets
        ``(done, total)`` after each job.
    executor : concurrent.futures.Executor or distributed.Client, optional
        Run the jobs there instead of the local pool (``processes`` is then ignored). A
        ``distributed.Client`` retries a job whose worker died as its scheduler's
        ``allowed-failures`` says; a broken process pool that is not ours cannot be restarted,
        so its unfinished jobs fail.
    errors : ``"raise"`` or ``"return"``
        On a failed job: stop the batch and raise its exception, or record it in that job's
        :attr:`JobResult.error` and go on. Either way a job whose worker died is started again
        up to ``retries`` times (local pool) before it counts as failed
        (:class:`~icr_opt.exceptions.WorkerLost`).
    retries : int
        Restarts of a job whose worker process died (local pool).
    **common
        Parameters for every job (a job's own parameters win), e.g. ``mu=0.8, alpha=0.5``.

    Returns
    -------
    list of JobResult
        In input order; ``regions`` equal what :func:`icr_opt.regions.compute_regions` gives
        for the same job in this process.

    Raises
    ------
    InputError
        On a malformed job or option, before any work.
    KeyboardInterrupt
        After cancelling the pending jobs and stopping every worker of the local pool.
    """
    _check_errors(errors)
    specs = [Job.of(j, common) for j in jobs]
    results: list[JobResult | None] = [None] * len(specs)
    bar = _Progress(len(specs), progress)
    try:
        it = iter_results(specs, executor, processes=processes, errors=errors, retries=retries)
        try:
            for res in it:
                results[res.index] = res
                bar.step()
        finally:
            it.close()
    finally:
        bar.close()
    return [r for r in results if r is not None]
