"""Figures of the robustness study: each shift's effect against its strength, per variant and segment.

Each function takes the tidy dict of ``snakelab.experiments.robustness_study`` and returns
the ``Figure`` (one panel per shift; the clean error as a dotted line at the left).
"""

from __future__ import annotations

from types import MappingProxyType

import matplotlib.pyplot as plt
import numpy as np

from ..style import segment_color

__all__ = ["METRICS", "plot_robustness", "plot_robustness_segments"]

METRICS = MappingProxyType({"overall": "median error [deg]", "geodesic": "median geodesic error [deg]",
                            "silently_wrong": "frames silently wrong [%]", "flagged": "frames flagged [%]"})
"""What ``plot_robustness`` can draw, with its axis label (read-only)."""

_VARIANT_STYLE = MappingProxyType({"before": ("0.35", "o", "-"), "remedies": ("tab:blue", "s", "-"),
                  "remedies + white balance": ("tab:green", "^", "-"),
                  "randomized": ("tab:orange", "v", "--"), "all": ("tab:purple", "D", "-")})


def _grid(result: dict):
    names = list(result["shifts"])
    cols = min(4, len(names)) or 1
    rows = int(np.ceil(len(names) / cols)) or 1
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 2.6 * rows), squeeze=False,
                             constrained_layout=True)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    return fig, names, axes.ravel()


def _x(strengths):
    """Positions of the strengths: numbers as they are, names (backgrounds) one apart."""
    if all(isinstance(s, (int, float)) for s in strengths):
        return np.asarray(strengths, float), None
    return np.arange(len(strengths), dtype=float), [str(s) for s in strengths]


def plot_robustness(result: dict, metric: str = "overall", variants=None):
    """One panel per shift: ``metric`` against the strength, one line per variant.

    Parameters
    ----------
    result : dict
        From ``experiments.robustness_study``.
    metric : str
        A key of ``METRICS``.
    variants : sequence of str or None
        Variants to draw (default all of the result's).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    ValueError
        An unknown metric.
    """
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {sorted(METRICS)}, got {metric!r}")
    variants = list(result["variants"]) if variants is None else list(variants)
    scale = 100.0 if metric in ("silently_wrong", "flagged") else 1.0
    fig, names, axes = _grid(result)
    for ax, name in zip(axes, names, strict=False):
        entry = result["shifts"][name]
        x, labels = _x(entry["strengths"])
        for v in variants:
            color, marker, ls = _VARIANT_STYLE.get(v, ("k", ".", "-"))
            ax.plot(x, scale * np.asarray(entry[v][metric], float), color=color, marker=marker,
                    linestyle=ls, lw=1.2, ms=4, label=v)
            clean = result["clean"][v][metric] if metric in ("overall", "geodesic") else 0.0
            ax.axhline(scale * clean, color=color, lw=0.8, ls=":")
        if labels:
            ax.set_xticks(x, labels)
        ax.set_title(name.replace("_", " "), fontsize=9)
        ax.set_xlabel(entry["unit"], fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel(METRICS[metric])
    axes[0].legend(fontsize=6, loc="best")
    fig.suptitle(f"{METRICS[metric]} under each shift (dotted: clean frames)", fontsize=10)
    return fig


def plot_robustness_segments(result: dict, variants=("before", "all")):
    """One panel per shift: each segment's median error against the strength, two variants.

    Parameters
    ----------
    result : dict
        From ``experiments.robustness_study``.
    variants : sequence of str
        Drawn solid (the first) and dashed (the second), segments in their marker colours.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    variants = [v for v in variants if v in result["variants"]]
    fig, names, axes = _grid(result)
    for ax, name in zip(axes, names, strict=False):
        entry = result["shifts"][name]
        x, labels = _x(entry["strengths"])
        for j, v in enumerate(variants):
            seg = np.asarray(entry[v]["per_segment"], float)   # (strengths, n_seg)
            for k in range(seg.shape[1]):
                ax.plot(x, seg[:, k], color=segment_color(k), ls="-" if j == 0 else "--", marker=".",
                        lw=1.1, label=f"segment {k + 1}, {v}")
        if labels:
            ax.set_xticks(x, labels)
        ax.set_title(name.replace("_", " "), fontsize=9)
        ax.set_xlabel(entry["unit"], fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("median error per segment [deg]")
    axes[0].legend(fontsize=5, loc="best")
    fig.suptitle(" (solid) vs ".join(variants) + " (dashed): per segment", fontsize=10)
    return fig
