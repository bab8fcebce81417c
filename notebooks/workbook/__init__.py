"""The workbook's own tools, kept apart from the library: the chapter map, the chapters' checks and the solutions.

``snakelab`` is the library a user installs; this package is what the chapters in
``notebooks/`` need beside it and is not installed. A chapter imports it plainly
(``import workbook``: the kernel's working directory is ``notebooks/``), the tests through
``tests/conftest.py``, which puts ``notebooks/`` on ``sys.path``.

* ``chapters``: the notebook map (``notebook_map``, ``notebook_map_markdown``) and
  ``REPO_ROOT``, re-exported here;
* ``prose_check``: every number a chapter's prose quotes is printed by the chapter, and a
  sentence comparing two of them agrees with them;
* ``readouts``: the small functions that print chapters 00-05's findings from their numbers;
* ``notebook_hygiene``: committed notebooks keep no stale widget state and no long
  functions in cells (``python -m workbook.notebook_hygiene NOTEBOOK...``, run from
  ``notebooks/``, is the clean-up step of ``make notebooks``);
* ``solutions``: the worked solutions of every chapter's exercises
  (``solutions.chapterNN.exercise_K()``).

Examples
--------
>>> from workbook import REPO_ROOT, notebook_map
>>> (REPO_ROOT / "notebooks").is_dir(), notebook_map()[0].number
(True, '00')
"""

from __future__ import annotations

from .chapters import NOTEBOOK_PATTERN, REPO_ROOT, NotebookEntry, notebook_map, notebook_map_markdown

__all__ = ["NOTEBOOK_PATTERN", "REPO_ROOT", "NotebookEntry", "notebook_map", "notebook_map_markdown"]
