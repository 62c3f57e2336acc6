//! `isph-r node --shm`: the ROS 2 node publishing over iceoryx2 shared memory as `run --shm`
//! does. The node runs in a private network namespace the test makes itself (`unshare -rn`,
//! only lo, up), since it starts DDS; the consumer is the library's `shm::Consumer` in this
//! test process, outside that namespace: shared memory does not go through the network, so it
//! crosses network namespaces (checked: the node's namespace is not the test's). What the
//! consumer received is compared with the node's own MCAP recording (`--record`, written from
//! the `PointCloud2` message the node publishes on DDS): every cloud, bit for bit, and every
//! sensor sample. A test that cannot make its namespace fails and says why.
//!
//! Every test uses its own service prefix (test name + pid): iceoryx2 services are
//! machine-wide.

mod common;
use common::shm::{Received, consumer_thread};
use common::{clouds, frames, same_clouds};
use isph_r::shm::{ServiceNames, ShmOptions};
use isph_r::sink::Frame;
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const CASE: &str = "tests/cases/ros2_flume.toml";
/// Queue per consumer large enough that no cloud of these runs is dropped even when the
/// consumer is descheduled for a while (the machine is shared); overflow is tested in
/// tests/shm.rs.
const BUFFER: usize = 512;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_isph-r")
}

fn tmp(name: &str) -> PathBuf {
    let d = root()
        .join("target")
        .join("test-node-shm")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options() -> ShmOptions {
    ShmOptions {
        buffer: BUFFER,
        ..ShmOptions::default()
    }
}

/// A node in a private network namespace, started by [`spawn_in_netns`].
struct NetnsRun {
    child: Child,
    dir: PathBuf,
}

/// Starts `script` (sh) in a private network namespace ([`common::netns::command`]).
/// Returns once the namespace is there (`netns.ok` written), or an error saying why it could
/// not be made.
fn spawn_in_netns_with(
    unshare: &str,
    script: &str,
    env: &[(&str, &str)],
    dir: &Path,
) -> Result<NetnsRun, String> {
    let mut child = common::netns::command(unshare, script, env, dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| common::netns::not_started(unshare, &e))?;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !dir.join(common::netns::MADE).exists() {
        let exited = child.try_wait().map_err(|e| e.to_string())?.is_some();
        if exited || Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().map_err(|e| e.to_string())?;
            return Err(common::netns::not_made(
                unshare,
                out.status.code(),
                &out.stderr,
                &out.stdout,
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(NetnsRun {
        child,
        dir: dir.to_path_buf(),
    })
}

/// [`spawn_in_netns_with`] `unshare`, failing the test when there is no namespace.
fn spawn_in_netns(script: &str, env: &[(&str, &str)], dir: &Path) -> NetnsRun {
    spawn_in_netns_with("unshare", script, env, dir).unwrap_or_else(|e| {
        panic!(
            "{e}\nthe node starts DDS, so these tests run it in a private network namespace \
             (no traffic can leave loopback); this machine must allow unprivileged user \
             namespaces (unshare -rn)"
        )
    })
}

/// [`spawn_in_netns`] with the variables every node script uses: `BIN` (isph-r), `CASE` (the
/// test flume) and `BUFFER` (the consumer queue length), then `extra`.
fn spawn_node(script: &str, extra: &[(&str, &str)], dir: &Path) -> NetnsRun {
    let case = root().join(CASE);
    let buffer = BUFFER.to_string();
    let mut env = vec![
        ("BIN", bin()),
        ("CASE", case.to_str().unwrap()),
        ("BUFFER", buffer.as_str()),
    ];
    env.extend_from_slice(extra);
    spawn_in_netns(script, &env, dir)
}

impl NetnsRun {
    fn wait(self) -> Output {
        let out = self.child.wait_with_output().unwrap();
        // the node was in another network namespace than this test (and its consumer)
        let theirs = read(&self.dir, "netns.id");
        let ours = std::fs::read_link("/proc/self/ns/net").unwrap();
        assert!(!theirs.trim().is_empty(), "no namespace id recorded");
        assert_ne!(
            theirs.trim(),
            ours.to_string_lossy(),
            "the node ran in the test's own network namespace"
        );
        out
    }
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_default()
}

fn rc(dir: &Path, name: &str) -> i32 {
    read(dir, name).trim().parse().unwrap_or(-1)
}

/// The sensor samples a recording's frames hold, in the case's sensor order.
fn recorded_sensors(frames: &[Frame]) -> Vec<(u64, Vec<u64>)> {
    let scene = isph_r::case::load(&root().join(CASE), &[]).unwrap();
    let names: Vec<String> = scene
        .sensors
        .iter()
        .map(|s| isph_r::sensors::Sensor::from_spec(s, &scene).name)
        .collect();
    assert!(names.len() >= 2, "{names:?}");
    common::shm::recorded_sensors(frames, &names)
}

/// A consumer on `prefix` in a thread of this process, connected before this returns.
fn consumer(
    prefix: &str,
    progress: Option<mpsc::Sender<usize>>,
    idle: Duration,
) -> std::thread::JoinHandle<Received> {
    consumer_thread(prefix, options(), progress, idle)
}

fn prefix(name: &str) -> String {
    format!("isph_test/node_{name}_{}/", std::process::id())
}

/// The free-running node with `--shm --shm-prefix P` (and `--particles-every 5` for DDS):
/// a consumer outside its network namespace gets every step's cloud, bit for bit what the
/// node recorded, every sensor sample, and the end event; the node counts what it published.
#[test]
fn free_running_node_publishes_every_cloud_on_shm_as_it_records_them() {
    let dir = tmp("free");
    let p = prefix("free");
    let c = consumer(&p, None, Duration::from_secs(60));
    let script = r#"
"$BIN" node "$CASE" --set time.end=0.5 --mode free --particles-every 5 --record node.mcap \
    --shm --shm-prefix "$PREFIX" --shm-buffer "$BUFFER" 2> node.err
echo $? > node.rc
"#;
    let run = spawn_node(script, &[("PREFIX", &p)], &dir);
    run.wait();
    let log = read(&dir, "node.err");
    assert_eq!(rc(&dir, "node.rc"), 0, "{log}");
    let got = c.join().unwrap();
    assert!(got.ended, "no end-of-stream event\n{log}");
    let f = frames(&dir.join("node.mcap"));
    let want = clouds(&f);
    // every step, although DDS got only every fifth cloud
    assert_eq!(want.len(), f.len(), "the recording lacks clouds");
    same_clouds(&got.clouds, &want, "consumer of node --shm");
    let sensors = recorded_sensors(&f);
    assert!(!sensors.is_empty(), "no sensor sampled");
    assert_eq!(got.sensors, sensors, "sensor samples");
    assert!(
        log.contains(&format!("publishing on shared memory: {p}particles")),
        "{log}"
    );
    assert!(
        log.contains(&format!(
            "published {} clouds and {} sensor samples on {p}particles",
            want.len(),
            sensors.len()
        )),
        "{log}"
    );
}

/// Without `--shm-prefix` the node publishes under its namespace and name: `/ns` + `name` →
/// `ns/name/`, and the root namespace `/` + `name` → `name/`.
#[test]
fn node_default_prefix_is_its_namespace_and_name() {
    let pid = std::process::id();
    let ns = format!("/isph_test_{pid}/lab");
    let name = "tank_default";
    let root_name = format!("isph_test_root_{pid}");
    let runs = [
        (ns.as_str(), name, format!("isph_test_{pid}/lab/{name}/")),
        ("/", root_name.as_str(), format!("{root_name}/")),
    ];
    for (k, (ns, name, want_prefix)) in runs.iter().enumerate() {
        assert_eq!(
            ServiceNames::for_ros_node(ns, name).unwrap().prefix(),
            want_prefix
        );
        let dir = tmp(&format!("default{k}"));
        let c = consumer(want_prefix, None, Duration::from_secs(60));
        let script = r#"
"$BIN" node "$CASE" --set time.end=0.2 --namespace "$NS" --name "$NAME" --record node.mcap \
    --shm --shm-buffer "$BUFFER" 2> node.err
echo $? > node.rc
"#;
        spawn_node(script, &[("NS", ns), ("NAME", name)], &dir).wait();
        let log = read(&dir, "node.err");
        assert_eq!(rc(&dir, "node.rc"), 0, "{log}");
        assert!(
            log.contains(&format!(
                "publishing on shared memory: {want_prefix}particles"
            )),
            "{log}"
        );
        let got = c.join().unwrap();
        assert!(got.ended, "{want_prefix}: no end event\n{log}");
        same_clouds(
            &got.clouds,
            &clouds(&frames(&dir.join("node.mcap"))),
            want_prefix,
        );
    }
}

/// SIGINT stops the node after the current step; the shared-memory stream still ends with
/// the end event, and what the consumer got is the recording of the stopped run, every cloud.
#[test]
fn sigint_ends_the_node_shm_stream_cleanly() {
    let dir = tmp("sigint");
    let p = prefix("sigint");
    let (tx, rx) = mpsc::channel();
    let c = consumer(&p, Some(tx), Duration::from_secs(60));
    // realtime, so the run is still going when the signal comes; the test says when (`go`)
    let script = r#"
"$BIN" node "$CASE" --set time.end=100 --mode realtime --record node.mcap \
    --shm --shm-prefix "$PREFIX" --shm-buffer "$BUFFER" 2> node.err &
NODE=$!
while [ ! -e go ] && kill -0 $NODE 2> /dev/null; do sleep 0.05; done
kill -INT $NODE
wait $NODE; echo $? > node.rc
"#;
    let run = spawn_node(script, &[("PREFIX", &p)], &dir);
    let deadline = Instant::now() + Duration::from_secs(120);
    while rx
        .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        .unwrap_or_else(|_| panic!("no clouds from the node\n{}", read(&dir, "node.err")))
        < 10
    {}
    std::fs::write(dir.join("go"), "").unwrap();
    run.wait();
    let log = read(&dir, "node.err");
    assert_eq!(rc(&dir, "node.rc"), 130, "{log}");
    assert!(log.contains("interrupted by signal 2"), "{log}");
    let got = c.join().unwrap();
    assert!(got.ended, "no end event after SIGINT\n{log}");
    let f = frames(&dir.join("node.mcap"));
    let want = clouds(&f);
    assert!(want.len() >= 10, "{} clouds", want.len());
    assert!(
        f.last().unwrap().time < 100.0 - 1.0,
        "the run was not stopped"
    );
    same_clouds(&got.clouds, &want, "consumer of the interrupted node");
    assert!(
        log.contains(&format!("published {} clouds", want.len())),
        "{log}"
    );
}

/// SIGINT while the node still waits for its DDS subscribers (`--wait-subscribers 1`, none
/// coming): the shared-memory stream, created before the wait, ends with the end event, and
/// the node exits as interrupted (130) instead of waiting out `--wait-timeout` (exit 2).
#[test]
fn sigint_while_waiting_for_subscribers_still_ends_the_shm_stream() {
    let dir = tmp("sigint_wait");
    let p = prefix("sigint_wait");
    let c = consumer(&p, None, Duration::from_secs(60));
    let script = r#"
"$BIN" node "$CASE" --wait-subscribers 1 --wait-timeout 300 \
    --shm --shm-prefix "$PREFIX" --shm-buffer "$BUFFER" 2> node.err &
NODE=$!
until grep -q "publishing on shared memory" node.err || ! kill -0 $NODE 2> /dev/null; do
  sleep 0.05
done
kill -INT $NODE
wait $NODE; echo $? > node.rc
"#;
    spawn_node(script, &[("PREFIX", &p)], &dir).wait();
    let log = read(&dir, "node.err");
    assert_eq!(rc(&dir, "node.rc"), 130, "{log}");
    assert!(
        log.contains("interrupted by signal 2 while waiting for subscribers"),
        "{log}"
    );
    let got = c.join().unwrap();
    assert!(got.ended, "no end event after SIGINT\n{log}");
    assert!(got.clouds.is_empty(), "clouds before the first step");
    assert!(log.contains("published 0 clouds"), "{log}");
}

/// A bad `--shm-prefix` is refused before anything starts (exit 2, as `run`), and the other
/// shm options require `--shm`. (In a namespace all the same: were the check late, DDS would
/// have started.)
#[test]
fn node_shm_options_are_checked_on_the_command_line() {
    let dir = tmp("options");
    let script = r#"
"$BIN" node "$CASE" --shm --shm-prefix no_slash 2> prefix.err; echo $? > prefix.rc
"$BIN" node "$CASE" --shm-prefix a/ 2> requires.err; echo $? > requires.rc
"#;
    spawn_node(script, &[], &dir).wait();
    let err = read(&dir, "prefix.err");
    assert_eq!(rc(&dir, "prefix.rc"), 2, "{err}");
    assert!(err.contains("must be non-empty and end in '/'"), "{err}");
    assert!(!err.contains("ROS 2 node"), "DDS started first: {err}");
    let err = read(&dir, "requires.err");
    assert_eq!(rc(&dir, "requires.rc"), 2, "{err}");
    assert!(err.contains("--shm"), "{err}");
}

/// Without a namespace there is no test: the helper reports why, loudly.
#[test]
fn a_namespace_that_cannot_be_made_is_an_error_not_a_pass() {
    let dir = tmp("netns-fail");
    let e = spawn_in_netns_with("/nonexistent/unshare", "true", &[], &dir)
        .err()
        .expect("no unshare, yet a namespace");
    assert!(
        e.contains("cannot create a private network namespace"),
        "{e}"
    );
    // an unshare that runs but makes no namespace (here: `false`) is caught too
    let e = spawn_in_netns_with("false", "true", &[], &dir)
        .err()
        .expect("`false` made a namespace");
    assert!(
        e.contains("cannot create a private network namespace"),
        "{e}"
    );
}
