"""scipy's BLAS and LAPACK for the compiled kernels, without the rest of scipy.linalg.

The small hull calls ``dgemm`` and the rank test ``dsyevd`` through scipy's
``scipy.linalg.cython_blas`` and ``cython_lapack``. Imported the usual way, those first run
``scipy/linalg/__init__``, which loads all of scipy.linalg, about a fifth of a point-contact
command's start-up (``benchmarks.startup``; figures in ``docs/performance.md``). :func:`load`
loads the two extension modules themselves, scipy's very files under their own names, while
scipy.linalg is not loaded yet; a later ``import scipy.linalg`` finds and keeps them. Where that
fails, nothing is registered and the kernels' own import loads scipy.linalg as before.
Importing this module calls :func:`load`: the modules that import the kernels import it first.
"""

from __future__ import annotations

import sys
import threading

__all__ = ["load"]

_MODULES = ("scipy.linalg.cython_blas", "scipy.linalg.cython_lapack")
_lock = threading.Lock()


def load() -> None:
    """Put scipy's ``cython_blas`` and ``cython_lapack`` into ``sys.modules`` (see the module
    docstring); a no-op once they, or scipy.linalg, are loaded."""
    if "scipy.linalg" in sys.modules or all(m in sys.modules for m in _MODULES):
        return
    with _lock:
        try:
            from importlib.machinery import PathFinder
            from importlib.util import find_spec, module_from_spec

            package = find_spec("scipy.linalg")  # imports scipy, not scipy.linalg
            where = None if package is None else package.submodule_search_locations
            for name in _MODULES:
                if name in sys.modules or "scipy.linalg" in sys.modules:
                    continue
                spec = PathFinder.find_spec(name, where)
                if spec is None or spec.loader is None:
                    return
                module = module_from_spec(spec)
                spec.loader.exec_module(module)
                # registered once whole; a module another thread loaded meanwhile is kept
                sys.modules.setdefault(name, module)
        except Exception:  # any surprise: the usual import path stays
            return


load()
