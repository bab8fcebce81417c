"""Argument checks shared by the snakelab modules: clear errors that name the argument.

Every public function validates its input through these helpers so that a bad call
fails with a ``ValueError``/``TypeError`` saying *which* argument was wrong and
what is accepted, instead of a numpy broadcasting error three frames deeper (or,
worse, a silently wrong number).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_ANGLE_RAD", "as_float_array", "as_generator", "check_angles_rad", "check_last_axes",
           "check_pixel_box", "check_positive_int", "check_range", "check_spread"]

MAX_ANGLE_RAD = 4.0 * np.pi
"""Largest magnitude an angle given in radians may have: a wrapped angle (the ZYX Euler angles
of a segment) lies in ``[-pi, pi]``; angles unwrapped along a motion by up to a turn and a
half are accepted too. Angles in degrees reach far beyond it (the workspace of
``snakelab.robot.Robot`` spans about +-180 deg)."""


def as_float_array(x, name: str, *, finite: bool = True) -> np.ndarray:
    """``x`` as a float64 array, refusing what cannot be a real number.

    Parameters
    ----------
    x : array_like
        Real numbers (bools and integers are converted).
    name : str
        The argument's name, used in the error messages.
    finite : bool, default True
        Also refuse NaN and inf.

    Returns
    -------
    numpy.ndarray
        ``x`` as float64 (no copy when it already is one).

    Raises
    ------
    TypeError
        ``x`` is complex (the imaginary part would be dropped silently) or not numeric.
    ValueError
        ``finite`` and ``x`` holds NaN or inf.

    Examples
    --------
    >>> as_float_array([1, 2], "x")
    array([1., 2.])
    >>> as_float_array([1 + 2j], "x")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: x must be real-valued, got complex values (complex128); pass x.real ...
    """
    if np.iscomplexobj(x) or (isinstance(x, np.ndarray) and x.dtype == object
                              and any(isinstance(v, complex) for v in x.flat)):
        dtype = getattr(x, "dtype", None) or np.asarray(x).dtype
        raise TypeError(f"{name} must be real-valued, got complex values ({dtype}); pass "
                        f"{name}.real or abs({name}) explicitly if that is what you mean")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numeric (array-like of floats), got {type(x).__name__}") from exc
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def check_last_axes(arr: np.ndarray, shape: tuple, name: str, meaning: str = "") -> np.ndarray:
    """Require the trailing axes of ``arr`` to equal ``shape`` (``None`` matches any length).

    Parameters
    ----------
    arr : numpy.ndarray
        The array to check.
    shape : tuple of int or None
        The required trailing axes.
    name : str
        The argument's name, used in the error message.
    meaning : str, default ""
        What the axes hold, added to the error message.

    Returns
    -------
    numpy.ndarray
        ``arr`` unchanged.

    Raises
    ------
    ValueError
        The trailing axes differ.

    Examples
    --------
    >>> check_last_axes(np.zeros((4, 3)), (3,), "E").shape
    (4, 3)
    >>> check_last_axes(np.zeros((4, 2)), (3,), "E", "Euler angles")
    Traceback (most recent call last):
    ...
    ValueError: E must have shape (..., 3) (Euler angles), got (4, 2)
    """
    tail = arr.shape[arr.ndim - len(shape):] if arr.ndim >= len(shape) else None
    ok = tail is not None and all(s is None or s == t for s, t in zip(shape, tail, strict=True))
    if not ok:
        want = "(..., " + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        extra = f" ({meaning})" if meaning else ""
        raise ValueError(f"{name} must have shape {want}{extra}, got {arr.shape}")
    return arr


def check_range(arr: np.ndarray, lo: float, hi: float, name: str, unit: str = "rad",
                tol: float = 1e-9) -> np.ndarray:
    """Require ``lo <= arr <= hi`` (with a small tolerance for round-off).

    Parameters
    ----------
    arr : numpy.ndarray
        The values to check.
    lo, hi : float
        The accepted range.
    name : str
        The argument's name, used in the error message.
    unit : str, default "rad"
        Unit shown in the error message.
    tol : float, default 1e-9
        Round-off allowed beyond either end.

    Returns
    -------
    numpy.ndarray
        ``arr`` unchanged.

    Raises
    ------
    ValueError
        A value lies outside ``[lo - tol, hi + tol]``.

    Examples
    --------
    >>> check_range(np.array([0.5]), 0.0, 1.0, "theta").tolist()
    [0.5]
    """
    if arr.size and (np.min(arr) < lo - tol or np.max(arr) > hi + tol):
        raise ValueError(
            f"{name} must lie in [{lo:.6g}, {hi:.6g}] {unit}, "
            f"got values in [{np.min(arr):.6g}, {np.max(arr):.6g}]"
        )
    return arr


def check_positive_int(value, name: str, minimum: int = 1) -> int:
    """Require an integer ``>= minimum`` (bools are rejected).

    Parameters
    ----------
    value : int
        The value to check.
    name : str
        The argument's name, used in the error message.
    minimum : int, default 1
        Smallest accepted value.

    Returns
    -------
    int
        ``value`` as a Python int.

    Raises
    ------
    TypeError
        ``value`` is not an integer (or is a bool).
    ValueError
        ``value < minimum``.

    Examples
    --------
    >>> check_positive_int(np.int64(3), "n")
    3
    >>> check_positive_int(0, "n")
    Traceback (most recent call last):
    ...
    ValueError: n must be an integer >= 1, got 0
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return int(value)


def as_generator(rng) -> np.random.Generator:
    """Accept a ``numpy.random.Generator`` or an integer seed; never touch global state.

    Parameters
    ----------
    rng : numpy.random.Generator or int
        A generator (returned as is) or a seed for ``numpy.random.default_rng``.

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    TypeError
        Anything else (including None and bools).

    Examples
    --------
    >>> as_generator(0).integers(10) == np.random.default_rng(0).integers(10)
    np.True_
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        raise TypeError("rng must be a numpy.random.Generator or an integer seed, got None")
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise TypeError(f"rng must be a numpy.random.Generator or an integer seed, got {type(rng).__name__}")


def check_pixel_box(box, image_size, name: str, accepted: str = "") -> tuple[int, int, int, int]:
    """An image region ``(x0, y0, x1, y1)`` of integer pixels inside ``image_size = (W, H)``.

    Parameters
    ----------
    box : sequence of 4 int
        Half-open pixel box ``(x0, y0, x1, y1)``.
    image_size : tuple of int
        ``(W, H)`` of the image.
    name : str
        The argument's name, used in the error message.
    accepted : str, default ""
        Other accepted values for the message (e.g. ``"None, 'auto' or "``).

    Returns
    -------
    tuple of int
        ``(x0, y0, x1, y1)``.

    Raises
    ------
    ValueError
        Not four integers with ``0 <= x0 < x1 <= W`` and ``0 <= y0 < y1 <= H``.

    Examples
    --------
    >>> check_pixel_box((0, 0, 10, 5), (640, 480), "roi")
    (0, 0, 10, 5)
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


def check_int_range(value, name: str, lo: int, hi: int) -> int:
    """Require an integer in ``[lo, hi]`` (bools are rejected); the message names the range.

    For size-like arguments (frame counts, bins, windows, chunk sizes, step budgets): an
    upper bound that means something turns a typo into an error instead of a hang or a
    memory blow-up.

    Parameters
    ----------
    value : int
        The value to check.
    name : str
        Argument name for the message.
    lo, hi : int
        Smallest and largest accepted value.

    Returns
    -------
    int
        ``value`` as a Python int.

    Raises
    ------
    TypeError
        ``value`` is not an integer.
    ValueError
        ``value`` lies outside ``[lo, hi]``.

    Examples
    --------
    >>> check_int_range(64, "chunk_size", 1, 10_000)
    64
    >>> check_int_range(0, "chunk_size", 1, 10_000)
    Traceback (most recent call last):
    ...
    ValueError: chunk_size must be an integer in [1, 10000], got 0
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value}")
    return int(value)


def check_number_range(value, name: str, lo: float, hi: float, unit: str = "", *,
                       low_open: bool = False) -> float:
    """Require a finite real number in ``[lo, hi]`` (``(lo, hi]`` with ``low_open``).

    Bools, NaN, infinities and complex numbers are rejected.

    Parameters
    ----------
    value : float
        The value to check.
    name : str
        Argument name for the message.
    lo, hi : float
        Bounds of the accepted range.
    unit : str
        Unit named in the message (e.g. ``"px"``).
    low_open : bool
        Exclude ``lo`` itself.

    Returns
    -------
    float
        ``value`` as a Python float.

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        ``value`` is not finite or lies outside the range.

    Examples
    --------
    >>> check_number_range(1.5, "blur_sigma", 0.0, 20.0, "px")
    1.5
    >>> check_number_range(1e4, "blur_sigma", 0.0, 20.0, "px")
    Traceback (most recent call last):
    ...
    ValueError: blur_sigma must be a real number in [0, 20] px, got 10000.0
    """
    bracket = "(" if low_open else "["
    span = f"{bracket}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")
    if isinstance(value, (bool, complex, np.bool_, np.complexfloating)):
        raise TypeError(f"{name} must be a real number in {span}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number in {span}, got {value!r}") from None
    below = x <= lo if low_open else x < lo
    if not np.isfinite(x) or below or x > hi:
        raise ValueError(f"{name} must be a real number in {span}, got {x!r}")
    return x


def check_angles_rad(arr: np.ndarray, name: str, what: str = "angles") -> np.ndarray:
    """Refuse angles that cannot be radians: any finite magnitude above ``MAX_ANGLE_RAD``.

    Angles in degrees passed where radians are expected would otherwise be wrapped into
    arbitrary angles and fitted without a word; a huge value (``1e308``) likewise.

    Parameters
    ----------
    arr : numpy.ndarray
        The angles; NaN (a missing estimate) is ignored.
    name : str
        The argument's name, used in the error message.
    what : str, default "angles"
        What the values are, for the message (e.g. ``"configurations"``).

    Returns
    -------
    numpy.ndarray
        ``arr`` unchanged.

    Raises
    ------
    ValueError
        A finite value beyond ``+-MAX_ANGLE_RAD``; the message gives the range found and,
        when it fits degrees (within +-360), says to convert with ``numpy.radians``.

    Examples
    --------
    >>> check_angles_rad(np.array([0.5, -3.0, np.nan]), "E").shape
    (3,)
    >>> check_angles_rad(np.array([10.0, 113.0]), "E")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: E must be angles in radians (...), got values in [10, 113]: these look like degrees: ...
    """
    finite = arr[np.isfinite(arr)]
    if finite.size and np.max(np.abs(finite)) > MAX_ANGLE_RAD + 1e-9:
        lo, hi = float(np.min(finite)), float(np.max(finite))
        hint = (f"these look like degrees: pass numpy.radians({name})" if max(-lo, hi) <= 360.0
                else "far beyond any angle; check the labels")
        raise ValueError(f"{name} must be {what} in radians (|value| <= 4 pi; ZYX Euler angles lie in "
                         f"[-pi, pi]), got values in [{lo:.6g}, {hi:.6g}]: {hint}")
    return arr


def check_spread(y: np.ndarray, name: str) -> np.ndarray:
    """Refuse training labels without spread: every finite row of ``y`` the same.

    An estimator learns how the descriptors change with the labels; labels that never
    change would make it predict that one label for every input.

    Parameters
    ----------
    y : numpy.ndarray, shape (n, k)
        Training labels, one row per sample; rows with NaN are ignored.
    name : str
        The argument's name, used in the error message.

    Returns
    -------
    numpy.ndarray
        ``y`` unchanged.

    Raises
    ------
    ValueError
        At least two finite rows, all equal.

    Examples
    --------
    >>> check_spread(np.array([[0.0, 1.0], [0.0, 2.0]]), "y").shape   # one column may be constant
    (2, 2)
    >>> check_spread(np.zeros((3, 2)), "y")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: y has no spread: all 3 training labels are the same ([0, 0]); an estimator needs ...
    """
    rows = y[np.all(np.isfinite(y), axis=1)]
    if len(rows) >= 2 and np.all(rows == rows[0]):
        shown = ", ".join(f"{v:.6g}" for v in rows[0])
        raise ValueError(f"{name} has no spread: all {len(rows)} training labels are the same ([{shown}]); "
                         "an estimator needs labels that vary (are the angle columns filled in?)")
    return y
