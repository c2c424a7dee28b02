//! The resource caps: the largest task, data and model taskc accepts. Each keeps a typo or a
//! hostile file from asking for gigabytes or hours; each is far above the paper's tasks. The
//! compiler checks a task file against them before anything is allocated, and the runtime
//! checks the plans and files it is handed against the same numbers, so that a plan built
//! by hand meets the same bounds as one compiled from a task file.

/// The most Gaussians (states) a model may have.
pub const MAX_COMPONENTS: usize = 1000;
/// The most EM or Baum-Welch iterations.
pub const MAX_ITERATIONS: usize = 100_000;
/// The most steps of a duration, a horizon or a demonstration.
pub const MAX_STEPS: usize = 100_000;
/// The longest duration any model may consider, in steps: a task file may not write more
/// (E0209), training never defaults to more, and a model file with more is refused.
pub const MAX_D_MAX: usize = MAX_STEPS;
/// Seeds are kept exactly representable in the JSON of plans and models.
pub const MAX_SEED: u64 = (1 << 53) - 1;
/// The most frames a task may have. Training and reproduction cost grows with the number
/// of frames (a product of P Gaussians per component and step); the paper's tasks have two.
pub const MAX_FRAMES: usize = 64;
/// The largest condition number an affine frame's `A` may have: beyond it `A^-1 (x - b)`
/// keeps fewer than four significant digits of a datapoint.
pub const MAX_CONDITION: f64 = 1e12;
/// The largest `Rn` block.
pub const MAX_BLOCK_DIM: usize = 256;
/// Largest dimension D of a datapoint: the covariance matrices are D x D per component and
/// frame.
pub const MAX_DIM: usize = 1024;
/// The most memory training may be estimated to need (see [`training_bytes`]): 2 GiB, a
/// quarter of a small workstation, and far above any task of the paper (the valve needs
/// under 1 MiB, the whole-body dance about 30 MiB).
pub const MAX_TRAINING_BYTES: u64 = 2 << 30;
/// The most work a plan may take, counted as `K x d_max x horizon`: each planned step adds
/// every state's new segments over its `d_max` remaining durations. Out of the cache one
/// such unit costs 3 to 5 ns (measured with `plan_from_emissions` at K = 50 to 1000 and
/// d_max = 1000 to 100,000 on the 2-core build machine), so the cap keeps planning under
/// about a second; the bundled tasks (K = 7, d_max <= 200, horizon 200: 280,000) are 700
/// times below it.
pub const MAX_PLANNING_WORK: u64 = 200_000_000;
/// The most values a plan may hold: the forward variable's `K x d_max` masses and duration
/// probabilities (and the duration table it is built from), `3 K d_max` in all, plus the
/// plan's `K x horizon` occupancies. `2^24` values are 128 MiB of `f64`, so that planning
/// stays within a few hundred MB whatever the horizon; the bundled tasks need about 6,000.
pub const MAX_PLANNING_VALUES: u64 = 1 << 24;
/// The largest task file.
pub const MAX_TASK_FILE_BYTES: u64 = 1 << 20;
/// Demonstration files larger than this are refused before they are read.
pub const MAX_DEMO_FILE_BYTES: u64 = 256 << 20;
/// The largest model file read: far above any model taskc writes within its caps on K and
/// D, and a bound on what a wrong path can make it load.
pub const MAX_MODEL_FILE_BYTES: u64 = 1 << 30;

/// An estimate of the memory one training run takes, in bytes: the datapoints seen from
/// every frame (P x N x D, twice: the data and its centred copy), the responsibilities and
/// the HMM's forward, backward and posterior variables (about six K x N), and each
/// component's covariance with its factor, inverse and update in every frame (four
/// P x K x D^2). Saturating, so that an absurd task gives a huge estimate, not an overflow.
pub fn training_bytes(frames: usize, k: usize, points: usize, dim: usize) -> u64 {
    let (p, k, n, d) = (frames as u64, k as u64, points as u64, dim as u64);
    let data = p.saturating_mul(n).saturating_mul(d).saturating_mul(2);
    let states = k.saturating_mul(n).saturating_mul(6);
    let covariances = p
        .saturating_mul(k)
        .saturating_mul(d.saturating_mul(d))
        .saturating_mul(4);
    data.saturating_add(states)
        .saturating_add(covariances)
        .saturating_mul(8)
}

/// The largest `model.spread`: a million times the demonstrations' scatter makes a frame
/// vanish from every product it disagrees in, and more only loses digits.
pub const MAX_SPREAD: f64 = 1e6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_counts_every_term_and_saturates() {
        // P = 2, K = 7, N = 1000, D = 14: 2*1000*14*2 + 7*1000*6 + 2*7*196*4 values.
        let values = 56_000 + 42_000 + 10_976;
        assert_eq!(training_bytes(2, 7, 1000, 14), values * 8);
        assert_eq!(training_bytes(usize::MAX, usize::MAX, 1, 1), u64::MAX);
    }
}
