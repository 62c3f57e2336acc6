"""Runs an FMU with FMPy's simulate_fmu, the piston driven by a signal from a CSV file.

usage: fmu_simulate.py FMU INPUT_CSV STOP_TIME STEP OUT_CSV

INPUT_CSV has the columns time, piston_position[, piston_velocity]; OUT_CSV gets time and
every output, in full precision (repr of the floats).
"""

import sys

import numpy as np
from fmpy import simulate_fmu

fmu, input_csv, stop, step, out = sys.argv[1:6]
signal = np.genfromtxt(input_csv, delimiter=",", names=True)
result = simulate_fmu(
    fmu,
    stop_time=float(stop),
    step_size=float(step),
    output_interval=float(step),
    input=signal,
    validate=True,
)
with open(out, "w") as f:
    names = result.dtype.names
    f.write(",".join(names) + "\n")
    for row in result:
        f.write(",".join(repr(float(v)) for v in row) + "\n")
