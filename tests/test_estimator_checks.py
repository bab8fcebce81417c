"""scikit-learn's own estimator checks on snakelab's estimators: the cascade, the paper's method, the look-up table.

Every check of ``check_estimator`` runs through ``parametrize_with_checks``; the few that
cannot pass for an angle regressor are listed with their reason, and the tests below
show that everything else in those checks holds.
"""

import numpy as np
import pytest
from sklearn.utils import get_tags
from sklearn.utils.estimator_checks import (
    check_regressor_data_not_an_array,
    check_regressor_multioutput,
    check_regressors_train,
    parametrize_with_checks,
)

from snakelab.cascade import CascadeEstimator
from snakelab.estimation import ConfigurationEstimator
from snakelab.lookup_table import LookupTableEstimator
from snakelab.paper_estimator import PaperEstimator

SCORE_IS_AN_ANGLE = ("score is the negative median angle error in degrees (<= 0, higher is "
                     "better), not R^2, so it never exceeds the check's 0.5")

Y_IS_NOT_RADIANS = ("make_regression's targets span hundreds: as angles they are no radians "
                    "(degrees, or no angle at all), which fit refuses")
NOT_RADIANS_CHECKS = ("check_regressor_multioutput", "check_regressor_data_not_an_array")

EXPECTED_FAILURES = {
    name: {"check_regressors_train": SCORE_IS_AN_ANGLE} | dict.fromkeys(NOT_RADIANS_CHECKS, Y_IS_NOT_RADIANS)
    for name in ("CascadeEstimator", "PaperEstimator", "LookupTableEstimator")
}


def expected_failed_checks(estimator):
    return EXPECTED_FAILURES[type(estimator).__name__]


@parametrize_with_checks([ConfigurationEstimator(), ConfigurationEstimator.paper(), LookupTableEstimator()],
                         expected_failed_checks=expected_failed_checks)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)


def test_at_most_three_expected_failures_each():
    assert all(len(v) <= 3 for v in EXPECTED_FAILURES.values())


@pytest.mark.parametrize("cls", [CascadeEstimator, PaperEstimator, LookupTableEstimator])
def test_everything_but_the_r2_threshold_of_check_regressors_train_holds(cls):
    # the same check with the score threshold switched off must pass: fit on lists,
    # prediction shapes, the error on mismatched lengths
    class NoR2(cls):
        def __sklearn_tags__(self):
            tags = super().__sklearn_tags__()
            tags.regressor_tags.poor_score = True
            return tags

    check_regressors_train(cls.__name__, NoR2())


def _any_range(cls):
    """``cls`` without the check that ``y`` is radians (the checks' targets span hundreds)."""
    return type(cls.__name__, (cls,), {"_y_in_radians": False})


@pytest.mark.parametrize("cls", [CascadeEstimator, PaperEstimator, LookupTableEstimator])
def test_everything_but_the_radians_check_of_the_regression_data_checks_holds(cls):
    check_regressor_data_not_an_array(cls.__name__, _any_range(cls)())


@pytest.mark.parametrize("cls", [CascadeEstimator, PaperEstimator])
def test_everything_but_the_radians_check_of_the_multioutput_check_holds(cls):
    check_regressor_multioutput(cls.__name__, _any_range(cls)())


def test_lookup_table_passes_the_multioutput_check_with_a_big_enough_grid():
    # five targets spanning hundreds: a 5-DOF table at a 3 deg grid would have ~1e20 nodes,
    # which max_entries refuses (the paper's argument against the table, Sec. III)
    check_regressor_multioutput("LookupTableEstimator",
                                _any_range(LookupTableEstimator)(grid_step=300.0, n_neighbors=1))


@pytest.mark.parametrize("est", [ConfigurationEstimator(), ConfigurationEstimator.paper(), LookupTableEstimator()])
def test_tags_say_what_they_are(est):
    tags = get_tags(est)
    assert tags.estimator_type == "regressor"
    assert tags.target_tags.multi_output and tags.target_tags.single_output
    assert tags.target_tags.required and tags.input_tags.allow_nan
    assert (tags.transformer_tags is not None) == hasattr(est, "transform")


def test_the_estimators_predict_angles():
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(40, 4)), rng.normal(scale=5.0, size=40)
    for est in (ConfigurationEstimator(), ConfigurationEstimator.paper(), LookupTableEstimator(grid_step=0.5)):
        P = est.fit(X, y).predict(X)
        assert P.shape == (40,) and np.all(P > -np.pi) and np.all(P <= np.pi)
