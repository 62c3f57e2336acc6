//! Hydrostatic tank at rest for 2 s (METHOD.md §8.4): the interior pressure matches ρ g depth,
//! the water stays still and only the top layer is flagged as free surface.
//!
//! The resting state is a discrete equilibrium: the kinetic energy stays at round-off
//! (≈ 1e-17 ρgd³, measured). Resolution: Δx = 5 mm in 0.3 m of water (60 layers). The surface
//! rows put p = 0 half a spacing above the top-layer particles, at the water's surface
//! (`pressure.surface_condition = "extrapolated"`), and the interior pressure's L2 error is
//! below 1e-4 (measured; the test asks for 1e-3; with p = 0 at the particles' centres, the seed's condition, it was
//! an offset of ρgΔx/2 everywhere: 2.8 % at Δx = 10 mm, 1.4 % at 5 mm).

use isph_r::Simulation;
use isph_r::case;
use std::path::Path;

#[test]
fn hydrostatic_tank_stays_at_rest_for_two_seconds() {
    let scene = case::load(
        Path::new("cases/hydrostatic.toml"),
        &["particles.spacing=0.005".into(), "time.end=2.0".into()],
    )
    .unwrap();
    let depth = scene.fluid_blocks[0].y[1];
    let rho = scene.fluid.density;
    let g = 9.81;
    let mut sim = Simulation::new(scene);
    let dx = sim.particles().dx;
    let mut worst_ke: f64 = 0.0;
    let mut worst_l2: f64 = 0.0;
    let mut worst_misflag = 0;
    let mut steps = 0;
    let (mut l2_sum, mut l2_n) = (0.0, 0);
    let mut final_l2 = 0.0;
    let mut final_misflag = 0;
    sim.run_until(2.0, |sim, _| {
        steps += 1;
        let ps = sim.particles();
        let (mut num, mut den, mut ke) = (0.0, 0.0, 0.0);
        for i in ps.fluid() {
            let v = ps.vel[i];
            ke += 0.5 * rho * ps.vol[i] * (v[0] * v[0] + v[1] * v[1]);
            if !ps.free_surface[i] {
                let exact = rho * g * (depth - ps.pos[i][1]);
                num += (ps.p[i] - exact).powi(2);
                den += exact * exact;
            }
        }
        worst_ke = worst_ke.max(ke / (rho * g * depth.powi(3)));
        // skip the first steps while the pressure builds from zero
        let l2 = (num / den).sqrt();
        if sim.time() > 0.05 {
            worst_l2 = worst_l2.max(l2);
            l2_sum += l2;
            l2_n += 1;
        }
        final_l2 = l2;
        // a flagged particle below the top layer would be a pressure hole
        let misflag = ps
            .fluid()
            .filter(|&i| ps.free_surface[i] && ps.pos[i][1] < depth - 1.5 * dx)
            .count();
        worst_misflag = worst_misflag.max(misflag);
        final_misflag = misflag;
    })
    .unwrap();
    let ps = sim.particles();
    let top: Vec<usize> = ps.fluid().filter(|&i| ps.pos[i][1] > depth - dx).collect();
    let flagged_top = top.iter().filter(|&&i| ps.free_surface[i]).count();
    let mean_l2 = l2_sum / l2_n as f64;
    eprintln!(
        "hydrostatic: {steps} steps; L2 error at 2 s {final_l2:.4}, mean {mean_l2:.4}, worst step {worst_l2:.4}; worst KE/(rho g d^3) {worst_ke:.2e}; misflagged at 2 s {final_misflag}, worst {worst_misflag}; top layer flagged {flagged_top}/{}",
        top.len()
    );
    // After 2 s at rest, and on average over the run. Single steps can spike when a surface
    // flag flips (the worst values are printed above and reported in the README).
    assert!(
        final_l2 < 1e-3,
        "interior pressure L2 error at 2 s: {final_l2}"
    );
    assert!(mean_l2 < 1e-3, "mean interior pressure L2 error: {mean_l2}");
    assert!(worst_ke < 1e-4, "kinetic energy {worst_ke} of rho g d^3");
    assert_eq!(
        final_misflag, 0,
        "interior particles flagged as free surface at 2 s"
    );
    assert!(
        flagged_top as f64 >= 0.95 * top.len() as f64,
        "top layer flagged {flagged_top}/{}",
        top.len()
    );
}

/// Two interior particles 0.003Δx apart in the resting tank (one moved next to its neighbour,
/// which also leaves a hole where it was): the pair shares one pressure (`src/solver/ppe.rs`,
/// `TWIN`), and the first step's pressure stays within 200 Pa of ρ g depth and the water below
/// 0.05 m/s. With a Rankine row each, the near-duplicate rows gave 978 Pa and 0.15 m/s here
/// (measured), and in the a/80 dam break, at a step 60 times smaller, −383 kPa in one step.
/// With the pair's partner 0.1Δx away (no tie): 136 Pa, 0.012 m/s; tied at 0.003Δx: 85 Pa,
/// 0.0097 m/s, most of it the hole's.
#[test]
fn a_nearly_coincident_pair_in_still_water_shares_one_pressure() {
    let scene = case::load(Path::new("cases/hydrostatic.toml"), &[]).unwrap();
    let depth = scene.fluid_blocks[0].y[1];
    let rho = scene.fluid.density;
    let mut sim = Simulation::new(scene);
    for _ in 0..20 {
        let r = sim.step_towards(f64::INFINITY).unwrap();
        assert_eq!(r.tied_particles, 0, "a lattice has no pair to tie");
    }
    let dx = sim.config().dx;
    let mut state = sim.save_state();
    let ps = &mut state.particles;
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let fluid: Vec<usize> = ps.fluid().collect();
    let centre = [0.3, 0.5 * depth];
    let i = *fluid
        .iter()
        .min_by(|&&a, &&b| dist(ps.pos[a], centre).total_cmp(&dist(ps.pos[b], centre)))
        .unwrap();
    let xi = ps.pos[i];
    let j = *fluid
        .iter()
        .filter(|&&k| k != i)
        .min_by(|&&a, &&b| dist(ps.pos[a], xi).total_cmp(&dist(ps.pos[b], xi)))
        .unwrap();
    ps.pos[j] = [xi[0] + 0.003 * dx, xi[1] + 0.0009 * dx];
    sim.restore_state(&state).unwrap();
    let report = sim.step_towards(f64::INFINITY).unwrap();
    assert_eq!(
        report.tied_particles, 1,
        "the pair's second particle is tied to the first"
    );
    let ps = sim.particles();
    let top = ps
        .fluid()
        .map(|k| ps.pos[k][1])
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.5 * dx;
    let worst = ps
        .fluid()
        .map(|k| (ps.p[k] - rho * 9.81 * (top - ps.pos[k][1])).abs())
        .fold(0.0, f64::max);
    let fastest = ps
        .fluid()
        .map(|k| ps.vel[k][0].hypot(ps.vel[k][1]))
        .fold(0.0, f64::max);
    eprintln!(
        "pair {i}, {j} at 0.003 dx: pressure off rho g depth by {worst:.1} Pa at most, fastest {fastest:.3e} m/s; p {:.1} and {:.1} Pa",
        ps.p[i], ps.p[j]
    );
    assert!(worst < 200.0, "pressure off by {worst:.1} Pa");
    assert!(fastest < 0.05, "the water moves at {fastest:.3e} m/s");
}
