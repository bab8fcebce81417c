"""Figures of the paper's studies (Figs. 5-7 analogues and beyond), our numbers beside the paper's.

Each function takes the tidy dict returned by the matching ``snakelab.experiments``
function and an ``Axes`` (created when omitted), draws the study with labelled axes
and the paper's reported figures marked, and returns the ``Axes``.
"""

from __future__ import annotations

from types import MappingProxyType

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter, ScalarFormatter

from .. import experiments as _studies
from ..style import segment_color
from . import descriptors as _descriptor_figures

__all__ = ["KERNEL_NAMES", "PAPER_STYLE", "plot_descriptor_comparison", "plot_kernels", "plot_lookup_table",
           "plot_pca_control", "plot_pca_dimensionality", "plot_physics", "plot_stability", "plot_training_size"]

PAPER_STYLE = MappingProxyType({"color": "0.25", "marker": "*", "markersize": 11,
                                "linestyle": "none", "zorder": 5})
"""Marker style of the paper's reported figures (read-only; ``**PAPER_STYLE`` in a plot call)."""


KERNEL_NAMES = MappingProxyType({"thin_plate_spline": "thin-plate\nspline", "multiquadric": "multi-\nquadric",
                                 "inverse_multiquadric": "inverse\nmultiquadric",
                                 "inverse_quadratic": "inverse\nquadratic", "gaussian": "Gaussian",
                                 "linear": "linear", "cubic": "cubic", "quintic": "quintic"})
"""Readable names of ``scipy.interpolate.RBFInterpolator``'s kernels for axis labels (read-only)."""


def _axes(ax, figsize=(6.4, 4.0)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def plot_training_size(result: dict, ax=None, per_segment: bool = True):
    """Fig. 5: median rotational error [deg] against the training fraction [%].

    Parameters
    ----------
    result : dict
        From ``experiments.training_size_study``.
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).
    per_segment : bool
        Also draw each segment's median.

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    ax = _axes(ax)
    frac = 100 * np.asarray(result["fractions"])
    err = np.asarray(result["median_error_deg"])
    std = np.asarray(result["median_error_deg_std"])
    ax.errorbar(frac, err, yerr=std, marker="o", capsize=3, color="k",
                label=f"snakelab, all segments (mean of {result['n_permutations']} permutations)")
    if per_segment:
        seg = np.asarray(result["per_segment_median_error_deg"])
        for k in range(seg.shape[1]):
            ax.plot(frac, seg[:, k], marker=".", lw=1, color=segment_color(k), label=f"segment {k + 1}")
    ax.plot([10], [_studies.PAPER["median_error_deg_at_10pct"]], label="paper: 2.77° at 10 %", **PAPER_STYLE)
    ax.axhline(_studies.PAPER["best_median_error_deg"], color="0.4", ls="--", lw=1, label="paper: best ≈ 1.43°")
    ax.set_xlabel("training data [% of frames]")
    ax.set_ylabel("median rotational error [deg]")
    ax.set_title(f"Training-set size (Fig. 5), {result['n_frames']} frames")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    return ax


def plot_pca_dimensionality(result: dict, ax=None):
    """Fig. 6: median error [deg] against the eigen-feature count, variance annotated.

    Parameters
    ----------
    result : dict
        From ``experiments.pca_dimensionality_study``.
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    ax = _axes(ax)
    dims = np.asarray(result["dims"])
    err = np.asarray(result["median_error_deg"])
    ax.plot(dims, err, marker="o", color="k",
            label=f"snakelab, {int(100 * result['train_fraction'])} % training")
    for d, e, v in zip(dims, err, result["variances"], strict=True):
        ax.annotate(f"{100 * v:.0f}%", (d, e), textcoords="offset points", xytext=(3, 5), fontsize=7)
    fu = result["followup"]
    if fu["median_error_deg"]:
        ax.plot(fu["dims_followup"], fu["median_error_deg"], marker="s", color="tab:red",
                label=f"same settings, {int(100 * fu['train_fraction'])} % training")
    ax.axvline(_studies.PAPER["best_pca_dims"], color="0.4", ls="--", lw=1, label="paper: best ≈ 30 dims (80-85 %)")
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks([t for t in (2, 5, 10, 20, 30, 50, 100, 200) if dims.min() / 1.5 <= t <= dims.max() * 1.5])
    ax.set_xlabel("PCA dimensions kept (eigen-features)")
    ax.set_ylabel("median rotational error [deg]")
    ax.set_title("PCA dimensionality (Fig. 6)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    return ax


def plot_pca_control(result: dict, ax=None):
    """The PCA study's control: error against eigen-features at every training share, with error bars.

    Parameters
    ----------
    result : dict
        From ``experiments.pca_control_study``.
    ax : matplotlib.axes.Axes or None
        Where to draw (created when omitted).

    Returns
    -------
    matplotlib.axes.Axes
        One line per training share; the bars are the spread (std) over the splits.

    Examples
    --------
    >>> r = {"fractions": [0.5, 0.9], "n_permutations": 3, "dims": [[39, 39], [53, 54]],
    ...      "median_error_deg": [[0.94, 0.8], [0.96, 0.81]], "median_error_deg_std": [[0.02, 0.03], [0.01, 0.02]]}
    >>> ax = plot_pca_control(r)
    >>> len(ax.containers)
    2
    >>> plt.close(ax.figure)
    """
    ax = _axes(ax)
    dims, err = np.asarray(result["dims"], float), np.asarray(result["median_error_deg"], float)
    std = np.asarray(result["median_error_deg_std"], float)
    for j, f in enumerate(result["fractions"]):
        ax.errorbar(dims[:, j], err[:, j], yerr=std[:, j], marker="o", capsize=4, label=f"{100 * f:.0f} % training")
    ax.set(xlabel="eigen-features (PCA dimensions)", ylabel="overall median error [deg]",
           title=f"every level at every share, std over {result['n_permutations']} splits")
    ax.legend()
    return ax


def plot_descriptor_comparison(result: dict, ax=None):
    """Sec. V-D: median error per descriptor as points on a log scale, the paper's HoG ~100 deg marked.

    Parameters
    ----------
    result : dict
        From ``experiments.descriptor_comparison``.
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    ax = _axes(ax, (5.0, 3.6))
    names = result["names"]
    err = result["median_error_deg"]
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:purple"][: len(names)]
    x = np.arange(len(names))
    for i, (e, c) in enumerate(zip(err, colors, strict=True)):  # points, not bars: the axis is logarithmic
        ax.plot([i], [e], "o", ms=9, color=c, zorder=4)
        ax.annotate(f"{e:.2f}°", (i, e), textcoords="offset points", xytext=(9, -3), fontsize=8)
    ax.axhline(_studies.PAPER["hog_median_error_deg"], color="0.4", ls="--", lw=1, label="paper: HoG ~100°")
    ax.axhline(_studies.PAPER["best_median_error_deg"], color="0.4", ls=":", lw=1, label="paper: radial ≈ 1.43°")
    ax.set_yscale("log")
    ax.set_xticks(x, names)
    ax.set_xlim(-0.6, len(names) - 0.4)
    ax.set_ylim(0.5, 300)
    ax.set_ylabel("median rotational error [deg] (log scale)")
    ax.set_title("Radial histogram vs HoG (Sec. V-D)")
    ax.legend(fontsize=8, loc="center right")
    return ax


def plot_kernels(result: dict, ax=None):
    """RBF kernels: median error [deg] bars with the fit time [s] written on each.

    Parameters
    ----------
    result : dict
        From ``experiments.kernel_study``.
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    ax = _axes(ax, (6.0, 3.6))
    names = [KERNEL_NAMES.get(k, k.replace("_", " ")) for k in result["kernels"]]
    bars = ax.bar(names, result["median_error_deg"], color="tab:blue")
    ax.bar_label(bars, labels=[f"{e:.2f}°\n{t:.2f} s" for e, t in
                               zip(result["median_error_deg"], result["fit_s"], strict=True)], fontsize=7)
    ax.set_ylabel("median rotational error [deg]")
    ax.set_title("RBF kernel (eq. 12), same splits; label: error and fit time")
    ax.margins(y=0.2)
    return ax


def plot_lookup_table(result: dict, axes=None, *, finer_steps_deg=(1.0,), budget_bytes=None):
    """Look-up table vs RBF: table memory [bytes] against DOF, and the two errors [deg].

    Parameters
    ----------
    result : dict
        From ``experiments.lookup_table_study``.
    axes : sequence of 2 matplotlib.axes.Axes or None
        Where to draw (default: a new figure).
    finer_steps_deg : sequence of float
        Further grid steps [deg] whose full tables are drawn too (same span and
        eigen-features): a table must be about as fine as the accuracy it is to reach.
    budget_bytes : float or None
        A memory budget drawn as a line (e.g. the machine's memory).

    Returns
    -------
    sequence of matplotlib.axes.Axes
        The two axes.
    """
    from ..lookup_table import lookup_table_bytes

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9.5, 3.6))
    ax0, ax1 = axes
    mem = result["memory_vs_dof"]
    ax0.semilogy(mem["dof"], mem["bytes"], marker="o", color="k",
                 label=f"full table, {result['grid_step_deg']:g}° grid, {mem['span_deg']:.0f}° span")
    for step, ls in zip(finer_steps_deg, ("--", "-.", ":"), strict=False):
        finer = [lookup_table_bytes(d, np.radians(step), np.radians(mem["span_deg"]), result["n_components"])
                 for d in mem["dof"]]
        ax0.semilogy(mem["dof"], finer, marker=".", color="0.45", ls=ls, label=f"full table, {step:g}° grid")
    ax0.axhline(result["rbf"]["model_bytes"], color="tab:blue", ls="--", label="RBF inverse map (measured)")
    ax0.axhline(result["lookup_table"]["model_bytes"], color="tab:orange", ls=":",
                label="pruned 3-DOF table (measured)")
    if budget_bytes is not None:
        ax0.axhline(budget_bytes, color="tab:red", lw=1, label=f"{budget_bytes / 1e9:.0f} GB memory")
    ax0.set_xlabel("degrees of freedom tabulated")
    ax0.set_ylabel("memory [bytes]")
    ax0.set_title("Look-up table memory (Sec. III)")
    ax0.legend(fontsize=7)
    names = ["RBF inverse map", "look-up table"]
    vals = [result["rbf"]["median_error_deg"], result["lookup_table"]["median_error_deg"]]
    bars = ax1.bar(names, vals, color=["tab:blue", "tab:orange"])
    ax1.bar_label(bars, fmt="%.2f°", fontsize=8)
    ax1.set_ylabel("median rotational error [deg]")
    ax1.set_title("Accuracy on the same split")
    return axes


def plot_physics(result: dict, ax=None):
    """Per segment: the constant-curvature model's error vs the vision estimator's [deg].

    Parameters
    ----------
    result : dict
        From ``experiments.physics_study``.
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    ax = _axes(ax, (6.4, 3.8))
    n = len(result["model_error_deg_per_segment"])
    x = np.arange(n)
    series = [("model_error_deg_per_segment", "0.6", "constant-curvature model (commanded)"),
              ("vision_error_deg_per_segment", "tab:blue",
               f"vision, trained on {int(result['train_fraction'] * result['n_frames'])} physics frames")]
    if "vision_extra_error_deg_per_segment" in result:
        series.append(("vision_extra_error_deg_per_segment", "tab:green",
                       f"vision, + {result['n_extra_train_frames']} benchmark frames"))
    w = 0.8 / len(series)
    for j, (key, color, label) in enumerate(series):
        bars = ax.bar(x + (j - (len(series) - 1) / 2) * w, result[key], w, color=color, label=label)
        ax.bar_label(bars, fmt="%.1f", fontsize=7)
    ax.set_xticks(x, [f"segment {k + 1}" for k in range(n)])
    ax.set_ylabel("median geodesic error [deg]")
    ax.set_title("Physics-perturbed shapes: model vs vision")
    ax.legend(fontsize=8)
    return ax


def plot_stability(result: dict, ax=None):
    """Fig. 7: percent difference [%] against centre noise [px], mean over segment views.

    The same argument order as ``plotting.descriptors.plot_stability``.

    Parameters
    ----------
    result : dict
        From ``experiments.stability_study`` (``noise_levels``, ``mean_pd``, ``std_pd``,
        ``n_examples``, ``n_trials``, ``slope``, ``intercept``).
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    ax = _axes(ax)
    shown = {**result, "n_trials": f"{result['n_examples']} segment views x {result['n_trials']}"}
    _descriptor_figures.plot_stability(shown, ax, band_label="±1 standard deviation over the segment views")
    ax.set_title("Descriptor stability (Fig. 7)")
    return ax
