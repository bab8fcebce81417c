"""The chapters' figures carry a key for every colour and band, no bars on a log axis, readable
labels, a title on every panel and no segment hidden under another."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from snakelab import descriptors as D  # noqa: E402
from snakelab.plotting import descriptors as pdesc  # noqa: E402
from snakelab.plotting import estimation as pest  # noqa: E402
from snakelab.plotting import experiments as pexp  # noqa: E402
from snakelab.plotting import segmentation as pseg  # noqa: E402
from snakelab.plotting import stereo as pstereo  # noqa: E402


@pytest.fixture
def ax():
    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def _legend(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _stability():
    t = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    return D.descriptor_stability(np.c_[30 * np.cos(t), 10 * np.sin(t)], rng=0, n_trials=10,
                                  noise_levels=(0.5, 1.0, 2.0))


def test_the_stability_band_has_a_key(ax):
    pdesc.plot_stability(_stability(), ax)
    assert any(isinstance(c, PolyCollection) for c in ax.collections)
    assert "±1 standard deviation over the trials" in _legend(ax)


def test_the_stability_band_of_the_study_says_it_spans_the_views(ax):
    r = {**_stability(), "n_examples": 2}
    pexp.plot_stability(r, ax)
    assert "±1 standard deviation over the segment views" in _legend(ax)


def test_no_bars_on_the_log_axis_of_the_descriptor_comparison(ax):
    pexp.plot_descriptor_comparison({"names": ["radial histogram", "HoG"], "median_error_deg": [1.4, 1.2]}, ax)
    assert ax.get_yscale() == "log"
    assert not [p for p in ax.patches if isinstance(p, Rectangle)]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["radial histogram", "HoG"]


def test_kernel_names_are_readable(ax):
    pexp.plot_kernels({"kernels": ["thin_plate_spline", "gaussian"], "median_error_deg": [1.0, 2.0],
                       "fit_s": [0.1, 0.2]}, ax)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["thin-plate\nspline", "Gaussian"]


def test_the_lookup_figure_draws_finer_grids_and_a_budget():
    r = {"grid_step_deg": 6.0, "n_components": 12, "memory_vs_dof": {"dof": [1, 2, 3], "bytes": [1e3, 1e4, 1e5],
                                                                       "span_deg": 90.0},
         "rbf": {"model_bytes": 2e5, "median_error_deg": 1.5}, "lookup_table": {"model_bytes": 1e5,
                                                                               "median_error_deg": 3.0}}
    axes = pexp.plot_lookup_table(r, finer_steps_deg=(1.0,), budget_bytes=24e9)
    labels = _legend(axes[0])
    assert "full table, 1° grid" in labels and "24 GB memory" in labels
    plt.close(axes[0].figure)


def test_mask_errors_have_a_key(ax):
    pseg.show_mask_errors(ax, np.eye(3, dtype=bool), np.ones((3, 3), bool), legend=True)
    assert _legend(ax) == list(pseg.MASK_ERROR_COLORS)


def test_every_visibility_panel_is_titled():
    fig, axes = plt.subplots(1, 2)
    vis = np.random.default_rng(0).integers(100, 2000, (30, 2, 3))
    for cam, a in enumerate(axes):
        pstereo.plot_visibility(a, vis, camera=cam)
    assert [a.get_title() for a in axes] == ["left camera", "right camera"]
    plt.close(fig)


def test_no_segment_is_drawn_on_top_of_the_others():
    E = np.radians(np.random.default_rng(0).uniform(-30, 30, (200, 3, 3)))
    fig, axes = plt.subplots(1, 3)
    pest.plot_estimated_vs_true(axes, E + 0.01, E)
    (points,) = axes[0].collections
    colours = points.get_facecolors()[:, :3]
    last = colours[-len(colours) // 3:]                 # the last third drawn holds every segment
    assert len({tuple(np.round(c, 3)) for c in last}) == 3
    plt.close(fig)
