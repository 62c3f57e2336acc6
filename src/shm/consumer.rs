//! A small consumer API: connect to a tank's services, wait for frames, and read clouds and
//! sensor readings in place (`examples/shm_consumer.rs`, `tests/shm.rs`).
//!
//! ```no_run
//! use isph_r::shm::{Consumer, ServiceNames, ShmOptions, Wake};
//! use std::time::Duration;
//! let c = Consumer::connect(&ServiceNames::default(), &ShmOptions::default())?;
//! loop {
//!     let wake = c.wait(Duration::from_secs(1))?;
//!     while let Some(cloud) = c.next_cloud()? {
//!         let p = cloud.pressure()?; // &[f64] straight from shared memory
//!         println!("step {}: {} particles, p max {:?}", cloud.header().step, p.len(),
//!                  p.iter().cloned().reduce(f64::max));
//!     }
//!     if wake == Wake::End { break; }
//! }
//! # Ok::<_, isph_r::shm::ShmError>(())
//! ```

use super::layout::{self, CloudHeader, Column, SensorsHeader};
use super::{EVENT_END, EVENT_FRAME, Ipc, ServiceNames, ShmError, ShmOptions};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use std::time::Duration;

/// What ended a [`Consumer::wait`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// At least one frame was published (read it with `next_cloud` / `next_sensors`).
    Frame,
    /// The publisher finished; the samples it sent before are still to be read.
    End,
    /// Nothing happened within the timeout.
    Timeout,
}

/// A subscriber to the particle, sensor and event services of one tank.
pub struct Consumer {
    names: ServiceNames,
    particles: Subscriber<Ipc, [u8], ()>,
    sensors: Subscriber<Ipc, [u8], ()>,
    listener: Listener<Ipc>,
    _services: (super::PubSub, super::PubSub, super::EventService),
    _node: Node<Ipc>,
}

impl Consumer {
    /// Opens, or creates when the solver has not started yet, the services of `names` with the
    /// settings `opts` (use the solver's; see the module docs of [`super`]).
    pub fn connect(names: &ServiceNames, opts: &ShmOptions) -> Result<Self, ShmError> {
        let node = super::node("isph-r-consumer")?;
        let particles = super::open_pubsub(&node, &names.particles(), opts, 1)?;
        let sensors = super::open_pubsub(&node, &names.sensors(), opts, 1)?;
        let events = super::open_events(&node, &names.events())?;
        let sub = |s: &super::PubSub, name: String| {
            s.subscriber_builder()
                .create()
                .map_err(|e| ShmError::service(&name, "create subscriber", e))
        };
        let listener = events
            .listener_builder()
            .create()
            .map_err(|e| ShmError::service(&names.events(), "create listener", e))?;
        Ok(Self {
            names: names.clone(),
            particles: sub(&particles, names.particles())?,
            sensors: sub(&sensors, names.sensors())?,
            listener,
            _services: (particles, sensors, events),
            _node: node,
        })
    }

    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    /// Waits at most `timeout` for the publisher's next event. Call this (or the `next_*`
    /// methods) regularly: a subscriber connects to a publisher that appeared only then.
    pub fn wait(&self, timeout: Duration) -> Result<Wake, ShmError> {
        let mut wake = Wake::Timeout;
        let mut seen = |a: iceoryx2::port::EventActivation| {
            let id = a.id.as_value();
            if id == EVENT_END {
                wake = Wake::End;
            } else if id == EVENT_FRAME && wake == Wake::Timeout {
                wake = Wake::Frame;
            }
        };
        self.listener
            .timed_wait(&mut seen, timeout)
            .map_err(|e| ShmError::service(&self.names.events(), "wait", e))?;
        // collect what else is pending, so an END right behind a FRAME is not missed
        self.listener
            .try_wait(&mut seen)
            .map_err(|e| ShmError::service(&self.names.events(), "wait", e))?;
        // a subscriber connects to a new publisher only when it looks for samples; do it here
        // so that a consumer that waits but reads late still gets what was queued for it,
        // even once the publisher has gone
        for (sub, name) in [
            (&self.particles, self.names.particles()),
            (&self.sensors, self.names.sensors()),
        ] {
            sub.has_samples()
                .map_err(|e| ShmError::service(&name, "connect to the publisher", e))?;
        }
        Ok(wake)
    }

    /// The oldest cloud not yet read, checked; None when there is none.
    pub fn next_cloud(&self) -> Result<Option<CloudSample>, ShmError> {
        let name = || self.names.particles();
        let Some(sample) = self
            .particles
            .receive()
            .map_err(|e| ShmError::service(&name(), "receive", e))?
        else {
            return Ok(None);
        };
        let (header, columns) =
            layout::read_cloud(sample.payload()).map_err(|detail| ShmError::Layout {
                service: name(),
                detail,
            })?;
        Ok(Some(CloudSample {
            sample,
            header,
            columns,
        }))
    }

    /// The oldest sensor sample not yet read, checked; None when there is none.
    pub fn next_sensors(&self) -> Result<Option<SensorSample>, ShmError> {
        let name = || self.names.sensors();
        let Some(sample) = self
            .sensors
            .receive()
            .map_err(|e| ShmError::service(&name(), "receive", e))?
        else {
            return Ok(None);
        };
        let (header, names, values) =
            layout::read_sensors(sample.payload()).map_err(|detail| ShmError::Layout {
                service: name(),
                detail,
            })?;
        Ok(Some(SensorSample {
            header,
            names,
            values,
        }))
    }
}

/// A received cloud, borrowed from shared memory until dropped (a consumer may hold at most
/// [`super::SUBSCRIBER_MAX_BORROWED`] at once).
pub struct CloudSample {
    sample: Sample<Ipc, [u8], ()>,
    header: CloudHeader,
    columns: Vec<Column>,
}

impl CloudSample {
    pub fn header(&self) -> &CloudHeader {
        &self.header
    }
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }
    /// The payload bytes as published.
    pub fn bytes(&self) -> &[u8] {
        self.sample.payload()
    }
    fn column(&self, name: &str) -> Result<&Column, ShmError> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| ShmError::Layout {
                service: "particles".into(),
                detail: layout::LayoutError::Column {
                    name: name.into(),
                    reason: "is not in the cloud".into(),
                },
            })
    }
    /// A float64 column by name, in place.
    pub fn f64_column(&self, name: &str) -> Result<&[f64], ShmError> {
        layout::f64_column(
            self.sample.payload(),
            self.column(name)?,
            self.header.particle_count,
        )
        .map_err(|detail| ShmError::Layout {
            service: "particles".into(),
            detail,
        })
    }
    /// A uint8 column by name, in place.
    pub fn u8_column(&self, name: &str) -> Result<&[u8], ShmError> {
        layout::u8_column(
            self.sample.payload(),
            self.column(name)?,
            self.header.particle_count,
        )
        .map_err(|detail| ShmError::Layout {
            service: "particles".into(),
            detail,
        })
    }
    /// Horizontal positions, m.
    pub fn x(&self) -> Result<&[f64], ShmError> {
        self.f64_column("x")
    }
    /// Vertical positions, m.
    pub fn z(&self) -> Result<&[f64], ShmError> {
        self.f64_column("z")
    }
    /// Pressures, Pa.
    pub fn pressure(&self) -> Result<&[f64], ShmError> {
        self.f64_column("pressure")
    }
    /// Particle kinds: 0 fluid, 1 wall, 2 dummy.
    pub fn kind(&self) -> Result<&[u8], ShmError> {
        self.u8_column("kind")
    }
}

/// A received sensor sample (copied out: it is small).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSample {
    pub header: SensorsHeader,
    /// `(name, unit)` per sensor, in the case's order.
    pub names: Vec<(String, String)>,
    /// One value per sensor; NaN when it did not sample on this step.
    pub values: Vec<f64>,
}
