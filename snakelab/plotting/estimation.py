"""Figures of the PCA and RBF-estimation chapters (notebooks 05 and 06).

``plot_explained_variance`` (cumulative variance against the number of eigen-features),
``plot_eigen_features`` (the leading principal directions over the 2 x 120 bins),
``plot_feature_manifold`` (eigen-features coloured by an angle, 2D or 3D),
``plot_error_histograms`` (wrapped errors per segment or per axis), ``plot_estimated_vs_true``
(one panel per axis), ``plot_lookup_memory`` (table bytes against degrees of freedom) and
``error_table`` (a small text table of median errors). Angles are shown in degrees.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..metrics import angle_errors, geodesic_errors, median_rotational_error_deg
from ..style import segment_color

__all__ = ["AXIS_LABELS", "AXIS_NAMES", "error_table", "plot_eigen_features",
           "plot_error_histograms", "plot_estimated_vs_true", "plot_explained_variance",
           "plot_feature_manifold", "plot_lookup_memory"]

AXIS_NAMES = ("alpha", "beta", "gamma")
AXIS_LABELS = (r"$\alpha$", r"$\beta$", r"$\gamma$")


def plot_explained_variance(ax, explained_variance_ratio, marks=(0.8, 0.85, 0.95)):
    """Cumulative explained variance [%] against the number of eigen-features.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    explained_variance_ratio : array_like, shape (n_components,)
        Per-component ratios of a PCA fitted with all components
        (``PCA().fit(H).explained_variance_ratio_``).
    marks : sequence of float
        Fractions that get a dotted guide at the fewest components reaching them.

    Returns
    -------
    dict
        ``{fraction: n_components}``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> plot_explained_variance(ax, [0.5, 0.3, 0.15, 0.05], marks=(0.8,))
    {0.8: 2}
    >>> plt.close(fig)
    """
    ratio = np.asarray(explained_variance_ratio, dtype=float)
    cum = np.cumsum(ratio)
    n = np.arange(1, ratio.size + 1)
    ax.plot(n, 100 * cum, color="C0")
    found = {}
    for j, f in enumerate(marks):
        k = int(min(np.searchsorted(cum, f - 1e-12) + 1, ratio.size))
        found[f] = k
        ax.axhline(100 * f, color="0.5", lw=0.8, ls=":")
        ax.axvline(k, color=f"C{j + 1}", lw=1.0, ls="--", label=f"{100 * f:.0f} %: {k} dims")
    ax.set(xlabel="number of eigen-features b", ylabel="explained variance [%]",
           xscale="log", ylim=(0, 101))
    ax.legend(loc="lower right")
    return found


def plot_eigen_features(ax, components, n_show=4, n_bins=None):
    """The first principal directions over the bin angle [deg].

    The left camera's half solid, the right's dashed.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    components : array_like, shape (b, 2 n_bins)
        PCA components (rows).
    n_show : int
        How many.
    n_bins : int or None
        Bins per camera (default: half the row length).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    comps = np.asarray(components, dtype=float)
    n_bins = comps.shape[1] // 2 if n_bins is None else n_bins
    ang = -180 + (np.arange(n_bins) + 0.5) * 360.0 / n_bins
    for j in range(min(n_show, comps.shape[0])):
        ax.plot(ang, comps[j, :n_bins], color=f"C{j}", label=f"PC {j + 1}")
        ax.plot(ang, comps[j, n_bins:2 * n_bins], color=f"C{j}", ls="--", lw=1.0)
    ax.set(xlabel="histogram bin angle [deg] (solid: left camera, dashed: right)",
           ylabel="component weight", xlim=(-180, 180), xticks=np.arange(-180, 181, 60))
    ax.legend(ncol=min(n_show, 4), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    return ax


def plot_feature_manifold(ax, L, values, label="angle [deg]", dims=(0, 1), s=4, cmap="coolwarm",
                          vmin=None, vmax=None):
    """Eigen-features scattered on two or three of their dimensions, coloured by a value.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw (a 3D axes for three dims).
    L : array_like, shape (n, b)
        Eigen-features.
    values : array_like, shape (n,)
        Colour values (e.g. an Euler angle in degrees); the colour range is symmetric
        about 0 at the 98th percentile of ``|values|`` unless ``vmin``/``vmax`` are given.
    label : str
        Colour-bar label.
    dims : tuple of int
        The dimensions shown.
    s : float
        Marker size (points squared), passed to ``ax.scatter``.
    cmap : str
        Colour map of ``values``.
    vmin : float or None
        Value at the low end of the colour map (None: symmetric about 0).
    vmax : float or None
        Value at the high end of the colour map (None: symmetric about 0).

    Returns
    -------
    matplotlib.collections.PathCollection
        The scatter.
    """
    L = np.asarray(L, dtype=float)
    values = np.asarray(values, dtype=float)
    ok = np.isfinite(L[:, list(dims)]).all(1) & np.isfinite(values)
    if vmin is None or vmax is None:
        top = float(np.percentile(np.abs(values[ok]), 98)) if ok.any() else 1.0
        vmin = -top if vmin is None else vmin
        vmax = top if vmax is None else vmax
    coords = [L[ok, d] for d in dims]
    sc = ax.scatter(*coords, c=values[ok], s=s, cmap=cmap, vmin=vmin, vmax=vmax, lw=0)
    ax.set_xlabel(f"eigen-feature {dims[0] + 1}")
    ax.set_ylabel(f"eigen-feature {dims[1] + 1}")
    if len(dims) == 3:
        ax.set_zlabel(f"eigen-feature {dims[2] + 1}")
    plt.colorbar(sc, ax=ax, label=label, shrink=0.8, pad=0.12 if len(dims) == 3 else 0.05)
    return sc


def plot_error_histograms(ax, E_est, E_true, by="segment", bins=None, max_deg=None):
    """Histograms of the wrapped absolute angle errors [deg]; medians in the legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    E_est, E_true : array_like, shape (n, n_seg, 3)
        Estimated and true ZYX Euler angles [rad].
    by : {"segment", "axis", "geodesic"}
        One curve per segment (three axes pooled), per Euler angle (segments pooled), or
        the geodesic angle per segment.
    bins : array_like or None
        Bin edges [deg] (default: 40 up to ``max_deg``).
    max_deg : float or None
        Last bin (default: the 97th percentile).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        On an unknown ``by``.
    """
    err = np.degrees(angle_errors(E_est, E_true))
    if by == "segment":
        groups = [(f"segment {k + 1}", err[..., k, :].ravel(), segment_color(k))
                  for k in range(err.shape[-2])]
    elif by == "axis":
        # C3-C5 (orange, purple, brown): not the red/green/blue of the segments
        groups = [(AXIS_LABELS[a], err[..., a].ravel(), f"C{a + 3}") for a in range(3)]
    elif by == "geodesic":
        geo = np.degrees(geodesic_errors(E_est, E_true))
        groups = [(f"segment {k + 1}", geo[..., k].ravel(), segment_color(k))
                  for k in range(geo.shape[-1])]
    else:
        raise ValueError(f"by must be 'segment', 'axis' or 'geodesic', got {by!r}")
    pooled = np.concatenate([g[1] for g in groups])
    pooled = pooled[np.isfinite(pooled)]
    if max_deg is None:
        max_deg = float(np.percentile(pooled, 97)) if pooled.size else 1.0
    bins = np.linspace(0, max_deg, 40) if bins is None else bins
    for name, e, color in groups:
        e = e[np.isfinite(e)]
        ax.hist(np.clip(e, 0, max_deg), bins=bins, histtype="step", lw=1.5, color=color,
                density=True, label=f"{name} (median {np.median(e):.2f} deg)")
    xlabel = "geodesic error [deg]" if by == "geodesic" else "absolute angle error [deg]"
    ax.set(xlabel=xlabel + " (last bin: larger)", ylabel="density")
    ax.legend()
    return ax


def plot_estimated_vs_true(axes, E_est, E_true, max_points=3000, rng=0):
    """Estimated against true angle [deg], one panel per Euler angle, coloured by segment.

    The points of all segments are drawn in one random order (half transparent), so no
    segment's points are hidden under another's.

    Parameters
    ----------
    axes : sequence of 3 matplotlib.axes.Axes
        One per Euler angle.
    E_est, E_true : array_like, shape (n, n_seg, 3) or (n, 3)
        Estimated and true ZYX Euler angles [rad].
    max_points : int
        Most frames drawn (a random subset).
    rng : int or numpy.random.Generator
        Seed of the subset and of the drawing order.

    Returns
    -------
    sequence of matplotlib.axes.Axes
        ``axes``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> E = np.radians(np.random.default_rng(0).uniform(-30, 30, (50, 3, 3)))
    >>> fig, axes = plt.subplots(1, 3)
    >>> _ = plot_estimated_vs_true(axes, E + 0.01, E)
    >>> [t.get_text() for t in axes[0].get_legend().get_texts()]
    ['segment 1', 'segment 2', 'segment 3']
    >>> plt.close(fig)
    """
    from matplotlib.lines import Line2D

    E_est = np.asarray(E_est, dtype=float)
    E_true = np.asarray(E_true, dtype=float)
    if E_est.ndim == 2:
        E_est, E_true = E_est[:, None], E_true[:, None]
    gen = np.random.default_rng(rng)
    n, n_seg = E_est.shape[:2]
    idx = gen.choice(n, size=min(n, max_points), replace=False)
    seg = np.repeat(np.arange(n_seg)[None], len(idx), axis=0).ravel()
    order = gen.permutation(seg.size)  # interleave the segments: none is drawn on top of the others
    colors = np.array([segment_color(k) for k in range(n_seg)])[seg[order]]
    for a, ax in enumerate(axes):
        t = np.degrees(E_true[idx, :, a]).ravel()[order]
        e = np.degrees(E_est[idx, :, a]).ravel()[order]
        ax.scatter(t, e, s=4, c=colors, lw=0, alpha=0.6)
        lim = float(np.nanmax(np.abs(t)))
        ax.plot([-lim, lim], [-lim, lim], color="0.3", lw=0.8)
        ax.set(xlabel=f"true {AXIS_LABELS[a]} [deg]", ylabel=f"estimated {AXIS_LABELS[a]} [deg]",
               aspect="equal")
    handles = [Line2D([], [], ls="none", marker="o", ms=5, color=segment_color(k)) for k in range(n_seg)]
    axes[0].legend(handles, [f"segment {k + 1}" for k in range(n_seg)])
    return axes


def plot_lookup_memory(ax, n_dof, table_bytes, measured=None, budget_bytes=None):
    """Look-up-table memory [bytes, log scale] against degrees of freedom.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    n_dof : sequence of int
        Degrees of freedom.
    table_bytes : sequence of float
        Full-grid sizes for ``n_dof``.
    measured : dict or None
        ``{n_dof: bytes}`` of fitted (pruned) tables.
    budget_bytes : float or None
        A horizontal line (e.g. a machine's memory).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    ax.semilogy(n_dof, table_bytes, "o-", color="C0", label="full grid")
    if measured:
        k = sorted(measured)
        ax.semilogy(k, [measured[j] for j in k], "s", color="C1", ms=7,
                    label="fitted table (grid pruned to the data)")
    if budget_bytes:
        ax.axhline(budget_bytes, color="C3", ls="--", lw=1.0,
                   label=f"{budget_bytes / 2**30:.0f} GiB")
    ax.set(xlabel="degrees of freedom in the table", ylabel="table memory [bytes]",
           xticks=list(n_dof))
    ax.legend(loc="upper left")
    return ax


def error_table(results: dict, decimals=1) -> str:
    """A small fixed-width text table of median errors [deg].

    Parameters
    ----------
    results : dict
        ``{row name: (E_est, E_true)}`` with ``(n, n_seg, 3)`` arrays [rad].
    decimals : int
        Decimals shown.

    Returns
    -------
    str
        Columns: overall, then each segment, then the geodesic median.

    Examples
    --------
    >>> E = np.zeros((4, 2, 3))
    >>> print(error_table({"exact": (E, E)}))
    method         overall     seg 1     seg 2  geodesic
    exact              0.0       0.0       0.0       0.0
    """
    rows = []
    n_seg = None
    for name, (est, true) in results.items():
        est, true = np.asarray(est, float), np.asarray(true, float)
        n_seg = est.shape[-2]
        seg = [median_rotational_error_deg(est[..., k, :], true[..., k, :]) for k in range(n_seg)]
        geo = geodesic_errors(est, true)
        geo = float(np.degrees(np.median(geo[np.isfinite(geo)]))) if np.isfinite(geo).any() \
            else float("nan")
        rows.append((name, median_rotational_error_deg(est, true), *seg, geo))
    head = ["method", "overall"] + [f"seg {k + 1}" for k in range(n_seg or 0)] + ["geodesic"]
    width = max(12, *(len(r[0]) for r in rows)) if rows else 12
    lines = [f"{head[0]:<{width}}" + "".join(f"{h:>10}" for h in head[1:])]
    for r in rows:
        lines.append(f"{r[0]:<{width}}" + "".join(f"{v:>10.{decimals}f}" for v in r[1:]))
    return "\n".join(lines)
