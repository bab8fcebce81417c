"""Tests of snakelab.shifts: image-level domain shifts with OpenCV, known values and determinism."""

import cv2
import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from snakelab import shifts

RNG = np.random.default_rng(0)
IMAGE = RNG.integers(0, 256, (48, 64, 3)).astype(np.uint8)


def test_shifts_leave_their_input_untouched():
    before = IMAGE.copy()
    for name, strength in (("noise", 4.0), ("blur", 1.0), ("brightness", 1.3), ("white_balance", 0.1),
                           ("jpeg", 50)):
        out = shifts.apply_shift(name, IMAGE, strength, rng=1)
        assert out.shape == IMAGE.shape and out.dtype == np.uint8 and out is not IMAGE
    np.testing.assert_array_equal(IMAGE, before)


@given(st.floats(0.05, 4.0), st.integers(0, 255))
@example(1.1, 55)  # a tie in single precision: the case CI's hypothesis found
def test_brightness_is_a_saturated_gain(gain, value):
    out = shifts.brightness(np.full((2, 2, 3), value, np.uint8), gain)
    # OpenCV scales in single precision and rounds half to even: 55 * 1.1 is 60.5 there, so 60
    expected = np.rint(np.float32(value) * np.float32(gain))
    assert int(out[0, 0, 0]) == min(255, int(expected))


@given(st.floats(-0.9, 0.9))
def test_white_balance_scales_blue_and_red_oppositely(s):
    out = shifts.white_balance(np.full((1, 1, 3), 100, np.uint8), s)[0, 0].astype(int)
    np.testing.assert_array_equal(out, np.clip(np.rint(100 * np.array([1 - s, 1.0, 1 + s])), 0, 255))


def test_white_balance_takes_three_gains_and_checks_them():
    out = shifts.white_balance(np.full((1, 1, 3), 100, np.uint8), (0.5, 1.0, 3.0))
    assert out[0, 0].tolist() == [50, 100, 255]
    with pytest.raises(ValueError, match="three gains"):
        shifts.white_balance(IMAGE, (1.0, 1.0))
    with pytest.raises(ValueError, match=r"shift must be a real number in \[-0.9, 0.9\]"):
        shifts.white_balance(IMAGE, 1.5)


def test_noise_has_the_asked_spread_and_is_seeded():
    grey = np.full((200, 200, 3), 128, np.uint8)
    a = shifts.sensor_noise(grey, 5.0, 3)
    assert abs(float(np.std(a.astype(float) - 128)) - 5.0) < 0.2
    np.testing.assert_array_equal(a, shifts.sensor_noise(grey, 5.0, np.random.default_rng(3)))
    assert not np.array_equal(a, shifts.sensor_noise(grey, 5.0, 4))
    np.testing.assert_array_equal(shifts.sensor_noise(grey, 0.0, 1), grey)
    with pytest.raises(TypeError, match="rng must be"):
        shifts.sensor_noise(grey, 5.0, None)


def test_blur_is_opencv_gaussian_blur():
    np.testing.assert_array_equal(shifts.blur(IMAGE, 1.5), cv2.GaussianBlur(IMAGE, (0, 0), 1.5))
    np.testing.assert_array_equal(shifts.blur(IMAGE, 0.0), IMAGE)
    with pytest.raises(ValueError, match=r"sigma must be a real number in \[0, 20\] px"):
        shifts.blur(IMAGE, 50.0)


def test_jpeg_loses_more_at_lower_quality():
    smooth = cv2.GaussianBlur(IMAGE, (0, 0), 2.0)
    err = [np.abs(shifts.jpeg(smooth, q).astype(int) - smooth).mean() for q in (95, 50, 10)]
    assert err[0] < err[1] < err[2]
    with pytest.raises(ValueError, match=r"quality must be an integer in \[1, 100\]"):
        shifts.jpeg(IMAGE, 0)


def test_resize_shrinks_with_area_and_grows_linearly():
    big = np.kron(np.arange(12, dtype=np.uint8).reshape(3, 4), np.ones((2, 2), np.uint8))
    big = np.repeat(big[..., None], 3, axis=2)
    np.testing.assert_array_equal(shifts.resize(big, (4, 3))[..., 0], np.arange(12).reshape(3, 4))
    assert shifts.resize(IMAGE, (128, 96)).shape == (96, 128, 3)
    np.testing.assert_array_equal(shifts.resize(IMAGE, (64, 48)), IMAGE)
    with pytest.raises(ValueError, match="size must be"):
        shifts.resize(IMAGE, 64)
    with pytest.raises(ValueError, match=r"size\[0\] \(width\) must be an integer"):
        shifts.resize(IMAGE, (0, 10))


def test_apply_shift_refuses_unknown_names_and_noise_without_rng():
    with pytest.raises(ValueError, match="name must be one of"):
        shifts.apply_shift("fog", IMAGE, 1.0)
    with pytest.raises(ValueError, match="needs rng"):
        shifts.apply_shift("noise", IMAGE, 1.0)


def test_randomize_pair_is_seeded_shares_the_light_and_checks_ranges():
    a, b = shifts.randomize_pair(IMAGE, IMAGE, 5)
    c, d = shifts.randomize_pair(IMAGE, IMAGE, 5)
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(b, d)
    # only the light: both cameras get the same gain and white balance
    a, b = shifts.randomize_pair(IMAGE, IMAGE, 6, {"brightness": (0.6, 1.4), "white_balance": (-0.1, 0.1)})
    np.testing.assert_array_equal(a, b)
    # noise is drawn per camera
    a, b = shifts.randomize_pair(IMAGE, IMAGE, 6, {"noise": (3.0, 3.0)})
    assert not np.array_equal(a, b)
    with pytest.raises(ValueError, match="unknown shifts"):
        shifts.randomize_pair(IMAGE, IMAGE, 0, {"fog": (0, 1)})
    with pytest.raises(ValueError, match=r"ranges\['brightness'\] must be"):
        shifts.randomize_pair(IMAGE, IMAGE, 0, {"brightness": (0.0, 9.0)})
