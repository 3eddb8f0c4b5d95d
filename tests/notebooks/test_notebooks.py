"""The notebooks are documentation that runs: each is executed top to bottom here."""

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[2] / "notebooks").glob("*.ipynb"))
PRIVATE_IMPORT = re.compile(r"^\s*(from|import)\s+varact(\.\w+)*\._", re.MULTILINE)


def _read(path):
    return nbformat.read(path, as_version=4)


def test_there_are_notebooks():
    assert any(path.name.startswith("01-quickstart") for path in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_stored_clean_and_well_formed(path):
    notebook = _read(path)
    cells = notebook.cells
    assert cells[0].cell_type == "markdown", "the first cell states what the notebook shows"
    assert "what to try next" in cells[-1].source.lower()
    for cell in cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, "stored without outputs"
            assert not PRIVATE_IMPORT.search(cell.source), "public API only"


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_top_to_bottom(path, tmp_path):
    notebook = _read(path)
    client = NotebookClient(notebook, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError with the failing cell's traceback
    errors = [output for cell in notebook.cells if cell.cell_type == "code"
              for output in cell.outputs if output.output_type == "error"]
    assert not errors
