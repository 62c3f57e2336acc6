#!/usr/bin/env python3
"""PySPH (pysph 1.0b2) on the common case: its own example `dam_break_2d` is the column 1 m
wide and 2 m high at the left of a 4 m x 4 m container, exactly the common case.

    OMP_NUM_THREADS=N python pysph_run.py --scheme sisph|wcsph --tf 0.5 --dx 0.02 \
        [--openmp] [--pfreq N] --out DIR

Runs `pysph run dam_break_2d --scheme S --tf T --pfreq 100000 --dx DX -d DIR/out` and writes
DIR/result.json: wall time of the run as PySPH's log reports it ("Run took", the time loop
only: no compilation, no set-up), the subprocess's whole wall time, steps (the last
"iteration N" of the log), particles (fluid, boundary) and the front (as isph-r's
surge-front sensor takes it: front.py) in the first and last output files. With `--pfreq N`
(an output every N steps, default 100000: none between the first and the last) it also writes
the front's history, one point per output file; bench.py times a run without outputs and
takes the history from a second run with them, so that writing them is not in the time.
"""
import argparse
import glob
import json
import math
import os
import re
import subprocess
import sys
import time

p = argparse.ArgumentParser()
p.add_argument("--scheme", required=True)
p.add_argument("--tf", type=float, required=True)
p.add_argument("--dx", type=float, required=True)
p.add_argument("--openmp", action="store_true")
p.add_argument("--pfreq", type=int, default=100000)
p.add_argument("--out", required=True)
a = p.parse_args()
out = os.path.abspath(a.out)
os.makedirs(out, exist_ok=True)
run_dir = os.path.join(out, "out")
pysph = os.path.join(os.path.dirname(sys.executable), "pysph")
cmd = [pysph, "run", "dam_break_2d", "--scheme", a.scheme, "--tf", str(a.tf), "--pfreq",
       str(a.pfreq), "--dx", str(a.dx), "-d", run_dir]
if a.openmp:
    cmd.append("--openmp")
t0 = time.perf_counter()
r = subprocess.run(cmd, capture_output=True, text=True)
wall_all = time.perf_counter() - t0
with open(os.path.join(out, "stdout.txt"), "w") as f:
    f.write(r.stdout + "\n--- stderr ---\n" + r.stderr)
if r.returncode != 0:
    print(r.stdout[-3000:], r.stderr[-3000:])
    sys.exit(r.returncode)
text = r.stdout
for log in glob.glob(os.path.join(run_dir, "*.log")):
    with open(log) as f:
        text += f.read()
took = re.findall(r"Run took:\s*([0-9.eE+-]+)\s*sec", text)
dts = re.findall(r"dt\s*=\s*([0-9.eE+-]+)", text)
dt = float(dts[-1]) if dts else math.nan
# the solver logs "Writing output at time T, iteration N" at each output, the last at the end
its = re.findall(r"iteration\s+([0-9]+)", text)

from pysph.solver.utils import get_files, load  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from front import front as bed_front  # noqa: E402

files = get_files(run_dir)
first, last = load(files[0]), load(files[-1])
fl0, fl1 = first["arrays"]["fluid"], last["arrays"]["fluid"]
# the bed: half a spacing below the lowest fluid particle at t = 0
bed = float(fl0.get("y").min()) - a.dx / 2


def front(fl):
    return bed_front(fl.get("x"), fl.get("y"), a.dx, bed)


res = {"solver": f"PySPH 1.0b2 {a.scheme}", "tf": a.tf, "t_end": last["solver_data"]["t"],
       "dx": a.dx, "openmp": a.openmp, "threads": os.environ.get("OMP_NUM_THREADS"),
       "fluid": int(fl0.get_number_of_particles()),
       "boundary": int(first["arrays"]["boundary"].get_number_of_particles()),
       "dt": dt, "steps": int(its[-1]) if its else None,
       "wall": float(took[-1]) if took else None, "wall_with_setup": wall_all,
       "front0": front(fl0), "front": front(fl1)}
if a.pfreq < 100000:
    hist = []
    for f in files[1:]:
        d = load(f)
        hist.append([float(d["solver_data"]["t"]), front(d["arrays"]["fluid"])])
    res["history"] = hist
with open(os.path.join(out, "result.json"), "w") as f:
    json.dump(res, f, indent=1)
print(json.dumps(res))
