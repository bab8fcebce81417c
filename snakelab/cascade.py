"""The cascade: segments estimated in order, proximal first, each with its parent's estimate as context.

One job: ``CascadeEstimator``, the default estimator past the paper. Segment k's model
regresses its rotation relative to its parent, ``S_k = R_{k-1}^T R_k``, from its own
eigen-features plus context: the parent's estimated rotation fed forward and the
junction features of ``geometry.junction_features`` (from the same edge pixels as the
descriptors: no camera calibration); then ``R_k = R_{k-1} S_k``. ``SegmentModel`` is one
such model; ``segment_groups`` says which segments share one. The hyperparameters left
as ``"cv"`` are chosen by ``snakelab.model_selection``.

Examples
--------
>>> rng = np.random.default_rng(1)
>>> E = rng.uniform(-0.5, 0.5, (60, 3, 3))            # 60 frames, 3 segments
>>> H = np.tanh(E @ rng.normal(size=(3, 10)))          # (60, 3, 10) descriptors
>>> est = CascadeEstimator().fit(H, E)                 # tuned by 2-fold CV
>>> est.predict(H[:2]).shape, est.groups_, len(est.best_params_)
((2, 3, 3), [[0], [1, 2]], 2)
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler
from sklearn.utils._param_validation import Interval, RealNotInt, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from . import kinematics
from ._checks import as_float_array
from .eigen_rbf import TooFewSamplesError, check_n_components, distinct_samples, fit_rbf, make_pca
from .estimator_base import (
    PROBE_ROWS,
    RBFEstimator,
    angles_to_rotations,
    decode_targets,
    encode_targets,
    nearest_rotation,
    resolve_target,
)
from .geometry import GEOMETRY_FIELDS, junction_features
from .metrics import median_angle_error_deg
from .model_selection import CASCADE_VARIANCES, CASCADE_WEIGHTS, coordinate_search, frame_folds, grid_start
from .partitioned_rbf import rbf_nbytes

__all__ = ["BASE_DEADBAND_FACTOR", "PER_SEGMENT", "CascadeEstimator", "SegmentModel", "frame_bases", "segment_groups"]

PER_SEGMENT = (False, True, "distal")
"""Which segments share a model: all (paper), none, or all but the proximal one."""

_PARENT_VARIANCE = 0.999  # of the parent rotation's nine entries (a 3-D manifold in 9-D)

BASE_DEADBAND_FACTOR = 1.5
"""A frame's shift of the base counts when it exceeds this many times the largest of the training
frames' own shifts (the noise of finding the base where it did not move), so that no training
frame's base moves and a test frame's noise is hardly ever taken for a move."""


class _Standardizer:
    """z-scores of a context block, rotated onto its principal directions (rank-deficient ones dropped).

    The rotation is orthogonal, so Euclidean distances (all an RBF sees) stay those of the
    z-scores; only directions without variance go, which a polynomial tail could not fit.
    """

    def __init__(self, Z: np.ndarray):
        mean, sd = Z.mean(axis=0), Z.std(axis=0)
        scale = max(1.0, float(np.max(np.abs(mean)))) if Z.size else 1.0
        self.keep = np.flatnonzero(sd > 1e-12 * scale)
        self.mean, self.sd = mean[self.keep], sd[self.keep]
        S = (Z[:, self.keep] - self.mean) / self.sd
        if S.shape[1]:
            _, sv, Vt = np.linalg.svd(S, full_matrices=False)
            self.rotation = np.ascontiguousarray(Vt[sv > 1e-9 * sv[0]].T)
        else:
            self.rotation = np.zeros((0, 0))

    @property
    def size(self) -> int:
        return int(self.rotation.shape[1])

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        return ((Z[:, self.keep] - self.mean) / self.sd) @ self.rotation


class SegmentModel:
    """One model of the cascade: a segment's eigen-features and context -> its (relative) rotation.

    The input of the RBF is ``[L, w_p s0 P, w_j s0 J]``: the PCA eigen-features ``L`` of
    the segment's descriptor (eq. 11, after the chosen scaling), the parent's rotation
    ``P`` (its nine entries reduced by PCA to their few directions, then z-scored), and
    the junction features ``J`` (``geometry.junction_features``, z-scored), each context
    block weighted in units ``s0`` of the first eigen-feature's spread, so a weight means
    the same whatever the descriptors' scale. A block is left out when its weight is 0
    or it is not given at ``fit``. The RBF maps this to the encoded target angles.

    Made and used by ``CascadeEstimator`` (its ``models_`` and ``fallbacks_``); public so
    that a fitted cascade can be inspected and its models called with other context.

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None
        PCA of the descriptors (as ``make_pca``).
    scaling : {"none", "standardize", "whiten"}
        As ``estimator_base.RBFEstimator``.
    parent_weight, junction_weight : float >= 0
        Weights of the context blocks.
    target : {"euler", "sincos", "rotation"}
        Encoding of the target angles.
    rbf_options : dict
        ``fit_rbf`` keyword arguments (kernel, epsilon, smoothing, degree, neighbors,
        cell_size, local_size, random_state).
    chained : int >= 0, default 0
        The "chained descriptors" variant: also the first ``chained`` eigen-features of
        the parent's descriptor (in this model's eigen-space), weighted like the parent's
        rotation.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (80, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> m = SegmentModel(6, "none", 0.3, 0.3, "rotation", {"kernel": "cubic"}).fit(H, E)
    >>> m.predict(H[:2]).shape, m.n_components_
    ((2, 3), 6)
    """

    def __init__(self, n_components, scaling: str, parent_weight: float, junction_weight: float,
                 target: str, rbf_options: dict, chained: int = 0):
        self.n_components = n_components
        self.chained = int(chained)
        self.scaling = scaling
        self.parent_weight = float(parent_weight)
        self.junction_weight = float(junction_weight)
        self.target = target
        self.rbf_options = dict(rbf_options)

    # ------------------------------------------------------------------ features
    def _eigen(self, H: np.ndarray) -> np.ndarray:
        """Eq. (11) after the scaling: the projection itself, without sklearn's per-call
        input checks (the rows are validated once, and one stereo frame is predicted at a
        time, where those checks cost more than the projection)."""
        if self.scaler_ is not None:
            H = (H - self.scaler_.mean_) / self.scaler_.scale_
        L = (H - self.pca_.mean_) @ self.pca_.components_.T
        if self.pca_.whiten:
            L /= np.sqrt(self.pca_.explained_variance_)
        return L

    def features(self, H, parents=None, junction=None, parent_H=None) -> np.ndarray:
        """The RBF's input for finite descriptor rows ``H`` and their context.

        Parameters
        ----------
        H : numpy.ndarray, shape (m, d)
            Descriptors (finite).
        parents : numpy.ndarray, shape (m, 3, 3), optional
            The parent segments' rotations (needed when the model uses them).
        junction : numpy.ndarray, shape (m, 8), optional
            ``geometry.junction_features`` rows (needed when the model uses them).
        parent_H : numpy.ndarray, shape (m, d), optional
            The parent segments' descriptors (needed with ``chained > 0``).

        Returns
        -------
        numpy.ndarray, shape (m, n_features_)
            Eigen-features, then the weighted context blocks.
        """
        parts = [self._eigen(H)]
        if self.parent_block_ is not None:
            P = (parents.reshape(len(H), 9) - self.parent_pca_.mean_) @ self.parent_pca_.components_.T
            parts.append(self.parent_block_(P) * (self.parent_weight * self.s0_))
        if self.junction_block_ is not None:
            parts.append(self.junction_block_(junction) * (self.junction_weight * self.s0_))
        if self.chain_block_ is not None:
            parts.append(self.chain_block_(self._eigen(parent_H)[:, :self.chained])
                         * (self.parent_weight * self.s0_))
        return np.concatenate(parts, axis=1)

    # ------------------------------------------------------------------ fit / predict
    def fit(self, H, E, parents=None, junction=None, parent_H=None) -> SegmentModel:
        """Fit on finite rows: descriptors, target angles and the context given.

        Parameters
        ----------
        H : numpy.ndarray, shape (m, d)
            Descriptors (finite).
        E : numpy.ndarray, shape (m, k)
            Target angles [rad] (the segment's relative or absolute ZYX Euler angles).
        parents : numpy.ndarray, shape (m, 3, 3), optional
            Parent rotations; used when given and ``parent_weight > 0``.
        junction : numpy.ndarray, shape (m, 8), optional
            Junction features; used when given and ``junction_weight > 0``.
        parent_H : numpy.ndarray, shape (m, d), optional
            Parent descriptors; used when given, ``chained > 0`` and ``parent_weight > 0``.

        Returns
        -------
        SegmentModel
            ``self``.

        Raises
        ------
        ValueError
            Too few samples, constant descriptors, a singular RBF system (``fit_rbf``).
        """
        n, d = H.shape
        n_comp = check_n_components(self.n_components)
        need = max(3, (n_comp if isinstance(n_comp, int) else 1) + 2)
        if n < need:
            raise ValueError(f"fit needs at least {need} samples with finite descriptors, got n_samples={n}")
        if n >= 2 and np.all(H == H[0]):
            raise ValueError(f"X is constant: all {n} training descriptors are identical, so "
                             "they carry no information about the angles")
        if isinstance(n_comp, int) and n_comp > min(n, d):
            raise ValueError(f"n_components={n_comp} must be <= min(n_samples, n_features) = "
                             f"{min(n, d)}")
        self.scaler_ = StandardScaler().fit(H) if self.scaling == "standardize" else None
        Z = H if self.scaler_ is None else self.scaler_.transform(H)
        self.pca_ = make_pca(n_comp, whiten=self.scaling == "whiten").fit(Z)
        L = self.pca_.transform(Z)
        self.s0_ = float(np.std(L[:, 0])) or 1.0
        self.parent_pca_ = self.parent_block_ = self.junction_block_ = self.chain_block_ = None
        if parents is not None and self.parent_weight > 0:
            self.parent_pca_ = PCA(n_components=_PARENT_VARIANCE, svd_solver="full").fit(
                parents.reshape(n, 9))
            block = _Standardizer(self.parent_pca_.transform(parents.reshape(n, 9)))
            self.parent_block_ = block if block.size else None
        if junction is not None and self.junction_weight > 0:
            block = _Standardizer(junction)
            self.junction_block_ = block if block.size else None
        if parent_H is not None and self.chained > 0 and self.parent_weight > 0:
            block = _Standardizer(self._eigen(parent_H)[:, :self.chained])
            self.chain_block_ = block if block.size else None
        X = self.features(H, parents, junction, parent_H)
        if self.rbf_options.get("smoothing", 0.0) == 0:  # a repeated sample is one RBF node
            keep = distinct_samples(X, E, what="the inputs (descriptor and context)")
            X, E = X[keep], E[keep]
        self.rbf_, self.epsilon_ = fit_rbf(X, encode_targets(E, self.target), **self.rbf_options)
        self.n_components_ = int(self.pca_.n_components_)
        self.n_features_ = int(X.shape[1])
        self.n_train_ = int(n)
        self.n_outputs_ = int(E.shape[1])
        return self

    def predict(self, H, parents=None, junction=None, parent_H=None) -> np.ndarray:
        """Target angles [rad] for finite rows (rows whose context is not finite give NaN).

        Parameters
        ----------
        H, parents, junction, parent_H
            As for ``features``.

        Returns
        -------
        numpy.ndarray, shape (m, k)
            Decoded angles in ``(-pi, pi]``.
        """
        X = self.features(H, parents, junction, parent_H)
        ok = np.all(np.isfinite(X), axis=1)
        out = np.full((X.shape[0], self.n_outputs_), np.nan)
        if np.any(ok):
            out[ok] = decode_targets(self.rbf_(X[ok]), self.target)
        return out

    def predict_rotation(self, H, parents=None, junction=None, parent_H=None) -> np.ndarray:
        """The target as rotation matrices; NaN rows where the context is not finite.

        For three ZYX Euler angles per row. For the rotation target this projects the RBF's nine outputs to the nearest
        rotation directly (no Euler angles in between).

        Parameters
        ----------
        H, parents, junction, parent_H
            As for ``features``.

        Returns
        -------
        numpy.ndarray, shape (m, 3, 3)
            Rotations.
        """
        X = self.features(H, parents, junction, parent_H)
        ok = np.all(np.isfinite(X), axis=1)
        out = np.full((X.shape[0], 3, 3), np.nan)
        if np.any(ok):
            Y = self.rbf_(X[ok])
            out[ok] = (nearest_rotation(Y.reshape(-1, 3, 3)) if self.target == "rotation"
                       else kinematics.rotation_from_euler_zyx(decode_targets(Y, self.target)))
        return out

    @property
    def uses_parent(self) -> bool:
        """Whether the parent's rotation is an input."""
        return self.parent_block_ is not None

    @property
    def uses_junction(self) -> bool:
        """Whether the junction features are an input."""
        return self.junction_block_ is not None

    @property
    def uses_parent_descriptor(self) -> bool:
        """Whether the parent's descriptor is an input (chained descriptors)."""
        return self.chain_block_ is not None


    def nbytes(self) -> int:
        """Bytes of the learned arrays (scaling, eigen-space, context blocks, RBF).

        Returns
        -------
        int
            Total ``nbytes`` of the fitted arrays.
        """
        parts = [self.pca_, self.scaler_, self.parent_pca_, self.parent_block_, self.junction_block_,
                 self.chain_block_]
        arrays = [v for p in parts if p is not None for v in vars(p).values() if isinstance(v, np.ndarray)]
        return int(sum(a.nbytes for a in arrays) + rbf_nbytes(self.rbf_))


def segment_groups(n_segments: int, per_segment) -> list[list[int]]:
    """Which segments share a model, proximal first.

    Parameters
    ----------
    n_segments : int
        Segments per frame.
    per_segment : {False, True, "distal"}
        False: one model for all; True: one per segment; "distal": segment 1 alone
        (its parent is the fixed base) and segments 2..n together (each relative to its
        parent, the same function of the image).

    Returns
    -------
    list of list of int
        Segment indices (0-based) of each model.

    Examples
    --------
    >>> segment_groups(3, "distal"), segment_groups(3, True), segment_groups(1, "distal")
    ([[0], [1, 2]], [[0], [1], [2]], [[0]])
    """
    if per_segment is True:
        return [[k] for k in range(n_segments)]
    if per_segment == "distal" and n_segments > 1:
        return [[0], list(range(1, n_segments))]
    return [list(range(n_segments))]


class _Frames:
    """Validated cascade input: descriptors, targets and geometry by frame and segment."""

    def __init__(self, X, y, geometry, frame_shape, outputs_2d):
        self.X, self.y, self.geometry = X, y, geometry
        self.frame_shape, self.outputs_2d = frame_shape, outputs_2d

    @property
    def n_frames(self) -> int:
        return self.X.shape[0]

    @property
    def n_segments(self) -> int:
        return self.X.shape[1]

    def subset(self, rows) -> _Frames:
        return _Frames(self.X[rows], None if self.y is None else self.y[rows],
                       None if self.geometry is None else self.geometry[rows],
                       self.frame_shape, self.outputs_2d)


def _check_geometry(geometry, shape: tuple) -> np.ndarray | None:
    if geometry is None:
        return None
    g = as_float_array(geometry, "geometry", finite=False)
    expected = shape + (2, len(GEOMETRY_FIELDS))
    if g.shape != expected:
        raise ValueError(f"geometry must have shape {expected} (geometry.stereo_geometry per frame "
                         f"and segment: camera, [median x, y, mean x, y, extent, far x, y]), got {g.shape}")
    return g


def _relative_angles(R_parent: np.ndarray, E: np.ndarray) -> np.ndarray:
    """ZYX Euler angles of ``R_parent^T R(E)`` (the segment relative to its parent)."""
    return kinematics.euler_zyx(np.swapaxes(R_parent, -1, -2) @ kinematics.rotation_from_euler_zyx(E))


class _CascadePlan:
    """Everything a cascade fit or prediction needs besides the models (resolved options)."""

    def __init__(self, groups, target: str, relative: bool, n_outputs: int, base, base_anchor=None):
        self.groups = groups
        self.group_of = {k: g for g, segs in enumerate(groups) for k in segs}
        self.target = target
        self.relative = relative
        self.n_outputs = n_outputs
        self.base = base
        self.base_anchor = base_anchor

    @property
    def rotations(self) -> bool:
        """Whether segment rotations are composed (three ZYX Euler angles per segment)."""
        return self.n_outputs == 3

    def junction(self, frames: _Frames):
        if self.base is None or frames.geometry is None:
            return None
        return junction_features(frames.geometry, frame_bases(frames.geometry, self.base, self.base_anchor))

    def training_rows(self, frames: _Frames, segs, R_true, J, use_parent: bool, chained: bool = False):
        """Descriptors, targets, parents, junction rows and parent descriptors of a group's
        segments (finite rows only)."""
        Hs, Es, Ps, Js, PHs = [], [], [], [], []
        chained = chained and use_parent and all(k > 0 for k in segs)
        for k in segs:
            ok = np.all(np.isfinite(frames.X[:, k]), axis=1) & np.all(np.isfinite(frames.y[:, k]), axis=1)
            if chained:
                ok &= np.all(np.isfinite(frames.X[:, k - 1]), axis=1)
            if self.rotations and k > 0 and (self.relative or use_parent):
                parent = R_true[:, k - 1]
                ok &= np.all(np.isfinite(parent), axis=(1, 2))
            elif self.rotations:
                parent = np.broadcast_to(np.eye(3), (frames.n_frames, 3, 3))
            if J is not None:
                ok &= np.all(np.isfinite(J[:, k]), axis=1)
            Hs.append(frames.X[ok, k])
            if self.rotations and self.relative and k > 0:
                Es.append(_relative_angles(parent[ok], frames.y[ok, k]))
            else:
                Es.append(frames.y[ok, k])
            if self.rotations:
                Ps.append(parent[ok])
            if J is not None:
                Js.append(J[ok, k])
            if chained:
                PHs.append(frames.X[ok, k - 1])
        cat = np.concatenate
        parents = cat(Ps) if (Ps and use_parent and any(k > 0 for k in segs)) else None
        return (cat(Hs), cat(Es), parents, (cat(Js) if J is not None else None),
                cat(PHs) if chained else None)


def _predict_cascade(models, fallbacks, plan: _CascadePlan, frames: _Frames, n_segments: int):
    """Angles of the first ``n_segments`` segments, estimated in order, proximal first.

    Segment k's model gets its parent's estimated rotation (when it uses it); a segment
    whose parent (or context) is not finite is estimated by its group's fallback, if any.

    Parameters
    ----------
    models, fallbacks : list of SegmentModel
        One fitted model per group of ``plan.groups``, and the own-view fallback of each
        (None: the group's segments with a parent not seen stay NaN).
    plan : _CascadePlan
        The resolved options (groups, target, relative, base).
    frames : _Frames
        The validated input: descriptors (and geometry) by frame and segment.
    n_segments : int
        How many segments to estimate (fewer than ``frames.n_segments`` in the
        cross-validation of a group).

    Returns
    -------
    numpy.ndarray, shape (n_frames, n_segments, plan.n_outputs)
        The angles [rad]; NaN rows: the segment not seen, or its context not available
        and no fallback.
    """
    n = frames.n_frames
    out = np.full((n, n_segments, plan.n_outputs), np.nan)
    R = np.full((n, n_segments, 3, 3), np.nan) if plan.rotations else None
    J = plan.junction(frames)
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    for k in range(n_segments):
        g = plan.group_of[k]
        model, fallback = models[g], fallbacks[g]
        seen = np.all(np.isfinite(frames.X[:, k]), axis=1)
        parent = eye if (k == 0 or not plan.rotations) else R[:, k - 1]
        needs_parent = plan.rotations and k > 0 and (plan.relative or model.uses_parent)
        ok = seen.copy()
        if needs_parent:
            ok &= np.all(np.isfinite(parent), axis=(1, 2))
        if model.uses_junction:
            ok &= np.all(np.isfinite(J[:, k]), axis=1)
        if model.uses_parent_descriptor:
            ok &= np.all(np.isfinite(frames.X[:, k - 1]), axis=1)
        context = (frames.X[ok, k], parent[ok] if model.uses_parent else None,
                   J[ok, k] if model.uses_junction else None,
                   frames.X[ok, k - 1] if model.uses_parent_descriptor else None)
        rest = seen & ~ok
        if not plan.rotations:  # any angles, one segment per frame: no composition
            if np.any(ok):
                out[ok, k] = model.predict(*context)
            if fallback is not None and np.any(rest):
                out[rest, k] = fallback.predict(frames.X[rest, k])
            continue
        if np.any(ok):
            S = model.predict_rotation(*context)
            R[ok, k] = parent[ok] @ S if (plan.relative and k > 0) else S
        if fallback is not None and np.any(rest):  # parent not seen: the segment's own view alone
            R[rest, k] = fallback.predict_rotation(frames.X[rest, k])
    if plan.rotations:  # every segment's Euler angles at once (one stereo frame is hot)
        good = np.all(np.isfinite(R), axis=(2, 3))
        if np.any(good):
            out[good] = kinematics.euler_zyx(R[good])
    return out


def _learn_base(frames: _Frames, anchor: str = "fit"):
    """The base's image position per camera (the mean edge median of segment 1 in training) and,
    for ``anchor="frame"`` with a second segment, how its far end places the base in a frame."""
    if frames.geometry is None:
        return None, None
    med = frames.geometry[:, 0, :, :2]
    ok = np.all(np.isfinite(med), axis=(1, 2))
    if not np.any(ok):
        return None, None
    base = med[ok].mean(axis=0)
    if anchor != "frame" or frames.n_segments < 2:
        return base, None
    far = frames.geometry[:, 0, :, 5:7]
    seen = np.all(np.isfinite(far), axis=(1, 2))
    if seen.sum() < 2:
        return base, None
    reference = far[seen].mean(axis=0)
    common = np.mean(far[seen] - reference, axis=1)
    return base, {"far_reference": reference,
                  "deadband_px": BASE_DEADBAND_FACTOR * float(np.max(np.hypot(common[:, 0], common[:, 1])))}


def frame_bases(geometry, base, base_anchor=None) -> np.ndarray:
    """Segment 1's base in each frame: ``base`` moved by the frame's own shift of the base.

    The shift is the mean over both cameras of segment 1's far end (``geometry``'s
    ``far_x``, ``far_y``) minus its training mean, applied to both cameras alike (so that
    the disparity the base's position carries is the training frames'), and only where it
    exceeds ``deadband_px`` (``BASE_DEADBAND_FACTOR`` times the largest of the training
    frames' own shifts: below it, a shift is measurement noise and the base stays put).

    Parameters
    ----------
    geometry : numpy.ndarray, shape (n, n_seg, 2, 7)
        ``geometry.stereo_geometry`` of the frames.
    base : numpy.ndarray, shape (2, 2)
        The base's training position per camera [px].
    base_anchor : dict or None
        ``far_reference`` (2, 2) and ``deadband_px`` (``CascadeEstimator.base_anchor_``);
        None: the base is ``base`` in every frame.

    Returns
    -------
    numpy.ndarray, shape (n, 2, 2)
        ``(x, y)`` per frame and camera [px]; ``base`` where the far end is not known.

    Examples
    --------
    >>> g = np.full((2, 2, 2, 7), np.nan)
    >>> g[:, 0, :, 5:] = [[10.0, 20.0], [4.0, 20.0]]           # far ends, both frames
    >>> g[1, 0, :, 5:] += [6.0, 0.0]                           # frame 2: the rig moved 6 px
    >>> anchor = {"far_reference": np.array([[10.0, 20.0], [4.0, 20.0]]), "deadband_px": 1.0}
    >>> frame_bases(g, np.array([[12.0, 30.0], [6.0, 30.0]]), anchor)[:, 0].tolist()
    [[12.0, 30.0], [18.0, 30.0]]
    """
    n = geometry.shape[0]
    out = np.broadcast_to(base, (n, 2, 2)).copy()
    if base_anchor is None:
        return out
    with np.errstate(invalid="ignore"):
        common = np.mean(geometry[:, 0, :, 5:7] - base_anchor["far_reference"], axis=1)
        moved = np.all(np.isfinite(common), axis=1) & (np.hypot(common[:, 0], common[:, 1])
                                                      > base_anchor["deadband_px"])
    out[moved] += common[moved, None, :]
    return out


def _free_coordinates(options: dict, segs, plan: _CascadePlan) -> list[tuple]:
    """The coordinates a group searches: the PCA level, then the context weights (together)."""
    free = [k for k in ("junction_weight", "parent_weight") if options[k] == "cv"]
    if plan.base is None:
        free = [k for k in free if k != "junction_weight"]
    if segs == [0] or plan.n_outputs != 3:
        free = [k for k in free if k != "parent_weight"]
    return ([("n_components",)] if options["n_components"] == "cv" else []) + ([tuple(free)] if free else [])


def _fit_fallback(est, frames, segs, params, plan) -> SegmentModel | None:
    """An absolute model on the segments' own eigen-features, for frames without the parent."""
    if not plan.rotations or segs == [0] or not (plan.relative or params["parent_weight"] > 0):
        return None
    absolute = _CascadePlan(plan.groups, plan.target, False, plan.n_outputs, None)
    H, E, _, _, _ = absolute.training_rows(frames, segs, None, None, False)
    return SegmentModel(params["n_components"], est.scaling, 0.0, 0.0, plan.target, est._rbf_options(),
                        est.chained).fit(H, E)


_WEIGHT = (StrOptions({"cv"}), Interval(Real, 0, None, closed="left"))  # a context weight's constraints


class CascadeEstimator(RBFEstimator):
    """Stereo descriptors -> ZYX Euler angles, segment after segment, each with its parent as context.

    The segments are estimated in order, proximal first. Segment k's model
    (``SegmentModel``) regresses its rotation relative to its parent (``relative=True``)
    from its eigen-features, the parent's estimated rotation (``parent_weight``) and the
    junction features (``junction_weight``; only when ``geometry=`` is given). Segment 1
    (whose parent is the fixed base) has its own model and segments 2..n share one
    (``per_segment="distal"``: the same function of the image, with twice the samples). A
    segment whose parent is not visible is estimated from its own view alone (a fallback
    model). The PCA level and both weights are chosen by ``cv``-fold cross-validation
    over the training frames (``"cv"``: coordinate-wise over
    ``model_selection.CASCADE_VARIANCES`` and ``CASCADE_WEIGHTS``, validation frames going
    through the whole cascade with estimated parents), and each RBF is partitioned
    (``cell_size``) so that the fit grows linearly with the number of frames. 2-D ``X``
    is one segment per frame. The parameters listed without a description, the input
    layouts and the conventions of ``predict`` and ``score`` are those of
    ``estimator_base.RBFEstimator``.

    Parameters
    ----------
    n_components : "cv", float in (0, 1], int >= 1 or None, default "cv"
        PCA size; "cv" chooses among ``CASCADE_VARIANCES`` by cross-validation.
    kernel : str, default "cubic"
    epsilon : float > 0 or None, default None
    smoothing : float >= 0, default 0.0
    degree : int >= -1 or None, default 1
    neighbors : int >= 1 or None, default None
    per_segment : {False, True, "distal"}, default "distal"
        Which segments share a model: False all, True none, "distal" all but segment 1
        (``segment_groups``).
    target : {"auto", "euler", "sincos", "rotation"}, default "auto"
    scaling : {"none", "standardize", "whiten"}, default "none"
    relative : bool, default True
        Regress ``R_{k-1}^T R_k`` and compose, or the absolute ``R_k``.
    parent_weight : "cv" or float >= 0, default "cv"
        Weight of the parent's rotation among the inputs, in units of the first
        eigen-feature's spread (0: not an input).
    junction_weight : "cv" or float >= 0, default "cv"
        Weight of the junction features (0, or no ``geometry=`` in ``fit``: not used).
    chained : int >= 0, default 0
        The "chained descriptors" variant: also the first ``chained`` eigen-features of
        the parent's descriptor among the inputs (weighted like the parent's rotation).
    cell_size : int >= 1 or None, default 500
    local_size : int >= cell_size, default 1000
    cv : int >= 2, default 2
        Folds of the cross-validation of the ``"cv"`` parameters (``KFold`` over frames;
        with fewer than ``4 cv`` frames the middle of each grid is taken). Two folds
        keep the fit at 1741 frames within 10 s; three double the cost for the same
        choices on the standard benchmark.
    cv_frames : int >= 10 or None, default 3000
        Cross-validate on at most this many training frames (``model_selection.frame_folds``);
        None: every training frame.
    random_state : int >= 0, default 0
        Seed of the folds and of the RBF partition.

    Attributes
    ----------
    n_features_in_, n_outputs_, outputs_2d_, n_train_, n_skipped_
        As ``paper_estimator.PaperEstimator``.
    n_components_ : numpy.ndarray of int
        Eigen-features kept by each model.
    n_segments_ : int
        Segments per frame.
    target_ : str
        The resolved target encoding.
    groups_, models_, fallbacks_ : list
        The segments of each model, the fitted ``SegmentModel`` of each, and the own-view
        fallback of each (None where not needed).
    base_ : numpy.ndarray, shape (2, 2), or None
        The base's image position per camera, learned from ``geometry``.
    base_anchor_ : dict or None
        How a frame moves the base (``frame_bases``): ``far_reference``, segment 1's mean
        far end per camera in training, and ``deadband_px``; None with ``anchor = "fit"``.
    junction_used_ : bool
        Whether the models use the junction features (``predict`` then needs ``geometry=``).
    best_params_, cv_results_ : list of dict
        The chosen ``n_components`` and weights of each model, and every candidate tried
        with its cross-validated median error [deg].

    Examples
    --------
    With the options fixed (nothing left to ``"cv"``), segment 1 gets its own model and
    segments 2-3 share one; the cascade interpolates its training frames:

    >>> rng = np.random.default_rng(1)
    >>> E = rng.uniform(-0.5, 0.5, (60, 3, 3))             # 60 frames, 3 segments
    >>> H = np.tanh(E @ rng.normal(size=(3, 10)))           # their descriptors
    >>> est = CascadeEstimator(n_components=6, parent_weight=0.5, junction_weight=0.0).fit(H, E)
    >>> est.groups_, est.n_components_.tolist(), bool(-est.score(H, E) < 1e-6)
    ([[0], [1, 2]], [6, 6], True)
    """

    cascade = True
    """Which of snakelab's two RBF estimators this is (the paper's is False)."""

    anchor = "frame"
    """Segment 1's base: ``base_`` moved by each frame's own shift (``frame_bases``), or ``base_`` ("fit")."""

    _parameter_constraints: dict = {
        **RBFEstimator._parameter_constraints,
        "n_components": [StrOptions({"cv"}), Interval(RealNotInt, 0, 1, closed="right"),
                         Interval(Integral, 1, None, closed="left"), None],
        "per_segment": ["boolean", StrOptions({"distal"})],
        "relative": ["boolean"],
        "parent_weight": list(_WEIGHT),
        "junction_weight": list(_WEIGHT),
        "chained": [Interval(Integral, 0, None, closed="left")],
        "cv": [Interval(Integral, 2, None, closed="left")],
        "cv_frames": [Interval(Integral, 10, None, closed="left"), None],
    }

    def __init__(self, n_components="cv", kernel="cubic", epsilon=None, smoothing=0.0, degree=1,
                 neighbors=None, per_segment="distal", target="auto", scaling="none", relative=True,
                 parent_weight="cv", junction_weight="cv", chained=0, cell_size=500, local_size=1000,
                 cv=2, cv_frames=3000, random_state=0):
        super().__init__(n_components=n_components, kernel=kernel, epsilon=epsilon, smoothing=smoothing,
                         degree=degree, neighbors=neighbors, target=target, scaling=scaling,
                         cell_size=cell_size, local_size=local_size, random_state=random_state)
        self.per_segment = per_segment
        self.relative = relative
        self.parent_weight = parent_weight
        self.junction_weight = junction_weight
        self.chained = chained
        self.cv = cv
        self.cv_frames = cv_frames

    # ------------------------------------------------------------------ input
    def _input(self, X, y, geometry, *, fit: bool):
        """Validated frames: 3-D ``X`` is by frame and segment, 2-D ``X`` one segment per frame."""
        Xp, yp, frame_shape = self._frame_rows(X, y)
        fitted = None
        if fit:
            Xp, yp, fitted = self._fit_arrays(Xp, yp)
        else:
            check_is_fitted(self)
            Xp = (validate_data(self, Xp, reset=False, skip_check_array=True) if frame_shape
                  else validate_data(self, Xp, reset=False, dtype=np.float64, ensure_all_finite="allow-nan"))
        n_frames, n_seg = frame_shape if frame_shape else (Xp.shape[0], 1)
        yf = None if yp is None else yp.reshape(n_frames, n_seg, -1)
        g = _check_geometry(geometry, (n_frames, n_seg))
        return _Frames(Xp.reshape(n_frames, n_seg, -1), yf, g, frame_shape, None), fitted

    # ------------------------------------------------------------------ one group's models
    def _fit_group(self, frames, segs, params, plan, R_true, J) -> SegmentModel:
        use_parent = plan.rotations and params["parent_weight"] > 0
        H, E, parents, junction, parent_H = plan.training_rows(frames, segs, R_true, J, use_parent,
                                                               self.chained > 0)
        model = SegmentModel(params["n_components"], self.scaling, params["parent_weight"],
                             params["junction_weight"], plan.target, self._rbf_options(), self.chained)
        try:
            return model.fit(H, E, parents, junction if params["junction_weight"] > 0 else None, parent_H)
        except TooFewSamplesError as exc:  # a sample per frame and segment of the group
            names = ", ".join(str(k + 1) for k in segs)
            raise ValueError(f"segment(s) {names}: fit needs at least {-(-exc.needed // len(segs))} training "
                             f"frames, got {frames.n_frames} ({exc})") from exc
        except ValueError as exc:
            names = ", ".join(str(k + 1) for k in segs)
            raise ValueError(f"segment(s) {names}: {exc}") from exc

    # ------------------------------------------------------------------ cross-validation
    def _cv_folds(self, frames, options, target, wants_junction):
        """Per fold: training and validation frames, their plan and truth (None: no CV needed)."""
        if not any(v == "cv" for v in options.values()):
            return None
        splits = frame_folds(frames.n_frames, self.cv, self.cv_frames, self.random_state)
        folds = []
        for train, val in splits or ():
            tr, va = frames.subset(train), frames.subset(val)
            plan = _CascadePlan(segment_groups(frames.n_segments, self.per_segment), target,
                                bool(self.relative), frames.y.shape[2],
                                *(_learn_base(tr, self.anchor) if wants_junction else (None, None)))
            folds.append({"train": tr, "val": va, "plan": plan, "models": [],
                          "R": angles_to_rotations(tr.y) if plan.rotations else None, "J": plan.junction(tr)})
        return folds if splits else None

    def _select_group(self, segs, plan, options, folds):
        """Cross-validated parameters of one group and the log, with the fold models of each candidate."""
        start = grid_start(options)
        coords = _free_coordinates(options, segs, plan)
        if not coords or folds is None:
            return start, {"params": [], "score": []}, {}
        fold_models = {}

        def score(params):
            errs, fitted = [], []
            for fold in folds:
                try:
                    model = self._fit_group(fold["train"], segs, params, fold["plan"], fold["R"], fold["J"])
                except ValueError:  # e.g. too few frames in a fold for this many components
                    return np.inf
                fitted.append(model)
                models = fold["models"] + [model]
                P = _predict_cascade(models, [None] * len(models), fold["plan"], fold["val"], max(segs) + 1)
                errs.append(median_angle_error_deg(P[:, segs], fold["val"].y[:, segs]))
            value = float(np.mean(errs)) if np.all(np.isfinite(errs)) else np.inf
            if np.isfinite(value):
                fold_models[tuple(sorted(params.items()))] = fitted
            return value

        grids = {c: (CASCADE_VARIANCES if c == ("n_components",) else CASCADE_WEIGHTS) for c in coords}
        best, log = coordinate_search(start, coords, grids, score)
        return best, log, fold_models.get(tuple(sorted(best.items())))

    # ------------------------------------------------------------------ fitting
    def fit(self, X, y, segments=None, geometry=None):
        """Learn every group's model (and fallback), choosing the ``"cv"`` parameters first.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_frames, d)
            Descriptors by frame and segment (2-D: one segment per frame); NaN rows are
            skipped.
        y : array_like, shape (n_frames, n_seg, k), (n_frames, k) or (n_frames,)
            Angles [rad] (ZYX Euler angles ``k = 3`` to compose segments); may be NaN where
            ``X`` is.
        segments : None
            Not used (the segment is ``X``'s second axis); anything else is an error.
        geometry : array_like, shape (n_frames, n_seg, 2, 7), optional
            ``geometry.stereo_geometry`` of every frame: the junction features.

        Returns
        -------
        CascadeEstimator
            ``self``, fitted. If ``fit`` raises, the estimator keeps its previous fit.

        Raises
        ------
        ValueError
            Bad parameters or shapes, ``y`` None, NaN in ``y`` where ``X`` is finite, ``y``
            not in radians or without spread, too few samples for a model (the message
            names the frames needed), fewer than 3 angles per segment where rotations are
            composed.
        """
        self._check_params()
        if segments is not None:
            raise ValueError("segments= is for the paper's method (cascade=False); the cascade "
                             "takes X by frame and segment, (n_frames, n_seg, d)")
        options = {k: (v if isinstance(v, str) else float(v) if k != "n_components" else check_n_components(v))
                   for k in ("n_components", "parent_weight", "junction_weight") for v in [getattr(self, k)]}
        frames, fitted = self._input(X, y, geometry, fit=True)
        k_out = frames.y.shape[2]
        target = resolve_target(self.target, k_out)
        if target == "rotation" and k_out != 3:
            raise ValueError(f"target='rotation' needs y with 3 columns (ZYX Euler angles "
                             f"[alpha, beta, gamma] in rad), got {k_out}")
        if frames.n_segments > 1 and (self.relative or options["parent_weight"] != 0) and k_out != 3:
            raise ValueError("the cascade composes segment rotations: y must hold the 3 ZYX Euler "
                             f"angles of every segment, got {k_out} angles (set relative=False and "
                             "parent_weight=0 for other angles)")
        wants_junction = options["junction_weight"] != 0
        base, base_anchor = _learn_base(frames, self.anchor) if wants_junction else (None, None)
        plan = _CascadePlan(segment_groups(frames.n_segments, self.per_segment), target, bool(self.relative),
                            k_out, base, base_anchor)
        R_true = angles_to_rotations(frames.y) if plan.rotations else None
        J = plan.junction(frames)
        folds = self._cv_folds(frames, options, target, wants_junction)
        chosen, models, fallbacks, logs = [], [], [], []
        for g, segs in enumerate(plan.groups):
            params, log, fold_models = self._select_group(segs, plan, options, folds)
            chosen.append(params)
            logs.append(log)
            models.append(self._fit_group(frames, segs, params, plan, R_true, J))
            fallbacks.append(_fit_fallback(self, frames, segs, params, plan))
            if folds is not None and g + 1 < len(plan.groups):
                try:  # the chosen model of this group, in every fold, feeds the next group's folds
                    fold_models = fold_models or [self._fit_group(f["train"], segs, params, f["plan"], f["R"],
                                                                  f["J"]) for f in folds]
                except ValueError:  # a fold too small for the chosen model: no CV further on
                    folds = None
                else:
                    for fold, model in zip(folds, fold_models, strict=True):
                        fold["models"].append(model)
        n_rows = int(np.sum(np.all(np.isfinite(frames.X), axis=2)))
        fitted.update(n_outputs_=int(k_out), groups_=[list(s) for s in plan.groups], models_=models,
                      fallbacks_=fallbacks, base_=base, base_anchor_=base_anchor,
                      junction_used_=any(m.uses_junction for m in models),
                      target_=target, n_segments_=int(frames.n_segments),
                      n_components_=np.array([m.n_components_ for m in models]), best_params_=chosen,
                      cv_results_=logs, n_train_=int(sum(m.n_train_ for m in models)),
                      n_skipped_=int(frames.n_frames * frames.n_segments - n_rows))
        self._commit(fitted)
        return self

    # ------------------------------------------------------------------ inference
    def _plan(self) -> _CascadePlan:
        return _CascadePlan(self.groups_, self.target_, bool(self.relative), self.n_outputs_, self.base_,
                            getattr(self, "base_anchor_", None))

    def predict(self, X, segments=None, geometry=None):
        """Angles (rad, in ``(-pi, pi]``) of every segment, proximal first; NaN where not visible.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_frames, d)
            Descriptors, as in ``fit``.
        segments : None
            Not used, as in ``fit``.
        geometry : array_like, optional
            ``geometry.stereo_geometry`` of the frames, shaped as in ``fit``; needed when the
            fitted cascade uses the junction features (``junction_used_``).

        Returns
        -------
        numpy.ndarray
            Shaped like ``fit``'s ``y`` for these frames.

        Raises
        ------
        ValueError
            Another feature or segment count than in ``fit``, or no ``geometry`` where
            it is needed.
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        """
        if segments is not None:
            raise ValueError("segments= is for the paper's method (cascade=False); the cascade "
                             "takes X by frame and segment, (n_frames, n_seg, d)")
        frames, _ = self._input(X, None, geometry, fit=False)
        if frames.n_segments != self.n_segments_:
            raise ValueError(f"X has {frames.n_segments} segments per frame, the estimator was "
                             f"fitted on {self.n_segments_}")
        if self.junction_used_ and frames.geometry is None:
            raise ValueError("this estimator was fitted with geometry= (junction features): give "
                             "geometry= for these frames too (geometry.stereo_geometry of each)")
        out = _predict_cascade(self.models_, self.fallbacks_, self._plan(), frames, frames.n_segments)
        if frames.frame_shape is None:
            out = out[:, 0]
            return out if self.outputs_2d_ else out[:, 0]
        return out if self.outputs_2d_ else out[..., 0]

    def transform(self, X, segments=None):
        """Eigen-features of ``X`` (eq. 11) when every segment shares one model; NaN rows stay NaN.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_frames, d)
            Descriptors.
        segments : None
            Not used.

        Returns
        -------
        numpy.ndarray
            ``(..., b)``, shaped like ``X`` but for the last axis.

        Raises
        ------
        ValueError
            A cascade of several models (each has its own eigen-space: use
            ``models_[g].features``).
        """
        check_is_fitted(self)
        if len(self.models_) != 1:
            raise ValueError("transform needs a single eigen-space: this cascade has one per "
                             "model (use models_[g].features)")
        frames, _ = self._input(X, None, None, fit=False)
        Xr = frames.X.reshape(-1, frames.X.shape[2])
        out = np.full((Xr.shape[0], self.models_[0].n_components_), np.nan)
        ok = np.all(np.isfinite(Xr), axis=1)
        if np.any(ok):
            out[ok] = self.models_[0]._eigen(Xr[ok])
        return out if frames.frame_shape is None else out.reshape(frames.frame_shape + (-1,))

    # ------------------------------------------------------------------ size and saving
    def nbytes(self) -> int:
        """Bytes of the learned arrays of every model and fallback (``SegmentModel.nbytes``).

        Returns
        -------
        int
            The total.
        """
        check_is_fitted(self)
        return int(sum(m.nbytes() for m in self.models_ + self.fallbacks_ if m is not None))

    def _probe_call(self) -> tuple[tuple, dict]:
        """Fixed frames near the training data (descriptors and geometry)."""
        rng = np.random.default_rng(0)
        X = np.empty((PROBE_ROWS, self.n_segments_, self.n_features_in_))
        group_of = self._plan().group_of
        for k in range(self.n_segments_):
            model = self.models_[group_of[k]]
            sd = np.sqrt(model.pca_.explained_variance_)
            Z = model.pca_.inverse_transform(rng.standard_normal((PROBE_ROWS, sd.size)) * sd)
            X[:, k] = Z if model.scaler_ is None else model.scaler_.inverse_transform(Z)
        G = None
        if self.junction_used_:
            G = np.empty((PROBE_ROWS, self.n_segments_, 2, len(GEOMETRY_FIELDS)))
            steps = rng.normal(0.0, 20.0, (PROBE_ROWS, self.n_segments_, 2, 2))
            G[..., :2] = self.base_ + np.cumsum(steps, axis=1)
            G[..., 2:4] = G[..., :2] + rng.normal(0.0, 2.0, G[..., :2].shape)
            G[..., 4] = 20.0
            G[..., 5:7] = self.base_ + rng.normal(0.0, 2.0, G[..., 5:7].shape)
        return (X,), {"geometry": G}
