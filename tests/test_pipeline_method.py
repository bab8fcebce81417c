"""StereoPipeline's estimator: the cascade by default, a registered one by name, any scikit-learn
regressor given directly; the segments' geometry only for an estimator that takes it."""

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor

from snakelab import estimation
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.descriptors import describe_stereo
from snakelab.estimation import ConfigurationEstimator, PooledRegressor
from snakelab.geometry import stereo_geometry
from snakelab.pipeline import StereoPipeline
from snakelab.render import render_stereo
from snakelab.robot import Robot


@pytest.fixture(scope="module")
def rendered():
    robot = Robot()
    configs = sample_workspace(70, np.random.default_rng(3))
    frames = render_stereo(robot, StereoRig.default(), configs, rng=3)
    return [f.left for f in frames], [f.right for f in frames], robot.euler_targets(configs)


def test_the_default_pipeline_fits_the_cascade_with_the_segments_geometry(rendered):
    lefts, rights, E = rendered
    pipe = StereoPipeline().fit(lefts[:60], rights[:60], E[:60])
    est = pipe.estimator_
    assert est.cascade and est.junction_used_ and est.best_params_
    # the estimator saw the geometry of the same edge pixels as the descriptors
    d = describe_stereo(lefts[65], rights[65], pipe.segmenter_, min_area=pipe.input_model_.min_area)
    np.testing.assert_array_equal(pipe.predict(lefts[65], rights[65]),
                                  est.predict(d.descriptors[None], geometry=stereo_geometry(d)[None])[0])
    P = pipe.predict_many(lefts[60:], rights[60:])
    assert P.shape == (10, 3, 3) and np.isfinite(P).all()


def test_method_paper_is_the_papers_estimator(rendered):
    lefts, rights, E = rendered
    pipe = StereoPipeline(method="paper").fit(lefts[:40], rights[:40], E[:40])
    assert pipe.estimator_.get_params() == ConfigurationEstimator.paper().get_params()
    assert estimation.estimator_names()[:2] == ("cascade", "paper")


def test_bad_method_and_conflicting_choices_are_named(rendered):
    lefts, rights, E = rendered
    with pytest.raises(ValueError, match=r"method must be one of \('cascade', 'paper'.*got 'best'"):
        StereoPipeline(method="best").fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(ValueError, match="give either estimator= or method='paper', not both"):
        StereoPipeline(method="paper", estimator=ConfigurationEstimator()).fit(lefts[:10], rights[:10], E[:10])


class GeometryRecorder(PooledRegressor):
    """A pooled regressor whose fit and predict take ``geometry=`` and record what they got."""

    def fit(self, X, y, geometry=None):
        super().fit(X, y)  # sets every fitted attribute at once: record after it
        self.fit_geometry_ = geometry
        return self

    def predict(self, X, geometry=None):
        self.__dict__["predict_geometry"] = geometry
        return super().predict(X)


def test_any_regressor_works_and_only_one_that_takes_geometry_gets_it(rendered):
    lefts, rights, E = rendered
    knn = StereoPipeline(estimator=KNeighborsRegressor(3)).fit(lefts[:40], rights[:40], E[:40])
    assert isinstance(knn.estimator_, PooledRegressor) and knn.estimator_.regressor_.n_neighbors == 3
    H = knn.descriptors_many(lefts[60:], rights[60:])
    np.testing.assert_array_equal(knn.predict_many(lefts[60:], rights[60:]), knn.estimator_.predict(H))
    rec = StereoPipeline(estimator=GeometryRecorder(KNeighborsRegressor(3))).fit(lefts[:40], rights[:40], E[:40])
    assert rec.estimator_.fit_geometry_.shape == (40, 3, 2, 7)
    P = rec.predict_many(lefts[60:], rights[60:])
    G = rec.estimator_.predict_geometry
    assert G.shape == (10, 3, 2, 7)
    assert np.isfinite(G[:, 0, :, 5:]).any() and np.isnan(G[:, 1:, :, 5:]).all()   # the base found: segment 1
    # NaN geometry exactly where the trusted descriptor is NaN
    np.testing.assert_array_equal(np.isnan(G).all(axis=(2, 3)), np.isnan(H).all(axis=2))
    np.testing.assert_array_equal(P, knn.predict_many(lefts[60:], rights[60:]))


def test_a_registered_regressor_is_used_by_name(rendered):
    lefts, rights, E = rendered
    estimation.register_estimator("knn3_pipe", lambda: KNeighborsRegressor(3), label="3-NN")
    try:
        by_name = StereoPipeline(method="knn3_pipe").fit(lefts[:40], rights[:40], E[:40])
    finally:
        estimation.ESTIMATORS.remove("knn3_pipe")
    given = StereoPipeline(estimator=KNeighborsRegressor(3)).fit(lefts[:40], rights[:40], E[:40])
    np.testing.assert_array_equal(by_name.predict_many(lefts[60:], rights[60:]),
                                  given.predict_many(lefts[60:], rights[60:]))


def test_the_tracking_study_filters_the_papers_method_by_default(tmp_path):
    # chapter 09 and the tracking section are about filtering the paper's estimator: the
    # default (the cascade, which also needs the frames' geometry) must not slip in there
    from snakelab import experiments
    from snakelab.experiments import tracking as X
    ds = experiments.benchmark_dataset(60, cache_dir=tmp_path, n_jobs=1, progress=False)
    H = experiments.benchmark_features(ds, n_jobs=1, progress=False, cache_dir=tmp_path)
    setup = X.tracking_setup(ds, H, ds.targets)
    assert setup.pipeline.estimator_.get_params() == ConfigurationEstimator.paper().get_params()
