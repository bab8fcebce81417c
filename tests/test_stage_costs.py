"""``snakelab.stage_costs`` times every stage of a fitted pipeline beside the reference; verdicts come from figures."""

import numpy as np
import pytest

from snakelab import stage_costs as S
from snakelab import trajectories as M
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.pipeline import StereoPipeline
from snakelab.render import render_stereo
from snakelab.robot import Robot


@pytest.fixture(scope="module")
def fitted():
    robot, rig = Robot(), StereoRig.default()
    configs = sample_workspace(60, np.random.default_rng(5))
    frames = render_stereo(robot, rig, configs, rng=1)
    pipe = StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], robot.euler_targets(configs))
    seq = M.render_sequence(M.random_trajectory(12, 3), robot, rig, seed=0)
    return pipe, [f.left for f in seq], [f.right for f in seq]


@pytest.fixture(scope="module")
def costs(fitted):
    pipe, lefts, rights = fitted
    return S.stage_costs(pipe, lefts, rights, chunk=4)


def test_every_stage_and_batch_call_has_a_positive_time_and_ratio(costs):
    names = [row["name"] for row in costs["rows"]]
    assert names == list(S.STAGES[:-1] + S.BATCH + ("reference",))
    for row in costs["rows"]:
        assert row["ms"] > 0 and row["ratio"] > 0 and np.isfinite(row["ratio"]), row
    assert costs["rows"][-1]["ratio"] == 1.0
    shares = [row["share"] for row in costs["rows"] if row["name"] in S.PER_FRAME]
    assert sum(shares) == pytest.approx(1.0)
    assert costs["n_frames"] == 12 and costs["chunk"] == 4 and 1 <= costs["whole_frames"] <= 12


def test_met_is_computed_from_the_figures_against_the_targets(costs):
    rows = {row["name"]: row for row in costs["rows"]}
    for name, (bound, kind) in S.TARGETS.items():
        if kind == "ratio":
            assert rows[name]["met"] == (rows[name]["ratio"] <= bound)
    assert rows["filter"]["met"] == (costs["filter_share"] <= 0.1)
    assert rows["checks"]["met"] == (costs["checks_share"] <= 0.2)
    assert costs["filter_share"] == pytest.approx(rows["filter"]["share"])
    assert {row["met"] for row in costs["rows"] if row["name"] not in S.TARGETS} == {None}
    table = S.cost_table(costs).splitlines()
    assert len(table) == 2 + len(costs["rows"]) and all(line.count("|") == 7 for line in table)


def test_bad_arguments_name_what_was_wrong(fitted):
    pipe, lefts, rights = fitted
    with pytest.raises(ValueError, match="chunk = 20"):
        S.batch_times(pipe, lefts, rights, chunk=20)
    with pytest.raises(ValueError, match="as many images"):
        S.stage_times(pipe, lefts, rights[:-1])
    bare = StereoPipeline.from_fitted(pipe.segmenter_, pipe.estimator_, lefts=lefts[:2], rights=rights[:2])
    assert getattr(bare, "tracker_", None) is None
    with pytest.raises(ValueError, match="tracker"):
        S.stage_times(bare, lefts, rights)
