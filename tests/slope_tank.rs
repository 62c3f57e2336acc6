//! The sloping-wall tank (`tank.kind = "slope"`): its walls, dummies and sensors.
//!
//! Still water against a slope wall must stay at rest: exactly (to round-off) against a
//! vertical wall, whose particles continue the water's lattice, and to a few 1e-5 m/s against
//! the 30° and 150° walls, whose wall layers run along the slope and meet the water's lattice
//! at a seam (the density term is off next to a slanted wall; see `ppe::predicted_density`). No fluid particle crosses a wall (the sanity checks stop
//! the run if one does).

use isph_r::Simulation;
use isph_r::case;
use std::path::Path;

const STILL: &str = r#"
name = "still_slope"
[time]
end = 1.0
dt_max = 5e-3
[particles]
spacing = 0.0125
[tank]
kind = "slope"
length = 1.0
height = 0.5
angle = 90.0
[[fluid_block]]
x = [0.0, 1.0]
y = [0.0, 0.25]
[[sensor]]
name = "p_slope"
kind = "wall_pressure"
depth = 0.2
[[sensor]]
name = "runup"
kind = "run_up"
"#;

/// Runs still water against a slope of `angle` degrees for 1 s: the worst kinetic energy over
/// ρgd³, the largest particle speed, and the last readings (slope pressure, run-up).
fn still_water(angle: f64) -> (f64, f64, f64, f64) {
    // under a 30° slope the block reaches past the toe so that the water fills the wedge
    let end = if angle < 90.0 { 1.45 } else { 1.0 };
    let scene = case::from_str(
        STILL,
        Path::new("."),
        &[
            format!("tank.angle={angle}"),
            format!("fluid_block.0.x=[0.0, {end}]"),
        ],
    )
    .unwrap();
    let mut sim = Simulation::new(scene);
    let (mut worst_ke, mut worst_u): (f64, f64) = (0.0, 0.0);
    let mut last = Vec::new();
    sim.run_until(1.0, |sim, r| {
        let ps = sim.particles();
        let mut ke = 0.0;
        for i in ps.fluid() {
            let u2 = ps.vel[i][0].powi(2) + ps.vel[i][1].powi(2);
            ke += 0.5 * 1000.0 * ps.vol[i] * u2;
            worst_u = worst_u.max(u2.sqrt());
        }
        worst_ke = worst_ke.max(ke / (1000.0 * 9.81 * 0.25_f64.powi(3)));
        last = r.readings.clone();
    })
    .unwrap_or_else(|e| panic!("still water at {angle}°: {e}"));
    eprintln!(
        "still water at a {angle}° slope: worst KE/(ρgd³) {worst_ke:.2e}, |u| max {worst_u:.2e} m/s; p at 0.2 m depth {:.1} Pa; run-up {:.5} m",
        last[0].unwrap(),
        last[1].unwrap()
    );
    (worst_ke, worst_u, last[0].unwrap(), last[1].unwrap())
}

#[test]
fn still_water_against_a_vertical_slope_wall_stays_at_rest() {
    let (ke, _, p, runup) = still_water(90.0);
    assert!(ke < 1e-10, "kinetic energy {ke}");
    // 0.2 m below the still level: ρ g 0.2 = 1962 Pa (with p = 0 at the surface particles'
    // centres, pressure.surface_condition = "centre", it read ρgΔx/2 = 61 Pa less)
    let expect = 1000.0 * 9.81 * 0.2;
    assert!(
        (p - expect).abs() < 0.005 * expect,
        "slope pressure {p} Pa, expected {expect}"
    );
    assert!(runup.abs() < 1e-9, "run-up of still water {runup}");
}

#[test]
fn still_water_against_30_and_150_degree_slopes_stays_at_rest() {
    for angle in [30.0, 150.0] {
        let (ke, u, p, runup) = still_water(angle);
        // 1 mm/s would be a visible drift over a run; the seam leaves about 1e-5 m/s
        assert!(u < 1e-3, "{angle}°: a particle reached {u} m/s");
        assert!(ke < 1e-8, "{angle}°: kinetic energy {ke}");
        let expect = 1000.0 * 9.81 * 0.2;
        assert!(
            (p - expect).abs() < 0.01 * expect,
            "{angle}°: slope pressure {p} Pa, expected {expect}"
        );
        assert!(
            runup.abs() < 0.5 * 0.0125,
            "{angle}°: run-up of still water {runup}"
        );
    }
}

#[test]
fn slope_sensors_need_a_slope() {
    let text = STILL
        .replace("kind = \"slope\"", "kind = \"box\"")
        .replace("angle = 90.0\n", "");
    let e = case::from_str(&text, Path::new("."), &[]).unwrap_err();
    assert!(e.has("sensor[0].kind") && e.has("sensor[1].kind"), "{e}");
    let e = case::from_str(STILL, Path::new("."), &["tank.angle=180".into()]).unwrap_err();
    assert!(e.has("tank.angle"), "{e}");
}
