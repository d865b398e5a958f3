"""Every notebook in notebooks/ runs top to bottom without an error. With
FUNDAMENTAL_EXECUTED_NOTEBOOKS set to a folder, the executed notebooks are written there, so that
the documentation build (``docs/build.py --executed DIR``, as .ci/run does) shows these outputs
instead of running every notebook a second time."""

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    latex = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
             if "data" in o and "text/latex" in o["data"]]
    assert latex, "the canonical form and the system render as LaTeX"
    keep = os.environ.get("FUNDAMENTAL_EXECUTED_NOTEBOOKS")
    if keep:
        nbformat.write(nb, Path(keep) / path.name)


def test_there_are_notebooks():
    assert NOTEBOOKS
