//! The DDS path of the ROS 2 node, side by side with `benches/shm.rs`: publish cost per frame
//! and publish → receive latency of the particle cloud for 10k and 100k particles
//! (`cargo bench --bench dds`; not run in CI).
//!
//! **Network.** DDS must never send on a real interface: this program re-executes itself
//! under `unshare -rn` (a user and network namespace holding only loopback, brought up with a
//! multicast route for discovery) unless it is already in such a namespace, and refuses to
//! run when any interface other than `lo` is visible. On top of that the participants are
//! the node's own ([`isph_r::ros2::RosNode`]), limited to 127.0.0.1.
//!
//! **What is timed.** One process, two ROS 2 nodes, each on its own DDS participant (as two
//! programs would be): the publisher is the node's own sink, [`RosPublisher`], whose
//! particle-cloud publisher has the node's QoS (`sensor_qos`: REP-2003 sensor data, best
//! effort, keep last 5, volatile); the subscriber asks for the same QoS and runs the way the
//! node reads its piston commands (ros2-client's async stream on its own thread). Per frame:
//! * build: `particle_cloud` — the `sensor_msgs/PointCloud2` of the particle arrays, what the
//!   node does per step before publishing (`Frame::from_step`);
//! * publish: `RosPublisher::frame` with that cloud (the clone the node makes, CDR
//!   serialisation, hand-over to RustDDS);
//! * latency (in hand): wall clock just before the publish call → the subscriber has the
//!   deserialised message;
//! * latency (all p read): → the subscriber has summed every pressure of the cloud.
//!
//! Frames are paced (`PACE`, as in `benches/shm.rs`) so the latency is the transport's, not
//! a queue's. Best effort may drop clouds: the count received is printed. Without `--bench`
//! (as `cargo test --all-targets` runs it) it only sends a few small frames.

use isph_r::msgs::build::particle_cloud;
use isph_r::msgs::{PointCloud2, Time};
use isph_r::particles::{Kind, Particles};
use isph_r::ros2::{RosNode, RosPublisher, TOPIC_PARTICLES, sensor_qos};
use isph_r::shm::wall_ns;
use isph_r::sink::{Frame, Sink};
use std::os::unix::process::CommandExt;
use std::sync::mpsc;
use std::time::{Duration, Instant};

const PACE: Duration = Duration::from_millis(10);
/// Set in the re-executed program, inside the namespace.
const IN_NETNS: &str = "ISPH_BENCH_IN_NETNS";

/// The network interfaces this process sees (its network namespace's).
fn interfaces() -> Vec<String> {
    std::fs::read_to_string("/proc/self/net/dev")
        .expect("/proc/self/net/dev")
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next().map(|s| s.trim().to_string()))
        .collect()
}

/// Runs the rest of `main` in a private network namespace with only loopback: re-executes
/// this program there (never returns) unless already inside one.
fn into_private_netns() {
    if std::env::var_os(IN_NETNS).is_some() {
        let ifs = interfaces();
        assert!(
            ifs == ["lo"],
            "not a private network namespace (interfaces {ifs:?}): DDS would reach the network"
        );
        return;
    }
    let exe = std::env::current_exe().expect("the bench's own path");
    let script = "set -e; ip link set lo up; ip link set lo multicast on; \
                  ip route add 224.0.0.0/4 dev lo; exec \"$0\" \"$@\"";
    let e = std::process::Command::new("unshare")
        .args(["-rn", "sh", "-c", script])
        .arg(exe)
        .args(std::env::args_os().skip(1))
        .env(IN_NETNS, "1")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_DOMAIN_ID")
        .exec();
    panic!(
        "cannot run `unshare -rn` ({e}); the DDS benchmark runs only in a private network \
         namespace (unprivileged user namespaces must be allowed)"
    );
}

fn cloud(n: usize) -> Particles {
    // the same synthetic tank as benches/shm.rs
    let mut ps = Particles::default();
    let side = (n as f64).sqrt().ceil() as usize;
    for i in 0..n {
        let (a, b) = ((i % side) as f64, (i / side) as f64);
        ps.push(Kind::Fluid, [a * 0.01, b * 0.01], 1e-4, [0.0; 2], i as u32);
        ps.vel[i] = [0.1 * a, -0.1 * b];
        ps.p[i] = 1000.0 * 9.81 * (side as f64 - b) * 0.01;
    }
    ps
}

fn stats(v: &mut [f64]) -> String {
    if v.is_empty() {
        return "(none)".into();
    }
    v.sort_by(f64::total_cmp);
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    format!(
        "median {:8.1} µs   p90 {:8.1} µs   p99 {:8.1} µs   (n = {})",
        q(0.5),
        q(0.9),
        q(0.99),
        v.len()
    )
}

/// The sum of a cloud's pressures, read from its bytes as a subscriber would.
fn pressure_sum(pc: &PointCloud2) -> f64 {
    let off = pc
        .fields
        .iter()
        .find(|f| f.name == "pressure")
        .expect("a pressure field")
        .offset as usize;
    pc.data
        .chunks_exact(pc.point_step as usize)
        .map(|d| f64::from_le_bytes(d[off..off + 8].try_into().unwrap()))
        .sum()
}

/// What the subscriber saw of one message: its step, wall ns when in hand, when read.
type Arrival = (u64, u64, u64);

fn bench(n: usize, frames: u64) {
    let ns = format!("/isph_bench_{}", std::process::id());
    let mut sub_node = RosNode::new("dds_bench_sub", &ns).unwrap();
    let sub = sub_node
        .subscription::<PointCloud2>(TOPIC_PARTICLES, sensor_qos())
        .unwrap();
    let (tx, rx) = mpsc::channel::<Arrival>();
    std::thread::spawn(move || {
        use smol::stream::StreamExt;
        let _node = sub_node;
        smol::block_on(async {
            let mut s = std::pin::pin!(sub.async_stream());
            while let Some(m) = s.next().await {
                let got = wall_ns();
                let (pc, _) = m.expect("a readable cloud");
                std::hint::black_box(pressure_sum(&pc));
                let done = wall_ns();
                // the step travels as the stamp, in ms
                let step = (pc.header.stamp.as_secs() * 1e3).round() as u64;
                if tx.send((step, got, done)).is_err() {
                    break;
                }
            }
        })
    });
    let mut publisher = RosPublisher::new(RosNode::new("dds_bench_pub", &ns).unwrap()).unwrap();
    let mut ps = cloud(n);
    let frame = |ps: &Particles, step: u64| {
        let mut pc = particle_cloud(ps, 0.0);
        pc.header.stamp = Time::from_secs(step as f64 * 1e-3);
        Frame {
            step,
            particles: Some(pc),
            ..Frame::default()
        }
    };
    // discovery: step 0 until the subscriber has one (volatile: nothing before the match)
    let start = Instant::now();
    loop {
        publisher.frame(&frame(&ps, 0)).unwrap();
        if rx.recv_timeout(PACE).is_ok() {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the subscriber never matched"
        );
    }
    std::thread::sleep(Duration::from_millis(200));
    while rx.try_recv().is_ok() {}
    let (mut build, mut publish, mut stamps) = (Vec::new(), Vec::new(), Vec::new());
    for step in 1..=frames {
        ps.p[step as usize % n] += 1.0; // the data changes from frame to frame
        let t = Instant::now();
        let f = frame(&ps, step);
        build.push(t.elapsed().as_secs_f64() * 1e6);
        let t0 = wall_ns();
        let t = Instant::now();
        publisher.frame(&f).unwrap();
        publish.push(t.elapsed().as_secs_f64() * 1e6);
        stamps.push(t0);
        std::thread::sleep(PACE);
    }
    let (mut wake, mut read, mut got) = (Vec::new(), Vec::new(), 0);
    while let Ok((step, in_hand, done)) = rx.recv_timeout(Duration::from_secs(2)) {
        if step == 0 || step > frames {
            continue;
        }
        let t0 = stamps[step as usize - 1];
        wake.push((in_hand - t0) as f64 * 1e-3);
        read.push((done - t0) as f64 * 1e-3);
        got += 1;
    }
    let mut total: Vec<f64> = build.iter().zip(&publish).map(|(a, b)| a + b).collect();
    let bytes = isph_r::msgs::to_cdr(&frame(&ps, 0).particles.unwrap())
        .unwrap()
        .len();
    println!(
        "{n} particles ({:.2} MB CDR per cloud), {frames} frames, {got} received",
        bytes as f64 / 1e6
    );
    println!(
        "  build PointCloud2                        {}",
        stats(&mut build)
    );
    println!(
        "  DDS publish call (RosPublisher::frame)   {}",
        stats(&mut publish)
    );
    println!(
        "  DDS publish, build + call                {}",
        stats(&mut total)
    );
    println!(
        "  DDS latency, publish → message in hand   {}",
        stats(&mut wake)
    );
    println!(
        "  DDS latency, publish → all p read        {}",
        stats(&mut read)
    );
}

fn main() {
    into_private_netns();
    let load = || std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    if std::env::args().any(|a| a == "--bench") {
        println!("load average before: {}", load().trim());
        bench(10_000, 300);
        bench(100_000, 150);
        println!("load average after: {}", load().trim());
    } else {
        // `cargo test --all-targets` runs this too (without --bench): a quick check it works
        bench(1_000, 5);
    }
}
