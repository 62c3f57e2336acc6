"""Calls an FMU out of order and with bad arguments, through FMPy's FMU2Slave / FMU3Slave and,
for null pointers, the raw C functions.

usage: fmu_misuse.py FMU  → JSON on stdout: one record per attempt with the status the FMU
returned (None when the call succeeded with status OK), and the messages it logged meanwhile.
The script only reports; the Rust test (tests/fmu.rs) decides what is right. That it gets to
the end at all shows the host process survived every call.
"""

import ctypes
import json
import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

path = sys.argv[1]
md = read_model_description(path)
version = md.fmiVersion
vr = {v.name: v.valueReference for v in md.modelVariables}
unzipped = extract(path)
log = []


def logger2(env, name, status, category, message):
    log.append(message.decode())


def logger3(env, status, category, message):
    log.append(message.decode())


def make():
    kw = dict(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="tank",
    )
    if version == "2.0":
        fmu = FMU2Slave(**kw)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger2)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
        fmu.instantiate(callbacks=cb)
        fmu._keep = cb
    else:
        fmu = FMU3Slave(**kw)
        fmu.instantiate(logMessage=logger3)
    return fmu


records = []


def attempt(name, f):
    del log[:]
    status = None
    try:
        f()
    except FMICallException as e:
        status = e.status
    records.append({"case": name, "status": status, "messages": list(log)})


def init(fmu):
    if version == "2.0":
        fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def get(fmu, names):
    return fmu.getReal([vr[n] for n in names]) if version == "2.0" else fmu.getFloat64([vr[n] for n in names])


def set_(fmu, names, values):
    refs = [vr[n] if isinstance(n, str) else n for n in names]
    return fmu.setReal(refs, values) if version == "2.0" else fmu.setFloat64(refs, values)


def raw(name):
    """The C function itself (a handle without FMPy's argument types, to pass null pointers)."""
    f = getattr(ctypes.CDLL(fmu.dll._name), name)
    f.restype = ctypes.c_int
    return f


sensor = [v.name for v in md.modelVariables if v.causality == "output" and v.name != "simulated_time"][0]
fmu = make()
attempt("doStep before initialization", lambda: fmu.doStep(0.0, 0.01))
attempt("exitInitializationMode before enterInitializationMode", fmu.exitInitializationMode)
init(fmu)
attempt("enterInitializationMode in step mode", fmu.enterInitializationMode)
attempt("get with a bad value reference", lambda: get(fmu, []) or (fmu.getReal([999]) if version == "2.0" else fmu.getFloat64([999])))
attempt("set an output", lambda: set_(fmu, [sensor], [1.0]))
attempt("set the time", lambda: set_(fmu, ["time"], [1.0]))
attempt("set the fixed parameter in step mode", lambda: set_(fmu, ["particle_spacing"], [0.05]))
attempt("doStep at a wrong communication point", lambda: fmu.doStep(0.5, 0.01))
attempt("doStep with a zero step", lambda: fmu.doStep(0.0, 0.0))
attempt("doStep with a NaN step", lambda: fmu.doStep(0.0, math.nan))
attempt("set piston_position", lambda: set_(fmu, ["piston_position"], [0.001]))
attempt("set piston_position to NaN", lambda: set_(fmu, ["piston_position"], [math.nan]))
attempt("set piston_velocity to infinity", lambda: set_(fmu, ["piston_velocity"], [math.inf]))
# all or nothing: a NaN among good values sets none of them
attempt("set position and NaN velocity together", lambda: set_(fmu, ["piston_position", "piston_velocity"], [0.002, math.nan]))
after_nan = get(fmu, ["piston_position", "piston_velocity"])
fn = "fmi2GetReal" if version == "2.0" else "fmi3GetFloat64"
comp = ctypes.c_void_p(fmu.component)
args = (comp, None, ctypes.c_size_t(1), None) + (() if version == "2.0" else (ctypes.c_size_t(1),))


def raw_attempt(name, f):
    del log[:]
    status = f()
    records.append({"case": name, "status": status, "messages": list(log)})


raw_attempt("get into a null array", lambda: raw(fn)(*args))
raw_attempt("a null instance", lambda: raw("fmi2DoStep" if version == "2.0" else "fmi3Terminate")(
    *((None, ctypes.c_double(0.0), ctypes.c_double(0.01), ctypes.c_int(1)) if version == "2.0" else (None,))
))
raw_attempt("a function the FMU does not provide",
            lambda: raw("fmi2GetDirectionalDerivative" if version == "2.0" else "fmi3EnterEventMode")(comp))
# the instance still works after all the refusals: two good steps
attempt("good step 1", lambda: fmu.doStep(0.0, 0.01))
attempt("good step 2", lambda: fmu.doStep(0.01, 0.01))
good = get(fmu, ["simulated_time", sensor])
fmu.terminate()
attempt("doStep after terminate", lambda: fmu.doStep(0.02, 0.01))
fmu.freeInstance()

# the refused NaN left the simulation untouched: the same steps on a fresh instance, without
# the refused calls, give the same outputs
fresh = make()
init(fresh)
set_(fresh, ["piston_position"], [0.001])
fresh.doStep(0.0, 0.01)
fresh.doStep(0.01, 0.01)
fresh_out = get(fresh, ["simulated_time", sensor])
fresh.terminate()
fresh.freeInstance()

# a communication step a twentieth of the tank's largest step: the first DoStep says so in a
# warning and succeeds; it says it once
short = make()
init(short)
h = float(md.defaultExperiment.stepSize) / 20
attempt("doStep with h a twentieth of the tank's step", lambda: short.doStep(0.0, h))
attempt("the next such doStep", lambda: short.doStep(h, h))
short.terminate()
short.freeInstance()

bad_guid = {"status": None}
try:
    other = FMU2Slave if version == "2.0" else FMU3Slave
    o = other(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped,
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="wrong")
    del log[:]
    if version == "2.0":
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger2)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
        o.instantiate(callbacks=cb)
    else:
        o.instantiate(logMessage=logger3)
    bad_guid["instantiated"] = True
except Exception as e:
    bad_guid = {"instantiated": False, "error": str(e), "messages": list(log)}

print(json.dumps({
    "version": version,
    "records": records,
    "after_nan": after_nan,
    "good_steps": good,
    "fresh_steps": fresh_out,
    "bad_guid": bad_guid,
}, allow_nan=True))
