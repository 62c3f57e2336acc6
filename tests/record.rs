//! Recordings (`run --record`) read by readers nobody here wrote — the PyPI `mcap` with
//! `mcap-ros2-support`, and `rosbags` — decode to what the solver produced; a run killed
//! with SIGKILL leaves whole frames up to the last flushed chunk, SIGINT a complete file;
//! `inspect` and `replay` refuse damaged files with a clear error, and `replay` writes the
//! run's own sensors.csv.
//!
//! The Python readers come from `.ci/python-env` (`ISPH_PYTHON`, or `.venv/bin/python`).

use isph_r::Simulation;
use isph_r::case;
use isph_r::record::{McapRecorder, RecordOptions};
use isph_r::sink::{Frame, Sink};
use isph_r::wavemaker::PistonMotion;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_isph-r");

fn python() -> PathBuf {
    let p = std::env::var_os("ISPH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        p.exists(),
        "{}: no Python with the third-party MCAP readers; run `bash .ci/python-env` \
         (it creates .venv) or set ISPH_PYTHON",
        p.display()
    );
    p
}

/// Runs a reader script from tests/python on `file`; its JSON output.
fn read_with(script: &str, file: &Path, args: &[&str]) -> Value {
    let o = Command::new(python())
        .arg(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/python")
                .join(script),
        )
        .arg(file)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{script} {}: {}",
        file.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph_r_record_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn isph(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn run_args<'a>(case: &'a str, overrides: &'a [&'a str]) -> Vec<&'a str> {
    let mut v = vec!["run", case, "--quiet"];
    for o in overrides {
        v.extend(["--set", o]);
    }
    v
}

/// Runs `case` with `--record`; returns (output dir, recording).
fn record(name: &str, case: &str, overrides: &[&str], every: u64) -> (PathBuf, PathBuf) {
    let d = scratch(name);
    let (out, file) = (d.join("out"), d.join("run.mcap"));
    let every = every.to_string();
    let mut a = run_args(case, overrides);
    a.extend([
        "--out",
        out.to_str().unwrap(),
        "--record",
        file.to_str().unwrap(),
        "--record-particles-every",
        &every,
    ]);
    let o = isph(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (out, file)
}

/// Steps the case in-process, recording to `file` as `run --record` does; returns the frames
/// recorded and each recorded cloud's columns taken straight from the particle arrays. (Runs
/// are not bit-reproducible, so the solver's values are compared with a recording of this
/// very solver.)
fn solver_frames(
    case: &str,
    overrides: &[&str],
    every: u64,
    file: &Path,
) -> (Vec<Frame>, Vec<Value>, Simulation) {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let mut sim = Simulation::new(case::load(Path::new(case), &o).unwrap());
    let opts = RecordOptions {
        particles_every: every,
        ..RecordOptions::default()
    };
    let mut rec = McapRecorder::create(file, sim.scene(), opts).unwrap();
    let end = sim.scene().time.end;
    let mut frames = Vec::new();
    let mut clouds = Vec::new();
    while sim.time() < end - 1e-12 {
        let r = sim.step_towards(end).unwrap();
        let mut f = Frame::from_step(&sim, &r, rec.wants_particles(r.step), 0);
        rec.frame(&f).unwrap();
        if let Some(pc) = &mut f.particles {
            // the expected cloud straight from the particle arrays, not from the builder
            let ps = sim.particles();
            pc.data.clear();
            let cols = serde_json::json!({
                "x": ps.pos.iter().map(|p| p[0]).collect::<Vec<_>>(),
                "y": vec![0.0; ps.len()],
                "z": ps.pos.iter().map(|p| p[1]).collect::<Vec<_>>(),
                "vx": ps.vel.iter().map(|v| v[0]).collect::<Vec<_>>(),
                "vz": ps.vel.iter().map(|v| v[1]).collect::<Vec<_>>(),
                "pressure": ps.p.clone(),
                "kind": ps.kind.iter().map(|&k| k as u8).collect::<Vec<_>>(),
                "free_surface": ps.free_surface.iter().map(|&b| b as u8).collect::<Vec<_>>(),
            });
            clouds.push(cols);
        }
        frames.push(f);
    }
    rec.close().unwrap();
    (frames, clouds, sim)
}

/// The solver's messages per topic, in step order, as JSON.
fn expected_by_topic(frames: &[Frame], clouds: Vec<Value>) -> Vec<(&'static str, Vec<Value>)> {
    let j = |v: &dyn erased::ToJson| v.json();
    let mut clouds = clouds.into_iter();
    let mut topics: Vec<(&str, Vec<Value>)> = isph_r::record::TOPICS
        .iter()
        .map(|(t, _)| (*t, Vec::new()))
        .collect();
    let mut push = |topic: &str, v: Value| {
        topics
            .iter_mut()
            .find(|(t, _)| *t == topic)
            .unwrap()
            .1
            .push(v);
    };
    for f in frames {
        f.clock.iter().for_each(|m| push("/clock", j(m)));
        f.status.iter().for_each(|m| push("/isph/status", j(m)));
        f.pressure.iter().for_each(|m| push("/isph/pressure", j(m)));
        f.wave_gauges
            .iter()
            .for_each(|m| push("/isph/wave_gauges", j(m)));
        f.piston
            .iter()
            .for_each(|m| push("/wavemaker/piston", j(m)));
        if let Some(m) = &f.particles {
            let mut v = j(m);
            v["data"] = clouds.next().unwrap();
            push("/isph/particles", v);
        }
    }
    topics
}

mod erased {
    pub trait ToJson {
        fn json(&self) -> serde_json::Value;
    }
    impl<T: serde::Serialize> ToJson for T {
        fn json(&self) -> serde_json::Value {
            serde_json::to_value(self).unwrap()
        }
    }
}

/// Compares a decoded value with the solver's: same structure, numbers equal to within the
/// rounding of a JSON float parse (1e-15 relative). `wall_time` differs between runs and only
/// has to be positive.
fn same(got: &Value, want: &Value, at: &str) {
    match (got, want) {
        (Value::Object(g), Value::Object(w)) => {
            let mut gk: Vec<&String> = g.keys().collect();
            let mut wk: Vec<&String> = w.keys().collect();
            gk.sort();
            wk.sort();
            assert_eq!(gk, wk, "{at}: fields");
            for (k, wv) in w {
                if k == "wall_time" {
                    assert!(g[k].as_f64().unwrap() > 0.0, "{at}.{k}");
                } else {
                    same(&g[k], wv, &format!("{at}.{k}"));
                }
            }
        }
        (Value::Array(g), Value::Array(w)) => {
            assert_eq!(g.len(), w.len(), "{at}: length");
            for (i, (a, b)) in g.iter().zip(w).enumerate() {
                same(a, b, &format!("{at}[{i}]"));
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!(
                (a - b).abs() <= 1e-15 * a.abs().max(b.abs()),
                "{at}: decoded {a}, solver {b}"
            );
        }
        _ => assert_eq!(got, want, "{at}"),
    }
}

fn r_case(out: &Path) -> String {
    std::fs::read_to_string(out.join("case.resolved.toml")).unwrap()
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().ok()).collect())
        .collect();
    (head, rows)
}

#[test]
fn third_party_readers_decode_every_message_to_what_the_solver_produced() {
    // length sensors and every cloud; a wave maker and every 3rd cloud; a pressure probe
    let runs: [(&str, &str, &[&str], u64); 3] = [
        (
            "dam",
            "cases/dam_break_square.toml",
            &[
                "time.end=0.05",
                "particles.spacing=0.005715",
                "output.snapshots=[]",
            ],
            1,
        ),
        (
            "flume",
            "cases/solitary_flume.toml",
            &[
                "time.end=0.3",
                "particles.spacing=0.025",
                "output.snapshots=[]",
            ],
            3,
        ),
        (
            "hydro",
            "cases/hydrostatic.toml",
            &["time.end=0.03", "output.snapshots=[]"],
            4,
        ),
    ];
    for (name, case, overrides, every) in runs {
        // in-process: every decoded value equals the solver's
        let file = scratch(&format!("{name}_lib")).join("lib.mcap");
        let (frames, clouds, sim) = solver_frames(case, overrides, every, &file);
        let expected = expected_by_topic(&frames, clouds);
        let m = read_with("read_mcap.py", &file, &[]);
        assert_eq!(m["profile"], "ros2", "{name}");
        assert_eq!(m["compression"], serde_json::json!(["zstd"]), "{name}");
        for (topic, ty) in isph_r::record::TOPICS {
            let c = &m["channels"][topic];
            assert_eq!(c["schema"], ty, "{name} {topic}");
            assert_eq!(c["schema_encoding"], "ros2msg", "{name} {topic}");
            assert_eq!(c["message_encoding"], "cdr", "{name} {topic}");
        }
        assert_eq!(
            m["metadata"]["isph_r.case"]["case.toml"].as_str().unwrap(),
            case::resolved_toml(sim.scene()),
            "{name}: the case stored in the recording"
        );
        let total: usize = expected.iter().map(|(_, v)| v.len()).sum();
        assert_eq!(
            m["summary"]["message_count"].as_u64().unwrap() as usize,
            total
        );

        let r = read_with("read_rosbags.py", &file, &[]);
        for (reader, doc) in [("mcap", &m), ("rosbags", &r)] {
            let msgs = doc["messages"].as_array().unwrap();
            assert_eq!(msgs.len(), total, "{name} {reader}: message count");
            for (topic, want) in &expected {
                let got: Vec<&Value> = msgs
                    .iter()
                    .filter(|x| x["topic"] == *topic)
                    .map(|x| &x["msg"])
                    .collect();
                assert_eq!(got.len(), want.len(), "{name} {reader} {topic}: count");
                for (k, (g, w)) in got.iter().zip(want).enumerate() {
                    same(g, w, &format!("{name} {reader} {topic}[{k}]"));
                }
            }
        }

        let _ = std::fs::remove_dir_all(file.parent().unwrap());

        // `run --record`: the decoded readings are the run's own sensors.csv, the counts its
        // summary.json
        let (out, file) = record(name, case, overrides, every);
        let summary: Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let m = read_with("read_mcap.py", &file, &[]);
        let r = read_with("read_rosbags.py", &file, &[]);
        assert_eq!(m["metadata"]["isph_r.case"]["case.toml"], r_case(&out));
        let steps = summary["steps"].as_u64().unwrap();
        for doc in [&m, &r] {
            let n = |topic: &str| {
                doc["messages"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|x| x["topic"] == topic)
                    .count() as u64
            };
            assert_eq!(n("/isph/status"), steps, "{name}");
            assert_eq!(n("/clock"), steps, "{name}");
            assert_eq!(n("/isph/particles"), steps.div_ceil(every), "{name}");
        }
        let (head, rows) = csv_rows(&out.join("sensors.csv"));
        let names: Vec<String> = head[1..].to_vec();
        let msgs = m["messages"].as_array().unwrap();
        let mut decoded_rows: Vec<(f64, Vec<Option<f64>>)> = Vec::new();
        for x in msgs.iter().filter(|x| x["topic"] == "/isph/status") {
            let seq = &x["sequence"];
            let t = x["msg"]["time"].as_f64().unwrap();
            let mut row = vec![None; names.len()];
            for y in msgs.iter().filter(|y| y["sequence"] == *seq) {
                let items = match y["topic"].as_str().unwrap() {
                    "/isph/pressure" => &y["msg"]["sensors"],
                    "/isph/wave_gauges" => &y["msg"]["gauges"],
                    _ => continue,
                };
                for s in items.as_array().unwrap() {
                    let k = names.iter().position(|n| s["name"] == *n).unwrap();
                    row[k] = s["pressure"].as_f64().or(s["value"].as_f64());
                }
            }
            if row.iter().any(Option::is_some) {
                decoded_rows.push((t, row));
            }
        }
        assert_eq!(decoded_rows.len(), rows.len(), "{name}: sensors.csv rows");
        for ((t, row), csv) in decoded_rows.iter().zip(&rows) {
            assert!((t - csv[0].unwrap()).abs() < 1e-9, "{name}: time {t}");
            for (v, c) in row.iter().zip(&csv[1..]) {
                match (v, c) {
                    (Some(v), Some(c)) => assert!(
                        (v - c).abs() <= 1e-8 * v.abs().max(1e-12),
                        "{name} t = {t}: decoded {v}, sensors.csv {c}"
                    ),
                    _ => assert_eq!(v.is_some(), c.is_some(), "{name} t = {t}"),
                }
            }
        }
        let count = summary["particles"]["total"].as_u64().unwrap();
        for x in msgs.iter().filter(|x| x["topic"] == "/isph/particles") {
            assert_eq!(x["msg"]["width"].as_u64().unwrap(), count, "{name}");
        }
        // the piston made the case's Goring motion (H = 0.05 m, d = 0.25 m) at each step
        if name == "flume" {
            let goring = isph_r::wavemaker::Goring1978::new(0.05, 0.25, 9.81).unwrap();
            let p: Vec<&Value> = msgs
                .iter()
                .filter(|x| x["topic"] == "/wavemaker/piston")
                .collect();
            assert_eq!(p.len() as u64, steps);
            for x in p {
                let t = x["msg"]["stamp"]["sec"].as_f64().unwrap()
                    + x["msg"]["stamp"]["nanosec"].as_f64().unwrap() * 1e-9;
                let s = goring.state(t);
                let x = &x["msg"];
                assert!(
                    (x["position"].as_f64().unwrap() - s.x).abs() < 1e-9,
                    "t = {t}"
                );
                assert!(
                    (x["velocity"].as_f64().unwrap() - s.u).abs() < 1e-6,
                    "t = {t}"
                );
                assert_eq!(x["acceleration"].as_array().unwrap().len(), 1);
            }
        }
        let _ = std::fs::remove_dir_all(out.parent().unwrap());
    }
}

/// A run long enough to be interrupted: the solitary-wave flume at its own resolution (9690
/// particles, ~350 steps: half a minute or more on a 2-core machine).
const LONG: &[&str] = &["output.snapshots=[]"];

fn start_long(dir: &Path) -> (std::process::Child, PathBuf) {
    let file = dir.join("run.mcap");
    let mut a = run_args("cases/solitary_flume.toml", LONG);
    let out = dir.join("out");
    a.extend(["--out", out.to_str().unwrap()]);
    a.extend(["--record", file.to_str().unwrap()]);
    let child = Command::new(BIN)
        .args(&a)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    (child, file)
}

/// Waits until the run has flushed at least two chunks (the file passes `bytes`) and a
/// couple of seconds have gone by; fails if the run ended first.
fn wait_running(child: &mut std::process::Child, file: &Path) {
    let start = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(100));
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be interrupted: lengthen it"
        );
        let size = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
        if start.elapsed() > Duration::from_millis(2500) && size > 1 << 20 {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no data recorded"
        );
    }
}

#[test]
fn a_killed_run_leaves_whole_frames_and_an_interrupted_run_a_complete_file() {
    let d = scratch("signals");
    // SIGKILL: no chance to finish the file
    let kd = d.join("kill");
    std::fs::create_dir_all(&kd).unwrap();
    let (mut child, file) = start_long(&kd);
    wait_running(&mut child, &file);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let s = read_with("read_mcap.py", &file, &["stream"]);
    let err = s["error"].as_str().unwrap_or("");
    assert!(!err.is_empty(), "a killed file ends mid-chunk: {s:?}");
    let msgs = s["messages"].as_array().unwrap();
    assert!(!msgs.is_empty(), "nothing recovered: {err}");
    // whole frames 1..n: each step's five messages, status last
    let status: Vec<u64> = msgs
        .iter()
        .filter(|x| x["topic"] == "/isph/status")
        .map(|x| x["msg"]["step"].as_u64().unwrap())
        .collect();
    let n = status.len() as u64;
    assert!(n > 0);
    assert_eq!(status, (1..=n).collect::<Vec<_>>());
    assert_eq!(msgs.len() as u64, 5 * n, "whole frames only");
    assert_eq!(msgs.last().unwrap()["topic"], "/isph/status");
    for x in msgs {
        assert!(x["sequence"].as_u64().unwrap() <= n);
    }
    // isph-r's own reader: a clear error saying it is cut short, with how much is readable
    let o = isph(&["inspect", file.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("cut short") && !e.contains("panicked"), "{e}");
    assert!(
        e.contains(&format!("{} messages were readable", 5 * n)),
        "{e}"
    );
    // replay plays the recovered frames, then reports the damage
    let rdir = kd.join("replay");
    let o = isph(&[
        "replay",
        "--fast",
        file.to_str().unwrap(),
        "--out",
        rdir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let (_, rows) = csv_rows(&rdir.join("sensors.csv"));
    assert_eq!(rows.len() as u64, n);

    // SIGINT: the run stops at the next step and finishes every output
    let id = d.join("int");
    std::fs::create_dir_all(&id).unwrap();
    let (mut child, file) = start_long(&id);
    wait_running(&mut child, &file);
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.contains("interrupted by SIGINT"), "{e}");
    let m = read_with("read_mcap.py", &file, &[]);
    let count = m["summary"]["message_count"].as_u64().unwrap();
    let msgs = m["messages"].as_array().unwrap();
    assert_eq!(msgs.len() as u64, count, "the summary counts every message");
    let steps = msgs.iter().filter(|x| x["topic"] == "/isph/status").count();
    assert_eq!(count, 5 * steps as u64);
    let last_t = msgs.last().unwrap()["log_time"].as_f64().unwrap() * 1e-9;
    assert!(last_t > 0.0 && last_t < 3.4, "stopped midway: {last_t}");
    let (_, rows) = csv_rows(&id.join("out/sensors.csv"));
    assert_eq!(rows.len(), steps, "sensors.csv finished too");
    let summary: Value =
        serde_json::from_slice(&std::fs::read(id.join("out/summary.json")).unwrap()).unwrap();
    assert!(summary["error"].as_str().unwrap().contains("interrupted"));
    let o = isph(&["inspect", file.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(text.contains("summary: present"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn damaged_recordings_are_refused_with_a_clear_error() {
    let (out, file) = record(
        "damaged",
        "cases/hydrostatic.toml",
        &["time.end=0.03", "output.snapshots=[]"],
        1,
    );
    let good = std::fs::read(&file).unwrap();
    let d = out.parent().unwrap();
    let mut flipped = good.clone();
    let mid = good.len() / 2;
    for b in &mut flipped[mid..mid + 16] {
        *b ^= 0xff;
    }
    let cases: [(&str, Vec<u8>, &str); 5] = [
        ("half", good[..good.len() / 2].to_vec(), "cut short"),
        ("no_footer", good[..good.len() - 20].to_vec(), "cut short"),
        ("flipped", flipped, "not a complete MCAP file"),
        ("text", b"time,p\n0.1,2.0\n".to_vec(), "not an MCAP file"),
        ("empty", Vec::new(), "cut short"),
    ];
    for (name, bytes, says) in cases {
        let p = d.join(format!("{name}.mcap"));
        std::fs::write(&p, bytes).unwrap();
        for cmd in [
            vec!["inspect", p.to_str().unwrap()],
            vec!["replay", "--fast", p.to_str().unwrap(), "--out"],
        ] {
            let mut cmd = cmd;
            let rd = d.join(format!("replay_{name}"));
            if cmd[0] == "replay" {
                cmd.push(rd.to_str().unwrap());
            }
            let o = isph(&cmd);
            let e = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{name} {}: {e}", cmd[0]);
            assert!(
                e.contains(&format!("error: {}", p.display())) && e.contains(says),
                "{name} {}: {e}",
                cmd[0]
            );
            assert!(
                !e.contains("panicked") && !e.contains("RUST_BACKTRACE"),
                "{e}"
            );
        }
    }
    // the good file inspects: topics, types, counts, time range, the case
    let o = isph(&["inspect", file.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    let steps = csv_rows(&out.join("sensors.csv")).1.len();
    let line = |topic: &str| {
        let l = text.lines().find(|l| l.trim_start().starts_with(topic));
        l.unwrap_or_else(|| panic!("{topic} not in\n{text}"))
            .split_whitespace()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let p = line("/isph/pressure");
    assert_eq!(
        p[1..4],
        [
            "isph_msgs/msg/PressureSensorArray",
            &steps.to_string(),
            "msgs"
        ]
    );
    assert_eq!(
        line("/wavemaker/piston")[1..4],
        ["isph_msgs/msg/PistonCommand", "0", "msgs"]
    );
    for want in [
        "simulated time 0.",
        "name = \"hydrostatic\"",
        "summary: present",
    ] {
        assert!(text.contains(want), "{want:?} not in\n{text}");
    }
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn replay_writes_the_runs_sensors_csv_at_the_rate_asked_and_filters_topics() {
    let (out, file) = record(
        "replay",
        "cases/dam_break_square.toml",
        &[
            "time.end=0.05",
            "particles.spacing=0.005715",
            "output.snapshots=[]",
        ],
        10,
    );
    let d = out.parent().unwrap();
    let f = file.to_str().unwrap();
    let r1 = d.join("r1");
    let o = isph(&["replay", "--fast", f, "--out", r1.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(r1.join("sensors.csv")).unwrap(),
        std::fs::read_to_string(out.join("sensors.csv")).unwrap()
    );
    for png in ["front.png", "height.png"] {
        assert_eq!(&std::fs::read(r1.join(png)).unwrap()[1..4], b"PNG");
    }
    // at half real time the 0.05 s of simulated time take at least ~0.1 s of wall time
    let (_, rows) = csv_rows(&out.join("sensors.csv"));
    let span = rows.last().unwrap()[0].unwrap() - rows[0][0].unwrap();
    let r2 = d.join("r2");
    let t = Instant::now();
    let o = isph(&["replay", "--rate", "0.5", f, "--out", r2.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(
        t.elapsed().as_secs_f64() >= span / 0.5 * 0.95,
        "{:?}",
        t.elapsed()
    );
    // only the status topic: no sensor readings come through
    let r3 = d.join("r3");
    let o = isph(&[
        "replay",
        "--fast",
        "--topics",
        "/isph/status,/clock",
        f,
        "--out",
        r3.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let (head, rows) = csv_rows(&r3.join("sensors.csv"));
    assert_eq!(head, ["time", "front", "height"]);
    assert!(rows.is_empty());
    // an unknown topic names the allowed ones
    let o = isph(&["replay", "--topics", "/isph/particle", f]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        e.contains("/isph/particle") && e.contains("/isph/particles"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(d);
}
