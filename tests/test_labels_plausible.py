"""Labels that cannot be right are refused, never fitted into a confident wrong model.

Angles in the wrong unit (a CSV in radians, arrays in degrees), labels without spread,
absurd values, too few frames for the RBF, and duplicate training frames that would
tighten the novelty reference.
"""

import subprocess
import sys
import warnings

import numpy as np
import pytest

from snakelab import io
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.estimation import ConfigurationEstimator
from snakelab.pipeline import StereoPipeline
from snakelab.render import render_stereo
from snakelab.robot import Robot
from snakelab.tracking import ConfigurationTracker

ROBOT = Robot()


def _workspace(n, seed=0):
    return ROBOT.euler_targets(sample_workspace(n, np.random.default_rng(seed)))


def _descriptors(E, seed=0, d=24):
    """Descriptors that depend smoothly on the angles: ``(n, n_seg, d)``."""
    return np.tanh(E @ np.random.default_rng(seed).normal(size=(3, d)))


def _csv(folder, values_deg, name="labels.csv"):
    """A labels CSV whose angle cells hold ``values_deg`` as written."""
    n = len(values_deg)
    return io.write_labels(folder / name, [folder / f"l{i}.png" for i in range(n)],
                           [folder / f"r{i}.png" for i in range(n)], np.radians(values_deg))


# ---------------------------------------------------------------- angle units

def test_labels_in_radians_are_refused_with_what_to_do(tmp_path):
    E = _workspace(40)
    degrees = _csv(tmp_path, np.degrees(E), "degrees.csv")
    np.testing.assert_allclose(io.read_labels(degrees).euler, E, atol=1e-12)  # the right unit reads
    radians = _csv(tmp_path, E, "radians.csv")  # the same angles written in radians
    with pytest.raises(ValueError, match=r"radians\.csv.*look like radians.*numpy\.degrees.*small_angles=True"):
        io.read_labels(radians)
    small = io.read_labels(radians, small_angles=True)  # the documented way out
    np.testing.assert_allclose(small.euler, np.radians(E), atol=1e-12)


def test_configuration_labels_in_radians_are_refused(tmp_path):
    configs = sample_workspace(20, np.random.default_rng(1))
    cols = io.label_columns(3, "configuration")
    lines = ["left,right," + ",".join(cols)]
    lines += [f"l{i}.png,r{i}.png," + ",".join(repr(float(v)) for v in c.ravel()) for i, c in enumerate(configs)]
    (tmp_path / "c.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="look like radians"):
        io.read_labels(tmp_path / "c.csv")


def test_an_absurd_label_in_the_csv_is_refused_not_wrapped(tmp_path):
    values = np.degrees(_workspace(6))
    values[3, 1, 2] = 1e308
    with pytest.raises(ValueError, match=r"line 5: column seg2_gamma .*1e\+308.*\[-360, 360\]"):
        io.read_labels(_csv(tmp_path, values))


def test_cli_fit_refuses_labels_in_radians(tmp_path):
    p = _csv(tmp_path, _workspace(30))
    run = subprocess.run([sys.executable, "-m", "snakelab", "fit", str(p), "--colors",
                          "0,0,255;0,255,0;255,0,0", "--model", str(tmp_path / "m"), "--no-progress"],
                         cwd=tmp_path, text=True, stdin=subprocess.DEVNULL, capture_output=True, timeout=120)
    lines = run.stderr.strip().splitlines()
    assert run.returncode != 0 and len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    assert "look like radians" in lines[0]
    assert not list(tmp_path.glob("m*")), "no model may be saved"


@pytest.mark.parametrize("make", [ConfigurationEstimator, ConfigurationEstimator.paper])
def test_degrees_passed_to_fit_are_refused_naming_y_and_the_range(make):
    E = _workspace(40)
    H = _descriptors(E)
    with pytest.raises(ValueError, match=r"y must be angles in radians .*got values in \[-\d+\.?\d*, \d+\.?\d*\]"
                                         r".*degrees.*numpy\.radians"):
        make().fit(H, np.degrees(E))


@pytest.mark.parametrize("value", [1e308, -13.0])
def test_an_absurd_angle_passed_to_fit_is_refused_not_wrapped(value):
    E = _workspace(40)
    y = E.copy()
    y[5, 2, 0] = value
    with pytest.raises(ValueError, match="y must be angles in radians"):
        ConfigurationEstimator.paper().fit(_descriptors(E), y)


def test_degrees_passed_to_the_tracker_are_refused_naming_the_argument():
    E = _workspace(60)
    rng = np.random.default_rng(2)
    measured = E + rng.normal(0, 0.02, E.shape)
    sequences = [np.linspace(E[0], E[1], 20)]
    ConfigurationTracker().fit(measured, E, sequences)  # radians: fine
    with pytest.raises(ValueError, match=r"E_true must be angles in radians .*degrees"):
        ConfigurationTracker().fit(measured, np.degrees(E), sequences)
    with pytest.raises(ValueError, match=r"E_measured must be angles in radians"):
        ConfigurationTracker().fit(np.degrees(measured), E, sequences)
    with pytest.raises(ValueError, match=r"sequences\[0\] must be angles in radians"):
        ConfigurationTracker().fit(measured, E, [np.degrees(s) for s in sequences])


def test_degrees_passed_to_the_pipeline_are_refused():
    configs = sample_workspace(20, np.random.default_rng(5))
    frames = render_stereo(ROBOT, StereoRig.default(), configs, rng=5)
    E = ROBOT.euler_targets(configs)
    with pytest.raises(ValueError, match="^E must be angles in radians"):  # named as the pipeline's argument
        StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(
            [f.left for f in frames], [f.right for f in frames], np.degrees(E))


# ---------------------------------------------------------------- labels without spread

@pytest.mark.parametrize("make", [ConfigurationEstimator, ConfigurationEstimator.paper])
@pytest.mark.parametrize("fill", [0.0, 0.3])
def test_labels_without_spread_are_refused(make, fill):
    E = _workspace(40)
    with pytest.raises(ValueError, match=r"y has no spread: all 120 training labels are the same"):
        make().fit(_descriptors(E), np.full_like(E, fill))


def test_labels_with_one_constant_angle_are_still_accepted():
    E = _workspace(40)
    E[..., 0] = 0.0  # a planar robot: alpha never changes, the others do
    ConfigurationEstimator.paper().fit(_descriptors(E), E)


# ---------------------------------------------------------------- too few frames

@pytest.mark.parametrize("make, needed", [
    (ConfigurationEstimator, 5),  # segments 2 and 3 pooled: 9 samples are 5 frames
    (lambda: ConfigurationEstimator.paper(degree=2, per_segment=True), 6),
])
def test_too_few_frames_say_how_many_are_needed(make, needed):
    E = _workspace(4)
    with pytest.raises(ValueError, match=rf"fit needs at least {needed} training frames, got 4 ") as info:
        make().fit(_descriptors(E, d=240), E)
    assert "degree" not in str(info.value).split("needs")[0]


# ---------------------------------------------------------------- duplicate frames

def test_duplicate_training_frames_leave_the_novelty_spread_unchanged():
    configs = sample_workspace(24, np.random.default_rng(6))
    frames = render_stereo(ROBOT, StereoRig.default(), configs, rng=6)
    lefts, rights, E = [f.left for f in frames], [f.right for f in frames], ROBOT.euler_targets(configs)

    def fit(lefts, rights, E):
        return StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(lefts, rights, E)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        once = fit(lefts, rights, E)
    assert not [w for w in caught if "repeat" in str(w.message)]  # no duplicates, no such warning
    with pytest.warns(UserWarning, match=r"24 training frame\(s\) repeat an earlier one exactly"):
        twice = fit(lefts + lefts, rights + rights, np.concatenate([E, E]))
    a, b = once.input_model_, twice.input_model_
    for ref_a, ref_b, spread_a, spread_b in zip(a.references, b.references, a.reference_spread,
                                                b.reference_spread, strict=True):
        np.testing.assert_array_equal(ref_a, ref_b)
        np.testing.assert_array_equal(spread_a, spread_b)
