//! The hard cases of issue 9 and their monitored run, shared by `tests/hard_cases.rs` (each
//! case at its coarse spacing, judged) and `benches/hard_cases.rs` (the same cases on a
//! ladder of spacings, tabulated). Both include this file by path; it is not part of
//! `tests/common/mod.rs`.
//!
//! A run is watched after every step by `isph_r::diagnostics::Monitor`: containment (no NaN,
//! no fluid particle outside the domain, inside a wall or behind the piston), the water's area
//! (closed Voronoi cells) and the mechanical energy against the work put in. Each crate uses
//! a part of it.
#![allow(dead_code)]

use isph_r::Simulation;
use isph_r::case;
use isph_r::diagnostics::Monitor;
use std::path::Path;

/// The area criterion: |⟨α⟩_V − 1| at most this.
pub const AREA_ALLOWANCE: f64 = 0.01;
/// The energy criterion: E − E₀ − W at most this fraction of ρ g Σ V y (the measure's own noise
/// is below 1e-9 of it in the resting tank).
pub const ENERGY_ALLOWANCE: f64 = 1e-3;

/// One hard case: a shipped case file with overrides, run to `t_end`.
pub struct HardCase {
    /// Short name for command lines and tables.
    pub key: &'static str,
    pub label: &'static str,
    pub case: &'static str,
    /// The spacing the test runs it at, m.
    pub spacing: f64,
    /// Overrides besides the spacing and the end time.
    pub sets: Vec<String>,
    /// Simulated time, s.
    pub t_end: f64,
}

/// Still water for 20 s at the case's own resolution (Δx = 10 mm): with the trapezoidal
/// position update a 7 Δx surface ripple grew from round-off and ended this run at 17.7 s.
pub fn hydrostatic() -> HardCase {
    HardCase {
        key: "hydrostatic",
        label: "hydrostatic, 20 s",
        case: "cases/hydrostatic.toml",
        spacing: 0.01,
        sets: vec![],
        t_end: 20.0,
    }
}

/// The square dam break (a = 57 mm, a/20) to T = t√(g/a) = 10: the surge hits the far wall
/// at 7a, climbs it, overturns and falls back into the water. With the particle collision model
/// of the MLPG_R code on (Ma & Zhou 2009; `effects.collision`, 0.5Δx): without it, spray
/// particles pass through each other (p = 0 on the surface, so nothing keeps them apart), pairs
/// a few thousandths of a spacing apart fall back into the water, and their near-duplicate rows
/// blew the a/80 run up at t = 0.612 s (docs/hard_cases.md).
pub fn dam_break() -> HardCase {
    HardCase {
        key: "dam_break",
        label: "dam break (square) to T = 10",
        case: "cases/dam_break_square.toml",
        spacing: 0.0028575,
        sets: vec![r#"effects.collision={kind="ma_zhou_2009"}"#.into()],
        t_end: 10.0 * (0.05715f64 / 9.81).sqrt(),
    }
}

/// The solitary wave on the 150° slope, whose overhang the run-up jet strikes from below
/// (the toe at 5 m as in tests/solitary_slopes.rs), to 8 s.
pub fn overhang() -> HardCase {
    HardCase {
        key: "overhang",
        label: "solitary wave, 150° slope",
        case: "cases/solitary_slope_150.toml",
        spacing: 0.025,
        sets: vec![
            "tank.length=5.0".into(),
            "fluid_block.0.x=[0.1, 5.0]".into(),
        ],
        t_end: 8.0,
    }
}

/// A sinusoidal piston whose peak speed Aω is half the shallow-water celerity √(gd) (the
/// ROS 2 node's default limit on commanded piston speed is √(gd)): A = 0.125 m at T = 1 s in
/// d = 0.25 m, which makes waves that break at the paddle. Damping zone at the far end.
pub fn fast_piston() -> HardCase {
    let c = (9.81f64 * 0.25).sqrt();
    let amplitude = 0.5 * c / (2.0 * std::f64::consts::PI);
    HardCase {
        key: "fast_piston",
        label: "fast piston (Aω = ½√(gd), T = 1 s)",
        case: "cases/regular_waves.toml",
        spacing: 0.025,
        sets: vec![
            format!("wave_maker.amplitude={amplitude}"),
            "wave_maker.ramp=1.0".into(),
        ],
        t_end: 6.0,
    }
}

/// Forced sloshing near resonance (`cases/sloshing.toml`, A = 5 mm, T = 1.2 s) for 10 s: the
/// water climbs the walls by more than its depth.
pub fn sloshing() -> HardCase {
    HardCase {
        key: "sloshing",
        label: "sloshing (A = 5 mm, T = 1.2 s)",
        case: "cases/sloshing.toml",
        spacing: 0.01,
        sets: vec![],
        t_end: 10.0,
    }
}

/// Every hard case, in the order of the issue.
pub fn all() -> Vec<HardCase> {
    vec![
        hydrostatic(),
        dam_break(),
        overhang(),
        fast_piston(),
        sloshing(),
    ]
}

/// What a monitored run ended with.
pub struct Outcome {
    pub monitor: Monitor,
    /// The energy each stage put in or took out, J/m (kinetic, potential).
    pub ledger: Vec<(String, [f64; 2])>,
    /// Why the run stopped early or left the domain, if it did.
    pub failure: Option<String>,
    pub particles: usize,
    pub fluid: usize,
    /// The energy scale: the potential energy above the bed at the start, ρ g Σ V y, J/m.
    pub scale: f64,
}

impl Outcome {
    /// Whether the water's area stayed within [`AREA_ALLOWANCE`].
    pub fn keeps_area(&self) -> bool {
        self.monitor.worst_area_change <= AREA_ALLOWANCE
    }

    /// Whether the energy stayed within [`ENERGY_ALLOWANCE`] of the work put in.
    pub fn keeps_energy(&self) -> bool {
        self.monitor.max_excess <= ENERGY_ALLOWANCE * self.scale
    }
}

impl HardCase {
    /// Runs the case at `spacing` under the monitor; `progress` sees every step.
    pub fn run(&self, spacing: f64, mut progress: impl FnMut(&Simulation)) -> Outcome {
        let mut sets = vec![format!("particles.spacing={spacing}")];
        sets.extend(self.sets.iter().cloned());
        sets.push(format!("time.end={}", self.t_end));
        sets.push("output.snapshots=[]".into());
        let scene = case::load(Path::new(self.case), &sets).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(scene);
        sim.keep_energy_ledger();
        let mut m = Monitor::new(&sim);
        let scale = m.initial.potential;
        let mut contained = Ok(());
        let run = sim.run_until(self.t_end, |s, r| {
            if contained.is_ok() {
                contained = m
                    .observe(s, r)
                    .map_err(|e| format!("t = {:.4} s: {e}", r.time));
            }
            progress(s);
        });
        let failure = match (run, contained) {
            (Err(e), _) => Some(e.to_string()),
            (Ok(_), Err(e)) => Some(e),
            (Ok(_), Ok(())) => None,
        };
        Outcome {
            ledger: sim.energy_ledger().expect("the ledger was started"),
            particles: sim.particles().len(),
            fluid: sim.particles().fluid().count(),
            monitor: m,
            failure,
            scale,
        }
    }
}
