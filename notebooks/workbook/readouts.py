"""Small read-outs of chapters 00-05: the lines and tables they print from the numbers they computed.

One job: keep the chapters' cells thin. Each function takes what a chapter computed and
returns text (or a small number the text needs); none runs an experiment of its own except
``split_spread``, which refits the paper's estimator on a few frame splits so that a chapter
can show how much the split alone moves its score.

* ``verdict`` -- "met" / "not met" for a target check;
* ``typical_frame`` -- the test frame of median mean geodesic error (chapter 00 and its
  exercise 3 use the same frame);
* ``paper_rows``, ``training_size_lines``, ``split_spread``, ``headline_gap`` -- chapter 00's
  headline table restricted to the paper's studies, the figures that explain why the paper's
  estimator scores differently in different chapters, and why one frame's error is not the
  headline's;
* ``render_budget_lines`` -- chapter 02's rendering rate against its budget;
* ``stability_table``, ``variants_table``, ``turn_sweep_lines``, ``comparison_table``,
  ``edge_pixel_lines``, ``tradeoff_table`` -- chapter 04's printouts.

Examples
--------
>>> verdict(True), verdict(False)
('met', 'not met')
"""

from __future__ import annotations

import numpy as np

from snakelab import experiments, studies
from snakelab.estimation import ConfigurationEstimator
from snakelab.metrics import error_summary, geodesic_errors

__all__ = ["PAPER_STUDIES", "comparison_table", "edge_pixel_lines", "headline_gap", "paper_rows", "render_budget_lines",
           "split_spread", "stability_table", "tradeoff_table", "training_size_lines", "turn_sweep_lines",
           "typical_frame", "variants_table", "verdict"]

PAPER_STUDIES = ("training_size", "pca_dimensionality", "stability", "descriptors")
"""The registered studies that repeat the paper's own experiments (Sec. V); the others go beyond it."""


def verdict(ok) -> str:
    """``"met"`` or ``"not met"`` for the outcome of a target check.

    Parameters
    ----------
    ok : bool
        Whether the measured figure is on the right side of its target.

    Returns
    -------
    str
        ``"met"`` when ``ok``, else ``"not met"``.

    Examples
    --------
    >>> verdict(20.6 <= 50.0)
    'met'
    """
    return "met" if bool(ok) else "not met"


# ---------------------------------------------------------------- chapter 00

def typical_frame(estimator, H, E, test) -> tuple[int, float]:
    """The test frame whose mean geodesic error over its segments is the median over the test frames.

    Parameters
    ----------
    estimator : ConfigurationEstimator
        Fitted.
    H : ndarray, shape (n_frames, n_seg, D)
        Descriptors of every frame.
    E : ndarray, shape (n_frames, n_seg, 3)
        True ZYX Euler angles [rad].
    test : array_like of int
        The test frames (sorted or not).

    Returns
    -------
    tuple
        ``(frame index, its mean geodesic error [deg])``; with an even count the upper of the
        two middle frames.

    Examples
    --------
    >>> class Offset:                      # an "estimator" off by 0.01 rad times the frame index
    ...     def predict(self, H):
    ...         return H
    >>> E = np.zeros((5, 1, 3))
    >>> H = np.arange(5.0)[:, None, None] * np.array([0.0, 0.01, 0.0])
    >>> typical_frame(Offset(), H, E, [4, 0, 2])
    (2, 1.15)
    """
    test = np.asarray(test, dtype=int)
    mean = np.degrees(np.nanmean(geodesic_errors(estimator.predict(H[test]), E[test]), axis=1))
    j = np.argsort(mean)[len(mean) // 2]
    return int(test[j]), round(float(mean[j]), 2)


def paper_rows(summary) -> list[tuple[str, str, str]]:
    """The rows of the table "paper vs snakelab" that repeat the paper's own experiments.

    Parameters
    ----------
    summary : dict
        As returned by ``snakelab.reproduce.summarize``.

    Returns
    -------
    list of tuple of str
        ``(quantity, paper, snakelab)`` of the studies in ``PAPER_STUDIES``.
    """
    return studies.table_rows(summary, chosen=[studies.get_study(n) for n in PAPER_STUDIES])


def training_size_lines(results) -> list[str]:
    """The paper's estimator against the number of training frames, one line per training size.

    Parameters
    ----------
    results : dict
        As returned by ``snakelab.reproduce.run_studies`` (its ``training_size`` entry is read).

    Returns
    -------
    list of str
        ``"<n> training frames: <error> deg"`` (the pooled per-axis median, with the spread
        over the random splits when there are several).
    """
    ts = results["training_size"]
    lines = []
    for n, e, s in zip(ts["n_train_frames"], ts["median_error_deg"], ts["median_error_deg_std"], strict=True):
        spread = f" (+- {s:.2f} over {ts['n_permutations']} splits)" if ts["n_permutations"] > 1 else ""
        lines.append(f"{n:5d} training frames: {e:.2f} deg{spread}")
    return lines


def split_spread(H, E, train_fraction: float = 0.5, seeds=(0, 1, 2)) -> list[float]:
    """The paper's estimator's pooled per-axis median error on a few random frame splits of one data set.

    Parameters
    ----------
    H : ndarray, shape (n_frames, n_seg, D)
        Descriptors.
    E : ndarray, shape (n_frames, n_seg, 3)
        True ZYX Euler angles [rad].
    train_fraction : float in (0, 1)
        Training share of each split.
    seeds : sequence of int
        One split (``experiments.frame_splitter(..., n_permutations=1, seed=s)``) per seed.

    Returns
    -------
    list of float
        The error of each split [deg].
    """
    out = []
    for s in seeds:
        train, test = next(experiments.frame_splitter(train_fraction, n_permutations=1, seed=s).split(H))
        est = ConfigurationEstimator.paper().fit(H[train], E[train])
        out.append(float(error_summary(est.predict(H[test]), E[test])["overall"]))
    return out


def headline_gap(frame_error_deg: float, here, summary, results, n_frames: int, n_train: int) -> str:
    """Why one frame's mean geodesic error is not the headline's median error: metric, level, training size.

    Parameters
    ----------
    frame_error_deg : float
        The frame's geodesic error averaged over its segments [deg].
    here : dict
        ``metrics.error_summary`` of the chapter's estimator on its test frames.
    summary : dict
        As returned by ``snakelab.reproduce.summarize`` (the headline's figures).
    results : dict
        As returned by ``snakelab.reproduce.run_studies`` or read from ``results/``.
    n_frames : int
        Frames of the chapter's own data.
    n_train : int
        Its training frames.

    Returns
    -------
    str
        A markdown paragraph; its sentence on the level says whether the headline comes
        from the full benchmark in ``results/`` or from the quick level computed here.
    """
    meta, ts = results["_meta"], results["training_size"]
    if meta["level"] == "full":
        level = (f"this chapter runs the quick benchmark ({n_frames} frames), the headline the full one "
                 f"({meta['n_frames']} frames, read from `results/`)")
    else:
        level = (f"without `results/` the headline is computed here at the {meta['level']} level, on the "
                 f"{meta['n_frames']} frames of the quick benchmark like this chapter; `make reproduce` writes "
                 f"the full one")
    headline = summary["best_median_error_deg"]
    return (f"**Why the frame's {frame_error_deg:.1f}° is not the headline's {headline:.2f}°.** "
            f"*The metric*: the frame's figure is a geodesic error (one angle per segment, the whole rotation error) "
            f"averaged over its segments, the headline is the median of single Euler-angle errors pooled over axes "
            f"and segments; most single-axis errors are small, so the pooled per-axis median is lower than the "
            f"geodesic one on the same estimates (here {here['overall']:.2f}° against {here['geodesic']:.2f}°), and "
            f"the mean over a frame's segments is pulled up by the distal segment. *The level*: {level}. "
            f"*The training size*: {n_train} training frames here, {ts['n_train_frames'][-1]} for the headline's "
            f"most-data figure, and the error falls with more data (chapter 07, section A).")


# ---------------------------------------------------------------- chapter 02

def render_budget_lines(seconds_per_frame: float, n_frames: int, budget_s: float, cores: int = 2) -> list[str]:
    """The renderer's measured rate beside its budget, and whether the budget is met.

    One process is measured; ``cores`` processes render at most ``cores`` times as fast, so
    the budget is met here only if that upper bound reaches the budget's rate.

    Parameters
    ----------
    seconds_per_frame : float
        Measured time of one stereo frame in one process [s].
    n_frames : int
        Frames of the budget.
    budget_s : float
        Their time budget [s] on ``cores`` cores.
    cores : int
        Cores of the budget.

    Returns
    -------
    list of str
        Two lines: the budget's rate, the measured rates and the verdict.

    Examples
    --------
    >>> print("\\n".join(render_budget_lines(0.025, 3483, 20.0)))
    budget: 3483 stereo frames in 20 s on 2 cores = 174 frames/s
    measured: 40 frames/s in one process, at most 80 frames/s on 2 cores: budget not met here
    """
    need, one = n_frames / budget_s, 1.0 / seconds_per_frame
    return [f"budget: {n_frames} stereo frames in {budget_s:.0f} s on {cores} cores = {need:.0f} frames/s",
            f"measured: {one:.0f} frames/s in one process, at most {cores * one:.0f} frames/s on {cores} cores: "
            f"budget {verdict(cores * one >= need)} here"]


# ---------------------------------------------------------------- chapter 04

def tradeoff_table(tradeoff, bin_width_deg: float) -> str:
    """Chapter 04's smoothing trade-off: per sigma the vote width and the two changes and their ratio.

    Parameters
    ----------
    tradeoff : dict
        As returned by ``experiments.smoothing_tradeoff``.
    bin_width_deg : float
        The histogram's bin width [deg] (the half-maximum width of a vote is 2.3548 sigma bins).

    Returns
    -------
    str
        A header, one row per sigma and a line on how the centre-noise change falls.
    """
    rows = ["sigma [bins]  half-max width [deg]  1 px centre noise  3 deg turn  turn / noise"]
    for s_, n_, t_, r_ in zip(tradeoff["sigmas"], tradeoff["noise_change"], tradeoff["turn_change"],
                              tradeoff["ratio"], strict=True):
        rows.append(f"{s_:8.1f}     {2.3548 * s_ * bin_width_deg:12.0f}        {n_:10.3f}        {t_:8.3f}   {r_:8.2f}")
    n = tradeoff["noise_change"]
    rows.append(f"from sigma 0 to 1 the centre-noise change falls to {n[2] / n[0]:.2f} of its unsmoothed value; "
                f"from 1 to 4 to {n[-1] / n[2]:.2f} of its value at 1")
    return "\n".join(rows)


def stability_table(paper, stab) -> str:
    """Chapter 04's stability figures (Sec. V-C) beside the paper's.

    Parameters
    ----------
    paper : Mapping
        ``descriptors.PAPER_STABILITY``.
    stab : dict
        As returned by ``descriptors.descriptor_stability``.

    Returns
    -------
    str
        Rows: PD at 0.5 and 2 px, slope, slope through 0, trials; then the noise levels and edge pixels.
    """
    P = paper
    return "\n".join([
        f"{'':22s}{'paper':>8s}{'snakelab':>10s}",
        f"{'PD at 0.5 px [%]':22s}{P['pd_0.5px']:8.1f}{stab['pd_0.5px']:10.1f}",
        f"{'PD at 2 px [%]':22s}{P['pd_2px']:8.1f}{stab['pd_2px']:10.1f}",
        f"{'slope [%/px]':22s}{P['slope']:8.1f}{stab['slope']:10.1f}  (intercept {stab['intercept']:.1f} %, "
        f"R^2 {stab['r2']:.3f})",
        f"{'slope through 0 [%/px]':22s}{'':8s}{stab['slope_origin']:10.1f}",
        f"{'trials per level':22s}{P['n_trials']:8d}{stab['n_trials']:10d}",
        f"noise levels {stab['noise_levels'][0]:g} to {stab['noise_levels'][-1]:g} px; edge pixels: "
        f"{stab['n_points']}, empty reference bins: {stab['n_empty_ref']}"])


def variants_table(paper, variants) -> str:
    """Chapter 04's stability variants over many views (``experiments.stability_variants``), paper first.

    Parameters
    ----------
    paper : Mapping
        ``descriptors.PAPER_STABILITY``.
    variants : dict
        Name -> result of ``experiments.stability_variants``; needs the default row and
        ``"2x focal length"``.

    Returns
    -------
    str
        A header, the paper's row, one row per variant and the 2x focal length ratios.
    """
    P = paper
    rows = [f"{'':32s}{'views':>6s}{'PD 0.5px':>10s}{'PD 2px':>9s}{'slope':>8s}{'icpt':>7s}{'empty bins':>12s}",
            f"{'paper':32s}{'':6s}{P['pd_0.5px']:10.1f}{P['pd_2px']:9.1f}{P['slope']:8.1f}"]
    for name, v in variants.items():
        rows.append(f"{name:32s}{v['views']:6d}{v['pd_0.5px']:10.1f}{v['pd_2px']:9.1f}{v['slope']:8.1f}"
                    f"{v['intercept']:7.1f}{v['n_empty_ref']:12.1f}")
    base, zoom = variants["default (floor, bin votes)"], variants["2x focal length"]
    rows.append(f"2x focal length: PD at 0.5 px x{zoom['pd_0.5px'] / base['pd_0.5px']:.2f}, "
                f"at 2 px x{zoom['pd_2px'] / base['pd_2px']:.2f}")
    return "\n".join(rows)


def turn_sweep_lines(sweep, at=(1.0, 5.0, 20.0, 60.0)) -> str:
    """Chapter 04's turn sweep: per descriptor its noise floor, changes and the turn that equals the floor.

    Parameters
    ----------
    sweep : dict
        As returned by ``experiments.descriptor_turn_sweep``.
    at : sequence of float
        Turns [deg] to print the change at (each one of the sweep's turns).

    Returns
    -------
    str
        One line per descriptor and the count of turns where HoG changes more.
    """
    turns, rows = list(sweep["turns_deg"]), []
    for name, dim in zip(sweep["names"], sweep["dims"], strict=True):
        ch, f = np.array(sweep["change"][name]), sweep["floor"][name]
        rows.append(f"{name} ({dim}-D): noise floor {f:.2f}; change at "
                    + ", ".join(f"{t:.0f} deg: {ch[turns.index(t)]:.2f}" for t in at)
                    + f"; the turn that equals the floor: {sweep['turn_at_floor'][name]:.0f} deg; "
                    f"the largest turn moves it {ch[-1] / f:.1f} x its floor")
    above = np.array(sweep["change"]["HoG"][1:]) > np.array(sweep["change"]["radial histogram"][1:])
    rows.append(f"turns from {turns[1]:.0f} to {turns[-1]:.0f} deg where HoG changes more than the radial "
                f"histogram: {above.sum()} of {above.size}")
    return "\n".join(rows)


def comparison_table(comp) -> str:
    """Chapter 04's estimation errors per descriptor set (``experiments.descriptor_comparison``).

    Parameters
    ----------
    comp : dict
        As returned by ``experiments.descriptor_comparison``.

    Returns
    -------
    str
        Overall, per segment and geodesic median errors [deg], one row per name.
    """
    n_seg = len(comp["per_segment_median_error_deg"][0])
    rows = [f"{'median error [deg]':20s}{'overall':>9s}" + "".join(f"{f'seg {k + 1}':>8s}" for k in range(n_seg))
            + f"{'geodesic':>10s}"]
    for name, e, per, g in zip(comp["names"], comp["median_error_deg"], comp["per_segment_median_error_deg"],
                               comp["geodesic_error_deg"], strict=True):
        rows.append(f"{name:20s}{e:9.2f}" + "".join(f"{v:8.2f}" for v in per) + f"{g:10.2f}")
    return "\n".join(rows)


def edge_pixel_lines(edges_left, edges_right, masks_left, bin_width_deg: float) -> str:
    """Chapter 04's first frame: per segment its edge pixels, their median radius and its mask's size.

    Parameters
    ----------
    edges_left, edges_right : list of ndarray, shape (n, 2)
        Each segment's edge pixels (x, y) in the two cameras.
    masks_left : list of ndarray of bool
        Each segment's mask in the left camera.
    bin_width_deg : float
        The histogram's bin width [deg].

    Returns
    -------
    str
        One line per segment (the radius says how far 1 px of centre error turns a pixel).
    """
    import cv2

    rows = []
    for k, (el, er, m) in enumerate(zip(edges_left, edges_right, masks_left, strict=True)):
        r = np.median(np.hypot(*(el - np.median(el, axis=0)).T))
        (_, _), (a, b), _ = cv2.minAreaRect(np.argwhere(m)[:, ::-1].astype(np.float32))
        rows.append(f"segment {k + 1}: {len(el)} edge pixels left, {len(er)} right; median radius {r:.0f} px, so a "
                    f"1 px centre error turns a pixel by up to {np.degrees(1 / r) / bin_width_deg:.1f} bins; "
                    f"mask {max(a, b):.0f} x {min(a, b):.0f} px")
    return "\n".join(rows)
