"""Figures of the robustness study: one grouped bar chart per family of shifts.

Each function takes the tidy dict of ``snakelab.experiments.robustness_study`` and returns
the ``Figure``. A family (``FAMILIES``: what the camera does to the image, what else is in
the scene, marker-coloured distractors, how the rig moved) is one panel; each (shift, strength) setting is one group of
bars, one bar per variant (or per segment). Errors start at 0 deg with the clean error as
a dotted line; silently wrong and flagged frames are counted, each bar labelled "k of n".
"""

from __future__ import annotations

from types import MappingProxyType

import matplotlib.pyplot as plt
import numpy as np

from ..experiments import robustness
from ..style import segment_color

__all__ = ["FAMILIES", "METRICS", "families", "plot_robustness", "plot_robustness_segments"]

METRICS = MappingProxyType({"overall": "median error [deg]", "geodesic": "median geodesic error [deg]",
                            "silently_wrong": "frames silently wrong", "flagged": "frames flagged"})
"""What ``plot_robustness`` can draw, with its axis label (read-only)."""

FAMILIES = robustness.FAMILIES
"""The shift families, each a panel: ``title -> shift names`` (read-only, the study's
``experiments.robustness.FAMILIES``); a shift in none of them is drawn in a last panel, ``other``."""

_SETTING = MappingProxyType({
    "noise": "sigma {} grey", "blur": "sigma {} px", "brightness": "gain {}", "white_balance": "cast s={}",
    "jpeg": "quality {}", "resolution": "{} x res.", "background": "{}", "clutter": "{} objects",
    "near_marker": "{} object(s)", "occlusion": "radius {} mm", "rig_translation": "{} mm",
    "rig_rotation": "{} deg", "camera_rotation": "left, {} deg", "focal_length": "{} x f",
    "principal_point": "{} px", "out_of_frame": "{} out", "distractor_size": "{} px wide",
    "distractor_gap": "gap {} px", "distractor_color": "dist. {}", "distractor_count": "{} objects",
    "distractor_one_camera": "gap {} px"})

_VARIANT_COLOR = MappingProxyType({"default": "tab:red", "paper's preset": "0.35",
                                   "before": "0.55", "remedies": "tab:blue", "remedies + white balance": "tab:green",
                                   "randomized": "tab:orange", "all": "tab:purple"})


def families(result: dict) -> list:
    """The study's settings grouped by family: ``[(title, [(shift, index of strength, tick), ...]), ...]``.

    Parameters
    ----------
    result : dict
        From ``experiments.robustness_study`` (only ``shifts`` is read).

    Returns
    -------
    list of tuple
        Non-empty families in ``FAMILIES`` order, then ``other``; ticks such as
        ``"blur\\nsigma 1.0 px"``.

    Examples
    --------
    >>> families({"shifts": {"blur": {"strengths": [1.0]}, "rig_rotation": {"strengths": [0.5, 1.0]}}})[1]
    ('the rig', [('rig_rotation', 0, 'rig rotation\\n0.5 deg'), ('rig_rotation', 1, 'rig rotation\\n1.0 deg')])
    """
    shifts = result["shifts"]
    known = {name for names in FAMILIES.values() for name in names}
    groups = [*FAMILIES.items(), ("other", tuple(n for n in shifts if n not in known))]
    out = []
    for title, names in groups:
        settings = [(n, i, n.replace("_", " ") + "\n" + _SETTING.get(n, "{}").format(s))
                    for n in names if n in shifts for i, s in enumerate(shifts[n]["strengths"])]
        if settings:
            out.append((title, settings))
    return out


def _panels(groups, n_rows: int, height: float = 2.4):
    """``axes[row, family]``: families side by side, or each its own block of rows when the
    settings would not fit side by side (the full study's 30-odd)."""
    widths = [max(len(settings), 1.5) for _, settings in groups]
    if sum(widths) <= 16:
        fig, axes = plt.subplots(n_rows, len(groups), figsize=(1.5 * sum(widths) + 1.2, height * n_rows + 0.6),
                                 squeeze=False, constrained_layout=True, gridspec_kw={"width_ratios": widths})
        return fig, axes
    fig, stacked = plt.subplots(n_rows * len(groups), 1, figsize=(min(24.0, 1.1 * max(widths) + 1.2),
                                height * n_rows * len(groups) + 0.6), squeeze=False, constrained_layout=True)
    return fig, stacked[:, 0].reshape(len(groups), n_rows).T


def _bars(ax, values, labels, colors, texts=None):
    """Grouped bars: ``values`` (settings, bars); NaN bars drawn as a "NaN" mark at 0."""
    values = np.asarray(values, float)
    n_set, n_bar = values.shape
    width = 0.8 / n_bar
    for j in range(n_bar):
        x = np.arange(n_set) + (j - (n_bar - 1) / 2) * width
        ax.bar(x, np.nan_to_num(values[:, j]), width, color=colors[j], label=labels[j], edgecolor="white", lw=0.4)
        for i in range(n_set):
            text = "NaN" if not np.isfinite(values[i, j]) else (None if texts is None else texts[i][j])
            if text:
                ax.annotate(text, (x[i], np.nan_to_num(values[i, j])), xytext=(0, 2), textcoords="offset points",
                            ha="center", va="bottom", rotation=90, fontsize=6)


def plot_robustness(result: dict, metric="overall", variants=None, family=None):
    """Per shift family a panel of grouped bars, one bar per variant; one row per metric.

    Errors start at 0 deg, with each variant's clean-frame error dotted and each bar labelled
    with its ratio to it; frame counts run from 0 to the study's test frames per setting, each
    bar labelled "k of n".

    Parameters
    ----------
    result : dict
        From ``experiments.robustness_study``.
    metric : str or sequence of str
        Keys of ``METRICS``, one row each.
    variants : sequence of str or None
        Variants to draw (default all of the result's).
    family : str or None
        One family of ``FAMILIES`` alone, one chart (default: every family the result has).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    ValueError
        An unknown metric, a variant the result lacks, or a family it does not have.
    """
    metrics = [metric] if isinstance(metric, str) else list(metric)
    bad = [m for m in metrics if m not in METRICS]
    if bad or not metrics:
        raise ValueError(f"metric must be one or more of {sorted(METRICS)}, got {metric!r}")
    variants = list(result["variants"]) if variants is None else list(variants)
    if missing := [v for v in variants if v not in result["variants"]]:
        raise ValueError(f"variants must be among the result's {list(result['variants'])}, got {missing}")
    groups, n = families(result), int(result["n_test"])
    if family is not None:
        groups = [g for g in groups if g[0] == family]
        if not groups:
            raise ValueError(f"family must be one of the result's {[t for t, _ in families(result)]}, got {family!r}")
    fig, axes = _panels(groups, len(metrics))
    colors = [_VARIANT_COLOR.get(v, f"C{k}") for k, v in enumerate(variants)]
    for r, m in enumerate(metrics):
        for c, (title, settings) in enumerate(groups):
            ax = axes[r, c]
            vals = np.array([[result["shifts"][s][v][m][i] for v in variants] for s, i, _ in settings], float)
            if m in ("overall", "geodesic"):
                clean = np.array([result["clean"][v][m] for v in variants], float)
                texts = [[f"{x / cl:.2f}x" for x, cl in zip(row, clean, strict=True)] for row in vals]
                _bars(ax, vals, variants, colors, texts)
                for cl, col in zip(clean, colors, strict=True):
                    ax.axhline(cl, color=col, ls=":", lw=1)
                top = np.nanmax(np.r_[vals.ravel(), clean, 1.0])
                ax.set_ylim(0, 1.3 * top)
                ax.set_ylabel(METRICS[m] + "\n(bar: x clean, dotted: clean)", fontsize=7)
            else:
                counts = np.rint(vals * n)
                fmt = "{:.0f}" if counts.size > 24 else "{:.0f} of " + str(n)   # dense: the axis says "of n"
                _bars(ax, counts, variants, colors, [[fmt.format(k) for k in row] for row in counts])
                ax.set_ylim(0, 1.3 * n)
                ax.set_yticks(np.linspace(0, n, 5))
                ax.set_ylabel(f"{METRICS[m]} [of {n} per setting]", fontsize=7)
            ax.set_xticks(np.arange(len(settings)), [t for *_, t in settings] if r == len(metrics) - 1 else [])
            ax.set_xlim(-0.6, len(settings) - 0.4)
            ax.tick_params(labelsize=6.5)
            if r == 0:
                ax.set_title(f"shifts of {title}" if title != "other" else "other shifts", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="upper left", title="variant", title_fontsize=7)
    if family is not None:
        fig.suptitle(f"{family}: {n} test frames per setting", fontsize=9)
    fig.supxlabel("shift and its strength (one group of bars per setting)", fontsize=8)
    return fig


def plot_robustness_segments(result: dict, variants=("default", "paper's preset", "before", "all")):
    """Per shift family a panel of grouped bars, one bar per segment; one row per variant.

    Parameters
    ----------
    result : dict
        From ``experiments.robustness_study``.
    variants : sequence of str
        Variants drawn (those the result lacks are skipped), one row each; each segment's
        clean-frame error is a dotted line in its marker colour. A bar beyond four times the
        largest clean error is cut there and labelled with its value.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    ValueError
        None of ``variants`` is in the result.
    """
    variants = [v for v in variants if v in result["variants"]]
    if not variants:
        raise ValueError(f"variants must include one of the result's {list(result['variants'])}")
    groups = families(result)
    n_seg = len(result["clean"][variants[0]]["per_segment"])
    labels, colors = [f"segment {k + 1}" for k in range(n_seg)], [segment_color(k) for k in range(n_seg)]
    fig, axes = _panels(groups, len(variants))
    for r, v in enumerate(variants):
        clean = np.asarray(result["clean"][v]["per_segment"], float)
        for c, (title, settings) in enumerate(groups):
            ax = axes[r, c]
            vals = np.array([result["shifts"][s][v]["per_segment"][i] for s, i, _ in settings], float)
            cap = 4.0 * np.nanmax(np.r_[clean, 0.5])       # a far-off bar is cut there, its value written on it
            texts = [[f"{x:.0f} deg" if x > cap else None for x in row] for row in vals]
            vals = np.where(vals > cap, cap, vals)           # NaN stays NaN
            _bars(ax, vals, labels, colors, texts)
            for cl, col in zip(clean, colors, strict=True):
                ax.axhline(cl, color=col, ls=":", lw=1)
            ax.set_ylim(0, 1.25 * np.nanmax(np.r_[vals.ravel(), clean, 1.0]))
            ax.set_xticks(np.arange(len(settings)), [t for *_, t in settings] if r == len(variants) - 1 else [])
            ax.set_xlim(-0.6, len(settings) - 0.4)
            ax.tick_params(labelsize=6.5)
            ax.set_ylabel(f"{v}:\nmedian error [deg]", fontsize=7)
            if r == 0:
                ax.set_title(f"shifts of {title}" if title != "other" else "other shifts", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="upper left", title="dotted: clean", title_fontsize=7)
    fig.supxlabel("shift and its strength (one group of bars per setting)", fontsize=8)
    return fig
