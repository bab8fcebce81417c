"""Keeps the committed notebooks clean: widget state only for shown widgets, chapters without long functions.

One job: the checks and the clean-up ``make notebooks`` applies after executing the
chapters, and that the tests run on every committed notebook.

* ``stale_widget_models(nb)`` / ``strip_stale_widgets(nb)``: executing a notebook saves
  the state of every widget alive in the kernel in the notebook's metadata, including the
  progress bars of ``tqdm.auto`` that no output shows any more. Only models reachable
  from a widget view that an output displays (an explorer) are kept; with none, the
  ``widgets`` metadata goes.
* ``long_functions(source, max_lines)``: functions and lambdas a code cell defines that
  are longer than ``max_lines`` lines -- experiment logic belongs in the package.
* ``python -m workbook.notebook_hygiene NOTEBOOK...`` (from ``notebooks/``) strips stale widget state in place.

Examples
--------
>>> nb = {"cells": [], "metadata": {"widgets": {WIDGET_STATE: {"state": {"a1": {"state": {}}}}}}}
>>> sorted(stale_widget_models(nb)), strip_stale_widgets(nb), "widgets" in nb["metadata"]
(['a1'], 1, False)
>>> long_functions("def f(x):\\n    return x\\n")
[]
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

__all__ = ["WIDGET_STATE", "WIDGET_VIEW", "clean_notebook", "long_functions", "main", "shown_widget_models",
           "stale_widget_models", "strip_stale_widgets"]

WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
"""The notebook-metadata key of saved widget state."""

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
"""The output mimetype that displays a widget."""


def _state(nb: dict) -> dict:
    return nb.get("metadata", {}).get("widgets", {}).get(WIDGET_STATE, {}).get("state", {})


def shown_widget_models(nb: dict) -> set[str]:
    """The widget models an output of the notebook displays, and every model they refer to.

    Parameters
    ----------
    nb : dict
        The notebook's JSON.

    Returns
    -------
    set of str
        Model ids reachable (through ``"IPY_MODEL_<id>"`` references in the saved state)
        from the widget views of the outputs.

    Examples
    --------
    >>> view = {"output_type": "display_data", "data": {WIDGET_VIEW: {"model_id": "b"}}}
    >>> state = {"b": {"state": {"children": ["IPY_MODEL_c"]}}, "c": {"state": {}}, "d": {"state": {}}}
    >>> nb = {"cells": [{"cell_type": "code", "outputs": [view]}],
    ...       "metadata": {"widgets": {WIDGET_STATE: {"state": state}}}}
    >>> sorted(shown_widget_models(nb))
    ['b', 'c']
    """
    state = _state(nb)
    todo = [out["data"][WIDGET_VIEW]["model_id"]
            for cell in nb.get("cells", []) for out in cell.get("outputs", [])
            if WIDGET_VIEW in out.get("data", {})]
    seen: set[str] = set()
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        text = json.dumps(state.get(model, {}))
        todo += [ref.split('"')[0] for ref in text.split('"IPY_MODEL_')[1:]]
    return seen


def stale_widget_models(nb: dict) -> set[str]:
    """Saved widget models no output shows (e.g. finished ``tqdm`` progress bars).

    Parameters
    ----------
    nb : dict
        The notebook's JSON.

    Returns
    -------
    set of str
        Their model ids.
    """
    return set(_state(nb)) - shown_widget_models(nb)


def strip_stale_widgets(nb: dict) -> int:
    """Remove the saved state of widgets no output shows, in place.

    Parameters
    ----------
    nb : dict
        The notebook's JSON (changed in place).

    Returns
    -------
    int
        How many models were removed; with none left, the ``widgets`` metadata is removed too.
    """
    stale = stale_widget_models(nb)
    state = _state(nb)
    for model in stale:
        del state[model]
    if "widgets" in nb.get("metadata", {}) and not state:
        del nb["metadata"]["widgets"]
    return len(stale)


def long_functions(source: str, max_lines: int = 4) -> list[tuple[str, int]]:
    """Functions (and lambdas) a code cell defines that span more than ``max_lines`` lines.

    Parameters
    ----------
    source : str
        The cell's code (IPython magics and shell lines are skipped).
    max_lines : int
        Longest allowed definition, its ``def`` line included.

    Returns
    -------
    list of tuple
        ``(name, lines)`` of each longer definition.

    Examples
    --------
    >>> long_functions("def f(x):\\n    a = x\\n    b = a\\n    c = b\\n    return c\\n", max_lines=3)
    [('f', 5)]
    """
    lines = [ln for ln in source.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    tree = ast.parse("\n".join(lines))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            n = node.end_lineno - node.lineno + 1
            if n > max_lines:
                out.append((getattr(node, "name", "<lambda>"), n))
    return out


def clean_notebook(path) -> int:
    """Strip stale widget state from a notebook file, rewriting it only when something changed.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.ipynb`` file.

    Returns
    -------
    int
        Widget models removed.
    """
    import nbformat

    path = Path(path)
    nb = json.loads(path.read_text(encoding="utf-8"))
    removed = strip_stale_widgets(nb)
    if removed:
        text = nbformat.writes(nbformat.from_dict(nb))
        path.write_text(text if text.endswith("\n") else text + "\n", encoding="utf-8")
    return removed


def main(argv=None) -> int:
    """Command line: strip stale widget state from the notebooks named.

    Parameters
    ----------
    argv : list of str or None
        Notebook paths (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (0).
    """
    for name in sys.argv[1:] if argv is None else argv:
        removed = clean_notebook(name)
        if removed:
            print(f"{name}: removed the state of {removed} widget models no output shows")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
