"""The Python package against the same calls timed in Rust, on the valve task.

    pip install ./python            # a release build
    python3 python/benches/bench.py

Times `model.reproduce(demo=5)` (the product of Gaussians, the HSMM plan and the LQT over
the demonstration's 200 steps, then the arrays handed to NumPy) and `task.train()` (mixture
EM, Baum-Welch and durations at alpha = 1) from Python, call by call, and the same
`skill::reproduce` and `skill::train` calls timed inside Rust in the same process
(`_time_reproduce`, `_time_train`), in alternating blocks so that both see the machine in
the same state: this 2-core machine's speed drifts by half between minutes, more than the
difference measured. Prints the medians and their ratios. Targets: reproduce within 1.2x of
Rust plus 50 us of conversion; train within 1.1x. Criterion's numbers for the same calls
(`cargo bench --bench eval -- "valve, (train|reproduce)"`) are printed beside when present.
"""

import json
import pathlib
import statistics
import time

import taskc

ROOT = pathlib.Path(__file__).resolve().parents[2]
VALVE = ROOT / "tasks" / "valve.task"
CRITERION = ROOT / "target" / "criterion" / "eval"


def timed(call, repeats):
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return times


def alternating(python_call, rust_times, rounds, block):
    """Medians of `rounds` alternating blocks of `block` calls from Python and in Rust."""
    python_call()
    rust_times(1)
    from_python, in_rust = [], []
    for _ in range(rounds):
        in_rust += rust_times(block)
        from_python += timed(python_call, block)
    return statistics.median(from_python), statistics.median(in_rust)


def criterion(name):
    path = CRITERION / name / "new" / "estimates.json"
    if not path.exists():
        return ""
    return f"; criterion {json.loads(path.read_text())['median']['point_estimate'] * 1e-6:.3f} ms"


def main():
    task = taskc.Task.load(VALVE)
    model = task.train()
    python, rust = alternating(
        lambda: model.reproduce(demo=5), lambda n: model._native._time_reproduce(5, n), 20, 25
    )
    met = python <= 1.2 * rust + 50e-6
    print(f"reproduce demo 5: Python {python * 1e6:.0f} us, Rust {rust * 1e6:.0f} us: "
          f"{python / rust:.3f}x, {1e6 * (python - rust):+.0f} us "
          f"(target <= 1.2x + 50 us: {'met' if met else 'NOT met'}){criterion('valve, reproduce demo 5')}")
    python, rust = alternating(
        lambda: task.train(alpha=1.0), lambda n: task._native._time_train(1.0, n), 8, 4
    )
    met = python <= 1.1 * rust
    print(f"train alpha 1: Python {python * 1e3:.2f} ms, Rust {rust * 1e3:.2f} ms: "
          f"{python / rust:.3f}x (target <= 1.1x: {'met' if met else 'NOT met'}){criterion('valve, train alpha 1')}")


if __name__ == "__main__":
    main()
