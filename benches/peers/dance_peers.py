"""Peer of `cargo bench --bench dance` ("train alpha 0"), timed on one core of this machine.

    pip install numpy scikit-learn
    python3 benches/peers/dance_peers.py [ITERATIONS]

Fits scikit-learn's `GaussianMixture(75, covariance_type="full")` to the bundled whole-body
take that tasks/dance.task learns from (data/dance/subject_1_take_1.csv: N = 500, D = 94:
time and 31 joints x 3), for exactly ITERATIONS EM iterations (`tol=0`; default 5, the
count taskc's full-covariance training of the task takes, which the bench prints), started
like taskc's k-bins: the means of 75 equal time slices, equal weights. `reg_covar` is the
task's `cov_reg`. Prints the median of 7 fits.
"""

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
from sklearn.exceptions import ConvergenceWarning  # noqa: E402
from sklearn.mixture import GaussianMixture  # noqa: E402

COMPONENTS = 75
COV_REG = 1e-5


def main():
    iterations = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    root = pathlib.Path(__file__).resolve().parents[2]
    data = np.loadtxt(root / "data/dance/subject_1_take_1.csv", delimiter=",", skiprows=1)
    slices = np.array_split(np.arange(len(data)), COMPONENTS)
    means = np.stack([data[s].mean(axis=0) for s in slices])
    times = []
    for _ in range(7):
        mixture = GaussianMixture(
            COMPONENTS,
            covariance_type="full",
            max_iter=iterations,
            tol=0.0,
            reg_covar=COV_REG,
            means_init=means,
            weights_init=np.full(COMPONENTS, 1.0 / COMPONENTS),
        )
        started = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            mixture.fit(data)
        times.append(time.perf_counter() - started)
    print(
        f"scikit-learn GaussianMixture full, K = {COMPONENTS}, N = {len(data)}, D = {data.shape[1]}, "
        f"{mixture.n_iter_} iterations: {np.median(times) * 1e3:.1f} ms (median of 7)"
    )


if __name__ == "__main__":
    main()
