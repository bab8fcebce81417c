"""Solutions of chapter 06's exercises (RBF estimation): smoothing, less training data, the Gaussian's epsilon.

Each function uses the chapter's data set (800 frames, cached) and its 50/50 split;
``n_frames`` and ``cache_dir`` make it smaller or put it elsewhere.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from snakelab import features
from snakelab.dataset import make_dataset
from snakelab.estimation import ConfigurationEstimator
from snakelab.experiments.common import frame_splitter
from snakelab.metrics import error_summary

__all__ = ["exercise_1", "exercise_2", "exercise_3"]

_RENDER = MappingProxyType({"background": "bench", "noise_sigma": 3.0})


def _data(n_frames, cache_dir):
    ds = make_dataset(n_frames, seed=0, workspace="standard", render_options=dict(_RENDER), cache_dir=cache_dir,
                      progress=False)
    return features.dataset_descriptors(ds, progress=False), ds.targets


def _errors(estimator, H, E, train, test):
    s = error_summary(estimator.fit(H[train], E[train]).predict(H[test]), E[test])
    return {"overall": float(s["overall"]), "per_segment": [float(v) for v in s["per_segment"]]}


def exercise_1(smoothings=(0.0, 1.0, 10.0, 100.0), n_frames: int = 800, cache_dir=None) -> dict:
    """Test error of the paper's estimator for growing RBF smoothing.

    An exact interpolant follows the noise of every training descriptor (segmentation rim,
    centre jitter). On these clean renderings that noise is small: a little smoothing
    changes the test error by hundredths of a degree (the distal segment, whose samples are
    sparsest for the range of its angles, gains a little), and much more smoothing flattens
    the map itself and the error rises -- so the paper's exact interpolation is a sound
    choice here.

    Parameters
    ----------
    smoothings : sequence of float
        ``smoothing`` values of ``RBFInterpolator``.
    n_frames : int
        Frames of the data set.
    cache_dir : str, os.PathLike or None
        Its cache folder.

    Returns
    -------
    dict
        smoothing -> ``overall`` and ``per_segment`` median errors [deg].
    """
    H, E = _data(n_frames, cache_dir)
    train, test = next(frame_splitter(0.5, 1, 0).split(H))
    return {float(s): _errors(ConfigurationEstimator.paper(smoothing=float(s)), H, E, train, test)
            for s in smoothings}


def exercise_2(fractions=(0.1, 0.5), n_frames: int = 800, cache_dir=None) -> dict:
    """Per-segment errors of the paper's estimator trained on a tenth and on half of the frames.

    With less data every error grows, and the distal segment's most in degrees: its end-disk
    rotation spans the largest range of angles (three bends composed), so the same number of
    samples covers its part of the manifold most sparsely.

    Parameters
    ----------
    fractions : sequence of float
        Training fractions.
    n_frames : int
        Frames of the data set.
    cache_dir : str, os.PathLike or None
        Its cache folder.

    Returns
    -------
    dict
        fraction -> ``overall`` and ``per_segment`` median errors [deg], tested on the same
        held-out frames (those outside the largest training set).
    """
    H, E = _data(n_frames, cache_dir)
    order = np.random.default_rng(0).permutation(len(H))
    n_test = int(round((1 - max(fractions)) * len(H)))
    test, pool = order[:n_test], order[n_test:]
    return {float(f): _errors(ConfigurationEstimator.paper(), H, E, pool[:int(round(f * len(H)))], test)
            for f in fractions}


def exercise_3(factors=(0.1, 0.3, 1.0, 3.0, 10.0), n_frames: int = 800, cache_dir=None) -> dict:
    """The Gaussian kernel's error over its shape parameter, against the thin-plate spline.

    ``epsilon`` scales distances: the default (the inverse of the median nearest-neighbour
    distance of the training nodes) makes each bump about as wide as the gap to the next
    node, which leaves holes between the samples of the eigen-space. A few times wider
    bumps (smaller epsilon) fill them and the error falls, but not to the thin-plate
    spline's; much wider ones make the linear system ill-conditioned and the error rises
    again, and narrower ones only make it worse. The Gaussian never catches up: the
    thin-plate spline needs no shape parameter at all.

    Parameters
    ----------
    factors : sequence of float
        Multiples of the default epsilon.
    n_frames : int
        Frames of the data set.
    cache_dir : str, os.PathLike or None
        Its cache folder.

    Returns
    -------
    dict
        ``default_epsilon``, ``gaussian`` (factor -> overall median error [deg]) and
        ``thin_plate_spline`` [deg].
    """
    H, E = _data(n_frames, cache_dir)
    train, test = next(frame_splitter(0.5, 1, 0).split(H))
    eps0 = ConfigurationEstimator.paper(kernel="gaussian").fit(H[train], E[train]).epsilon_
    gauss = {float(f): _errors(ConfigurationEstimator.paper(kernel="gaussian", epsilon=float(f * eps0)),
                               H, E, train, test)["overall"] for f in factors}
    tps = _errors(ConfigurationEstimator.paper(), H, E, train, test)["overall"]
    return {"default_epsilon": float(eps0), "gaussian": gauss, "thin_plate_spline": tps}
