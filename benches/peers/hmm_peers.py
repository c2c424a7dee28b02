"""Peer of Baum-Welch on the valve task (`cargo bench -p taskc-runtime --bench hsmm --
baum_welch`), timed on one core of this machine.

    pip install numpy hmmlearn
    python3 benches/peers/hmm_peers.py [ITERATIONS]

Fits hmmlearn's `GaussianHMM(n_components=7, covariance_type="full")` to the valve task's
training data (data/baxter_valve/demo_1..4.csv: 4 x 200 points of the 14 values and rates
the task learns, in the world frame: hmmlearn has no task parameters, so it does half of
taskc's work, which observes every point from two frames) for exactly ITERATIONS iterations
(`tol` below any change; default 21, the Baum-Welch iterations `taskc train
tasks/valve.task` runs). Prints the median of 7 fits and the time per iteration, with the
initialisation (hmmlearn's k-means) timed apart.
"""

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
from hmmlearn.hmm import GaussianHMM  # noqa: E402

COLUMNS = ["x", "y", "z", "qw", "qx", "qy", "qz", "dx", "dy", "dz", "dqw", "dqx", "dqy", "dqz"]
ROOT = pathlib.Path(__file__).resolve().parents[2]


def valve_training():
    demos = []
    for number in range(1, 5):
        path = ROOT / "data" / "baxter_valve" / f"demo_{number}.csv"
        with open(path) as f:
            header = f.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        demos.append(table[:, [header.index(c) for c in COLUMNS]])
    return np.concatenate(demos), [len(d) for d in demos]


def fit(data, lengths, iterations):
    model = GaussianHMM(
        n_components=7, covariance_type="full", n_iter=iterations, tol=-np.inf,
        min_covar=1e-4, random_state=1, init_params="stmc", params="stmc",
    )
    started = time.perf_counter()
    model.fit(data, lengths)
    return time.perf_counter() - started, model


def init_only(data, lengths):
    """The fit's fixed cost: hmmlearn's initialisation and one iteration."""
    return fit(data, lengths, 1)[0]


def main():
    iterations = int(sys.argv[1]) if len(sys.argv) > 1 else 21
    data, lengths = valve_training()
    warnings.simplefilter("ignore")
    fits = sorted(fit(data, lengths, iterations)[0] for _ in range(7))
    ones = sorted(init_only(data, lengths) for _ in range(7))
    total, one = fits[3], ones[3]
    per_iteration = (total - one) / (iterations - 1)
    print(
        f"hmmlearn GaussianHMM full, K = 7, N = {len(data)}, D = {data.shape[1]}, "
        f"{iterations} iterations: {total * 1e3:.1f} ms (median of 7); "
        f"{per_iteration * 1e3:.2f} ms per iteration beyond the first"
    )


if __name__ == "__main__":
    main()
