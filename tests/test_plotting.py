"""Figure helpers: one show_image, one pixel-box convention (x0, y0, x1, y1), one argument
order for the two plot_stability."""

import inspect
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from snakelab import descriptors as D  # noqa: E402
from snakelab.plotting import descriptors as pdesc  # noqa: E402
from snakelab.plotting import experiments as pexp  # noqa: E402
from snakelab.plotting import images, physics, segmentation, stereo  # noqa: E402
from snakelab.render import StereoFrame  # noqa: E402


@pytest.fixture
def ax():
    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def limits(ax):
    return [float(v) for v in ax.get_xlim() + ax.get_ylim()]


def test_one_show_image():
    """show_image is defined once; every plotting module that shows images uses that one."""
    import importlib

    import snakelab.plotting as pkg

    for name in pkg.__all__:
        module = importlib.import_module(f"snakelab.plotting.{name}")
        own = vars(module).get("show_image")
        assert own is None or own is images.show_image, name
    assert images.show_image.__module__ == "snakelab.plotting.images"


def test_show_image_is_bgr_pixel_exact_and_crops_half_open(ax):
    img = np.zeros((10, 20, 3), np.uint8)
    img[3, 4] = (255, 0, 0)  # blue in BGR
    images.show_image(ax, img, "t", crop=(2, 1, 8, 5))
    shown = ax.get_images()[0]
    assert shown.get_array()[3, 4].tolist() == [0, 0, 255]  # displayed as RGB
    assert shown.get_interpolation() == "nearest"
    # columns 2..7 and rows 1..4 exactly: pixel centres are integers
    assert limits(ax) == [1.5, 7.5, 4.5, 0.5]
    assert ax.get_xlabel() == "x [px]" and ax.get_ylabel() == "y [px]"
    with pytest.raises(ValueError, match=r"crop must be integer pixels \(x0, y0, x1, y1\)"):
        images.show_image(ax, img, crop=(2, 8, 1, 5))  # the old (x0, x1, y0, y1) order


def test_mask_box_is_half_open_and_grows_inside_the_image():
    m = np.zeros((30, 40), bool)
    m[5:9, 10:20] = True
    assert images.mask_box(m) == (10, 5, 20, 9)
    x0, y0, x1, y1 = images.mask_box(m)
    assert m[y0:y1, x0:x1].all() and m[y0:y1, x0:x1].sum() == m.sum()
    assert images.mask_box(m, 100) == (0, 0, 40, 30)
    x0, y0, x1, y1 = images.mask_box(m, 2, square=True)
    assert x1 - x0 == y1 - y0 == 14
    x0, y0, x1, y1 = images.mask_box(m, min_aspect=0.75)
    assert (y1 - y0) >= 0.75 * (x1 - x0)
    assert images.mask_box(np.zeros((3, 3), bool)) is None
    stack = np.zeros((2, 30, 40), bool)
    stack[0, 1, 1] = stack[1, 20, 30] = True
    assert images.mask_box(stack) == (1, 1, 31, 21)
    with pytest.raises(ValueError, match=r"pad must be an integer in \[0, 10000\]"):
        images.mask_box(m, 10**9)


def test_every_crop_uses_the_same_box(ax):
    """show_labels, show_mask_edges, show_mask_errors and plot_mask_shift read
    (x0, y0, x1, y1) and zoom to exactly that window."""
    box = (3, 2, 9, 6)
    seg = SimpleNamespace(segment_colors=[(0, 0, 255)], n_segments_=1)
    mask = np.zeros((12, 16), bool)
    mask[3:5, 4:8] = True
    expected = [2.5, 8.5, 5.5, 1.5]
    segmentation.show_labels(ax, mask.astype(np.uint8), seg, crop=box)
    assert limits(ax) == expected
    segmentation.show_mask_edges(ax, mask, np.array([[4.0, 3.0]]), crop=box)
    assert limits(ax) == expected
    segmentation.show_mask_errors(ax, mask, mask, crop=box)
    assert limits(ax) == expected
    image = np.zeros((12, 16, 3), np.uint8)
    frame = StereoFrame(image, image, mask[None], mask[None])
    physics.plot_mask_shift(ax, frame, frame, crop=box)
    assert limits(ax) == expected


def test_robot_crop_is_half_open_and_feeds_the_grid():
    m = np.zeros((1, 100, 200), bool)
    m[0, 40:60, 50:150] = True
    frame = StereoFrame(np.zeros((100, 200, 3), np.uint8), np.zeros((100, 200, 3), np.uint8),
                        m, m)
    box = stereo.robot_crop(frame, pad=0, min_aspect=0.1)
    assert box == (50, 40, 150, 60)
    empty = np.zeros_like(m)
    assert stereo.robot_crop(StereoFrame(frame.left, frame.right, empty, empty)) == (0, 0, 200, 100)
    fig, axes = stereo.stereo_grid([frame], crop=box)
    assert limits(axes[0, 0]) == [49.5, 149.5, 59.5, 39.5]
    plt.close(fig)


def test_the_two_plot_stability_take_result_then_ax():
    a = inspect.signature(pdesc.plot_stability).parameters
    b = inspect.signature(pexp.plot_stability).parameters
    assert list(a)[:2] == list(b)[:2] == ["result", "ax"]
    ang = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    r = D.descriptor_stability(np.c_[30 * np.cos(ang), 10 * np.sin(ang)], rng=0, n_trials=5)
    fig, axes = plt.subplots(1, 2)
    assert pdesc.plot_stability(r, axes[0]) is axes[0]
    study = {**r, "n_examples": 2}
    assert pexp.plot_stability(study, axes[1]) is axes[1]
    assert axes[0].get_xlabel() == axes[1].get_xlabel()
    plt.close(fig)


def test_paper_marker_style_is_read_only_and_drawn(ax):
    with pytest.raises(TypeError, match="does not support item assignment"):
        pexp.PAPER_STYLE["color"] = "red"
    result = {"fractions": [0.1, 0.5], "median_error_deg": [3.0, 1.5],
              "median_error_deg_std": [0.2, 0.1], "n_permutations": 2, "n_frames": 100,
              "per_segment_median_error_deg": [[3.0, 3.1, 2.9], [1.5, 1.6, 1.4]]}
    assert pexp.plot_training_size(result, ax) is ax
    paper = [line for line in ax.get_lines() if line.get_label().startswith("paper: 2.77")]
    assert len(paper) == 1 and paper[0].get_marker() == pexp.PAPER_STYLE["marker"]
    assert paper[0].get_ydata().tolist() == [2.77]


def test_ab_window_is_lower_corner_then_upper_corner(ax):
    from snakelab.segmentation import ColorSegmenter

    rng = np.random.default_rng(0)
    img = rng.integers(110, 130, (40, 60, 3)).astype(np.uint8)
    img[5:20, 5:25] = (40, 40, 230)
    seg = ColorSegmenter(segment_colors=[(40, 40, 230)]).fit(img)
    segmentation.plot_ab_clusters(ax, img, seg, n_points=200, window=(100, 110, 220, 200))
    assert limits(ax) == [100.0, 220.0, 110.0, 200.0]


def test_the_centre_shift_figure_reports_each_panels_percent_difference():
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    pts = np.c_[40 * np.cos(a), 12 * np.sin(a)] + 200
    fig, pd = pdesc.centre_shift_figure(pts, shift=(1.0, 0.0))
    try:
        h0 = D.radial_histogram(pts, sigma=1.0)
        h1 = D.radial_histogram(pts, sigma=1.0, center=np.median(pts, 0) + (1, 0))
        assert pd[1] == pytest.approx(D.percent_difference(h1, h0))
        assert pd[0] > pd[1]                      # the Gaussian votes absorb part of the shift
        assert [ax.get_title().split(":")[0] for ax in fig.axes] == [
            "hard votes", r"Gaussian votes, $\sigma$ = 1", r"sub-bin Gaussian votes, $\sigma$ = 1"]
    finally:
        plt.close(fig)


def test_the_radial_bins_figure_draws_coarse_and_fine_bins_and_their_histograms():
    a = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    pts = np.c_[30 * np.cos(a), 10 * np.sin(a)] + 50
    fig, axes = pdesc.radial_bins_figure(pts, np.zeros((100, 100, 3), np.uint8), n_coarse=8)
    try:
        assert axes.shape == (2, 2) and axes[0, 0].get_title() == "8 bins (the paper's picture)"
        assert len(axes[1, 0].patches) == 8        # one bar per coarse bin
    finally:
        plt.close(fig)


def _study(variants=("before", "remedies"), n_test=40):
    """A small robustness result with the study's layout (two families, five settings)."""
    rng = np.random.default_rng(0)

    def entry(k):
        return {"overall": list(1.9 + 0.1 * rng.random(k)), "geodesic": list(2 + rng.random(k)),
                "silently_wrong": [1 / n_test] * k, "flagged": [3 / n_test] * k,
                "per_segment": [[0.2, 0.8, np.nan]] * k}
    shifts = {"brightness": (0.7, 1.3), "blur": (1.0,), "rig_rotation": (0.5, 1.0)}
    return {"variants": list(variants), "n_test": n_test,
            "clean": {v: {"overall": 1.8, "geodesic": 1.9, "per_segment": [0.2, 0.7, 1.6]} for v in variants},
            "shifts": {k: {"unit": "u", "strengths": list(s), **{v: entry(len(s)) for v in variants}}
                       for k, s in shifts.items()}}


def test_robustness_families_group_the_settings():
    from snakelab.plotting import robustness as prob
    groups = prob.families(_study())
    assert [t for t, _ in groups] == ["the image", "the rig"]
    assert [len(s) for _, s in groups] == [3, 2]
    assert groups[0][1][0] == ("blur", 0, "blur\nsigma 1.0 px")


def test_robustness_figure_is_one_grouped_panel_per_family_with_counts():
    from snakelab.plotting import robustness as prob
    fig = prob.plot_robustness(_study(), ("overall", "silently_wrong", "flagged"))
    axes = [a for a in fig.axes if a.get_visible()]
    assert len(axes) == 3 * 2                         # metric rows x family panels
    image_err, rig_err, image_wrong, _, _, rig_flag = axes
    assert len(image_err.patches) == 3 * 2 and len(rig_err.patches) == 2 * 2   # settings x variants
    texts = [t.get_text() for t in image_wrong.texts]
    assert texts == ["1 of 40"] * 6
    assert [t.get_text() for t in rig_flag.texts] == ["3 of 40"] * 4
    for a in axes:
        lo, hi = a.get_ylim()
        assert lo == 0 and hi > 1.0                   # from zero, never a 0.19-0.21 window
    assert image_wrong.get_ylim()[1] >= 40
    assert {t.get_text() for t in image_err.texts} >= {f"{v / 1.8:.2f}x" for v in
                                                       _study()["shifts"]["blur"]["before"]["overall"]}
    assert "[deg]" in image_err.get_ylabel() and "of 40" in image_wrong.get_ylabel()
    assert [t.get_text() for t in image_err.get_legend().get_texts()] == ["before", "remedies"]
    plt.close(fig)


def test_robustness_figure_of_one_family_is_one_chart():
    from snakelab.plotting import robustness as prob
    fig = prob.plot_robustness(_study(("default", "paper's preset")), ("overall", "silently_wrong"), family="the rig")
    axes = [a for a in fig.axes if a.get_visible()]
    assert len(axes) == 2 and axes[0].get_title() == "shifts of the rig"
    assert len(axes[1].patches) == 2 * 2 and [t.get_text() for t in axes[1].texts] == ["1 of 40"] * 4
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["default", "paper's preset"]
    plt.close(fig)
    with pytest.raises(ValueError, match=r"family must be one of the result's \['the image', 'the rig'\]"):
        prob.plot_robustness(_study(), family="distractors")


def test_robustness_figure_refuses_unknown_metric_or_variant():
    from snakelab.plotting import robustness as prob
    with pytest.raises(ValueError, match="metric must be one or more of"):
        prob.plot_robustness(_study(), "speed")
    with pytest.raises(ValueError, match="variants must be among"):
        prob.plot_robustness(_study(), variants=["all"])


def test_robustness_segments_figure_has_a_bar_per_segment_and_marks_nan():
    from snakelab.plotting import robustness as prob
    fig = prob.plot_robustness_segments(_study(), variants=("before", "remedies", "all"))
    axes = [a for a in fig.axes if a.get_visible()]
    assert len(axes) == 2 * 2                         # variants present x families
    assert len(axes[0].patches) == 3 * 3              # settings x segments
    assert [t.get_text() for t in axes[0].texts] == ["NaN"] * 3   # segment 3 is NaN everywhere
    assert all(a.get_ylim()[0] == 0 and 1.6 <= a.get_ylim()[1] <= 1.25 * 1.6 for a in axes)   # NaN sets no limit
    plt.close(fig)
    with pytest.raises(ValueError, match="variants must include"):
        prob.plot_robustness_segments(_study(), variants=("all",))


def test_robustness_segments_figure_cuts_a_far_off_bar_and_writes_its_value():
    from snakelab.plotting import robustness as prob
    study = _study()
    study["shifts"]["blur"]["before"]["per_segment"] = [[0.2, 70.0, 1.0]]
    fig = prob.plot_robustness_segments(study, variants=("before",))
    image = fig.axes[0]
    assert "70 deg" in [t.get_text() for t in image.texts]
    assert image.get_ylim()[1] < 10                   # 4 x the largest clean error (1.6), not 70
    plt.close(fig)


def test_robustness_figure_stacks_the_families_of_a_large_study():
    from snakelab.plotting import robustness as prob
    study = _study()
    for k in range(20):                               # a study with many settings: one row per family
        study["shifts"]["brightness"]["strengths"].append(0.5 + k / 100)
        for v in study["variants"]:
            for value in study["shifts"]["brightness"][v].values():
                value.append(value[0])
    fig = prob.plot_robustness(study, "flagged")
    image, rig = fig.axes
    assert image.get_position().y0 > rig.get_position().y1        # stacked, not side by side
    assert len(image.patches) == 23 * 2 and image.texts[0].get_text() == "3"   # dense: the count alone
    assert "of 40" in image.get_ylabel() and image.get_title() == "shifts of the image"
    plt.close(fig)


def test_outline_fit_draws_edges_and_every_configuration(ax):
    """plot_outline_fit: the projected outline points (cv2.projectPoints oracle for the
    camera model is tested elsewhere) drawn per label, pixel axes, a legend, the crop holding
    every drawn point; a wrong camera or empty edges say which argument is wrong."""
    from snakelab.camera import StereoRig
    from snakelab.plotting import refinement as pref
    from snakelab.refinement import outline_points
    from snakelab.render import render_stereo
    from snakelab.robot import Robot

    robot, rig = Robot(), StereoRig.default()
    truth, other = np.tile([np.pi / 2, 0.3], (3, 1)), np.tile([np.pi / 2 - 0.4, 1.0], (3, 1))
    frame = render_stereo(robot, rig, truth[None])[0]
    edges = [np.argwhere(m)[:, ::-1] for m in frame.masks_right]
    drawn = pref.plot_outline_fit(ax, frame.right, edges, robot, rig, {"a": truth, "b": other}, camera=1)
    expected = outline_points(robot, rig, other)[1].reshape(-1, 2)
    np.testing.assert_allclose(drawn["b"], expected[np.isfinite(expected).all(axis=1)])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["segment edges", "a", "b"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [px]", "y [px]")
    x0, x1, y1, y0 = limits(ax)
    pts = np.vstack(list(drawn.values()))
    assert x0 <= pts[:, 0].min() and pts[:, 0].max() <= x1 and y0 <= pts[:, 1].min() and pts[:, 1].max() <= y1
    with pytest.raises(ValueError, match="camera must be 0"):
        pref.plot_outline_fit(ax, frame.right, edges, robot, rig, {"a": truth}, camera=2)
    with pytest.raises(ValueError, match="edges: no edge pixels"):
        pref.plot_outline_fit(ax, frame.right, [np.empty((0, 2))], robot, rig, {"a": truth})
