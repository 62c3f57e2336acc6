//! Save and restore (issue 9: checkpoint and resume; issue 7: FMU state for a master's
//! roll-back): a run restored from a saved state repeats bit for bit what followed the save,
//! and a run is the same bit for bit on one thread and on two (the parallel sums are
//! deterministic), which is what makes that promise hold on any machine.

use isph_r::case;
use isph_r::{SimState, Simulation};
use std::path::Path;

/// A coarse solitary flume: a moving piston, shifting and a gauge, short enough for a test.
fn flume() -> Simulation {
    let scene = case::load(
        Path::new("cases/solitary_flume.toml"),
        &[
            "particles.spacing=0.025".into(),
            "tank.length=2.0".into(),
            "fluid_block.0.x=[0.1, 2.0]".into(),
            "sensor.0.x=1.0".into(),
        ],
    )
    .unwrap();
    Simulation::new(scene)
}

/// The flume as shipped (10 800 particles): large enough that the parallel loops split.
fn full_flume() -> Simulation {
    Simulation::new(case::load(Path::new("cases/solitary_flume.toml"), &[]).unwrap())
}

/// Runs to `t_end`; the readings of every step and the final particle state, as bits.
fn run_on(sim: &mut Simulation, t_end: f64) -> (Vec<(u64, u64)>, Vec<u64>) {
    let mut readings = Vec::new();
    sim.run_until(t_end, |_, r| {
        readings.push((r.time.to_bits(), r.readings[0].unwrap().to_bits()));
    })
    .unwrap();
    let ps = sim.particles();
    let state = ps
        .pos
        .iter()
        .chain(&ps.vel)
        .flat_map(|v| [v[0].to_bits(), v[1].to_bits()])
        .chain(ps.p.iter().map(|p| p.to_bits()))
        .collect();
    (readings, state)
}

#[test]
fn restored_run_repeats_bit_for_bit() {
    let mut sim = flume();
    sim.run_until(0.4, |_, _| {}).unwrap();
    let saved: SimState = sim.save_state();
    let first = run_on(&mut sim, 0.7);
    assert!(first.0.len() > 10, "too few steps to mean anything");
    sim.restore_state(&saved).unwrap();
    assert_eq!(sim.time(), 0.4);
    let second = run_on(&mut sim, 0.7);
    assert_eq!(first.0.len(), second.0.len(), "different number of steps");
    assert!(first.0 == second.0, "sensor readings differ after restore");
    assert!(first.1 == second.1, "particle state differs after restore");
    // and a fresh simulation restored from the same state does the same
    let mut other = flume();
    other.restore_state(&saved).unwrap();
    assert!(
        run_on(&mut other, 0.7) == first,
        "a new simulation restored from the state differs"
    );
}

#[test]
fn one_thread_and_two_give_the_same_bits() {
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_on(&mut full_flume(), 0.15))
    };
    let (a, b) = (on(1), on(2));
    assert_eq!(a.0.len(), b.0.len(), "different number of steps");
    assert!(a == b, "one thread and two threads differ");
}

#[test]
fn a_state_of_another_case_is_refused() {
    let saved = flume().save_state();
    let scene = case::load(Path::new("cases/hydrostatic.toml"), &[]).unwrap();
    let mut other = Simulation::new(scene);
    let e = other.restore_state(&saved).unwrap_err();
    assert!(e.to_string().contains("particles"), "{e}");
}
