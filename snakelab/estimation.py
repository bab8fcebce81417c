"""Configuration estimation from stereo descriptors: the public entry and the estimator registry.

One job: map per-segment stereo descriptors ``H`` (240-D at 120 bins per camera) to the
ZYX Euler angles ``e`` of that segment's end disk in the base frame (paper Sec. IV-C,
IV-D, V), by whichever registered estimator the caller names.

* ``ConfigurationEstimator(...)`` -- the cascade (``snakelab.cascade.CascadeEstimator``,
  the default); ``ConfigurationEstimator.paper(...)`` or ``cascade=False`` -- the paper's
  method (``snakelab.paper_estimator.PaperEstimator``). Both are scikit-learn regressors
  on one base (``snakelab.estimator_base.RBFEstimator``), built from PCA eigen-features and
  RBF maps (``snakelab.eigen_rbf``); ``isinstance(est, ConfigurationEstimator)`` holds
  for either.
* ``PooledRegressor`` / ``as_frame_regressor`` -- any scikit-learn regressor on
  descriptors by frame and segment.
* ``ESTIMATORS`` / ``register_estimator`` / ``make_estimator`` -- the estimators by name,
  for ``StereoPipeline(method=...)`` and the studies.

Every fitted estimator saves through ``snakelab.persistence.save`` / ``load``. Angles
are radians everywhere; the error measures live in ``snakelab.metrics``.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> E = rng.uniform(-0.5, 0.5, (200, 3))
>>> H = np.tanh(E @ rng.normal(size=(3, 12)))
>>> est = ConfigurationEstimator(n_components=6).fit(H[:150], E[:150])
>>> bool(-est.score(H[150:], E[150:]) < 1.0)  # median error below 1 deg
True
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.utils.validation import check_is_fitted, validate_data

from ._registry import Registry
from .cascade import PER_SEGMENT, CascadeEstimator, SegmentModel, segment_groups
from .eigen_rbf import (
    KERNELS,
    SCALE_INVARIANT_KERNELS,
    check_n_components,
    check_partition,
    check_rbf_params,
    fit_rbf,
    make_pca,
)
from .estimator_base import (
    PROBE_ROWS,
    SCALINGS,
    TARGETS,
    AngleRegressorMixin,
    angles_to_rotations,
    pool_segments,
    resolve_target,
    unpool_segments,
)
from .kinematics import wrap_angle
from .model_selection import CASCADE_VARIANCES, CASCADE_WEIGHTS
from .paper_estimator import PaperEstimator

__all__ = ["CASCADE_VARIANCES", "CASCADE_WEIGHTS", "ESTIMATORS", "KERNELS", "PER_SEGMENT", "SCALE_INVARIANT_KERNELS",
           "SCALINGS", "TARGETS", "AngleRegressorMixin", "CascadeEstimator", "ConfigurationEstimator",
           "EstimatorEntry", "PaperEstimator", "PooledRegressor", "SegmentModel", "angles_to_rotations",
           "as_frame_regressor", "check_n_components", "check_partition", "check_rbf_params", "estimator_entry",
           "estimator_names", "fit_rbf", "make_estimator", "make_pca", "pool_segments", "register_estimator",
           "resolve_target", "segment_groups", "unpool_segments"]


def _paper_params(params: dict) -> dict:
    """``ConfigurationEstimator``'s arguments with ``cascade=False``: the paper's, checked and kept."""
    if isinstance(params["n_components"], str) and params["n_components"] == "cv":
        raise ValueError("n_components='cv' is for the cascade (cascade=True); give the "
                         "paper's method a variance fraction or a component count")
    for name in ("parent_weight", "junction_weight"):
        value = params[name]
        if isinstance(value, str) or isinstance(value, bool) or value != 0:
            raise ValueError(f"{name} is a cascade option: it must be 0 with cascade=False, got {value!r}")
    if params["relative"] is not False:
        raise ValueError("relative=True is a cascade option (cascade=True)")
    if isinstance(params["per_segment"], str) and params["per_segment"] == "distal":
        raise ValueError("per_segment='distal' is a cascade option (cascade=True); the paper's "
                         "method pools all segments (False) or fits one model each (True)")
    if params["chained"]:
        raise ValueError("chained is a cascade option (cascade=True)")
    cascade_only = ("relative", "parent_weight", "junction_weight", "chained", "cv", "cv_frames")
    return {k: v for k, v in params.items() if k not in cascade_only}


class _EntryPoint(abc.ABCMeta):
    """``ConfigurationEstimator``'s metaclass: a class derived from it derives from the cascade.

    ``class Mine(ConfigurationEstimator)`` extends the default estimator, as it always did:
    ``ConfigurationEstimator`` in the bases stands for ``CascadeEstimator``.
    """

    def __new__(mcls, name, bases, namespace, **kwargs):
        entry = globals().get("ConfigurationEstimator")
        if entry is not None and entry in bases:
            bases = tuple(CascadeEstimator if b is entry else b for b in bases)
            return type(name, bases, dict(namespace), **kwargs)
        return super().__new__(mcls, name, bases, namespace, **kwargs)


class ConfigurationEstimator(metaclass=_EntryPoint):  # noqa: B024 -- a name over two registered classes
    """snakelab's estimator of segment configurations: the cascade, or the paper's method.

    Calling it makes a ``CascadeEstimator`` (the default, ``cascade=True``) or, with
    ``cascade=False``, a ``PaperEstimator`` from the same keyword arguments; the
    cascade-only options must then be neutral (``relative=False``, both weights 0,
    ``chained=0``) and ``cv``, ``cv_frames`` are not used. ``ConfigurationEstimator.paper()``
    is the paper's preset. Both classes are registered as virtual subclasses, so
    ``isinstance(est, ConfigurationEstimator)`` holds for either; a class derived from
    ``ConfigurationEstimator`` derives from ``CascadeEstimator``.

    Parameters
    ----------
    n_components, kernel, epsilon, smoothing, degree, neighbors, per_segment, target, scaling
        As ``CascadeEstimator`` (the defaults are the cascade's).
    cascade : bool, default True
        The cascade, or the paper's independent samples.
    relative, parent_weight, junction_weight, chained, cell_size, local_size, cv, cv_frames, random_state
        As ``CascadeEstimator``.

    Returns
    -------
    CascadeEstimator or PaperEstimator
        Unfitted.

    Raises
    ------
    TypeError
        ``cascade`` is not a bool.
    ValueError
        A cascade option that is not neutral with ``cascade=False``.

    Examples
    --------
    >>> type(ConfigurationEstimator()).__name__, type(ConfigurationEstimator.paper()).__name__
    ('CascadeEstimator', 'PaperEstimator')
    >>> isinstance(ConfigurationEstimator.paper(), ConfigurationEstimator)
    True
    >>> class Mine(ConfigurationEstimator):
    ...     pass
    >>> issubclass(Mine, CascadeEstimator), type(Mine(n_components=5)).__name__
    (True, 'Mine')
    """

    def __new__(cls, n_components="cv", kernel="cubic", epsilon=None, smoothing=0.0, degree=1,
                neighbors=None, per_segment="distal", target="auto", scaling="none",
                cascade=True, relative=True, parent_weight="cv", junction_weight="cv",
                chained=0, cell_size=500, local_size=1000, cv=2, cv_frames=3000, random_state=0):
        params = {"n_components": n_components, "kernel": kernel, "epsilon": epsilon, "smoothing": smoothing,
                  "degree": degree, "neighbors": neighbors, "per_segment": per_segment, "target": target,
                  "scaling": scaling, "relative": relative, "parent_weight": parent_weight,
                  "junction_weight": junction_weight, "chained": chained, "cell_size": cell_size,
                  "local_size": local_size, "cv": cv, "cv_frames": cv_frames, "random_state": random_state}
        if not isinstance(cascade, (bool, np.bool_)):
            raise TypeError(f"cascade must be True or False, got {cascade!r}")
        return CascadeEstimator(**params) if cascade else PaperEstimator(**_paper_params(params))

    @classmethod
    def paper(cls, **overrides) -> PaperEstimator:
        """The paper-faithful estimator (Sec. IV-C, IV-D, V), by name.

        Pooled segments, PCA keeping 85 % of the variance (the paper's best 80-85 %),
        a global thin-plate RBF with a linear tail (eq. 13), Euler-angle targets, no
        feature scaling: ``PaperEstimator``'s defaults. The paper's figures use this
        preset whatever the default is.

        Parameters
        ----------
        **overrides
            ``ConfigurationEstimator`` arguments that replace the preset's (e.g.
            ``n_components=30``); a cascade option must stay neutral.

        Returns
        -------
        PaperEstimator
            Unfitted.

        Raises
        ------
        TypeError
            An argument ``ConfigurationEstimator`` does not take.
        ValueError
            A cascade option that is not neutral (e.g. ``chained=2``).

        Examples
        --------
        >>> p = ConfigurationEstimator.paper().get_params()
        >>> p["n_components"], p["kernel"], p["cell_size"]
        (0.85, 'thin_plate_spline', None)
        """
        unknown = set(overrides) - set(_PAPER_PRESET)
        if unknown:
            raise TypeError(f"unknown ConfigurationEstimator parameters {sorted(unknown)} "
                            f"(accepted: {sorted(_PAPER_PRESET)})")
        return cls(**{**_PAPER_PRESET, **overrides})


_PAPER_PRESET = MappingProxyType({**PaperEstimator().get_params(), "cascade": False, "relative": False,
                                   "parent_weight": 0.0, "junction_weight": 0.0, "chained": 0, "cv": 2,
                                   "cv_frames": 3000})
"""``ConfigurationEstimator.paper()``'s arguments: ``PaperEstimator``'s defaults, the cascade's options neutral."""

ConfigurationEstimator.register(CascadeEstimator)
ConfigurationEstimator.register(PaperEstimator)


class PooledRegressor(AngleRegressorMixin, RegressorMixin, BaseEstimator):
    """Any scikit-learn regressor as a frame regressor: segments pooled, NaN rows skipped.

    The frame protocol (what ``StereoPipeline`` gives its estimator): ``fit(X, y)`` and
    ``predict(X)`` take descriptors by frame and segment, ``X`` of shape ``(n_frames, n_seg, d)``
    with a NaN row for a segment not visible, and angles ``y`` of shape ``(n_frames, n_seg, k)``
    [rad]. This wrapper pools every visible segment of every frame as one sample (as the
    paper does), fits a clone of ``regressor`` on them, and predicts NaN for a row whose
    descriptor is not finite; the angles it returns are wrapped to ``(-pi, pi]``. 2-D ``X``
    ``(n_samples, d)`` is one sample per row.

    Parameters
    ----------
    regressor : scikit-learn regressor or None
        Any estimator with ``fit(X, y)`` / ``predict(X)`` for 2-D ``X`` and multi-output
        ``y``; None: ``KNeighborsRegressor()``.

    Attributes
    ----------
    regressor_ : estimator
        The fitted clone.
    n_features_in_, n_outputs_ : int
        Descriptor length and angles per sample.
    n_train_, n_skipped_ : int
        Samples used, and NaN rows skipped.

    Examples
    --------
    >>> from sklearn.neighbors import KNeighborsRegressor
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (40, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 8)))
    >>> H[0, 2] = np.nan
    >>> est = PooledRegressor(KNeighborsRegressor(3)).fit(H, E)
    >>> est.predict(H[:2]).shape, bool(np.isnan(est.predict(H[:1])[0, 2]).all()), est.n_skipped_
    ((2, 3, 3), True, 1)
    """

    takes_frames = True
    """Takes descriptors by frame and segment (the frame protocol)."""

    def __init__(self, regressor=None):
        self.regressor = regressor

    def fit(self, X, y):
        """Fit a clone of ``regressor`` on every finite row.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_samples, d)
            Descriptors; NaN rows are skipped.
        y : array_like, shape (n_frames, n_seg, k) or (n_samples, k)
            Angles [rad], finite wherever ``X`` is.

        Returns
        -------
        PooledRegressor
            ``self``.

        Raises
        ------
        ValueError
            Shapes that do not match, or no finite row.
        """
        from sklearn.neighbors import KNeighborsRegressor

        Xp, yp, _ = self._frame_rows(X, y)
        Xp, yp, fitted = self._fit_arrays(Xp, yp)
        ok = np.all(np.isfinite(Xp), axis=1)
        if not np.any(ok):
            raise ValueError("fit needs at least one sample with a finite descriptor, got none")
        model = clone(KNeighborsRegressor() if self.regressor is None else self.regressor)
        model.fit(Xp[ok], yp[ok])
        fitted.update(regressor_=model, n_outputs_=int(yp.shape[1]), n_train_=int(ok.sum()),
                      n_skipped_=int((~ok).sum()))
        self._commit(fitted)
        return self

    def predict(self, X):
        """Angles [rad] in ``(-pi, pi]``; NaN rows where the descriptor is not finite.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_samples, d)
            Descriptors.

        Returns
        -------
        numpy.ndarray
            ``(n_frames, n_seg, k)`` or ``(n_samples, k)`` (without the last axis if ``y``
            was 1-D in ``fit``).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        """
        check_is_fitted(self, "regressor_")
        Xp, _, frame_shape = self._frame_rows(X)
        Xp = validate_data(self, Xp, reset=False, dtype=np.float64, ensure_all_finite="allow-nan")
        out = np.full((Xp.shape[0], self.n_outputs_), np.nan)
        ok = np.all(np.isfinite(Xp), axis=1)
        if np.any(ok):
            out[ok] = wrap_angle(np.asarray(self.regressor_.predict(Xp[ok])).reshape(int(ok.sum()), -1))
        return self._shape_output(out, frame_shape)

    def score(self, X, y):
        """Negative median absolute angle error in degrees (higher is better).

        Parameters
        ----------
        X : array_like
            Descriptors, as for ``predict``.
        y : array_like
            True angles [rad], shaped like ``predict(X)``.

        Returns
        -------
        float
            Degrees, <= 0.
        """
        return self._angle_score(self.predict(X), y)

    def _persistence_probe(self) -> dict:
        """What ``snakelab.persistence`` checks after a load: predictions on fixed rows.

        Returns
        -------
        dict
            ``method`` ("predict"), ``args`` (standard normal descriptors, seeded) and the
            ``expected`` outputs.
        """
        check_is_fitted(self, "regressor_")
        X = np.random.default_rng(0).standard_normal((PROBE_ROWS, self.n_features_in_))
        return {"method": "predict", "args": [X], "expected": self.predict(X)}


def as_frame_regressor(estimator):
    """``estimator`` itself if it follows the frame protocol, else it wrapped in ``PooledRegressor``.

    Parameters
    ----------
    estimator : scikit-learn regressor
        snakelab's estimators (``takes_frames = True``) take ``(n_frames, n_seg, d)``
        descriptors themselves; any other regressor is pooled.

    Returns
    -------
    estimator
        An unfitted or fitted estimator that takes frames (not a copy when it already does).

    Raises
    ------
    TypeError
        ``estimator`` has no ``fit`` and ``predict``.

    Examples
    --------
    >>> from sklearn.linear_model import Ridge
    >>> type(as_frame_regressor(Ridge())).__name__, type(as_frame_regressor(ConfigurationEstimator())).__name__
    ('PooledRegressor', 'CascadeEstimator')
    """
    if not (hasattr(estimator, "fit") and hasattr(estimator, "predict")):
        raise TypeError(f"estimator must be a scikit-learn regressor (fit and predict), got "
                        f"{type(estimator).__name__}")
    return estimator if getattr(estimator, "takes_frames", False) else PooledRegressor(estimator)


@dataclass(frozen=True)
class EstimatorEntry:
    """A registered estimator: ``StereoPipeline(method=name)`` and the reproduce table use it.

    Parameters
    ----------
    name : str
        The registry key.
    factory : callable
        ``factory() -> estimator``, a new unfitted scikit-learn regressor each call.
    label : str
        Its name in tables and figures.

    Examples
    --------
    >>> estimator_entry("paper").label
    "the paper's method"
    """

    name: str
    factory: Callable
    label: str


ESTIMATORS = Registry("estimator", "method")
"""The registered estimators (``register_estimator``, ``estimator_entry``, ``estimator_names``)."""


def register_estimator(name: str, factory, *, label: str | None = None, replace: bool = False) -> EstimatorEntry:
    """Register an estimator by name, for ``StereoPipeline(method=name)`` and the studies.

    Parameters
    ----------
    name : str
        An identifier.
    factory : callable
        ``factory() -> estimator``: a new unfitted regressor (a class, a ``functools.partial``,
        a function); any scikit-learn regressor works (``as_frame_regressor``).
    label : str, optional
        Its name in tables (default: ``name``).
    replace : bool
        Allow replacing an entry of the same name.

    Returns
    -------
    EstimatorEntry
        The new entry.

    Raises
    ------
    ValueError
        The name is taken or not an identifier.
    TypeError
        ``factory`` is not callable.

    Examples
    --------
    >>> register_estimator("paper", ConfigurationEstimator.paper)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ... named 'paper' is registered already ...
    """
    if not callable(factory):
        raise TypeError(f"factory must be callable (it makes a new estimator), got {type(factory).__name__}")
    return ESTIMATORS.add(name, EstimatorEntry(name, factory, name if label is None else str(label)),
                          replace=replace)


def estimator_entry(name: str) -> EstimatorEntry:
    """The registered estimator of that name.

    Parameters
    ----------
    name : str
        One of ``estimator_names()``.

    Returns
    -------
    EstimatorEntry
        Its factory and label.

    Raises
    ------
    ValueError
        No such name (the message lists the registered ones).

    Examples
    --------
    >>> estimator_entry("cascade").label
    'cascade (default)'
    """
    return ESTIMATORS.get(name)


def estimator_names() -> tuple[str, ...]:
    """Names of the registered estimators, in registration order.

    Returns
    -------
    tuple of str
        The names ``make_estimator`` and ``StereoPipeline(method=...)`` accept.

    Examples
    --------
    >>> estimator_names()[:2]
    ('cascade', 'paper')
    """
    return ESTIMATORS.names()


def make_estimator(name: str):
    """A new unfitted estimator of a registered name, following the frame protocol.

    Parameters
    ----------
    name : str
        One of ``estimator_names()``.

    Returns
    -------
    estimator
        ``as_frame_regressor(factory())``.

    Raises
    ------
    ValueError
        No such name.

    Examples
    --------
    >>> make_estimator("paper").cascade
    False
    """
    return as_frame_regressor(estimator_entry(name).factory())


register_estimator("cascade", CascadeEstimator, label="cascade (default)")
register_estimator("paper", PaperEstimator, label="the paper's method")
