//! The ROS 2 node against an independent DDS implementation (Eclipse Cyclone DDS, PyPI
//! `cyclonedds`, tests/python/ros2_peer.py), the closed-loop example controller, and the
//! failure paths.
//!
//! Every test that starts DDS runs it inside a private network namespace it creates itself
//! (`unshare -rn`: a user and network namespace, no root needed) holding only a loopback
//! interface, with a multicast route on lo for Cyclone's discovery. Nothing can leave the
//! machine. A test that cannot make its namespace fails and says why.

mod common;
use common::frames;
use isph_r::msgs::{PistonCommand, PressureSensorArray, SolverStatus};
use isph_r::record;
use isph_r::sink::Frame;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CASE: &str = "tests/cases/ros2_flume.toml";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_isph-r")
}

/// The tests' Python: $ISPH_PYTHON, else .venv/bin/python; fails without one.
fn python() -> PathBuf {
    let p = std::env::var_os("ISPH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv/bin/python"));
    assert!(
        p.exists(),
        "no Python with cyclonedds at {}: run `bash .ci/python-env` (or set ISPH_PYTHON)",
        p.display()
    );
    p
}

fn tmp(name: &str) -> PathBuf {
    let d = root()
        .join("target")
        .join("test-ros2")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Cyclone DDS on the namespace's loopback, multicast on.
const CYCLONE_LO: &str = r#"<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>"#;

/// Why a private network namespace could not be used.
#[derive(Debug)]
struct NetnsError(String);

/// Runs `script` (sh) to its end in a private network namespace ([`common::netns::command`])
/// with Cyclone DDS held to loopback.
fn in_netns_with(
    unshare: &str,
    script: &str,
    env: &[(&str, &str)],
    dir: &Path,
) -> Result<Output, NetnsError> {
    let out = common::netns::command(unshare, script, env, dir)
        .env("CYCLONEDDS_URI", CYCLONE_LO)
        .output()
        .map_err(|e| NetnsError(common::netns::not_started(unshare, &e)))?;
    if !dir.join(common::netns::MADE).exists() {
        return Err(NetnsError(common::netns::not_made(
            unshare,
            out.status.code(),
            &out.stderr,
            &out.stdout,
        )));
    }
    Ok(out)
}

/// [`in_netns_with`] `unshare`, failing the test when there is no namespace.
fn in_netns(script: &str, env: &[(&str, &str)], dir: &Path) -> Output {
    match in_netns_with("unshare", script, env, dir) {
        Ok(o) => o,
        Err(NetnsError(e)) => panic!(
            "{e}\nDDS tests must run in a private network namespace so that no traffic leaves \
             loopback; this machine must allow unprivileged user namespaces (unshare -rn)"
        ),
    }
}

/// [`in_netns`] with the variables the scripts with the Python peer use: `BIN` (isph-r),
/// `CASE` (the test flume), `PY` (the peer's interpreter) and `PEER` (its script), then `extra`.
fn with_peer(script: &str, extra: &[(&str, &str)], dir: &Path) -> Output {
    let case = root().join(CASE);
    let peer = root().join("tests/python/ros2_peer.py");
    let python = python();
    let mut env = vec![
        ("BIN", bin()),
        ("CASE", case.to_str().unwrap()),
        ("PY", python.to_str().unwrap()),
        ("PEER", peer.to_str().unwrap()),
    ];
    env.extend_from_slice(extra);
    in_netns(script, &env, dir)
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_default()
}

fn rc(dir: &Path, name: &str) -> i32 {
    read(dir, name).trim().parse().unwrap_or(-1)
}

fn json(dir: &Path, name: &str) -> Value {
    let text = read(dir, name);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "{name} is not JSON ({e}): {text}\npeer stderr: {}",
            read(dir, "peer.err")
        )
    })
}

fn pressures(f: &[Frame]) -> Vec<(f64, Vec<(String, f64)>)> {
    f.iter()
        .filter_map(|f| f.pressure.as_ref())
        .map(|p: &PressureSensorArray| {
            (
                p.header.stamp.as_secs(),
                p.sensors
                    .iter()
                    .map(|s| (s.name.clone(), s.pressure))
                    .collect(),
            )
        })
        .collect()
}

/// The pressure history a peer received: (stamp, [(sensor, Pa)]) in arrival order.
fn peer_pressures(doc: &Value) -> Vec<(f64, Vec<(String, f64)>)> {
    doc["pressure"]
        .as_array()
        .expect("pressure list")
        .iter()
        .map(|m| {
            let mut s: Vec<(String, f64)> = m["sensors"]
                .as_object()
                .unwrap()
                .iter()
                .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
                .collect();
            s.sort_by(|a, b| a.0.cmp(&b.0));
            (m["stamp"].as_f64().unwrap(), s)
        })
        .collect()
}

fn sorted(mut v: Vec<(f64, Vec<(String, f64)>)>) -> Vec<(f64, Vec<(String, f64)>)> {
    for (_, s) in &mut v {
        s.sort_by(|a, b| a.0.cmp(&b.0));
    }
    v
}

fn end_time() -> f64 {
    let text = std::fs::read_to_string(root().join(CASE)).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    v["time"]["end"].as_float().unwrap()
}

/// The lockstep node on the built-in case, its piston driven by Cyclone DDS publishing the
/// Goring trajectory sampled every 5 ms: every pressure message reaches the peer; the history
/// it receives is the node's own recording bit for bit; the same command stream run twice
/// gives bit-identical histories; and it equals `isph-r run` with the built-in Goring law to
/// the piston interpolation error (see the README's tolerance).
#[test]
fn lockstep_cyclonedds_peer_gets_the_pressure_history_of_run() {
    let dir = tmp("lockstep");
    let case = root().join(CASE);
    let end = end_time();
    // the reference: the built-in Goring law, no DDS
    let run = Command::new(bin())
        .args(["run", case.to_str().unwrap(), "--quiet", "--out"])
        .arg(dir.join("run"))
        .arg("--record")
        .arg(dir.join("run.mcap"))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let run_frames = frames(&dir.join("run.mcap"));
    let reference = pressures(&run_frames);
    assert!(reference.len() > 100, "{} steps", reference.len());

    let script = r#"
for k in 1 2; do
  "$BIN" node "$CASE" --mode lockstep --piston topic --wait-subscribers 1 --lockstep-timeout 20 \
      --record node$k.mcap 2> node$k.err &
  NODE=$!
  "$PY" "$PEER" goring --end "$END" --interval 0.005 --lead 0.05 > peer$k.json 2> peer$k.err
  echo $? > peer$k.rc
  wait $NODE; echo $? > node$k.rc
done
"#;
    let end_s = end.to_string();
    with_peer(script, &[("END", &end_s)], &dir);
    for k in 1..=2 {
        assert_eq!(
            (
                rc(&dir, &format!("node{k}.rc")),
                rc(&dir, &format!("peer{k}.rc"))
            ),
            (0, 0),
            "run {k}\nnode: {}\npeer: {}",
            read(&dir, &format!("node{k}.err")),
            read(&dir, &format!("peer{k}.err"))
        );
    }
    let doc1 = json(&dir, "peer1.json");
    let doc2 = json(&dir, "peer2.json");
    let got1 = peer_pressures(&doc1);
    let got2 = peer_pressures(&doc2);
    let node1_frames = frames(&dir.join("node1.mcap"));
    let node1 = sorted(pressures(&node1_frames));
    let node2 = sorted(pressures(&frames(&dir.join("node2.mcap"))));
    // transport: every message, the very values the node recorded
    assert_eq!(got1.len(), node1.len(), "messages lost on the way");
    assert_eq!(got1, node1, "the peer's values differ from the node's");
    // determinism: the same command stream, the same bits
    assert_eq!(
        node1, node2,
        "two lockstep runs with one command stream differ"
    );
    assert_eq!(got1, got2);
    // against the built-in law: same steps, pressures within the interpolation error
    assert_eq!(
        got1.len(),
        reference.len(),
        "lockstep took other steps than run"
    );
    let reference = sorted(reference);
    let (mut worst, mut worst_at, mut max_dt) = (0.0_f64, 0.0, 0.0_f64);
    for ((t, a), (tr, b)) in got1.iter().zip(&reference) {
        max_dt = max_dt.max((t - tr).abs());
        for ((na, pa), (nb, pb)) in a.iter().zip(b) {
            assert_eq!(na, nb);
            if (pa - pb).abs() > worst {
                worst = (pa - pb).abs();
                worst_at = *t;
            }
        }
    }
    // the cause: the piston on Hermite segments between 5 ms samples instead of the law
    let piston_error = node1_frames
        .iter()
        .zip(&run_frames)
        .filter_map(|(a, b)| {
            Some((a.piston.as_ref()?.position - b.piston.as_ref()?.position).abs())
        })
        .fold(0.0_f64, f64::max);
    // ρ g d = 1000 · 9.81 · 0.25 Pa: the bed's hydrostatic pressure
    let scale = 1000.0 * 9.81 * 0.25;
    eprintln!(
        "lockstep vs run: {} steps, max |Δx| of the piston {piston_error:.2e} m, max |Δp| = {worst:.3e} Pa ({:.2e} of ρgd) at t = {worst_at:.4} s, max |Δt| of stamps {max_dt:.1e} s; peer got {} messages in {:.2} s ({:.0}/s), {} clouds ({:.0}/s)",
        got1.len(),
        worst / scale,
        doc1["messages"],
        doc1["seconds"].as_f64().unwrap_or(0.0),
        doc1["messages_per_second"].as_f64().unwrap_or(0.0),
        doc1["particles"].as_array().map_or(0, |a| a.len()),
        doc1["clouds_per_second"].as_f64().unwrap_or(0.0),
    );
    assert!(max_dt <= 1e-9, "stamps differ by {max_dt} s");
    // Hermite between exact samples: 4e-9 m measured at 20 ms, error ∝ Δc⁴ → ~2e-11 m at 5 ms
    assert!(
        piston_error <= 1e-9,
        "piston off the law by {piston_error} m"
    );
    // The pressure solve stops at a relative residual of 1e-8 (the case's default), so inputs
    // that differ at round-off (Python's Goring solution against Rust's, 5e-16 m) move the
    // pressures by up to about 1e-8 |p|; 1e-6 ρgd leaves a factor 100 for growth over the run.
    assert!(
        worst <= 1e-6 * scale,
        "max |Δp| = {worst} Pa at t = {worst_at} s exceeds 1e-6 ρgd = {} Pa",
        1e-6 * scale
    );
    // the clouds: best effort, so some may be dropped, but they came and they are the tank
    let clouds = doc1["particles"].as_array().expect("clouds");
    assert!(
        clouds.len() * 2 >= got1.len(),
        "only {} clouds for {} steps",
        clouds.len(),
        got1.len()
    );
    let cloud = &doc1["cloud"];
    let status_count = doc1["status"][0]["particle_count"].as_u64().unwrap();
    assert_eq!(cloud["points"].as_u64(), Some(status_count));
    assert_eq!(cloud["y_all_zero"], Value::Bool(true));
    assert_eq!(cloud["finite"], Value::Bool(true));
    assert_eq!(
        clouds[0]["fields"],
        serde_json::json!([
            "x",
            "y",
            "z",
            "vx",
            "vz",
            "pressure",
            "kind",
            "free_surface"
        ])
    );
    // and /clock: one per step, simulated time
    let clock = doc1["clock"].as_array().unwrap();
    assert_eq!(clock.len(), got1.len());
    assert!((clock.last().unwrap().as_f64().unwrap() - end).abs() < 1e-9);
}

/// Commands that are NaN, infinite, stamped backwards, or jump further or faster than the
/// paddle can are refused, counted in /isph/status and the log; the run goes on with the last
/// valid command and ends normally.
#[test]
fn bad_piston_commands_are_refused_counted_and_survived() {
    let dir = tmp("bad");
    let script = r#"
"$BIN" node "$CASE" --set time.end=1.0 --mode realtime --piston topic --wait-subscribers 1 \
    --record node.mcap 2> node.err &
NODE=$!
"$PY" "$PEER" bad --end 1.0 > peer.json 2> peer.err
echo $? > peer.rc
wait $NODE; echo $? > node.rc
"#;
    with_peer(script, &[], &dir);
    let log = read(&dir, "node.err");
    assert_eq!(
        (rc(&dir, "node.rc"), rc(&dir, "peer.rc")),
        (0, 0),
        "node: {log}\npeer: {}",
        read(&dir, "peer.err")
    );
    let doc = json(&dir, "peer.json");
    let bad = doc["bad_sent"].as_array().unwrap().len() as u64;
    assert_eq!(bad, 5, "{doc}");
    let status = doc["status"].as_array().unwrap();
    let last = status.last().expect("statuses");
    assert_eq!(last["rejected_inputs"].as_u64(), Some(bad), "{last}");
    assert!((last["time"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    // the count only grows, one per refusal
    let counts: Vec<u64> = status
        .iter()
        .map(|s| s["rejected_inputs"].as_u64().unwrap())
        .collect();
    assert!(counts.windows(2).all(|w| w[1] >= w[0]));
    for what in [
        "not finite",
        "not after the previous one",
        "outside the tank",
        "above the limit",
    ] {
        assert!(log.contains(what), "no '{what}' warning in the log:\n{log}");
    }
    assert_eq!(log.matches("warning: refused piston command").count(), 5);
    // the paddle followed only the valid ramp x = 0.01 t
    let f = frames(&dir.join("node.mcap"));
    let piston: Vec<&PistonCommand> = f.iter().filter_map(|f| f.piston.as_ref()).collect();
    assert!(!piston.is_empty());
    for p in &piston {
        assert!(
            p.position.is_finite() && p.position.abs() <= 0.0101 + 1e-12,
            "piston at {} m at t = {}",
            p.position,
            p.stamp.as_secs()
        );
    }
    let st: Vec<&SolverStatus> = f.iter().filter_map(|f| f.status.as_ref()).collect();
    assert_eq!(st.last().unwrap().rejected_inputs, bad);
}

/// `isph-r replay --ros2` republishes a recording: a Cyclone DDS subscriber gets every
/// pressure message and /clock tick with the recorded values.
#[test]
fn replay_reaches_a_python_subscriber_with_the_recorded_values() {
    let dir = tmp("replay");
    let case = root().join(CASE);
    let run = Command::new(bin())
        .args([
            "run",
            case.to_str().unwrap(),
            "--quiet",
            "--set",
            "time.end=0.5",
            "--out",
        ])
        .arg(dir.join("run"))
        .arg("--record")
        .arg(dir.join("rec.mcap"))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let script = r#"
"$BIN" replay rec.mcap --fast --out replay --ros2 --wait-subscribers 1 2> node.err &
NODE=$!
"$PY" "$PEER" listen --end 0.5 --idle 5 > peer.json 2> peer.err
echo $? > peer.rc
wait $NODE; echo $? > node.rc
"#;
    with_peer(script, &[], &dir);
    assert_eq!(
        (rc(&dir, "node.rc"), rc(&dir, "peer.rc")),
        (0, 0),
        "replay: {}\npeer: {}",
        read(&dir, "node.err"),
        read(&dir, "peer.err")
    );
    let recorded = frames(&dir.join("rec.mcap"));
    let doc = json(&dir, "peer.json");
    let got = peer_pressures(&doc);
    assert_eq!(got, sorted(pressures(&recorded)));
    let clock: Vec<f64> = doc["clock"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let want: Vec<f64> = recorded
        .iter()
        .filter_map(|f| f.clock.as_ref().map(|c| c.clock.as_secs()))
        .collect();
    assert_eq!(clock, want);
    assert!(!doc["particles"].as_array().unwrap().is_empty());
}

/// The closed-loop example (examples/crest_controller.rs) adjusts the Goring wave height over
/// short lockstep runs until the crest at the gauge is within 3 % of its target.
#[test]
fn crest_controller_example_reaches_its_target() {
    let dir = tmp("controller");
    let exe = std::env::current_exe().unwrap();
    let example = exe
        .parent()
        .and_then(Path::parent)
        .map(|d| d.join("examples").join("crest_controller"))
        .unwrap();
    assert!(
        example.exists(),
        "{} is not built: build it with `cargo build --release --examples` (.ci/test does); `cargo test --all-targets` builds examples only as test harnesses",
        example.display()
    );
    let case = root().join(CASE);
    let script = r#""$EXAMPLE" --isph-r "$BIN" --case "$CASE" --target 0.035 --height 0.06 --tolerance 0.03 --max-runs 5 > controller.json 2> controller.err; echo $? > controller.rc"#;
    in_netns(
        script,
        &[
            ("EXAMPLE", example.to_str().unwrap()),
            ("BIN", bin()),
            ("CASE", case.to_str().unwrap()),
        ],
        &dir,
    );
    let log = read(&dir, "controller.err");
    assert_eq!(rc(&dir, "controller.rc"), 0, "{log}");
    let doc = json(&dir, "controller.json");
    eprintln!("{doc}");
    let runs = doc["runs"].as_array().unwrap();
    let target = doc["target"].as_f64().unwrap();
    let first = runs[0]["crest"].as_f64().unwrap();
    let last = runs.last().unwrap()["crest"].as_f64().unwrap();
    // the start was off target, so it is the feedback that brought it there
    assert!(
        (first - target).abs() > 0.03 * target,
        "first run already on target: {first}"
    );
    assert!(
        (last - target).abs() <= 0.03 * target,
        "crest {last} m, target {target} m"
    );
    assert_eq!(doc["reached"], Value::Bool(true));
}

/// The node on a clean stop: lockstep without commands times out with a clear error (exit 3);
/// SIGINT ends a realtime run (exit 130) with a final status a subscriber receives; both leave
/// a complete recording. `--mode lockstep` without `--piston topic` is refused (exit 2).
#[test]
fn lockstep_timeout_and_sigint_stop_cleanly() {
    let dir = tmp("stop");
    let script = r#"
"$BIN" node "$CASE" --mode lockstep --piston topic --lockstep-timeout 1 --record timeout.mcap \
    2> timeout.err
echo $? > timeout.rc
"$BIN" node "$CASE" --set time.end=100 --mode realtime --wait-subscribers 1 --record sigint.mcap \
    2> sigint.err &
NODE=$!
"$PY" "$PEER" listen --end 100 --idle 3 > peer.json 2> peer.err &
PEER_PID=$!
# the node waits for its subscriber, then 1.5 s more; interrupt it once it has stepped for a
# second (a fixed 3 s sleep caught it still waiting when the peer took 1.5 s to match)
for i in $(seq 300); do grep -q "stepping to" sigint.err && break; sleep 0.1; done
sleep 1
kill -INT $NODE
wait $NODE; echo $? > sigint.rc
wait $PEER_PID; echo $? > peer.rc
"$BIN" node "$CASE" --mode lockstep 2> usage.err
echo $? > usage.rc
"#;
    with_peer(script, &[], &dir);
    let log = read(&dir, "timeout.err");
    assert_eq!(rc(&dir, "timeout.rc"), 3, "{log}");
    assert!(
        log.contains("lockstep: no piston command stamped at or after t = "),
        "{log}"
    );
    let log = read(&dir, "sigint.err");
    assert_eq!(rc(&dir, "sigint.rc"), 130, "{log}");
    assert!(log.contains("interrupted by signal 2"), "{log}");
    for f in ["timeout.mcap", "sigint.mcap"] {
        let r = record::inspect(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let _ = r;
    }
    let stopped = frames(&dir.join("sigint.mcap"));
    assert!(stopped.len() > 10, "{} frames", stopped.len());
    // the subscriber got every step's status and then the final one, which repeats the last
    // step's (with the final count of refused inputs)
    assert_eq!(rc(&dir, "peer.rc"), 0, "{}", read(&dir, "peer.err"));
    let doc = json(&dir, "peer.json");
    let st = doc["status"].as_array().unwrap();
    assert_eq!(
        st.len(),
        stopped.len() + 1,
        "statuses: one per step and the final one"
    );
    let (a, b) = (&st[st.len() - 2], &st[st.len() - 1]);
    assert_eq!(a["step"], b["step"]);
    assert_eq!(
        b["step"].as_u64(),
        stopped.last().unwrap().status.as_ref().map(|s| s.step)
    );
    let log = read(&dir, "usage.err");
    assert_eq!(rc(&dir, "usage.rc"), 2, "{log}");
    assert!(log.contains("needs --piston topic"), "{log}");
}

/// Without a namespace there is no DDS test: the helper reports why, loudly.
#[test]
fn a_namespace_that_cannot_be_made_is_an_error_not_a_pass() {
    let dir = tmp("netns-fail");
    let e = in_netns_with("/nonexistent/unshare", "echo unreachable", &[], &dir).unwrap_err();
    assert!(
        e.0.contains("cannot create a private network namespace"),
        "{e:?}"
    );
    // an unshare that runs but makes no namespace (here: `false`) is caught too
    let e = in_netns_with("false", "echo unreachable", &[], &dir).unwrap_err();
    assert!(
        e.0.contains("cannot create a private network namespace"),
        "{e:?}"
    );
    // and the real one works here, holding only lo
    let out = in_netns("ip -o link show > links.txt", &[], &dir);
    assert!(out.status.success());
    let links = read(&dir, "links.txt");
    assert_eq!(links.lines().count(), 1, "{links}");
    assert!(links.contains(": lo:"), "{links}");
}

/// The peer's Cyclone DDS types are the `.msg` files: every file has an IdlStruct with its
/// fields in order, of the same types (bounded sequences included), under the ROS 2 DDS type
/// name the node uses. (No DDS is started: the script only describes its classes.)
#[test]
fn the_peers_idl_types_mirror_the_msg_files() {
    let out = Command::new(python())
        .arg(root().join("tests/python/ros2_peer.py"))
        .arg("types")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let types = doc.as_array().unwrap();
    let mut files = 0;
    for info in isph_r::msgs::types() {
        let (pkg, ty) = info.ros_type.split_once('/').unwrap();
        let py = types
            .iter()
            .find(|t| t["type"] == info.ros_type.as_str())
            .unwrap_or_else(|| panic!("no IdlStruct for {}", info.ros_type));
        assert_eq!(py["dds_type"], format!("{pkg}::msg::dds_::{ty}_").as_str());
        let path = if pkg == "isph_msgs" {
            root().join("msgs").join(format!("{ty}.msg"))
        } else {
            root().join("msgs/std").join(pkg).join(format!("{ty}.msg"))
        };
        let text = std::fs::read_to_string(&path).unwrap();
        let want: Vec<(String, String)> = isph_r::msgs::parse_fields(&text, pkg)
            .into_iter()
            .map(|f| (f.name, f.ty))
            .collect();
        let got: Vec<(String, String)> = py["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| (f[0].as_str().unwrap().into(), f[1].as_str().unwrap().into()))
            .collect();
        assert_eq!(got, want, "{}", path.display());
        files += 1;
    }
    assert_eq!(files, types.len());
    assert!(files >= 12);
}

/// Lockstep asks the simulation where its next step will end before taking it: the answer
/// is the step's end time exactly, a step cut short by its target included.
#[test]
fn next_step_end_is_where_the_step_ends() {
    let scene = isph_r::case::load(&root().join(CASE), &[]).unwrap();
    let mut sim = isph_r::Simulation::new(scene);
    for k in 0..30 {
        // every fifth step has a target inside the step
        let target = if k % 5 == 4 {
            sim.time() + 0.3 * 0.01
        } else {
            2.2
        };
        let predicted = sim.next_step_end(target);
        let r = sim.step_towards(target).unwrap();
        assert_eq!(r.time.to_bits(), predicted.to_bits(), "step {}", r.step);
    }
}
