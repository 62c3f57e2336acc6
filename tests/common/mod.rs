//! Helpers shared by the integration tests that read recordings and compare particle clouds
//! (`tests/ros2.rs`, `tests/node_shm.rs`, `tests/shm.rs`), the private network namespace
//! of the tests that start DDS ([`netns`]), a checkpoint's byte layout
//! ([`checkpoint_bytes`]), a shared-memory consumer ([`shm`]) and the fuzz tests' proptest
//! configuration ([`fuzz`]). Each test crate compiles its own copy and uses a part of it.
#![allow(dead_code)]

pub mod checkpoint_bytes;
pub mod fuzz;
pub mod netns;
pub mod shm;

use isph_r::msgs::build::point_cloud_columns;
use isph_r::record::{self, ReplayOptions};
use isph_r::sink::{Frame, Sink, SinkError};
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Every frame of a recording, decoded by the recorder's own replay.
pub fn frames(path: &Path) -> Vec<Frame> {
    struct Collect(Arc<Mutex<Vec<Frame>>>);
    impl Sink for Collect {
        fn frame(&mut self, f: &Frame) -> Result<(), SinkError> {
            self.0.lock().unwrap().push(f.clone());
            Ok(())
        }
        fn finish(self: Box<Self>) -> Result<(), SinkError> {
            Ok(())
        }
    }
    let v = Arc::new(Mutex::new(Vec::new()));
    let opts = ReplayOptions {
        rate: 0.0,
        topics: vec![],
    };
    let sink = Collect(v.clone());
    record::replay(path, &opts, move |_| {
        Ok(vec![Box::new(sink) as Box<dyn Sink>])
    })
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let frames = v.lock().unwrap();
    frames.clone()
}

/// A cloud as a consumer saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct Cloud {
    pub step: u64,
    pub time: f64,
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    pub p: Vec<f64>,
}

/// The clouds among recorded frames.
pub fn clouds(frames: &[Frame]) -> Vec<Cloud> {
    frames
        .iter()
        .filter_map(|f| {
            let pc = f.particles.as_ref()?;
            let c = point_cloud_columns(pc).unwrap();
            Some(Cloud {
                step: f.step,
                time: f.time,
                x: c.pos.iter().map(|r| r[0]).collect(),
                z: c.pos.iter().map(|r| r[1]).collect(),
                p: c.p,
            })
        })
        .collect()
}

/// The clouds of a recording.
pub fn recorded_clouds(path: &Path) -> Vec<Cloud> {
    clouds(&frames(path))
}

/// Every received cloud equals the recorded one of the same step, bit for bit, and none is
/// missing.
pub fn same_clouds(got: &[Cloud], want: &[Cloud], who: &str) {
    assert!(!want.is_empty(), "the recording has no clouds");
    let steps = |c: &[Cloud]| c.iter().map(|c| c.step).collect::<Vec<_>>();
    assert_eq!(steps(got), steps(want), "{who}: steps received");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (g, w) in got.iter().zip(want) {
        let at = format!("{who}, step {}", w.step);
        assert_eq!(g.time.to_bits(), w.time.to_bits(), "{at}: time");
        assert_eq!(g.p.len(), w.p.len(), "{at}: particle count");
        assert_eq!(bits(&g.p), bits(&w.p), "{at}: pressures");
        assert_eq!(bits(&g.x), bits(&w.x), "{at}: x");
        assert_eq!(bits(&g.z), bits(&w.z), "{at}: z");
    }
    // the run is not trivial: the pressure field is there
    assert!(
        want.last().unwrap().p.iter().any(|&p| p > 1000.0),
        "no hydrostatic pressure in the last cloud"
    );
}
