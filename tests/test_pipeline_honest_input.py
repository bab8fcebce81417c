"""What the images say, and a fitted StereoPipeline must not hide: a segment cut off by the
image border is not estimated, identical left and right views are suspicious, warnings name
frames by their index in the whole sequence, and a model fitted under a suspicion repeats it
at every later use, also after a save and a load."""

import warnings

import cv2
import numpy as np
import pytest

from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.estimation import ConfigurationEstimator
from snakelab.pipeline import StereoPipeline, SuspiciousInputWarning
from snakelab.render import render_stereo
from snakelab.robot import DEFAULT_COLORS_BGR, Robot

ROBOT = Robot()
BACKGROUND = (182, 182, 182)  # the plain background of snakelab.render


@pytest.fixture(scope="module")
def frames():
    configs = sample_workspace(110, np.random.default_rng(21))
    return render_stereo(ROBOT, StereoRig.default(), configs, rng=21, noise_sigma=2.0), ROBOT.euler_targets(configs)


def _pairs(frames):
    return [f.left for f in frames], [f.right for f in frames]


@pytest.fixture(scope="module")
def pipe(frames):
    fr, E = frames
    return StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(*_pairs(fr[:60]), E[:60])


def _quiet_predict_many(pipe, lefts, rights, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        E = pipe.predict_many(lefts, rights, **kw)
    return E, [str(w.message) for w in caught if issubclass(w.category, SuspiciousInputWarning)]


# ---------------------------------------------------------------- a robot partly out of the frame
def _rows(mask):
    rows = np.flatnonzero(mask.any(axis=1))
    return rows.min(), rows.max()


def _cut_at_the_top(frame):
    """The frame's images moved up so that the distal segment's upper half is above the top edge
    (None if the distal segment is not the topmost one in both views)."""
    shift = 0
    for masks in (frame.masks_left, frame.masks_right):
        tops = [_rows(m)[0] for m in masks]
        top, bottom = _rows(masks[2])
        if np.argmin(tops) != 2 or min(tops[:2]) - (top + bottom) // 2 < 12:
            return None
        shift = max(shift, (top + bottom) // 2)
    out = []
    for image in (frame.left, frame.right):
        moved = np.empty_like(image)
        moved[:] = BACKGROUND
        moved[:-shift] = image[shift:]
        out.append(moved)
    return out


def test_a_segment_cut_off_by_the_top_edge_is_not_estimated_and_said_so(frames, pipe):
    fr, _ = frames
    cut = [p for p in (_cut_at_the_top(f) for f in fr[60:]) if p is not None][:4]
    assert len(cut) >= 2
    lefts, rights = [p[0] for p in cut], [p[1] for p in cut]
    E, messages = _quiet_predict_many(pipe, lefts, rights)
    assert np.isnan(E[:, 2]).all()  # the distal segment, half out of view
    assert np.isfinite(E[:, :2]).all()  # the whole ones are still estimated
    assert any("segment 3 touches the border of the image" in m and "not estimated" in m for m in messages)
    with pytest.warns(SuspiciousInputWarning, match="segment 3 touches the border"):
        one = pipe.predict(lefts[0], rights[0])
    assert np.isnan(one[2]).all() and np.isfinite(one[:2]).all()


def test_a_segment_at_the_border_of_the_region_of_interest_is_cut_off(frames, pipe):
    from snakelab.descriptors import describe_stereo
    from snakelab.input_checks import at_border

    fr, _ = frames
    f = next(f for f in fr[60:] if _cut_at_the_top(f) is not None)
    y0 = max(sum(_rows(m[2])) // 2 for m in (f.masks_left, f.masks_right))  # through segment 3
    box = (0, y0, 640, 480)
    d = describe_stereo(f.left, f.right, pipe.segmenter_, region=box, **pipe.descriptor_options_)
    assert at_border([d], box).tolist() == [[False, False, True]]
    assert not at_border([d], (0, 0, 640, 480)).any()
    cropped = StereoPipeline.from_fitted(pipe.segmenter_, pipe.estimator_, roi=box)
    with pytest.warns(SuspiciousInputWarning, match="segment 3 touches the border of the image "
                                                   r"\(or of the region of interest\)"):
        E = cropped.predict(f.left, f.right)
    assert np.isnan(E[2]).all() and np.isfinite(E[:2]).all()


def test_clean_benchmark_frames_are_not_refused_by_the_border_check(frames, pipe):
    from snakelab.input_checks import at_border

    fr, _ = frames
    E, messages = _quiet_predict_many(pipe, *_pairs(fr[60:]))
    assert not any("border" in m for m in messages)
    d = pipe._run(*_pairs(fr[60:]), False)[-1]
    assert not at_border(d, pipe.roi_).any()


# ---------------------------------------------------------------- frame indices are global
def test_warnings_name_frames_by_their_global_index_beyond_32_frames(frames, pipe):
    fr, _ = frames
    lefts, rights = _pairs(fr[60:108])
    lefts[40], rights[40] = lefts[40][..., ::-1].copy(), rights[40][..., ::-1].copy()  # RGB: a bad frame
    _, whole = _quiet_predict_many(pipe, lefts, rights)
    assert whole and all("frame(s) [40]" in m for m in whole), whole
    _, first_chunk = _quiet_predict_many(pipe, lefts[:32], rights[:32], first_frame=0)
    _, chunk = _quiet_predict_many(pipe, lefts[32:], rights[32:], first_frame=32)
    assert not first_chunk
    assert chunk and all("frame(s) [40]" in m and "[8]" not in m for m in chunk), chunk
    assert "in frames 32..47" in chunk[0]
    with pytest.raises(ValueError, match="first_frame"):
        pipe.predict_many(lefts[:2], rights[:2], first_frame=-1)


def test_the_cli_names_the_global_frame_beyond_its_chunk_of_32(tmp_path, frames, pipe, capsys):
    from snakelab.__main__ import main

    fr, _ = frames
    lefts, rights = _pairs(fr[60:108])
    lefts[40], rights[40] = lefts[40][..., ::-1].copy(), rights[40][..., ::-1].copy()
    for side, images in (("left", lefts), ("right", rights)):
        (tmp_path / side).mkdir()
        for i, image in enumerate(images):
            cv2.imwrite(str(tmp_path / side / f"f{i:03d}.png"), image)
    model = pipe.save(tmp_path / "m")
    code = main(["predict", "--model", str(model), "--left", str(tmp_path / "left"), "--right",
                 str(tmp_path / "right"), "--out", str(tmp_path / "p.csv"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0
    assert "frame(s) [8]" not in err, err  # not the frame's index within its chunk of 32
    assert "frame(s) [40]" in err, err


# ---------------------------------------------------------------- identical left and right images
def test_identical_left_and_right_images_are_suspicious(frames, pipe):
    fr, E = frames
    lefts = [f.left for f in fr[60:70]]
    with pytest.warns(SuspiciousInputWarning, match=r"frame\(s\) \[0, 1, .*left and right views are identical"):
        pipe.predict_many(lefts, lefts)
    with pytest.warns(SuspiciousInputWarning, match="left and right views are identical"):
        pipe.predict(fr[61].left, fr[61].left)
    with pytest.raises(ValueError, match="suspicious input in the training frames: .* views are identical"):
        StereoPipeline(on_suspicious_input="raise", estimator=ConfigurationEstimator.paper(n_components=5)).fit(
            [f.left for f in fr[:30]], [f.left for f in fr[:30]], E[:30])
    _, messages = _quiet_predict_many(pipe, *_pairs(fr[60:70]))
    assert not any("identical" in m for m in messages)  # a real stereo pair is not


# ---------------------------------------------------------------- a suspicion is carried by the model
@pytest.fixture(scope="module")
def suspect(frames):
    """A pipeline fitted with the marker colours distal first (fit warns)."""
    fr, E = frames
    colors = [DEFAULT_COLORS_BGR[k] for k in (2, 1, 0)]
    with pytest.warns(SuspiciousInputWarning, match="base end does not stay put"):
        return StereoPipeline(segment_colors=colors, estimator=ConfigurationEstimator.paper(n_components=5)).fit(
            *_pairs(fr[:40]), E[:40])


def test_a_model_fitted_under_a_suspicion_repeats_it_after_save_and_load(tmp_path, frames, suspect):
    fr, E = frames
    fitted = suspect
    assert any("base end does not stay put" in s for s in fitted.fit_suspicions_)
    loaded = StereoPipeline.load(fitted.save(tmp_path / "suspect"))
    assert loaded.fit_suspicions_ == fitted.fit_suspicions_
    match = "in the frames this model was fitted on .*base end does not stay put"
    with pytest.warns(SuspiciousInputWarning, match=match):
        loaded.predict(fr[70].left, fr[70].right)
    with pytest.warns(SuspiciousInputWarning, match=match):
        loaded.predict_many(*_pairs(fr[70:73]))
    with pytest.warns(SuspiciousInputWarning, match=match):
        loaded.evaluate(*_pairs(fr[70:73]), E[70:73])
    loaded.set_params(on_suspicious_input="raise")
    with pytest.raises(ValueError, match=match):
        loaded.predict(fr[70].left, fr[70].right)


def test_a_model_fitted_on_clean_frames_carries_no_suspicion(pipe):
    assert pipe.fit_suspicions_ == ()


def test_the_cli_repeats_the_suspicion_a_model_carries(tmp_path, frames, suspect, capsys):
    from snakelab.__main__ import main

    fr, _ = frames
    for side in ("left", "right"):
        (tmp_path / side).mkdir()
        for i, f in enumerate(fr[70:73]):
            cv2.imwrite(str(tmp_path / side / f"f{i}.png"), getattr(f, side))
    model = suspect.save(tmp_path / "suspect")
    code = main(["predict", "--model", str(model), "--left", str(tmp_path / "left"), "--right",
                 str(tmp_path / "right"), "--out", str(tmp_path / "p.csv"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0
    assert "snakelab predict: warning: suspicious input in the frames this model was fitted on" in err, err
    assert "base end does not stay put" in err


def test_the_cli_warns_when_one_folder_is_given_for_both_cameras(tmp_path, frames, pipe, capsys):
    from snakelab.__main__ import main

    fr, _ = frames
    (tmp_path / "left").mkdir()
    for i, f in enumerate(fr[70:73]):
        cv2.imwrite(str(tmp_path / "left" / f"f{i}.png"), f.left)
    model = pipe.save(tmp_path / "m")
    code = main(["predict", "--model", str(model), "--left", str(tmp_path / "left"), "--right",
                 str(tmp_path / "left"), "--out", str(tmp_path / "p.csv"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0
    assert "snakelab predict: warning: suspicious input in 3 stereo pairs: frame(s) [0, 1, 2]: the left and " \
           "right views are identical" in err, err
