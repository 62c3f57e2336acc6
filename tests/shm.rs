//! The shared-memory path end to end: `isph-r run --shm` in its own process, consumers in
//! others (this test process through the library's consumer API, and a Python script on the
//! PyPI `iceoryx2` bindings with numpy). What a consumer received is compared with the MCAP
//! recording the same run wrote (`--record`, a separate sink fed the same frames, written
//! from the `PointCloud2` message rather than the particle arrays): every cloud, bit for bit.
//!
//! Every test uses its own service prefix (test name + pid), so tests in parallel, and other
//! users of iceoryx2 on the machine, do not share services.

mod common;
use common::shm::{Received, consume, recorded_sensors};
use common::{Cloud, frames, recorded_clouds, same_clouds};
use isph_r::shm::{Consumer, ServiceNames, ShmOptions};
use isph_r::sink::Frame;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_isph-r");
const CASE: &str = "cases/hydrostatic.toml";
/// A coarse still-water tank: about 50 steps, a probe sampled every step.
const SHORT: &[&str] = &[
    "particles.spacing=0.02",
    "time.end=0.25",
    "output.snapshots=[]",
];
/// Queue per consumer large enough that no frame of these runs is dropped even when a
/// consumer is descheduled for a while (the machine is shared); overflow is tested apart.
const BUFFER: usize = 512;

fn python() -> PathBuf {
    let p = std::env::var_os("ISPH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        p.exists(),
        "{}: no Python with the iceoryx2 bindings; run `bash .ci/python-env` (it creates \
         .venv) or set ISPH_PYTHON",
        p.display()
    );
    p
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph_r_shm_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn prefix(name: &str) -> String {
    format!("isph_test/{name}_{}/", std::process::id())
}

fn options() -> ShmOptions {
    ShmOptions {
        buffer: BUFFER,
        ..ShmOptions::default()
    }
}

/// Starts `isph-r run` on `prefix`, recording to `<dir>/run.mcap`.
fn solver(dir: &Path, prefix: &str, overrides: &[&str]) -> Child {
    let mut c = Command::new(BIN);
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", CASE, "--quiet", "--out"])
        .arg(dir.join("out"))
        .arg("--record")
        .arg(dir.join("run.mcap"))
        .args(["--shm", "--shm-prefix", prefix, "--shm-buffer"])
        .arg(BUFFER.to_string());
    for o in overrides {
        c.args(["--set", o]);
    }
    c.stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for the solver; its stderr; panics unless it succeeded.
fn finish(child: Child) -> String {
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "solver failed ({}):\n{err}", o.status);
    err
}

/// A consumer in a thread of this process: its connection is made before this returns.
fn consumer_thread(
    prefix: &str,
    progress: Option<mpsc::Sender<usize>>,
) -> std::thread::JoinHandle<Received> {
    consumer_thread_idle(prefix, progress, Duration::from_secs(60))
}

fn consumer_thread_idle(
    prefix: &str,
    progress: Option<mpsc::Sender<usize>>,
    idle: Duration,
) -> std::thread::JoinHandle<Received> {
    common::shm::consumer_thread(prefix, options(), progress, idle)
}

#[test]
fn rust_consumer_receives_every_cloud_and_sensor_sample_as_published() {
    let d = scratch("rust");
    let p = prefix("rust");
    let consumer = consumer_thread(&p, None);
    let err = finish(solver(&d, &p, SHORT));
    let got = consumer.join().unwrap();
    assert!(got.ended, "no end-of-stream event");
    let frames = frames(&d.join("run.mcap"));
    same_clouds(
        &got.clouds,
        &recorded_clouds(&d.join("run.mcap")),
        "Rust consumer",
    );
    assert!(
        err.contains(&format!("published {} clouds", frames.len())),
        "{err}"
    );

    // sensors: every frame in which the probe sampled, with the recorded values
    let want = recorded_sensors(&frames, &["p_bottom".to_string()]);
    assert!(!want.is_empty(), "the probe never sampled");
    assert_eq!(got.sensors, want, "sensor samples");
}

/// Runs the Python consumer on `prefix` writing to `out`; returns it once it is subscribed,
/// with a channel of its stdout lines.
fn python_consumer(prefix: &str, out: &Path) -> (Child, mpsc::Receiver<String>) {
    let mut c = Command::new(python())
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/shm_consumer.py"))
        .args(["--prefix", prefix, "--buffer", &BUFFER.to_string(), "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = c.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    let first = rx.recv_timeout(Duration::from_secs(60));
    assert_eq!(
        first.as_deref(),
        Ok("ready"),
        "Python consumer did not start"
    );
    (c, rx)
}

/// Reads the Python consumer's dump.
fn read_dump(path: &Path) -> Vec<Cloud> {
    let b = std::fs::read(path).unwrap();
    let words: Vec<u64> = b
        .chunks_exact(8)
        .map(|w| u64::from_le_bytes(w.try_into().unwrap()))
        .collect();
    assert_eq!(words.len() * 8, b.len(), "dump of whole words");
    let mut w = words.into_iter();
    let mut clouds = Vec::new();
    while let Some(step) = w.next() {
        let time = f64::from_bits(w.next().unwrap());
        let n = w.next().unwrap() as usize;
        let mut col = || {
            (0..n)
                .map(|_| f64::from_bits(w.next().unwrap()))
                .collect::<Vec<_>>()
        };
        let (x, z, p) = (col(), col(), col());
        clouds.push(Cloud {
            step,
            time,
            x,
            z,
            p,
        });
    }
    clouds
}

#[test]
fn python_consumer_started_first_receives_every_cloud_as_published() {
    let d = scratch("python");
    let p = prefix("python");
    // the Python side creates the services (no solver yet), the solver opens them
    let (py, _lines) = python_consumer(&p, &d.join("py.bin"));
    std::thread::sleep(Duration::from_millis(500));
    finish(solver(&d, &p, SHORT));
    let o = py.wait_with_output().unwrap();
    assert!(o.status.success(), "Python consumer failed: {}", o.status);
    same_clouds(
        &read_dump(&d.join("py.bin")),
        &recorded_clouds(&d.join("run.mcap")),
        "Python consumer",
    );
    // and its sensor samples: the probe on every step it sampled
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("py.bin.sensors.json")).unwrap()).unwrap();
    let frames = frames(&d.join("run.mcap"));
    let names = vec!["p_bottom".to_string()];
    let want: Vec<(u64, f64)> = frames
        .iter()
        .filter_map(|f| Some((f.step, f.readings(&names)[0]?)))
        .collect();
    let got: Vec<(u64, f64)> = s
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["step"].as_u64().unwrap(),
                r["values"]["p_bottom"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(got.len(), want.len(), "sensor samples");
    for ((gs, gv), (ws, wv)) in got.iter().zip(&want) {
        assert_eq!(gs, ws);
        // JSON carries the shortest decimal that round-trips, parsed back here
        assert!(
            (gv - wv).abs() <= 1e-12 * wv.abs(),
            "step {ws}: {gv} vs {wv}"
        );
    }
}

#[test]
fn rust_consumer_started_long_before_the_solver_connects() {
    let d = scratch("first");
    let p = prefix("first");
    let consumer = consumer_thread(&p, None);
    // nothing publishes for a while: the consumer waits on services it created itself
    std::thread::sleep(Duration::from_secs(2));
    finish(solver(&d, &p, SHORT));
    let got = consumer.join().unwrap();
    assert!(got.ended);
    same_clouds(
        &got.clouds,
        &recorded_clouds(&d.join("run.mcap")),
        "consumer started first",
    );
}

/// A run of a few seconds on a shared machine (so a consumer can be killed in its middle).
const LONGER: &[&str] = &[
    "particles.spacing=0.02",
    "time.end=3.0",
    "output.snapshots=[]",
];

#[test]
fn a_killed_consumer_does_not_disturb_the_solver_or_other_consumers() {
    let d = scratch("killed");
    let p = prefix("killed");
    let (mut py, lines) = python_consumer(&p, &d.join("py.bin"));
    let survivor = consumer_thread(&p, None);
    let run = solver(&d, &p, LONGER);
    // SIGKILL the Python consumer once it has taken a few clouds
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let l = lines
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("Python consumer received no clouds");
        if l.starts_with("cloud 5 ") {
            break;
        }
    }
    py.kill().unwrap(); // SIGKILL: no cleanup, samples possibly still borrowed
    py.wait().unwrap();
    let mut run = run;
    assert!(
        run.try_wait().unwrap().is_none(),
        "the solver had finished before the consumer was killed"
    );
    let err = finish(run);
    let got = survivor.join().unwrap();
    let want = recorded_clouds(&d.join("run.mcap"));
    assert!(got.ended);
    same_clouds(&got.clouds, &want, "surviving consumer");
    assert!(
        err.contains(&format!("published {} clouds", want.len())),
        "{err}"
    );
}

#[test]
fn a_solver_restarted_after_sigkill_publishes_on_the_same_services() {
    let d1 = scratch("crash1");
    let d2 = scratch("crash2");
    let p = prefix("crash");
    let (tx, rx) = mpsc::channel();
    let consumer = consumer_thread(&p, Some(tx));
    let mut first = solver(&d1, &p, LONGER);
    let deadline = Instant::now() + Duration::from_secs(120);
    while rx
        .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        .expect("no cloud from the first solver")
        < 5
    {}
    first.kill().unwrap(); // SIGKILL: its node, publisher and samples are left behind
    assert!(!first.wait().unwrap().success());
    // the restarted solver takes over the prefix (one publisher per prefix: a stale one
    // would refuse it) and the consumer that stayed receives its whole run
    finish(solver(&d2, &p, SHORT));
    let got = consumer.join().unwrap();
    assert!(got.ended, "no end event from the restarted solver");
    let restart = got
        .clouds
        .iter()
        .rposition(|c| c.step == 1)
        .expect("no cloud of the restarted run");
    assert!(restart >= 5, "the first run's clouds came first");
    same_clouds(
        &got.clouds[restart..],
        &recorded_clouds(&d2.join("run.mcap")),
        "after the restart",
    );
}

#[test]
fn two_tanks_with_different_prefixes_do_not_collide() {
    let (da, db) = (scratch("tank_a"), scratch("tank_b"));
    let (pa, pb) = (prefix("tank_a"), prefix("tank_b"));
    let (ca, cb) = (consumer_thread(&pa, None), consumer_thread(&pb, None));
    // two resolutions, so the clouds differ in size
    let b_overrides = [
        "particles.spacing=0.025",
        "time.end=0.25",
        "output.snapshots=[]",
    ];
    let (ra, rb) = (solver(&da, &pa, SHORT), solver(&db, &pb, &b_overrides));
    finish(ra);
    finish(rb);
    let (ga, gb) = (ca.join().unwrap(), cb.join().unwrap());
    let (wa, wb) = (
        recorded_clouds(&da.join("run.mcap")),
        recorded_clouds(&db.join("run.mcap")),
    );
    assert_ne!(wa[0].p.len(), wb[0].p.len());
    same_clouds(&ga.clouds, &wa, "tank A");
    same_clouds(&gb.clouds, &wb, "tank B");
}

#[test]
fn a_second_solver_on_a_prefix_in_use_is_refused_clearly() {
    let d = scratch("busy");
    let p = prefix("busy");
    let (tx, rx) = mpsc::channel();
    let watcher = consumer_thread_idle(&p, Some(tx), Duration::from_secs(2));
    let mut hold = solver(&d, &p, LONGER);
    rx.recv_timeout(Duration::from_secs(120))
        .expect("the first solver published nothing");
    let o = Command::new(BIN)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", CASE, "--quiet", "--shm", "--shm-prefix", &p, "--out"])
        .arg(d.join("second"))
        .args(SHORT.iter().flat_map(|s| ["--set", s]))
        .output()
        .unwrap();
    let _ = hold.kill();
    let _ = hold.wait();
    let _ = watcher.join();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("another solver is publishing on this prefix"),
        "{err}"
    );
}

#[test]
fn shm_options_are_checked_on_the_command_line() {
    let o = Command::new(BIN)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", CASE, "--shm", "--shm-prefix", "no_slash"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("must be non-empty and end in '/'"), "{err}");
}

#[test]
fn replay_publishes_the_recorded_clouds() {
    let d = scratch("replay");
    // a recording made without --shm, on a prefix nobody listens to
    finish(solver(&d, &prefix("replay_unused"), SHORT));
    let p = prefix("replay");
    let consumer = consumer_thread(&p, None);
    let o = Command::new(BIN)
        .arg("replay")
        .arg(d.join("run.mcap"))
        .arg("--out")
        .arg(d.join("replay"))
        .args(["--fast", "--shm", "--shm-prefix", &p, "--shm-buffer"])
        .arg(BUFFER.to_string())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = consumer.join().unwrap();
    assert!(got.ended, "no end event from the replay");
    // the replay de-interleaves the recorded PointCloud2 into the same columns
    same_clouds(&got.clouds, &recorded_clouds(&d.join("run.mcap")), "replay");
}

#[test]
fn a_stalled_consumer_loses_the_oldest_clouds_and_never_blocks_the_solver() {
    let d = scratch("overflow");
    let p = prefix("overflow");
    let names = ServiceNames::new(&p).unwrap();
    let small = ShmOptions {
        buffer: 2,
        history: 1,
        ..ShmOptions::default()
    };
    let c = Consumer::connect(&names, &small).unwrap();
    let mut run = Command::new(BIN);
    run.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", CASE, "--quiet", "--out"])
        .arg(d.join("out"))
        .arg("--record")
        .arg(d.join("run.mcap"))
        .args(["--shm", "--shm-prefix", &p, "--shm-buffer", "2"])
        .stderr(Stdio::piped());
    // long enough (≈ 200 steps) that the consumer's first look comes well before the end
    for o in [
        "particles.spacing=0.02",
        "time.end=1.0",
        "output.snapshots=[]",
    ] {
        run.args(["--set", o]);
    }
    let mut run = run.spawn().unwrap();
    // the first cloud, then this consumer stalls (a visualiser stuck drawing)
    let first = loop {
        c.wait(Duration::from_millis(100)).unwrap();
        if let Some(s) = c.next_cloud().unwrap() {
            break s.header().step;
        }
    };
    // the solver is not held back: it finishes while nobody reads
    let deadline = Instant::now() + Duration::from_secs(120);
    while run.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the solver did not finish");
        std::thread::sleep(Duration::from_millis(50));
    }
    let err = finish(run);
    let want = recorded_clouds(&d.join("run.mcap"));
    assert!(
        first + 2 < want.len() as u64,
        "the first look came only at cloud {first} of {}",
        want.len()
    );
    assert!(
        err.contains(&format!("published {} clouds", want.len())),
        "{err}"
    );
    // what was queued meanwhile: only the newest two; the solver overwrote the oldest
    let got = consume(&c, Duration::from_secs(5), None);
    assert!(got.ended);
    same_clouds(
        &got.clouds,
        &want[want.len() - 2..],
        "the consumer that fell behind",
    );
}

#[test]
fn the_loaned_memory_grows_with_the_particle_count() {
    use isph_r::particles::{Kind, Particles};
    use isph_r::shm::ShmPublisher;
    let scene = isph_r::case::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(CASE), &[]).unwrap();
    let names = ServiceNames::new(&prefix("grow")).unwrap();
    let consumer = consumer_thread(names.prefix(), None);
    // sized for 10 particles at first; each cloud needs more than the memory there is
    let mut p = ShmPublisher::create(&names, &scene, options(), 10).unwrap();
    let sizes = [10usize, 200, 5_000, 60_000, 1_000];
    let mut sent = Vec::new();
    for (k, &n) in sizes.iter().enumerate() {
        let mut ps = Particles::default();
        for i in 0..n {
            let x = (i as f64).mul_add(1e-3, k as f64);
            ps.push(Kind::Fluid, [x, -x], 1e-4, [0.0; 2], i as u32);
            ps.p[i] = 1e3 * x + 0.125;
        }
        let f = Frame {
            step: k as u64 + 1,
            time: 0.01 * (k + 1) as f64,
            ..Frame::default()
        };
        p.publish(&f, Some(&ps)).unwrap();
        sent.push(Cloud {
            step: f.step,
            time: f.time,
            x: ps.pos.iter().map(|q| q[0]).collect(),
            z: ps.pos.iter().map(|q| q[1]).collect(),
            p: ps.p.clone(),
        });
    }
    p.close().unwrap();
    let got = consumer.join().unwrap();
    assert!(got.ended);
    let steps = |c: &[Cloud]| c.iter().map(|c| (c.step, c.p.len())).collect::<Vec<_>>();
    assert_eq!(steps(&got.clouds), steps(&sent));
    assert!(got.clouds == sent, "a grown cloud arrived damaged");
}

#[test]
fn a_consumer_that_looks_only_after_a_short_stream_ended_still_gets_it() {
    use isph_r::particles::{Kind, Particles};
    use isph_r::shm::ShmPublisher;
    use isph_r::shm::publisher::LINGER;
    let scene = isph_r::case::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(CASE), &[]).unwrap();
    let names = ServiceNames::new(&prefix("late_look")).unwrap();
    // subscribed before the publisher exists, but busy elsewhere while the stream runs
    let c = Consumer::connect(&names, &options()).unwrap();
    let mut ps = Particles::default();
    for i in 0..100 {
        ps.push(Kind::Fluid, [i as f64, 0.0], 1.0, [0.0; 2], i);
    }
    let n2 = names.clone();
    let publisher = std::thread::spawn(move || {
        let mut p = ShmPublisher::create(&n2, &scene, options(), 100).unwrap();
        for step in 1..=3 {
            let f = Frame {
                step,
                time: step as f64,
                ..Frame::default()
            };
            p.publish(&f, Some(&ps)).unwrap();
        }
        p.close().unwrap() // END, then the ports stay open for LINGER
    });
    // the stream is over (3 frames take well under a millisecond); only now does it look
    std::thread::sleep(LINGER / 3);
    let got = consume(&c, Duration::from_secs(5), None);
    assert_eq!(publisher.join().unwrap().clouds, 3);
    assert!(got.ended);
    let steps: Vec<u64> = got.clouds.iter().map(|c| c.step).collect();
    assert_eq!(steps, [1, 2, 3]);
}
