"""Solutions of chapter 05's exercises (PCA): one camera, normalised histograms, per-segment manifolds.

Each function builds (or loads from the cache) the chapter's data set: 800 frames of the
standard workspace, seed 0, textured bench with sensor noise; ``n_frames`` and
``cache_dir`` make it smaller or put it elsewhere.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np
from sklearn.decomposition import PCA

from snakelab import features
from snakelab.dataset import make_dataset
from snakelab.estimation import pool_segments
from snakelab.experiments.estimation_studies import neighbour_disagreement, random_pair_disagreement

__all__ = ["exercise_1", "exercise_2", "exercise_3"]

_RENDER = MappingProxyType({"background": "bench", "noise_sigma": 3.0})


def _data(n_frames, cache_dir):
    ds = make_dataset(n_frames, seed=0, workspace="standard", render_options=dict(_RENDER), cache_dir=cache_dir,
                      progress=False)
    Hp, Ep, segment = pool_segments(features.dataset_descriptors(ds, progress=False), ds.targets)
    ok = np.isfinite(Hp).all(axis=1)
    return Hp[ok], Ep[ok], segment[ok], np.flatnonzero(ok) // ds.targets.shape[1]


def _dims_for(X, fraction):
    return int(np.searchsorted(np.cumsum(PCA(svd_solver="full").fit(X).explained_variance_ratio_), fraction) + 1)


def exercise_1(n_frames: int = 800, cache_dir=None, fraction: float = 0.85) -> dict:
    """Eigen-features needed for 85 % of the variance: the left half alone against the stereo descriptor.

    The two cameras see the same segment from nearby viewpoints, so their halves are
    strongly correlated: the stereo descriptor's leading components move both halves
    together (chapter 05's component plot). One half alone needs fewer components, but far
    more than half as many: the second camera adds only a few directions of variation of
    its own (mostly the small stereo disparity), which is all the depth information the
    estimator gets.

    Parameters
    ----------
    n_frames : int
        Frames of the data set.
    cache_dir : str, os.PathLike or None
        Its cache folder.
    fraction : float
        Variance fraction.

    Returns
    -------
    dict
        ``stereo`` and ``left`` eigen-feature counts.
    """
    Hp, _, _, _ = _data(n_frames, cache_dir)
    half = Hp.shape[1] // 2
    return {"stereo": _dims_for(Hp, fraction), "left": _dims_for(Hp[:, :half], fraction)}


def exercise_2(n_frames: int = 800, cache_dir=None, n_components: int = 12) -> dict:
    """Nearest-neighbour angle difference with raw and with normalised histograms.

    Normalising each half to sum one removes how many edge pixels a segment has -- its size
    in the image, which carries information about foreshortening (a segment seen end-on is
    short). The counts are far from constant (returned: their 5th and 95th percentiles, well
    apart; chapter 02 shows how widely the visible pixel counts spread), so normalising does
    remove information; yet the neighbours agree on the angles about as well without it (on
    a small data set even a little better): what the count says about a segment's pose, the
    histogram's shape already says.

    Parameters
    ----------
    n_frames : int
        Frames of the data set.
    cache_dir : str, os.PathLike or None
        Its cache folder.
    n_components : int
        Eigen-features compared.

    Returns
    -------
    dict
        ``raw_deg`` and ``normalised_deg``: median angle difference to the nearest neighbour;
        ``edge_pixels_p5_p95``: the 5th and 95th percentiles of the edge pixels of one
        camera's half (its votes).
    """
    Hp, Ep, _, frames = _data(n_frames, cache_dir)
    half = Hp.shape[1] // 2
    votes = np.concatenate([Hp[:, :half].sum(1), Hp[:, half:].sum(1)])
    norm = np.concatenate([Hp[:, :half] / Hp[:, :half].sum(1, keepdims=True),
                           Hp[:, half:] / Hp[:, half:].sum(1, keepdims=True)], axis=1)
    out = {"edge_pixels_p5_p95": [float(v) for v in np.percentile(votes, [5, 95])]}
    for name, X in (("raw_deg", Hp), ("normalised_deg", norm)):
        L = PCA(n_components=n_components, svd_solver="full").fit_transform(X)
        out[name] = neighbour_disagreement(L, Ep, frames)
    return out


def exercise_3(n_frames: int = 800, cache_dir=None, n_components: int = 12) -> dict:
    """The neighbour disagreement of each segment's samples, in the pooled eigen-space.

    Segment 1's end-disk rotation has two degrees of freedom and its samples lie on a sheet;
    segment 3's rotation composes all three bends, so the same image change means a larger
    change of angles and its neighbours disagree most -- the same order as chapter 06's
    per-segment errors (and for the same reason, the distal error is several times the
    proximal one).

    Parameters
    ----------
    n_frames : int
        Frames of the data set.
    cache_dir : str, os.PathLike or None
        Its cache folder.
    n_components : int
        Eigen-features.

    Returns
    -------
    dict
        ``per_segment_deg`` (median nearest-neighbour angle difference, segment 1 first) and
        ``random_pairs_deg`` per segment.
    """
    Hp, Ep, segment, frames = _data(n_frames, cache_dir)
    L = PCA(n_components=n_components, svd_solver="full").fit_transform(Hp)
    per, rand = [], []
    for k in range(int(segment.max()) + 1):
        m = segment == k
        per.append(neighbour_disagreement(L[m], Ep[m], frames[m]))
        rand.append(random_pair_disagreement(Ep[m], rng=0))
    return {"per_segment_deg": per, "random_pairs_deg": rand}
