"""Figures of chapter 04 (descriptors): radial bins over edge points, histograms, stability, HoG.

Every function draws on a given ``Axes`` and returns it; axes carry units (pixels,
degrees, percent). Images are BGR (OpenCV) and are shown as RGB.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import descriptors as D
from .images import show_image

__all__ = ["centre_shift_figure", "plot_descriptor_change", "plot_hog", "plot_radial_bins", "plot_radial_histogram",
           "plot_rule_curves", "plot_smoothing_tradeoff", "plot_stability", "plot_sweep_components",
           "radial_bins_figure", "stability_figure"]


def plot_radial_bins(ax, points, n_bins: int = 14, center=None, image=None, *,
                     color="yellow", pad: float = 5.0, label_bins: bool = True,
                     point_size: float = 3.0, center_label: str = "median centre"):
    """The paper's Fig. 4: the edge points of a segment and the radial bins about their centre.

    Bin ``i``'s boundary rays are drawn from the centre; with ``label_bins`` the bins are
    numbered.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    points : array_like, shape (n, 2)
        Pixel ``(x, y)`` edge points.
    n_bins : int
        Bins drawn, in ``[2, 3600]``.
    center : array_like, shape (2,), optional
        Default: the points' median.
    image : numpy.ndarray, shape (H, W, 3), uint8, optional
        BGR image drawn underneath (the view is zoomed on the points).
    color : str
        Colour of the points.
    pad : float
        Margin [px] around the fan of bins.
    label_bins : bool
        Number the bins.
    point_size : float
        Marker size.
    center_label : str
        Legend label of the centre's marker.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        On a bad ``n_bins``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> _ = plot_radial_bins(ax, [[0.0, 0.0], [10.0, 5.0], [4.0, 9.0]], n_bins=8)
    >>> len(ax.texts)
    8
    >>> plt.close(fig)
    """
    n_bins = D.check_n_bins(n_bins)
    pts = np.asarray(points, dtype=float)
    c = np.median(pts, axis=0) if center is None else np.asarray(center, dtype=float)
    radius = 1.05 * np.max(np.hypot(*(pts - c).T)) if len(pts) else pad
    lo, hi = c - radius - pad, c + radius + pad  # the whole fan of bins
    if image is not None:
        show_image(ax, image)
    ax.scatter(pts[:, 0], pts[:, 1], s=point_size, c=color, lw=0, label="edge points")
    for a in D.bin_edges(n_bins)[:-1]:
        ax.plot([c[0], c[0] + radius * np.cos(a)], [c[1], c[1] + radius * np.sin(a)],
                color="0.25", lw=0.8, alpha=0.8)
    if label_bins:
        for i, a in enumerate(D.bin_centers(n_bins)):
            ax.text(c[0] + 0.8 * radius * np.cos(a), c[1] + 0.8 * radius * np.sin(a), str(i),
                    ha="center", va="center", fontsize=7, color="0.1")
    ax.plot(*c, marker="+", color="k", ms=10, mew=2, label=center_label)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])  # image coordinates: y down
    ax.set_aspect("equal")
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    ax.grid(False)
    return ax


def plot_radial_histogram(ax, hist, *, label=None, color=None, kind="step", **kwargs):
    """A radial histogram against the bin-centre angle [deg].

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    hist : array_like, shape (n_bins,)
        One camera's histogram.
    label : str or None
        Legend label of the histogram (None: no legend entry).
    color : color or None
        Any matplotlib colour (None: the next colour of the axes' cycle).
    kind : {"step", "bar"}
        Stairs or bars.
    **kwargs
        Passed to ``ax.stairs`` / ``ax.bar``.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        On an unknown ``kind``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> _ = plot_radial_histogram(ax, np.ones(12), kind="bar")
    >>> len(ax.patches), [float(v) for v in ax.get_xlim()]
    (12, [-180.0, 180.0])
    >>> plt.close(fig)
    """
    h = np.asarray(hist, dtype=float)
    centers = np.degrees(D.bin_centers(h.shape[-1]))
    width = 360.0 / h.shape[-1]
    if kind == "bar":
        ax.bar(centers, h, width=width, color=color, label=label, **kwargs)
    elif kind == "step":
        ax.stairs(h, np.degrees(D.bin_edges(h.shape[-1])), color=color, label=label, **kwargs)
    else:
        raise ValueError(f"kind must be 'step' or 'bar', got {kind!r}")
    ax.set_xlim(-180, 180)
    ax.set_xticks(np.arange(-180, 181, 90))
    ax.set_xlabel("angle about the centre [deg] (0 = right, +90 = down)")
    ax.set_ylabel("votes [edge pixels]")
    return ax


def plot_stability(result, ax=None, *, paper=D.PAPER_STABILITY, label="snakelab",
                   color="tab:blue", show_fit=True, band_label="±1 standard deviation over the trials"):
    """The paper's Fig. 7: mean percent difference against centre noise, with the best fit.

    The same argument order as ``plotting.experiments.plot_stability`` (the study's
    result first, then the axes).

    Parameters
    ----------
    result : dict
        From ``descriptors.descriptor_stability`` (``noise_levels``, ``mean_pd``,
        ``std_pd``, ``n_trials``, ``slope``, ``intercept``); the band is +-1 standard
        deviation over the trials.
    ax : matplotlib.axes.Axes or None
        Where to draw (default: a new figure).
    paper : Mapping or None
        The paper's two reported points and slope (keys ``pd_0.5px``, ``pd_2px``,
        ``slope``; default ``descriptors.PAPER_STABILITY``; None to omit).
    label : str
        Legend label of this result (followed by its number of trials).
    color : color
        Any matplotlib colour, for the points, the band and the fitted line.
    show_fit : bool
        Draw the least-squares line.
    band_label : str
        Legend label of the shaded band (what its spread is taken over).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> a = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    >>> r = D.descriptor_stability(np.c_[30 * np.cos(a), 10 * np.sin(a)], rng=0, n_trials=5)
    >>> ax = plot_stability(r)
    >>> ax.get_xlabel()
    'centre noise (std per axis) [px]'
    >>> plt.close(ax.figure)
    """
    if ax is None:
        _, ax = plt.subplots()
    x, y, s = (np.asarray(result[k], dtype=float) for k in ("noise_levels", "mean_pd", "std_pd"))
    ax.fill_between(x, y - s, y + s, color=color, alpha=0.15, lw=0, label=band_label)
    ax.plot(x, y, "o", color=color, ms=4, label=f"{label} (mean of {result['n_trials']} trials)")
    if show_fit:
        xx = np.linspace(0, x.max(), 50)
        ax.plot(xx, result["slope"] * xx + result["intercept"], "-", color=color, lw=1.2,
                label=f"best fit: {result['slope']:.1f} %/px, intercept "
                      f"{result['intercept']:.1f} %")
    if paper is not None:
        ax.plot([0.5, 2.0], [paper["pd_0.5px"], paper["pd_2px"]], "s", color="k", ms=6, mfc="none",
                label=f"paper: {paper['pd_0.5px']} % at 0.5 px, {paper['pd_2px']} % at 2 px "
                      f"(slope {paper['slope']} %/px)")
    ax.set_xlim(0, x.max() * 1.03)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("centre noise (std per axis) [px]")
    ax.set_ylabel("percent difference PD [%]")
    ax.legend(fontsize=8, loc="upper left")
    return ax


def plot_hog(ax, patch, hog_image, *, title=None):
    """A segment's gray window with its HoG cells drawn over it (skimage's visualisation).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    patch : array_like, shape (window, window)
        The gray window (``descriptors.segment_window``).
    hog_image : array_like or None
        skimage's HoG picture (``hog_descriptor(..., visualize=True)``).
    title : str or None
        Axes title.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    ax.imshow(patch, cmap="gray", interpolation="nearest")
    if hog_image is not None:
        shown = np.ma.masked_less_equal(hog_image, 0.15 * hog_image.max())
        ax.imshow(shown, cmap="autumn", alpha=0.75, interpolation="nearest")
    ax.set_xlabel("window x [px]")
    ax.set_ylabel("window y [px]")
    ax.grid(False)
    if title:
        ax.set_title(title)
    return ax


def plot_descriptor_change(ax, rotation_deg, changes: dict, *, floors: dict | None = None,
                           xlabel="rotation [deg]"):
    """Relative descriptor change against a rotation, one line per descriptor.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    rotation_deg : array_like, shape (n,)
        The rotations [deg].
    changes : dict
        ``{descriptor name: (n,) relative changes}``.
    floors : dict or None
        A noise floor per descriptor (same keys), drawn dashed.
    xlabel : str
        Label of the rotation axis.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, values) in enumerate(changes.items()):
        c = colors[i % len(colors)]
        ax.plot(rotation_deg, values, "o-", ms=3, color=c, label=name)
        if floors is not None and name in floors:
            ax.axhline(floors[name], color=c, ls="--", lw=1, label=f"noise floor: {floors[name]:.2f}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"relative change $\|H - H_0\| / \|H_0\|$")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    return ax


def stability_figure(results: dict, *, paper=D.PAPER_STABILITY, figsize=(7.0, 4.2)):
    """One Fig. 7-style axes with several stability results.

    Parameters
    ----------
    results : dict
        ``{label: result of descriptor_stability}``.
    paper : Mapping or None
        The paper's figures, drawn once (default ``descriptors.PAPER_STABILITY``; None to
        omit).
    figsize : tuple of float
        Figure size [inch].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    ax : matplotlib.axes.Axes
        Its axes.
    """
    fig, ax = plt.subplots(figsize=figsize)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, res) in enumerate(results.items()):
        plot_stability(res, ax, paper=paper if i == 0 else None, label=name,
                       color=colors[i % len(colors)])
    return fig, ax


def plot_smoothing_tradeoff(axes, result):
    """The smoothing trade-off: centre-noise and turn changes against sigma, and their ratio.

    Parameters
    ----------
    axes : sequence of 2 matplotlib.axes.Axes
        Left: both relative changes; right: turn / noise.
    result : dict
        From ``experiments.smoothing_tradeoff``.

    Returns
    -------
    sequence of matplotlib.axes.Axes
        ``axes``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, axes = plt.subplots(1, 2)
    >>> r = {"sigmas": [0, 1], "noise_change": [0.2, 0.1], "turn_change": [0.2, 0.15], "ratio": [1.0, 1.5],
    ...      "turn_deg": 3.0, "noise_px": 1.0}
    >>> [ax.get_title() for ax in plot_smoothing_tradeoff(axes, r)]
    ['what moves the histogram', 'signal to noise']
    >>> plt.close(fig)
    """
    sig = np.asarray(result["sigmas"], dtype=float)
    ax0, ax1 = axes
    ax0.plot(sig, result["noise_change"], "o-", label=f"{result['noise_px']:g} px centre noise")
    ax0.plot(sig, result["turn_change"], "s-", label=rf"{result['turn_deg']:g}° turn of the segment's $\delta_k$")
    ax0.set_xlabel(r"$\sigma$ [bins of 3°]")
    ax0.set_ylabel(r"relative change $\|H - H_0\| / \|H_0\|$")
    ax0.set_ylim(bottom=0)
    ax0.set_title("what moves the histogram")
    ax0.legend(fontsize=8)
    ax1.plot(sig, result["ratio"], "o-", color="k")
    ax1.set_xlabel(r"$\sigma$ [bins of 3°]")
    ax1.set_ylabel("turn / centre-noise change")
    ax1.set_title("signal to noise")
    return axes


def plot_rule_curves(ax, results: dict):
    """Percent difference against centre noise (log scale) for each empty-bin rule, slope in the key.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    results : dict
        Rule name -> ``descriptors.descriptor_stability`` result (``experiments.empty_bin_rules``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> r = {"floor": {"noise_levels": [0.5, 2.0], "mean_pd": [5.0, 12.0], "slope": 4.7}}
    >>> [t.get_text() for t in plot_rule_curves(ax, r).get_legend().get_texts()]
    ['floor: 4.7 %/px']
    >>> plt.close(fig)
    """
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, r) in enumerate(results.items()):
        ax.plot(r["noise_levels"], r["mean_pd"], "o-", ms=3, color=colors[i % len(colors)],
                label=f"{name}: {r['slope']:.1f} %/px")
    ax.set_xlabel("centre noise (std per axis) [px]")
    ax.set_ylabel("percent difference PD [%] (log scale)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    return ax


def plot_sweep_components(axes, sweep: dict):
    """The left camera's radial histogram and HoG of one segment, turn by turn (one row per turn).

    Parameters
    ----------
    axes : sequence of 2 matplotlib.axes.Axes
        Radial histogram, HoG.
    sweep : dict
        From ``experiments.descriptor_turn_sweep``.

    Returns
    -------
    sequence of matplotlib.axes.Axes
        ``axes``.
    """
    turns = np.asarray(sweep["turns_deg"], dtype=float)
    edges = np.r_[turns, turns[-1] + (turns[-1] - turns[-2] if len(turns) > 1 else 1.0)]
    k = sweep["segment"]
    for ax, key, name, unit in ((axes[0], "radial_left", "radial histogram", "votes [edge pixels]"),
                                (axes[1], "hog_left", "HoG", "block-normalised gradient")):
        block = np.asarray(sweep[key], dtype=float)
        mesh = ax.pcolormesh(np.arange(block.shape[1] + 1), edges, block, cmap="magma", shading="flat")
        ax.figure.colorbar(mesh, ax=ax, label=unit, fraction=0.05)
        ax.set_ylim(edges[-1], edges[0])
        ax.set_xlabel("descriptor component")
        ax.set_ylabel(rf"turn of $\delta_{k}$ [deg]")
        ax.set_title(f"{name}, left camera, segment {k}")
        ax.grid(False)
    return axes


def radial_bins_figure(points, image, color=None, n_coarse: int = 14, n_bins: int = D.DEFAULT_N_BINS):
    """The paper's Fig. 4 and the histograms it leads to: coarse and fine radial bins over a segment.

    Top: the edge pixels over the image with ``n_coarse`` bins (numbered, as the paper draws
    them) and with ``n_bins``; bottom: their hard ``n_coarse``-bin counts and the
    ``n_bins``-bin histogram with the default Gaussian votes.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        The segment's edge pixels (x, y).
    image : ndarray
        The BGR image they come from.
    color : color or None
        The segment's colour for the histograms.
    n_coarse : int
        Bins of the explanatory picture.
    n_bins : int
        Bins of the descriptor.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : ndarray of matplotlib.axes.Axes
        Its 2 x 2 axes.
    """
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), gridspec_kw={"height_ratios": [3, 2]})
    plot_radial_bins(axes[0, 0], points, n_bins=n_coarse, image=image)
    axes[0, 0].set_title(f"{n_coarse} bins (the paper's picture)")
    plot_radial_bins(axes[0, 1], points, n_bins=n_bins, image=image, label_bins=False)
    axes[0, 1].set_title(f"{n_bins} bins")
    plot_radial_histogram(axes[1, 0], D.radial_histogram(points, n_bins=n_coarse, sigma=0), kind="bar",
                          color=color, edgecolor="k")
    axes[1, 0].set_title(f"{n_coarse} bins, hard votes")
    plot_radial_histogram(axes[1, 1], D.radial_histogram(points, n_bins=n_bins), color=color)
    axes[1, 1].set_title(rf"{n_bins} bins, Gaussian votes ($\sigma$ = {D.DEFAULT_SIGMA:g} bin)")
    fig.tight_layout()
    return fig, axes


def centre_shift_figure(points, shift, xlim=(-60, 150)):
    """The histogram about the median centre and about a shifted one: hard, Gaussian and sub-bin votes.

    Each panel's title gives the percent difference of eq. (19) (floored denominators)
    between the two histograms.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Edge pixels (x, y).
    shift : array_like, shape (2,)
        The centre's offset [px].
    xlim : tuple of float
        The bin-angle range shown [deg].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    pd : list of float
        The percent difference of each panel (hard, Gaussian, sub-bin) [%].
    """
    c0 = np.median(np.asarray(points, dtype=float), axis=0)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
    panels = [(0.0, False, "hard votes"), (1.0, False, r"Gaussian votes, $\sigma$ = 1"),
              (1.0, True, r"sub-bin Gaussian votes, $\sigma$ = 1")]
    pd = []
    for ax, (sigma, subbin, name) in zip(axes, panels, strict=True):
        h0 = D.radial_histogram(points, sigma=sigma, center=c0, subbin=subbin)
        h1 = D.radial_histogram(points, sigma=sigma, center=c0 + np.asarray(shift, dtype=float), subbin=subbin)
        plot_radial_histogram(ax, h0, label="median centre", color="k")
        plot_radial_histogram(ax, h1, label=f"centre + {np.hypot(*shift):g} px", color="tab:red", alpha=0.8)
        pd.append(float(D.percent_difference(h1, h0)))
        ax.set_title(f"{name}: PD = {pd[-1]:.1f} %")
        ax.set_xlim(*xlim)
    axes[0].legend(fontsize=8)
    for ax in axes[1:]:
        ax.set_ylabel("")
    fig.tight_layout()
    return fig, pd
