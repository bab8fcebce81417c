"""The workbook's table of contents: the notebook map, read from the notebook files.

``notebook_map()`` lists ``notebooks/NN-kebab-title.ipynb`` in order with the title and
aim taken from each notebook's first markdown cell, so the overview notebook and the
README check never rely on a hand-kept list.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["NOTEBOOK_PATTERN", "REPO_ROOT", "NotebookEntry", "notebook_map", "notebook_map_markdown"]

NOTEBOOK_PATTERN = re.compile(r"^(\d\d[a-z]?)-([a-z0-9]+(?:-[a-z0-9]+)*)\.ipynb$")
"""File names of the chapters: ``NN-kebab-title.ipynb`` (``NN`` may carry a letter, ``02b``)."""

REPO_ROOT = Path(__file__).resolve().parent.parent
"""The repository checkout the package runs from (its ``notebooks/`` is the default folder)."""


@dataclass(frozen=True)
class NotebookEntry:
    """One chapter of the workbook.

    Parameters
    ----------
    number : str
        The chapter's number, e.g. ``"02b"``.
    path : pathlib.Path
        The notebook file.
    title : str
        The first heading of its first markdown cell.
    aim : str
        The paragraph after "Aim" in that cell.

    Examples
    --------
    >>> entries = notebook_map()
    >>> entries[0].number, entries[0].path.name
    ('00', '00-overview.ipynb')
    """

    number: str
    path: Path
    title: str
    aim: str


def _first_markdown(path: Path) -> str:
    with open(path, encoding="utf-8") as fh:
        nb = json.load(fh)
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "markdown":
            src = cell.get("source", "")
            return "".join(src) if isinstance(src, list) else src
    return ""


def _title_and_aim(text: str) -> tuple[str, str]:
    title, aim = "", ""
    lines = [ln.strip() for ln in text.splitlines()]
    for ln in lines:
        if ln.startswith("#"):
            title = ln.lstrip("#").strip()
            break
    for i, ln in enumerate(lines):
        m = re.match(r"^\**aim\**[:.]?\**\s*(.*)$", ln, flags=re.IGNORECASE)
        if m:
            rest = lines[i + 1:]
            first = m.group(1).strip(" *:")
            if not first:  # the aim starts on the next non-empty line
                while rest and not rest[0]:
                    rest = rest[1:]
                first, rest = (rest[0], rest[1:]) if rest else ("", [])
            paragraph = [first]
            for x in rest:  # the aim is the whole paragraph, up to a blank line or heading
                if not x or x.startswith("#"):
                    break
                paragraph.append(x)
            aim = " ".join(paragraph).strip()
            break
    return title, aim


def notebook_map(notebooks_dir: str | Path | None = None) -> list[NotebookEntry]:
    """The ordered chapters found in a folder, with the title and aim of each.

    Parameters
    ----------
    notebooks_dir : str, pathlib.Path or None
        The folder; default the repository's ``notebooks/``.

    Returns
    -------
    list of NotebookEntry
        One entry per file named like ``NOTEBOOK_PATTERN``, in name order.

    Raises
    ------
    ValueError
        The folder does not exist (e.g. an installed package has no ``notebooks/``).
    """
    folder = Path(notebooks_dir) if notebooks_dir is not None else REPO_ROOT / "notebooks"
    if not folder.is_dir():
        raise ValueError(f"notebooks_dir must be an existing folder, got {str(folder)!r}")
    entries = []
    for path in sorted(folder.glob("*.ipynb")):
        m = NOTEBOOK_PATTERN.match(path.name)
        if not m:
            continue
        title, aim = _title_and_aim(_first_markdown(path))
        entries.append(NotebookEntry(m.group(1), path, title or m.group(2), aim))
    return entries


def notebook_map_markdown(notebooks_dir: str | Path | None = None) -> str:
    """The notebook map as a markdown table (file, title, aim).

    Parameters
    ----------
    notebooks_dir : str, pathlib.Path or None
        As for ``notebook_map``.

    Returns
    -------
    str
        The table, one row per chapter.

    Examples
    --------
    >>> notebook_map_markdown().splitlines()[0]
    '| notebook | title | aim |'
    """
    rows = ["| notebook | title | aim |", "|---|---|---|"]
    for e in notebook_map(notebooks_dir):
        rows.append(f"| `{e.path.name}` | {e.title} | {e.aim} |")
    return "\n".join(rows)
