//! The publisher: a [`Sink`] that sends each frame's cloud and sensor readings over iceoryx2
//! and wakes the consumers.
//!
//! Per frame: loan a `[u8]` sample of exactly the cloud's size ([`layout::cloud_layout`]),
//! write the header and the columns into it in place, stamp the wall clock, send; the same for
//! the sensor readings when any sensor sampled; then notify [`super::EVENT_FRAME`]. The
//! publisher's memory grows by powers of two when the particle count outgrows it
//! (`AllocationStrategy::PowerOfTwo`), so a changed count never fails a loan.

use super::layout::{self, CloudSource};
use super::{EVENT_END, EVENT_FRAME, Ipc, ServiceNames, ShmError, ShmOptions};
use crate::case::Scene;
use crate::msgs::PointCloud2;
use crate::msgs::build::{POINT_FIELDS, POINT_STEP};
use crate::particles::Particles;
use crate::sink::{Frame, Sink, SinkError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// How long [`ShmPublisher::close`] keeps the ports open after the end event when anyone
/// subscribes. An iceoryx2 subscriber connects to a new publisher only when it next looks for
/// samples; samples queued for it survive the publisher once it has, but a stream that starts
/// and ends before the consumer looks even once (a short replay, a consumer descheduled on a
/// busy machine) would be lost to it. The end is therefore held back this long, never more.
pub const LINGER: Duration = Duration::from_millis(500);

/// What a publisher sent.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PublishStats {
    /// Frames handled.
    pub frames: u64,
    /// Clouds sent.
    pub clouds: u64,
    /// Sensor samples sent.
    pub sensor_samples: u64,
    /// Wall time spent publishing (loan, write, send, notify), all frames together.
    pub busy: Duration,
}

/// Publishes frames on the services of one prefix. Create one per tank with [`Self::create`];
/// it is a [`Sink`] (clouds from the frame's `PointCloud2`, as in a replay), and
/// [`Self::publish`] also takes the solver's particle arrays, which `run` and the node pass so
/// the cloud is written straight from them.
pub struct ShmPublisher {
    names: ServiceNames,
    cloud: Publisher<Ipc, [u8], ()>,
    sensors: Publisher<Ipc, [u8], ()>,
    notifier: Notifier<Ipc>,
    // the services and the node outlive the ports made from them
    _services: (super::PubSub, super::PubSub, super::EventService),
    _node: Node<Ipc>,
    /// `(name, unit)` per sensor, and the names alone (to look readings up in a frame).
    sensor_names: Vec<(String, String)>,
    sensor_keys: Vec<String>,
    spacing: f64,
    stats: PublishStats,
}

impl ShmPublisher {
    /// Opens or creates the services of `names` with the settings `opts` and creates the
    /// publisher's ports. `expected_particles` sizes the first memory segment (it grows when
    /// needed). The sensors are those of `scene`, in its order.
    pub fn create(
        names: &ServiceNames,
        scene: &Scene,
        opts: ShmOptions,
        expected_particles: usize,
    ) -> Result<Self, ShmError> {
        let removed = super::remove_dead_nodes();
        if removed > 0 {
            eprintln!("shm: removed the stale resources of {removed} dead iceoryx2 node(s)");
        }
        let node = super::node("isph-r-publisher")?;
        let particles = super::open_pubsub(&node, &names.particles(), &opts, 1)?;
        let sensors = super::open_pubsub(&node, &names.sensors(), &opts, 1)?;
        let events = super::open_events(&node, &names.events())?;
        let initial = layout::cloud_layout(expected_particles.max(64)).1;
        let cloud = particles
            .publisher_builder()
            .initial_max_slice_len(initial)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ShmError::service(&names.particles(), "create publisher", e))?;
        let sensor_names: Vec<(String, String)> = scene
            .sensors
            .iter()
            .map(|s| {
                let sensor = crate::sensors::Sensor::from_spec(s, scene);
                (sensor.name.clone(), sensor.unit().to_string())
            })
            .collect();
        let sensor_pub = sensors
            .publisher_builder()
            .initial_max_slice_len(layout::sensors_bytes(&sensor_names).max(64))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ShmError::service(&names.sensors(), "create publisher", e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| ShmError::service(&names.events(), "create notifier", e))?;
        let sensor_keys = sensor_names.iter().map(|(n, _)| n.clone()).collect();
        Ok(Self {
            names: names.clone(),
            cloud,
            sensors: sensor_pub,
            notifier,
            _services: (particles, sensors, events),
            _node: node,
            sensor_names,
            sensor_keys,
            spacing: scene.particles.spacing,
            stats: PublishStats::default(),
        })
    }

    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    pub fn stats(&self) -> PublishStats {
        self.stats
    }

    /// Publishes one frame: the cloud from `particles` when given, else from the frame's
    /// `PointCloud2` when it has one (else no cloud this frame); the sensor readings when any
    /// sensor sampled; then wakes the consumers.
    pub fn publish(&mut self, f: &Frame, particles: Option<&Particles>) -> Result<(), ShmError> {
        let start = Instant::now();
        let src = match (particles, &f.particles) {
            (Some(ps), _) => Some(CloudSource::Particles(ps)),
            (None, Some(pc)) => {
                check_point_cloud(pc).map_err(|detail| ShmError::Service {
                    service: self.names.particles(),
                    action: "publish a replayed cloud",
                    detail,
                })?;
                Some(CloudSource::PointCloud(pc))
            }
            (None, None) => None,
        };
        if let Some(src) = src {
            self.send_cloud(f.step, f.time, &src)?;
        }
        let values = f.readings(&self.sensor_keys);
        if values.iter().any(Option::is_some) {
            self.send_sensors(f.step, f.time, &values)?;
        }
        self.notify(EVENT_FRAME)?;
        self.stats.frames += 1;
        self.stats.busy += start.elapsed();
        Ok(())
    }

    /// Sends one cloud (without the frame's wake-up event).
    pub fn send_cloud(
        &mut self,
        step: u64,
        time: f64,
        src: &CloudSource<'_>,
    ) -> Result<(), ShmError> {
        let len = layout::cloud_layout(src.len()).1;
        let mut sample = self
            .cloud
            .loan_slice_uninit(len)
            .map_err(|e| ShmError::service(&self.names.particles(), "loan", e))?;
        layout::write_cloud(sample.payload_mut(), step, time, self.spacing, src);
        // SAFETY: `write_cloud` initialises every byte of the payload: header, descriptors,
        // each column, and the zero padding after the flag columns (tested in `layout`).
        let mut sample = unsafe { sample.assume_init() };
        layout::stamp(sample.payload_mut(), true, super::wall_ns());
        sample
            .send()
            .map_err(|e| ShmError::service(&self.names.particles(), "send", e))?;
        self.stats.clouds += 1;
        Ok(())
    }

    fn send_sensors(&mut self, step: u64, time: f64, v: &[Option<f64>]) -> Result<(), ShmError> {
        let len = layout::sensors_bytes(&self.sensor_names);
        let mut sample = self
            .sensors
            .loan_slice_uninit(len)
            .map_err(|e| ShmError::service(&self.names.sensors(), "loan", e))?;
        layout::write_sensors(sample.payload_mut(), step, time, &self.sensor_names, v);
        // SAFETY: `write_sensors` initialises the header, every value and the names block,
        // which together are the whole payload (its length is asserted there).
        let mut sample = unsafe { sample.assume_init() };
        layout::stamp(sample.payload_mut(), false, super::wall_ns());
        sample
            .send()
            .map_err(|e| ShmError::service(&self.names.sensors(), "send", e))?;
        self.stats.sensor_samples += 1;
        Ok(())
    }

    fn notify(&self, id: usize) -> Result<(), ShmError> {
        self.notifier
            .notify_with_custom_event_id(EventId::new(id))
            .map(|_| ())
            .map_err(|e| ShmError::service(&self.names.events(), "notify", e))
    }

    /// Tells the consumers the stream has ended ([`EVENT_END`]) and closes the ports, after
    /// [`LINGER`] when there are consumers (see there).
    pub fn close(self) -> Result<PublishStats, ShmError> {
        self.notify(EVENT_END)?;
        let subscribers = self._services.0.dynamic_config().number_of_subscribers()
            + self._services.1.dynamic_config().number_of_subscribers();
        if subscribers > 0 {
            std::thread::sleep(LINGER);
        }
        Ok(self.stats)
    }
}

/// Checks that a cloud has isph-r's `PointCloud2` layout (what `replay` decodes).
fn check_point_cloud(pc: &PointCloud2) -> Result<(), String> {
    let got: Vec<(&str, u32, u8)> = pc
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.datatype))
        .collect();
    let n = pc.width as usize * pc.height as usize;
    if got != POINT_FIELDS || pc.point_step != POINT_STEP || pc.is_bigendian {
        Err(format!(
            "point cloud layout {got:?} (point step {}) is not isph-r's",
            pc.point_step
        ))
    } else if pc.data.len() != n * POINT_STEP as usize {
        Err(format!(
            "point cloud of {n} points has {} bytes of data, expected {}",
            pc.data.len(),
            n * POINT_STEP as usize
        ))
    } else {
        Ok(())
    }
}

impl Sink for ShmPublisher {
    fn frame(&mut self, f: &Frame) -> Result<(), SinkError> {
        Ok(self.publish(f, None)?)
    }
    fn finish(self: Box<Self>) -> Result<(), SinkError> {
        self.close()?;
        Ok(())
    }
}
