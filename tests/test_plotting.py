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
