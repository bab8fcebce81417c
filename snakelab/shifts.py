"""Image-level domain shifts: what a real camera does to a frame that the renderer did not.

One job: change finished BGR uint8 images the way another sensor, lens, light or codec
would, with OpenCV, so that a study can ask how the method degrades (and what makes it
robust). Scene-level shifts (a textured or cluttered background, occluders, a rig moved
after training) are rendered instead (``snakelab.render`` options ``background``,
``clutter``, ``occluder``; ``snakelab.camera.StereoRig.moved``).

* ``sensor_noise(image, sigma, rng)`` -- additive Gaussian noise [grey levels];
* ``blur(image, sigma)`` -- Gaussian optical blur [px];
* ``brightness(image, gain)`` -- a global gain (exposure, light level), clipped at 255;
* ``white_balance(image, shift)`` -- another light colour: gains ``(1 - shift, 1, 1 + shift)``
  on (B, G, R) (positive: warmer), or any three gains;
* ``jpeg(image, quality)`` -- JPEG compression at a quality in ``[1, 100]``;
* ``resize(image, size)`` -- another resolution brought to ``(width, height)``
  (``INTER_AREA`` when shrinking, ``INTER_LINEAR`` when enlarging), what a user of another
  camera does before handing frames to a fitted pipeline.

``SHIFTS`` maps each name to its function and the range of its strength; ``apply_shift``
applies one by name; ``randomize_pair`` draws a random combination for a stereo pair
(domain randomisation in training). Every function returns a new array and leaves its
input untouched; randomness comes from the ``rng`` argument only.

Examples
--------
>>> image = np.full((4, 6, 3), 100, np.uint8)
>>> brightness(image, 1.5)[0, 0].tolist(), white_balance(image, 0.2)[0, 0].tolist()
([150, 150, 150], [80, 100, 120])
>>> apply_shift("jpeg", image, 90).shape
(4, 6, 3)
"""

from __future__ import annotations

from types import MappingProxyType

import cv2
import numpy as np

from ._checks import as_generator, check_int_range, check_number_range
from .segmentation import check_image

__all__ = ["DEFAULT_RANDOMIZATION", "SHIFTS", "apply_shift", "blur", "brightness", "jpeg",
           "randomize_pair", "resize", "sensor_noise", "white_balance"]


def sensor_noise(image, sigma: float, rng) -> np.ndarray:
    """Additive Gaussian sensor noise, independent per pixel and channel.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    sigma : float
        Standard deviation [grey levels], in ``[0, 64]``.
    rng : numpy.random.Generator or int
        Generator (or seed) of the noise.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The noisy image (clipped to 0..255).

    Raises
    ------
    TypeError, ValueError
        A bad image, sigma or generator.

    Examples
    --------
    >>> a = sensor_noise(np.full((8, 8, 3), 128, np.uint8), 5.0, 0)
    >>> bool(np.array_equal(a, sensor_noise(np.full((8, 8, 3), 128, np.uint8), 5.0, 0)))
    True
    """
    image = check_image(image)
    sigma = check_number_range(sigma, "sigma", 0.0, 64.0, "grey levels")
    rng = as_generator(rng)
    if sigma == 0:
        return image.copy()
    noise = rng.standard_normal(image.shape, dtype=np.float32) * np.float32(sigma)
    return cv2.add(image.astype(np.float32), noise, dtype=cv2.CV_8U)


def blur(image, sigma: float) -> np.ndarray:
    """Gaussian optical blur (``cv2.GaussianBlur``, kernel from sigma).

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    sigma : float
        Standard deviation [px], in ``[0, 20]``.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The blurred image.

    Raises
    ------
    TypeError, ValueError
        A bad image or sigma.

    Examples
    --------
    >>> image = np.zeros((9, 9, 3), np.uint8); image[4, 4] = 255
    >>> int(blur(image, 1.0)[4, 4, 0]) < 255
    True
    """
    image = check_image(image)
    sigma = check_number_range(sigma, "sigma", 0.0, 20.0, "px")
    return image.copy() if sigma == 0 else cv2.GaussianBlur(image, (0, 0), sigma)


def brightness(image, gain: float) -> np.ndarray:
    """A global gain on every channel (exposure or light level), saturated at 255.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    gain : float
        Factor, in ``(0, 4]``.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The image times ``gain``.

    Raises
    ------
    TypeError, ValueError
        A bad image or gain.

    Examples
    --------
    >>> brightness(np.full((1, 1, 3), 200, np.uint8), 1.5)[0, 0].tolist()
    [255, 255, 255]
    """
    image = check_image(image)
    gain = check_number_range(gain, "gain", 0.0, 4.0, "(factor)", low_open=True)
    return cv2.convertScaleAbs(image, alpha=gain)


def white_balance(image, shift) -> np.ndarray:
    """Another colour of the light: per-channel gains on (B, G, R).

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    shift : float or sequence of 3 float
        A number ``s`` in ``[-0.9, 0.9]``: gains ``(1 - s, 1, 1 + s)`` (positive: warmer
        light, more red and less blue); or the three gains (B, G, R), each in ``[0, 4]``.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The image with each channel scaled (saturated at 255).

    Raises
    ------
    TypeError, ValueError
        A bad image or shift.

    Examples
    --------
    >>> white_balance(np.full((1, 1, 3), 100, np.uint8), (0.5, 1.0, 2.0))[0, 0].tolist()
    [50, 100, 200]
    """
    image = check_image(image)
    if np.ndim(shift) == 0:
        s = check_number_range(shift, "shift", -0.9, 0.9, "(relative change of blue and red)")
        gains = (1.0 - s, 1.0, 1.0 + s)
    else:
        gains = tuple(shift)
        if len(gains) != 3:
            raise ValueError(f"shift must be a number or three gains (B, G, R), got {shift!r}")
        gains = tuple(check_number_range(g, "shift gains", 0.0, 4.0, "(factor)") for g in gains)
    table = np.clip(np.rint(np.arange(256.0)[:, None] * np.array(gains)), 0, 255).astype(np.uint8)
    return cv2.LUT(image, np.ascontiguousarray(table.reshape(256, 1, 3)))


def jpeg(image, quality: int) -> np.ndarray:
    """JPEG compression and decompression (``cv2.imencode`` / ``cv2.imdecode``).

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    quality : int
        JPEG quality, in ``[1, 100]`` (OpenCV's default is 95).

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The decoded image.

    Raises
    ------
    TypeError, ValueError
        A bad image or quality.

    Examples
    --------
    >>> image = np.random.default_rng(0).integers(0, 256, (16, 16, 3)).astype(np.uint8)
    >>> bool(np.abs(jpeg(image, 20).astype(int) - image).mean() > 1)
    True
    """
    image = check_image(image)
    quality = check_int_range(quality, "quality", 1, 100)
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:  # pragma: no cover - OpenCV encodes any 3-channel uint8 image
        raise ValueError("OpenCV could not encode the image as JPEG")
    return cv2.imdecode(data, cv2.IMREAD_COLOR)


def resize(image, size) -> np.ndarray:
    """An image of another resolution brought to ``size`` (what a fitted pipeline needs).

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    size : tuple of int
        ``(width, height)`` [px], each in ``[1, 16384]``.

    Returns
    -------
    numpy.ndarray, shape (height, width, 3), uint8
        Resampled with ``cv2.INTER_AREA`` when shrinking, ``cv2.INTER_LINEAR`` otherwise
        (the image itself, copied, when the size is already right).

    Raises
    ------
    TypeError, ValueError
        A bad image or size.

    Examples
    --------
    >>> resize(np.zeros((480, 640, 3), np.uint8), (320, 240)).shape
    (240, 320, 3)
    """
    image = check_image(image)
    try:
        w, h = size
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) in pixels, got {size!r}") from None
    w, h = check_int_range(w, "size[0] (width)", 1, 16384), check_int_range(h, "size[1] (height)", 1, 16384)
    if (w, h) == (image.shape[1], image.shape[0]):
        return image.copy()
    shrink = w * h < image.shape[0] * image.shape[1]
    return cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


SHIFTS = MappingProxyType({
    "noise": (0.0, 64.0),
    "blur": (0.0, 20.0),
    "brightness": (0.05, 4.0),
    "white_balance": (-0.9, 0.9),
    "jpeg": (1, 100),
})
"""The image-level shifts ``apply_shift`` knows and the range of each one's strength
(noise sigma [grey levels], blur sigma [px], gain, white-balance shift, JPEG quality)."""

DEFAULT_RANDOMIZATION = MappingProxyType({
    "noise": (0.0, 8.0),
    "blur": (0.0, 1.5),
    "brightness": (0.6, 1.4),
    "white_balance": (-0.15, 0.15),
    "jpeg": (40, 100),
})
"""Ranges ``randomize_pair`` draws each shift's strength from (uniformly), by default."""


def apply_shift(name: str, image, strength, rng=None) -> np.ndarray:
    """One shift of ``SHIFTS`` by name.

    Parameters
    ----------
    name : str
        A key of ``SHIFTS``.
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.
    strength : float
        The shift's parameter (see ``SHIFTS``).
    rng : numpy.random.Generator, int or None
        Generator (or seed) of the noise; only ``"noise"`` needs one.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The shifted image.

    Raises
    ------
    ValueError
        An unknown name or a strength out of range (or no ``rng`` for noise).

    Examples
    --------
    >>> apply_shift("brightness", np.full((1, 1, 3), 100, np.uint8), 0.5)[0, 0].tolist()
    [50, 50, 50]
    """
    if name not in SHIFTS:
        raise ValueError(f"name must be one of {sorted(SHIFTS)}, got {name!r}")
    if name == "noise":
        if rng is None:
            raise ValueError("the noise shift needs rng (a numpy.random.Generator or a seed)")
        return sensor_noise(image, strength, rng)
    if name == "jpeg":
        return jpeg(image, int(round(strength)))
    return {"blur": blur, "brightness": brightness, "white_balance": white_balance}[name](image, strength)


def randomize_pair(left, right, rng, ranges=DEFAULT_RANDOMIZATION) -> tuple[np.ndarray, np.ndarray]:
    """A random combination of the shifts on a stereo pair (domain randomisation).

    Each shift of ``ranges`` is applied with a strength drawn uniformly from its range:
    the light (brightness, white balance) and the codec (JPEG) are the same for both
    images, blur and noise are drawn per camera. The order is the camera's: optics
    (blur), light, sensor noise, codec.

    Parameters
    ----------
    left, right : numpy.ndarray, shape (H, W, 3), uint8
        A BGR stereo pair.
    rng : numpy.random.Generator or int
        Generator (or seed) of the strengths and the noise.
    ranges : mapping of str to (float, float)
        ``{shift name: (low, high)}``, names from ``SHIFTS``; leave a shift out to skip it.

    Returns
    -------
    tuple of numpy.ndarray
        The shifted ``(left, right)``.

    Raises
    ------
    ValueError
        An unknown shift or a range outside ``SHIFTS``.

    Examples
    --------
    >>> a = np.full((8, 8, 3), 120, np.uint8)
    >>> l1, r1 = randomize_pair(a, a, 3)
    >>> l2, r2 = randomize_pair(a, a, 3)
    >>> bool(np.array_equal(l1, l2) and np.array_equal(r1, r2))
    True
    """
    rng = as_generator(rng)
    unknown = sorted(set(ranges) - set(SHIFTS))
    if unknown:
        raise ValueError(f"ranges has unknown shifts {unknown} (known: {sorted(SHIFTS)})")
    for name, (lo, hi) in ranges.items():
        top = SHIFTS[name]
        if not top[0] <= lo <= hi <= top[1]:
            raise ValueError(f"ranges[{name!r}] must be (low, high) inside {top}, got {(lo, hi)}")

    def draw(name):
        lo, hi = ranges[name]
        return lo + (hi - lo) * rng.random()

    images = [check_image(left, "left"), check_image(right, "right")]
    if "blur" in ranges:
        images = [blur(im, draw("blur")) for im in images]
    for name in ("brightness", "white_balance"):
        if name in ranges:
            s = draw(name)
            images = [apply_shift(name, im, s) for im in images]
    if "noise" in ranges:
        images = [sensor_noise(im, draw("noise"), rng) for im in images]
    if "jpeg" in ranges:
        q = int(round(draw("jpeg")))
        images = [jpeg(im, q) for im in images]
    return images[0], images[1]
