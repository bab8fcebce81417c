"""Interactive explorers of the workbook (ipywidgets), each drawn by a plain function that needs no widgets.

An explorer is a few controls, an image and a text panel. The image is drawn by an
ordinary function ``draw(fig, **values) -> str`` onto a ``matplotlib.figure.Figure`` (the
string is the text panel's HTML), so it is tested and reused without widgets. ``Explorer``
wires the controls to it and renders into an ``ipywidgets.Image`` -- not through an
``Output`` widget, which nbclient mirrors back to the kernel on the shell channel and which
can deadlock a headless run (jupyter/nbclient#312, jupyter/nbconvert#2029). Displayed, an
explorer offers the live widget *and* a PNG of its current frame: JupyterLab shows the
widget, a static view (a code host, nbviewer without state) shows the first frame as a figure
instead of a text repr.

* ``descriptor_explorer`` (``draw_descriptor``): move the centre, change sigma and the
  number of bins, watch the radial histogram and its percent difference (chapter 04);
* ``frame_browser`` (``draw_estimate``): test frames with the estimated robot drawn over the
  true one and the per-segment errors (chapters 00, 06); an estimate is drawn as the
  robot whose end disks have its angles (``kinematics.configurations_from_euler``), in a
  window that holds both backbones.

Examples
--------
>>> from matplotlib.figure import Figure
>>> a = np.linspace(0, 2 * np.pi, 80, endpoint=False)
>>> pts = np.c_[25 * np.cos(a), 8 * np.sin(a)] + 100
>>> text = draw_descriptor(Figure(), pts, dx=1.0, n_bins=36)
>>> "percent difference" in text
True
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Callable, Mapping

import numpy as np

from .. import descriptors as D
from .. import kinematics, metrics
from ..style import segment_color
from .descriptors import plot_radial_bins, plot_radial_histogram
from .estimation import estimate_crop
from .images import show_image

__all__ = ["Explorer", "descriptor_explorer", "draw_descriptor", "draw_estimate",
           "estimate_table", "frame_browser", "render_png"]


def render_png(draw: Callable, *, figsize=(9.0, 4.0), dpi: int = 90, **values) -> tuple[bytes, str]:
    """Draw ``draw(fig, **values)`` on a new figure (not pyplot) and return it as PNG bytes.

    Parameters
    ----------
    draw : callable
        ``draw(fig, **values) -> str``: draws on ``fig``, returns the text panel (HTML).
    figsize : tuple of float
        Figure size [in].
    dpi : int
        Resolution.
    **values
        The controls' values.

    Returns
    -------
    png : bytes
        The figure.
    text : str
        What ``draw`` returned.

    Examples
    --------
    >>> png, text = render_png(lambda fig, n: fig.add_subplot().plot(range(n)) and f"{n} points", n=3)
    >>> png[:4] == b"\\x89PNG", text
    (True, '3 points')
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    text = draw(fig, **values)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue(), text or ""


class Explorer:
    """Controls wired to a drawing function; the live widget in JupyterLab, a PNG where widgets cannot run.

    Parameters
    ----------
    draw : callable
        ``draw(fig, **values) -> str`` (the text panel's HTML).
    controls : mapping of str to ipywidgets.ValueWidget
        One control per keyword of ``draw`` that the reader may change.
    title : str
        What the explorer shows (its text repr).
    figsize : tuple of float
        Figure size [in].
    dpi : int
        Resolution of the drawn image.
    **fixed
        Further keywords passed to ``draw`` unchanged (data, robot, ...).

    Attributes
    ----------
    widget : ipywidgets.VBox
        The controls and the text panel above the image.
    image : ipywidgets.Image
        The drawn frame.
    text : ipywidgets.HTML
        The text panel.

    Examples
    --------
    >>> import ipywidgets as widgets
    >>> def draw(fig, n):
    ...     fig.add_subplot().plot(np.arange(n) ** 2)
    ...     return f"<b>{n}</b> points"
    >>> ex = Explorer(draw, {"n": widgets.IntSlider(value=3, min=2, max=9)}, title="squares")
    >>> ex.text.value
    '<b>3</b> points'
    >>> ex.controls["n"].value = 5                # what a slider move does
    >>> ex.text.value
    '<b>5</b> points'
    >>> sorted(ex._repr_mimebundle_())
    ['application/vnd.jupyter.widget-view+json', 'image/png', 'text/plain']
    """

    def __init__(self, draw: Callable, controls: Mapping, *, title: str = "explorer", figsize=(9.0, 4.0),
                 dpi: int = 90, **fixed):
        import ipywidgets as widgets  # optional at import time of the package

        self.draw = draw
        self.controls = dict(controls)
        self.title = title
        self.figsize = figsize
        self.dpi = dpi
        self.fixed = fixed
        self.image = widgets.Image(format="png")
        self.text = widgets.HTML()
        self.widget = widgets.VBox([widgets.HBox([widgets.VBox(list(self.controls.values())), self.text]),
                                    self.image])
        for control in self.controls.values():
            control.observe(self._update, names="value")
        self._update()

    def values(self) -> dict:
        """The controls' current values.

        Returns
        -------
        dict
            Control name -> value.
        """
        return {name: control.value for name, control in self.controls.items()}

    def _update(self, change=None):
        png, text = render_png(self.draw, figsize=self.figsize, dpi=self.dpi, **self.fixed, **self.values())
        self.image.value = png
        self.text.value = text

    def _repr_mimebundle_(self, include=None, exclude=None):
        bundle = self.widget._repr_mimebundle_()
        bundle["image/png"] = base64.b64encode(self.image.value).decode("ascii")
        bundle["text/plain"] = f"{self.title} (move the controls in a running notebook; its first frame is shown)"
        return bundle


# ---------------------------------------------------------------- the descriptor explorer

def draw_descriptor(fig, points, image=None, *, dx: float = 0.0, dy: float = 0.0,
                    sigma: float = D.DEFAULT_SIGMA, n_bins: int = D.DEFAULT_N_BINS, color="tab:green") -> str:
    """One segment's radial histogram about a moved centre, beside the one about its median centre.

    Left: the edge points, the median centre and the moved centre with the bins' rays (at
    most 36 drawn); right: both histograms with the same ``sigma`` and ``n_bins``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Where to draw (two axes are added).
    points : array_like, shape (n, 2)
        The segment's edge pixels in one camera.
    image : numpy.ndarray or None
        The BGR image underneath.
    dx, dy : float
        Offset of the centre from the median [px].
    sigma : float
        Gaussian vote spread [bins].
    n_bins : int
        Bins of the histogram.
    color : color
        Colour of the moved-centre histogram.

    Returns
    -------
    str
        HTML: the offset, the percent difference of eqs. (18)-(19) and the relative change.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> a = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    >>> fig = Figure()
    >>> _ = draw_descriptor(fig, np.c_[20 * np.cos(a), 6 * np.sin(a)] + 50, dy=2.0, sigma=0.0, n_bins=24)
    >>> [ax.get_title() for ax in fig.axes]
    ['edge points and 24 bins', 'radial histogram, σ = 0 bins']
    """
    pts = np.asarray(points, dtype=float)
    median = np.median(pts, axis=0)
    centre = median + [dx, dy]
    n_bins = int(n_bins)
    ref = D.radial_histogram(pts, n_bins=n_bins, sigma=sigma, center=median)
    moved = D.radial_histogram(pts, n_bins=n_bins, sigma=sigma, center=centre)
    ax_img, ax_hist = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.6]})
    plot_radial_bins(ax_img, pts, n_bins=min(n_bins, 36), center=centre, image=image, label_bins=False,
                     center_label="centre used")
    ax_img.plot(*median, marker="x", color="0.95", ms=8, mew=2, label="median centre")
    ax_img.legend(loc="lower left", fontsize=7)
    ax_img.set_title(f"edge points and {n_bins} bins")
    plot_radial_histogram(ax_hist, ref, label="median centre", color="k")
    plot_radial_histogram(ax_hist, moved, label=f"centre moved by ({dx:+.1f}, {dy:+.1f}) px", color=color)
    ax_hist.legend(fontsize=7, loc="upper left")
    ax_hist.set_title(f"radial histogram, σ = {sigma:g} bin{'' if sigma == 1 else 's'}")
    pd = float(D.percent_difference(moved, ref))
    rc = float(D.relative_change(moved, ref))
    return (f"<pre>centre offset ({dx:+.1f}, {dy:+.1f}) px, sigma {sigma:g} bins, {n_bins} bins\n"
            f"percent difference (eqs. 18-19): {pd:5.1f} %\nrelative change ||H - H0|| / ||H0||: {rc:.3f}</pre>")


def descriptor_explorer(points, image=None, *, dx: float = 0.0, dy: float = 0.0, max_offset: float = 5.0,
                        sigma: float = D.DEFAULT_SIGMA, n_bins: int = D.DEFAULT_N_BINS,
                        continuous_update: bool = False) -> Explorer:
    """Sliders for the centre offset, sigma and the number of bins of one segment's radial histogram.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        The segment's edge pixels in one camera.
    image : numpy.ndarray or None
        The BGR image underneath.
    dx, dy : float
        Initial centre offset [px].
    max_offset : float
        Largest centre offset per axis [px].
    sigma : float
        Initial vote spread [bins].
    n_bins : int
        Initial number of bins.
    continuous_update : bool
        Redraw while a slider moves.

    Returns
    -------
    Explorer
        Display it in a notebook.

    Examples
    --------
    >>> a = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    >>> ex = descriptor_explorer(np.c_[20 * np.cos(a), 6 * np.sin(a)] + 50)
    >>> sorted(ex.values())
    ['dx', 'dy', 'n_bins', 'sigma']
    """
    import ipywidgets as widgets

    style = {"description_width": "9em"}
    opts = {"continuous_update": continuous_update, "style": style}
    controls = {
        "dx": widgets.FloatSlider(value=dx, min=-max_offset, max=max_offset, step=0.25,
                                  description="centre dx [px]", **opts),
        "dy": widgets.FloatSlider(value=dy, min=-max_offset, max=max_offset, step=0.25,
                                  description="centre dy [px]", **opts),
        "sigma": widgets.FloatSlider(value=sigma, min=0.0, max=4.0, step=0.25, description="sigma [bins]",
                                     **opts),
        "n_bins": widgets.SelectionSlider(options=[12, 24, 36, 60, 90, 120, 180, 240, 360], value=n_bins,
                                          description="bins", **opts),
    }
    return Explorer(draw_descriptor, controls, title="descriptor explorer", figsize=(9.5, 3.8),
                    points=np.asarray(points, dtype=float), image=image)


# ---------------------------------------------------------------- estimated robot over the true one

def _draw_robot_2d(ax, robot, rig, config, camera: str, *, linestyle="-", lw=2.0, outline="k"):
    cam = rig.left if camera == "left" else rig.right
    known = np.isfinite(config).all(axis=-1)
    n = int(np.argmin(known)) if not known.all() else len(config)
    if n == 0:
        return
    cfg = np.where(known[:, None], config, [np.pi / 2, 0.0])
    shape = robot.shape(cfg)
    base = cam.project(shape.base_position[None])[0]
    start = base
    for k in range(n):
        px = cam.project(shape.disk_centers[k])
        line = np.vstack([start, px])
        ax.plot(line[:, 0], line[:, 1], color=outline, lw=lw + 2.5, ls="-", solid_capstyle="round")
        ax.plot(line[:, 0], line[:, 1], color=segment_color(k, robot.colors), lw=lw, ls=linestyle)
        ax.plot(*px[-1], marker="o", ms=4, color=segment_color(k, robot.colors), mec=outline)
        start = px[-1]


def _angles_text(angles) -> str:
    """Angles [rad] as signed degrees to 0.1, without a negative zero."""
    return ", ".join(f"{np.round(v, 1) + 0.0:+.1f}" for v in np.degrees(angles))


def _error_labels(E_true, E_est) -> list[str]:
    """Per segment, its geodesic and largest per-axis error [deg], one label each."""
    err = np.degrees(metrics.angle_errors(E_est, E_true))
    geo = np.degrees(metrics.geodesic_errors(E_est, E_true))
    return [f"segment {k + 1}: geodesic {geo[k]:.1f}°, largest axis {np.max(err[k]):.1f}°" if np.isfinite(geo[k])
            else f"segment {k + 1}: not seen" for k in range(len(E_true))]


def estimate_table(E_true, E_est) -> str:
    """An HTML table of every segment's true and estimated angles and its errors.

    Parameters
    ----------
    E_true, E_est : array_like, shape (n_seg, 3)
        True and estimated ZYX Euler angles [rad] (NaN: a segment not estimated).

    Returns
    -------
    str
        Per segment (1 = proximal): the true and estimated angles [deg], the largest
        per-axis error and the geodesic error [deg].

    Examples
    --------
    >>> E = np.zeros((2, 3))
    >>> table = estimate_table(E, E + np.radians([[1.0, 0, 0], [np.nan] * 3]))
    >>> "segment 2" in table and "not seen" in table and "1.0 deg" in table and "-0.0" not in table
    True
    """
    E_true, E_est = np.asarray(E_true, dtype=float), np.asarray(E_est, dtype=float)
    err = np.degrees(metrics.angle_errors(E_est, E_true))
    geo = np.degrees(metrics.geodesic_errors(E_est, E_true))
    rows = ["<tr><th>segment</th><th>true (α, β, γ) [deg]</th><th>estimated (α, β, γ) [deg]</th>"
            "<th>largest axis error</th><th>geodesic error</th></tr>"]
    for k in range(len(E_true)):
        t = _angles_text(E_true[k])
        seen = np.isfinite(E_est[k]).all()
        e = _angles_text(E_est[k]) if seen else "not seen"
        worst = f"{np.max(err[k]):.1f} deg" if seen else "-"
        rows.append(f"<tr><td>segment {k + 1}</td><td>{t}</td><td>{html.escape(e)}</td><td>{worst}</td>"
                    f"<td>{geo[k]:.1f} deg</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _check_crop(crop):
    if isinstance(crop, str) and crop not in ("estimate", "masks"):
        raise ValueError(f"crop must be 'estimate', 'masks' or an (x0, y0, x1, y1) window, got {crop!r}")


def draw_estimate(fig, frame, robot, rig, E_true, E_est, *, camera: str = "left", crop="estimate",
                  title=None) -> str:
    """A test frame with the estimated robot (thin, dashed, white rim) over the true one (wide, black rim).

    The estimate is drawn as the robot whose end disks have the estimated angles
    (``kinematics.configurations_from_euler``), projected into the camera, thinner than the true
    backbone so that the true one shows on both sides of it. Beside the image (outside it,
    so nothing covers the robot): the legend and every segment's geodesic and largest
    per-axis error in the legend, so that a static image of the figure carries the errors too.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Where to draw (one axes is added).
    frame : snakelab.render.StereoFrame
        The rendered frame.
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras that rendered it.
    E_true, E_est : array_like, shape (n_seg, 3)
        True and estimated ZYX Euler angles [rad] (NaN: a segment not estimated).
    camera : {"left", "right"}
        Which image.
    crop : {"estimate", "masks"} or sequence of 4 int
        The image window: ``"estimate"`` (default) around the masks and both backbones
        (``plotting.estimation.estimate_crop``), so an estimate far from the truth stays in
        view as far as it lies in the image; ``"masks"`` around the robot's masks only; or an
        ``(x0, y0, x1, y1)`` window.
    title : str or None
        Axes title.

    Returns
    -------
    str
        ``estimate_table(E_true, E_est)``: per segment (1 = proximal) the true and estimated
        angles [deg], the largest per-axis error and the geodesic error [deg].

    Raises
    ------
    ValueError
        An unknown ``camera`` or ``crop``.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.render import render_stereo
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> config = np.array([[1.2, 0.3], [0.9, -2.0], [1.4, 1.0]])
    >>> E = robot.euler_targets(config)
    >>> text = draw_estimate(Figure(), render_stereo(robot, rig, config, 0), robot, rig, E, E + 0.01)
    >>> "geodesic" in text and "segment 3" in text
    True
    """
    from matplotlib.lines import Line2D
    from matplotlib.patheffects import withStroke

    if camera not in ("left", "right"):
        raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
    E_true, E_est = np.asarray(E_true, dtype=float), np.asarray(E_est, dtype=float)
    image = frame.left if camera == "left" else frame.right
    _check_crop(crop)
    if isinstance(crop, str):
        crop = estimate_crop(frame, robot, rig, [E_true, E_est] if crop == "estimate" else [], camera)
    ax = fig.add_subplot()
    show_image(ax, image, title, crop=crop)
    dashed = (0, (2, 1.5))
    _draw_robot_2d(ax, robot, rig, kinematics.configurations_from_euler(E_true), camera, lw=6.0)
    _draw_robot_2d(ax, robot, rig, kinematics.configurations_from_euler(E_est), camera, linestyle=dashed, lw=1.2,
                   outline="white")
    rims = [withStroke(linewidth=8.5, foreground="k"), withStroke(linewidth=3.7, foreground="white")]
    handles = [Line2D([], [], color="0.55", lw=6.0, path_effects=[rims[0]]),
               Line2D([], [], color="0.55", lw=1.2, ls=dashed, path_effects=[rims[1]])]
    handles += [Line2D([], [], color=segment_color(k, robot.colors), lw=4.5) for k in range(len(E_true))]
    ax.legend(handles, ["true backbone", "estimated backbone", *_error_labels(E_true, E_est)], loc="upper left",
              bbox_to_anchor=(1.03, 1.0), fontsize=7, facecolor="0.9", borderaxespad=0.0)
    return estimate_table(E_true, E_est)


def frame_browser(frames, E_true, E_est, robot, rig, *, labels=None, start: int = 0, crop="estimate",
                  continuous_update: bool = False) -> Explorer:
    """A slider over test frames: the estimated robot drawn over the true one, with the per-segment errors.

    Parameters
    ----------
    frames : sequence of snakelab.render.StereoFrame or callable
        The frames, or ``frames(i)`` rendering frame ``i`` on demand.
    E_true, E_est : array_like, shape (n_frames, n_seg, 3)
        True and estimated ZYX Euler angles [rad].
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    labels : sequence of str or None
        A title per frame (default: "test frame i").
    start : int
        The frame shown first, and so in a static view (e.g. a typical one).
    crop : {"estimate", "masks"} or sequence of 4 int
        Every frame's image window, as in ``draw_estimate``: by default around its masks and
        both backbones, so that an estimate far from the truth stays in view on every frame.
    continuous_update : bool
        Redraw while the slider moves.

    Returns
    -------
    Explorer
        Display it in a notebook.

    Raises
    ------
    ValueError
        The angle arrays do not match each other, ``start`` is not a frame, or ``crop`` is unknown.

    Examples
    --------
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.render import render_stereo
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> configs = np.array([[[1.2, 0.3], [0.9, -2.0], [1.4, 1.0]], [[1.3, 1.0], [1.1, 2.0], [1.0, 0.0]]])
    >>> E = robot.euler_targets(configs)
    >>> ex = frame_browser(lambda i: render_stereo(robot, rig, configs[i], i), E, E + 0.02, robot, rig, start=1)
    >>> ex.controls["frame"].max, ex.controls["frame"].value, "segment 1" in ex.text.value
    (1, 1, True)
    """
    import ipywidgets as widgets

    E_true, E_est = np.asarray(E_true, dtype=float), np.asarray(E_est, dtype=float)
    if E_true.shape != E_est.shape or E_true.ndim != 3:
        raise ValueError(f"E_true and E_est must be (n_frames, n_seg, 3) of one shape, got {E_true.shape} and "
                         f"{E_est.shape}")
    if not 0 <= int(start) < len(E_true):
        raise ValueError(f"start must be a frame index in [0, {len(E_true) - 1}], got {start}")
    _check_crop(crop)
    get = frames if callable(frames) else (lambda i, _f=list(frames): _f[i])
    labels = list(labels) if labels is not None else [f"test frame {i}" for i in range(len(E_true))]

    def draw(fig, frame, camera):
        return draw_estimate(fig, get(frame), robot, rig, E_true[frame], E_est[frame], camera=camera,
                             crop=crop, title=f"{labels[frame]}, {camera} camera")

    controls = {"frame": widgets.IntSlider(value=int(start), min=0, max=len(E_true) - 1, description="frame",
                                           continuous_update=continuous_update),
                "camera": widgets.ToggleButtons(options=["left", "right"], value="left", description="camera")}
    return Explorer(draw, controls, title="test-frame browser", figsize=(7.5, 5.0))
