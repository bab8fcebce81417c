"""Every estimator saves through snakelab.persistence and predicts bit for bit after loading.

The cascade (cross-validated with junction features, and with chained descriptors over a
partitioned RBF), the paper's method (pooled, per segment), the look-up table and a plain
``KNeighborsRegressor`` made by name (``make_estimator``) are each saved to one ``.skops``
file and loaded; the loaded object predicts exactly what the saved one did, on frames
with hidden segments too, and a file changed after saving is refused.
"""

import json
import zipfile
from functools import partial

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor
from test_estimation_unchanged import synthetic_frames  # tests/ is on sys.path

from snakelab import estimation, persistence
from snakelab.cascade import CascadeEstimator
from snakelab.lookup_table import LookupTableEstimator
from snakelab.paper_estimator import PaperEstimator


@pytest.fixture(scope="module")
def data():
    H, E, G, configs = synthetic_frames()
    Ht, Gt = H[70:].copy(), G[70:].copy()
    Ht[[1, 5], 1], Gt[[1, 5], 1] = np.nan, np.nan
    return H[:70], E[:70], G[:70], configs[:70], Ht, Gt


def _knn():
    estimation.register_estimator("knn_saved", partial(KNeighborsRegressor, 3), label="3 nearest neighbours")
    try:
        return estimation.make_estimator("knn_saved")
    finally:
        estimation.ESTIMATORS.remove("knn_saved")


CASES = {
    "cascade": (lambda: estimation.ConfigurationEstimator(cv_frames=40), True),
    "cascade chained, partitioned": (lambda: estimation.ConfigurationEstimator(
        n_components=0.95, parent_weight=0.3, junction_weight=0.3, chained=2, cell_size=30, local_size=60), True),
    "paper": (estimation.ConfigurationEstimator.paper, False),
    "paper per segment": (lambda: estimation.ConfigurationEstimator.paper(n_components=6, per_segment=True), False),
    "knn by name": (_knn, False),
}


@pytest.mark.parametrize("name", list(CASES))
def test_saved_and_loaded_estimators_predict_bit_identically(name, data, tmp_path):
    H, E, G, _, Ht, Gt = data
    make, geometric = CASES[name]
    est = make()
    kwargs = {"geometry": G} if geometric else {}
    est.fit(H, E, **kwargs)
    path = persistence.save(est, tmp_path / "model")
    back = persistence.load(path, kind=type(est))
    assert type(back) is type(est) and back.get_params(deep=False).keys() == est.get_params(deep=False).keys()
    pred = {"geometry": Gt} if geometric else {}
    np.testing.assert_array_equal(back.predict(Ht, **pred), est.predict(Ht, **pred))
    assert np.isnan(est.predict(Ht, **pred)).any()  # the hidden segments are NaN through a load too
    assert isinstance(back, estimation.ConfigurationEstimator) == isinstance(est, (CascadeEstimator, PaperEstimator))


def test_the_look_up_table_saves_and_loads(data, tmp_path):
    H, _, _, configs, Ht, _ = data
    lut = LookupTableEstimator(n_components=None, grid_step=np.radians(4.0)).fit(H[:, 0], configs[:, 0])
    back = persistence.load(persistence.save(lut, tmp_path / "lut"), kind=LookupTableEstimator)
    np.testing.assert_array_equal(back.predict(Ht[:, 0]), lut.predict(Ht[:, 0]))


def _rewrite(path, member, edit):
    """Replace one archive member by ``edit(bytes)``, keeping the header (and its digest) as saved."""
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members[member] = edit(members[member])
    with zipfile.ZipFile(path, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)


def test_a_file_edited_after_saving_is_refused(data, tmp_path):
    H, E, _, _, _, _ = data
    est = estimation.ConfigurationEstimator.paper().fit(H, E)
    path = persistence.save(est, tmp_path / "paper")
    with zipfile.ZipFile(path) as z:
        arrays = [n for n in z.namelist() if n.endswith(".npy")]

    def flip(b):
        return b[:-8] + bytes(x ^ 0xFF for x in b[-8:])

    _rewrite(path, arrays[0], flip)
    with pytest.raises(ValueError, match="was modified after it was saved"):
        persistence.load(path)


def test_an_edited_parameter_is_refused_too(data, tmp_path):
    H, E, _, _, _, _ = data
    path = persistence.save(estimation.ConfigurationEstimator.paper().fit(H, E), tmp_path / "paper")

    def edit(b):
        schema = json.loads(b)
        return json.dumps(schema).replace('"thin_plate_spline"', '"cubic"').encode()

    _rewrite(path, "schema.json", edit)
    with pytest.raises(ValueError, match="was modified after it was saved"):
        persistence.load(path)


def test_a_probe_that_no_longer_holds_is_refused(data, tmp_path, monkeypatch):
    H, E, _, _, _, _ = data
    path = persistence.save(estimation.ConfigurationEstimator.paper().fit(H, E), tmp_path / "paper")
    original = PaperEstimator.predict
    monkeypatch.setattr(PaperEstimator, "predict", lambda self, *a, **k: original(self, *a, **k) + 1e-12)
    with pytest.raises(ValueError, match="does not reproduce the outputs it gave when saved"):
        persistence.load(path)
