"""The compiled kernels by concern (issue 22): extension modules built ahead of time, the zone
table's layout named in one place, no numba at run time."""

from __future__ import annotations

import importlib
import importlib.machinery
import subprocess
import sys

import numpy as np
import pytest

from icr_opt._zone_kernels import zone_table, zone_table_columns

KERNELS = (
    "_hull_kernels",
    "_smallhull",
    "_patch_kernels",
    "_zone_kernels",
    "_lp_kernels",
    "_growth_kernels",
)


@pytest.mark.parametrize("name", KERNELS)
def test_kernels_are_compiled_extension_modules(name: str) -> None:
    mod = importlib.import_module(f"icr_opt.{name}")
    assert mod.__file__ is not None
    assert mod.__file__.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))


def test_the_kernels_load_without_numba() -> None:
    code = "import icr_opt._kernels, sys; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("K", [1, 6, 8])
def test_zone_table_columns_tile_the_table(K: int) -> None:
    cols = zone_table_columns(K)
    table = zone_table(3, K)
    assert table.shape == (3, 10 + 4 * K)
    covered = np.zeros(table.shape[1], dtype=int)
    for c in cols.values():
        covered[c] += 1
    assert (covered == 1).all()  # every column named once
    # the offsets the kernels' tests read the table by
    assert cols["combination"] == slice(8, 8 + K)
    assert cols["has_combination"] == 8 + K and cols["last_wrench"] == 9 + K
    assert cols["farkas_rows"].start == 10 + K and cols["farkas_weights"].stop == 10 + 3 * K
    assert cols["seeds"] == slice(10 + 3 * K, 10 + 4 * K)
    assert (table[:, cols["seeds"]] == -1).all()
    assert (table[:, : cols["seeds"].start] == 0).all()
