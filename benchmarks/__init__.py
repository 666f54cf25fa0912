"""Benchmarks of icr_opt, each runnable as ``python -m benchmarks.<name>`` (``--quick``, ``--out``).

- ``icr_scaling``: the paper's Fig. 8, time against the grasp size ``|G|`` by phase, with qhull
  alone on the same wrench set as the floor.
- ``solvers``: every installed LP/SOCP backend on the problems a patch-ICR run poses.
- ``quality``: epsilon by hull, by LP over the H-representation and by the hull-free ray bound.
- ``reference``: the ``icrcpp`` profile on every reference vector, exact agreement and time.

Each writes tidy rows (``<name>_runs.csv`` / ``.json``) and a markdown summary
(``<name>.md``) into ``benchmarks/results/`` (or ``--out``). Shared helpers: :mod:`._common`.
``bench_regions.py`` is the older region-growth benchmark, run as a script.
"""
