"""The notebooks: saved with the outputs of a full run, and runnable top to bottom in quick mode.

Each notebook in ``notebooks/`` is executed on a copy in quick mode (``ICR_QUICK=1``, nbclient);
a cell that raises fails the test. The saved file must hold the outputs of its full run (tables
and plots) and no error.
"""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
EXPECTED = {"exact_vs_simple_inclusion", "solver_comparison"}


@pytest.fixture
def quick_mode(monkeypatch: pytest.MonkeyPatch) -> None:
    # the kernel is a child process: it inherits this environment
    monkeypatch.setenv("ICR_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")


def _outputs(nb) -> list[dict]:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def test_notebooks_found() -> None:
    assert EXPECTED <= {p.stem for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_saved_with_outputs(path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    outs = _outputs(nb)
    assert not [o for o in outs if o.get("output_type") == "error"], f"{path.name}: saved errors"
    assert any("image/png" in o.get("data", {}) for o in outs), f"{path.name}: no saved plot"
    text = "".join(o.get("text", "") for o in outs if o.get("output_type") == "stream")
    assert "quick: False" in text, f"{path.name}: saved outputs are not from a full run"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_quick(path: Path, quick_mode: None) -> None:
    nb = nbformat.read(path, as_version=4)
    for c in nb.cells:
        if c.cell_type == "code":
            c.outputs, c.execution_count = [], None
    client = nbclient.NotebookClient(
        nb,
        timeout=300,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()  # raises CellExecutionError on the first cell that fails
    errors = [o for o in _outputs(nb) if o.get("output_type") == "error"]
    assert not errors, errors
    text = "".join(o.get("text", "") for o in _outputs(nb) if o.get("output_type") == "stream")
    assert "quick: True" in text
