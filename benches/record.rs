//! Recording overhead: the same steps of a case with no recording, with the particle cloud
//! recorded every step, and every 10th step (sensors, status, piston and clock every step).
//!
//! `cargo bench --bench record [-- CASE STEPS]` (default: cases/solitary_flume.toml, 200
//! steps). Under `cargo test --all-targets` (no `--bench` argument) it only smoke-runs 3
//! coarse steps, so CI stays cheap. Prints, per setting, the wall time per step, the part of it spent building and
//! writing the messages (timed directly, so it does not depend on the solver's run-to-run
//! noise) and that part as a share of the same run's solver time, the file size and the bytes
//! per step.

use isph_r::Simulation;
use isph_r::case;
use isph_r::record::{McapRecorder, RecordOptions};
use isph_r::sink::{Frame, Sink};
use std::path::Path;
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let case_path = args
        .first()
        .cloned()
        .unwrap_or("cases/solitary_flume.toml".into());
    let bench = std::env::args().any(|a| a == "--bench");
    let steps: u64 = match args.get(1).and_then(|s| s.parse().ok()) {
        Some(n) => n,
        None if bench => 200,
        None => 3,
    };
    let overrides: Vec<String> = if bench {
        Vec::new()
    } else {
        println!("smoke run (cargo bench --bench record measures)");
        vec!["particles.spacing=0.025".into()]
    };
    let scene = case::load(Path::new(&case_path), &overrides).unwrap();
    let n = Simulation::new(scene.clone()).particles().len();
    println!("{case_path}: {n} particles, {steps} steps per setting");
    println!(
        "{:<24} {:>12} {:>14} {:>10} {:>12} {:>12}",
        "setting", "ms/step", "record ms/step", "overhead", "file MB", "kB/step"
    );
    let dir = std::env::temp_dir().join(format!("isph_r_bench_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (label, every) in [
        ("no recording", None),
        ("particles every step", Some(1)),
        ("particles every 10th", Some(10)),
    ] {
        let mut sim = Simulation::new(scene.clone());
        let file = dir.join(format!("bench_{}.mcap", every.unwrap_or(0)));
        let mut rec = every.map(|e| {
            McapRecorder::create(
                &file,
                sim.scene(),
                RecordOptions {
                    particles_every: e,
                    ..RecordOptions::default()
                },
            )
            .unwrap()
        });
        let end = sim.scene().time.end;
        let mut recording = Duration::ZERO;
        let start = Instant::now();
        for _ in 0..steps {
            let r = sim.step_towards(end).unwrap();
            if let Some(m) = rec.as_mut() {
                let t = Instant::now();
                let f = Frame::from_step(&sim, &r, m.wants_particles(r.step), 0);
                m.frame(&f).unwrap();
                recording += t.elapsed();
            }
        }
        if let Some(m) = rec {
            let t = Instant::now();
            m.close().unwrap();
            recording += t.elapsed();
        }
        let wall = start.elapsed().as_secs_f64();
        let per = wall / steps as f64 * 1e3;
        let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0) as f64;
        let rec_ms = recording.as_secs_f64() / steps as f64 * 1e3;
        println!(
            "{label:<24} {per:>12.2} {rec_ms:>14.3} {:>9.1}% {:>12.2} {:>12.1}",
            rec_ms / (per - rec_ms) * 100.0,
            size / 1e6,
            size / steps as f64 / 1e3
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
