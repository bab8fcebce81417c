"""The explorers: their drawing functions without widgets, and the widgets wired to them."""

import base64

import ipywidgets as widgets
import numpy as np
import pytest
from matplotlib.figure import Figure

from snakelab.camera import StereoRig
from snakelab.plotting import explorers as X
from snakelab.plotting.kinematics import robot_explorer
from snakelab.render import render_stereo
from snakelab.robot import Robot

ROBOT, RIG = Robot(), StereoRig.default()
CONFIGS = np.array([[[1.1, 0.3], [0.9, 2.0], [1.0, -1.0]], [[1.3, -1.0], [1.0, 0.5], [1.2, 2.5]]])


def test_draw_estimate_lists_every_segment_and_marks_the_unseen_one():
    frame = render_stereo(ROBOT, RIG, CONFIGS[0], 0)
    E = ROBOT.euler_targets(CONFIGS[0])
    E_est = E + np.radians(2.0)
    E_est[2] = np.nan
    fig = Figure()
    text = X.draw_estimate(fig, frame, ROBOT, RIG, E, E_est, camera="right", title="t")
    assert [f"segment {k}" in text for k in (1, 2, 3)] == [True, True, True]
    assert text.count("not seen") == 1 and "2.0 deg" in text
    (ax,) = fig.axes
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_title() == "t" and legend[:2] == ["true backbone", "estimated backbone"]
    assert "segment 1: geodesic" in legend[2] and "2.0°" in legend[3] and legend[4] == "segment 3: not seen"
    with pytest.raises(ValueError, match="camera"):
        X.draw_estimate(Figure(), frame, ROBOT, RIG, E, E, camera="middle")


def test_the_angle_table_labels_its_columns_and_never_prints_a_negative_zero():
    E = np.array([[-1e-4, 0.2, -0.3]])
    table = X.estimate_table(E, E)
    assert "(α, β, γ)" in table and "-0.0" not in table and "+0.0, +11.5, -17.2" in table


def test_draw_descriptor_reports_no_change_at_the_median_centre_and_a_change_elsewhere():
    t = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    pts = np.c_[25 * np.cos(t), 8 * np.sin(t)] + 60
    assert "  0.0 %" in X.draw_descriptor(Figure(), pts)
    moved = X.draw_descriptor(Figure(), pts, dx=3.0, n_bins=60)
    assert "60 bins" in moved and "  0.0 %" not in moved


def test_an_explorer_redraws_when_a_control_moves_and_shows_a_png_where_widgets_cannot_run():
    def draw(fig, n, colour):
        fig.add_subplot().plot(np.arange(n), color=colour)
        return f"{n} {colour}"

    ex = X.Explorer(draw, {"n": widgets.IntSlider(value=3, min=2, max=9)}, colour="k")
    first = ex.image.value
    ex.controls["n"].value = 7
    assert ex.text.value == "7 k" and ex.image.value != first
    bundle = ex._repr_mimebundle_()
    assert base64.b64decode(bundle["image/png"]) == ex.image.value
    assert bundle["application/vnd.jupyter.widget-view+json"]["model_id"] == ex.widget.model_id
    assert "first frame" in bundle["text/plain"]


def test_frame_browser_moves_through_the_frames():
    E = ROBOT.euler_targets(CONFIGS)
    ex = X.frame_browser(lambda i: render_stereo(ROBOT, RIG, CONFIGS[i], i), E, E + 0.01, ROBOT, RIG,
                         labels=["a", "b"])
    before = ex.text.value
    ex.controls["frame"].value = 1
    assert ex.text.value != before
    ex.controls["camera"].value = "right"
    with pytest.raises(ValueError, match="one shape"):
        X.frame_browser([], E, E[:1], ROBOT, RIG)


def test_frame_browser_starts_at_the_frame_asked_for():
    E = ROBOT.euler_targets(CONFIGS)
    frames = [render_stereo(ROBOT, RIG, c, i) for i, c in enumerate(CONFIGS)]
    ex = X.frame_browser(frames, E, E + 0.01, ROBOT, RIG, labels=["a", "b"], start=1)
    first = ex.image.value
    assert ex.controls["frame"].value == 1
    ex.controls["frame"].value = 0
    ex.controls["frame"].value = 1
    assert ex.image.value == first
    with pytest.raises(ValueError, match=r"start must be a frame index in \[0, 1\]"):
        X.frame_browser(frames, E, E, ROBOT, RIG, start=2)


def test_descriptor_explorer_changes_bins_and_sigma():
    t = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    ex = X.descriptor_explorer(np.c_[25 * np.cos(t), 8 * np.sin(t)] + 60)
    ex.controls["n_bins"].value = 36
    ex.controls["sigma"].value = 2.0
    ex.controls["dx"].value = 1.5
    assert "36 bins" in ex.text.value and "sigma 2 bins" in ex.text.value and "+1.5" in ex.text.value


def test_the_robot_explorer_is_an_explorer_with_a_static_frame():
    ex = robot_explorer(ROBOT, CONFIGS[0])
    assert isinstance(ex, X.Explorer) and "image/png" in ex._repr_mimebundle_()
    ex.controls["delta2"].value = 10.0
    assert "e2 = [" in ex.text.value
    with pytest.raises(ValueError, match="one configuration"):
        robot_explorer(ROBOT, CONFIGS)


def test_the_estimate_figures_legend_sits_beside_the_image_not_on_it():
    frame = render_stereo(ROBOT, RIG, CONFIGS[0], 0)
    E = ROBOT.euler_targets(CONFIGS[0])
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    X.draw_estimate(fig, frame, ROBOT, RIG, E, E + 0.05)
    fig.draw_without_rendering()  # runs the constrained layout
    (ax,) = fig.axes
    legend, image = ax.get_legend().get_window_extent(), ax.get_window_extent()
    assert legend.x0 >= image.x1 and legend.x1 <= fig.bbox.x1
    true_line, estimate_line = (max(line.get_linewidth() for line in ax.lines if line.get_linestyle() == ls)
                                for ls in ("-", "--"))
    assert true_line > 2 * estimate_line


def _drawn_points_inside(ax) -> float:
    """The share of the drawn backbone points (every line's vertices) inside the axes' window."""
    (x0, x1), (y1, y0) = ax.get_xlim(), ax.get_ylim()  # image axes: y grows downwards
    pts = np.vstack([np.c_[line.get_xdata(), line.get_ydata()] for line in ax.lines])
    return float(np.mean((pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)))


def test_an_estimate_far_from_the_truth_stays_in_view_unless_the_window_is_the_masks():
    frame = render_stereo(ROBOT, RIG, CONFIGS[0], 0)
    E = ROBOT.euler_targets(CONFIGS[0])
    far = E + np.radians([0.0, 60.0, 0.0])  # every end disk tilted by 60 deg more: off the masks' window
    default, masks = Figure(), Figure()
    X.draw_estimate(default, frame, ROBOT, RIG, E, far)
    X.draw_estimate(masks, frame, ROBOT, RIG, E, far, crop="masks")
    assert _drawn_points_inside(default.axes[0]) == 1.0 and _drawn_points_inside(masks.axes[0]) < 0.9
    fixed = Figure()
    X.draw_estimate(fixed, frame, ROBOT, RIG, E, far, crop=(10, 20, 300, 400))
    assert fixed.axes[0].get_xlim() == (9.5, 299.5) and fixed.axes[0].get_ylim() == (399.5, 19.5)
    with pytest.raises(ValueError, match="crop must be 'estimate', 'masks' or an"):
        X.draw_estimate(Figure(), frame, ROBOT, RIG, E, far, crop="robot")


def test_the_frame_browser_keeps_every_frames_estimate_in_view():
    E = ROBOT.euler_targets(CONFIGS)
    far = E + np.radians([0.0, 60.0, 0.0])
    frames = [render_stereo(ROBOT, RIG, c, i) for i, c in enumerate(CONFIGS)]
    browsers = {crop: X.frame_browser(frames, E, far, ROBOT, RIG, crop=crop) for crop in ("estimate", "masks")}
    for i in range(len(frames)):  # the browser's drawing function, as a slider move calls it
        shown = {crop: Figure() for crop in browsers}
        for crop, ex in browsers.items():
            ex.draw(shown[crop], frame=i, camera="left")
        assert _drawn_points_inside(shown["estimate"].axes[0]) == 1.0
        assert _drawn_points_inside(shown["masks"].axes[0]) < 1.0
    with pytest.raises(ValueError, match="crop must be"):
        X.frame_browser(frames, E, far, ROBOT, RIG, crop="tight")
