"""The paper's studies (Sec. V, Figs. 5-7) and the ones that go beyond it, as tidy results.

One job: run each study and return a plain dict of numbers and lists (JSON-serialisable,
degrees for errors), so the notebooks and ``make reproduce`` show the same computation.
Every function takes arrays (stereo descriptors ``H`` ``(n_frames, n_seg, D)`` and Euler
targets ``E`` ``(n_frames, n_seg, 3)``, radians) or a dataset. Splits are by *frame*
(the three segments of a frame are either all in training or all in testing), drawn by
``sklearn.model_selection.ShuffleSplit`` (``frame_splitter``): every setting is averaged
over ``n_permutations`` random splits (the paper uses 3) and scored by
``sklearn.model_selection.cross_validate`` with the error measures of ``snakelab.metrics``.

* ``training_size_study`` -- Fig. 5: median error against the training fraction.
* ``pca_dimensionality_study`` -- Fig. 6: median error against the PCA variance kept,
  then the high-dimensional settings retrained with more data.
* ``stability_study`` -- Fig. 7: descriptor percent difference against centre noise.
* ``descriptor_comparison`` -- Sec. V-D: the same pipeline on HoG descriptors.
* ``kernel_study`` -- RBF kernels side by side (accuracy and time).
* ``lookup_table_study`` -- the predecessor's look-up table against the RBF inverse map.
* ``physics_study``, ``model_error_sweep``, ``model_error_vs_contact`` -- the
  constant-curvature model's error beside the vision estimator's, and as loads grow.
* ``robustness_study`` -- how the pipeline degrades under shifts of the images and the
  scene (light, noise, codecs, clutter, occlusion, a moved rig) and what the remedies fix.
* ``variants_study``, ``distal_study``, ``twist_floor``, ``learning_curve_study``,
  ``heldout_scene_study`` -- beyond the paper (``experiments.beyond``): the
  cascade and its variants, why the distal segment is worst, more data, a new scene.
* ``tracking_study`` -- the paper's future work (Sec. VI): a filter over moving robots.
* ``descriptor_studies`` (chapter 04): ``smoothing_tradeoff``, ``stability_variants``,
  ``empty_bin_rules``, ``descriptor_turn_sweep``, ``centre_noise_change``, ``segmentation_gap``,
  ``mask_traits``, ``cross_segmentation``.
* ``estimation_studies`` (chapters 05, 06): ``neighbour_disagreement``,
  ``random_pair_disagreement``, ``errors_by_abs_beta``, ``hide_segment``, ``occlusion_study``,
  ``rbf_block_system``, ``rbf_block_predict``, ``label_noise_study``, ``pca_control_study``.

``PAPER`` holds the paper's headline figures for the side-by-side tables. The studies
live in one submodule per theme (``common``: benchmarks, splits and scores; ``paper``;
``physics``; ``robustness``; ``beyond``; further themes beside them) and are all importable from here.

Importing this package registers the reproduction's studies (``snakelab.studies.STUDIES``),
in the order of the table "paper vs snakelab": the paper's (``paper.STUDIES``,
``physics.STUDY``), then tracking (``tracking.STUDY``), robustness (``robustness.STUDY``),
the ones beyond the paper (``beyond.STUDIES``), every registered estimator on one split
(``estimators.STUDY``) and the learned estimate refined with a calibrated rig (``refinement.STUDY``).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
>>> H = np.tanh(E @ rng.normal(size=(3, 12)))
>>> r = training_size_study(H, E, fractions=(0.3, 0.8), n_permutations=1, progress=False)
>>> r["n_train_frames"], r["median_error_deg"][0] > r["median_error_deg"][1]
([18, 48], True)
"""

from .. import studies as _studies
from . import beyond as _beyond
from . import estimators as _estimators
from . import paper as _paper
from . import physics as _physics
from . import refinement as _refinement
from . import robustness as _robustness
from . import tracking as _tracking
from .beyond import distal_study, heldout_scene_study, learning_curve_study, twist_floor, variants_study
from .common import (
    DEFAULT_FRACTIONS,
    DEFAULT_KERNELS,
    DEFAULT_VARIANCES,
    PAPER,
    PHYSICS_BENCHMARK,
    STANDARD_BENCHMARK,
    benchmark_context,
    benchmark_dataset,
    benchmark_features,
    cross_validate_frames,
    frame_splitter,
)
from .descriptor_studies import (
    centre_noise_change,
    cross_segmentation,
    descriptor_turn_sweep,
    empty_bin_rules,
    mask_traits,
    segmentation_gap,
    smoothing_tradeoff,
    stability_variants,
)
from .estimation_studies import (
    errors_by_abs_beta,
    hide_segment,
    label_noise_study,
    neighbour_disagreement,
    occlusion_study,
    pca_control_study,
    random_pair_disagreement,
    rbf_block_predict,
    rbf_block_system,
)
from .paper import (
    descriptor_comparison,
    kernel_study,
    lookup_table_study,
    pca_dimensionality_study,
    stability_study,
    training_size_study,
)
from .physics import model_error_sweep, model_error_vs_contact, physics_study
from .robustness import robustness_study
from .tracking import tracking_setup, tracking_study

for _study in (*_paper.STUDIES, _physics.STUDY, _tracking.STUDY, _robustness.STUDY, *_beyond.STUDIES,
               _estimators.STUDY, _refinement.STUDY):
    _studies.register_study(_study)

__all__ = ["DEFAULT_FRACTIONS", "DEFAULT_KERNELS", "DEFAULT_VARIANCES", "PAPER", "PHYSICS_BENCHMARK",
           "STANDARD_BENCHMARK", "benchmark_context", "benchmark_dataset", "benchmark_features",
           "cross_validate_frames", "descriptor_comparison", "distal_study", "frame_splitter", "heldout_scene_study",
           "kernel_study", "learning_curve_study", "lookup_table_study", "model_error_sweep",
           "model_error_vs_contact", "pca_dimensionality_study", "physics_study", "robustness_study",
           "stability_study", "tracking_setup", "tracking_study", "training_size_study", "twist_floor",
           "variants_study"]
__all__ += ["centre_noise_change", "cross_segmentation", "descriptor_turn_sweep", "empty_bin_rules",
            "errors_by_abs_beta", "hide_segment", "label_noise_study", "mask_traits", "neighbour_disagreement",
            "occlusion_study", "pca_control_study", "random_pair_disagreement", "rbf_block_predict",
            "rbf_block_system", "segmentation_gap", "smoothing_tradeoff", "stability_variants"]
