"""Set-up of a process that runs batch jobs (not public; importing it does the work).

The pool's forkserver and initializer import it, ``--dask-local`` preloads it in every Dask
worker, and ``dask worker --preload icr_opt._batch_worker`` does the same on a user's cluster:
the pipeline is warmed up (:mod:`icr_opt._batch_warmup`) and malloc keeps freed memory for the
next job (:func:`icr_opt._malloc.keep_freed_memory`). Neither can fail the process.
"""

from __future__ import annotations

from . import _batch_warmup  # noqa: F401 - importing it warms the pipeline up
from ._malloc import keep_freed_memory

__all__: list[str] = []

keep_freed_memory()
