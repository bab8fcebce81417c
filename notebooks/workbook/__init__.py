"""The workbook's own tools, kept apart from the library: the chapter map, the chapters' checks and the solutions.

``snakelab`` is the library a user installs; this package is what the chapters in
``notebooks/`` need beside it and is not installed. A chapter imports it plainly
(``import workbook``: the kernel's working directory is ``notebooks/``), the tests through
``tests/conftest.py``, which puts ``notebooks/`` on ``sys.path``.

* ``chapters``: the notebook map (``notebook_map``, ``notebook_map_markdown``) and
  ``REPO_ROOT``, re-exported here;
* ``prose_check``: every number a chapter's prose quotes is printed by the chapter;
* ``notebook_hygiene``: committed notebooks keep no stale widget state and no long
  functions in cells (``python -m workbook.notebook_hygiene NOTEBOOK...``, run from
  ``notebooks/``, is the clean-up step of ``make notebooks``);
* ``solutions``: the worked solutions of every chapter's exercises
  (``solutions.chapterNN.exercise_K()``);
* ``running_as_notebook``: False when the chapters run as tests (the environment variable
  ``TEST_ENV_VAR`` is set to ``1``, as ``notebooks/conftest.py`` does under nbval), so that a
  chapter's long study runs at a smaller size there and at full size for a reader.

Examples
--------
>>> from workbook import REPO_ROOT, notebook_map
>>> (REPO_ROOT / "notebooks").is_dir(), notebook_map()[0].number
(True, '00')
"""

from __future__ import annotations

import os

from .chapters import NOTEBOOK_PATTERN, REPO_ROOT, NotebookEntry, notebook_map, notebook_map_markdown

__all__ = ["NOTEBOOK_PATTERN", "REPO_ROOT", "TEST_ENV_VAR", "NotebookEntry", "notebook_map", "notebook_map_markdown",
           "running_as_notebook"]

TEST_ENV_VAR = "SNAKELAB_CHAPTER_TEST"
"""The environment variable that marks a test run of the chapters (``1``: running under nbval)."""

running_as_notebook = os.environ.get(TEST_ENV_VAR, "0") != "1"
"""Whether the chapters run for a reader (True) or as tests (False): read once, at import."""
