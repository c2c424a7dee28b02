"""Train the valve task from Python, reproduce a held-out demonstration, adapt the model to
frames given as arrays, and read its semi-tied factors (the README's example)."""

import pathlib

import numpy as np

import taskc

root = pathlib.Path(__file__).resolve().parents[2]
task = taskc.Task.load(root / "tasks" / "valve.task")
model = task.train()
print(model)
trajectory = model.reproduce(demo=2)
print(f"reproduced {len(trajectory)} steps; states {sorted(set(trajectory.states.tolist()))}")
print("columns", trajectory.columns[:4], "...; final position", np.round(trajectory.array[-1, 1:4], 3))
means, covariances = model.adapt(
    {"valve_start": (np.zeros(3), [1, 0, 0, 0]), "valve_goal": (np.array([0.3, 0, 0]), [1, 0, 0, 0])}
)
H, diagonals = model.semi_tied("valve_start")
assert np.allclose(H @ np.diag(diagonals[0]) @ H.T, model.covariances("valve_start")[0])
print("adapted means", means.shape, "covariances", covariances.shape)
train, test = model.score([1, 2, 3, 4]), model.score([5, 6, 7, 8])
print(f"log-likelihood per datapoint: {train:.2f} on the training demonstrations, {test:.2f} on the test ones")
