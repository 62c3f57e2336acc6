"""Save the FMU state, run on, restore it, run the same steps again (FMPy's FMU2Slave /
FMU3Slave getFMUState / setFMUState).

usage: fmu_state.py FMU INPUT_CSV T_SAVE T_END  → JSON on stdout: the outputs (as float.hex,
so that equality means bit-identical) at every communication point of the first and of the
second run from T_SAVE to T_END, the outputs at T_SAVE, and the FMU's time after restoring.
The communication points are the rows of INPUT_CSV (time, piston_position,
piston_velocity); the inputs are set from the row at each point.
"""

import json
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

path, input_csv, t_save, t_end = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
md = read_model_description(path)
v2 = md.fmiVersion == "2.0"
vr = {v.name: v.valueReference for v in md.modelVariables}
outputs = [v.name for v in md.modelVariables if v.causality == "output"]
signal = np.genfromtxt(input_csv, delimiter=",", names=True)
cls = FMU2Slave if v2 else FMU3Slave
fmu = cls(guid=md.guid, unzipDirectory=extract(path),
          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="tank")
fmu.instantiate()
if v2:
    fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
get = fmu.getReal if v2 else fmu.getFloat64
set_ = fmu.setReal if v2 else fmu.setFloat64
inputs = [vr["piston_position"], vr["piston_velocity"]]
out_refs = [vr[n] for n in outputs]


def run(k0, t_stop):
    """Steps from row k0 while the row's time is before t_stop; returns the rows' outputs and
    the next row."""
    rows = []
    k = k0
    while signal["time"][k] < t_stop - 1e-9:
        t, h = signal["time"][k], signal["time"][k + 1] - signal["time"][k]
        set_(inputs, [signal["piston_position"][k], signal["piston_velocity"][k]])
        fmu.doStep(t, h)
        rows.append([float(x).hex() for x in get(out_refs)])
        k += 1
    return rows, k


_, k_save = run(0, t_save)
at_save = [float(x).hex() for x in get(out_refs)]
state = fmu.getFMUState()
first, _ = run(k_save, t_end)
fmu.setFMUState(state)
restored_time = get([vr["simulated_time"]])[0]
restored = [float(x).hex() for x in get(out_refs)]
second, _ = run(k_save, t_end)
fmu.freeFMUState(state)
fmu.terminate()
fmu.freeInstance()
print(json.dumps({"outputs": outputs, "at_save": at_save, "restored": restored,
                  "restored_time": restored_time, "first": first, "second": second}))
