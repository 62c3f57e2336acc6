//! Only the effects a scene calls for are built into the step, and the step reports time per
//! stage; every case in `cases/` loads, validates and runs a few steps; the `run` command
//! writes its outputs.

use isph_r::Simulation;
use isph_r::case;
use std::path::Path;

fn stages(overrides: &[&str]) -> Vec<String> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Simulation::new(case::load(Path::new("cases/hydrostatic.toml"), &o).unwrap()).stage_names()
}

#[test]
fn effects_not_named_are_not_built() {
    let plain = stages(&[]);
    assert!(!plain.iter().any(|s| s.contains("viscosity")), "{plain:?}");
    assert!(!plain.iter().any(|s| s.contains("shifting")), "{plain:?}");
    let with = stages(&[
        "effects.viscosity={kind=\"laminar\",nu=1e-6}",
        "effects.shifting={kind=\"lind2012\",coefficient=2.0}",
        "effects.collision={kind=\"ma_zhou_2009\"}",
    ]);
    assert!(
        with.iter().any(|s| s.contains("laminar viscosity")),
        "{with:?}"
    );
    assert!(
        with.iter().any(|s| s.contains("particle shifting")),
        "{with:?}"
    );
    assert!(
        with.iter().any(|s| s.contains("particle collision")),
        "{with:?}"
    );
    assert!(!plain.iter().any(|s| s.contains("collision")), "{plain:?}");
    assert_eq!(with.len(), plain.len() + 3);
    // the predicted density exists only when the density-invariance blend is on
    assert!(plain.iter().any(|s| s.contains("predicted density")));
    assert!(
        !stages(&["pressure.gamma=0"])
            .iter()
            .any(|s| s.contains("predicted density"))
    );
    // one stage per sensor
    assert!(
        plain
            .iter()
            .any(|s| s == "sensor p_bottom (pressure probe)"),
        "{plain:?}"
    );
    assert!(
        !stages(&["pressure.smoothing=false"])
            .iter()
            .any(|s| s.contains("smoothing"))
    );
}

#[test]
fn stage_timings_are_reported() {
    let mut sim = Simulation::new(case::load(Path::new("cases/hydrostatic.toml"), &[]).unwrap());
    for _ in 0..3 {
        sim.step_towards(1.0).unwrap();
    }
    let t = sim.stage_timings();
    assert!(
        t.iter()
            .any(|(n, d)| n.contains("pressure solve") && d.as_nanos() > 0),
        "{t:?}"
    );
    assert!(t.iter().all(|(_, d)| d.as_secs_f64() < 60.0));
}

#[test]
fn every_case_loads_validates_and_runs_a_few_steps() {
    let mut n = 0;
    for e in std::fs::read_dir("cases").unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let scene = case::load(&p, &[]).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(scene);
        for _ in 0..3 {
            let r = sim
                .step_towards(f64::INFINITY)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(r.dt > 0.0 && r.solver_residual.is_finite());
            assert_eq!(r.readings.len(), sim.sensors().len());
        }
        n += 1;
    }
    assert!(n >= 3, "only {n} cases");
}

#[test]
fn run_command_writes_csv_summary_and_plots() {
    let out = std::env::temp_dir().join(format!("isph_r_run_test_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_isph-r"))
        .args([
            "run",
            "cases/hydrostatic.toml",
            "--quiet",
            "--set",
            "time.end=0.05",
            "--set",
            "output.snapshots=[0.025]",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let csv = std::fs::read_to_string(out.join("sensors.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "time,p_bottom");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 5);
    let last = rows.last().unwrap();
    assert!((last[0] - 0.05).abs() < 1e-9);
    // 0.25 m of water above the probe: ρ g h = 2452 Pa (within the Δx/2 surface offset)
    assert!(
        (last[1] - 2452.5).abs() < 0.05 * 2452.5,
        "probe reads {}",
        last[1]
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"].as_u64().unwrap() as usize, rows.len());
    assert!(summary["stages"].as_array().unwrap().len() >= 8);
    assert!(summary["particles"]["fluid"].as_u64().unwrap() == 1800);
    for f in ["p_bottom.png", "snapshot_0.025s.png"] {
        let bytes = std::fs::read(out.join(f)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
    // a bad case is refused with exit code 2 and nothing is run
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_isph-r"))
        .args([
            "run",
            "cases/hydrostatic.toml",
            "--set",
            "fluid.density=-1",
            "--out",
        ])
        .arg(out.join("bad"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fluid.density"));
    assert!(!out.join("bad").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_block_that_is_not_a_whole_number_of_spacings_is_filled_completely() {
    // 0.6 m / 0.011 m = 54.5 → 55 columns at 10.9 mm, 0.3 m / 0.011 m → 27 rows: every lattice
    // point of the block is water, none is dropped as "too close" to a wall.
    let scene = case::load(
        Path::new("cases/hydrostatic.toml"),
        &["particles.spacing=0.011".into()],
    )
    .unwrap();
    let sim = Simulation::new(scene);
    assert_eq!(
        sim.particles().count(isph_r::particles::Kind::Fluid),
        55 * 27
    );
}

#[test]
fn a_failed_run_says_where_and_when_and_keeps_the_last_good_state() {
    // The dam break accelerates until the CFL step falls below dt_min = 1.5 ms: the run must
    // stop with an error naming the step, the time and the stage, exit 1, and leave the last
    // good state and the sensor history on disk.
    let out = std::env::temp_dir().join(format!("isph_r_fail_test_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_isph-r"))
        .args([
            "run",
            "cases/dam_break_square.toml",
            "--quiet",
            "--set",
            "time.dt_max=0.003",
            "--set",
            "time.dt_min=0.0015",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("step ")
            && err.contains("failed in stage 'time step'")
            && err.contains("is below dt_min"),
        "{err}"
    );
    let state = std::fs::read_to_string(out.join("last_good_state.csv")).unwrap();
    assert!(state.starts_with("kind,x,y,vx,vy,p,free_surface"));
    assert_eq!(
        state.lines().filter(|l| l.starts_with("fluid,")).count(),
        1600
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["error"].as_str().unwrap().contains("below dt_min"));
    let csv = std::fs::read_to_string(out.join("sensors.csv")).unwrap();
    assert!(csv.lines().count() > 1, "{csv}\n{err}");
    let _ = std::fs::remove_dir_all(&out);
}
