"""The workbook's frame: notebook naming, the generated notebook map, the README's claims."""

import json
import re

import pytest

from workbook import NOTEBOOK_PATTERN, REPO_ROOT, notebook_map, notebook_map_markdown

NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("*.ipynb"))


def _write_nb(path, markdown):
    nb = {"cells": [{"cell_type": "markdown", "metadata": {}, "source": markdown}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path.write_text(json.dumps(nb))


def test_notebook_map_reads_title_and_aim(tmp_path):
    _write_nb(tmp_path / "02-two.ipynb",
              "# 02 · Two\n\n**Aim:** show two\nthings.\n\n**Needs:** chapter 01's\ncache.\n\nMore.\n")
    _write_nb(tmp_path / "01-one.ipynb", ["# 01 · One\n", "\n", "**Aim**\n", "\n", "First.\n"])
    _write_nb(tmp_path / "Untitled.ipynb", "# stray\n")
    entries = notebook_map(tmp_path)
    assert [e.number for e in entries] == ["01", "02"]
    assert entries[0].title == "01 · One" and entries[0].aim == "First."
    assert entries[1].aim == "show two things."
    assert entries[1].needs == "chapter 01's cache." and entries[0].needs == ""
    table = notebook_map_markdown(tmp_path)
    assert "`01-one.ipynb`" in table and "Untitled" not in table
    assert "| show two things. | chapter 01's cache. |" in table


def test_notebook_map_rejects_missing_folder(tmp_path):
    with pytest.raises(ValueError, match="notebooks_dir"):
        notebook_map(tmp_path / "nope")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebooks_are_named_and_listed_in_readme(path):
    assert NOTEBOOK_PATTERN.match(path.name), f"{path.name} is not NN-kebab-title.ipynb"
    readme = (REPO_ROOT / "README.md").read_text()
    assert path.name in readme, f"README.md does not list {path.name}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebooks_follow_the_template(path):
    nb = json.loads(path.read_text())
    cells = nb["cells"]
    assert cells[0]["cell_type"] == "markdown", "first cell must state the aim"
    first = "".join(cells[0]["source"])
    assert re.search(r"aim", first, re.IGNORECASE), "first cell must contain the Aim"
    code = ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]
    assert code and "%matplotlib inline" in code[0]
    assert "use_style()" in code[0]
    assert not any("pip install" in c or "sys.path" in c for c in code)
    assert path.stat().st_size < 10 * 1024 * 1024
    unexecuted = [i for i, c in enumerate(cells)
                  if c["cell_type"] == "code" and c["source"] and c.get("execution_count") is None]
    assert not unexecuted, f"cells {unexecuted} have no committed outputs (run make notebooks)"
