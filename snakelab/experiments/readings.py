"""What the paper-experiments chapter's studies show, as short sentences of their numbers.

Each function takes the tidy dict of one study (``snakelab.experiments``, as
``reproduce.run_studies`` returns it or ``reproduce.load_full_results`` reads it back) and
returns the facts a reader needs to judge the chapter's prose: the figures, and the
comparisons between them stated as measured ("falls at every step: yes"), never as a
conclusion chosen by a conditional. Degrees throughout; sizes in decimal units.

Examples
--------
>>> print(format_bytes(2.5e9), format_bytes(1234))
2.5 GB 1.23 kB
"""

from __future__ import annotations

import numpy as np

from ..lookup_table import lookup_table_bytes

__all__ = ["format_bytes", "kernel_reading", "label_noise_reading", "lookup_reading", "lookup_tables",
           "pca_control_reading", "pca_reading", "physics_reading", "training_size_reading"]


def format_bytes(b) -> str:
    """A size in decimal units with three significant digits (``"2.42 GB"``).

    Parameters
    ----------
    b : float
        Bytes (>= 0).

    Returns
    -------
    str
        The size in B, kB, MB, GB or TB.
    """
    for e, unit in ((12, "TB"), (9, "GB"), (6, "MB"), (3, "kB")):
        if b >= 10**e:
            return f"{b / 10**e:.3g} {unit}"
    return f"{b:.0f} B"


def _yes(flag) -> str:
    return "yes" if flag else "no"


def training_size_reading(ts: dict) -> str:
    """Fig. 5's curve in words: first and last error, whether it falls at every step, the segments.

    Parameters
    ----------
    ts : dict
        From ``experiments.training_size_study``.

    Returns
    -------
    str
        One line each: the range of the pooled error, "falls at every step", the largest
        step-to-step fall against the spread between splits, and the segments with the
        most data.
    """
    err, std = np.asarray(ts["median_error_deg"]), np.asarray(ts["median_error_deg_std"])
    seg = np.asarray(ts["per_segment_median_error_deg"][-1])
    f = ts["fractions"]
    return "\n".join([
        f"pooled median error {err[0]:.2f} deg at {100 * f[0]:.0f} % training, {err[-1]:.2f} deg at "
        f"{100 * f[-1]:.0f} %;"
        f" falls at every step: {_yes(np.all(np.diff(err) < 0))}",
        f"last step ({100 * f[-2]:.0f} -> {100 * f[-1]:.0f} %): {err[-2] - err[-1]:.2f} deg; spread between the splits "
        f"(std) up to {std.max():.2f} deg",
        f"with the most data: segment 1 {seg[0]:.2f} deg, segment {len(seg)} {seg[-1]:.2f} deg "
        f"({seg[-1] / seg[0]:.1f} times as much)"])


def pca_reading(pca: dict) -> str:
    """Fig. 6's sweep in words: the best level, the levels beyond it, the follow-up.

    Parameters
    ----------
    pca : dict
        From ``experiments.pca_dimensionality_study``.

    Returns
    -------
    str
        The best level; each level with more dimensions and its difference from the best;
        the follow-up's errors with more training data.
    """
    best, fu = pca["best_median_error_deg"], pca["followup"]
    beyond = [(d, e) for v, d, e in zip(pca["variances"], pca["dims"], pca["median_error_deg"], strict=True)
              if v > pca["best_variance"]]
    lines = [f"best: {100 * pca['best_variance']:.0f} % of the variance, {pca['best_dims']:.0f} dims, {best:.2f} deg"]
    if beyond:
        lines.append("beyond it: " + ", ".join(f"{d:.0f} dims {e:.2f} deg ({e - best:+.2f})" for d, e in beyond))
    if fu["median_error_deg"]:
        lines.append(f"follow-up at {100 * fu['train_fraction']:.0f} % training (those levels only): " + ", ".join(
            f"{d:.0f} dims {e:.2f} deg" for d, e in zip(fu["dims_followup"], fu["median_error_deg"], strict=True)))
    return "\n".join(lines)


def pca_control_reading(control: dict) -> str:
    """The PCA control in words: every level at every share, mean and spread over the splits.

    Parameters
    ----------
    control : dict
        From ``experiments.pca_control_study``.

    Returns
    -------
    str
        One line per training share: each level's mean error +- its spread (std), and
        each further level against the first on the same splits (the mean paired
        difference and in how many splits it is worse).
    """
    err, std = np.asarray(control["median_error_deg"]), np.asarray(control["median_error_deg_std"])
    dims, runs = np.asarray(control["dims"]), np.asarray(control["per_permutation"])
    lines = []
    for j, f in enumerate(control["fractions"]):
        paired = runs[1:, j] - runs[:1, j]   # each level against the first, split by split
        lines.append(f"{100 * f:.0f} % training: " + ", ".join(
            f"{dims[i, j]:.0f} dims {err[i, j]:.2f} +- {std[i, j]:.2f} deg" for i in range(len(err)))
            + f"; largest spread {std[:, j].max():.2f} deg; against {dims[0, j]:.0f} dims on the same splits: "
            + ", ".join(f"{dims[i + 1, j]:.0f} dims {d.mean():+.3f} deg (worse in {int((d > 0).sum())} of {d.size} "
                        "splits)" for i, d in enumerate(paired)))
    return "\n".join(lines)


def kernel_reading(ks: dict) -> str:
    """The kernel study in words: how close the kernels other than the Gaussian are, and the Gaussian.

    Parameters
    ----------
    ks : dict
        From ``experiments.kernel_study``.

    Returns
    -------
    str
        The range of the errors of the kernels other than the Gaussian, and the Gaussian's
        error as a multiple of the best.
    """
    errs = dict(zip(ks["kernels"], ks["median_error_deg"], strict=True))
    others = [e for k, e in errs.items() if k != "gaussian"]
    text = (f"kernels other than the Gaussian: {min(others):.2f} to {max(others):.2f} deg (within "
            f"{max(others) - min(others):.2f} deg of each other)")
    if "gaussian" in errs:
        text += f"; the Gaussian {errs['gaussian']:.2f} deg, {errs['gaussian'] / min(others):.1f} times the best"
    return text


def lookup_tables(lt: dict, steps_deg, max_bend: float) -> dict:
    """Full look-up-table sizes per span and grid step, for every degree of freedom of the study.

    Parameters
    ----------
    lt : dict
        From ``experiments.lookup_table_study`` (its ``memory_vs_dof`` and ``n_components``).
    steps_deg : sequence of float
        Grid steps [deg].
    max_bend : float
        The workspace's largest bend [rad] (``dataset.max_bend``): the robot's range of
        ``theta_L``; ``delta`` spans a full turn.

    Returns
    -------
    dict
        ``{(span name, step): [bytes per DOF]}`` for the study's uniform span and for the
        robot's own ranges.
    """
    mem = lt["memory_vs_dof"]
    spans = {f"uniform {mem['span_deg']:.0f} deg": np.radians([mem["span_deg"]] * len(mem["dof"])),
             "robot's ranges": np.array([max_bend, 2 * np.pi] * ((len(mem["dof"]) + 1) // 2))[:len(mem["dof"])]}
    return {(name, s): [lookup_table_bytes(d, np.radians(s), span[:d], lt["n_components"]) for d in mem["dof"]]
            for name, span in spans.items() for s in steps_deg}


def lookup_reading(lt: dict, tables: dict, memory: float) -> str:
    """The look-up-table study in words: accuracy and size against the RBF, and where memory runs out.

    Parameters
    ----------
    lt : dict
        From ``experiments.lookup_table_study``.
    tables : dict
        From ``lookup_tables``.
    memory : float
        This machine's memory [bytes].

    Returns
    -------
    str
        The two models' errors and sizes; per span and step, each DOF's full table and
        the first DOF whose table exceeds ``memory``.
    """
    dofs = lt["memory_vs_dof"]["dof"]
    t, r = lt["lookup_table"], lt["rbf"]
    lines = [f"RBF {r['median_error_deg']:.2f} deg, {format_bytes(r['model_bytes'])}; look-up table "
             f"({lt['table_entries']} entries at {lt['grid_step_deg']:g} deg) {t['median_error_deg']:.2f} deg, "
             f"{format_bytes(t['model_bytes'])}; the table smaller: {_yes(t['model_bytes'] < r['model_bytes'])}, "
             f"more accurate: {_yes(t['median_error_deg'] < r['median_error_deg'])}"]
    for (name, step), sizes in tables.items():
        over = next((d for d, b in zip(dofs, sizes, strict=True) if b > memory), None)
        lines.append(f"{name:15s} {step:g} deg grid: " + ", ".join(f"{d} DOF {format_bytes(b)}" for d, b in
                                                                    zip(dofs, sizes, strict=True))
                     + (f"; exceeds {memory / 1e9:.1f} GB from {over} DOF on" if over else
                        f"; within {memory / 1e9:.1f} GB up to {dofs[-1]} DOF"))
    return "\n".join(lines)


def physics_reading(ph: dict) -> str:
    """The physics study in words: on which segments vision beats the constant-curvature model.

    Parameters
    ----------
    ph : dict
        From ``experiments.physics_study``.

    Returns
    -------
    str
        Per vision variant, the segments where its geodesic error is below the model's;
        and the pooled per-axis medians.
    """
    model = np.asarray(ph["model_error_deg_per_segment"])
    out = []
    for label, key in (("vision (physics frames only)", "vision_error_deg_per_segment"),
                       ("vision + benchmark frames", "vision_extra_error_deg_per_segment")):
        v = np.asarray(ph[key])
        below = [str(k + 1) for k in range(len(model)) if v[k] < model[k]]
        out.append(f"{label}: below the model on segment(s) {', '.join(below) or 'none'} of {len(model)} "
                   f"(mean {v.mean():.1f} vs the model's {model.mean():.1f} deg)")
    out.append(f"pooled per-axis median: vision + benchmark frames {ph['vision_extra_median_error_deg']:.2f} deg, "
               f"model {ph['model_median_error_deg']:.2f} deg")
    return "\n".join(out)


def label_noise_reading(noise: dict, paper_errors: dict | None = None) -> str:
    """The tracker-noise study in words: what noisy labels cost, scored against exact and noisy labels.

    Parameters
    ----------
    noise : dict
        From ``experiments.label_noise_study``.
    paper_errors : dict or None
        ``{"ours": deg, "paper": deg}``: a gap to set the noise's effect against.

    Returns
    -------
    str
        The noise put on the labels, the four errors, and the change from exact labels
        everywhere to noisy labels everywhere (as the paper scores itself).
    """
    e = noise["errors"]
    gain = e["noisy"]["noisy"] - e["exact"]["exact"]
    text = (f"labels with {noise['noise_deg']:g} deg tracker noise (median per-axis label error "
            f"{noise['label_noise_deg']:.2f} deg): trained exact / scored exact {e['exact']['exact']:.2f} deg, trained "
            f"noisy / scored exact {e['noisy']['exact']:.2f} deg, trained noisy / scored noisy (the paper's situation) "
            f"{e['noisy']['noisy']:.2f} deg: {gain:+.2f} deg from the noise")
    if paper_errors:
        gap = paper_errors["paper"] - paper_errors["ours"]
        text += (f"; the gap to the paper ({paper_errors['paper']:.2f} vs {paper_errors['ours']:.2f} deg) is "
                 f"{gap:.2f} deg")
    return text
