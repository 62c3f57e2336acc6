//! The co-simulation FMU (issue 7), checked from outside with FMPy (PyPI, installed by
//! `bash .ci/python-env`): the FMUs are built through the CLI (`isph-r fmu`) from
//! `tests/cases/fmu_tank.toml`, a coarse, short Goring-piston tank with a wave gauge, a
//! pressure sensor on the wall and the run-up.
//!
//! * FMPy's `validate_fmu` finds no problem in either version, and the FMU declares the
//!   case's sensors as outputs;
//! * `simulate_fmu` with the Goring trajectory as the piston input gives the slope-pressure
//!   and gauge histories of `isph-r run` of the same case, within the tolerance explained at
//!   [`fmu_driven_by_goring_input_matches_the_cli_run`];
//! * out-of-order calls, bad arguments and NaN inputs are refused with an error status and a
//!   logged message, the process does not crash, and a refused NaN leaves the simulation as
//!   it was;
//! * save the FMU state, run on, restore, run again: bit-identical outputs.

use isph_r::case;
use isph_r::wavemaker::PistonMotion;
use std::path::{Path, PathBuf};
use std::process::Command;

const CASE: &str = "tests/cases/fmu_tank.toml";
/// Communication step of the comparison, s (the case's dt_max: the run's own steps are
/// no longer than this either).
const STEP: f64 = 0.01;

fn python() -> PathBuf {
    let p = std::env::var_os("ISPH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        p.is_file(),
        "the tests' Python ({}) does not exist: run `bash .ci/python-env` first (it installs FMPy), \
         or set ISPH_PYTHON",
        p.display()
    );
    p
}

fn work_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn isph_r(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_isph-r"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "isph-r {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Builds the FMU of the test case for FMI `version` ("2" or "3") in `dir`.
fn build_fmu(dir: &Path, version: &str) -> PathBuf {
    let fmu = dir.join(format!("tank{version}.fmu"));
    isph_r(&["fmu", CASE, "-o", fmu.to_str().unwrap(), "--fmi", version]);
    fmu
}

/// Runs `tests/python/<script>` with `args`; returns its stdout.
fn run_python(script: &str, args: &[&str]) -> String {
    let out = Command::new(python())
        .arg(Path::new("tests/python").join(script))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{script} failed (status {:?}):\n{}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The case's own piston law (what `isph-r run` moves the piston by), sampled every `step`
/// to `end` with its velocity: the FMU's input signal. `ahead`: at t, the command that makes
/// the FMU's piston move over [t, t + step] as `run`'s does (see the comparison test).
fn write_piston_signal(path: &Path, end: f64, step: f64, ahead: bool) {
    let scene = case::load(Path::new(CASE), &[]).unwrap();
    let g = scene.fluid.gravity[1].hypot(scene.fluid.gravity[0]);
    let law = scene.wave_maker.as_ref().unwrap().motion.build(g);
    let mut text = String::from("time,piston_position,piston_velocity\n");
    let n = (end / step).round() as usize;
    for k in 0..=n {
        let t = k as f64 * step;
        let (x, u) = if ahead {
            let s = law.state(t + step);
            (s.x - step * s.u, s.u)
        } else {
            let s = law.state(t);
            (s.x, s.u)
        };
        text.push_str(&format!("{t:?},{x:?},{u:?}\n"));
    }
    std::fs::write(path, text).unwrap();
}

/// A CSV of numbers with a header: the column named `name`.
fn column(text: &str, name: &str) -> Vec<f64> {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    lines
        .map(|l| l.split(',').nth(k).unwrap().trim().parse().unwrap())
        .collect()
}

/// Linear interpolation of (ts, vs) at t (ts increasing).
fn interp(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    let k = ts.partition_point(|&x| x < t).clamp(1, ts.len() - 1);
    let (t0, t1) = (ts[k - 1], ts[k]);
    let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    vs[k - 1] + w * (vs[k] - vs[k - 1])
}

#[test]
fn both_fmi_versions_pass_fmpy_validation_and_declare_the_case_sensors() {
    let dir = work_dir("fmu_validate");
    let (f2, f3) = (build_fmu(&dir, "2"), build_fmu(&dir, "3"));
    let out = run_python(
        "fmu_validate.py",
        &[f2.to_str().unwrap(), f3.to_str().unwrap()],
    );
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let scene = case::load(Path::new(CASE), &[]).unwrap();
    for (fmu, (version, binary)) in report.as_array().unwrap().iter().zip([
        ("2.0", "binaries/linux64/isph_r.so"),
        ("3.0", "binaries/x86_64-linux/isph_r.so"),
    ]) {
        assert_eq!(fmu["fmi_version"], version);
        assert_eq!(
            fmu["problems"].as_array().unwrap().len(),
            0,
            "FMI {version}: validate_fmu reports {}",
            fmu["problems"]
        );
        let entries: Vec<&str> = fmu["entries"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_str().unwrap())
            .collect();
        for e in ["modelDescription.xml", binary, "resources/case.toml"] {
            assert!(entries.contains(&e), "FMI {version}: no {e} in {entries:?}");
        }
        assert_eq!(fmu["can_get_and_set_state"], true);
        let vars = fmu["variables"].as_array().unwrap();
        let of = |name: &str| {
            vars.iter()
                .find(|v| v["name"] == name)
                .unwrap_or_else(|| panic!("FMI {version}: no variable {name}"))
        };
        assert_eq!(of("piston_position")["causality"], "input");
        assert_eq!(of("piston_velocity")["causality"], "input");
        assert_eq!(of("particle_spacing")["causality"], "parameter");
        assert_eq!(of("simulated_time")["causality"], "output");
        for s in &scene.sensors {
            let v = of(&s.name);
            assert_eq!(v["causality"], "output", "sensor {}", s.name);
            let unit = match s.kind {
                case::SensorKind::WallPressure { .. } | case::SensorKind::PressureProbe { .. } => {
                    "Pa"
                }
                _ => "m",
            };
            assert_eq!(v["unit"], unit, "sensor {}", s.name);
        }
    }
}

/// The FMU driven through FMPy by the case's Goring law against `isph-r run`, where the
/// piston follows the law exactly. Two input signals, at communication step h = 0.01 s:
///
/// * **causal** — the law's position and velocity at each communication point t, as a master
///   has them. Over [t, t + h] the FMU moves the piston on at u(t) (tank.rs), while `run`'s
///   step moves it with the law's velocity at the end of the step, u(t + dt): the FMU's piston
///   velocity lags by one step (up to |a|h ≈ 0.6 m/s² × 0.01 s = 6 mm/s of 0.29 m/s) and its
///   position by up to ½|a|h² = 0.03 mm. Before the wave hits the wall (the first step-to-step
///   jump of either history: the lag can bring the FMU's a step early) the slope pressure must
///   agree within 2 % of ρgH (the velocity lag is ≈ 2 % of the piston speed; measured:
///   printed), the gauge over the whole run within 10 % of H. After the impact, the slope
///   pressure of this coarse tank jumps by kilopascals from one step to the next (README,
///   known problems), and a one-step lag moves those jumps: the difference there is printed,
///   not gated.
/// * **one step ahead** — at t the FMU is given u(t + h) and x(t + h) − h·u(t + h), so that
///   over the step it moves exactly as `run`'s piston does. The FMU's steps land on the same
///   times as `run`'s (dt = dt_max = h here), so the whole histories, impact included, must
///   agree to round-off (10⁻⁵ ρgH, 10⁻⁶ H): this shows that the causal difference is the input
///   sampling and nothing else in the FMU.
#[test]
fn fmu_driven_by_goring_input_matches_the_cli_run() {
    let dir = work_dir("fmu_vs_run");
    let (fmu2, fmu3) = (build_fmu(&dir, "2"), build_fmu(&dir, "3"));
    let scene = case::load(Path::new(CASE), &[]).unwrap();
    let end = scene.time.end;
    let g = scene.fluid.gravity[1].hypot(scene.fluid.gravity[0]);
    let height = match scene.wave_maker.as_ref().unwrap().motion {
        case::PistonMotionSpec::Goring { height, .. } => height,
        _ => panic!("the test case has a Goring piston"),
    };
    let rho_g_h = scene.fluid.density * g * height;
    let causal = dir.join("piston.csv");
    let ahead = dir.join("piston_ahead.csv");
    write_piston_signal(&causal, end, STEP, false);
    write_piston_signal(&ahead, end, STEP, true);
    let simulate = |fmu: &Path, signal: &Path, name: &str| {
        let result = dir.join(name);
        let t0 = std::time::Instant::now();
        run_python(
            "fmu_simulate.py",
            &[
                fmu.to_str().unwrap(),
                signal.to_str().unwrap(),
                &end.to_string(),
                &STEP.to_string(),
                result.to_str().unwrap(),
            ],
        );
        let wall = t0.elapsed().as_secs_f64();
        (std::fs::read_to_string(result).unwrap(), wall)
    };
    let (causal_text, causal_wall) = simulate(&fmu2, &causal, "fmu2_causal.csv");
    let (ahead_text, ahead_wall) = simulate(&fmu3, &ahead, "fmu3_ahead.csv");
    let run_dir = dir.join("run");
    let t0 = std::time::Instant::now();
    isph_r(&["run", CASE, "--out", run_dir.to_str().unwrap(), "--quiet"]);
    let run_wall = t0.elapsed().as_secs_f64();
    eprintln!(
        "wall time: FMU (FMPy simulate_fmu, {} steps) {causal_wall:.1} s (FMI 2) and {ahead_wall:.1} s (FMI 3); isph-r run {run_wall:.1} s",
        (end / STEP).round()
    );
    let run_text = std::fs::read_to_string(run_dir.join("sensors.csv")).unwrap();
    let tr = column(&run_text, "time");
    let (pr, gr) = (column(&run_text, "p_slope"), column(&run_text, "gauge_1m"));
    // the impact: the first step where the run's slope pressure jumps off its smooth rise
    let jitter = |k: usize| (pr[k] - 0.5 * (pr[k - 1] + pr[k + 1])).abs();
    let k_impact = (1..pr.len() - 1)
        .find(|&k| jitter(k) > 0.01 * rho_g_h)
        .expect("the wave reaches the wall within the run");
    let t_impact = tr[k_impact - 1];
    let incident_rise = pr[..k_impact]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        - pr[0];
    assert!(
        t_impact > 1.5 && incident_rise > 0.5 * rho_g_h,
        "the incident wave (to t = {t_impact} s, pressure rise {incident_rise} Pa) is too short to compare"
    );

    // max |fmu − run| of `name` over the FMU's communication points in [from, to)
    let worst = |text: &str, name: &str, values: &[f64], from: f64, to: f64| {
        let (tf, vf) = (column(text, "time"), column(text, name));
        assert!(
            (tf.last().unwrap() - end).abs() < 1e-9,
            "the FMU stopped at {}",
            tf.last().unwrap()
        );
        let sim_t = column(text, "simulated_time");
        for (a, b) in tf.iter().zip(&sim_t) {
            assert!(
                (a - b).abs() < 1e-9,
                "simulated_time {b} at master time {a}"
            );
        }
        let mut w = (0.0_f64, 0.0, 0usize);
        for (&t, &v) in tf.iter().zip(&vf) {
            // `run` writes no row for t = 0, where the FMU reports the unsolved pressure 0
            if t < tr[0] - 1e-12 || t < from || t >= to {
                continue;
            }
            let d = (v - interp(&tr, values, t)).abs();
            w.2 += 1;
            if d > w.0 {
                w = (d, t, w.2);
            }
        }
        assert!(w.2 > 50, "{name}: only {} points to compare", w.2);
        (w.0, w.1)
    };
    let check = |what: &str, (d, at): (f64, f64), tol: f64| {
        eprintln!("{what}: max |FMU − run| = {d:.3e} at t = {at:.2} s (tolerance {tol:.3e})");
        assert!(
            d <= tol,
            "{what}: the FMU differs from `isph-r run` by {d} at t = {at} s, above {tol}"
        );
    };
    // the causal FMU's own first jump: its piston lags by a step, and so may its impact (its
    // first row, t = 0, is the unsolved pressure 0, so the search starts at `run`'s first row)
    let (tfc, pfc) = (
        column(&causal_text, "time"),
        column(&causal_text, "p_slope"),
    );
    let jitter_fmu = |k: usize| (pfc[k] - 0.5 * (pfc[k - 1] + pfc[k + 1])).abs();
    let t_impact_fmu = (1..pfc.len() - 1)
        .find(|&k| tfc[k - 1] >= tr[0] - 1e-12 && jitter_fmu(k) > 0.01 * rho_g_h)
        .map_or(f64::INFINITY, |k| tfc[k - 1]);
    let t_gate = t_impact.min(t_impact_fmu);
    eprintln!(
        "impact on the wall at t = {t_impact:.2} s (run), {t_impact_fmu:.2} s (FMU, causal input); ρgH = {rho_g_h:.1} Pa, H = {height} m"
    );
    check(
        "causal input, p_slope before the impact [Pa]",
        worst(&causal_text, "p_slope", &pr, 0.0, t_gate),
        0.02 * rho_g_h,
    );
    check(
        "causal input, gauge_1m, whole run [m]",
        worst(&causal_text, "gauge_1m", &gr, 0.0, f64::INFINITY),
        0.1 * height,
    );
    let (d, at) = worst(&causal_text, "p_slope", &pr, t_gate, f64::INFINITY);
    eprintln!(
        "causal input, p_slope from the impact on [Pa]: max |FMU − run| = {d:.3e} at t = {at:.2} s (not gated: the run's own step-to-step jumps there reach {:.3e})",
        (k_impact..pr.len() - 1).map(jitter).fold(0.0, f64::max)
    );
    check(
        "one step ahead, p_slope, whole run [Pa]",
        worst(&ahead_text, "p_slope", &pr, 0.0, f64::INFINITY),
        1e-5 * rho_g_h,
    );
    check(
        "one step ahead, gauge_1m, whole run [m]",
        worst(&ahead_text, "gauge_1m", &gr, 0.0, f64::INFINITY),
        1e-6 * height,
    );
}

/// Out-of-order calls, bad value references, settings the FMU cannot take, NaN inputs and
/// null pointers: each returns the error status (3) with a logged message naming the problem,
/// the process survives (the script reaches its end), the instance still steps afterwards,
/// and a refused NaN leaves the simulation exactly as it was.
#[test]
fn out_of_order_calls_and_nan_inputs_are_refused_cleanly() {
    let dir = work_dir("fmu_misuse");
    for version in ["2", "3"] {
        let fmu = build_fmu(&dir, version);
        let out = run_python("fmu_misuse.py", &[fmu.to_str().unwrap()]);
        let r: serde_json::Value = serde_json::from_str(&out).unwrap();
        let records = r["records"].as_array().unwrap();
        let record = |case: &str| {
            records
                .iter()
                .find(|x| x["case"] == case)
                .unwrap_or_else(|| panic!("FMI {version}: no record '{case}'"))
        };
        let refused = |case: &str, words: &[&str]| {
            let x = record(case);
            assert_eq!(x["status"], 3, "FMI {version}, {case}: {x}");
            let msgs = x["messages"].to_string();
            for w in words {
                assert!(
                    msgs.contains(w),
                    "FMI {version}, {case}: '{w}' not in the log {msgs}"
                );
            }
        };
        refused(
            "doStep before initialization",
            &["DoStep is not allowed in state 'instantiated'", "step mode"],
        );
        refused(
            "exitInitializationMode before enterInitializationMode",
            &["not allowed in state 'instantiated'"],
        );
        refused(
            "enterInitializationMode in step mode",
            &["not allowed in state 'step mode'"],
        );
        refused(
            "get with a bad value reference",
            &["value reference 999 does not exist", "0 to"],
        );
        refused("set an output", &["is an output and cannot be set"]);
        refused("set the time", &["cannot be set"]);
        refused(
            "set the fixed parameter in step mode",
            &["particle_spacing", "fixed parameter"],
        );
        refused(
            "doStep at a wrong communication point",
            &["communication point 0.5 s is not the FMU's time 0 s"],
        );
        refused("doStep with a zero step", &["step size 0 s"]);
        refused("doStep with a NaN step", &["step size NaN s"]);
        refused(
            "set piston_position to NaN",
            &["piston_position", "NaN refused"],
        );
        refused(
            "set piston_velocity to infinity",
            &["piston_velocity", "inf refused"],
        );
        refused(
            "set position and NaN velocity together",
            &["NaN refused", "nothing was set"],
        );
        refused(
            "get into a null array",
            &["null value-reference or value array"],
        );
        // no instance, so no logger to tell: only the status
        assert_eq!(record("a null instance")["status"], 3, "FMI {version}");
        refused(
            "a function the FMU does not provide",
            &["is not supported by this FMU"],
        );
        refused(
            "doStep after terminate",
            &["not allowed in state 'terminated'"],
        );
        // a communication step much shorter than the tank's own: a warning, once, and OK
        let short = record("doStep with h a twentieth of the tank's step");
        assert!(short["status"].is_null(), "FMI {version}: {short}");
        let msgs = short["messages"].to_string();
        assert!(
            msgs.contains("under half the tank's own step") && msgs.contains("README, FMU"),
            "FMI {version}: no warning about the short communication step in {msgs}"
        );
        let next = record("the next such doStep");
        assert!(next["status"].is_null(), "FMI {version}: {next}");
        assert_eq!(
            next["messages"],
            serde_json::json!([]),
            "FMI {version}: {next}"
        );
        for ok in ["set piston_position", "good step 1", "good step 2"] {
            assert!(
                record(ok)["status"].is_null(),
                "FMI {version}, {ok}: {}",
                record(ok)
            );
        }
        // the refused NaN changed nothing: the inputs are the last good ones, and the steps
        // after it give what a fresh instance without the refused calls gives
        assert_eq!(
            r["after_nan"],
            serde_json::json!([0.001, 0.0]),
            "FMI {version}"
        );
        assert_eq!(r["good_steps"], r["fresh_steps"], "FMI {version}");
        assert!(r["good_steps"][1].as_f64().unwrap().is_finite());
        let g = &r["bad_guid"];
        assert_eq!(g["instantiated"], false, "FMI {version}: {g}");
        assert!(
            g["messages"]
                .to_string()
                .contains("does not match this FMU's case"),
            "FMI {version}: {g}"
        );
    }
}

/// Save the FMU state at t = 1.5 s, run on to 2.6 s (through the start of the impact, where
/// the pressure is most sensitive), restore, run the same steps again: the outputs of the two
/// runs are bit-identical, and restoring puts back the time and the outputs of the save.
#[test]
fn saved_state_restored_gives_bit_identical_outputs() {
    let dir = work_dir("fmu_state");
    let signal = dir.join("piston.csv");
    write_piston_signal(&signal, 3.0, STEP, false);
    for version in ["2", "3"] {
        let fmu = build_fmu(&dir, version);
        let out = run_python(
            "fmu_state.py",
            &[
                fmu.to_str().unwrap(),
                signal.to_str().unwrap(),
                "1.5",
                "2.6",
            ],
        );
        let r: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert!(
            (r["restored_time"].as_f64().unwrap() - 1.5).abs() < 1e-12,
            "FMI {version}: {}",
            r["restored_time"]
        );
        assert_eq!(
            r["restored"], r["at_save"],
            "FMI {version}: restoring did not put back the outputs"
        );
        let (first, second) = (
            r["first"].as_array().unwrap(),
            r["second"].as_array().unwrap(),
        );
        assert_eq!(first.len(), second.len());
        assert!(first.len() >= 100, "FMI {version}: {} steps", first.len());
        // the run moved on: the sensors change along it (else the comparison proves nothing)
        let sensors = |row: &serde_json::Value| row.as_array().unwrap()[1..].to_vec();
        assert_ne!(sensors(&first[0]), sensors(&first[first.len() - 1]));
        if let Some(k) = (0..first.len()).find(|&k| first[k] != second[k]) {
            panic!(
                "FMI {version}: after restoring, communication point {k} gave {} instead of {} \
                 (outputs {}; as float.hex): if only the last digits differ, a parallel \
                 reduction summed in another order (try RAYON_NUM_THREADS=1 to tell)",
                second[k], first[k], r["outputs"]
            );
        }
    }
}

/// A case without a wave maker cannot become an FMU (nothing for the inputs to drive); a
/// time-series wave maker travels inside the FMU (its file is copied into resources/), and
/// the FMU loads and steps from any working directory.
#[test]
fn packaging_refuses_a_tank_without_piston_and_embeds_a_time_series() {
    let dir = work_dir("fmu_package");
    let out = Command::new(env!("CARGO_BIN_EXE_isph-r"))
        .args(["fmu", "cases/dam_break_square.toml", "-o"])
        .arg(dir.join("dam.fmu"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("has no wave maker"), "{err}");
    assert!(!dir.join("dam.fmu").exists());

    let text = std::fs::read_to_string(CASE).unwrap();
    let ts = text.replace(
        "kind = \"goring\"\nx = 0.1\nheight = 0.05\ndepth = 0.25",
        "kind = \"time_series\"\nx = 0.1\nfile = \"stroke.csv\"",
    );
    assert_ne!(ts, text);
    let case_dir = dir.join("case");
    std::fs::create_dir_all(&case_dir).unwrap();
    std::fs::write(case_dir.join("tank.toml"), ts).unwrap();
    std::fs::write(case_dir.join("stroke.csv"), "t,x\n0,0\n1,0.05\n3,0.1\n").unwrap();
    let fmu = dir.join("ts.fmu");
    isph_r(&[
        "fmu",
        case_dir.join("tank.toml").to_str().unwrap(),
        "-o",
        fmu.to_str().unwrap(),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&run_python("fmu_validate.py", &[fmu.to_str().unwrap()])).unwrap();
    assert_eq!(report[0]["problems"], serde_json::json!([]));
    assert!(
        report[0]["entries"]
            .to_string()
            .contains("resources/piston_time_series.csv"),
        "{}",
        report[0]["entries"]
    );
    // the case file and its series are gone: the FMU needs only itself
    std::fs::remove_dir_all(&case_dir).unwrap();
    let signal = dir.join("signal.csv");
    write_piston_signal(&signal, 0.1, STEP, false);
    let result = dir.join("ts.csv");
    run_python(
        "fmu_simulate.py",
        &[
            fmu.to_str().unwrap(),
            signal.to_str().unwrap(),
            "0.05",
            &STEP.to_string(),
            result.to_str().unwrap(),
        ],
    );
    let t = column(&std::fs::read_to_string(result).unwrap(), "simulated_time");
    assert!((t.last().unwrap() - 0.05).abs() < 1e-9, "{t:?}");
}
