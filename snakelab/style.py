"""The workbook's figure style: one ``use_style()`` call at the top of each notebook.

The rcParams live here, in the package, rather than in a named matplotlib style that
may vanish between releases. ``segment_color(k)`` gives the matplotlib (RGB) colour of
a robot segment from its BGR marker colour, so plots and images agree.
"""

from __future__ import annotations

from types import MappingProxyType

import matplotlib as mpl

__all__ = ["RC_PARAMS", "bgr_to_rgb01", "segment_color", "use_style"]

RC_PARAMS = MappingProxyType({
    "figure.figsize": (7.0, 4.0),
    "figure.dpi": 90,
    "savefig.dpi": 120,
    "savefig.bbox": "tight",
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linestyle": "-",
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "lines.linewidth": 1.6,
    "image.cmap": "viridis",
    "axes.prop_cycle": mpl.cycler(color=["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                         "#9467bd", "#8c564b", "#17becf", "#7f7f7f"]),
})
"""The matplotlib rcParams of the workbook's figures (read-only)."""


def use_style() -> None:
    """Apply the snakelab figure style (``RC_PARAMS``) to matplotlib's global rcParams.

    Examples
    --------
    >>> use_style()
    >>> mpl.rcParams["axes.spines.top"]
    False
    """
    mpl.rcParams.update(RC_PARAMS)


def bgr_to_rgb01(color_bgr) -> tuple[float, float, float]:
    """A BGR colour of 0..255 values as a matplotlib RGB tuple in [0, 1].

    Parameters
    ----------
    color_bgr : sequence of int
        ``(b, g, r)``, each in 0..255.

    Returns
    -------
    tuple of float
        ``(r, g, b)`` in [0, 1].

    Examples
    --------
    >>> bgr_to_rgb01((0, 0, 255))
    (1.0, 0.0, 0.0)
    """
    b, g, r = color_bgr
    return (r / 255.0, g / 255.0, b / 255.0)


def segment_color(k: int, colors_bgr=None) -> tuple[float, float, float]:
    """The matplotlib colour of a robot segment, from its BGR marker colour.

    Parameters
    ----------
    k : int
        Segment index (0-based).
    colors_bgr : sequence of tuple of int, optional
        BGR marker colours; default the robot's ``DEFAULT_COLORS_BGR``.

    Returns
    -------
    tuple of float
        ``(r, g, b)`` in [0, 1].

    Examples
    --------
    >>> segment_color(1, [(255, 0, 0), (0, 255, 0)])
    (0.0, 1.0, 0.0)
    """
    if colors_bgr is None:
        from .robot import DEFAULT_COLORS_BGR as colors_bgr
    return bgr_to_rgb01(colors_bgr[k])
