//! The proptest configuration of the fuzz tests (`tests/fuzz_*.rs`).
//!
//! A test run must give the same verdict every time it runs on the same code, so the inputs
//! are drawn from a fixed seed unless `PROPTEST_RNG_SEED` names another one: CI and
//! `cargo test` try the same inputs each run (a failure is reproduced by running again), and a
//! campaign that looks for new failures sets its own seed and count, for example
//! `PROPTEST_RNG_SEED=$(date +%s) PROPTEST_CASES=4000 cargo test --release --test fuzz_checkpoint`.
//! proptest prints the seed of a failing run's inputs and saves the shrunk input in
//! `tests/<name>.proptest-regressions`, which is replayed first on every run.

use proptest::test_runner::{Config, RngSeed};

/// The seed the tests' inputs are drawn from when `PROPTEST_RNG_SEED` is not set.
pub const SEED: u64 = 0x1579_4a5e_2026_1218;

/// `default_cases` inputs per property (or `PROPTEST_CASES`, divided by `divide`), drawn from
/// [`SEED`] (or `PROPTEST_RNG_SEED`).
pub fn config(default_cases: u32, divide: u32) -> Config {
    // `Config::default()` reads PROPTEST_CASES and PROPTEST_RNG_SEED from the environment
    let from_env = Config::default();
    let cases = std::env::var_os("PROPTEST_CASES").map_or(default_cases, |_| from_env.cases);
    let rng_seed = match from_env.rng_seed {
        RngSeed::Random => RngSeed::Fixed(SEED),
        fixed => fixed,
    };
    Config {
        cases: (cases / divide).max(1),
        rng_seed,
        ..from_env
    }
}
