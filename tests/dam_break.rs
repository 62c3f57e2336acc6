//! Dam breaks against experiment.
//!
//! * Square column against Martin & Moyce (1952), n² = 1 (the seed's Fig. 1), at the resolution
//!   of `cases/dam_break_square.toml` (a/40, 1600 fluid particles). Gates (issue 2): front
//!   Z = x/a within 0.15 of the experiment for T = t√(g/a) ≤ 2, and the column height within
//!   0.1, after one time shift of at most 0.2 in T applied to the simulation (the
//!   experiment's gate opening delays its early points; METHOD.md §5.1).
//! * The Zhou/Buchner 2H × H column (`cases/dam_break_wide.toml`) at H/30: the first impact on
//!   P1 (the time p1 first exceeds 0.25 ρgH) within 0.15 in t√(g/H) of Buchner's, and the
//!   plateau after it (the mean over t√(g/H) ∈ [3, 5]) within 40 % of Buchner's mean over the
//!   same window. The plateau is measured 36 % low at this resolution: the 40 % gate catches
//!   regressions, it does not claim agreement (see README, *Status*).

use isph_r::Simulation;
use isph_r::case;
use isph_r::output::reference::{interpolate, read_columns};
use std::path::Path;

#[test]
fn square_dam_break_front_and_height_match_martin_moyce() {
    let scene = case::load(
        Path::new("cases/dam_break_square.toml"),
        &["time.end=0.17".into()],
    )
    .unwrap();
    let a = scene.fluid_blocks[0].x[1];
    let tc = (a / 9.81_f64).sqrt();
    let end = scene.time.end;
    let mut sim = Simulation::new(scene);
    let (mut front, mut height) = (Vec::new(), Vec::new());
    sim.run_until(end, |_, r| {
        let t = r.time / tc;
        front.push((t, r.readings[0].unwrap() / a));
        height.push((t, r.readings[1].unwrap() / a));
    })
    .unwrap();
    let (tf, zf) = read_columns(
        Path::new("tests/data/martin_moyce_1952_n2_1_front.csv"),
        "T",
        "Z",
    )
    .unwrap();
    let (th, eh) = read_columns(
        Path::new("tests/data/martin_moyce_1952_n2_1_height.csv"),
        "tau",
        "eta",
    )
    .unwrap();
    let err = |sim: &[(f64, f64)], t: &[f64], v: &[f64], shift: f64| {
        t.iter()
            .zip(v)
            .filter(|(t, _)| **t <= 2.0 && **t > shift)
            .map(|(t, v)| (interpolate(sim, t - shift).unwrap() - v).abs())
            .fold(0.0, f64::max)
    };
    let shifts = [0.0, 0.05, 0.1, 0.15, 0.2];
    let (best, shift) = shifts
        .iter()
        .map(|&s| (err(&front, &tf, &zf, s), s))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap();
    let h_err = err(&height, &th, &eh, shift);
    eprintln!(
        "square dam break: time shift {shift} in T; max |ΔZ| = {best:.3}, max |Δη| = {h_err:.3}; unshifted max |ΔZ| = {:.3}",
        err(&front, &tf, &zf, 0.0)
    );
    assert!(best <= 0.15, "front error {best} (shift {shift})");
    assert!(h_err <= 0.1, "height error {h_err} (shift {shift})");
    // the column starts exactly at Z = 1 and the front only advances
    assert!((front[0].1 - 1.0).abs() < 0.05);
}

#[test]
fn wide_dam_break_p1_impact_and_plateau_against_buchner() {
    let scene = case::load(
        Path::new("cases/dam_break_wide.toml"),
        &["particles.spacing=0.02".into(), "time.end=1.25".into()],
    )
    .unwrap();
    let h = scene.fluid_blocks[0].y[1];
    let tc = (h / 9.81_f64).sqrt();
    let ps = scene.fluid.density * 9.81 * h;
    let end = scene.time.end;
    let mut sim = Simulation::new(scene);
    let k = sim.sensors().iter().position(|s| s.name == "p1").unwrap();
    let mut p1 = Vec::new();
    sim.run_until(end, |_, r| {
        p1.push((r.time / tc, r.readings[k].unwrap() / ps))
    })
    .unwrap();
    let (te, pe) = read_columns(
        Path::new("tests/data/buchner_2002_dam_break_pressure_p1.csv"),
        "t_star",
        "p_star",
    )
    .unwrap();
    let exp: Vec<(f64, f64)> = te.into_iter().zip(pe).collect();
    let first_above = |s: &[(f64, f64)]| {
        let k = s.iter().position(|p| p.1 > 0.25).unwrap();
        let (a, b) = (s[k - 1], s[k]);
        a.0 + (0.25 - a.1) * (b.0 - a.0) / (b.1 - a.1)
    };
    let (t_sim, t_exp) = (first_above(&p1), first_above(&exp));
    let window = |s: &[(f64, f64)]| {
        let v: Vec<f64> = s
            .iter()
            .filter(|p| (3.0..=5.0).contains(&p.0))
            .map(|p| p.1)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (plateau_sim, plateau_exp) = (window(&p1), window(&exp));
    eprintln!(
        "wide dam break, H/30: first P1 impact t* = {t_sim:.3} (Buchner {t_exp:.3}); plateau p/ρgH = {plateau_sim:.3} (Buchner {plateau_exp:.3})"
    );
    assert!(
        (t_sim - t_exp).abs() <= 0.15,
        "impact at t* = {t_sim}, Buchner {t_exp}"
    );
    assert!(
        (plateau_sim / plateau_exp - 1.0).abs() <= 0.4,
        "plateau {plateau_sim}, Buchner {plateau_exp}"
    );
}
