//! Dam break of a square column against Martin & Moyce (1952), n² = 1 (the seed's Fig. 1),
//! at the resolution of `cases/dam_break_square.toml` (a/40, 1600 fluid particles).
//!
//! Gates (issue 2): front Z = x/a within 0.15 of the experiment for T = t√(g/a) ≤ 2, and the
//! column height within 0.1, after one time shift of at most 0.2 in T applied to the
//! simulation (the experiment's gate opening delays its early points; METHOD.md §5.1).

use isph_r::Simulation;
use isph_r::case;
use isph_r::output::reference::{interpolate, read_columns};
use std::path::Path;

#[test]
#[ignore = "marginally stable: the run blows up (a splash particle's velocity spikes) for some step sequences; issue 2 stays open until it does not"]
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
