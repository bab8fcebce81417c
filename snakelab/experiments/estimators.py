"""Every registered estimator on the standard 50/50 split: one row each in the reproduce table.

One job: the ``estimators`` study. Its units are ``common.fit_unit`` -- the estimator of
each name in ``snakelab.estimation.estimator_names()`` (``make_estimator``: any
scikit-learn regressor, pooled into the frame protocol) fitted on the first 50/50 frame
split of the paper's studies and scored on its test frames -- so registering an estimator
(``estimation.register_estimator``) adds its row, labelled by its registry label; the
paper's estimator on that split is the same unit as in the paper's studies and runs once.

Examples
--------
>>> import numpy as np
>>> from snakelab.engine import Engine
>>> rng = np.random.default_rng(0)
>>> E = rng.uniform(-1.0, 1.0, (40, 3, 3))
>>> H = np.tanh(E @ rng.normal(size=(3, 12)))
>>> r = Engine().run_plan(estimators_plan(H, E, names=("paper",)))
>>> r["names"], r["labels"]
(['paper'], ["the paper's method"])
"""

from __future__ import annotations

from .. import estimation
from ..studies import Study
from .common import estimator_spec, fit_unit, split_random_state, study_inputs, summarize_runs

__all__ = ["STUDY", "TRAIN_FRACTION", "estimators_plan"]

TRAIN_FRACTION = 0.5
"""The training share of the split every estimator is fitted on."""


def estimators_plan(H, E, names=None, seed=0):
    """The plan of the ``estimators`` study: one unit per registered estimator.

    Parameters
    ----------
    H : reference or array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    names : sequence of str or None
        Registered estimator names (None: every one, ``estimation.estimator_names()``).
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the frame split (the paper's studies' first split).

    Yields
    ------
    list of snakelab.engine.Unit
        One ``common.fit_unit`` per estimator; it is sent their results.

    Returns
    -------
    dict
        Lists per estimator: ``names``, ``labels``, ``median_error_deg``,
        ``per_segment_median_error_deg``, ``fit_s``, ``predict_s``; and ``train_fraction``.

    Raises
    ------
    ValueError
        An unregistered name (the message lists the registered ones).
    TypeError
        An estimator whose parameters are not JSON values (``common.estimator_spec``).
    """
    h, e, H_arr, _ = study_inputs(H, E)
    names = list(estimation.estimator_names() if names is None else names)
    specs = [estimator_spec(estimation.make_estimator(n)) for n in names]
    state = split_random_state(seed)
    runs = yield [fit_unit(h, e, TRAIN_FRACTION, 0, state, spec, shape=H_arr.shape) for spec in specs]
    rows = [summarize_runs([run]) for run in runs]
    return {"study": "estimators", "train_fraction": TRAIN_FRACTION, "names": names,
            "labels": [estimation.estimator_entry(n).label for n in names],
            **{key: [row[key] for row in rows] for key in ("median_error_deg", "per_segment_median_error_deg",
                                                           "fit_s", "predict_s")}}


def _estimators(ctx):
    return estimators_plan(ctx.H_ref, ctx.E_ref, seed=ctx.seed)


def _summary(results: dict) -> dict:
    r = results["estimators"]
    return {"estimators": {n: {"label": label, "median_error_deg": float(err), "per_segment_median_error_deg":
                               list(map(float, seg))}
                           for n, label, err, seg in zip(r["names"], r["labels"], r["median_error_deg"],
                                                         r["per_segment_median_error_deg"], strict=True)}}


def _rows(summary: dict) -> list:
    return [(f"estimator {entry['label']}: median error, one 50/50 split [deg]", "-",
             f"{entry['median_error_deg']:.2f} (" + ", ".join(f"{e:.2f}" for e in entry["per_segment_median_error_deg"])
             + ")") for entry in summary.get("estimators", {}).values()]  # none in results made before it


STUDY = Study("estimators", _estimators, lambda ctx: {"estimators": list(estimation.estimator_names()),
                                                      "train_fraction": TRAIN_FRACTION},
              summary=_summary, rows=_rows)
"""Every registered estimator's row, as a study record."""
