//! Fuzzing the decoders of incoming input (issue 9, item 4) with proptest: the CDR decoder of
//! `isph_msgs/PistonCommand` (the message a ROS 2 piston topic carries) on arbitrary bytes
//! and on mutated valid encodings, every decoded command then pushed into a `Commanded`
//! trajectory; and the piston time-series CSV reader on arbitrary and mutated text. Nothing
//! may panic: bytes either decode or give an `Err`; a command is accepted or refused with an
//! `Err`; an accepted trajectory of physical commands moves the piston to finite places.
//!
//! Seeds: `tests/fuzz_corpus/piston_command/*.bin` (valid encodings in both byte orders, and
//! damaged ones) and `tests/fuzz_corpus/case/*.csv`, each also checked as it is. The number of
//! inputs per property is `PROPTEST_CASES` (default here 256, well under a second), drawn from a
//! fixed seed (`tests/common/fuzz.rs`); a longer campaign with new inputs:
//! `PROPTEST_RNG_SEED=$(date +%s) PROPTEST_CASES=200000 cargo test --release --test fuzz_msgs`. Failures
//! are saved to `tests/fuzz_msgs.proptest-regressions` (keep it: it is replayed first).

#[path = "common/fuzz.rs"]
mod fuzz;

use isph_r::msgs::{self, PistonCommand, Time};
use isph_r::wavemaker::{Command, Commanded, Hold, PistonMotion, TimeSeries};
use proptest::prelude::*;
use proptest::sample::Index;

fn corpus(ext: &str, dir: &str) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no seeds in {dir}");
    v
}

fn commands() -> Vec<(String, Vec<u8>)> {
    corpus("bin", "tests/fuzz_corpus/piston_command")
}

/// What a front end does with a piston message: the command it stands for.
fn command_of(m: &PistonCommand) -> Command {
    Command {
        t: m.stamp.as_secs(),
        x: m.position,
        u: Some(m.velocity),
    }
}

/// Decodes `bytes`; whatever decodes is pushed into trajectories of both kinds, with and
/// without a speed limit, after a first valid command. Returns the decoded message.
fn feed(bytes: &[u8]) -> Option<PistonCommand> {
    let m = msgs::from_cdr::<PistonCommand>(bytes)
        .map_err(|e| e.to_string())
        .ok()?;
    for hold in [Hold::Position, Hold::Extrapolate] {
        for limit in [f64::INFINITY, 0.5] {
            let mut c = Commanded::new(hold).with_max_speed(limit);
            let first = Command {
                t: 0.001,
                x: 0.0,
                u: None,
            };
            c.push(first).unwrap();
            match c.push(command_of(&m)) {
                Ok(()) => {
                    let _ = c.state(m.stamp.as_secs());
                    let _ = c.state(m.stamp.as_secs() + 1.0);
                }
                Err(e) => {
                    let _ = e.to_string();
                    assert_eq!(
                        c.last(),
                        Some(first),
                        "a refused command changed the motion"
                    );
                }
            }
        }
    }
    Some(m)
}

fn message() -> impl Strategy<Value = PistonCommand> {
    let real = prop_oneof![
        any::<f64>(),
        -2.0..2.0f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(0.0)
    ];
    (
        any::<i32>(),
        any::<u32>(),
        real.clone(),
        real.clone(),
        prop::collection::vec(real, 0..3),
    )
        .prop_map(
            |(sec, nanosec, position, velocity, acceleration)| PistonCommand {
                stamp: Time { sec, nanosec },
                position,
                velocity,
                acceleration,
            },
        )
}

/// Byte-level damage: flip, overwrite, insert, delete, truncate.
#[derive(Debug, Clone)]
enum Damage {
    Flip(Index, u8),
    Set(Index, u8),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
    Truncate(Index),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<Index>(), 1..=255u8).prop_map(|(i, b)| Damage::Flip(i, b)),
        (
            any::<Index>(),
            prop_oneof![Just(0u8), Just(0xff), Just(0x7f), any::<u8>()]
        )
            .prop_map(|(i, b)| Damage::Set(i, b)),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..9))
            .prop_map(|(i, v)| Damage::Insert(i, v)),
        (any::<Index>(), 1..8usize).prop_map(|(i, n)| Damage::Delete(i, n)),
        any::<Index>().prop_map(Damage::Truncate),
    ]
}

fn apply(bytes: &mut Vec<u8>, d: &Damage) {
    if bytes.is_empty() {
        return;
    }
    let at = |i: &Index| i.index(bytes.len());
    match d {
        Damage::Flip(i, b) => {
            let k = at(i);
            bytes[k] ^= b;
        }
        Damage::Set(i, b) => {
            let k = at(i);
            bytes[k] = *b;
        }
        Damage::Insert(i, v) => {
            let k = at(i);
            bytes.splice(k..k, v.iter().copied());
        }
        Damage::Delete(i, n) => {
            let k = at(i);
            let end = (k + n).min(bytes.len());
            bytes.drain(k..end);
        }
        Damage::Truncate(i) => {
            let k = at(i);
            bytes.truncate(k);
        }
    }
}

/// Two runners made from the fuzz tests' configuration draw the same inputs, so a test run
/// gives the same verdict each time on the same code (proptest's own default seed is random).
#[test]
fn the_fuzz_inputs_are_the_same_on_every_run() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let draw = || {
        let mut runner = TestRunner::new(fuzz::config(1, 1));
        proptest::collection::vec(any::<u64>(), 8)
            .new_tree(&mut runner)
            .unwrap()
            .current()
    };
    assert_eq!(draw(), draw());
}

#[test]
fn every_seed_message_decodes_or_is_refused() {
    let mut decoded = 0;
    for (name, bytes) in commands() {
        let m = feed(&bytes);
        decoded += m.is_some() as usize;
        if name.contains("valid_") {
            let m = m
                .as_ref()
                .unwrap_or_else(|| panic!("{name} does not decode"));
            assert!(m.position.is_finite(), "{name}");
        }
        if name.contains("truncated") || name.contains("short") || name.contains("header_only") {
            assert!(m.is_none(), "{name} decoded: {m:?}");
        }
    }
    assert!(
        decoded >= 3,
        "too few seeds decode to exercise the trajectory"
    );
}

#[test]
fn every_seed_piston_csv_loads_or_names_the_row() {
    for (name, bytes) in corpus("csv", "tests/fuzz_corpus/case") {
        let text = String::from_utf8(bytes).unwrap();
        match TimeSeries::from_csv_str(&text) {
            Ok(ts) => assert!(!name.contains("unsorted"), "{name} loaded: {ts:?}"),
            Err(e) => assert!(e.to_string().contains("row"), "{name}: {e}"),
        }
    }
}

proptest! {
    #![proptest_config(fuzz::config(256, 1))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..96)) {
        feed(&bytes);
    }

    #[test]
    fn arbitrary_bytes_after_a_valid_header_never_panic(
        le in any::<bool>(),
        body in prop::collection::vec(any::<u8>(), 0..96),
    ) {
        let mut bytes = vec![0, le as u8, 0, 0];
        bytes.extend(body);
        feed(&bytes);
    }

    #[test]
    fn valid_encodings_round_trip(m in message()) {
        let bytes = msgs::to_cdr(&m).unwrap();
        let back = feed(&bytes).expect("a valid encoding does not decode");
        // bit for bit, NaN included
        prop_assert_eq!(back.stamp, m.stamp);
        prop_assert_eq!(back.position.to_bits(), m.position.to_bits());
        prop_assert_eq!(back.velocity.to_bits(), m.velocity.to_bits());
        prop_assert_eq!(
            back.acceleration.iter().map(|a| a.to_bits()).collect::<Vec<_>>(),
            m.acceleration.iter().map(|a| a.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn damaged_encodings_never_panic(
        seed in any::<Index>(),
        m in message(),
        use_seed in any::<bool>(),
        damage in prop::collection::vec(damage(), 1..4),
    ) {
        let seeds = commands();
        let mut bytes = if use_seed {
            seeds[seed.index(seeds.len())].1.clone()
        } else {
            msgs::to_cdr(&m).unwrap()
        };
        for d in &damage {
            apply(&mut bytes, d);
        }
        feed(&bytes);
    }

    #[test]
    fn a_trajectory_of_physical_commands_stays_finite(
        steps in prop::collection::vec((1e-4..0.5f64, -2.0..2.0f64, prop::option::of(-5.0..5.0f64)), 1..20),
        hold in prop_oneof![Just(Hold::Position), Just(Hold::Extrapolate)],
        probes in prop::collection::vec(0.0..20.0f64, 1..8),
    ) {
        let mut c = Commanded::new(hold).with_max_speed(4.0);
        let mut t = 0.0;
        for (dt, x, u) in steps {
            t += dt;
            let bytes = msgs::to_cdr(&PistonCommand {
                stamp: Time::from_secs(t),
                position: x,
                velocity: u.unwrap_or(0.0),
                acceleration: vec![],
            }).unwrap();
            let m = msgs::from_cdr::<PistonCommand>(&bytes).unwrap();
            let _ = c.push(command_of(&m));
        }
        for p in probes {
            let s = c.state(p);
            prop_assert!(s.x.is_finite() && s.u.is_finite() && s.a.is_finite(), "{s:?} at t = {p}");
        }
    }

    #[test]
    fn piston_csv_never_panics(
        rows in prop::collection::vec(
            prop_oneof![
                "[-0-9.eE+]{0,8},[-0-9.eE+]{0,8}(,[-0-9.eE+]{0,8})?",
                "(nan|inf|-inf|1e308|0),(nan|inf|0|1e-308)",
                "#[ -~]{0,20}",
                "\\PC{0,20}",
            ],
            0..12,
        ),
        header in prop_oneof![Just("t,x,u"), Just("t,x"), Just("t_s,x_m"), Just("a,b,c,d"), Just("")],
    ) {
        let text = format!("{header}\n{}", rows.join("\n"));
        match TimeSeries::from_csv_str(&text) {
            Ok(ts) => {
                // what loads is a usable motion
                let t0 = ts.start_time();
                prop_assert!(ts.state(t0).x.is_finite());
                let _ = ts.max_speed();
            }
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
}
