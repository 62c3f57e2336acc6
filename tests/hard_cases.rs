//! The hard-case suite (issue 9): cases that push the scheme — long, violent, overhanging,
//! fast, sloshing — at coarse resolution, each judged after every step by
//! `isph_r::diagnostics::Monitor`:
//!
//! * no NaN, and no fluid particle outside the domain, inside a wall or behind the piston
//!   (the run itself also stops on NaN or escape; the monitor checks the stricter "inside a
//!   wall surface" after every step);
//! * the water's area conserved within 1 %: |⟨α⟩_V − 1| ≤ 0.01, ⟨α⟩_V = Σ V_i / Σ A_i over
//!   the fluid particles with a closed Voronoi cell A_i (a fixed-volume particle method keeps
//!   Σ V_i by construction; what can change is how densely the particles pack). The
//!   kernel-sum ratio of the interior fluid is printed beside it; it reads disorder at a
//!   fixed area as compression (1.4 % for a lattice jittered by ±0.2 Δx), so it does not
//!   judge (`isph_r::diagnostics`);
//! * the mechanical energy never above the work put in: E(t) − E(0) − W(t) ≤ ε, with ε 0.1 %
//!   of the potential energy the water holds above the bed (the measure's own noise is below
//!   1e-9 of it in the resting tank).
//!
//! Each prints one line — simulated time, steps, worst compression, energy budget, largest
//! solver iteration count — for the README and the closing note of issue 9, and the energy
//! each stage of the step put in or took out (`Simulation::keep_energy_ledger`).

#[path = "common/hard_case_suite.rs"]
mod suite;

use isph_r::Simulation;
use isph_r::case;
use isph_r::diagnostics::Monitor;
use std::path::Path;
use suite::HardCase;

/// What a hard case is held to.
#[derive(Clone, Copy, PartialEq)]
enum Judge {
    /// All three criteria.
    All,
    /// Finite and contained only: for the cases whose volume or energy criterion is a known
    /// failure (their `*_volume_and_energy` tests, ignored by default, hold them to all three).
    Stability,
    /// Finite, contained and the area kept: for a case whose energy alone is a known failure.
    StabilityAndArea,
}

/// Runs `hc` at its own spacing under the monitor and checks the criteria of `judge`.
fn hard_case(hc: HardCase, judge: Judge) -> Monitor {
    let o = hc.run(hc.spacing, |_| {});
    let (m, scale) = (&o.monitor, o.scale);
    let label = format!("{} (Δx {} mm)", hc.label, 1e3 * hc.spacing);
    eprintln!(
        "{label}: {:.2} s simulated in {} steps; largest area change {:.3} % (Voronoi ⟨α⟩ {:.4}, t = {:.3} s, over {} closed cells of {}; over the interior alone {:.3} %; kernel sum {:.3} %, t = {:.3} s, over {} interior particles); E − E₀ = {:+.4} J/m, work in {:.4} J/m, largest excess {:+.2e} of ρgΣVy (t = {:.3} s); solver iterations at most {}",
        m.time,
        m.steps,
        100.0 * m.worst_area_change,
        m.worst_ratio,
        m.worst_area_change_at.0,
        m.worst_area_change_at.1,
        o.fluid,
        100.0 * m.worst_interior_area_change,
        100.0 * m.worst_kernel_area_change,
        m.worst_kernel_area_change_at.0,
        m.worst_kernel_area_change_at.1,
        m.energy.total() - m.initial.total(),
        m.work,
        m.max_excess / scale,
        m.max_excess_at,
        m.max_iterations
    );
    // which stages moved the energy (the corrector carries gravity's, the pressure's and the
    // frame's work; the others should only take energy out)
    let ledger: String = o
        .ledger
        .iter()
        .filter(|(_, [k, p])| k.abs() + p.abs() > 1e-9 * scale)
        .map(|(name, [k, p])| format!("\n  {name}: ΔKE {k:+.4} J/m, ΔPE {p:+.4} J/m"))
        .collect();
    eprintln!("{label}, energy by stage:{ledger}");
    if let Some(e) = &o.failure {
        panic!("{label}: {e}");
    }
    if judge == Judge::Stability {
        return o.monitor;
    }
    assert!(
        o.keeps_area(),
        "{label}: the water's area changed by {:.2} % (at most 1 %) at t = {:.3} s, over {} closed Voronoi cells",
        100.0 * m.worst_area_change,
        m.worst_area_change_at.0,
        m.worst_area_change_at.1
    );
    if judge == Judge::StabilityAndArea {
        return o.monitor;
    }
    assert!(
        o.keeps_energy(),
        "{label}: the energy rose {:.3e} J/m above the work put in (at most {:.3e}); by stage:{ledger}",
        m.max_excess,
        suite::ENERGY_ALLOWANCE * scale
    );
    o.monitor
}

#[test]
fn hydrostatic_tank_for_20_seconds() {
    let m = hard_case(suite::hydrostatic(), Judge::All);
    let u_max = m.energy.kinetic;
    assert!(
        u_max < 1e-9 * m.initial.potential,
        "the resting tank gathered kinetic energy {u_max:.3e} J/m"
    );
}

fn dam_break(judge: Judge) {
    hard_case(suite::dam_break(), judge);
}

#[test]
fn dam_break_to_t_10_stays_finite_and_contained() {
    dam_break(Judge::Stability);
}

/// Known failure (README, "Hard cases"): after the far wall the water is a sheet a few
/// particles thick that breaks up; its closed Voronoi cells span 21–27 % more area than
/// their particles' volume (26.9 % at t = 0.57 s, over 141 of the 400, with the collision
/// model), and the energy rises 1.8e-3 to 3.1e-3 of ρgΣVy above the work (none) from run to
/// run (2.2e-3 at t = 0.25 s with the collision model, while the surge runs along the bed; 27 %
/// and 1.2e-2 with the kernel-sum density term).
#[test]
#[ignore = "known failure: volume (the breaking sheet's cells 21-27 % expanded) and energy (up to 2.2e-3 of the potential energy); README, Hard cases"]
fn dam_break_to_t_10_volume_and_energy() {
    dam_break(Judge::All);
}

fn overhang(judge: Judge) {
    hard_case(suite::overhang(), judge);
}

/// The area is held since the density term reads Voronoi cells (it expanded by 1.3 % with the
/// kernel sum, most in the band under the surface).
#[test]
fn solitary_wave_under_the_150_degree_overhang_stays_finite_and_contained_and_keeps_its_area() {
    overhang(Judge::StabilityAndArea);
}

/// Known failure (README, "Hard cases"): the water's energy ends above the piston's work as
/// measured from its wall pressures (4.8e-3 of ρgΣVy at most; 1.55e-2 with the kernel-sum
/// density term).
#[test]
#[ignore = "known failure: energy above the piston's measured work (README, Hard cases)"]
fn solitary_wave_under_the_150_degree_overhang_volume_and_energy() {
    overhang(Judge::All);
}

fn fast_piston(judge: Judge) {
    hard_case(suite::fast_piston(), judge);
}

#[test]
fn fast_piston_at_half_the_celerity_stays_finite_and_contained() {
    fast_piston(Judge::Stability);
}

/// Known failure (README, "Hard cases"), since walls with water a fraction of a spacing in
/// front of them stand for water in the free-surface test: while the piston first draws back
/// (t = 0.63–0.78 s) the energy rises to 1.3e-3 of ρgΣVy above the work put in (1.9e-3 with
/// the kernel-sum density term). It passed before (3.7e-4) because the first column of
/// water, 0.6–0.8Δx from the retreating face, was then taken for surface and the pressure at
/// the face's foot swung between 43 Pa and 12.8 kPa for eight steps, and the excess fell to
/// −2.2e-3. The water also expands by 1.4 % (Voronoi cells, at t = 4.7 s; 0.4 % of the
/// clearly interior water; 4.1 % with the kernel-sum term).
#[test]
#[ignore = "known failure: energy 1.3e-3 of the potential energy above the work in while the piston first draws back; area 1.4 % expanded (README, Hard cases)"]
fn fast_piston_at_half_the_celerity_volume_and_energy() {
    fast_piston(Judge::All);
}

/// The same piston at twice the resolution (Δx 12.5 mm, 7 840 fluid particles) meets all
/// three criteria: `cargo bench --bench hard_cases` measured the area 0.81 % expanded and the
/// largest excess 6.1e-4 of ρgΣVy (3 821 steps, 268 s on two threads, 2026-12-25). It is the
/// one moving case that the tests can hold to everything at a cost CI can carry; the overhang
/// (6.25 mm) and the sloshing tank (2.5 mm) meet both only at spacings that take minutes, and
/// the dam break fails at every spacing tried (README, Hard cases).
#[test]
fn fast_piston_at_half_the_celerity_at_twice_the_resolution_keeps_its_area_and_energy() {
    let mut hc = suite::fast_piston();
    hc.spacing /= 2.0;
    hard_case(hc, Judge::All);
}

fn sloshing(judge: Judge) {
    hard_case(suite::sloshing(), judge);
}

#[test]
fn sloshing_near_resonance_stays_finite_and_contained() {
    sloshing(Judge::Stability);
}

/// Known failure (README, "Hard cases"): the energy rises 8.0e-3 of ρgΣVy above the work put
/// in (particle shifting lifts the water by 23.2 J/m against 6.9 J/m of work in, the energy
/// ledger, and the pressure step takes most of it back; without shifting the tank collapses),
/// and the water expands by 1.7–1.9 % (Voronoi cells; 0.6–0.7 % of the clearly interior
/// water; 4.0 % with the kernel-sum density term). At a quarter of the spacing (2.5 mm, the
/// bench, 19.5 minutes) it meets both: 0.72 % and 3.2e-4.
#[test]
#[ignore = "known failure: energy 8.0e-3 of the potential energy above the work in; area 1.7-1.9 % expanded (README, Hard cases)"]
fn sloshing_near_resonance_volume_and_energy() {
    sloshing(Judge::All);
}

/// Without particle shifting the swaying tank's particles pile onto each other (a kernel sum
/// 146 times the lattice's by 6 s, measured before the check existed) while the run went on;
/// the sanity checks now stop it, saying where and when, with the last good state kept.
#[test]
fn a_collapsing_tank_is_stopped_not_run_on() {
    let text = std::fs::read_to_string("cases/sloshing.toml")
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("shifting"))
        .collect::<Vec<_>>()
        .join("\n");
    let scene = case::from_str(
        &text,
        Path::new("cases"),
        &[
            "particles.spacing=0.01".into(),
            "output.snapshots=[]".into(),
        ],
    )
    .unwrap();
    assert!(scene.effects.shifting.is_none());
    let mut sim = Simulation::new(scene);
    let e = sim
        .run_until(10.0, |_, _| {})
        .expect_err("the unshifted sloshing tank collapses");
    let msg = e.to_string();
    assert!(
        msg.contains("sanity checks") && msg.contains("collapsed"),
        "{msg}"
    );
    // the state kept is the one before the failed step, and it is finite
    assert!((sim.time() - e.time).abs() < 1e-12);
    assert!(sim.particles().pos.iter().flatten().all(|v| v.is_finite()));
}
