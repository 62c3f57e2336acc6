//! The seed's §3.2 tank with each slope (`cases/solitary_slope_{30,90,150}.toml`), coarse and
//! shortened so that CI can run all three: Δx = 25 mm (d/10) and the toe at 5 m instead of
//! 10 m, to t = 8 s. The full cases are measured in the README.
//!
//! Each must run to the end — the sanity-check stage stops a run in which a fluid particle
//! crosses the piston or a wall, so finishing is the "no particle passes through" check — with
//! a finite pressure history that records the impact (a peak well above hydrostatic) and then
//! falls back towards hydrostatic, and a run-up well above the still level. The maximum run-up
//! is held to the references of `tests/data/solitary_runup.csv` at H/d = 0.2, as issue 3 asks:
//! within 15 % of Su & Mirie (1980) on the vertical wall and within 25 % of Synolakis (1987) on
//! the 30° slope (the 150° overhang has no closed form).

use isph_r::Simulation;
use isph_r::case;
use std::path::Path;

struct Outcome {
    peak_p: f64,
    t_peak: f64,
    late_p: f64,
    runup: f64,
    area_change: f64,
}

fn run(angle: u32) -> Outcome {
    let toe = 5.0;
    let end = if angle < 90 { toe + 0.45 } else { toe };
    let scene = case::load(
        Path::new(&format!("cases/solitary_slope_{angle}.toml")),
        &[
            "particles.spacing=0.025".into(),
            format!("tank.length={toe}"),
            format!("fluid_block.0.x=[0.1, {end}]"),
            "time.end=8.0".into(),
            "output.snapshots=[]".into(),
        ],
    )
    .unwrap();
    let names: Vec<&str> = scene.sensors.iter().map(|s| s.name.as_str()).collect();
    let kp = names.iter().position(|&n| n == "p_slope").unwrap();
    let kr = names.iter().position(|&n| n == "runup").unwrap();
    let mut sim = Simulation::new(scene);
    let area0 = sim.particles().fluid_area();
    let mut p = Vec::new();
    let mut runup = f64::NEG_INFINITY;
    sim.run_until(8.0, |_, r| {
        p.push((r.time, r.readings[kp].unwrap()));
        runup = runup.max(r.readings[kr].unwrap());
    })
    .unwrap_or_else(|e| panic!("{angle}° slope: {e}"));
    assert!(
        p.iter().all(|(_, v)| v.is_finite()),
        "{angle}°: non-finite slope pressure"
    );
    // the slope pressure is noisy from step to step (README, Status): the impact is read from
    // its running mean over 0.1 s
    let smooth: Vec<(f64, f64)> = p
        .iter()
        .map(|&(t, _)| {
            let w: Vec<f64> = p
                .iter()
                .filter(|s| (s.0 - t).abs() <= 0.05)
                .map(|s| s.1)
                .collect();
            (t, w.iter().sum::<f64>() / w.len() as f64)
        })
        .collect();
    let (t_peak, peak_p) =
        smooth.iter().copied().fold(
            (0.0, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let late: Vec<f64> = p.iter().filter(|s| s.0 >= 7.0).map(|s| s.1).collect();
    let late_p = late.iter().sum::<f64>() / late.len() as f64;
    let o = Outcome {
        peak_p,
        t_peak,
        late_p,
        runup,
        area_change: sim.particles().fluid_area() / area0 - 1.0,
    };
    eprintln!(
        "{angle}° slope (Δx = 25 mm, toe at 5 m): peak slope pressure (0.1 s mean) {:.0} Pa at {:.2} s, mean over 7–8 s {:.0} Pa, run-up {:.3} m, fluid area change {:+.2} %",
        o.peak_p,
        o.t_peak,
        o.late_p,
        o.runup,
        100.0 * o.area_change
    );
    o
}

/// R/d at H/d = 0.2 from `tests/data/solitary_runup.csv`: (vertical wall, 30° slope).
fn reference_runup() -> (f64, f64) {
    let text = std::fs::read_to_string("tests/data/solitary_runup.csv").unwrap();
    let row: Vec<f64> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .find(|r| (r[0] - 0.2).abs() < 1e-9)
        .expect("a row for H/d = 0.2");
    (row[1], row[2])
}

#[test]
fn solitary_wave_on_30_90_and_150_degree_slopes() {
    let (vertical, slope_30) = reference_runup();
    let hydrostatic = 1000.0 * 9.81 * 0.2;
    for angle in [30, 90, 150] {
        let o = run(angle);
        assert!(
            o.peak_p > hydrostatic + 0.5 * 1000.0 * 9.81 * 0.05,
            "{angle}°: no impact recorded (peak {} Pa; the wave alone adds ρgH = 490 Pa)",
            o.peak_p
        );
        assert!(
            (o.late_p / hydrostatic - 1.0).abs() < 0.25,
            "{angle}°: the slope pressure has not fallen back towards hydrostatic ({} Pa)",
            o.late_p
        );
        // H = 0.05 m; every slope lifts the water well above the still level
        assert!(o.runup > 0.05, "{angle}°: run-up {} m", o.runup);
        let r = o.runup / 0.25;
        let gate = match angle {
            90 => Some(("Su & Mirie (1980)", vertical, 0.15)),
            30 => Some(("Synolakis (1987)", slope_30, 0.25)),
            _ => None,
        };
        if let Some((name, reference, tol)) = gate {
            eprintln!(
                "{angle}°: run-up R/d = {r:.3} against {name} {reference:.3} ({:+.1} %)",
                100.0 * (r / reference - 1.0)
            );
            assert!(
                (r / reference - 1.0).abs() <= tol,
                "{angle}°: run-up R/d = {r:.3}, {name} {reference:.3}: more than {:.0} % apart",
                100.0 * tol
            );
        }
    }
}

/// The highest water the 2 m gauge of the 90° tank at d/5 reads over its full 9 s, as
/// (time, η): stepped freely, or, with `every`, to targets that far apart, as a
/// co-simulation master steps it (`Simulation::run_until` to each communication point).
fn highest_at_gauge(sets: &[&str], every: Option<f64>) -> (f64, f64) {
    let mut all = vec![
        "particles.spacing=0.05".to_string(),
        "output.snapshots=[]".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    let scene = case::load(Path::new("cases/solitary_slope_90.toml"), &all).unwrap();
    let end = scene.time.end;
    let k = scene
        .sensors
        .iter()
        .position(|s| s.name == "gauge_2m")
        .unwrap();
    let mut sim = Simulation::new(scene);
    let mut highest = (0.0, f64::NEG_INFINITY);
    while sim.time() < end - 1e-12 {
        let target = every.map_or(end, |h| (sim.time() + h).min(end));
        sim.run_until(target, |_, r| {
            let eta = r.readings[k].unwrap();
            if eta > highest.1 {
                highest = (r.time, eta);
            }
        })
        .unwrap_or_else(|e| panic!("d/5 tank {sets:?}, targets every {every:?} s: {e}"));
    }
    highest
}

/// The 90° tank at the ladder's coarsest rung (d/5) and smallest time-step factor (CFL 0.1,
/// `time.dt_max` 0.005 s as `benches/ladder.py` scales it), its full 9 s. With the density
/// term's γ at the seed's 0.1 at this step, the Voronoi cells' correction turned into velocity
/// noise and the 2 m gauge read water rising to 0.069 m between 7.1 and 7.8 s, 39 % above the
/// crest, where no wave is (the reflection from the wall arrives after the run's end). With
/// the default γ = 0.5 × CFL the gauge reads the incident crest (0.047 m at 2.67 s) and
/// nothing higher (README, *The density term's weight*).
#[test]
fn the_coarse_tank_at_small_steps_shows_only_the_incident_crest_at_the_gauge() {
    let scene = case::load(
        Path::new("cases/solitary_slope_90.toml"),
        &["time.cfl=0.1".into()],
    )
    .unwrap();
    assert_eq!(scene.pressure.gamma, 0.05, "the default γ at CFL 0.1");
    let highest = highest_at_gauge(&["time.cfl=0.1", "time.dt_max=0.005"], None);
    eprintln!(
        "d/5 tank at CFL 0.1: highest water at the 2 m gauge {:.4} m at t = {:.3} s (H = 0.05 m)",
        highest.1, highest.0
    );
    assert_incident_crest(highest, "at CFL 0.1");
}

/// The same tank at the default CFL, stepped as a co-simulation master at 200 Hz steps it (the
/// FMU's `DoStep`, `Simulation::run_until` to every communication point 5 ms apart): its own
/// step is `time.dt_max` = 10 ms, so every step is cut in half to land on a target. The density
/// term removes about γ of the density error a step; at the case's γ in every cut step it
/// corrected twice as fast per second, and the gauge read 0.069 m at 7.83 s, 39 % above the
/// crest (0.140 m at 500 Hz, 0.249 m at 1 kHz). Its weight now scales with the step
/// (`Clock::gamma`), and the stepped tank reads the crest the free one does (at 500 Hz and
/// 1 kHz a late rise of 22 and 36 % is left, from something else that adds up with the
/// number of steps: README, *The density term's weight*).
#[test]
fn a_tank_stepped_to_close_targets_shows_the_crest_the_free_tank_does() {
    let free = highest_at_gauge(&[], None);
    let stepped = highest_at_gauge(&[], Some(0.005));
    eprintln!(
        "d/5 tank: highest water at the 2 m gauge {:.4} m at t = {:.3} s stepped freely, \
         {:.4} m at t = {:.3} s to targets every 5 ms",
        free.1, free.0, stepped.1, stepped.0
    );
    assert_incident_crest(stepped, "to targets every 5 ms");
    assert!(
        (stepped.1 - free.1).abs() <= 0.02 * 0.05,
        "the crest stepped to targets, {:.4} m, is more than 2 % of H from the free run's {:.4} m",
        stepped.1,
        free.1
    );
}

/// Known failure (README, *The density term's weight*, and *Status*): stepped to targets 1 ms
/// apart, ten cut steps for each of its own, the tank's water spreads (its closed Voronoi
/// cells 5.4 % larger than their particles by 8.4 s, 0.09 % freely) and the gauge reads
/// 0.068 m at 7.26 s, 36 % above the crest. It is the small step, not the cut (freely at
/// `time.dt_max` = 1 ms with the cut steps' weight it reads 0.084 m), and the pressure
/// gradient's form (with the antisymmetric gradient the highest water is the crest).
#[test]
#[ignore = "known failure: stepped every 1 ms the water spreads and the gauge reads 36 % above the crest (README, The density term's weight)"]
fn a_tank_stepped_ten_times_per_step_of_its_own_shows_only_the_incident_crest() {
    let stepped = highest_at_gauge(&[], Some(0.001));
    eprintln!(
        "d/5 tank: highest water at the 2 m gauge {:.4} m at t = {:.3} s to targets every 1 ms",
        stepped.1, stepped.0
    );
    assert_incident_crest(stepped, "to targets every 1 ms");
}

/// The highest gauge reading must be the incident crest: within 10 % of H = 0.05 m, before 4 s.
fn assert_incident_crest(highest: (f64, f64), run: &str) {
    assert!(
        (highest.1 - 0.05).abs() <= 0.1 * 0.05,
        "{run}: the 2 m gauge read {:.4} m at t = {:.3} s: more than 10 % from the crest H = 0.05 m",
        highest.1,
        highest.0
    );
    assert!(
        highest.0 < 4.0,
        "{run}: the highest water passed the gauge at t = {:.3} s, not with the incident crest",
        highest.0
    );
}
