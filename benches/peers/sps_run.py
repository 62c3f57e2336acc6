#!/usr/bin/env python3
"""SPlisHSPlasH (pysplishsplash 2.19.0) on the common case: a column 1 m wide and 2 m high at
the left of a 4 m box, 2D (sim2D), DFSPH, particle radius R (default 0.01 m).

    LD_PRELOAD=/lib/x86_64-linux-gnu/libGLdispatch.so.0 OMP_NUM_THREADS=N \
        python sps_run.py --tf 0.5 --radius 0.01 --out DIR

Writes DIR/scene.json (the scene, built here) and DIR/result.json: wall time of run() (the
simulation, scene loading included), steps (time-step callbacks), fluid particles, and the
front (as isph-r's surge-front sensor takes it: front.py) at t = 0 and at the end, measured
from the box's left wall (x = -2 in the scene's frame), and its history: the front every 0.01 s of simulated time
(the first step on which t has passed each multiple), for the error over the whole run.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import pysplishsplash as sph

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from front import front as bed_front  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--tf", type=float, required=True)
p.add_argument("--radius", type=float, default=0.01)
p.add_argument("--out", required=True)
p.add_argument("--cache", help="SPlisHSPlasH's output directory, where it caches the boundary "
               "volume map (default: --out); share it between runs at one radius")
a = p.parse_args()
out = os.path.abspath(a.out)
os.makedirs(out, exist_ok=True)
# the wheel installs SPlisHSPlasH's data next to the venv's executables
models = os.path.join(sys.prefix, "bin", "data", "models", "UnitBox.obj")
r = a.radius
scene = {
    "Configuration": {
        "pause": False, "sim2D": True, "particleRadius": r, "simulationMethod": 4,
        "gravitation": [0, -9.81, 0], "cflMethod": 1, "cflFactor": 1,
        "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 2, "stopAt": a.tf,
        "enablePartioExport": False, "enableVTKExport": False, "enableRigidBodyExport": False,
        "enableStateExport": False,
        "DFSPH": {"minIterations": 2, "maxIterations": 100, "maxError": 0.1,
                  "maxIterationsV": 100, "maxErrorV": 0.1, "enableDivergenceSolver": True},
    },
    "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1,
                   "Standard viscosity": {"viscosity": 0.01}}],
    "RigidBodies": [{
        # the 4 m box: x in [-2, 2], y in [0, 4]
        "geometryFile": models, "translation": [0, 2.0, 0], "rotationAxis": [1, 0, 0],
        "rotationAngle": 0, "scale": [4, 4, 1], "isDynamic": False, "isWall": True,
        "mapInvert": True, "mapThickness": 0.0, "mapResolution": [40, 40, 20]}],
    # the column: 1 m wide, 2 m high, against the left wall
    "FluidBlocks": [{"denseMode": 0, "start": [-2.0, 0.0, -1], "end": [-1.0, 2.0, 1],
                     "translation": [0.0, 0.0, 0.0], "scale": [1, 1, 1]}],
}
scene_file = os.path.join(out, "scene.json")
with open(scene_file, "w") as f:
    json.dump(scene, f, indent=1)

base = sph.Exec.SimulatorBase()
# the boundary volume map is cached in CACHE/Cache: a later run at the same radius reuses it
cache = os.path.abspath(a.cache or out)
os.makedirs(cache, exist_ok=True)
base.init(useGui=False, outputDir=cache, sceneFile=scene_file)
base.setValueFloat(base.STOP_AT, a.tf)
state = {"steps": 0, "front0": None, "front": None, "t": 0.0, "first": None, "last": None,
         "overhead": 0.0, "history": [], "next": 0.01}


def front():
    """The front as isph-r's sensor takes it (front.py), from the box's left wall; the bed
    is at y = 0."""
    sim = sph.Simulation.getCurrent()
    fm = sim.getFluidModel(0)
    NFLUID[0] = fm.numActiveParticles()
    xy = np.array([fm.getPosition(i)[:2] for i in range(NFLUID[0])])
    return bed_front(xy[:, 0], xy[:, 1], 2 * r, 0.0) + 2.0


NFLUID = [0]


def on_step():
    now = time.perf_counter()
    if state["first"] is None:
        state["first"] = now
    state["steps"] += 1
    t = sph.TimeManager.getCurrent().getTime()
    state["t"] = t
    # the front is read (a Python loop over the particles) only after the first step and
    # near the end; that time is taken out of the stepping time below
    if state["front0"] is None:
        state["front0"] = front()  # after the first step: the column has not moved yet
    if t >= a.tf - 0.006:
        state["front"] = front()
    if t >= state["next"] - 1e-9:
        state["history"].append([t, front()])
        state["next"] += 0.01
    state["last"] = time.perf_counter()
    state["overhead"] += state["last"] - now


base.setTimeStepCB(on_step)
t0 = time.perf_counter()
base.run()
wall_total = time.perf_counter() - t0
# stepping time: first to last callback, scaled by steps/(steps - 1) for the first step,
# less the time spent reading the front
n = state["steps"]
wall = (state["last"] - state["first"] - state["overhead"]) * n / max(n - 1, 1)
res = {"solver": "SPlisHSPlasH 2.19.0 DFSPH", "tf": a.tf, "t_end": state["t"], "radius": r,
       "spacing": 2 * r, "fluid": NFLUID[0], "boundary": "volume map (Bender et al. 2019)",
       "steps": n, "wall": wall, "wall_with_setup": wall_total, "front0": state["front0"],
       "front": state["front"], "threads": os.environ.get("OMP_NUM_THREADS"),
       "history": state["history"]}
with open(os.path.join(out, "result.json"), "w") as f:
    json.dump(res, f, indent=1)
print(json.dumps(res), flush=True)
# the module crashes on interpreter teardown after run(); the results are written
os._exit(0)
