"""Start-up stays light (issue 6, item 5): ``import icr_opt`` and ``icr-opt --help`` import no
solver, no geometry library and no plotting. Measured in a fresh interpreter each time.

This checks *what* is imported, not how long it takes (no timing thresholds in unit tests);
``python -m benchmarks.startup`` measures the times.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Modules that must not be loaded by ``import icr_opt`` or by ``icr-opt --help``.
HEAVY = (
    "cvxpy",
    "scipy.spatial",
    "clarabel",
    "osqp",
    "qpsolvers",
    "trimesh",
    "matplotlib",
    "numba",
)


def _loaded_after(code: str) -> list[str]:
    probe = (
        f"{code}\nimport json, sys\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_icr_opt_is_light() -> None:
    assert _loaded_after("import icr_opt") == []


def test_import_backends_and_batch_are_light() -> None:
    assert _loaded_after("import icr_opt.backends, icr_opt.batch, icr_opt.exceptions") == []


@pytest.mark.parametrize("argv", [["--help"], [], ["regions", "--help"], ["quality", "--help"]])
def test_cli_help_is_light(argv: list[str]) -> None:
    code = (
        "import contextlib, io\n"
        "from icr_opt.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        main({argv!r})\n"
        "    except SystemExit:\n"
        "        pass\n"
    )
    assert _loaded_after(code) == []
