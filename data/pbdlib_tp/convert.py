"""Converts PbDlib-matlab's demos/data/Data01.mat (the standard TP-GMM example: 4
demonstrations of 200 points, time and a 2-D position, with 2 affine task frames each) into
taskc demonstration files. Needs scipy; run from this folder with the .mat file's path."""
import sys

import scipy.io

source = scipy.io.loadmat(sys.argv[1], squeeze_me=True, struct_as_record=False)
for number, demo in enumerate(source["s"], start=1):
    header = ["t", "x", "y"]
    frames = []
    for name, frame in zip(["start", "goal"], demo.p):
        header += [f"{name}.b.1", f"{name}.b.2"]
        header += [f"{name}.A.{r}.{c}" for r in (1, 2) for c in (1, 2)]
        frames += list(frame.b) + list(frame.A.flatten())
    with open(f"demo_{number}.csv", "w") as out:
        out.write(",".join(header) + "\n")
        for column in demo.Data.T:
            out.write(",".join(repr(float(v)) for v in list(column) + frames) + "\n")
