"""Where batch jobs run: one interface over this process, the local pool and Dask.

A runner takes ``(index, job)`` pairs and yields each :class:`~icr_opt.batch.JobResult` as it
finishes. :func:`runner_for` picks one:

- ``SerialRunner``: this process, one job after another (``processes=1``), in a worker thread
  while the main thread waits, so that signals act at once.
- ``PoolRunner``: the local process pool (the default), one worker a core. Workers start with
  ``forkserver`` where the platform has it, else ``spawn``; never a plain ``fork`` of a process
  that may hold threads. The forkserver imports the pipeline, grows one tiny region set and
  sets malloc to keep freed memory (:mod:`icr_opt._batch_worker`) once, so every worker forks
  warm and keeps its memory from job to job. Workers ignore SIGINT; on
  Ctrl-C, an error or an early close the queued jobs are cancelled and every worker is
  terminated and joined.
- ``FuturesRunner``: any :class:`concurrent.futures.Executor` the caller owns.
- ``DaskRunner``: a ``distributed.Client``; ``distributed`` is imported only here, so the default
  install needs no Dask.

A worker that dies breaks a process pool, and every job running in it fails with it. The pool
runner keeps at most ``workers + 1`` jobs in flight, charges each of them one failed attempt,
starts a fresh pool and runs the charged jobs again one at a time after the others, so a job that
kills its worker is found and, after ``retries`` restarts, recorded as
:class:`~icr_opt.exceptions.WorkerLost` while the jobs that only shared the pool with it finish.
A pool found broken when the next job is submitted (a worker died while the caller held a
result) is handled the same way. Dask reschedules the tasks of a dead worker itself and gives up
on a task after its scheduler's ``distributed.scheduler.allowed-failures`` deaths
(``KilledWorker``, recorded as ``WorkerLost``); the runner keeps one task per worker thread on
the cluster, so that count charges only the task a dead worker ran.
"""

from __future__ import annotations

import os
import signal
import threading
from collections import Counter, deque
from collections.abc import Callable, Generator, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from .batch import Job, JobResult, failed, run_job
from .exceptions import InputError, WorkerLost

__all__ = [
    "DaskRunner",
    "FuturesRunner",
    "PoolRunner",
    "Runner",
    "SerialRunner",
    "job_left_running",
    "local_cluster",
    "runner_for",
]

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
    "icr_opt.executors",
    "icr_opt._batch_worker",  # grows one tiny region set and sets malloc: workers fork ready
)

Task = tuple[int, Job]
JobFn = Callable[[int, Job, str], JobResult]


class Runner:
    """Runs ``(index, job)`` pairs and yields their results as they finish."""

    name = "runner"
    workers = 1

    def run(self, tasks: Sequence[Task], errors: str) -> Generator[JobResult, None, None]:
        raise NotImplementedError

    def describe(self) -> str:
        return self.name


#: Seconds between two looks at its signals of a main thread that waits for a job (a signal
#: given to the main thread cuts the wait short; one the kernel gave the job's thread waits
#: for the next look).
WAIT_S = 0.1

#: The job threads that were still running a job when their caller was interrupted (see
#: :func:`job_left_running`).
_LEFT: list[threading.Event] = []


def job_left_running() -> threading.Event | None:
    """The "done" event of a job that a :class:`SerialRunner` left running in its thread when
    the caller was interrupted, or None when none runs now. A process that ends then should
    end with ``os._exit``: the thread cannot be stopped, and the interpreter's and the C
    libraries' clean-up at exit would run under it."""
    _LEFT[:] = [e for e in _LEFT if not e.is_set()]
    return _LEFT[0] if _LEFT else None


def _raise_in(thread: threading.Thread, exc: type[BaseException]) -> None:
    """Raise ``exc`` in ``thread`` at its next bytecode (CPython's ``PyThreadState_SetAsyncExc``;
    nothing elsewhere): a job left running stops where it would have in the main thread."""
    try:
        import ctypes

        set_async = ctypes.pythonapi.PyThreadState_SetAsyncExc
    except (ImportError, AttributeError):  # pragma: no cover - not CPython
        return
    if thread.ident is not None:
        set_async(ctypes.c_ulong(thread.ident), ctypes.py_object(exc))


class _JobThread:
    """A daemon thread that runs one job at a time for the main thread, which waits for each
    in short timed waits: Python runs signal handlers only in the main thread, between two
    bytecodes, so a job running there inside long C code (a hull, a compiled kernel, an LP)
    would hold Ctrl-C, SIGTERM and SIGHUP until it returned. The jobs run in the caller's
    context variables (numpy's error state, say); the results and the exceptions come back to
    the main thread as they are."""

    def __init__(self, fn: JobFn) -> None:
        import contextvars
        import queue

        self.fn = fn
        self.context = contextvars.copy_context()
        self.tasks: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._loop, name="icr-opt-job", daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        try:
            while True:
                task = self.tasks.get()
                if task is None:
                    return
                i, job, errors, box, done = task
                try:
                    box["result"] = self.context.run(self.fn, i, job, errors)
                except BaseException as exc:  # noqa: BLE001 - handed to the main thread
                    box["exc"] = exc
                finally:
                    done.set()
        except BaseException:  # noqa: BLE001 - a stop raised here (_raise_in) after its job
            return

    def call(self, i: int, job: Job, errors: str) -> JobResult:
        """``fn(i, job, errors)`` in the thread; a signal handler that raises in the main thread
        meanwhile (Ctrl-C's KeyboardInterrupt, the batch's SIGTERM) raises here at once, the job
        left to stop at its next bytecode."""
        box: dict[str, Any] = {}
        done = threading.Event()  # not Thread.join: an interrupted join() marks it stopped
        self.tasks.put((i, job, errors, box, done))
        try:
            while not done.wait(WAIT_S):
                pass
        except BaseException:
            if not done.is_set():
                _LEFT.append(done)
                _raise_in(self.thread, KeyboardInterrupt)
            raise
        if "exc" in box:
            raise box["exc"]
        result: JobResult = box["result"]
        return result

    def stop(self) -> None:
        """End the thread once its job (if any) is done; nothing waits for it."""
        self.tasks.put(None)


class SerialRunner(Runner):
    """This process, one job after another.

    Called from the main thread, the jobs run in a worker thread while the main thread waits
    (:class:`_JobThread`), so that a signal acts at once even while a job is inside C code
    that releases the GIL (the compiled kernels, qhull, ``ctypes`` calls do); elsewhere, or
    with ``thread=False``, in the calling thread. The job interrupted so is abandoned: it stops
    at its next bytecode, and :func:`job_left_running` tells until then.
    """

    name = "this process"

    def __init__(self, fn: JobFn = run_job, thread: bool = True) -> None:
        self.fn = fn
        self.thread = thread

    def run(self, tasks: Sequence[Task], errors: str) -> Generator[JobResult, None, None]:
        if not tasks:
            return
        if not self.thread or threading.current_thread() is not threading.main_thread():
            for i, job in tasks:
                yield self.fn(i, job, errors)
            return
        worker = _JobThread(self.fn)
        try:
            for i, job in tasks:
                yield worker.call(i, job, errors)
        finally:
            worker.stop()


# -- the local process pool -------------------------------------------------------------------


def _context() -> Any:
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        return ctx
    return mp.get_context("spawn")


def _ended(pid: int) -> bool:
    """Whether process ``pid`` has ended: it is gone, or it is a zombie (dead, its exit status
    not yet collected by its own parent, which ``os.kill(pid, 0)`` does not tell apart from a
    live process; read from ``/proc`` where there is one)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # pragma: no cover - pid reused by another user's process
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except OSError:  # no /proc: kill's word
        return False
    state = stat[stat.rfind(b")") + 1 :].split()[:1]
    return state in ([b"Z"], [b"X"])


def _watch(parent: int, ppid: int) -> None:
    """End this worker once the process that owns the pool has ended (SIGKILL gives it no
    time to stop its workers, and a pool worker waiting for work would wait forever)."""
    import time

    while True:
        time.sleep(1.0)
        if _ended(parent) or os.getppid() != ppid:  # or our own parent, the forkserver, left
            os._exit(1)


def _init_worker(preload: Sequence[Job], parent: int | None = None) -> None:
    """Pool initializer: leave Ctrl-C to the parent, die with it, warm up, preload the batch's
    surfaces."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent is not None:
        import threading

        args = (parent, os.getppid())
        threading.Thread(target=_watch, args=args, name="icr-opt-watch", daemon=True).start()
    import icr_opt._batch_worker  # noqa: F401 - already done in a forkserver; spawn pays here

    from .batch import _surface

    for job in preload:
        try:
            _surface(job)
        except Exception:  # noqa: BLE001 - the job that needs it reports the error
            pass


#: Seconds to wait, after a pool broke, for the jobs in flight to be failed by it (they are at
#: once; one that is not is counted as broken with the rest).
BREAK_WAIT_S = 10.0


def _broke(fut: Any) -> bool:
    from concurrent.futures.process import BrokenProcessPool

    return isinstance(fut.exception(), BrokenProcessPool)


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


class PoolRunner(Runner):
    """The local process pool, restarted when a worker dies (see the module's docstring)."""

    def __init__(self, processes: int, retries: int = 2, fn: JobFn = run_job) -> None:
        self.workers = processes
        self.retries = retries
        self.fn = fn
        self.pool: Any = None
        self.pools_started = 0

    def describe(self) -> str:
        return f"the local pool ({self.workers} workers)"

    def _new_pool(self, preload: list[Job]) -> Any:
        from concurrent.futures import ProcessPoolExecutor

        self.pools_started += 1
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=_context(), initializer=_init_worker,
            initargs=(preload, os.getpid()),
        )  # fmt: skip

    def _fill(
        self, todo: deque[Task], suspects: deque[Task], inflight: dict[Any, Task], errors: str
    ) -> bool:
        """Submit what may run now: up to ``workers + 1`` fresh jobs, or one charged job alone.
        False when the pool broke since the last look (a worker died while the caller held a
        result); the job that could not go in stays queued."""
        from concurrent.futures.process import BrokenProcessPool

        queue = todo if todo else suspects if not inflight else None
        room = self.workers + 1 if todo else 1
        try:
            while queue and len(inflight) < room:
                i, job = queue[0]
                fut = self.pool.submit(self.fn, i, job, errors)
                inflight[fut] = queue.popleft()  # only once it is in: a refused job stays queued
        except BrokenProcessPool:
            return False
        return True

    def run(self, tasks: Sequence[Task], errors: str) -> Generator[JobResult, None, None]:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        from .batch import SURFACE_CACHE

        firsts: dict[Any, Job] = {}
        for _, job in tasks:
            firsts.setdefault(job.surface_key, job)
        preload = list(firsts.values())[:SURFACE_CACHE]
        todo: deque[Task] = deque(tasks)
        suspects: deque[Task] = deque()  # charged once: run alone, so a death is theirs
        charges: Counter[int] = Counter()
        inflight: dict[Any, Task] = {}
        finished = False
        try:
            while todo or suspects or inflight:
                if self.pool is None:
                    self.pool = self._new_pool(preload)
                broken = not self._fill(todo, suspects, inflight, errors)
                done: set[Any] = set()
                if not broken:
                    done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                    broken = any(_broke(f) for f in done)
                if broken:  # the break fails every job in flight at once
                    wait(list(inflight), timeout=BREAK_WAIT_S)
                    done = set(inflight)
                    self.pool.shutdown(wait=True)
                    self.pool = None
                for fut in done:
                    i, job = inflight.pop(fut)
                    exc = fut.exception() if fut.done() else BrokenProcessPool("no answer")
                    if exc is None:
                        res = fut.result()
                        res.attempts = charges[i] + 1
                        yield res
                    elif isinstance(exc, BrokenProcessPool):
                        charges[i] += 1
                        if charges[i] <= self.retries:
                            suspects.append((i, job))
                            continue
                        lost = WorkerLost(
                            f"the worker process running this job died {charges[i]} times "
                            f"({type(exc).__name__}: {exc})"
                        )
                        if errors == "raise":
                            raise lost
                        yield failed(i, job, lost, charges[i])
                    elif errors == "raise":
                        raise exc
                    else:  # a result that does not pickle, say
                        yield failed(i, job, exc, charges[i] + 1)
            finished = True
        finally:
            if self.pool is not None:
                if finished:
                    self.pool.shutdown(wait=True)
                else:
                    _terminate(self.pool)
                self.pool = None


# -- an executor the caller owns --------------------------------------------------------------


class FuturesRunner(Runner):
    """Any :class:`concurrent.futures.Executor`; a broken one fails the jobs it still held."""

    def __init__(self, executor: Any, fn: JobFn = run_job) -> None:
        self.executor = executor
        self.fn = fn
        self.workers = int(getattr(executor, "_max_workers", 0) or 1)

    def describe(self) -> str:
        return type(self.executor).__name__

    def run(self, tasks: Sequence[Task], errors: str) -> Generator[JobResult, None, None]:
        from concurrent.futures import BrokenExecutor, as_completed

        futs: dict[Any, Task] = {}
        try:
            for n, (i, job) in enumerate(tasks):
                try:
                    futs[self.executor.submit(self.fn, i, job, errors)] = (i, job)
                except BrokenExecutor as exc:
                    if errors == "raise":
                        raise WorkerLost(f"the executor is broken: {exc}") from exc
                    for i2, job2 in tasks[n:]:
                        yield failed(i2, job2, WorkerLost(f"the executor is broken ({exc})"))
                    break
            for fut in as_completed(futs):
                i, job = futs.pop(fut)
                err: BaseException | None = fut.exception()
                if err is None:
                    yield fut.result()
                    continue
                if isinstance(err, BrokenExecutor):
                    err = WorkerLost(f"the worker running this job died ({err})")
                if errors == "raise":
                    raise err
                yield failed(i, job, err)
        finally:
            for fut in futs:
                fut.cancel()


# -- Dask -------------------------------------------------------------------------------------


def is_dask_client(obj: Any) -> bool:
    """Whether ``obj`` is a ``distributed.Client`` (without importing distributed)."""
    return any(
        c.__name__ == "Client" and c.__module__.startswith("distributed") for c in type(obj).__mro__
    )


class DaskRunner(Runner):
    """A ``distributed.Client``: every job a task, the scheduler placing and retrying them.

    At most one task per worker thread is on the cluster at a time (the next one is sent when
    one finishes), so a worker that dies was running only its own task and Dask's count of
    deaths (``allowed-failures``) charges that task alone, whatever the batch's size and the
    cluster's ``worker-saturation``. A result lost with its worker after it finished (but
    before it came here) is computed again by Dask and waited for, never reported as an error.
    """

    def __init__(self, client: Any, fn: JobFn = run_job) -> None:
        self.client = client
        self.fn = fn
        self.workers = self._threads()

    def _threads(self) -> int:
        try:
            return max(sum(self.client.nthreads().values()), 1)
        except Exception:  # noqa: BLE001 - a cluster that cannot say: one task at a time
            return 1

    def describe(self) -> str:
        addr = getattr(getattr(self.client, "scheduler", None), "address", "?")
        return f"the Dask cluster at {addr} ({self.workers} worker threads)"

    def run(self, tasks: Sequence[Task], errors: str) -> Generator[JobResult, None, None]:
        import time

        from distributed import as_completed

        todo: deque[Task] = deque(tasks)
        futs: dict[Any, Task] = {}
        done = as_completed(loop=self.client.loop)
        checked = time.monotonic()

        def top_up() -> None:
            while todo and len(futs) < self.workers:
                i, job = todo.popleft()
                fut = self.client.submit(self.fn, i, job, errors, pure=False)
                futs[fut] = (i, job)
                done.add(fut)

        try:
            top_up()
            for fut in done:
                if fut.status not in ("finished", "error", "cancelled"):
                    done.add(fut)  # lost with its worker after it finished: Dask runs it again
                    continue
                i, job = futs.pop(fut)
                top_up()  # the next task goes out before this result is fetched
                try:
                    res = fut.result()
                except Exception as exc:  # noqa: BLE001 - the job's error, or Dask's
                    why: BaseException = exc
                    if type(exc).__name__ == "KilledWorker":
                        why = WorkerLost(f"the workers running this job died (KilledWorker: {exc})")
                    if errors == "raise":
                        if why is exc:
                            raise
                        raise why from exc
                    res = failed(i, job, why)
                fut.release()
                if time.monotonic() - checked > 5.0:  # workers may have joined or left
                    self.workers, checked = self._threads(), time.monotonic()
                    top_up()
                yield res
        finally:
            if futs:
                self.client.cancel(list(futs))


def _need_distributed() -> None:
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise InputError("Dask executors need dask[distributed]: pip install 'icr-opt[cluster]'")


#: Dask settings for a cluster that runs batch jobs, whose workers take every core: Dask's own
#: background work stays small (no statistical profiler sampling the job's stack every 10 ms;
#: event-loop ticks, memory and system monitors at 1-2 s, not every 20-500 ms), and the nanny
#: sets no ``MALLOC_TRIM_THRESHOLD_``, which would override the workers' own malloc setting
#: (:mod:`icr_opt._malloc`). docs/batch.md has the figures and the same settings for
#: ``dask worker``.
WORKER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}


@contextmanager
def local_cluster(workers: int, retries: int = 2) -> Iterator[Any]:
    """A ``distributed.Client`` on a fresh ``LocalCluster`` of ``workers`` processes, one
    thread each, closed on exit. A task is given up after its worker died ``retries + 1``
    times (:class:`DaskRunner` sends each worker one task at a time, so a death counts
    against that one).

    Where the system has it, the workers are forked from the forkserver that has imported and
    warmed up the pipeline (:data:`PRELOAD`, as the local pool's workers are), not spawned
    afresh, so that they start, restart and run as the pool's do (docs/performance.md).
    """
    _need_distributed()
    import logging
    import multiprocessing

    import dask
    from distributed import Client, LocalCluster

    # Dask's own logs stay out of the batch's output: a job's failure is the batch's to report,
    # and a worker's heartbeat racing the cluster's close logs a traceback at ERROR level
    # (ICR_OPT_DEBUG=1 shows them).
    level = logging.WARNING if os.environ.get("ICR_OPT_DEBUG") else logging.CRITICAL
    for name in list(logging.root.manager.loggerDict):  # the scheduler and nannies run here
        if name.startswith("distributed"):
            logging.getLogger(name).setLevel(level)
    config = {
        "distributed.scheduler.allowed-failures": retries,
        "distributed.scheduler.worker-saturation": 1.0,
        # the nannies restart dead workers: never let the cluster give up on one (by default it
        # closes a worker for good when it is missing 15 s after an earlier death, which a
        # worker killed again and restarting at that moment is)
        "distributed.deploy.lost-worker-timeout": "1 day",
        **WORKER_CONFIG,
    }
    forkserver = "forkserver" in multiprocessing.get_all_start_methods()
    if forkserver:
        config["distributed.worker.multiprocessing-method"] = "forkserver"
    with dask.config.set(config):  # for the cluster's whole life: some are read as it runs
        if forkserver:  # the workers fork from the pool's warm forkserver (see the docstring)
            from distributed.utils import get_mp_context

            get_mp_context().set_forkserver_preload(["distributed", *PRELOAD])
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=level, preload=["icr_opt._batch_worker"],
        )  # fmt: skip
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


@contextmanager
def connect(address: str, timeout: float = 10.0) -> Iterator[Any]:
    """A ``distributed.Client`` of the scheduler at ``address`` (``tcp://HOST:PORT``)."""
    _need_distributed()
    from distributed import Client

    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        yield client
    finally:
        client.close()


def runner_for(executor: Any, processes: int | None, n_jobs: int, retries: int = 2) -> Runner:
    """The runner for ``executor`` (None: the local pool of ``processes`` workers).

    Raises
    ------
    InputError
        On a bad ``processes`` or ``retries``, or an executor of no known kind.
    """
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InputError(f"retries must be a non-negative integer, not {retries!r}")
    if executor is None:
        if processes is None:
            processes = os.cpu_count() or 1
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
            raise InputError(f"processes must be a positive integer, not {processes!r}")
        processes = min(processes, max(n_jobs, 1))
        return SerialRunner() if processes == 1 else PoolRunner(processes, retries)
    from concurrent.futures import Executor

    if isinstance(executor, Executor):
        return FuturesRunner(executor)
    if is_dask_client(executor):
        return DaskRunner(executor)
    raise InputError(
        "executor must be a concurrent.futures.Executor or a distributed.Client, not "
        f"{type(executor).__name__}"
    )
