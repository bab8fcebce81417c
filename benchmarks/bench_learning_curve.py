"""Learning curve past the paper: error, fit time, peak memory and predict time against N (issue 15).

The standard benchmark's 50/50 test half (1742 frames) is the fixed test set. Training
frames: the benchmark's training half in a fixed random order, then the frames
3483.. of the same seed's larger data set (a smaller data set is a prefix of a larger
one, so these are new frames of the same distribution). Every fit runs in a fresh child
process (``spawn``) that loads only its training arrays, so its time and peak resident
memory (``ru_maxrss``) are the fit's alone.

Printed:

1. The learning curve of the default ``ConfigurationEstimator()`` (cascade, PCA level and
   context weights cross-validated on the training frames, partitioned cubic RBF) for
   348 .. 30 000 training frames: overall / per-segment median error, distal geodesic,
   tip error in % of length, fit wall and CPU time, peak RSS above the loaded data, and
   the time to predict one stereo frame's three segments.
2. Candidates for fitting many frames, side by side at the same N: the partitioned RBF at
   two cell sizes, a global RBF (memory ~ N^2, run while it fits), SciPy's local RBF
   (``neighbors=``), and library regressors (``KNeighborsRegressor``, ``Nystroem`` +
   ``Ridge``) on the cascade's own input features of the distal model.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_learning_curve.py`` (renders and
describes 32 000 frames on first use, about 20-40 min on two cores; cached afterwards).
``--sizes``, ``--skip-candidates``, ``--json PATH`` (write the curve for chapter 08).
The machine may be shared: wall times are noisy, CPU times less so.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from snakelab import metrics  # noqa: E402
from snakelab.estimation import ConfigurationEstimator  # noqa: E402
from snakelab.experiments import STANDARD_BENCHMARK, benchmark_dataset, benchmark_features  # noqa: E402
from snakelab.experiments.beyond import FIXED_CASCADE, standard_split  # noqa: E402
from snakelab.features import dataset_geometry  # noqa: E402
from snakelab.robot import Robot  # noqa: E402

SIZES = (348, 871, 1741, 3482, 6964, 13928, 30000)
N_TOTAL = 32000


def load(n_total: int):
    ds = benchmark_dataset(n_total, progress=True)
    H = benchmark_features(ds, progress=True)
    G = dataset_geometry(ds, progress=True)
    return ds, H, ds.targets, G


def _child(path: str, params: dict, queue) -> None:
    """Fit on the training arrays of ``path``, predict its test arrays; report cost."""
    data = np.load(path)
    H, E, G = data["H"], data["E"], data["G"]
    Ht, Et, Gt = data["H_test"], data["E_test"], data["G_test"]
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    est = ConfigurationEstimator(**params)
    t, c = time.perf_counter(), time.process_time()
    est.fit(H, E, geometry=G)
    fit_s, fit_cpu = time.perf_counter() - t, time.process_time() - c
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    P = est.predict(Ht, geometry=Gt)
    t = time.perf_counter()
    for i in range(200):  # one stereo frame at a time, as the pipeline predicts
        est.predict(Ht[i:i + 1], geometry=Gt[i:i + 1])
    one = (time.perf_counter() - t) / 200
    s = metrics.error_summary(P, Et, Robot())
    queue.put({"n_train": int(H.shape[0]), "median_error_deg": s["overall"],
               "per_segment_median_error_deg": s["per_segment"],
               "per_segment_geodesic_error_deg": s["per_segment_geodesic"],
               "tip_error_pct_of_length": s["tip_error_pct_of_length"], "fit_s": fit_s, "fit_cpu_s": fit_cpu,
               "peak_mib": peak - base, "peak_rss_mib": peak, "predict_frame_ms": 1e3 * one,
               "best_params": getattr(est, "best_params_", None)})


def run_child(H, E, G, train, test, params, tmpdir):
    path = os.path.join(tmpdir, f"bench-curve-{os.getpid()}-{len(train)}.npz")
    np.savez(path, H=H[train], E=E[train], G=G[train], H_test=H[test], E_test=E[test], G_test=G[test])
    try:
        ctx = mp.get_context("spawn")
        queue = ctx.Queue()
        proc = ctx.Process(target=_child, args=(path, params, queue))
        proc.start()
        proc.join()
        if proc.exitcode != 0:
            return {"n_train": int(len(train)), "error": f"child exited with {proc.exitcode}"}
        return queue.get()
    finally:
        os.unlink(path)


def fmt(r: dict) -> str:
    if "error" in r:
        return f"{r['n_train']:6d}  {r['error']}"
    seg = " ".join(f"{v:5.2f}" for v in r["per_segment_median_error_deg"])
    return (f"{r['n_train']:6d}  {r['median_error_deg']:6.3f} | {seg} | distal geo "
            f"{r['per_segment_geodesic_error_deg'][-1]:5.2f} | tip {r['tip_error_pct_of_length']:5.2f} % | "
            f"fit {r['fit_s']:6.1f} s (cpu {r['fit_cpu_s']:6.1f}) | peak +{r['peak_mib']:6.0f} MiB | "
            f"predict {r['predict_frame_ms']:5.2f} ms/frame")


def library_candidates(H, E, G, train, test, n: int) -> None:
    """The distal model's regression on its own input features, by library regressors."""
    from scipy.spatial.transform import Rotation
    from sklearn.kernel_approximation import Nystroem
    from sklearn.linear_model import Ridge
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.pipeline import make_pipeline

    from snakelab.estimation import angles_to_rotations
    from snakelab.geometry import junction_features

    est = ConfigurationEstimator(**FIXED_CASCADE).fit(H[train[:n]], E[train[:n]], geometry=G[train[:n]])
    model = est.models_[1]
    J_tr = junction_features(G[train[:n]], est.base_)
    J_te = junction_features(G[test], est.base_)
    R_tr, R_te = angles_to_rotations(E[train[:n]]), angles_to_rotations(E[test])

    def rows(Hs, R, J):
        X = np.concatenate([model.features(Hs[:, k], R[:, k - 1], J[:, k]) for k in (1, 2)])
        Y = np.concatenate([(np.swapaxes(R[:, k - 1], 1, 2) @ R[:, k]).reshape(-1, 9) for k in (1, 2)])
        return X, Y

    X, Y = rows(H[train[:n]], R_tr, J_tr)
    Xt, Yt = rows(H[test], R_te, J_te)
    ok, okt = np.isfinite(X).all(1), np.isfinite(Xt).all(1)
    scale = np.std(X[ok, 0])
    candidates = {
        "partitioned cubic RBF (the cascade's own)": None,
        "KNeighborsRegressor(10, distance)": KNeighborsRegressor(10, weights="distance"),
        "Nystroem(rbf, 2000) + Ridge": make_pipeline(Nystroem(gamma=0.5 / scale**2, n_components=2000,
                                                              random_state=0), Ridge(alpha=1e-6)),
    }
    print(f"\n== 2b. library regressors on the distal model's features ({int(ok.sum())} samples, "
          f"{X.shape[1]} features), relative rotation of segments 2-3 with the TRUE parent ==")
    for name, reg in candidates.items():
        t, c = time.perf_counter(), time.process_time()
        if reg is None:
            pred = model.rbf_(Xt[okt])
            fit = float("nan")
        else:
            reg.fit(X[ok], Y[ok])
            fit = time.process_time() - c
            pred = reg.predict(Xt[okt])
        wall = time.perf_counter() - t
        est_rot = Rotation.from_matrix(pred.reshape(-1, 3, 3))   # the nearest rotation of each
        err = np.degrees(np.median((est_rot.inv() * Rotation.from_matrix(Yt[okt].reshape(-1, 3, 3))).magnitude()))
        print(f"{name:<44} median geodesic {err:6.3f} deg | fit cpu {fit:6.1f} s | fit+predict wall {wall:6.1f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--skip-candidates", action="store_true")
    ap.add_argument("--candidate-n", type=int, default=13928)
    ap.add_argument("--json", default=None, help="write the learning curve here (chapter 08 reads it)")
    ap.add_argument("--tmpdir", default=os.environ.get("TMPDIR", "/tmp"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    need = max(args.sizes + [args.candidate_n]) - STANDARD_BENCHMARK["n_frames"] // 2 + STANDARD_BENCHMARK["n_frames"]
    ds, H, E, G = load(max(N_TOTAL, need))
    train, test = standard_split(STANDARD_BENCHMARK["n_frames"], STANDARD_BENCHMARK["seed"])
    pool = np.concatenate([np.random.default_rng(0).permutation(train),
                           np.arange(STANDARD_BENCHMARK["n_frames"], len(ds))])
    print(f"data: {len(ds)} frames (standard benchmark = the first {STANDARD_BENCHMARK['n_frames']}), test set "
          f"{len(test)} frames; loaded in {time.perf_counter() - t0:.0f} s; cpu count {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine)")
    print("\n== 1. learning curve of ConfigurationEstimator() (fresh child process per fit) ==")
    print("     N  overall | per segment 1 2 3 | distal geodesic | tip | fit | peak RSS above data | predict")
    curve = []
    for n in args.sizes:
        r = run_child(H, E, G, np.sort(pool[:n]), test, {}, args.tmpdir)
        curve.append(r)
        print(fmt(r), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"points": curve, "n_test": int(len(test)), "load_average": os.getloadavg()[0],
                       "cpu_count": os.cpu_count(),
                       "command": "OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_learning_curve.py "
                                  + " ".join(argv if argv is not None else sys.argv[1:])}, fh, indent=1)
        print(f"learning curve written to {args.json}")
    if not args.skip_candidates:
        n = args.candidate_n
        tr = np.sort(pool[:n])
        print(f"\n== 2. candidates at {n} training frames, fixed hyperparameters {dict(FIXED_CASCADE)} "
              "(no cross-validation: the fit alone) ==")
        cands = {
            "partitioned RBF, cells 500 / local 1000 (default)": {**FIXED_CASCADE},
            "partitioned RBF, cells 1000 / local 2000": {**FIXED_CASCADE, "cell_size": 1000, "local_size": 2000},
        }
        for name, params in cands.items():
            print(f"{name:<52}", fmt(run_child(H, E, G, tr, test, params, args.tmpdir)), flush=True)
        for m in (1741, 3482, 6964):
            name = f"global RBF (cell_size=None) at {m}"
            print(f"{name:<52}", fmt(run_child(H, E, G, np.sort(pool[:m]), test,
                                                {**FIXED_CASCADE, "cell_size": None}, args.tmpdir)), flush=True)
        name = "SciPy local RBF neighbors=200 at 3482"
        print(f"{name:<52}", fmt(run_child(H, E, G, np.sort(pool[:3482]), test,
                                            {**FIXED_CASCADE, "cell_size": None, "neighbors": 200},
                                            args.tmpdir)), flush=True)
        library_candidates(H, E, G, pool, test, n)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.1f}; "
          f"python {sys.version.split()[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
