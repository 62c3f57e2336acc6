#!/usr/bin/env python3
"""Peers side by side (issue 8, part 2): isph-r, PySPH (sisph, wcsph) and SPlisHSPlasH (DFSPH)
on one case - a column 1 m wide and 2 m high at the left of a 4 m tank - to t = 0.5 s and
t = 1.0 s, at matching resolutions, one and two threads. `benches/peers/run.sh` sets up the
virtual environments and calls this; it can be rerun (a run whose result.json exists is kept).

    python3 benches/peers/bench.py [--dx 0.1,0.05,0.04,0.02] [--tf 0.5,1.0] [--threads 1,2]
        [--solvers isph,isph04,sisph,wcsph,sps] [--table peers] [--wcsph-fine]
        [--omp-wait passive|active] [--report-only]

PySPH's WCSPH is left out below 0.04 m unless --wcsph-fine (its step falls to 5e-5 s).
The peers' OpenMP threads wait passively by default (OMP_WAIT_POLICY=PASSIVE: on a machine
shared with other work spinning threads ran 6-70x slower); `--omp-wait active` runs the
peers' multi-thread runs again with spinning threads, in run directories of their own
(`..._active`, threads "2 active" in the table), and leaves isph-r out.

Solvers: isph (isph-r at its default time-step factor, CFL 0.2), isph04 (isph-r at
CFL 0.4, its largest ladder rung: the ladders' errors are the same or smaller there), sisph and
wcsph (PySPH), sps (SPlisHSPlasH DFSPH at the scene's cflFactor 1).

Results: benches/results/peers_runs/<run>/result.json (gitignored) and the table
benches/results/<table>.md with its plot <table>.png (`--table`, default peers), made from
the runs of the solvers and spacings asked for.

Front: Z = 1 + (x(t) - x(0))/a with a = 1 m, x the largest x of a connected fluid particle
near the bed: isph-r's surge_front sensor (plus dx/2; x(0) = a), and the same rule applied to
the peers' particles (front.py); measuring the advance keeps each code's convention for
where a particle's edge is out of it. Martin & Moyce (1952) n^2 = 2 (tests/data, Table 2):
Z against T = t sqrt(2g/a), linearly interpolated at T(t); their table ends at T = 3.33
(t = 0.75 s, where the front reaches the far wall of this tank), so at t = 1.0 s there is no
reference value and the error column is empty.
"""
import csv
import functools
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


@functools.lru_cache(maxsize=None)
def mm_points():
    rows = [r for r in open(os.path.join(ROOT, "tests", "data", "martin_moyce_1952_n2_2_front.csv"))
            if not r.startswith("#")]
    return tuple((float(r["T"]), float(r["Z"])) for r in csv.DictReader(rows))


SHIFTS = (0.0, 0.05, 0.1, 0.15, 0.2)


def history_error(r):
    """The front's error over the whole run, as the ladder takes it for the square dam break
    (benches/ladder.py): max |Z_sim(T - s) - Z_MM(T)| over Martin & Moyce's points with
    s < T <= T_end (T_end = t_end sqrt(2g/a), their data end at T = 3.33), Z_sim linearly
    interpolated in the run's front history (Z = 1 at t = 0), minimised over the time shift s
    in SHIFTS (the gate opening). Returns (shifted error, its s, unshifted error), or None
    without a history."""
    hist = r.get("history")
    if not hist:
        return None
    k = math.sqrt(2 * 9.81 / A)
    sim = [(0.0, 1.0)] + [(t * k, 1 + (x - r["front0"]) / A) for t, x in hist]
    t_end = sim[-1][0]

    def at(T):
        for (t0, z0), (t1, z1) in zip(sim, sim[1:]):
            if t0 <= T <= t1:
                return z0 if t1 == t0 else z0 + (T - t0) * (z1 - z0) / (t1 - t0)
        return None

    def err(s):
        return max(abs(at(T - s) - z) for T, z in mm_points() if s < T <= t_end)

    best, s = min((err(s), s) for s in SHIFTS)
    return best, s, err(0.0)


def fmt(v, d=3):
    return "—" if v is None else f"{v:.{d}f}"


def front_z(r):
    """Z at the end of run r, or None without a front."""
    return 1 + (r["front"] - r["front0"]) / A if r.get("front") is not None else None


def end_error(r):
    """|Z - Z_MM| at the end of run r (None past Martin & Moyce's data or without a front)."""
    z, zm = front_z(r), mm_front(r["tf"])
    return abs(z - zm) if (z is not None and zm is not None) else None


def mm_front(t):
    pts = mm_points()
    T = t * math.sqrt(2 * 9.81 / A)
    for (t0, z0), (t1, z1) in zip(pts, pts[1:]):
        if t0 <= T <= t1:
            return z0 + (T - t0) * (z1 - z0) / (t1 - t0)
    return None


def run_isph(dx, tf, threads, out, cfl=None):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    cmd = [BIN, "run", os.path.join(HERE, "column_1x2.toml"), "--out", out, "--quiet",
           "--set", f"particles.spacing={dx}", "--set", f"time.end={tf}"]
    if cfl is not None:
        cmd += ["--set", f"time.cfl={cfl}"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall_all = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    sm = json.load(open(os.path.join(out, "summary.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "sensors.csv"))))
    label = "isph-r (ISPH_R)" + ("" if cfl is None else f", CFL {cfl}")
    res = {"solver": label, "tf": tf, "t_end": sm["simulated_time"], "dx": dx,
           "threads": str(threads), "fluid": sm["particles"]["fluid"],
           "boundary": sm["particles"]["total"] - sm["particles"]["fluid"],
           "steps": sm["steps"], "wall": sm["wall_time"], "wall_with_setup": wall_all,
           "front0": A, "front": float(rows[-1]["front"]),
           "history": [[float(r["time"]), float(r["front"])] for r in rows]}
    json.dump(res, open(os.path.join(out, "result.json"), "w"), indent=1)


def run_pysph(scheme, dx, tf, threads, out, wait="passive"):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_WAIT_POLICY=wait.upper())

    def cmd(into, extra=()):
        return [PY_PYSPH, os.path.join(HERE, "pysph_run.py"), "--scheme", scheme, "--tf",
                str(tf), "--dx", str(dx), "--out", into, *extra] + \
            (["--openmp"] if threads > 1 else [])

    r = subprocess.run(cmd(out), env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(r.stdout[-2000:] + r.stderr[-2000:])
    # the front's history from a second run with an output about every 0.01 s, so that
    # writing the outputs is not in the timed run's wall time
    res = json.load(open(os.path.join(out, "result.json")))
    if not res.get("dt") or not math.isfinite(res["dt"]):
        return
    hist_out = os.path.join(out, "history_run")
    pfreq = max(1, round(0.01 / res["dt"]))
    r = subprocess.run(cmd(hist_out, ("--pfreq", str(pfreq))), env=env, capture_output=True,
                       text=True)
    if r.returncode == 0:
        res["history"] = json.load(open(os.path.join(hist_out, "result.json")))["history"]
        json.dump(res, open(os.path.join(out, "result.json"), "w"), indent=1)


def run_sps(dx, tf, threads, out, wait="passive"):
    # `wait` is OMP_WAIT_POLICY: passive by default, since on a machine shared with other
    # work spinning OpenMP threads made SPlisHSPlasH's two-thread runs 50-70x slower than one
    # thread; on a quiet machine spinning ones were faster (README, Peers side by side)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), LD_PRELOAD=GL,
               OMP_WAIT_POLICY=wait.upper())
    cmd = [PY_SPS, os.path.join(HERE, "sps_run.py"), "--tf", str(tf), "--radius", str(dx / 2),
           "--out", out, "--cache", os.path.join(RUNS, f"sps_cache_r{dx / 2:g}")]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    with open(os.path.join(out, "stdout.txt"), "w") as f:
        f.write(r.stdout[-20000:] + "\n--- stderr ---\n" + r.stderr[-20000:])
    if r.returncode != 0:
        raise RuntimeError(r.stdout[-2000:] + r.stderr[-2000:])


def main():
    dxs = [float(v) for v in opt("--dx", ["0.1", "0.05", "0.04", "0.02"])]
    tfs = [float(v) for v in opt("--tf", ["0.5", "1.0"])]
    threads = [int(v) for v in opt("--threads", ["1", "2"])]
    solvers = opt("--solvers", ["isph", "isph04", "sisph", "wcsph", "sps"])
    wait = opt("--omp-wait", ["passive"])[0]
    if wait not in ("passive", "active"):
        sys.exit(f"--omp-wait {wait}: expected passive or active")
    if "--report-only" not in sys.argv:
        for dx in dxs:
            for tf in tfs:
                for th in threads:
                    for s in solvers:
                        if s == "wcsph" and dx < 0.04 and "--wcsph-fine" not in sys.argv:
                            # about 9 640 steps to 0.5 s at 0.02 m: it did not finish in
                            # 13.8 minutes on one thread (README, Peers side by side)
                            continue
                        if wait == "active" and (th == 1 or s.startswith("isph")):
                            continue  # only the peers' multi-thread runs wait actively
                        suffix = "_active" if wait == "active" else ""
                        out = os.path.join(RUNS, f"{s}_dx{dx}_tf{tf}_t{th}{suffix}")
                        if os.path.exists(os.path.join(out, "result.json")):
                            continue
                        os.makedirs(out, exist_ok=True)
                        print(f"{time.strftime('%H:%M:%S')} {s} dx {dx} tf {tf} threads {th}",
                              flush=True)
                        try:
                            if s == "isph":
                                run_isph(dx, tf, th, out)
                            elif s == "isph04":
                                run_isph(dx, tf, th, out, cfl=0.4)
                            elif s in ("sisph", "wcsph"):
                                run_pysph(s, dx, tf, th, out, wait)
                            elif s == "sps":
                                run_sps(dx, tf, th, out, wait)
                            if suffix:
                                f = os.path.join(out, "result.json")
                                res = json.load(open(f))
                                res["threads"] = f"{th} active"
                                json.dump(res, open(f, "w"), indent=1)
                        except Exception as e:  # noqa: BLE001 - reported in the table
                            open(os.path.join(out, "failed.txt"), "w").write(str(e))
                            print("  failed:", str(e)[-500:], flush=True)
    report(opt("--table", ["peers"])[0], solvers, dxs)


def report(table, solvers, dxs):
    rows = []
    if os.path.isdir(RUNS):
        for d in sorted(os.listdir(RUNS)):
            if d.startswith("sps_cache") or d.endswith("_spin"):
                continue
            m = re.match(r"(\w+?)_dx([0-9.]+)_tf", d)
            if not m or m.group(1) not in solvers or float(m.group(2)) not in dxs:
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
    if not rows:
        # a fresh clone has no runs: keep the committed table rather than write an empty one
        print(f"no runs in {RUNS} for these solvers and spacings: {table}.md left as it is")
        return
    order = {"isph-r (ISPH_R)": 0, "isph-r (ISPH_R), CFL 0.4": 1, "PySPH 1.0b2 sisph": 2,
             "PySPH 1.0b2 wcsph": 3, "SPlisHSPlasH": 4}

    def key(r):
        return (r.get("tf", 9), -r.get("dx", r.get("spacing", 9)),
                order.get(family(r.get("solver", "~"), order), 9), r.get("threads", ""))

    lines = ["# Peers side by side", "",
             "Generated by `benches/peers/bench.py` (`bash benches/peers/run.sh`). Common case: "
             "column 1 m wide, 2 m high, at the left of a 4 m tank (Martin & Moyce n² = 2, "
             "a = 1 m). Wall time: the time loop only (isph-r: `summary.json`; PySPH: its log's "
             "\"Run took\"; SPlisHSPlasH: first to last time-step callback); \"with set-up\": "
             "the whole process (PySPH: code generation and compilation when not cached; "
             "SPlisHSPlasH: the boundary volume map). Z = 1 + (x(t) − x(0))/a; Martin & Moyce "
             "interpolated at T = t√(2g/a); their data end at T = 3.33 (t = 0.75 s). Over the "
             "run: the largest |ΔZ| at Martin & Moyce's points up to t_end (up to T = 3.33 in "
             "the 1.0 s runs), unshifted and after the best time shift s ≤ 0.2 in T (the gate "
             "opening), as the ladder takes the square dam break's front (runs with a front "
             "history only: isph-r's sensors.csv, SPlisHSPlasH's front every 0.01 s, PySPH's "
             "outputs about every 0.01 s from a second, untimed run). Every code's front is "
             "taken as isph-r's surge-front sensor takes it (front.py): the furthest fluid "
             "particle in the bed band with two fluid neighbours within 1.5 dx.", "",
             "| t_end s | solver | threads | spacing m | particles fluid / boundary | steps | "
             "wall s | wall with set-up s | sim s per wall s | front Z | Martin & Moyce Z | "
             "\\|ΔZ\\| | over the run: max \\|ΔZ\\| unshifted | shifted (s) |",
             "|" + "---|" * 14]
    for r in sorted([r for r in rows if "failed" not in r], key=key):
        dx = r.get("dx", r.get("spacing"))
        f = fmt
        z, zm, err = front_z(r), mm_front(r["tf"]), end_error(r)
        lines.append(f"| {r['tf']} | {r['solver']} | {r['threads']} | {dx} | {r['fluid']} / "
                     f"{r['boundary']} | {r['steps']} | {f(r['wall'], 2)} | "
                     f"{f(r['wall_with_setup'], 1)} | {f(r['tf'] / r['wall'] if r['wall'] else None, 3)} | "
                     f"{f(z)} | {f(zm)} | {f(err)} | {hist_cells(r)} |")
    for r in rows:
        if "failed" in r:
            lines.append(f"\nFailed: `{r['failed']}` (see its failed.txt)")
    lines += summary([r for r in rows if "failed" not in r], order)
    os.makedirs(os.path.dirname(RUNS), exist_ok=True)
    open(os.path.join(ROOT, "benches", "results", f"{table}.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))
    plot([r for r in rows if "failed" not in r], table)


def summary(rows, order):
    """One line per solver and spacing: wall time on one and two threads and the front's
    errors (at t = 0.5 s; over the 1.0 s run, unshifted and shifted, from its one-thread run)."""
    f = fmt
    runs = {}
    for r in rows:
        runs[(family(r["solver"], order), r.get("dx", r.get("spacing")), r["tf"],
              r["threads"])] = r
    keys = sorted({(k[0], k[1]) for k in runs}, key=lambda k: (order.get(k[0], 9), -k[1]))
    out = ["", "## By solver and spacing", "",
           "| solver | spacing m | fluid particles | wall to 0.5 s, 1 / 2 threads, s | "
           "\\|ΔZ\\| at 0.5 s | wall to 1.0 s, 1 / 2 threads, s | over the 1.0 s run: max "
           "\\|ΔZ\\| unshifted | shifted (s) |", "|" + "---|" * 8]
    for name, dx in keys:
        half = [runs.get((name, dx, 0.5, th)) for th in ("1", "2")]
        full = [runs.get((name, dx, 1.0, th)) for th in ("1", "2")]
        any_run = next(r for r in half + full if r)
        def walls(rs, tf):
            cell = " / ".join(f(r["wall"], 2) if r else "—" for r in rs)
            act = runs.get((name, dx, tf, "2 active"))
            return cell + (f" (2 active: {act['wall']:.2f})" if act else "")
        h0 = half[0] or half[1]
        err = end_error(h0) if h0 else None
        f1 = full[0] or full[1]
        hcells = hist_cells(f1) if f1 else "— | —"
        out.append(f"| {name} | {dx} | {any_run['fluid']} | {walls(half, 0.5)} | {f(err)} | "
                   f"{walls(full, 1.0)} | {hcells} |")
    return out


def hist_cells(r):
    h = history_error(r)
    if h is None:
        return "— | —"
    best, s, e0 = h
    return f"{e0:.3f} | {best:.3f} ({s:g})"


def family(solver, names):
    """The longest of `names` that `solver` starts with (\"isph-r (ISPH_R), CFL 0.4\" is not
    \"isph-r (ISPH_R)\"), or None."""
    return max((n for n in names if solver.startswith(n)), key=len, default=None)


def plot(rows, table):
    """Front error against wall time, log-log, one marker per solver: at t = 0.5 s (left) and
    over the 1.0 s run after the best time shift (right, where the runs have a history)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not importable: no plot (run with benches/peers/.venv-sps/bin/python)")
        return
    def over_run(r):
        h = history_error(r)
        return h[0] if h else None

    panels = [(0.5, end_error, "wall time to t = 0.5 s, s (time loop)", "|Z − Z_M&M| at t = 0.5 s",
               "at t = 0.5 s")]
    if any(r["tf"] == 1.0 and over_run(r) is not None for r in rows):
        panels.append((1.0, over_run, "wall time to t = 1.0 s, s (time loop)",
                       "max |Z − Z_M&M| over T ≤ 3.33, best shift",
                       "over the run to the far wall (shifted)"))
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 4.5), squeeze=False)
    # one colour and marker per solver; filled: one thread, open: two, joined by a thin line
    # at each spacing, which is labelled once
    marks = {"isph-r (ISPH_R)": ("o", "C0", (6, 4)),
             "isph-r (ISPH_R), CFL 0.4": ("v", "C4", (6, -10)),
             "PySPH 1.0b2 sisph": ("s", "C1", (6, 4)),
             "PySPH 1.0b2 wcsph": ("^", "C2", (6, 4)), "SPlisHSPlasH": ("D", "C3", (-30, -12))}
    for ax, (tf, error, xlabel, ylabel, title) in zip(axes[0], panels):
        for name, (m, colour, offset) in marks.items():
            by_dx = {}
            for th, fill in (("1", "full"), ("2", "none")):
                pts = [(r["wall"], error(r), r.get("dx", r.get("spacing"))) for r in rows
                       if family(r["solver"], marks) == name and r["tf"] == tf
                       and r["threads"] == th and r.get("wall") and error(r) is not None]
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
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"column 1 m × 2 m: front error {title}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    # one legend for both panels, below them, so that it covers no point
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(os.path.join(ROOT, "benches", "results", f"{table}.png"), dpi=110)


if __name__ == "__main__":
    main()
