//! The sloping-wall tank (`tank.kind = "slope"`): its walls, dummies and sensors.
//!
//! Still water against a vertical (90°) slope wall must be an equilibrium, as in the box, for
//! the generic wall generator. The 30° and 150° walls do not hold still water yet (they blow
//! up within 1 s and 0.1 s; see README, *Status*), so they have no test here.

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

#[test]
fn still_water_against_a_vertical_slope_wall_stays_at_rest() {
    let scene = case::from_str(STILL, Path::new("."), &[]).unwrap();
    let mut sim = Simulation::new(scene);
    let mut worst_ke: f64 = 0.0;
    let mut last = Vec::new();
    sim.run_until(1.0, |sim, r| {
        let ps = sim.particles();
        let ke: f64 = ps
            .fluid()
            .map(|i| 0.5 * 1000.0 * ps.vol[i] * (ps.vel[i][0].powi(2) + ps.vel[i][1].powi(2)))
            .sum();
        worst_ke = worst_ke.max(ke / (1000.0 * 9.81 * 0.25_f64.powi(3)));
        last = r.readings.clone();
    })
    .unwrap();
    let (p, runup) = (last[0].unwrap(), last[1].unwrap());
    eprintln!(
        "still water at a 90° slope: worst KE/(ρgd³) {worst_ke:.2e}; p at 0.2 m depth {p:.1} Pa; run-up {runup:.5} m"
    );
    assert!(worst_ke < 1e-10, "kinetic energy {worst_ke}");
    // 0.2 m below the still level: ρ g 0.2 = 1962 Pa, less the Δx/2 offset of the p = 0 surface
    let expect = 1000.0 * 9.81 * (0.2 - 0.5 * 0.0125);
    assert!(
        (p - expect).abs() < 0.02 * expect,
        "slope pressure {p} Pa, expected {expect}"
    );
    assert!(runup.abs() < 1e-9, "run-up of still water {runup}");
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
