//! A shared-memory consumer in the test process (`tests/shm.rs`, `tests/node_shm.rs`): what it
//! collects from a stream, and the sensor samples of a recording in the same form, so the
//! two compare bit for bit.

use super::Cloud;
use isph_r::shm::{Consumer, ServiceNames, ShmOptions, Wake};
use isph_r::sink::Frame;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// What a consumer in this process collected.
#[derive(Default)]
pub struct Received {
    pub clouds: Vec<Cloud>,
    /// (step, bits of the values) per sensor sample.
    pub sensors: Vec<(u64, Vec<u64>)>,
    pub ended: bool,
}

/// Reads clouds and sensors until the end event or `idle` without events; `progress` gets
/// the number of clouds after each.
pub fn consume(c: &Consumer, idle: Duration, progress: Option<&mpsc::Sender<usize>>) -> Received {
    let mut r = Received::default();
    let mut last = Instant::now();
    loop {
        let wake = c.wait(Duration::from_millis(100)).unwrap();
        if wake != Wake::Timeout {
            last = Instant::now();
        }
        while let Some(s) = c.next_cloud().unwrap() {
            let h = *s.header();
            assert_eq!(s.x().unwrap().len(), h.particle_count);
            r.clouds.push(Cloud {
                step: h.step,
                time: h.time,
                x: s.x().unwrap().to_vec(),
                z: s.z().unwrap().to_vec(),
                p: s.pressure().unwrap().to_vec(),
            });
            if let Some(tx) = progress {
                let _ = tx.send(r.clouds.len());
            }
        }
        while let Some(s) = c.next_sensors().unwrap() {
            let bits = s.values.iter().map(|x| x.to_bits()).collect();
            r.sensors.push((s.header.step, bits));
        }
        if wake == Wake::End {
            r.ended = true;
            return r;
        }
        if last.elapsed() > idle {
            return r;
        }
    }
}

/// A consumer on `prefix` in a thread of this process, connected (creating the services)
/// before this returns; it reads as [`consume`] does.
pub fn consumer_thread(
    prefix: &str,
    options: ShmOptions,
    progress: Option<mpsc::Sender<usize>>,
    idle: Duration,
) -> std::thread::JoinHandle<Received> {
    let names = ServiceNames::new(prefix).unwrap();
    let (ready_tx, ready_rx) = mpsc::channel();
    let h = std::thread::spawn(move || {
        let c = Consumer::connect(&names, &options).unwrap();
        ready_tx.send(()).unwrap();
        consume(&c, idle, progress.as_ref())
    });
    ready_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("consumer did not connect");
    h
}

/// The sensor samples recorded frames hold, as [`Received::sensors`]: (step, bits of each
/// reading of `names`, NaN where a sensor did not sample), for the frames where any sampled.
pub fn recorded_sensors(frames: &[Frame], names: &[String]) -> Vec<(u64, Vec<u64>)> {
    frames
        .iter()
        .filter(|f| f.readings(names).iter().any(Option::is_some))
        .map(|f| {
            let v = f.readings(names);
            (
                f.step,
                v.iter().map(|x| x.unwrap_or(f64::NAN).to_bits()).collect(),
            )
        })
        .collect()
}
