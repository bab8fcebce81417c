"""Figures of chapter 08 (beyond the paper): variants, the distal evidence, the learning curve, a new scene.

Each ``plot_*`` function of a study takes the tidy dict of the matching
``snakelab.experiments.beyond`` study, draws it with labelled axes (degrees, % of length,
seconds, MiB) and returns the ``matplotlib.figure.Figure``. For the theory:
``plot_cascade_flow`` (the cascade's data flow, boxes and arrows) and
``plot_junction_vectors`` (one image with every segment's junction and skew vectors);
``choice_differences`` says in words how two cross-validated choices differ.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import ScalarFormatter

from ..geometry import edge_geometry
from ..style import segment_color
from .images import show_image

__all__ = ["choice_differences", "plot_cascade_flow", "plot_distal", "plot_heldout", "plot_junction_vectors",
           "plot_learning_curve", "plot_variants"]

_FLOW_BOXES = (  # (x, y, text, colour): where each stage of the cascade sits in plot_cascade_flow
    (0.07, 0.80, "stereo images\n(left, right)", "0.85"),
    (0.07, 0.50, "K-means\nsegmentation", "0.85"),
    (0.25, 0.80, "radial descriptor\nof segment k (240-D)", "#cfe0f3"),
    (0.25, 0.50, "junction features\n(median - parent's median,\nmedian - mean) / extent", "#cfe0f3"),
    (0.45, 0.80, "PCA eigen-features\n(level by CV)", "#cfe0f3"),
    (0.45, 0.50, "z-score,\nx junction weight", "#cfe0f3"),
    (0.45, 0.16, "parent rotation $\\hat R^0_{k-1}$\nz-score, x parent weight", "#f6dcc4"),
    (0.66, 0.50, "partitioned cubic RBF\n(segment 1: own model;\n2..n: one shared)", "#d5ecd2"),
    (0.85, 0.50, "relative rotation\n$\\hat S_k$", "#d5ecd2"),
    (0.85, 0.16, "compose\n$\\hat R^0_k = \\hat R^0_{k-1} \\hat S_k$", "#f6dcc4"),
)
_FLOW_ARROWS = ((0, 1), (1, 2), (1, 3), (2, 4), (3, 5), (4, 7), (5, 7), (6, 7), (7, 8), (8, 9), (6, 9))


def plot_cascade_flow(figsize=(12.0, 4.6)):
    """The cascade's data flow for segment ``k``: images to features to the RBF to the composed rotation.

    Boxes for every stage (``_FLOW_BOXES``: the images and their segmentation in grey, the
    segment's own features in blue, the context from the parent in orange, the learned map
    in green) and arrows along the data (``_FLOW_ARROWS``); the composed rotation goes on,
    as the parent of segment ``k + 1`` (dashed arrow). Segment 1's parent is the fixed base
    (identity rotation).

    Parameters
    ----------
    figsize : tuple of float
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
        One axes without ticks: the boxes and arrows.

    Examples
    --------
    >>> fig = plot_cascade_flow()
    >>> sum(t.get_text() != "" for t in fig.axes[0].texts) == len(_FLOW_BOXES) + 1   # the boxes and one caption
    True
    >>> plt.close(fig)
    """
    fig, ax = plt.subplots(figsize=figsize)
    ax.set(xlim=(0, 1), ylim=(0, 1))
    ax.axis("off")
    style = {"ha": "center", "va": "center", "fontsize": 8.5}
    boxes = [ax.text(x, y, text, bbox={"boxstyle": "round,pad=0.5", "fc": colour, "ec": "0.3"}, **style)
             for x, y, text, colour in _FLOW_BOXES]
    fig.canvas.draw()   # the boxes' outlines exist once drawn; the arrows end at them
    for a, b in _FLOW_ARROWS:
        ax.annotate("", xy=(0.5, 0.5), xycoords=boxes[b], xytext=(0.5, 0.5), textcoords=boxes[a],
                    arrowprops={"arrowstyle": "-|>", "color": "0.25", "lw": 1.2, "shrinkA": 2, "shrinkB": 2,
                                "patchA": boxes[a].get_bbox_patch(), "patchB": boxes[b].get_bbox_patch()})
    ax.annotate("", xy=(0.45, 0.03), xytext=(0.85, 0.03),
                arrowprops={"arrowstyle": "-|>", "color": "tab:orange", "ls": "--", "lw": 1.4})
    ax.text(0.65, 0.065, "becomes the parent of segment k + 1", color="tab:orange", **style)
    ax.set_title("the cascade, segment k (k = 1: the parent is the fixed base)")
    return fig


def plot_junction_vectors(ax, image, edges, base, crop=None, skew_scale: float = 5.0):
    """One camera's image with every segment's junction vector and skew vector drawn on it.

    Per segment ``k``, from its edge pixels (``geometry.edge_geometry``: median, mean,
    extent): an arrow from the parent's edge-pixel median (segment 1: ``base``) to the
    segment's (the junction vector), an arrow from the segment's edge-pixel mean to its
    median (the skew), and a dashed circle of radius ``extent`` about the mean (the unit
    both are divided by in ``geometry.junction_features``).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    image : numpy.ndarray, shape (H, W, 3)
        The BGR image.
    edges : snakelab.segmentation.SegmentEdges
        Its edge pixels per segment (``ColorSegmenter.segment_edges``).
    base : array_like, shape (2,)
        The base's image position ``(x, y)`` [px] in this camera (the cascade's ``base_``
        row, or the mean of segment 1's medians over training frames).
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` window of the image.
    skew_scale : float
        The skew arrows are drawn this many times their length (they are a few pixels).

    Returns
    -------
    numpy.ndarray, shape (n_seg, 5)
        The geometry drawn (``edge_geometry``): median x, y, mean x, y, extent [px].
    """
    from matplotlib.patches import Circle

    show_image(ax, image, crop=crop)
    g = edge_geometry(edges)
    parent = np.asarray(base, dtype=float)
    ax.plot(*parent, "*", ms=13, mfc="yellow", mec="k", zorder=5, label="base (learned)")
    for k, row in enumerate(g):
        if not np.isfinite(row).all():
            continue
        c = segment_color(k)
        ax.plot(*edges.points[k].T, ",", color=c, alpha=0.6)
        ax.annotate("", xy=row[:2], xytext=parent, arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 2.2})
        tip = row[2:4] + skew_scale * (row[:2] - row[2:4])
        ax.annotate("", xy=tip, xytext=row[2:4], arrowprops={"arrowstyle": "-|>", "color": "w", "lw": 1.8})
        ax.add_patch(Circle(row[2:4], row[4], fill=False, ls="--", ec=c, lw=1.2))
        ax.plot(*row[:2], "o", ms=5, mfc=c, mec="k", label=f"segment {k + 1}: median, extent circle")
        parent = row[:2]
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return g


def choice_differences(reference, other, names=("segment 1's model", "the distal model")) -> str:
    """How two cross-validated choices of the cascade differ, model by model, in words.

    Parameters
    ----------
    reference, other : sequence of dict
        ``best_params`` of two fits: one ``{parameter: value}`` per model.
    names : sequence of str
        What each model is called.

    Returns
    -------
    str
        For each model, the parameters that differ (``name reference -> other``) or "the
        same", and then which parameters are the same for every model.

    Examples
    --------
    >>> choice_differences([{"n_components": 0.98, "parent_weight": 0.3}],
    ...                    [{"n_components": 0.95, "parent_weight": 0.3}], names=("one model",))
    'one model: n_components 0.98 -> 0.95; the same for every model: parent_weight'
    """
    parts, same = [], None
    for name, a, b in zip(names, reference, other, strict=False):
        diff = [f"{key} {a[key]:g} -> {b.get(key, float('nan')):g}" for key in a if a[key] != b.get(key)]
        parts.append(f"{name}: " + (", ".join(diff) if diff else "the same"))
        equal = {key for key in a if a[key] == b.get(key)}
        same = equal if same is None else same & equal
    return "; ".join(parts) + "; the same for every model: " + (", ".join(sorted(same or ())) or "nothing")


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
        Error and fit time on log-log axes; the peak memory on a linear axis over a log
        axis of frames (a zero peak, below the measurement's resolution, stays visible).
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
    peak = np.array([p["peak_mib"] for p in pts], dtype=float)
    c.plot(n, peak, "o-")   # a linear axis: a peak below the measurement's resolution is 0 and stays visible
    c.set(xscale="log", xlabel="training frames", ylabel="peak memory of the fit [MiB]",
          ylim=(-0.04 * max(float(peak.max()), 1.0), None))   # a little below 0: the zero points show whole
    if np.any(peak == 0):
        c.annotate("0: below what the measurement resolves", xy=(n[int(np.argmax(peak == 0))], 0), xytext=(0.05, 0.55),
                   textcoords="axes fraction", fontsize=8, arrowprops={"arrowstyle": "->", "color": "0.4"})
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
