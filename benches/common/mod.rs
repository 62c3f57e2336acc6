//! Shared by the bench binaries (`benches/step.rs`, `benches/developed.rs`,
//! `benches/hard_cases.rs`): their command-line flags and the pressure solve's share of a
//! step.
#![allow(dead_code)] // each bench uses a part

use std::time::Duration;

/// The value after `flag` on the command line (`cargo bench --bench NAME -- FLAG VALUE`).
pub fn flag_value<'a>(args: &'a [String], flag: &str) -> Option<&'a String> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|k| args.get(k + 1))
}

/// Every value given after `flag` (`--set A=1 --set B=2`), in order.
pub fn flag_values(args: &[String], flag: &str) -> Vec<String> {
    args.iter()
        .zip(args.iter().skip(1))
        .filter(|(f, _)| *f == flag)
        .map(|(_, v)| v.clone())
        .collect()
}

/// Time spent in the pressure solve, out of `Simulation::stage_timings`.
pub fn solve_time(stages: &[(String, Duration)]) -> Duration {
    stages
        .iter()
        .filter(|(name, _)| name.starts_with("pressure solve"))
        .map(|(_, d)| *d)
        .sum()
}
