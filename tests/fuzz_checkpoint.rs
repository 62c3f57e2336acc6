//! Fuzzing the checkpoint reader (issue 9, items 3 and 4) with proptest. A checkpoint is a
//! file a user hands to `isph-r resume`, so it is input like any other: whatever its bytes,
//! decoding gives a checkpoint or an error, never a panic, and a checkpoint that decodes
//! rebuilds a simulation or is refused, and that simulation steps or stops with an error.
//!
//! The checksum refuses almost every damaged file before its fields are read, so the damage
//! here is *re-sealed*: after the bytes are changed the body length and the CRC-32 are
//! written again, as a file crafted by hand would have them. That reaches the field parser
//! (counts, indices, flags, text) and, for damage to the particle columns, the solver with
//! positions, velocities and pressures that no run made (NaN, infinities, huge values).
//!
//! The number of inputs per property is `PROPTEST_CASES` (default here 256 for the parser,
//! a quarter of that for the properties that build and step a simulation), drawn from a fixed
//! seed unless `PROPTEST_RNG_SEED` gives another (`tests/common/fuzz.rs`).

mod common;

use common::checkpoint_bytes::{Fields, seal};
use isph_r::Simulation;
use isph_r::case;
use isph_r::checkpoint::{self, Checkpoint};
use proptest::prelude::*;
use proptest::sample::Index;
use std::path::Path;
use std::sync::OnceLock;

/// A coarse flume with a moving piston, a few steps in: about 62 kB of checkpoint.
fn seed() -> &'static (Vec<u8>, Layout) {
    static SEED: OnceLock<(Vec<u8>, Layout)> = OnceLock::new();
    SEED.get_or_init(|| {
        let set: Vec<String> = [
            "particles.spacing=0.05",
            "tank.length=2.0",
            "fluid_block.0.x=[0.1, 2.0]",
            "sensor.0.x=1.0",
            "output.snapshots=[]",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let mut sim =
            Simulation::new(case::load(Path::new("cases/solitary_flume.toml"), &set).unwrap());
        sim.run_until(0.05, |_, _| {}).unwrap();
        let bytes = checkpoint::encode(&sim, None).unwrap();
        let ck = checkpoint::decode(&bytes).unwrap();
        let layout = Layout::of(&bytes, &ck);
        (bytes, layout)
    })
}

/// Where the parts of a version 2 checkpoint lie.
#[derive(Debug)]
struct Layout {
    /// The first byte of the particle columns.
    columns: usize,
    /// Particles.
    n: usize,
}

impl Layout {
    fn of(bytes: &[u8], ck: &Checkpoint) -> Self {
        let f = Fields::of(bytes);
        let n = ck.particles.len();
        let columns = f.columns();
        assert_eq!(
            bytes.len(),
            columns + 78 * n + 4 * ck.particles.piston.len() + 4
        );
        Self { columns, n }
    }
}

/// Byte-level damage inside `[from, to)` of the file.
#[derive(Debug, Clone)]
enum Damage {
    Set(Index, u8),
    Word(Index, u64),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Damage::Set(i, b)),
        (
            any::<Index>(),
            prop_oneof![
                Just(0u64),
                Just(u64::MAX),
                Just(u32::MAX as u64),
                Just(f64::NAN.to_bits()),
                Just(f64::INFINITY.to_bits()),
                Just((-1.0f64).to_bits()),
                any::<u64>()
            ]
        )
            .prop_map(|(i, w)| Damage::Word(i, w)),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..9))
            .prop_map(|(i, v)| Damage::Insert(i, v)),
        (any::<Index>(), 1..16usize).prop_map(|(i, n)| Damage::Delete(i, n)),
    ]
}

fn apply(bytes: &mut Vec<u8>, from: usize, to: usize, d: &Damage) {
    let at = |i: &Index| from + i.index(to - from);
    match d {
        Damage::Set(i, b) => {
            let k = at(i);
            bytes[k] = *b;
        }
        Damage::Word(i, w) => {
            let k = at(i).min(bytes.len() - 8);
            bytes[k..k + 8].copy_from_slice(&w.to_le_bytes());
        }
        Damage::Insert(i, v) => {
            let k = at(i);
            bytes.splice(k..k, v.iter().copied());
        }
        Damage::Delete(i, n) => {
            let k = at(i);
            let end = (k + n).min(bytes.len() - 4);
            bytes.drain(k..end);
        }
    }
}

/// Decodes `bytes`; what decodes must encode to bytes that decode to the same encoding.
fn decode_checked(bytes: &[u8]) -> Option<Checkpoint> {
    match checkpoint::decode(bytes) {
        Ok(ck) => {
            let again = ck.to_bytes();
            let back = checkpoint::decode(&again).expect("an encoding of ours does not decode");
            assert!(back.to_bytes() == again, "encode ∘ decode is not stable");
            Some(ck)
        }
        Err(e) => {
            assert!(!e.to_string().is_empty());
            None
        }
    }
}

/// Rebuilds and steps what `ck` holds: every outcome is an `Ok` or an `Err`.
fn resume_and_step(ck: &Checkpoint) {
    let Ok((mut sim, _warnings)) = ck.simulation(None) else {
        return;
    };
    let t = sim.time();
    // a handful of steps: a bad state is caught by the step's checks, not by a panic
    let _ = sim
        .run_until(t + 0.02, |_, _| {})
        .map_err(|e| e.to_string());
}

#[test]
fn the_seed_decodes_and_resumes() {
    let (bytes, layout) = seed();
    assert!(layout.n > 100, "{layout:?}");
    let ck = decode_checked(bytes).expect("the seed does not decode");
    assert!(ck.to_bytes() == *bytes);
    let (mut sim, warnings) = ck.simulation(None).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let t = sim.time();
    sim.run_until(t + 0.02, |_, _| {}).unwrap();
}

proptest! {
    #![proptest_config(common::fuzz::config(256, 1))]

    /// Damage to the header and the scalar fields (the counts, flags and the case text's
    /// length among them), re-sealed.
    #[test]
    fn damaged_fields_decode_or_are_refused(ds in prop::collection::vec(damage(), 1..4)) {
        let (good, layout) = seed();
        let mut bytes = good.clone();
        for d in &ds {
            let to = (layout.columns + 64).min(bytes.len() - 4);
            apply(&mut bytes, 20, to, d);
        }
        seal(&mut bytes);
        decode_checked(&bytes);
    }

    /// Anything after the magic, sealed or not.
    #[test]
    fn arbitrary_bytes_after_the_magic_are_refused(
        tail in prop::collection::vec(any::<u8>(), 0..256),
        sealed in any::<bool>(),
    ) {
        let mut bytes = checkpoint::MAGIC.to_vec();
        bytes.extend_from_slice(&tail);
        if sealed {
            seal(&mut bytes);
        }
        prop_assert!(checkpoint::decode(&bytes).is_err());
    }
}

proptest! {
    #![proptest_config(common::fuzz::config(256, 4))]

    /// Damage to the scalar fields and the particle columns without changing their length
    /// (so the file still decodes, with values no run made), re-sealed, then resumed and
    /// stepped.
    #[test]
    fn a_crafted_state_resumes_or_is_refused_and_steps_or_stops(
        ds in prop::collection::vec(
            (any::<Index>(), prop_oneof![
                Just(f64::NAN),
                Just(f64::INFINITY),
                Just(f64::NEG_INFINITY),
                Just(1e300),
                Just(-1e-300),
                Just(0.0),
                -10.0..10.0f64,
            ]),
            1..6,
        ),
        in_fields in any::<bool>(),
    ) {
        let (good, layout) = seed();
        let mut bytes = good.clone();
        // the time, the step, the last time step, the two counts and Δx; or pos, vel and p
        let base = Fields::of(good).time();
        let fields = [base, base + 8, base + 17, base + 25, base + 33, base + 41];
        for (i, x) in &ds {
            let k = if in_fields {
                fields[i.index(fields.len())]
            } else {
                layout.columns + 8 * i.index(5 * layout.n)
            };
            bytes[k..k + 8].copy_from_slice(&x.to_bits().to_le_bytes());
        }
        seal(&mut bytes);
        if let Some(ck) = decode_checked(&bytes) {
            resume_and_step(&ck);
        }
    }
}
