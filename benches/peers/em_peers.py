"""Peers of the EM benchmarks in runtime/benches/gmm.rs, timed on one core of this machine.

    pip install numpy scikit-learn
    python3 benches/peers/em_peers.py

Prints the time of one EM iteration for

- the valve size (P = 2 frames, N = 800, D = 14, K = 7), alpha = 1, in plain NumPy: the
  E-step of Eq. 12 over both frames, the M-step with one sweep of the row-by-row update of
  B = H^-1 per frame (Eqs. 5-9, a fresh inverse for every row's cofactors);
- the whole-body size (N = 500, D = 94, K = 75) with full covariances in scikit-learn
  (its own E- and M-step) and semi-tied (alpha = 1) in the same plain NumPy as above.

The data are random with the benchmarks' shapes: the work of an iteration depends on the
sizes, not on the values. The figures are the peers the README's benchmark table compares
against; rerun this where the Rust benchmarks run, since the machines differ between runs.
"""

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402


def log_sum_exp(values, axis):
    top = values.max(axis=axis, keepdims=True)
    return (top + np.log(np.exp(values - top).sum(axis=axis, keepdims=True))).squeeze(axis)


class SemiTied:
    """A TP-GMM whose frame-j covariances are H_j diag_ij H_j^T, kept as B_j = H_j^-1."""

    def __init__(self, data, components, rng):
        frames, points, dim = data.shape
        self.priors = np.full(components, 1.0 / components)
        picks = rng.choice(points, components, replace=False)
        self.means = data[:, picks, :].copy()
        self.b = np.tile(0.1 * np.eye(dim), (frames, 1, 1))
        self.diagonals = np.ones((frames, components, dim))

    def iteration(self, data, reg):
        gamma = self.e_step(data)
        self.m_step(data, gamma, reg)

    def e_step(self, data):
        frames, points, dim = data.shape
        components = len(self.priors)
        log_joint = np.tile(np.log(self.priors)[:, None], (1, points))
        for j in range(frames):
            log_det_b = np.linalg.slogdet(self.b[j])[1]
            for i in range(components):
                rotated = (data[j] - self.means[j, i]) @ self.b[j].T
                quadratic = (rotated**2 / self.diagonals[j, i]).sum(axis=1)
                log_det = np.log(self.diagonals[j, i]).sum() - 2.0 * log_det_b
                log_joint[i] -= 0.5 * (quadratic + log_det + dim * np.log(2.0 * np.pi))
        return np.exp(log_joint - log_sum_exp(log_joint, 0))

    def m_step(self, data, gamma, reg):
        frames, points, dim = data.shape
        support = gamma.sum(axis=1)
        self.priors = support / points
        for j in range(frames):
            self.means[j] = gamma @ data[j] / support[:, None]
            samples = np.empty((len(support), dim, dim))
            for i in range(len(support)):
                centred = data[j] - self.means[j, i]
                samples[i] = (gamma[i][:, None] * centred).T @ centred / support[i]
                samples[i] += reg * np.eye(dim)
            self.sweep(j, samples, support)

    def sweep(self, j, samples, support):
        b = self.b[j]
        dim = b.shape[0]
        diagonals = np.empty((len(support), dim))
        for d in range(dim):
            diagonals[:, d] = np.einsum("e,ief,f->i", b[d], samples, b[d])
            g = np.einsum("i,ief->ef", support / diagonals[:, d], samples)
            cofactors = np.linalg.det(b) * np.linalg.inv(b)[:, d]
            direction = cofactors @ np.linalg.inv(g)
            b[d] = direction * np.sqrt(support.sum() / (direction @ cofactors))
        self.diagonals[j] = np.einsum("de,ief,df->id", b, samples, b)


def time_per_call(call, seconds=2.0):
    call()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        call()
        calls += 1
    return (time.perf_counter() - start) / calls


def semi_tied(frames, points, dim, components, rng):
    data = rng.standard_normal((frames, points, dim))
    model = SemiTied(data, components, rng)
    return time_per_call(lambda: model.iteration(data, 1e-4))


def scikit_full(points, dim, components, rng):
    from sklearn.mixture import GaussianMixture

    data = rng.standard_normal((points, dim))
    # One iteration of fitting only sets the parameters up; it is not meant to converge.
    warnings.simplefilter("ignore")
    mixture = GaussianMixture(components, covariance_type="full", max_iter=1, random_state=0)
    mixture.fit(data)

    def iteration():
        _, log_resp = mixture._e_step(data)
        mixture._m_step(data, log_resp)

    return time_per_call(iteration)


def main():
    rng = np.random.default_rng(7)
    print(f"valve size, alpha = 1, NumPy:        {semi_tied(2, 800, 14, 7, rng) * 1e3:8.2f} ms")
    print(f"whole-body size, full, scikit-learn: {scikit_full(500, 94, 75, rng) * 1e3:8.2f} ms")
    print(f"whole-body size, alpha = 1, NumPy:   {semi_tied(1, 500, 94, 75, rng) * 1e3:8.2f} ms")


if __name__ == "__main__":
    main()
