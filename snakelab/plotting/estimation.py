"""Figures of the PCA and RBF-estimation chapters (notebooks 05 and 06).

``plot_explained_variance`` (cumulative variance against the number of eigen-features),
``plot_eigen_features`` (the leading principal directions over the 2 x 120 bins),
``plot_feature_manifold`` (eigen-features coloured by an angle, 2D or 3D),
``plot_error_histograms`` (wrapped errors per segment or per axis), ``plot_estimated_vs_true``
(one panel per axis), ``plot_lookup_memory`` (table bytes against degrees of freedom, the
(theta_L, delta) grids of the robot and the fitted (alpha, beta, gamma) table in panels of
their own), ``estimate_crop`` (an image window that holds a true and an estimated backbone)
and the text the chapters print: ``error_table`` (a small table of median errors),
``error_summary_text``, ``lookup_memory_text``, ``occlusion_text`` and ``worst_segment_cause``.
Angles are shown in degrees.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import kinematics
from ..metrics import angle_errors, geodesic_errors, median_rotational_error_deg
from ..style import segment_color

__all__ = ["AXIS_LABELS", "AXIS_NAMES", "error_summary_text", "error_table", "estimate_crop", "fitted_table_sizes",
           "lookup_memory_text",
           "occlusion_text", "plot_eigen_features", "plot_error_histograms", "plot_estimated_vs_true",
           "plot_explained_variance", "plot_feature_manifold", "plot_lookup_memory", "worst_segment_cause"]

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


def plot_lookup_memory(axes, n_dof, table_bytes, fitted=None, budget_bytes=None):
    """Look-up-table memory [bytes, log scale]: the robot's full grids, and the fitted table.

    Two different grids, so two panels: on the left the full grid over the robot's own
    coordinates (each segment's bend angle ``theta_L`` and bending plane ``delta``)
    against the degrees of freedom tabulated; on the right the table actually fitted,
    over the three pooled end-disk angles ``(alpha, beta, gamma)``: its full grid and the
    grid pruned to the training data.

    Parameters
    ----------
    axes : sequence of 2 matplotlib.axes.Axes
        Where to draw.
    n_dof : sequence of int
        Degrees of freedom.
    table_bytes : sequence of float
        Full-grid sizes for ``n_dof``.
    fitted : dict or None
        ``{"full": bytes, "pruned": bytes}`` of the fitted (alpha, beta, gamma) table
        (``LookupTableEstimator``: entries times the bytes per entry); None: the right
        panel stays empty.
    budget_bytes : float or None
        A horizontal line on both panels (e.g. a machine's memory), in decimal GB.

    Returns
    -------
    sequence of matplotlib.axes.Axes
        ``axes``.

    Examples
    --------
    >>> fig, axes = plt.subplots(1, 2)
    >>> _ = plot_lookup_memory(axes, [1, 2], [1e3, 1e5], fitted={"full": 4e6, "pruned": 8e5})
    >>> [t.get_text() for t in axes[1].get_xticklabels()]
    ['full grid', 'pruned to the data']
    >>> plt.close(fig)
    """
    left, right = axes
    left.semilogy(n_dof, table_bytes, "o-", color="C0", label=r"full grid over ($\theta_L$, $\delta$) per segment")
    left.set(xlabel="degrees of freedom in the table", ylabel="table memory [bytes]", xticks=list(n_dof),
             title=r"the robot's coordinates ($\theta_L$, $\delta$)")
    if fitted:
        right.bar([0, 1], [fitted["full"], fitted["pruned"]], color=["C0", "C1"], log=True)
        right.set(xticks=[0, 1], xticklabels=["full grid", "pruned to the data"], ylabel="table memory [bytes]",
                  title=r"the fitted table over ($\alpha$, $\beta$, $\gamma$)")
    for ax in (left, right):
        if budget_bytes:
            ax.axhline(budget_bytes, color="C3", ls="--", lw=1.0, label=f"{budget_bytes / 1e9:.1f} GB memory")
    left.legend(loc="upper left", fontsize=8)
    return axes


def fitted_table_sizes(lut, fit_s: float) -> dict:
    """The sizes of a fitted ``LookupTableEstimator``'s table, for ``plot_lookup_memory`` and ``lookup_memory_text``.

    Parameters
    ----------
    lut : snakelab.lookup_table.LookupTableEstimator
        Fitted.
    fit_s : float
        The time its fit took [s].

    Returns
    -------
    dict
        ``full`` (bytes of the unpruned grid box, each entry its coordinates and
        eigen-features as float64), ``full_entries``, ``pruned`` (``table_bytes_``),
        ``entries`` (rows of the pruned table), ``ranges_deg`` (the grid's range per
        coordinate) and ``fit_s``.
    """
    entry_bytes = (len(lut.grid_axes_) + lut.n_components_) * 8
    return {"full": lut.full_table_entries_ * entry_bytes, "full_entries": int(lut.full_table_entries_),
            "pruned": int(lut.table_bytes_), "entries": int(lut.table_configs_.shape[0]),
            "ranges_deg": [float(np.degrees(a[-1] - a[0])) for a in lut.grid_axes_], "fit_s": float(fit_s)}


def lookup_memory_text(n_dof, table_bytes, spans, step, n_features, memory, fitted) -> str:
    """The look-up tables' sizes as ``plot_lookup_memory`` draws them, with the growth per DOF.

    Parameters
    ----------
    n_dof, table_bytes
        As for ``plot_lookup_memory``.
    spans : sequence of float
        The range of every tabulated coordinate [rad] (``theta_L``, ``delta``, ...).
    step : float
        Grid step [rad].
    n_features : int
        Eigen-features per entry.
    memory : float
        This machine's memory [bytes].
    fitted : dict
        ``{"full": bytes, "full_entries": int, "pruned": bytes, "entries": int, "ranges_deg":
        (3 floats), "fit_s": float}`` of the fitted (alpha, beta, gamma) table.

    Returns
    -------
    str
        One line per DOF (decimal MB and the factor from the DOF before), the first DOF
        whose table exceeds ``memory``, and the fitted table.

    Examples
    --------
    >>> text = lookup_memory_text([1, 2], [1e6, 2e8], np.radians([45, 360]), np.radians(3), 12, 1e9,
    ...                           {"full": 3e6, "full_entries": 300, "pruned": 1e6, "entries": 100,
    ...                            "ranges_deg": (90, 60, 90), "fit_s": 0.5})
    >>> print(text.splitlines()[2])
    2 DOF:        200.0 MB   x200 from 1 DOF
    """
    lines = [f"robot's coordinates: bend angle theta_L over {np.degrees(spans[0]):.0f} deg, bending plane delta over "
             f"{np.degrees(spans[1]):.0f} deg; grid step {np.degrees(step):.0f} deg; {n_features} eigen-features "
             "per entry"]
    for q, b in enumerate(table_bytes):
        growth = f"   x{b / table_bytes[q - 1]:.0f} from {n_dof[q - 1]} DOF" if q else ""
        lines.append(f"{n_dof[q]} DOF: {b / 1e6:12.1f} MB{growth}")
    over = next((q for q, b in zip(n_dof, table_bytes, strict=True) if b > memory), None)
    lines.append(f"this machine's memory (psutil.virtual_memory().total): {memory / 1e9:.1f} GB; the full table "
                 "exceeds it " + (f"from {over} DOF on" if over else f"at no DOF up to {n_dof[-1]}"))
    ranges = "/".join(f"{r:.0f}" for r in fitted["ranges_deg"])
    lines.append(f"fitted table over the pooled (alpha, beta, gamma), over the training angles' ranges ({ranges} deg): "
                 f"full grid {fitted['full_entries']} entries, {fitted['full'] / 1e6:.1f} MB; pruned to the data "
                 f"{fitted['entries']} entries, {fitted['pruned'] / 1e6:.1f} MB; built in {fitted['fit_s']:.1f} s")
    return "\n".join(lines)


def estimate_crop(frame, robot, rig, E_list, camera: str = "left", pad: int = 30) -> tuple[int, int, int, int]:
    """An image window around the robot's masks and every backbone of ``E_list``, inside the image.

    A window around the masks alone lets an estimate far from the truth run off the axes;
    this one holds it (as far as it lies in the image). ``plotting.explorers.draw_estimate``
    and ``frame_browser`` use it by default.

    Parameters
    ----------
    frame : snakelab.render.StereoFrame
        The rendered frame.
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    E_list : sequence of array_like, shape (n_seg, 3)
        ZYX Euler angles [rad] of the backbones to hold (NaN rows: not drawn).
    camera : {"left", "right"}
        Which image.
    pad : int
        Pixels added on every side.

    Returns
    -------
    tuple of int
        ``(x0, y0, x1, y1)``, half-open, inside the image.

    Raises
    ------
    ValueError
        An unknown ``camera``.
    """
    if camera not in ("left", "right"):
        raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
    cam, masks = (rig.left, frame.masks_left) if camera == "left" else (rig.right, frame.masks_right)
    ys, xs = np.nonzero(masks.any(axis=0))
    pts = [np.column_stack([xs, ys]).astype(float)]
    for E in E_list:
        config = kinematics.configurations_from_euler(np.asarray(E, dtype=float))
        known = np.isfinite(config).all(axis=-1)
        n = len(config) if known.all() else int(np.argmin(known))
        if n:
            shape = robot.shape(np.where(known[:, None], config, [np.pi / 2, 0.0]))
            pts += [cam.project(shape.base_position[None])] + [cam.project(shape.disk_centers[k]) for k in range(n)]
    p = np.vstack(pts)
    p = p[np.isfinite(p).all(axis=1)]
    h, w = masks.shape[-2:]
    if not len(p):
        return 0, 0, w, h
    x0, y0 = np.floor(p.min(axis=0)).astype(int) - pad
    x1, y1 = np.ceil(p.max(axis=0)).astype(int) + pad
    return max(int(x0), 0), max(int(y0), 0), min(int(x1), w), min(int(y1), h)


def occlusion_text(E_true, occ: dict) -> str:
    """``experiments.occlusion_study``'s result as text: the angles, what was estimated, the shifts.

    Parameters
    ----------
    E_true : array_like, shape (n_seg, 3)
        The frame's true angles [rad].
    occ : dict
        From ``experiments.occlusion_study``.

    Returns
    -------
    str
        True, estimated and hidden-segment angles [deg] per segment, the segments
        estimated (not NaN) in each case, and the largest shift of a visible segment.

    Examples
    --------
    >>> occ = {"hidden_segment": 2, "estimated_deg": [[1, 2, 3], [4, 5, 6]],
    ...        "hidden_deg": [[1, 2, 3], [np.nan] * 3], "shift_deg": {1: 0.0}, "largest_shift_deg": 0.0}
    >>> print(occlusion_text(np.zeros((2, 3)), occ).splitlines()[-2])
    segments estimated: as it is 1, 2 (NaN: none); with segment 2 hidden 1 (NaN: 2)
    """
    est, hid = np.asarray(occ["estimated_deg"], float), np.asarray(occ["hidden_deg"], float)

    def seen(a):
        ok = np.isfinite(a).all(axis=1)
        names = [str(k + 1) for k in range(len(a))]
        return (", ".join(n for n, o in zip(names, ok, strict=True) if o) or "none") + " (NaN: " + (
            ", ".join(n for n, o in zip(names, ok, strict=True) if not o) or "none") + ")"

    with np.printoptions(precision=1, suppress=True):
        lines = [f"true       [deg]\n{np.degrees(np.asarray(E_true, float))}", f"estimated  [deg]\n{est}",
                 f"segment {occ['hidden_segment']} hidden\n{hid}"]
    lines.append(f"segments estimated: as it is {seen(est)}; with segment {occ['hidden_segment']} hidden {seen(hid)}")
    lines.append(f"largest shift of a visible segment's angle: {occ['largest_shift_deg']:.1f} deg (per segment: "
                 + ", ".join(f"segment {k} {v:.1f} deg" for k, v in occ["shift_deg"].items()) + ")")
    return "\n".join(lines)


def worst_segment_cause(true_abs_deg, k: int, gimbal_beta_deg: float) -> str:
    """Which of the two causes of large errors fits segment ``k`` of a frame.

    Parameters
    ----------
    true_abs_deg : array_like, shape (n_seg, 3)
        The frame's true ``|alpha|, |beta|, |gamma|`` [deg].
    k : int
        The segment (0-based).
    gimbal_beta_deg : float
        ``|beta|`` from which the ZYX angles count as near gimbal lock.

    Returns
    -------
    str
        "a large |beta| (gimbal lock)", "a tilt towards the cameras (large |gamma|, small
        |beta|)" or "neither: look at the segmentation".

    Examples
    --------
    >>> worst_segment_cause([[0, 10, 60]], 0, 50.0)
    'a tilt towards the cameras (large |gamma|, small |beta|)'
    """
    a = np.asarray(true_abs_deg, dtype=float)[k]
    if a[1] >= gimbal_beta_deg:
        return "a large |beta| (gimbal lock)"
    return "a tilt towards the cameras (large |gamma|, small |beta|)" if a[2] > a[1] else \
        "neither: look at the segmentation"


def error_summary_text(summary: dict) -> str:
    """``metrics.error_summary``'s figures as one line [deg, two decimals].

    Parameters
    ----------
    summary : dict
        With ``overall``, ``per_segment``, ``per_axis`` and ``geodesic`` [deg].

    Returns
    -------
    str
        The overall, per-segment, per-axis and geodesic medians.

    Examples
    --------
    >>> error_summary_text({"overall": 1.0, "per_segment": [0.5, 1.5], "per_axis": [1, 1, 2],
    ...                     "geodesic": 3.0}).split("; ")[1:]
    ['per segment 0.50, 1.50', 'per axis (alpha, beta, gamma) 1.00, 1.00, 2.00', 'geodesic 3.00 deg']
    """
    return (f"overall median error {summary['overall']:.2f} deg; per segment "
            + ", ".join(f"{v:.2f}" for v in summary["per_segment"])
            + "; per axis (alpha, beta, gamma) " + ", ".join(f"{v:.2f}" for v in summary["per_axis"])
            + f"; geodesic {summary['geodesic']:.2f} deg")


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
