"""Many prototype grasps at once, over a process pool (issue 6, throughput).

Each job is one prototype grasp: a surface spec (a mesh path, ``builtin:NAME`` or ``ycb:NAME``,
read by :func:`icr_opt.datasets.load_surface`), its centre points and the keyword arguments of
:func:`icr_opt.regions.compute_regions`. :func:`compute_many` runs them on a
:class:`concurrent.futures.ProcessPoolExecutor` and returns one :class:`JobResult` per job, in the
order the jobs were given.

- Workers start with ``forkserver`` where the platform has it, else ``spawn``; never a plain
  ``fork`` of a process that may hold threads. The forkserver imports the pipeline and grows
  one tiny region set (``icr_opt._batch_warmup``) once, so every worker forks warm: numba's
  kernels loaded, qhull and the LP backend imported.
- A script that calls :func:`compute_many` needs the usual ``if __name__ == "__main__":``
  guard, as for any spawn/forkserver pool.
- Every worker loads each surface once: the initializer preloads the distinct surfaces of the
  batch, and a per-worker cache covers the rest.
- Inside a worker the fingers grow serially (``parallel=False`` unless a job says otherwise), so
  ``processes`` workers use ``processes`` cores.
- Workers ignore SIGINT. On Ctrl-C (KeyboardInterrupt) in the caller, or any other exception,
  the pending futures are cancelled, the workers are terminated and joined, and the exception
  propagates: no worker outlives the call.
- Progress: a tqdm bar on stderr when ``progress`` is true and stderr is a terminal; a callable
  ``progress(done, total)`` is called instead when given.

Example
-------
>>> from icr_opt.batch import Job, compute_many                             # doctest: +SKIP
>>> jobs = [Job("builtin:cup", c, {"patch_radius": 2.0}) for c in centre_sets]  # doctest: +SKIP
>>> results = compute_many(jobs, processes=2, alpha=0.5)                    # doctest: +SKIP
>>> [r.sizes for r in results]                                              # doctest: +SKIP
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .exceptions import ICRError, InputError

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .surface import Surface

__all__ = ["Job", "JobResult", "compute_many", "run_job"]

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
    }
)
#: Job keys that choose the surface rather than a compute_regions argument.
SURFACE_KEYS = frozenset({"surface", "centers", "conventions", "scale", "name"})

ProgressCallback = Callable[[int, int], None]

#: Modules the forkserver imports once, so that no worker pays for them (missing ones are skipped).
PRELOAD = (
    "numpy",
    "scipy.sparse",
    "scipy.spatial",
    "scipy.optimize",
    "trimesh",
    "icr_opt.regions",
    "icr_opt._kernels",
    "icr_opt.datasets",
    "icr_opt.family",
    "icr_opt.backends.highs_",
    "icr_opt.batch",
    "icr_opt._batch_warmup",  # grows one tiny region set, so workers fork with warm kernels
)


@dataclass(frozen=True)
class Job:
    """One prototype grasp to compute.

    Attributes
    ----------
    surface : str
        Mesh path, ``builtin:NAME`` or ``ycb:NAME`` (see :mod:`icr_opt.datasets`).
    centers : tuple of int
        Prototype centre points (vertex indices).
    params : dict
        Keyword arguments of :func:`icr_opt.regions.compute_regions` (:data:`JOB_PARAMETERS`).
    conventions : str
        Profile name (``"paper"`` or ``"icrcpp"``).
    scale : float
        Mesh scale factor.
    name : str, optional
        A label kept in the result (default: the surface spec).
    """

    surface: str
    centers: tuple[int, ...]
    params: Mapping[str, Any] = field(default_factory=dict)
    conventions: str = "paper"
    scale: float = 1.0
    name: str | None = None

    @classmethod
    def of(cls, spec: Job | Mapping[str, Any], common: Mapping[str, Any] | None = None) -> Job:
        """A Job from a Job or a mapping (``surface``, ``centers`` and parameters), with
        ``common`` parameters under the job's own.

        Raises
        ------
        InputError
            On a missing surface or centres, or an unknown parameter.
        """
        common = dict(common or {})
        if isinstance(spec, Job):
            fields = {
                "surface": spec.surface,
                "centers": spec.centers,
                "conventions": spec.conventions,
                "scale": spec.scale,
                "name": spec.name,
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
        if "surface" not in fields or "centers" not in fields:
            raise InputError("a job needs a 'surface' (path or builtin:NAME) and 'centers'")
        surface = fields.pop("surface")
        if not isinstance(surface, (str, os.PathLike)):
            raise InputError(f"a job's surface must be a path or spec string, not {surface!r}")
        try:
            centers = tuple(int(c) for c in fields.pop("centers"))
        except (TypeError, ValueError):
            raise InputError("a job's centers must be a list of vertex indices") from None
        conventions = fields.pop("conventions", "paper")
        scale = float(fields.pop("scale", 1.0))
        name = fields.pop("name", None)
        if {"alpha", "tws_radius"} & set(fields):  # a job's own TWS radius replaces the common
            common.pop("alpha", None)
            common.pop("tws_radius", None)
        params = {**common, **fields}
        unknown = sorted(set(params) - JOB_PARAMETERS)
        if unknown:
            raise InputError(f"unknown job parameter(s) {unknown}; use {sorted(JOB_PARAMETERS)}")
        return cls(os.fspath(surface), centers, params, str(conventions), scale, name)

    @property
    def surface_key(self) -> tuple[str, str, float]:
        """What identifies the loaded surface in a worker's cache."""
        return (self.surface, self.conventions, self.scale)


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
        :meth:`icr_opt.regions.Regions.to_json` of the result.
    error : str or None
        ``"ErrorType: message"`` when the job raised an :class:`icr_opt.ICRError` and
        ``errors="return"``.
    seconds : float
        Wall-clock time of the job inside its worker.
    cpu_seconds : float
        CPU time of the worker process during the job (``time.process_time``).
    """

    index: int
    job: Job
    regions: list[np.ndarray] | None
    document: dict[str, Any] | None
    error: str | None
    seconds: float
    cpu_seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def sizes(self) -> list[int]:
        return [] if self.regions is None else [len(r) for r in self.regions]


# -- the worker side ---------------------------------------------------------------------------

_SURFACES: dict[tuple[str, str, float], Surface] = {}


def _surface(key: tuple[str, str, float]) -> Surface:
    surf = _SURFACES.get(key)
    if surf is None:
        from .datasets import load_surface

        spec, conventions, scale = key
        surf = load_surface(spec, conventions, scale=scale)
        _SURFACES[key] = surf
    return surf


def _init_worker(keys: Sequence[tuple[str, str, float]]) -> None:
    """Pool initializer: leave Ctrl-C to the parent, warm up, preload the batch's surfaces."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import icr_opt._batch_warmup  # noqa: F401 - already done in a forkserver; spawn pays here

    for key in keys:
        try:
            _surface(key)
        except ICRError:
            pass  # the job that needs it reports the error


def run_job(index: int, job: Job, errors: str = "raise") -> JobResult:
    """Compute one job in this process (what a worker runs); surfaces are cached."""
    from .regions import compute_regions

    t, c = time.perf_counter(), time.process_time()
    params = dict(job.params)
    params.setdefault("parallel", False)
    try:
        surf = _surface(job.surface_key)
        res = compute_regions(
            surf, list(job.centers), object_name=job.name or job.surface, **params
        )
    except ICRError as exc:
        if errors == "raise":
            raise
        why = f"{type(exc).__name__}: {exc}"
        return JobResult(
            index, job, None, None, why, time.perf_counter() - t, time.process_time() - c
        )
    return JobResult(
        index, job, res.regions, res.to_json(), None, time.perf_counter() - t,
        time.process_time() - c,
    )  # fmt: skip


# -- the caller side ---------------------------------------------------------------------------


def _context() -> Any:
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        return ctx
    return mp.get_context("spawn")


class _Progress:
    def __init__(self, total: int, progress: bool | ProgressCallback) -> None:
        self.total = total
        self.done = 0
        self.callback: ProgressCallback | None = progress if callable(progress) else None
        self.bar: Any = None
        if progress is True and sys.stderr is not None and sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:  # pragma: no cover - tqdm is a dependency
                tqdm = None
            if tqdm is not None:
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


def _terminate(pool: Any) -> None:
    """Cancel what is queued and stop every worker now (used on Ctrl-C or an error)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # before shutdown clears it
    for p in procs:
        if p.is_alive():
            p.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():  # pragma: no cover - a worker stuck in C code ignoring SIGTERM
            p.kill()
            p.join(timeout=5)


def compute_many(
    jobs: Iterable[Job | Mapping[str, Any]],
    processes: int | None = None,
    progress: bool | ProgressCallback = True,
    *,
    errors: str = "raise",
    **common: Any,
) -> list[JobResult]:
    """Compute the regions of many prototype grasps, over a process pool.

    Parameters
    ----------
    jobs : iterable of Job or mapping
        Each a :class:`Job`, or a mapping with ``surface``, ``centers`` and optionally
        ``conventions``, ``scale``, ``name`` and :func:`icr_opt.regions.compute_regions`
        keyword arguments.
    processes : int, optional
        Worker processes; default ``os.cpu_count()``, never more than the number of jobs. With
        1 the jobs run in this process, one after another (no pool).
    progress : bool or callable
        A tqdm bar on stderr when true and stderr is a terminal; a callable gets
        ``(done, total)`` after each job.
    errors : ``"raise"`` or ``"return"``
        On an :class:`icr_opt.ICRError` in a job (e.g. a grasp that is not force closure):
        stop the batch and raise it, or record it in that job's :attr:`JobResult.error` and go on.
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
        After cancelling the pending jobs and stopping every worker.
    """
    if errors not in ("raise", "return"):
        raise InputError(f"errors must be 'raise' or 'return', not {errors!r}")
    specs = [Job.of(j, common) for j in jobs]
    if processes is None:
        processes = os.cpu_count() or 1
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
        raise InputError(f"processes must be a positive integer, not {processes!r}")
    processes = min(processes, max(len(specs), 1))
    bar = _Progress(len(specs), progress)
    try:
        if processes == 1:
            out = []
            for i, job in enumerate(specs):
                out.append(run_job(i, job, errors))
                bar.step()
            return out
        return _pooled(specs, processes, errors, bar)
    finally:
        bar.close()


def _pooled(specs: list[Job], processes: int, errors: str, bar: _Progress) -> list[JobResult]:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    keys = list(dict.fromkeys(j.surface_key for j in specs))
    pool = ProcessPoolExecutor(
        max_workers=processes, mp_context=_context(), initializer=_init_worker, initargs=(keys,)
    )
    results: list[JobResult | None] = [None] * len(specs)
    try:
        pending = {pool.submit(run_job, i, job, errors) for i, job in enumerate(specs)}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                res = fut.result()  # re-raises a job's exception here
                results[res.index] = res
                bar.step()
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)
    return [r for r in results if r is not None]
