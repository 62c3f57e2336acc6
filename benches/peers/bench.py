#!/usr/bin/env python3
"""Peers side by side (issue 8, part 2): isph-r, PySPH (sisph, wcsph) and SPlisHSPlasH (DFSPH)
on one case - a column 1 m wide and 2 m high at the left of a 4 m tank - to t = 0.5 s and
t = 1.0 s, at matching resolutions, one and two threads. `benches/peers/run.sh` sets up the
virtual environments and calls this; it can be rerun (a run whose result.json exists is kept).

    python3 benches/peers/bench.py [--dx 0.04,0.02] [--tf 0.5,1.0] [--threads 1,2]
        [--solvers isph,sisph,wcsph,sps] [--report-only]

Results: benches/results/peers_runs/<run>/result.json (gitignored) and the table
benches/results/peers.md.

Front: Z = 1 + (x(t) - x(0))/a with a = 1 m, x the largest x of a fluid particle (PySPH,
SPlisHSPlasH) or isph-r's surge_front sensor (the largest x of a connected fluid particle
near the bed plus dx/2; x(0) = a); measuring the advance keeps each code's convention for
where a particle's edge is out of it. Martin & Moyce (1952) n^2 = 2 (tests/data, Table 2):
Z against T = t sqrt(2g/a), linearly interpolated at T(t); their table ends at T = 3.33
(t = 0.75 s, where the front reaches the far wall of this tank), so at t = 1.0 s there is no
reference value and the error column is empty.
"""
import csv
import glob
import json
import math
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RUNS = os.path.join(ROOT, "benches", "results", "peers_runs")
BIN = os.path.join(ROOT, "target", "release", "isph-r")
PY_PYSPH = os.path.join(HERE, ".venv", "bin", "python")
PY_SPS = os.path.join(HERE, ".venv-sps", "bin", "python")
GL = "/lib/x86_64-linux-gnu/libGLdispatch.so.0"
A = 1.0


def opt(name, default):
    if name in sys.argv:
        return sys.argv[sys.argv.index(name) + 1].split(",")
    return default


def mm_front(t):
    rows = [r for r in open(os.path.join(ROOT, "tests", "data", "martin_moyce_1952_n2_2_front.csv"))
            if not r.startswith("#")]
    pts = [(float(r["T"]), float(r["Z"])) for r in csv.DictReader(rows)]
    T = t * math.sqrt(2 * 9.81 / A)
    for (t0, z0), (t1, z1) in zip(pts, pts[1:]):
        if t0 <= T <= t1:
            return z0 + (T - t0) * (z1 - z0) / (t1 - t0)
    return None


def run_isph(dx, tf, threads, out):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    cmd = [BIN, "run", os.path.join(HERE, "column_1x2.toml"), "--out", out, "--quiet",
           "--set", f"particles.spacing={dx}", "--set", f"time.end={tf}"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall_all = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    sm = json.load(open(os.path.join(out, "summary.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "sensors.csv"))))
    res = {"solver": "isph-r (ISPH_R)", "tf": tf, "t_end": sm["simulated_time"], "dx": dx,
           "threads": str(threads), "fluid": sm["particles"]["fluid"],
           "boundary": sm["particles"]["total"] - sm["particles"]["fluid"],
           "steps": sm["steps"], "wall": sm["wall_time"], "wall_with_setup": wall_all,
           "front0": A, "front": float(rows[-1]["front"])}
    json.dump(res, open(os.path.join(out, "result.json"), "w"), indent=1)


def run_pysph(scheme, dx, tf, threads, out):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_WAIT_POLICY="PASSIVE")
    cmd = [PY_PYSPH, os.path.join(HERE, "pysph_run.py"), "--scheme", scheme, "--tf", str(tf),
           "--dx", str(dx), "--out", out] + (["--openmp"] if threads > 1 else [])
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(r.stdout[-2000:] + r.stderr[-2000:])


def run_sps(dx, tf, threads, out):
    # OMP_WAIT_POLICY=PASSIVE: on a machine shared with other work, spinning OpenMP threads
    # made SPlisHSPlasH's two-thread runs 50-70x slower than one thread
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), LD_PRELOAD=GL,
               OMP_WAIT_POLICY="PASSIVE")
    cmd = [PY_SPS, os.path.join(HERE, "sps_run.py"), "--tf", str(tf), "--radius", str(dx / 2),
           "--out", out, "--cache", os.path.join(RUNS, f"sps_cache_r{dx / 2:g}")]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    with open(os.path.join(out, "stdout.txt"), "w") as f:
        f.write(r.stdout[-20000:] + "\n--- stderr ---\n" + r.stderr[-20000:])
    if r.returncode != 0:
        raise RuntimeError(r.stdout[-2000:] + r.stderr[-2000:])


def main():
    dxs = [float(v) for v in opt("--dx", ["0.04", "0.02"])]
    tfs = [float(v) for v in opt("--tf", ["0.5", "1.0"])]
    threads = [int(v) for v in opt("--threads", ["1", "2"])]
    solvers = opt("--solvers", ["isph", "sisph", "wcsph", "sps"])
    if "--report-only" not in sys.argv:
        for dx in dxs:
            for tf in tfs:
                for th in threads:
                    for s in solvers:
                        out = os.path.join(RUNS, f"{s}_dx{dx}_tf{tf}_t{th}")
                        if os.path.exists(os.path.join(out, "result.json")):
                            continue
                        os.makedirs(out, exist_ok=True)
                        print(f"{time.strftime('%H:%M:%S')} {s} dx {dx} tf {tf} threads {th}",
                              flush=True)
                        try:
                            if s == "isph":
                                run_isph(dx, tf, th, out)
                            elif s in ("sisph", "wcsph"):
                                run_pysph(s, dx, tf, th, out)
                            elif s == "sps":
                                run_sps(dx, tf, th, out)
                        except Exception as e:  # noqa: BLE001 - reported in the table
                            open(os.path.join(out, "failed.txt"), "w").write(str(e))
                            print("  failed:", str(e)[-500:], flush=True)
    report()


def report():
    rows = []
    if os.path.isdir(RUNS):
        for d in sorted(os.listdir(RUNS)):
            if d.startswith("sps_cache") or d.endswith("_spin"):
                continue
            f = os.path.join(RUNS, d, "result.json")
            if os.path.exists(f):
                r = json.load(open(f))
                # PySPH's steps: the last "iteration N" its log reports
                logs = glob.glob(os.path.join(RUNS, d, "out", "*.log"))
                its = re.findall(r"iteration\s+([0-9]+)", "".join(open(x).read() for x in logs))
                if its:
                    r["steps"] = int(its[-1])
                rows.append(r)
            elif os.path.exists(os.path.join(RUNS, d, "failed.txt")):
                rows.append({"failed": d})
    order = {"isph-r": 0, "PySPH 1.0b2 sisph": 1, "PySPH 1.0b2 wcsph": 2, "SPlisHSPlasH": 3}

    def key(r):
        s = r.get("solver", "~")
        return (r.get("tf", 9), r.get("dx", r.get("spacing", 9)),
                min((v for k, v in order.items() if s.startswith(k)), default=9),
                r.get("threads", ""))

    lines = ["# Peers side by side", "",
             "Generated by `benches/peers/bench.py` (`bash benches/peers/run.sh`). Common case: "
             "column 1 m wide, 2 m high, at the left of a 4 m tank (Martin & Moyce n² = 2, "
             "a = 1 m). Wall time: the time loop only (isph-r: `summary.json`; PySPH: its log's "
             "\"Run took\"; SPlisHSPlasH: first to last time-step callback); \"with set-up\": "
             "the whole process (PySPH: code generation and compilation when not cached; "
             "SPlisHSPlasH: the boundary volume map). Z = 1 + (x(t) − x(0))/a; Martin & Moyce "
             "interpolated at T = t√(2g/a); their data end at T = 3.33 (t = 0.75 s).", "",
             "| t_end s | solver | threads | spacing m | particles fluid / boundary | steps | "
             "wall s | wall with set-up s | sim s per wall s | front Z | Martin & Moyce Z | "
             "\\|ΔZ\\| |", "|" + "---|" * 12]
    for r in sorted([r for r in rows if "failed" not in r], key=key):
        dx = r.get("dx", r.get("spacing"))
        z = 1 + (r["front"] - r["front0"]) / A if r.get("front") is not None else None
        zm = mm_front(r["tf"])
        err = abs(z - zm) if (z is not None and zm is not None) else None
        f = lambda v, d=3: "—" if v is None else f"{v:.{d}f}"  # noqa: E731
        lines.append(f"| {r['tf']} | {r['solver']} | {r['threads']} | {dx} | {r['fluid']} / "
                     f"{r['boundary']} | {r['steps']} | {f(r['wall'], 1)} | "
                     f"{f(r['wall_with_setup'], 1)} | {f(r['tf'] / r['wall'] if r['wall'] else None, 3)} | "
                     f"{f(z)} | {f(zm)} | {f(err)} |")
    for r in rows:
        if "failed" in r:
            lines.append(f"\nFailed: `{r['failed']}` (see its failed.txt)")
    os.makedirs(os.path.dirname(RUNS), exist_ok=True)
    open(os.path.join(ROOT, "benches", "results", "peers.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))
    plot([r for r in rows if "failed" not in r])


def plot(rows):
    """Front error at t = 0.5 s against wall time, log-log, one marker per solver."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not importable: no plot (run with benches/peers/.venv-sps/bin/python)")
        return
    zm = mm_front(0.5)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    # one colour and marker per solver; filled: one thread, open: two, joined by a thin line
    # at each spacing, which is labelled once, on the side of the points its solver keeps
    # free (the peers' points lie close together at 0.04 m)
    marks = {"isph-r": ("o", "C0", (6, 4)), "PySPH 1.0b2 sisph": ("s", "C1", (6, 4)),
             "PySPH 1.0b2 wcsph": ("^", "C2", (6, 4)), "SPlisHSPlasH": ("D", "C3", (-30, -12))}
    for name, (m, colour, offset) in marks.items():
        by_dx = {}
        for th, fill in (("1", "full"), ("2", "none")):
            pts = [(r["wall"], abs(1 + (r["front"] - r["front0"]) / A - zm),
                    r.get("dx", r.get("spacing"))) for r in rows
                   if r["solver"].startswith(name) and r["tf"] == 0.5 and r["threads"] == th
                   and r.get("wall") and r.get("front") is not None]
            if not pts:
                continue
            pts.sort()
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], m, color=colour,
                      fillstyle=fill, label=f"{name}, {th} thread{'s' if th == '2' else ''}")
            for x, y, dx in pts:
                by_dx.setdefault(dx, []).append((x, y))
        for dx, xy in by_dx.items():
            if len(xy) > 1:
                ax.loglog([p[0] for p in xy], [p[1] for p in xy], "-", color=colour,
                          linewidth=0.6, alpha=0.6)
            ax.annotate(f"{dx:g} m", xy[0], fontsize=7, color=colour,
                        textcoords="offset points", xytext=offset)
    ax.set_xlabel("wall time to t = 0.5 s, s (time loop)")
    ax.set_ylabel("|Z − Z_Martin&Moyce| at t = 0.5 s")
    ax.set_title("column 1 m × 2 m: front error against wall time", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(ROOT, "benches", "results", "peers.png"), dpi=110)


if __name__ == "__main__":
    main()
