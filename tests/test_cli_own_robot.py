"""The own-robot commands end to end, as a user runs them (``python -m snakelab`` in subprocesses):
export a synthetic set, fit on it, predict, evaluate; every bad input is one clear line and a
non-zero exit."""

import csv
import json
import shutil
import zipfile

import cv2
import numpy as np
import pytest
from test_cli import assert_one_clear_line, snakelab

from snakelab import persistence

COLORS = "40,40,230;40,200,40;230,110,30"


def ok(run):
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    return run


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """An exported set (36 frames), a held-out one (8 frames) and a model fitted on the first."""
    root = tmp_path_factory.mktemp("own-robot")
    cache = str(root / "cache")
    ok(snakelab("export", "--frames", "36", "--out", "train", "--cache-dir", cache, "--no-progress", cwd=root))
    ok(snakelab("export", "--frames", "8", "--seed", "5", "--out", "test", "--cache-dir", cache, "--no-progress",
                cwd=root))
    fit = ok(snakelab("fit", "train/labels.csv", "--colors", COLORS, "--model", "models/m", "--no-progress", cwd=root))
    return root, fit


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_export_writes_images_and_labels_in_the_documented_layout(work):
    root, _ = work
    rows = _rows(root / "train" / "labels.csv")
    assert rows[0] == ["left", "right"] + [f"seg{k}_{a}" for k in (1, 2, 3) for a in ("alpha", "beta", "gamma")]
    assert len(rows) == 37 and rows[1][:2] == ["left/frame_000000.png", "right/frame_000000.png"]
    image = cv2.imread(str(root / "train" / rows[5][0]))
    assert image.shape == (480, 640, 3)
    angles = np.array([[float(c) for c in r[2:]] for r in rows[1:]])
    assert np.all(np.abs(angles) <= 180) and angles.std() > 5  # degrees, not radians
    assert len(list((root / "train" / "right").iterdir())) == 36


def test_fit_saves_a_model_predict_writes_the_same_columns_evaluate_prints_the_table(work):
    root, fit = work
    assert "fitted on 36 frames (3 segments, 640 x 480 px" in fit.stdout
    assert sorted(p.name for p in (root / "models").iterdir()) == ["m.skops"]
    assert "model: models/m.skops" in fit.stdout
    assert persistence.read_header(root / "models" / "m.skops")["kind"] == "snakelab.pipeline.StereoPipeline"
    run = ok(snakelab("predict", "--model", "models/m", "--labels", "test/labels.csv", "--out", "pred.csv",
                      "--no-progress", cwd=root))
    assert "8 frames -> pred.csv" in run.stdout
    pred, truth = _rows(root / "pred.csv"), _rows(root / "test" / "labels.csv")
    assert pred[0] == truth[0] and len(pred) == 9
    assert [r[:2] for r in pred[1:]] == [["test/" + c for c in r[:2]] for r in truth[1:]]  # relative to pred.csv
    for r in pred[1:]:
        for k in range(3):  # a segment is three numbers or three empty cells
            cells = r[2 + 3 * k: 5 + 3 * k]
            assert all(cells) or not any(cells)
    same = ok(snakelab("predict", "--model", "models/m", "--left", "test/left", "--right", "test/right",
                       "--out", "pred2.csv", "--no-progress", cwd=root))
    assert "8 frames" in same.stdout
    assert [r[2:] for r in _rows(root / "pred2.csv")] == [r[2:] for r in pred]
    ev = ok(snakelab("evaluate", "--model", "models/m.skops", "test/labels.csv", "--no-progress", cwd=root))
    lines = ev.stdout.splitlines()
    assert lines[0].startswith("test/labels.csv: 8 frames, 3 segments")
    table = {line[:24].strip(): line[24:].split() for line in lines[2:]}
    assert set(table) == {"all segments [deg]", "segment 1 [deg]", "segment 2 [deg]", "segment 3 [deg]"}
    assert all(np.isfinite(float(v)) for v in table["all segments [deg]"][:5])
    on_train = ok(snakelab("evaluate", "--model", "models/m", "train/labels.csv", "--no-progress", cwd=root))
    assert float(on_train.stdout.splitlines()[2][24:].split()[0]) < 1e-3  # RBF interpolates its nodes


def test_pick_colors_proposes_them_writes_a_preview_and_fits(work):
    root, _ = work
    run = ok(snakelab("fit", "train/labels.csv", "--pick-colors", "--model", "models/picked", "--no-progress",
                      cwd=root))
    assert 'proposed marker colours (BGR, proximal first): --colors "' in run.stdout
    preview = cv2.imread(str(root / "models" / "picked-colors.png"))
    assert preview.shape == (480 + 72, 640, 3)
    ok(snakelab("evaluate", "--model", "models/picked", "test/labels.csv", "--no-progress", cwd=root))


def test_progress_bars_go_to_stderr(work):
    root, _ = work
    run = ok(snakelab("predict", "--model", "models/m", "--labels", "test/labels.csv", "--out", "p.csv", cwd=root))
    assert "estimating" in run.stderr and "8/8" in run.stderr


def _copy_set(root, name):
    dst = root / name
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(root / "test", dst)
    return dst


@pytest.mark.parametrize("args, code, phrases", [
    (["fit", "missing.csv", "--colors", COLORS, "--model", "x"], 1, ["no such CSV file", "missing.csv"]),
    (["fit", "train/labels.csv", "--model", "x"], 2, ["give the marker colours with --colors"]),
    (["fit", "train/labels.csv", "--colors", "1,2", "--model", "x"], 2, ["--colors must be B,G,R triples"]),
    (["fit", "train/labels.csv", "--colors", "1,2,3;4,5,6", "--model", "x"], 2, ["gives 2 colours", "3 segments"]),
    (["fit", "train/labels.csv", "--colors", COLORS, "--pick-colors", "--model", "x"], 2, ["not both"]),
    (["predict", "--model", "models/m", "--out", "p.csv"], 2, ["give either --labels CSV or both --left"]),
    (["predict", "--model", "models/m", "--labels", "test/labels.csv", "--left", "test/left", "--right", "test/right",
      "--out", "p.csv"], 2, ["give either --labels CSV"]),
    (["predict", "--model", "models/none", "--labels", "test/labels.csv", "--out", "p.csv"], 1,
     ["no saved snakelab file at models/none.skops"]),
    (["predict", "--model", "models/m", "--left", "test/left", "--right", "nowhere", "--out", "p.csv"], 1,
     ["no such image folder"]),
    (["export", "--frames", "2", "--out", "train"], 2, ["is not an empty folder"]),
])
def test_bad_input_is_one_clear_line(work, args, code, phrases):
    root, _ = work
    run = snakelab(*args, "--no-progress", cwd=root)
    assert_one_clear_line(run, code, f"snakelab {args[0]}: error:", *phrases)


def test_bad_images_are_one_clear_line(work):
    root, _ = work
    bad = _copy_set(root, "bad-missing")
    (bad / "left" / "frame_000003.png").unlink()
    run = snakelab("evaluate", "--model", "models/m", "bad-missing/labels.csv", "--no-progress", cwd=root)
    assert_one_clear_line(run, 1, "snakelab evaluate: error:", "no such image file", "frame_000003.png")
    run = snakelab("predict", "--model", "models/m", "--left", "bad-missing/left", "--right", "bad-missing/right",
                   "--out", "p.csv", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "holds 7 images but", "holds 8", "each left image needs its right image")
    bad = _copy_set(root, "bad-broken")
    (bad / "right" / "frame_000002.png").write_bytes(b"\x89PNG but not really")
    run = snakelab("fit", "bad-broken/labels.csv", "--colors", COLORS, "--model", "x", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "frame_000002.png is not a readable image")
    bad = _copy_set(root, "bad-size")
    image = cv2.imread(str(bad / "left" / "frame_000004.png"))
    cv2.imwrite(str(bad / "left" / "frame_000004.png"), cv2.resize(image, (320, 240)))
    run = snakelab("evaluate", "--model", "models/m", "bad-size/labels.csv", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "frame_000004.png is 320 x 240 px, the other images are 640 x 480 px")


def test_another_resolution_needs_resize(work):
    root, _ = work
    small = _copy_set(root, "small")
    for side in ("left", "right"):
        for p in (small / side).iterdir():
            cv2.imwrite(str(p), cv2.resize(cv2.imread(str(p)), (320, 240), interpolation=cv2.INTER_AREA))
    run = snakelab("predict", "--model", "models/m", "--labels", "small/labels.csv", "--out", "p.csv",
                   "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "the images are 320 x 240 px, the model was fitted on 640 x 480 px",
                          "give --resize")
    ok(snakelab("predict", "--model", "models/m", "--labels", "small/labels.csv", "--out", "p.csv", "--resize",
                "--no-progress", cwd=root))
    assert len(_rows(root / "p.csv")) == 9


def test_a_tampered_or_older_model_is_one_clear_line(work):
    root, _ = work
    models = root / "bad-models"
    models.mkdir(exist_ok=True)
    with zipfile.ZipFile(root / "models" / "m.skops") as src, zipfile.ZipFile(models / "t.skops", "w") as dst:
        for name in src.namelist():  # one array of the saved pipeline changed
            data = src.read(name)
            dst.writestr(name, data[:-1] + bytes([data[-1] ^ 1]) if name.endswith(".npy") else data)
    run = snakelab("evaluate", "--model", "bad-models/t", "test/labels.csv", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "snakelab evaluate: error:", "was modified after it was saved")
    np.savez(models / "v.npz", x=np.zeros(2))  # a model of the older .npz + .json format
    (models / "v.json").write_text(json.dumps({"format": "snakelab.StereoPipeline", "version": 2}))
    run = snakelab("predict", "--model", "bad-models/v", "--labels", "test/labels.csv", "--out", "p.csv",
                   "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "saved by an older snakelab (a .npz + .json pair, format 2)", "fit the model again")


def test_predict_out_in_another_folder_reads_back_from_another_working_directory(work):
    root, _ = work
    (root / "elsewhere").mkdir(exist_ok=True)
    run = ok(snakelab("predict", "--model", "../models/m", "--left", "../test/left", "--right", "../test/right",
                      "--out", "../results/deep/pred.csv", "--no-progress", cwd=root / "elsewhere"))
    assert "8 frames" in run.stdout
    rows = _rows(root / "results" / "deep" / "pred.csv")
    assert rows[1][:2] == ["../../test/left/frame_000000.png", "../../test/right/frame_000000.png"]
    ok(snakelab("predict", "--model", "models/m", "--labels", "results/deep/pred.csv", "--out",
                "again.csv", "--no-progress", cwd=root))  # its own format, read back from elsewhere
    assert [r[2:] for r in _rows(root / "again.csv")] == [r[2:] for r in rows]


def test_predict_onto_one_of_its_inputs_is_refused_and_nothing_is_overwritten(work):
    root, _ = work
    bad = _copy_set(root, "precious")
    truth = (bad / "labels.csv").read_bytes()
    image = (bad / "left" / "frame_000000.png").read_bytes()
    run = snakelab("predict", "--model", "models/m", "--labels", "precious/labels.csv", "--out",
                   "./precious/../precious/labels.csv", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "snakelab predict: error:", "--out", "is the labels CSV it reads")
    run = snakelab("predict", "--model", "models/m", "--left", "precious/left", "--right", "precious/right",
                   "--out", "precious/left/frame_000000.png", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "--out", "is one of the images it reads")
    run = snakelab("predict", "--model", "models/m", "--labels", "precious/labels.csv", "--out",
                   "models/m.skops", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "--out", "is the model it reads")
    assert (bad / "labels.csv").read_bytes() == truth
    assert (bad / "left" / "frame_000000.png").read_bytes() == image
    assert persistence.read_header(root / "models" / "m.skops")["kind"] == "snakelab.pipeline.StereoPipeline"


def test_resize_across_aspect_ratios_is_refused_saying_both(work):
    root, _ = work
    wide = _copy_set(root, "wide")
    for side in ("left", "right"):
        for p in (wide / side).iterdir():
            cv2.imwrite(str(p), cv2.imread(str(p))[60:420])  # 640 x 360: 16:9, the model is 4:3
    run = snakelab("predict", "--model", "models/m", "--labels", "wide/labels.csv", "--out", "p.csv", "--resize",
                   "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "640 x 360 px (aspect ratio 1.78)", "640 x 480 px (aspect ratio 1.33)",
                          "would stretch", "crop")
    run = snakelab("evaluate", "--model", "models/m", "wide/labels.csv", "--resize", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "aspect ratio 1.78")


def test_export_checks_jobs_even_when_the_set_is_cached(work):
    root, _ = work  # the fixture exported (and so cached) these 36 frames
    run = snakelab("export", "--frames", "36", "--out", "again", "--cache-dir", str(root / "cache"), "--jobs",
                   "1000", "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "snakelab export: error:", "n_jobs must be an integer in [1, 64]", "1000")
    assert not (root / "again").exists()


def _evaluate_in_process(root, monkeypatch, capsys, hide):
    from snakelab.__main__ import main
    from snakelab.pipeline import StereoPipeline

    predict_many = StereoPipeline.predict_many

    def hidden(self, *args, **kwargs):
        E = predict_many(self, *args, **kwargs)
        E[:, hide] = np.nan
        return E

    monkeypatch.setattr(StereoPipeline, "predict_many", hidden)
    monkeypatch.chdir(root)
    assert main(["evaluate", "--model", "models/m", "test/labels.csv", "--no-progress"]) == 0
    return capsys.readouterr().out.splitlines()


def test_evaluate_says_what_its_pooled_median_covers_when_a_segment_is_never_estimated(work, monkeypatch, capsys):
    root, _ = work
    lines = _evaluate_in_process(root, monkeypatch, capsys, hide=2)
    table = {line[:24].strip(): line[24:].split() for line in lines[2:6]}
    assert table["all segments [deg]"][-1] == "16/24" and table["segment 3 [deg]"][-1] == "0/8"
    assert table["segment 3 [deg]"][0] == "n/a"  # not a number that looks like an error
    note = " ".join(lines[6:])
    assert "pool only the 16 of 24 segment estimates that exist (67 %)" in note
    assert "segment 3: none of 8 frames estimated" in note


def test_evaluate_prints_no_coverage_note_when_everything_is_estimated(work, monkeypatch, capsys):
    root, _ = work
    lines = _evaluate_in_process(root, monkeypatch, capsys, hide=slice(0, 0))
    assert len(lines) == 6 and lines[2].endswith("24/24")


def test_an_interrupted_predict_says_what_is_true(work, monkeypatch, capsys):
    from snakelab import io
    from snakelab.__main__ import main

    root, _ = work

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(io, "pairs_from_csv", interrupted)
    monkeypatch.chdir(root)
    assert main(["predict", "--model", "models/m", "--labels", "test/labels.csv", "--out", "p-int.csv",
                 "--no-progress"]) == 130
    err = capsys.readouterr().err
    assert "interrupted by SIGINT" in err and "resumes" not in err
    assert "nothing was written" in err and not (root / "p-int.csv").exists()
