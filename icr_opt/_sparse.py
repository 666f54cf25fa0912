"""CSR matrices from arrays already in canonical form, without scipy's format checks.

``scipy.sparse.csr_matrix((data, indices, indptr), shape)`` checks and converts its arrays: 35 µs
with int32 indices and 65 µs with int64 ones, whatever their size. On a point-contact ICR (3 ms
in all) three such matrices cost a tenth of a millisecond. :func:`csr` builds the same object
from arrays the caller guarantees (one index dtype, ``indptr`` non-decreasing from 0 to
``len(indices)``, indices within the shape), and falls back to scipy's constructor should a
scipy version keep other instance state than the one checked here at import.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["csr"]


def _state_keys() -> set[str] | None:
    m = sp.csr_matrix(
        (np.ones(1, bool), np.zeros(1, np.int32), np.array([0, 1], np.int32)), shape=(1, 1)
    )
    keys = set(vars(m))
    return keys if keys == {"_shape", "maxprint", "indices", "indptr", "data"} else None


_KEYS = _state_keys()
_MAXPRINT = sp.csr_matrix((1, 1)).maxprint


def csr(
    data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, shape: tuple[int, int]
) -> sp.csr_matrix:
    """``csr_matrix((data, indices, indptr), shape=shape)`` for canonical arrays, unchecked."""
    if _KEYS is None or indices.dtype != indptr.dtype or indices.dtype.kind != "i":
        return sp.csr_matrix((data, indices, indptr), shape=shape)
    m = sp.csr_matrix.__new__(sp.csr_matrix)
    vars(m).update(
        _shape=(int(shape[0]), int(shape[1])), maxprint=_MAXPRINT, indices=indices,
        indptr=indptr, data=data,
    )  # fmt: skip
    return m
