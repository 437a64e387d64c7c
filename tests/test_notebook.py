"""The evaluation notebook and its jupytext twin hold the same cells (CI executes the .ipynb)."""

from pathlib import Path

import jupytext

NOTEBOOK = Path(__file__).parents[1] / "experiments" / "evaluate.ipynb"


def _cells(path):
    return [(c.cell_type, c.source.strip()) for c in jupytext.read(path).cells]


def test_notebook_is_in_sync_with_its_paired_script():
    assert _cells(NOTEBOOK) == _cells(NOTEBOOK.with_suffix(".py"))


def test_notebook_is_committed_without_outputs():
    cells = jupytext.read(NOTEBOOK).cells
    assert all(not c.get("outputs") for c in cells if c.cell_type == "code")
