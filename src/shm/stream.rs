//! The shared-memory stream of a front end that steps a simulation (`isph-r run --shm`,
//! `isph-r node --shm`): one place for what both do around [`ShmPublisher`], so that they say
//! and do the same.
//!
//! * [`ShmStream::start`] creates the publisher before the first step and says where it
//!   publishes;
//! * [`ShmStream::publish`] sends a step's frame with the cloud written from the solver's
//!   arrays; a failure is reported once and ends the publishing (the run goes on, and
//!   [`ShmClosing::finish`] returns the error so the front end exits non-zero);
//! * [`ShmStream::close_in_background`] sends the end event and keeps the ports open for
//!   [`super::publisher::LINGER`] on a thread, while the front end finishes its other outputs;
//!   [`ShmClosing::finish`] joins it and prints what was published.
//!
//! The front ends call `close_in_background` on every way out of their stepping loop (the
//! end, a failed step, SIGINT/SIGTERM), so consumers always get the end event.

use super::publisher::PublishStats;
use super::{ServiceNames, ShmError, ShmOptions, ShmPublisher};
use crate::case::Scene;
use crate::particles::Particles;
use crate::sink::Frame;

/// A publisher of a stepping run's frames (see the module docs).
pub struct ShmStream {
    publisher: ShmPublisher,
    error: Option<ShmError>,
}

impl ShmStream {
    /// Creates the publisher on `names` with `opts`, its memory sized for `particles`, and
    /// says so on stderr.
    pub fn start(
        names: &ServiceNames,
        opts: ShmOptions,
        scene: &Scene,
        particles: usize,
    ) -> Result<Self, ShmError> {
        let publisher = ShmPublisher::create(names, scene, opts, particles)?;
        eprintln!(
            "publishing on shared memory: {0}particles, {0}sensors, {0}events",
            names.prefix()
        );
        Ok(Self {
            publisher,
            error: None,
        })
    }

    /// Whether frames still go out (no publish has failed).
    pub fn active(&self) -> bool {
        self.error.is_none()
    }

    /// Publishes a step's frame, the cloud from `particles` (the frame need not carry a
    /// `PointCloud2`). After a failure, which it reports, it does nothing.
    pub fn publish(&mut self, f: &Frame, particles: &Particles) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.publisher.publish(f, Some(particles)) {
            eprintln!("error publishing on shared memory: {e}; publishing stops here");
            self.error = Some(e);
        }
    }

    pub fn names(&self) -> &ServiceNames {
        self.publisher.names()
    }

    /// Ends the stream: the end event now, the ports closed after the linger, on a thread.
    pub fn close_in_background(self) -> ShmClosing {
        let names = self.publisher.names().clone();
        let publisher = self.publisher;
        ShmClosing {
            names,
            closing: std::thread::spawn(move || publisher.close()),
            error: self.error,
        }
    }
}

/// A stream being closed ([`ShmStream::close_in_background`]).
pub struct ShmClosing {
    names: ServiceNames,
    closing: std::thread::JoinHandle<Result<PublishStats, ShmError>>,
    error: Option<ShmError>,
}

impl ShmClosing {
    /// Waits for the close, prints what was published (or why the end failed) and returns
    /// the first error of the stream, a failed publish or a failed end.
    pub fn finish(self) -> Result<PublishStats, ShmError> {
        let closed = self
            .closing
            .join()
            .expect("the shared-memory publisher panicked");
        match &closed {
            Ok(s) => eprintln!(
                "published {} clouds and {} sensor samples on {}particles ({:.1} µs per frame)",
                s.clouds,
                s.sensor_samples,
                self.names.prefix(),
                s.busy.as_secs_f64() * 1e6 / s.frames.max(1) as f64
            ),
            Err(e) => eprintln!("error ending the shared-memory stream: {e}"),
        }
        match self.error {
            Some(e) => Err(e),
            None => closed,
        }
    }
}
