"""Choosing hyperparameters by cross-validation over frames: the folds and a coordinate-wise grid search.

One job: the search the cascade (``snakelab.cascade``) runs on its training frames for
the parameters left as ``"cv"``. ``frame_folds`` splits the frames (not the segment
samples: a frame's segments stay together, as a validation frame goes through the whole
cascade) with ``sklearn.model_selection.KFold``; ``coordinate_search`` moves one
coordinate at a time to the grid value with the lowest validation error.

Examples
--------
>>> [len(val) for _, val in frame_folds(20, 2, None, 0)]
[10, 10]
>>> best, log = coordinate_search({"a": 0.5}, [("a",)], {("a",): (0.25, 0.5, 1.0)}, lambda p: abs(p["a"] - 1))
>>> best, log["score"]
({'a': 1.0}, [0.5, 0.75, 0.0])
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from sklearn.model_selection import KFold

__all__ = ["CASCADE_VARIANCES", "CASCADE_WEIGHTS", "MIN_FOLD_FRAMES", "coordinate_search", "frame_folds",
           "grid_start"]

CASCADE_VARIANCES = (0.9, 0.95, 0.98)
"""PCA variance fractions the cross-validation of ``n_components="cv"`` chooses from."""

CASCADE_WEIGHTS = (0.15, 0.3, 0.6)
"""Context weights (in units of the first eigen-feature's spread) that ``"cv"`` chooses from."""

MIN_FOLD_FRAMES = 4
"""Fewer frames per fold than this: no cross-validation (the middle of each grid is taken)."""


def grid_start(options: dict) -> dict:
    """The options with every ``"cv"`` one at the middle of its grid.

    Parameters
    ----------
    options : dict
        ``n_components``, ``parent_weight`` and ``junction_weight``: a value or ``"cv"``.

    Returns
    -------
    dict
        The same keys; ``CASCADE_VARIANCES[1]`` or ``CASCADE_WEIGHTS[1]`` for ``"cv"``.

    Examples
    --------
    >>> grid_start({"n_components": "cv", "parent_weight": 0.0, "junction_weight": "cv"})
    {'n_components': 0.95, 'parent_weight': 0.0, 'junction_weight': 0.3}
    """
    middle = {"n_components": CASCADE_VARIANCES[1]}
    return {k: (middle.get(k, CASCADE_WEIGHTS[1]) if isinstance(v, str) and v == "cv" else v)
            for k, v in options.items()}


def frame_folds(n_frames: int, n_splits: int, max_frames, random_state: int):
    """Training and validation frames of each fold, or None when there are too few frames.

    Parameters
    ----------
    n_frames : int
        Training frames.
    n_splits : int >= 2
        Folds (``KFold``, shuffled).
    max_frames : int or None
        Cross-validate on at most this many frames (a random subset seeded by
        ``random_state``, so the search costs the same beyond it); None: all.
    random_state : int
        Seed of the subset and of the folds.

    Returns
    -------
    list of (numpy.ndarray, numpy.ndarray) or None
        Frame indices ``(train, val)`` per fold; None with fewer than
        ``n_splits * MIN_FOLD_FRAMES`` frames.

    Examples
    --------
    >>> frame_folds(7, 2, None, 0) is None
    True
    """
    if n_frames < n_splits * MIN_FOLD_FRAMES:
        return None
    rows = np.arange(n_frames)
    if max_frames is not None and n_frames > max_frames:
        rows = np.sort(np.random.default_rng(random_state).choice(rows, max_frames, replace=False))
    splitter = KFold(n_splits=n_splits, shuffle=True, random_state=random_state)
    return [(rows[train], rows[val]) for train, val in splitter.split(rows)]


def coordinate_search(start: dict, coords: list, grids: dict, score: Callable[[dict], float]):
    """Coordinate-wise grid search: each coordinate in turn moves to its best grid value.

    Parameters
    ----------
    start : dict
        The starting parameters (scored first).
    coords : list of tuple of str
        The coordinates in order; the names of one tuple are set together (one value).
    grids : dict
        Tuple of names -> the grid values of that coordinate.
    score : callable
        ``score(params) -> float``, lower is better (``inf``: the candidate failed).

    Returns
    -------
    best : dict
        The parameters with the lowest score (the first of equal ones).
    log : dict
        ``params`` (the searched names of every candidate, in order) and ``score``.

    Examples
    --------
    >>> coordinate_search({"a": 1, "b": 1}, [], {}, lambda p: 0.0)
    ({'a': 1, 'b': 1}, {'params': [{}], 'score': [0.0]})
    """
    searched = [name for c in coords for name in c]
    log: dict = {"params": [], "score": []}

    def logged(params):
        value = score(params)
        log["params"].append({k: params[k] for k in searched})
        log["score"].append(value)
        return value

    best, best_score = start, logged(start)
    for names in coords:
        origin = best
        for v in grids[names]:
            if v == origin[names[0]]:
                continue
            cand = {**origin, **dict.fromkeys(names, v)}
            value = logged(cand)
            if value < best_score:
                best, best_score = cand, value
    return best, log
