"""The workbook's table of contents: the notebook map, read from the notebook files.

``notebook_map()`` lists ``notebooks/NN-kebab-title.ipynb`` in order with the title, the
aim and what the chapter needs (its "**Needs:**" paragraph) taken from each notebook's
first markdown cell, so the overview notebook and the README check never rely on a
hand-kept list, and a chapter added later appears in the map as soon as its file exists.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["COMMITTED_SUMMARY", "NOTEBOOK_PATTERN", "REPO_ROOT", "NotebookEntry", "notebook_map",
           "notebook_map_markdown"]

NOTEBOOK_PATTERN = re.compile(r"^(\d\d[a-z]?)-([a-z0-9]+(?:-[a-z0-9]+)*)\.ipynb$")
"""File names of the chapters: ``NN-kebab-title.ipynb`` (``NN`` may carry a letter, ``02b``)."""

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The repository checkout these tools belong to (its ``notebooks/`` is the default folder)."""

COMMITTED_SUMMARY = REPO_ROOT / "notebooks" / "data" / "reproduce-summary.json"
"""The ``summary.json`` of a full ``make reproduce``, committed for the chapters that show the
paper-scale studies when a clone has no ``results/`` (``notebooks/data/README.md``)."""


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
    needs : str
        The paragraph after "Needs" in that cell (data, caches, run time), or "".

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
    needs: str = ""


def _first_markdown(path: Path) -> str:
    with open(path, encoding="utf-8") as fh:
        nb = json.load(fh)
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "markdown":
            src = cell.get("source", "")
            return "".join(src) if isinstance(src, list) else src
    return ""


def _paragraph(lines: list[str], label: str) -> str:
    """The paragraph that starts with ``**Label:**`` (or ``Label:``), up to a blank line or a heading."""
    for i, ln in enumerate(lines):
        m = re.match(rf"^\**{label}\**[:.]?\**\s*(.*)$", ln, flags=re.IGNORECASE)
        if m:
            rest = lines[i + 1:]
            first = m.group(1).strip(" *:")
            if not first:  # the paragraph starts on the next non-empty line
                while rest and not rest[0]:
                    rest = rest[1:]
                first, rest = (rest[0], rest[1:]) if rest else ("", [])
            paragraph = [first]
            for x in rest:
                if not x or x.startswith("#"):
                    break
                paragraph.append(x)
            return " ".join(paragraph).strip()
    return ""


def _title_and_aim(text: str) -> tuple[str, str]:
    lines = [ln.strip() for ln in text.splitlines()]
    title = next((ln.lstrip("#").strip() for ln in lines if ln.startswith("#")), "")
    return title, _paragraph(lines, "aim")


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
        The folder does not exist.
    """
    folder = Path(notebooks_dir) if notebooks_dir is not None else REPO_ROOT / "notebooks"
    if not folder.is_dir():
        raise ValueError(f"notebooks_dir must be an existing folder, got {str(folder)!r}")
    entries = []
    for path in sorted(folder.glob("*.ipynb")):
        m = NOTEBOOK_PATTERN.match(path.name)
        if not m:
            continue
        text = _first_markdown(path)
        title, aim = _title_and_aim(text)
        needs = _paragraph([ln.strip() for ln in text.splitlines()], "needs")
        entries.append(NotebookEntry(m.group(1), path, title or m.group(2), aim, needs))
    return entries


def notebook_map_markdown(notebooks_dir: str | Path | None = None) -> str:
    """The notebook map as a markdown table (file, title, aim, what it needs).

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
    '| notebook | title | aim | needs |'
    """
    rows = ["| notebook | title | aim | needs |", "|---|---|---|---|"]
    for e in notebook_map(notebooks_dir):
        rows.append(f"| `{e.path.name}` | {e.title} | {e.aim} | {e.needs or '-'} |")
    return "\n".join(rows)
