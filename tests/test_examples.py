"""The notebooks in examples/ run as scripts, and the docs pages render them.

Each example (jupytext percent format) runs with ``runpy`` in a temporary working
directory with the Agg backend, as a reader runs it (``python examples/NAME.py``); its
own asserts (e.g. the C law in the loop equal to the Python law) and every printed
comparison execute. They take 5-25 s each on this 2-core machine (imports, short
flights, one compiled C law), so they are ``slow`` (``make test-slow``). The fast tests
check the cell structure every example must have (a first markdown cell that names the
document and its sections) and that the docs page generator renders each one.
"""

from __future__ import annotations

import runpy
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
sys.path.insert(0, str(ROOT / "tools"))

import docs_pages  # noqa: E402

#: Every reference document has its notebook, and so does a user's own rig.
EXPECTED = {"000", "001", "002", "003", "004"}


def _ids(paths: list[Path]) -> list[str]:
    return [p.stem for p in paths]


def test_one_notebook_per_document_and_one_for_your_own_rig():
    stems = [p.stem for p in EXAMPLES]
    docs = {s[3:6] for s in stems if s.startswith("ref")}
    assert docs == EXPECTED, stems
    assert "your_own_rig" in stems


@pytest.mark.parametrize("path", EXAMPLES, ids=_ids(EXAMPLES))
def test_first_cell_states_the_document_and_its_sections(path):
    cells = docs_pages.example_cells(path.read_text())
    # the jupytext header is a code cell of comments only; the first real cell is text
    kinds = [k for k, text in cells if not all(s.startswith("#") for s in text.splitlines())]
    assert kinds and kinds[0] == "markdown", kinds[:3]
    first = next(t for k, t in cells if k == "markdown")
    if path.stem.startswith("ref"):
        doc = path.stem[3:6]
        assert f"Reference {doc}" in first and "Sections covered" in first, first[:200]
    assert len([k for k in kinds if k == "code"]) >= 3  # a workflow, not one cell


@pytest.mark.parametrize("path", EXAMPLES, ids=_ids(EXAMPLES))
def test_docs_page_renders_cells(path):
    page = docs_pages.example_page(path)
    cells = docs_pages.example_cells(path.read_text())
    assert cells[0][1].startswith("# ---")  # the jupytext header, which the page leaves out
    n_code = sum(1 for k, _ in cells[1:] if k == "code")
    assert page.count("```python") == n_code and "jupytext:" not in page
    assert f"examples/{path.name}" in page


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=_ids(EXAMPLES))
def test_example_runs_as_a_script(path, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # mkdtemp() lands in tmp_path
    runpy.run_path(str(path), run_name="__main__")
    out = capsys.readouterr().out
    assert out.strip(), "an example prints what it shows"
    assert list(tmp_path.rglob("*.png")), "an example saves at least one figure"
