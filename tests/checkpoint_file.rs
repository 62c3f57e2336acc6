//! Checkpoint files (issue 9, item 3): a run saved to disk and resumed continues bit for bit
//! as the run not interrupted; a damaged, cut, foreign or mismatched checkpoint is refused
//! with an error naming what is wrong. Through the library (`isph_r::checkpoint`) and the
//! command line (`run --checkpoint-every`, `resume`).

mod common;

use common::checkpoint_bytes::{Fields, seal};
use isph_r::Simulation;
use isph_r::case;
use isph_r::checkpoint::{self, Checkpoint, CheckpointError};
use isph_r::particles::Kind;
use isph_r::wavemaker::{Command as PistonCommand, Commanded, Hold};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

const BIN: &str = env!("CARGO_BIN_EXE_isph-r");

/// The coarse solitary flume of tests/checkpoint.rs: a moving piston, shifting and a gauge.
const FLUME: [&str; 5] = [
    "particles.spacing=0.025",
    "tank.length=2.0",
    "fluid_block.0.x=[0.1, 2.0]",
    "sensor.0.x=1.0",
    "output.snapshots=[]",
];

fn flume() -> Simulation {
    let set: Vec<String> = FLUME.iter().map(|s| s.to_string()).collect();
    Simulation::new(case::load(Path::new("cases/solitary_flume.toml"), &set).unwrap())
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph_r_ckpt_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Steps to `t`, returning each step's (time, gauge reading) as bits.
fn run_to(sim: &mut Simulation, t: f64) -> Vec<(u64, u64)> {
    let mut rows = Vec::new();
    sim.run_until(t, |_, r| {
        rows.push((r.time.to_bits(), r.readings[0].unwrap().to_bits()));
    })
    .unwrap();
    rows
}

#[test]
fn a_run_resumed_from_a_file_is_bit_identical() {
    let (t1, t2) = (0.3, 0.6);
    // A: straight through (landing on t1 as a checkpointing run does)
    let mut a = flume();
    run_to(&mut a, t1);
    let a_rows = run_to(&mut a, t2);
    // B: to t1, to disk, read back into a fresh simulation, on to t2
    let mut b = flume();
    run_to(&mut b, t1);
    let dir = scratch("lib");
    let file = dir.join("checkpoint.bin");
    let size = checkpoint::write(&b, None, &file).unwrap();
    assert_eq!(size, std::fs::metadata(&file).unwrap().len());
    assert!(
        !dir.join("checkpoint.bin.tmp").exists(),
        "the temporary file is left"
    );
    drop(b);
    let ck = checkpoint::read(&file).unwrap();
    assert_eq!(ck.time, t1);
    let (mut resumed, warnings) = ck.simulation(None).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(resumed.time(), t1);
    let b_rows = run_to(&mut resumed, t2);
    assert!(a_rows.len() > 10, "too few steps after t1 to mean anything");
    assert!(a_rows == b_rows, "the sensor rows after t1 differ");
    // every column, the time, the step and the last time step, as bits
    let (ea, eb) = (
        checkpoint::encode(&a, None).unwrap(),
        checkpoint::encode(&resumed, None).unwrap(),
    );
    assert!(ea == eb, "the state at t2 differs");
    // and what was read back is what was saved
    let again = checkpoint::decode(&ea).unwrap();
    assert!(
        again.to_bytes() == ea,
        "decode + encode is not the identity"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bytes` (a version 2 checkpoint) as version 1 wrote it: without the count of floating
/// particles anchored, which follows the LU fall-back count.
fn as_version_1(bytes: &[u8]) -> Vec<u8> {
    let at = Fields::of(bytes).anchored();
    let mut v1 = [&bytes[..at], &bytes[at + 8..]].concat();
    v1[8..12].copy_from_slice(&1u32.to_le_bytes());
    seal(&mut v1);
    v1
}

/// The count of floating particles anchored is part of the saved state, so a resumed run's
/// summary gives the whole run's count; a version 1 file, which did not record it, still
/// resumes, and says that its count starts again at 0.
#[test]
fn the_anchored_count_is_saved_and_a_version_1_checkpoint_still_resumes() {
    let mut sim = flume();
    sim.run_until(0.05, |_, _| {}).unwrap();
    let mut ck = Checkpoint::of(&sim, None).unwrap();
    assert_eq!(ck.format_version, checkpoint::VERSION);
    ck.floating_particles_anchored = 3;
    let bytes = ck.to_bytes();
    let back = checkpoint::decode(&bytes).unwrap();
    assert_eq!(back.floating_particles_anchored, 3);
    let (resumed, warnings) = back.simulation(None).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(resumed.floating_particles_anchored(), 3);
    assert_eq!(
        Checkpoint::of(&resumed, None)
            .unwrap()
            .floating_particles_anchored,
        3
    );

    let old = checkpoint::decode(&as_version_1(&bytes)).unwrap();
    assert_eq!(old.format_version, 1);
    assert_eq!(old.floating_particles_anchored, 0);
    assert_eq!((old.time, old.step), (back.time, back.step));
    assert!(old.particles.pos == back.particles.pos && old.particles.p == back.particles.p);
    let (from_old, warnings) = old.simulation(None).unwrap();
    assert!(
        warnings.iter().any(|w| w.contains("format version 1")),
        "{warnings:?}"
    );
    assert_eq!(from_old.floating_particles_anchored(), 0);
    assert!(
        checkpoint::encode(&from_old, None).unwrap() == checkpoint::encode(&sim, None).unwrap(),
        "the version 1 file did not restore the state"
    );
}

#[test]
fn damaged_cut_and_foreign_checkpoints_are_refused_naming_what_is_wrong() {
    let mut sim = flume();
    sim.run_until(0.05, |_, _| {}).unwrap();
    let good = checkpoint::encode(&sim, Some(0.05)).unwrap();
    assert!(checkpoint::decode(&good).is_ok());
    let mut flipped = good.clone();
    let mid = good.len() / 2;
    flipped[mid] ^= 0x40;
    let mut version = good.clone();
    version[8] = 7;
    let mut longer = good.clone();
    longer.extend_from_slice(b"junk");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("half", good[..mid].to_vec(), "truncated"),
        ("no checksum", good[..good.len() - 4].to_vec(), "truncated"),
        ("header only", good[..10].to_vec(), "truncated"),
        ("flipped", flipped, "damaged"),
        ("version", version, "version 7"),
        ("trailing", longer, "after its end"),
        ("empty", Vec::new(), "not an isph-r checkpoint"),
        (
            "text",
            b"time,gauge\n0.1,0.2\n".to_vec(),
            "not an isph-r checkpoint",
        ),
    ];
    for (what, bytes, says) in cases {
        let e = checkpoint::decode(&bytes).unwrap_err().to_string();
        assert!(e.contains(says), "{what}: {e}");
    }
}

#[test]
fn a_checkpoint_that_does_not_fit_its_case_is_refused() {
    let mut sim = flume();
    sim.run_until(0.05, |_, _| {}).unwrap();
    let ck = Checkpoint::of(&sim, None).unwrap();

    // a particle of another kind: the scene the case builds has another layout
    let mut fewer = ck.clone();
    fewer.particles.kind[0] = match fewer.particles.kind[0] {
        Kind::Fluid => Kind::Wall,
        _ => Kind::Fluid,
    };
    let bytes = fewer.to_bytes();
    let e = checkpoint::decode(&bytes)
        .unwrap()
        .simulation(None)
        .err()
        .expect("it was accepted");
    assert!(matches!(e, CheckpointError::Mismatch(_)), "{e:?}");
    assert!(e.to_string().contains("particles"), "{e}");

    // a case that builds another scene than the one saved
    let mut other = ck.clone();
    other.case_toml = other.case_toml.replace("spacing = 0.025", "spacing = 0.02");
    assert_ne!(other.case_toml, ck.case_toml, "the spacing was not found");
    let e = checkpoint::decode(&other.to_bytes())
        .unwrap()
        .simulation(None)
        .err()
        .expect("it was accepted");
    assert!(matches!(e, CheckpointError::SceneChanged { .. }), "{e:?}");

    // a case that no longer loads names its problem
    let mut broken = ck.clone();
    broken.case_toml = broken
        .case_toml
        .replace("spacing = 0.025", "spacing = -1.0");
    let e = checkpoint::decode(&broken.to_bytes())
        .unwrap()
        .simulation(None)
        .err()
        .expect("it was accepted");
    assert!(e.to_string().contains("particles.spacing"), "{e}");

    // an index column pointing past the particles
    let mut bad = ck.clone();
    bad.particles.parent[0] = u32::MAX;
    let e = checkpoint::decode(&bad.to_bytes()).unwrap_err().to_string();
    assert!(e.contains("parent[0]"), "{e}");
}

/// A file made by hand can hold what no run writes: each such state is refused with its
/// reason, on reading or on resuming, rather than hanging the run (a zero step) or asking
/// the cell grid for a cell per centimetre up to a far-away particle.
#[test]
fn a_state_no_run_makes_is_refused_with_its_reason() {
    let mut sim = flume();
    sim.run_until(0.05, |_, _| {}).unwrap();
    let ck = Checkpoint::of(&sim, None).unwrap();
    let ps = &ck.particles;
    let fluid = ps.fluid().next().unwrap();
    let wall = (0..ps.len())
        .find(|&i| ps.kind[i] == Kind::Wall && !ps.piston.contains(&(i as u32)))
        .unwrap();
    type Edit = fn(&mut Checkpoint, usize, usize);
    let on_reading: [(&str, Edit, &str); 4] = [
        (
            "zero step",
            |c, _, _| c.dt_prev = Some(0.0),
            "last time step is 0 s",
        ),
        (
            "negative interval",
            |c, _, _| c.checkpoint_every = Some(-1.0),
            "checkpoint interval is -1 s",
        ),
        (
            "NaN velocity",
            |c, f, _| c.particles.vel[f][1] = f64::NAN,
            "vel of particle",
        ),
        (
            "infinite pressure",
            |c, f, _| c.particles.p[f] = f64::INFINITY,
            "p of particle",
        ),
    ];
    for (what, edit, says) in on_reading {
        let mut c = ck.clone();
        edit(&mut c, fluid, wall);
        let e = checkpoint::decode(&c.to_bytes()).unwrap_err().to_string();
        assert!(e.contains(says), "{what}: {e}");
    }
    let on_resuming: [(&str, Edit, &str); 3] = [
        (
            "moved wall",
            |c, _, w| c.particles.pos[w][0] += 0.01,
            "Wall particle",
        ),
        (
            "water below the floor",
            |c, f, _| c.particles.pos[f][1] = -1.0,
            "not inside this tank",
        ),
        (
            "water far above",
            |c, f, _| c.particles.pos[f][1] = 1e6,
            "tank sizes above the tank",
        ),
    ];
    for (what, edit, says) in on_resuming {
        let mut c = ck.clone();
        edit(&mut c, fluid, wall);
        let e = checkpoint::decode(&c.to_bytes())
            .unwrap()
            .simulation(None)
            .err()
            .unwrap_or_else(|| panic!("{what}: it was accepted"));
        assert!(matches!(e, CheckpointError::Mismatch(_)), "{what}: {e:?}");
        assert!(e.to_string().contains(says), "{what}: {e}");
    }
}

#[test]
fn an_externally_commanded_piston_is_not_checkpointed() {
    let mut sim = flume();
    let mut motion = Commanded::new(Hold::Position);
    motion
        .push(PistonCommand {
            t: 0.01,
            x: 0.001,
            u: None,
        })
        .unwrap();
    sim.set_piston_motion(Arc::new(motion)).unwrap();
    let e = checkpoint::encode(&sim, None).unwrap_err();
    assert!(matches!(e, CheckpointError::ExternalPiston), "{e:?}");
    assert!(e.to_string().contains("from outside"), "{e}");
}

fn isph(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn run_cli(out: &Path, end: &str, every: &str) -> Output {
    let end = format!("time.end={end}");
    let mut args = vec![
        "run",
        "cases/solitary_flume.toml",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        every,
        "--set",
        &end,
    ];
    for s in FLUME {
        args.extend(["--set", s]);
    }
    isph(&args)
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The data rows of a sensors.csv after time `t`.
fn rows_after(csv: &str, t: f64) -> Vec<&str> {
    csv.lines()
        .skip(1)
        .filter(|l| l.split(',').next().unwrap().parse::<f64>().unwrap() > t)
        .collect()
}

#[test]
fn run_checkpoint_and_resume_through_the_command_line() {
    let d = scratch("cli");
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    // A: straight to 0.4 s, checkpointing every 0.1 s (it ends with a checkpoint at 0.4 s)
    ok(&run_cli(&a, "0.4", "0.1"), "run A");
    // B: the same to 0.2 s, then resumed to 0.4 s in its own directory
    ok(&run_cli(&b, "0.2", "0.1"), "run B");
    let at_t1 = d.join("b_at_0.2.bin");
    std::fs::copy(b.join("checkpoint.bin"), &at_t1).unwrap();
    let b_csv_t1 = std::fs::read_to_string(b.join("sensors.csv")).unwrap();
    let o = isph(&[
        "resume",
        b.join("checkpoint.bin").to_str().unwrap(),
        "--until",
        "0.4",
        "--quiet",
    ]);
    ok(&o, "resume B");
    // the final states are the same file, byte for byte (case, time, step, every column)
    let (ca, cb) = (
        std::fs::read(a.join("checkpoint.bin")).unwrap(),
        std::fs::read(b.join("checkpoint.bin")).unwrap(),
    );
    assert_eq!(checkpoint::decode(&ca).unwrap().time, 0.4);
    assert!(ca == cb, "the checkpoints at 0.4 s differ");
    // B's sensors.csv continued its own rows: the whole file is A's
    let (sa, sb) = (
        std::fs::read_to_string(a.join("sensors.csv")).unwrap(),
        std::fs::read_to_string(b.join("sensors.csv")).unwrap(),
    );
    assert!(rows_after(&sa, 0.2).len() > 5, "too few rows after 0.2 s");
    assert!(sb.starts_with(&b_csv_t1), "the rows before 0.2 s changed");
    assert_eq!(
        sa, sb,
        "the continued sensors.csv differs from the straight run's"
    );
    let summary = std::fs::read_to_string(b.join("summary.json")).unwrap();
    assert!(summary.contains("\"resumed_from\": 0.2"), "{summary}");

    // resumed into a new directory: the header and the rows after the checkpoint
    let o = isph(&[
        "resume",
        at_t1.to_str().unwrap(),
        "--until",
        "0.4",
        "--quiet",
        "--out",
        c.to_str().unwrap(),
    ]);
    ok(&o, "resume C");
    let sc = std::fs::read_to_string(c.join("sensors.csv")).unwrap();
    assert_eq!(sc.lines().next(), sa.lines().next(), "header");
    assert_eq!(rows_after(&sc, 0.0), rows_after(&sa, 0.2));

    // an interrupted run: B's rows past its checkpoint are written again, not doubled
    let mut cut = b_csv_t1.clone();
    cut.push_str(rows_after(&sa, 0.2)[0]);
    cut.push('\n');
    let e = d.join("e");
    std::fs::create_dir_all(&e).unwrap();
    std::fs::write(e.join("sensors.csv"), &cut).unwrap();
    let ce = e.join("checkpoint.bin");
    std::fs::copy(&at_t1, &ce).unwrap();
    ok(
        &isph(&["resume", ce.to_str().unwrap(), "--until", "0.4", "--quiet"]),
        "resume E",
    );
    assert_eq!(std::fs::read_to_string(e.join("sensors.csv")).unwrap(), sa);

    // an --until not after the checkpoint, and a damaged file: exit 2, nothing run
    let o = isph(&["resume", at_t1.to_str().unwrap(), "--until", "0.1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not after the checkpoint's time"));
    let bytes = std::fs::read(&at_t1).unwrap();
    let cut_file = d.join("cut.bin");
    std::fs::write(&cut_file, &bytes[..bytes.len() - 100]).unwrap();
    let o = isph(&[
        "resume",
        cut_file.to_str().unwrap(),
        "--out",
        c.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("truncated") && !err.contains("panicked"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// SIGINT writes the state after the last whole step; resumed, the run ends exactly as the
/// one never interrupted (final checkpoint and sensors.csv byte for byte). The flume as shipped
/// (9690 particles), so the signal comes while the run is still going.
#[test]
fn an_interrupted_run_resumes_to_the_same_bytes() {
    let d = scratch("sigint");
    let (a, b) = (d.join("a"), d.join("b"));
    let args = |out: &Path| {
        vec![
            "run".to_owned(),
            "cases/solitary_flume.toml".into(),
            "--quiet".into(),
            "--out".into(),
            out.display().to_string(),
            "--checkpoint-every".into(),
            "0.1".into(),
            "--set".into(),
            "time.end=1.2".into(),
            "--set".into(),
            "output.snapshots=[]".into(),
        ]
    };
    let mut child = Command::new(BIN)
        .args(args(&b))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // the first periodic checkpoint says the run is stepping
    let t0 = std::time::Instant::now();
    while !b.join("checkpoint.bin").exists() {
        assert!(t0.elapsed().as_secs() < 120, "no checkpoint after 120 s");
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("checkpoint (interrupted)"), "{err}");
    let at = checkpoint::read(&b.join("checkpoint.bin")).unwrap().time;
    assert!(at > 0.0 && at < 1.2, "interrupted at t = {at}");
    let resumed = isph(&[
        "resume",
        b.join("checkpoint.bin").to_str().unwrap(),
        "--quiet",
    ]);
    ok(&resumed, "resume");
    ok(
        &isph(&args(&a).iter().map(String::as_str).collect::<Vec<_>>()),
        "run A",
    );
    for f in ["checkpoint.bin", "sensors.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs after the interruption at t = {at} s");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A failed step writes the last good state; resumed, the run fails again at the same step
/// (nothing of the failure leaks into the checkpoint).
#[test]
fn a_failed_step_leaves_the_last_good_state_as_a_checkpoint() {
    let d = scratch("failed");
    let out = d.join("out");
    // the flow outgrows dt_min after a few dozen steps: "time step … below dt_min"
    let o = isph(&[
        "run",
        "cases/dam_break_square.toml",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        "0.05",
        "--set",
        "particles.spacing=0.0028575",
        "--set",
        "time.dt_max=1e-3",
        "--set",
        "time.dt_min=9.9e-4",
        "--set",
        "output.snapshots=[]",
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("checkpoint (last good state)"), "{err}");
    let ck = checkpoint::read(&out.join("checkpoint.bin")).unwrap();
    let failed = |e: &str| {
        e.lines()
            .find(|l| l.starts_with("error: step "))
            .map(str::to_owned)
            .unwrap_or_else(|| panic!("no failed step in {e}"))
    };
    let first = failed(&err);
    assert!(
        first.contains(&format!("step {} ", ck.step + 1)),
        "the checkpoint (step {}) is not the step before the failure: {first}",
        ck.step
    );
    let o = isph(&[
        "resume",
        out.join("checkpoint.bin").to_str().unwrap(),
        "--quiet",
        "--out",
        d.join("again").to_str().unwrap(),
    ]);
    let again = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{again}");
    assert_eq!(failed(&again), first, "the resumed run fails differently");
    let _ = std::fs::remove_dir_all(&d);
}
