"""Figures of chapter 08 (beyond the paper): variants, the distal evidence, the learning curve, a new scene.

Each function takes the tidy dict of the matching ``snakelab.experiments.beyond`` study,
draws it with labelled axes (degrees, % of length, seconds, MiB) and returns the
``matplotlib.figure.Figure``.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import ScalarFormatter

from ..style import segment_color

__all__ = ["plot_distal", "plot_heldout", "plot_learning_curve", "plot_variants"]


def _segment_bars(ax, values_by_name: dict, n_seg: int, ylabel: str):
    names = list(values_by_name)
    width = 0.8 / n_seg
    x = np.arange(len(names))
    for k in range(n_seg):
        ax.bar(x + (k - (n_seg - 1) / 2) * width, [values_by_name[n][k] for n in names], width,
               color=segment_color(k), label=f"segment {k + 1}")
    ax.set_xticks(x)
    ax.set_ylabel(ylabel)
    return x


def plot_variants(result: dict, figsize=(11.0, 6.5)):
    """Per-segment median error [deg] and tip error [% of length] of every variant.

    Parameters
    ----------
    result : dict
        From ``experiments.beyond.variants_study``.
    figsize : tuple of float
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: per-axis median error per segment (bars) with the overall median
        (black dots), and the median tip position error.
    """
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=figsize, sharex=True, height_ratios=(2, 1))
    rows = {r["name"]: r for r in result["rows"]}
    n_seg = len(result["rows"][0]["per_segment"])
    x = _segment_bars(ax, {n: r["per_segment"] for n, r in rows.items()}, n_seg, "median error [deg]")
    ax.plot(x, [r["overall"] for r in rows.values()], "ko", label="overall (all axes, all segments)")
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.legend(fontsize=8, ncol=4)
    ax.set_title(f"every idea on the standard split ({result['n_train']} training / "
                 f"{result['n_test']} test frames)")
    tip = [np.nan if r["tip_error_pct_of_length"] is None else r["tip_error_pct_of_length"] for r in rows.values()]
    ax2.bar(x, tip, color="0.4")
    ax2.set_ylabel("tip error [% of length]")
    ax2.set_xticks(x)
    ax2.set_xticklabels(list(rows), rotation=35, ha="right", fontsize=8)
    fig.tight_layout()
    return fig


def plot_distal(result: dict, figsize=(13.0, 7.5)):
    """The evidence why the distal segment is worst, in four panels.

    Parameters
    ----------
    result : dict
        From ``experiments.beyond.distal_study``.
    figsize : tuple of float
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
        Error against own bend and against absolute tilt (paper's method dashed, cascade
        solid); nearest-neighbour rotation distance (absolute vs relative); estimated vs
        true parent and the twist floor.
    """
    fig, axes = plt.subplots(2, 2, figsize=figsize)
    n_seg = len(result["paper_per_segment_deg"])
    titles = ("(a) error against the segment's own bend", "(b) error against its absolute tilt",
              "(c) do near descriptors mean near rotations?", "(d) what the true parent buys; the twist floor")
    for ax, title in zip(axes.flat, titles, strict=True):
        ax.set_title(title, fontsize=10)
    for ax, key, label in ((axes[0, 0], "bend", "own bend theta0 - theta_L [deg]"),
                           (axes[0, 1], "tilt", "absolute tilt of the end tangent [deg]")):
        edges = np.asarray(result[key]["edges_deg"], float)
        mid = 0.5 * (edges[1:] + edges[:-1])
        for k in range(n_seg):
            ax.plot(mid, result[key]["paper"][k], "--", marker=".", color=segment_color(k))
            ax.plot(mid, result[key]["cascade"][k], "-", marker="o", color=segment_color(k),
                    label=f"segment {k + 1}")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.set_xlabel(label)
        ax.set_ylabel("median error [deg]")
        ax.legend(fontsize=8, title="solid: cascade, dashed: paper", title_fontsize=8)
    nn = result["nearest_neighbour"]
    _segment_bars(axes[1, 0], {"absolute R_k": nn["absolute_deg"], "relative R_{k-1}^T R_k": nn["relative_deg"]},
                  n_seg, "rotation distance to the nearest\ntraining descriptor's [deg]")
    axes[1, 0].set_xticklabels(["absolute R_k", "relative R_{k-1}^T R_k"])
    axes[1, 0].legend(fontsize=8)
    o, tw = result["oracle"], result["twist"]
    _segment_bars(axes[1, 1], {"paper's method": result["paper_per_segment_deg"],
                               "cascade, estimated parent": o["estimated_parent_deg"],
                               "cascade, true parent (oracle)": o["true_parent_deg"],
                               "twist floor, own view alone": tw["floor_per_axis_deg"]},
                  n_seg, "median per-axis error [deg]")
    axes[1, 1].set_xticklabels(["paper", "cascade", "true parent", "twist floor"])
    axes[1, 1].set_yscale("symlog", linthresh=0.05)
    fig.tight_layout()
    return fig


def plot_learning_curve(result: dict, figsize=(12.0, 4.2)):
    """Median error, fit time and peak memory against the number of training frames.

    Parameters
    ----------
    result : dict
        From ``experiments.beyond.learning_curve_study`` (or the benchmark script's
        JSON of the same layout).
    figsize : tuple of float
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
        Three log-log panels.
    """
    pts = result["points"]
    n = np.array([p["n_train"] for p in pts])
    fig, (a, b, c) = plt.subplots(1, 3, figsize=figsize)
    a.plot(n, [p["median_error_deg"] for p in pts], "ko-", label="overall")
    seg = np.array([p["per_segment_median_error_deg"] for p in pts])
    for k in range(seg.shape[1]):
        a.plot(n, seg[:, k], ".-", color=segment_color(k), label=f"segment {k + 1}")
    a.set(xscale="log", yscale="log", xlabel="training frames", ylabel="median error [deg]")
    a.legend(fontsize=8)
    b.plot(n, [p["fit_s"] for p in pts], "o-", label="wall")
    if all(p.get("fit_cpu_s") is not None for p in pts):
        b.plot(n, [p["fit_cpu_s"] for p in pts], "s--", label="CPU")
    b.set(xscale="log", yscale="log", xlabel="training frames", ylabel="fit time [s]")
    b.legend(fontsize=8, title="shared machine", title_fontsize=8)
    c.plot(n, [p["peak_mib"] for p in pts], "o-")
    c.set(xscale="log", yscale="log", xlabel="training frames", ylabel="peak memory of the fit [MiB]")
    fig.tight_layout()
    return fig


def plot_heldout(result: dict, figsize=(6.4, 4.0)):
    """Per-segment median error of the default pipeline and the paper's on the held-out scene.

    Parameters
    ----------
    result : dict
        From ``experiments.beyond.heldout_scene_study``.
    figsize : tuple of float
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
        Bars per segment for both pipelines.
    """
    fig, ax = plt.subplots(figsize=figsize)
    n_seg = len(result["default"]["per_segment"])
    _segment_bars(ax, {"StereoPipeline() (cascade)": result["default"]["per_segment"],
                       "StereoPipeline(method='paper')": result["paper"]["per_segment"]},
                  n_seg, "median error [deg]")
    ax.set_xticklabels([f"default: {result['default']['overall']:.2f} overall",
                        f"paper: {result['paper']['overall']:.2f} overall"])
    ax.set_title(f"held-out scene, {result['n_train']} training / {result['n_test']} test frames")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
