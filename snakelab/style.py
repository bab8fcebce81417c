"""The workbook's figure style: one ``use_style()`` call at the top of each notebook.

The rcParams live here, in the package, rather than in a named matplotlib style that
may vanish between releases. ``segment_color(k)`` gives the matplotlib (RGB) colour of
a robot segment from its BGR marker colour, so plots and images agree.
"""

from __future__ import annotations

import matplotlib as mpl

RC_PARAMS = {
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
}


def use_style() -> None:
    """Apply the snakelab figure style to matplotlib's global rcParams."""
    mpl.rcParams.update(RC_PARAMS)


def bgr_to_rgb01(color_bgr) -> tuple[float, float, float]:
    """A BGR 0..255 triple as a matplotlib RGB tuple in [0, 1]."""
    b, g, r = color_bgr
    return (r / 255.0, g / 255.0, b / 255.0)


def segment_color(k: int, colors_bgr=None) -> tuple[float, float, float]:
    """Matplotlib colour of segment ``k`` (0-based) from the robot's BGR marker colours."""
    if colors_bgr is None:
        from .robot import DEFAULT_COLORS_BGR as colors_bgr
    return bgr_to_rgb01(colors_bgr[k])
