"""Argument checks shared by the snakelab modules: clear errors that name the argument.

Every public function validates its input through these helpers so that a bad call
fails with a ``ValueError``/``TypeError`` saying *which* argument was wrong and
what is accepted, instead of a numpy broadcasting error three frames deeper.
"""

from __future__ import annotations

import numpy as np


def as_float_array(x, name: str, *, finite: bool = True) -> np.ndarray:
    """Return ``x`` as a float64 array; reject non-numeric input and (by default) NaN/inf."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numeric (array-like of floats), got {type(x).__name__}") from exc
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def check_last_axes(arr: np.ndarray, shape: tuple, name: str, meaning: str = "") -> np.ndarray:
    """Require the trailing axes of ``arr`` to equal ``shape`` (``None`` matches any length)."""
    tail = arr.shape[arr.ndim - len(shape):] if arr.ndim >= len(shape) else None
    ok = tail is not None and all(s is None or s == t for s, t in zip(shape, tail, strict=True))
    if not ok:
        want = "(..., " + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        extra = f" ({meaning})" if meaning else ""
        raise ValueError(f"{name} must have shape {want}{extra}, got {arr.shape}")
    return arr


def check_range(arr: np.ndarray, lo: float, hi: float, name: str, unit: str = "rad",
                tol: float = 1e-9) -> np.ndarray:
    """Require ``lo <= arr <= hi`` (with a small tolerance for round-off)."""
    if arr.size and (np.min(arr) < lo - tol or np.max(arr) > hi + tol):
        raise ValueError(
            f"{name} must lie in [{lo:.6g}, {hi:.6g}] {unit}, "
            f"got values in [{np.min(arr):.6g}, {np.max(arr):.6g}]"
        )
    return arr


def check_positive_int(value, name: str, minimum: int = 1) -> int:
    """Require an integer ``>= minimum`` (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return int(value)


def as_generator(rng) -> np.random.Generator:
    """Accept a ``numpy.random.Generator`` or an integer seed; never touch global state."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        raise TypeError("rng must be a numpy.random.Generator or an integer seed, got None")
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise TypeError(f"rng must be a numpy.random.Generator or an integer seed, got {type(rng).__name__}")


def check_pixel_box(box, image_size, name: str, accepted: str = "") -> tuple[int, int, int, int]:
    """An image region ``(x0, y0, x1, y1)`` of integer pixels inside ``image_size = (W, H)``.

    ``accepted`` names other accepted values for the message (e.g. ``"None, 'auto' or "``).
    """
    W, H = image_size
    try:
        x0, y0, x1, y1 = (int(v) for v in box)
        ok = all(float(v) == int(v) for v in box)
    except (TypeError, ValueError):
        ok = False
    if not ok or not (0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H):
        raise ValueError(f"{name} must be {accepted}integer pixels (x0, y0, x1, y1) with "
                         f"0 <= x0 < x1 <= {W} and 0 <= y0 < y1 <= {H}, got {box!r}")
    return x0, y0, x1, y1


def check_int_in_range(value, name: str, minimum: int, maximum: int) -> int:
    """Require an integer in ``[minimum, maximum]`` (bools are rejected).

    For size-like options (bins, windows, counts): the message names the argument
    and the accepted range, so ``n_bins=10**9`` fails at once instead of allocating.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer in [{minimum}, {maximum}], got {value!r}")
    if not minimum <= value <= maximum:
        raise ValueError(f"{name} must be an integer in [{minimum}, {maximum}], got {value}")
    return int(value)


def check_float_in_range(value, name: str, minimum: float, maximum: float, unit: str = "",
                         *, open_minimum: bool = False) -> float:
    """Require a real number in ``[minimum, maximum]`` (``(minimum, maximum]`` with
    ``open_minimum``); bools, NaN and complex numbers are rejected."""
    lo = "(" if open_minimum else "["
    where = f"{lo}{minimum:g}, {maximum:g}]" + (f" {unit}" if unit else "")
    if isinstance(value, (bool, complex, np.bool_, np.complexfloating)):
        raise TypeError(f"{name} must be a real number in {where}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number in {where}, got {value!r}") from None
    below = v <= minimum if open_minimum else v < minimum
    if not np.isfinite(v) or below or v > maximum:
        raise ValueError(f"{name} must be a real number in {where}, got {value!r}")
    return v
