#!/usr/bin/env python3
"""Accuracy ladders (issue 8, part 1): what accuracy costs in wall time.

Drives the release binary (`target/release/isph-r run CASE --set ...`) over particle
spacings (each half the last) and time-step factors (`time.cfl`), keeps every run's
`summary.json` and `sensors.csv` under `benches/results/ladder_runs/` (gitignored), and
tabulates particles, steps, wall time, particle-steps/s and the error of each run.

    python3 benches/ladder.py run [--only CASE] [--budget SECONDS] [--again]  # runs what is missing
    python3 benches/ladder.py report                                  # table + plot
    python3 benches/ladder.py tolerance                               # solver tolerance axis
    python3 benches/ladder.py gamma [--big] [--report]                # density term against CFL

`tolerance` runs one rung of each case (a/40, H/40, d/20, CFL 0.2) at BiCGSTAB relative
tolerances 1e-8 (the default) to 1e-5, every run afresh, and writes
`benches/results/tolerance.md`: iterations, wall time and the same errors, so that what the
pressure solve's accuracy buys is beside what it costs.

`gamma` runs rungs of each case at CFL 0.4 and 0.1 with the density-invariance weight
`pressure.gamma` at the seed's 0.1 and at 0.5 × CFL (the default, 0.2 at CFL 0.4 and 0.05
at CFL 0.1; until 2026-12-22 the seed's 0.1 was its floor), every run afresh, and writes `benches/results/gamma_cfl.md`; `--big` adds the d/40
slope at CFL 0.4, whose γ = 0.1 run collapsed (about 20 minutes on this machine); `--report`
tabulates the runs already there without running anything.

`run` goes through the rungs cheapest first and skips a run whose summary exists, so it can
be stopped and resumed; it also skips a rung that the committed `ladder.csv` already holds
(the run directories are not in git), unless `--again`, which also re-measures a run whose
summary is older than the binary (moving its directory to `<dir>.prev`; a run the binary
made is kept, so `--again` resumes too); `--budget` stops starting new runs
after that many seconds. `report` writes `benches/results/ladder.md`,
`benches/results/ladder.csv` and, when matplotlib is importable, `benches/results/ladder.png`
(error against wall time, log-log), from the run directories and, for a rung that has none,
the row of the last `ladder.csv`. Every row says when it was measured (`measured`: the UTC
date of the run's `summary.json`; a carried-over row keeps the date `ladder.csv` gave it).

Error definitions (the same as the tests):
* dam_break_square (tests/dam_break.rs): Z = x_front/a, T = t sqrt(g/a); front error = max
  |Z_sim(T - s) - Z_MM(T)| over Martin & Moyce's points with s < T <= 2, minimised over the
  time shift s in {0, 0.05, 0.1, 0.15, 0.2} (gate opening); height error = the same for
  eta = y_top/a at that shift. The unshifted front error is given too.
* dam_break_wide (tests/dam_break.rs): t* = t sqrt(g/H), p* = p1/(rho g H); impact error =
  |t*_sim - t*_exp| where t* is the first crossing of p* = 0.25 (linear interpolation);
  plateau error = mean p* over t* in [3, 5] relative to Buchner's mean over that window.
* solitary_slope_90: gauge error = (max eta at the 2 m gauge - max of the KdV reference)/max
  of the reference (the crest height); run-up error = (max run-up/d - R/d of Su & Mirie
  (1980) at H/d = 0.2, tests/data/solitary_runup.csv)/(that R/d).
"""

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# ISPH_R_BIN: a copy of the binary, so that rebuilding during a long ladder does not change it
BIN = os.environ.get("ISPH_R_BIN", os.path.join(ROOT, "target", "release", "isph-r"))
RUNS = os.path.join(ROOT, "benches", "results", "ladder_runs")
RESULTS = os.path.join(ROOT, "benches", "results")
DATA = os.path.join(ROOT, "tests", "data")
G = 9.81

A = 0.05715  # Martin & Moyce a, m
H_WIDE = 0.6  # Buchner H, m
D_SOL = 0.25  # solitary still-water depth, m

CFLS = [0.1, 0.2, 0.4]
# (case, label, spacing, extra --set overrides). End times: the square dam break to its case
# end (T = 2.6 > 2); the wide one to t* = 5.05 (the error window ends at t* = 5); the slope
# to its full 9 s (the run-up happens after 7 s).
LADDERS = {
    "dam_break_square": [(f"a/{n}", A / n) for n in (10, 20, 40, 80)],
    "dam_break_wide": [(f"H/{n}", H_WIDE / n) for n in (10, 20, 40, 80)],
    "solitary_slope_90": [(f"d/{n}", D_SOL / n) for n in (5, 10, 20, 40)],
}
END = {"dam_break_square": None, "dam_break_wide": 1.25, "solitary_slope_90": None}
# The time-step factor: time.cfl, and for the solitary tank also time.dt_max in proportion
# (its coarse rungs run at dt_max = 0.01 s, the default, whatever the CFL: 900 steps in 9 s).
DT_MAX = {"solitary_slope_90": 0.01}
# Relative cost of one run (unloaded seconds, roughly): used only to order the runs cheapest
# first; fitted to the README's measured tables (cost ~ particles x steps ~ n^3 / cfl).
COST0 = {"dam_break_square": 10.0 / 40**3, "dam_break_wide": 43.0 / 40**3,
         "solitary_slope_90": 360.0 / 20**3}


def rung_n(label):
    return int(label.split("/")[1])


def run_dir(case, label, cfl):
    tag = f"cfl{cfl}" + (f"_dtmax{DT_MAX[case] * cfl / 0.2:g}" if case in DT_MAX else "")
    return os.path.join(RUNS, f"{case}_{label.replace('/', '')}_{tag}")


def all_runs():
    runs = []
    for case, rungs in LADDERS.items():
        for label, dx in rungs:
            for cfl in CFLS:
                cost = COST0[case] * rung_n(label) ** 3 * 0.2 / cfl
                runs.append((cost, case, label, dx, cfl))
    runs.sort()
    return runs


def rung_sets(case, dx, cfl):
    """The `--set` overrides of one rung: spacing, time-step factor, the case's end time."""
    sets = [f"particles.spacing={dx!r}", f"time.cfl={cfl}", "output.snapshots=[]"]
    if END[case] is not None:
        sets.append(f"time.end={END[case]}")
    if case in DT_MAX:
        sets.append(f"time.dt_max={DT_MAX[case] * cfl / 0.2:g}")
    return sets


def run_case(case, out, sets):
    """`isph-r run` of `case` with the `--set` overrides `sets` into `out`, logged to
    `out/log.txt` (a file, not a pipe, so the run survives this script being stopped)."""
    cmd = [BIN, "run", os.path.join(ROOT, "cases", case + ".toml"), "--out", out, "--quiet"]
    for x in sets:
        cmd += ["--set", x]
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "log.txt"), "w") as log:
        return subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT)


def cmd_run(args):
    only = None
    budget = math.inf
    queue = None
    again = False
    it = iter(args)
    for a in it:
        if a == "--only":
            only = next(it)
        elif a == "--again":
            again = True
        elif a == "--budget":
            budget = float(next(it))
        elif a == "--queue":
            # CASE:SPACING:CFL,... e.g. dam_break_square:a/80:0.2 - runs in this order first
            queue = [tuple(q.split(":")) for q in next(it).split(",")]
    t0 = time.time()
    # the rungs of the last ladder.csv count as run unless --again
    earlier = {} if again else earlier_rows()
    runs = all_runs()
    if queue:
        pos = {(c, lab, str(cfl)): i for i, (_, c, lab, _, cfl) in enumerate(runs)}
        first = [runs[pos[q]] for q in queue]
        runs = first + [r for r in runs if r not in first]
    for cost, case, label, dx, cfl in runs:
        if only and case != only:
            continue
        out = run_dir(case, label, cfl)
        summary = os.path.join(out, "summary.json")
        # --again re-measures a run made by an older binary; one this binary made is kept,
        # so an interrupted --again ladder resumes where it stopped
        stale = os.path.exists(summary) and os.path.getmtime(summary) < os.path.getmtime(BIN)
        if os.path.exists(summary) and not (again and stale):
            continue
        if (case, label, cfl) in earlier:
            continue
        # a shared machine runs about 2x slower than the estimate
        if time.time() - t0 + 2.0 * cost > budget:
            print(f"budget would be exceeded: not started {case} {label} cfl {cfl} (est. {cost:.0f} s unloaded)",
                  flush=True)
            continue
        if os.path.exists(summary):
            prev = out + ".prev"
            if os.path.exists(prev):
                shutil.rmtree(prev)
            os.rename(out, prev)
            print(f"  the run of an older binary moved to {prev}", flush=True)
        sets = rung_sets(case, dx, cfl)
        print(f"{time.strftime('%H:%M:%S')} {case} {label} cfl {cfl} (est. {cost:.0f} s)", flush=True)
        r = run_case(case, out, sets)
        if r.returncode != 0:
            with open(os.path.join(out, "log.txt")) as f, \
                    open(os.path.join(out, "failed.txt"), "w") as g:
                g.write(f.read()[-8000:])
            print(f"  failed (rc {r.returncode}); see {out}/failed.txt", flush=True)


# ---------------------------------------------------------------- analysis


def read_ref(name, tcol, vcol):
    with open(os.path.join(DATA, name)) as f:
        rows = [line for line in f if not line.startswith("#") and line.strip()]
    rd = csv.DictReader(rows)
    pts = [(float(r[tcol]), float(r[vcol])) for r in rd]
    return pts


def read_sensors(out):
    with open(os.path.join(out, "sensors.csv")) as f:
        rd = csv.DictReader(f)
        cols = {k: [] for k in rd.fieldnames}
        for r in rd:
            for k in cols:
                v = r[k]
                cols[k].append(float(v) if v not in ("", "nan", "NaN") else math.nan)
    return cols


def interp(series, t):
    """Linear interpolation in a time-sorted [(t, v)]; None outside it."""
    if not series or t < series[0][0] or t > series[-1][0]:
        return None
    lo, hi = 0, len(series) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if series[mid][0] <= t:
            lo = mid
        else:
            hi = mid
    (t0, v0), (t1, v1) = series[lo], series[hi]
    return v0 if t1 == t0 else v0 + (t - t0) * (v1 - v0) / (t1 - t0)


def square_errors(out):
    s = read_sensors(out)
    tc = math.sqrt(A / G)
    # the column starts at t = 0 with Z = 1 (the sensor's first sample is after step 1)
    front = [(0.0, 1.0)] + [(t / tc, x / A) for t, x in zip(s["time"], s["front"])]
    height = [(0.0, 1.0)] + [(t / tc, y / A) for t, y in zip(s["time"], s["height"])]
    ref_f = read_ref("martin_moyce_1952_n2_1_front.csv", "T", "Z")
    ref_h = read_ref("martin_moyce_1952_n2_1_height.csv", "tau", "eta")

    def err(sim, ref, shift):
        e = 0.0
        for t, v in ref:
            if shift < t <= 2.0:
                w = interp(sim, t - shift)
                if w is None:
                    return math.inf
                e = max(e, abs(w - v))
        return e

    best, shift = min((err(front, ref_f, sh), sh) for sh in (0.0, 0.05, 0.1, 0.15, 0.2))
    return {"front (shifted)": best, "shift": shift, "front unshifted": err(front, ref_f, 0.0),
            "height": err(height, ref_h, shift)}


def wide_errors(out):
    s = read_sensors(out)
    tc = math.sqrt(H_WIDE / G)
    ps = 1000.0 * G * H_WIDE
    p1 = [(t / tc, p / ps) for t, p in zip(s["time"], s["p1"])]
    exp = read_ref("buchner_2002_dam_break_pressure_p1.csv", "t_star", "p_star")

    def first_above(ser):
        for k in range(1, len(ser)):
            if ser[k][1] > 0.25:
                (a0, a1), (b0, b1) = ser[k - 1], ser[k]
                return a0 + (0.25 - a1) * (b0 - a0) / (b1 - a1)
        return math.nan

    def window(ser):
        v = [p for t, p in ser if 3.0 <= t <= 5.0]
        return sum(v) / len(v) if v else math.nan

    ts, te = first_above(p1), first_above(exp)
    ws, we = window(p1), window(exp)
    return {"impact": abs(ts - te), "impact t*": ts, "plateau": abs(ws / we - 1.0),
            "plateau p*": ws}


def solitary_errors(out):
    s = read_sensors(out)
    ref = read_ref("solitary_gauge_2m_h0.2.csv", "t_s", "eta_m")
    href = max(v for _, v in ref)
    crest = max(v for v in s["gauge_2m"] if not math.isnan(v))
    runs = read_ref("solitary_runup.csv", "H_over_d", "R_over_d_vertical_wall")
    r_ref = [r for h, r in runs if abs(h - 0.2) < 1e-9][0]
    runup = max(v for v in s["runup"] if not math.isnan(v)) / D_SOL
    return {"gauge crest": (crest - href) / href, "run-up": (runup - r_ref) / r_ref,
            "R/d": runup, "crest m": crest}


ERRORS = {"dam_break_square": square_errors, "dam_break_wide": wide_errors,
          "solitary_slope_90": solitary_errors}
# the error that goes on the plot, per case
PLOTTED = {"dam_break_square": "front (shifted)", "dam_break_wide": "impact",
           "solitary_slope_90": "run-up"}


def end_time(case):
    """Simulated time of a rung that ran to its end: the ladder's END or the case file's."""
    if END[case] is not None:
        return END[case]
    import tomllib
    with open(os.path.join(ROOT, "cases", case + ".toml"), "rb") as f:
        return float(tomllib.load(f)["time"]["end"])


def earlier_rows():
    """The rows of the last `ladder.csv`, by (case, spacing, cfl): the run directories are not
    in git (they hold every run's sensors), so a clone, or a session that ran only the missing
    rungs, has some rungs only there."""
    path = os.path.join(RESULTS, "ladder.csv")
    if not os.path.exists(path):
        return {}
    with open(path, newline="") as f:
        return {(r["case"], r["spacing"], float(r["cfl"])): r for r in csv.DictReader(f)}


KEYS = {
    "dam_break_square": ["front (shifted)", "shift", "front unshifted", "height"],
    "dam_break_wide": ["impact", "impact t*", "plateau", "plateau p*"],
    "solitary_slope_90": ["gauge crest", "run-up", "R/d", "crest m"],
}


def collect():
    rows = []
    earlier = earlier_rows()
    for _, case, label, dx, cfl in sorted(all_runs(), key=lambda r: (r[1], rung_n(r[2]), r[4])):
        out = run_dir(case, label, cfl)
        row = {"case": case, "spacing": label, "dx": dx, "cfl": cfl}
        sj = os.path.join(out, "summary.json")
        old = earlier.get((case, label, cfl))
        if not os.path.exists(sj) and old is not None:
            # measured by an earlier `run`; its run directory is not here
            was = old.get("status") or "ran"
            was = "ran" if was.startswith("ran") else was
            row.update(status=was, measured=old.get("measured") or "not recorded",
                       fluid=int(old["fluid"]),
                       total=int(old["total"]), steps=int(old["steps"]),
                       wall=float(old["wall_s"]), pps=float(old["pps"]),
                       sim_t=float(old.get("sim_t") or end_time(case)),
                       pc=old.get("preconditioner") or "not recorded",
                       err={k: float(old[f"err{i + 1}"]) if old[f"err{i + 1}"] else None
                            for i, k in enumerate(KEYS[case])})
        elif os.path.exists(sj):
            with open(sj) as f:
                sm = json.load(f)
            row.update(status="ran" if sm.get("error") is None else
                       f"stopped at t = {sm['simulated_time']:.2f} s: " + str(sm["error"]),
                       fluid=sm["particles"]["fluid"], total=sm["particles"]["total"],
                       steps=sm["steps"], wall=sm["wall_time"],
                       pps=sm["particle_steps_per_second"], sim_t=sm["simulated_time"],
                       pc=preconditioner(sm),
                       measured=time.strftime("%Y-%m-%d", time.gmtime(os.path.getmtime(sj))))
            try:
                # a run stopped by an error has no errors to give: its sensors end early
                # (a run-up that never came reads as -100 %)
                row["err"] = ERRORS[case](out) if sm.get("error") is None else None
            except Exception as e:  # noqa: BLE001 - a broken run is reported, not hidden
                row["err"] = None
                row["status"] += f" (error not computed: {e})"
        elif os.path.exists(os.path.join(out, "failed.txt")):
            row["status"] = "failed"
        else:
            row["status"] = "not run"
        rows.append(row)
    return rows


def preconditioner(sm):
    """The preconditioner a run's solves used (summary.json `solver.preconditioner`, which
    says what `auto` chose; `{"block_ilu0": {"blocks": 2}}` or `"amg"`), as a name."""
    pc = sm["solver"].get("preconditioner", "not recorded")
    if pc is None:
        return "none (LU)"
    return next(iter(pc)) if isinstance(pc, dict) else pc


def fmt(v, d=3):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, float) and (abs(v) >= 1e4 or (v != 0 and abs(v) < 1e-3)):
        return f"{v:.2e}"
    return f"{v:.{d}f}"


def cmd_report(_args):
    rows = collect()
    lines = ["# Accuracy ladders", "",
             "Generated by `python3 benches/ladder.py report` from the runs under "
             "`benches/results/ladder_runs/` and, for a rung whose run directory is absent, the row of "
             "the last `ladder.csv`; *measured* is the UTC date of each run. Particles: total (fluid + wall + dummy); "
             "wall time as measured on the machine it ran on (see README for the conditions); "
             "× real time: simulated time over wall time (above 1: faster than real time). "
             "Error definitions: the docstring of `benches/ladder.py`.", ""]
    heads = {
        "dam_break_square": ["front max ΔZ (shifted)", "shift in T", "front ΔZ unshifted",
                             "height max Δη"],
        "dam_break_wide": ["impact \\|Δt*\\|", "impact t* (Buchner from data)",
                           "plateau rel. error", "plateau p*"],
        "solitary_slope_90": ["gauge crest rel. error", "run-up rel. error", "R/d", "crest m"],
    }
    keys = KEYS
    csv_rows = []
    for case in LADDERS:
        lines += [f"## {case}", "",
                  "| spacing | CFL | particles (fluid / total) | steps | wall time s | "
                  "× real time | particle-steps/s | " + " | ".join(heads[case])
                  + " | preconditioner | measured | status |",
                  "|" + "---|" * (10 + len(heads[case]))]
        for r in rows:
            if r["case"] != case:
                continue
            if "wall" in r:
                e = r.get("err") or {}
                errs = [fmt(e.get(k)) for k in keys[case]]
                lines.append(f"| {r['spacing']} | {r['cfl']} | {r['fluid']} / {r['total']} | "
                             f"{r['steps']} | {r['wall']:.1f} | {r['sim_t'] / r['wall']:.3g} | "
                             f"{r['pps']:.3g} | "
                             + " | ".join(errs) + f" | {r['pc']} | {r['measured']} | {r['status']} |")
                csv_rows.append([case, r["spacing"], r["cfl"], r["fluid"], r["total"],
                                 r["steps"], r["wall"], r["pps"]]
                                + [e.get(k) for k in keys[case]] + [r["pc"], r["sim_t"], r["measured"],
                                   r["status"]])
            else:
                est = extrapolate(rows, r)
                lines.append(f"| {r['spacing']} | {r['cfl']} | | | | | | " + " | " * len(heads[case])
                             + f" | | {r['status']}{est} |")
        lines.append("")
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "ladder.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(RESULTS, "ladder.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case", "spacing", "cfl", "fluid", "total", "steps", "wall_s", "pps",
                    "err1", "err2", "err3", "err4", "preconditioner", "sim_t", "measured",
                    "status"])
        w.writerows(csv_rows)
    print("\n".join(lines))
    plot(rows)


def particles_of(case, dx):
    """Total particles at a spacing, from `isph-r check` (which builds the case, runs nothing)."""
    r = subprocess.run([BIN, "check", os.path.join(ROOT, "cases", case + ".toml"), "--set",
                        f"particles.spacing={dx!r}"], capture_output=True, text=True)
    for line in r.stdout.splitlines():
        if line.startswith("# particles:"):
            return sum(int(w) for w in line.replace(",", " ").split() if w.isdigit())
    return None


def extrapolate(rows, r):
    """Wall time of a rung that did not run: its particles (`isph-r check`) times the steps of
    the finest measured rung at the same CFL scaled by the spacing ratio (steps ~ 1/dx under a
    CFL limit), divided by a particle-steps/s rate. The rate falls with the particle count (the
    pressure solve's iterations grow), so with two measured rungs below it is carried on
    geometrically, rate_1 * (rate_1 / rate_0) ** (log(n / n1) / log(n1 / n0)); with one it is
    that rung's (an estimate that was half the real time for the d/40 slope at CFL 0.2). The
    machine's load makes the measured times themselves uncertain by a factor of 2-4 (see
    README)."""
    pts = sorted((rung_n(q["spacing"]), q) for q in rows
                 if q["case"] == r["case"] and q["cfl"] == r["cfl"] and "wall" in q)
    n = rung_n(r["spacing"])
    pts = [p for p in pts if p[0] < n]
    if not pts:
        return ""
    n1, q = pts[-1]
    total = particles_of(r["case"], r["dx"])
    if not total:
        return ""
    steps = q["steps"] * n / n1
    rate, how = q["pps"], f"the {q['spacing']} rate"
    if len(pts) >= 2:
        n0, q0 = pts[-2]
        rate = q["pps"] * (q["pps"] / q0["pps"]) ** (math.log(n / n1) / math.log(n1 / n0))
        how = f"the {q0['spacing']} → {q['spacing']} trend"
    return (f"; would take ≈ {total * steps / rate:.0f} s ({total} particles, ≈ {steps:.0f}"
            f" steps at {how}, {rate:.2g} particle-steps/s)")


def plot(rows):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not importable: no plot (run with benches/peers/.venv-sps/bin/python)")
        return
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    labels = {"dam_break_square": "square dam break: max |ΔZ| (shifted)",
              "dam_break_wide": "wide dam break: |Δt*| of the P1 impact",
              "solitary_slope_90": "slope 90°: |run-up error| (relative)"}
    markers = {0.1: "o", 0.2: "s", 0.4: "^"}
    for ax, case in zip(axes, LADDERS):
        for cfl in CFLS:
            pts = [(r["wall"], abs(r["err"][PLOTTED[case]]), r["spacing"]) for r in rows
                   if r["case"] == case and r["cfl"] == cfl and "wall" in r and r.get("err")
                   and r["err"][PLOTTED[case]] not in (None, math.inf)
                   and not math.isnan(r["err"][PLOTTED[case]])]
            if not pts:
                continue
            ax.loglog([p[0] for p in pts], [max(p[1], 1e-4) for p in pts], "-" + markers[cfl],
                      label=f"CFL {cfl}")
            for x, y, lab in pts:
                ax.annotate(lab, (x, max(y, 1e-4)), fontsize=7, textcoords="offset points",
                            xytext=(3, 3))
        ax.set_xlabel("wall time, s")
        ax.set_ylabel("error")
        ax.set_title(labels[case], fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, "ladder.png"), dpi=110)
    print("wrote", os.path.join(RESULTS, "ladder.png"))


def write_result(name, lines):
    """Writes the markdown `lines` to `benches/results/NAME` and prints them."""
    with open(os.path.join(RESULTS, name), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


TOLERANCES = ["1e-8", "1e-7", "1e-6", "1e-5"]
TOLERANCE_RUNGS = [("dam_break_square", "a/40"), ("dam_break_wide", "H/40"),
                   ("solitary_slope_90", "d/20")]


def cmd_tolerance(_args):
    cfl = 0.2
    lines = ["# What the pressure solve's tolerance costs and buys", "",
             "Generated by `python3 benches/ladder.py tolerance`: one rung per case at CFL 0.2, "
             "`solver.tolerance` (BiCGSTAB's relative residual) from the default 1e-8 to 1e-5, "
             "the default preconditioner, all runs in one session. Errors as in `ladder.md`.", ""]
    for case, label in TOLERANCE_RUNGS:
        dx = dict(LADDERS[case])[label]
        head = {"dam_break_square": ["front (shifted)", "height"],
                "dam_break_wide": ["impact", "plateau"],
                "solitary_slope_90": ["gauge crest", "run-up"]}[case]
        lines += [f"## {case} {label}", "",
                  "| tolerance | steps | mean iterations | wall s | solve s | "
                  + " | ".join(head) + " |", "|" + "---|" * (5 + len(head))]
        for tol in TOLERANCES:
            out = os.path.join(RUNS, f"tolerance_{case}_{label.replace('/', '')}_{tol}")
            sets = rung_sets(case, dx, cfl) + [f"solver.tolerance={tol}"]
            print(f"{time.strftime('%H:%M:%S')} {case} {label} tolerance {tol}", flush=True)
            r = run_case(case, out, sets)
            if r.returncode != 0:
                lines.append(f"| {tol} | failed (rc {r.returncode}, {out}/log.txt) |")
                continue
            with open(os.path.join(out, "summary.json")) as f:
                sm = json.load(f)
            solve = sum(st["seconds"] for st in sm["stages"] if "solve" in st["stage"])
            e = ERRORS[case](out)
            lines.append(f"| {tol} | {sm['steps']} | {sm['solver']['mean_iterations']:.1f} | "
                         f"{sm['wall_time']:.1f} | {solve:.1f} | "
                         + " | ".join(fmt(e.get(k)) for k in head) + " |")
        lines.append("")
    write_result("tolerance.md", lines)


# (case, rung, CFL): the density term's weight against the time-step factor
GAMMA_RUNGS = [(c, l, cfl) for cfl in (0.4, 0.1)
               for c, ls in (("dam_break_square", ("a/10", "a/20", "a/40")),
                             ("dam_break_wide", ("H/10", "H/20", "H/40")),
                             ("solitary_slope_90", ("d/5", "d/10", "d/20")))
               for l in ls if not (cfl == 0.1 and l in ("a/40", "H/40", "d/20"))]


def cmd_gamma(args):
    rungs = list(GAMMA_RUNGS)
    if "--big" in args:
        rungs.append(("solitary_slope_90", "d/40", 0.4))
    lines = ["# The density term's weight against the time-step factor", "",
             "Generated by `python3 benches/ladder.py gamma`: rungs at CFL 0.4 and 0.1 with "
             "`pressure.gamma` at the seed's 0.1 and at 0.5 × CFL, all runs in one session "
             "(the default is now 0.5 × CFL: 0.2 at CFL 0.4, 0.1 at CFL 0.2 and 0.05 at 0.1; "
             "when these runs were made it was max(0.1, 0.5 × CFL)). Errors as in `ladder.md`. "
             "A run that stopped says why.", ""]
    heads = {"dam_break_square": ["front (shifted)", "front unshifted", "height"],
             "dam_break_wide": ["impact", "plateau"],
             "solitary_slope_90": ["gauge crest", "run-up"]}
    for case in heads:
        head = heads[case]
        lines += [f"## {case}", "",
                  "| rung | CFL | γ | steps | wall s | mean iterations | "
                  + " | ".join(head) + " |", "|" + "---|" * (6 + len(head))]
        for c, label, cfl in rungs:
            if c != case:
                continue
            dx = dict(LADDERS[case])[label]
            for gamma in (0.1, round(0.5 * cfl, 6)):
                out = os.path.join(RUNS, f"gamma_{case}_{label.replace('/', '')}_cfl{cfl}_g{gamma}")
                sets = rung_sets(case, dx, cfl) + [f"pressure.gamma={gamma}"]
                row = f"| {label} | {cfl} | {gamma} |"
                if "--report" in args:
                    done = os.path.exists(os.path.join(out, "summary.json"))
                    rc = 0 if done else (1 if os.path.exists(os.path.join(out, "log.txt")) else None)
                    if rc is None:
                        lines.append(f"{row} not run |")
                        continue
                else:
                    print(f"{time.strftime('%H:%M:%S')} {case} {label} CFL {cfl} gamma {gamma}",
                          flush=True)
                    rc = run_case(case, out, sets).returncode
                if rc != 0:
                    with open(os.path.join(out, "log.txt")) as f:
                        tail = [l.strip() for l in f if l.strip()]
                    why = tail[-1][:200].replace("|", "/") if tail else f"rc {rc}"
                    lines.append(f"{row} stopped: {why} |")
                    continue
                with open(os.path.join(out, "summary.json")) as f:
                    sm = json.load(f)
                row += (f" {sm['steps']} | {sm['wall_time']:.1f} | "
                        f"{sm['solver']['mean_iterations']:.1f} |")
                if sm.get("error") is not None:
                    lines.append(f"{row} stopped at t = {sm['simulated_time']:.3f} s: "
                                 + str(sm["error"]).replace("|", "/") + " |")
                    continue
                e = ERRORS[case](out)
                lines.append(row + " " + " | ".join(fmt(e.get(k)) for k in head) + " |")
        lines.append("")
    write_result("gamma_cfl.md", lines)


# each command's flags and how many values each takes
FLAGS = {"run": {"--only": 1, "--budget": 1, "--queue": 1, "--again": 0}, "report": {}, "tolerance": {},
         "gamma": {"--big": 0, "--report": 0}}


def check_args(cmd, args):
    """Refuses what `cmd` does not take, before anything runs (a misspelt flag must not start
    an hour of runs with the defaults)."""
    flags = FLAGS[cmd]
    k = 0
    while k < len(args):
        a = args[k]
        if a not in flags:
            allowed = ", ".join(flags) if flags else "no flags"
            sys.exit(f"ladder.py {cmd}: unknown argument {a!r}; {cmd} takes {allowed} "
                     "(ladder.py --help for the commands)")
        if k + flags[a] >= len(args):
            sys.exit(f"ladder.py {cmd}: {a} needs a value")
        k += 1 + flags[a]


if __name__ == "__main__":
    cmds = {"run": cmd_run, "report": cmd_report, "tolerance": cmd_tolerance,
            "gamma": cmd_gamma}
    if any(a in ("-h", "--help") for a in sys.argv[1:]):
        print(__doc__)
        sys.exit(0)
    if len(sys.argv) < 2 or sys.argv[1] not in cmds:
        print(__doc__)
        sys.exit(2)
    check_args(sys.argv[1], sys.argv[2:])
    cmds[sys.argv[1]](sys.argv[2:])
