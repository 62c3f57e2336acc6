//! Shared-memory path: publish cost per frame and publish → receive latency, for 10k and 100k
//! particles (`cargo bench --bench shm`; not run in CI).
//!
//! One process, two threads, two iceoryx2 nodes on the inter-process service (the same path
//! as between processes; the consumer maps the publisher's segment just as another process
//! would). The publisher writes a synthetic cloud of n particles into each loaned sample
//! (`ShmPublisher::publish`, everything `run --shm` does per frame); the consumer waits on the
//! event, receives, and reads every pressure. Times on one clock (`CLOCK_REALTIME`, stamped in
//! the header just before send):
//! * publish: loan + write all columns + send + notify, per frame;
//! * latency (wake): stamp → the consumer holds the sample;
//! * latency (read): stamp → the consumer has summed every pressure of the cloud.
//!
//! For scale, it also times building the `sensor_msgs/PointCloud2` of the cloud and encoding
//! it with this crate's CDR encoder (what `--record` does per cloud before compressing). The
//! DDS path of the node, network hop included, is `benches/dds.rs`.
//!
//! Frames are paced (`PACE`) so the latency is the transport's, not a queue's. Without
//! `--bench` (as `cargo test --all-targets` runs it) it only publishes five small frames.

use isph_r::case;
use isph_r::particles::{Kind, Particles};
use isph_r::shm::{Consumer, ServiceNames, ShmOptions, ShmPublisher, Wake, wall_ns};
use isph_r::sink::Frame;
use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

const PACE: Duration = Duration::from_millis(10);

fn cloud(n: usize) -> Particles {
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

fn bench(n: usize, frames: u64) {
    let scene = case::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/hydrostatic.toml"),
        &[],
    )
    .unwrap();
    let names = ServiceNames::new(&format!("isph_bench/{}_{n}/", std::process::id())).unwrap();
    let opts = ShmOptions::default();
    let mut ps = cloud(n);
    let (ready_tx, ready_rx) = mpsc::channel();
    let cn = names.clone();
    let consumer = std::thread::spawn(move || {
        let c = Consumer::connect(&cn, &opts).unwrap();
        ready_tx.send(()).unwrap();
        let (mut wake, mut read, mut steps) = (Vec::new(), Vec::new(), 0u64);
        let mut checksum = 0.0;
        loop {
            let w = c.wait(Duration::from_secs(5)).unwrap();
            while let Some(s) = c.next_cloud().unwrap() {
                let got = wall_ns();
                let sum: f64 = s.pressure().unwrap().iter().sum();
                let done = wall_ns();
                let t0 = s.header().publish_wall_ns;
                wake.push((got - t0) as f64 * 1e-3);
                read.push((done - t0) as f64 * 1e-3);
                checksum += sum;
                steps += 1;
            }
            if w != Wake::Frame {
                return (wake, read, steps, checksum);
            }
        }
    });
    ready_rx.recv().unwrap();
    let mut p = ShmPublisher::create(&names, &scene, opts, n).unwrap();
    let mut publish = Vec::new();
    let mut encode = Vec::new();
    for step in 1..=frames {
        ps.p[step as usize % n] += 1.0; // the data changes from frame to frame
        let f = Frame {
            step,
            time: step as f64 * 1e-3,
            ..Frame::default()
        };
        let t = Instant::now();
        p.publish(&f, Some(&ps)).unwrap();
        publish.push(t.elapsed().as_secs_f64() * 1e6);
        let t = Instant::now();
        let pc = isph_r::msgs::build::particle_cloud(&ps, f.time);
        let bytes = isph_r::msgs::to_cdr(&pc).unwrap();
        encode.push(t.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(bytes);
        std::thread::sleep(PACE);
    }
    p.close().unwrap();
    let (mut wake, mut read, got, _) = consumer.join().unwrap();
    let bytes = isph_r::shm::layout::cloud_layout(n).1;
    println!(
        "{n} particles ({:.2} MB per cloud), {frames} frames, {got} received",
        bytes as f64 / 1e6
    );
    println!(
        "  shm publish (loan, write, send, notify)  {}",
        stats(&mut publish)
    );
    println!(
        "  shm latency, publish → sample in hand    {}",
        stats(&mut wake)
    );
    println!(
        "  shm latency, publish → all p read        {}",
        stats(&mut read)
    );
    println!(
        "  PointCloud2 build + CDR encode (no I/O)  {}",
        stats(&mut encode)
    );
}

fn main() {
    if std::env::args().any(|a| a == "--bench") {
        bench(10_000, 300);
        bench(100_000, 150);
    } else {
        // `cargo test --all-targets` runs this too (without --bench): a quick check it works
        bench(1_000, 5);
    }
}
