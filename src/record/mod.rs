//! Recordings: every topic of a run written to an MCAP file in rosbag2's MCAP profile, and
//! reading them back (`inspect`, `replay`).
//!
//! * File format: MCAP (<https://mcap.dev/spec>), profile `ros2` (rosbag2's storage plugin,
//!   <https://mcap.dev/spec/registry#ros2>): schemas of encoding `ros2msg` (the `.msg` text of
//!   `msgs/` with its dependencies, see [`crate::msgs::schema_text`]), messages of encoding
//!   `cdr` (OMG CDR, little-endian, as a ROS 2 publisher sends them), zstd-compressed chunks.
//! * Times: `log_time` = `publish_time` = the message's simulated time in nanoseconds since
//!   t = 0 (a simulation has no wall clock of interest; `/clock` carries the same time, so a
//!   player with `use_sim_time` is consistent). The MCAP `sequence` of every message is its
//!   step number (mod 2³²), which is how `replay` groups messages back into frames.
//! * The resolved case is stored as MCAP metadata `isph_r.case` (key `case.toml`), with the
//!   program version, so a recording says exactly what produced it.
//! * Crash safety: the recorder, not the writer, ends chunks, and only between frames: after a
//!   frame, the current chunk is finished and flushed to the file once
//!   [`RecordOptions::flush_interval`] of wall time has passed or it holds
//!   [`RecordOptions::chunk_size`] bytes of messages. A streaming reader recovers every
//!   finished chunk of a file whose writer was killed, so what is lost is at most the frames of
//!   the last interval, and what is recovered is whole frames.

mod read;

pub use read::{
    InspectReport, ReadError, ReplayOptions, TopicInfo, inspect, recorded_case, replay,
};

use crate::case::{self, Scene};
use crate::msgs::{
    Clock, PistonCommand, PointCloud2, PressureSensorArray, RosMessage, SolverStatus,
    WaveGaugeArray, schema_text, to_cdr,
};
use crate::sink::{Frame, Sink, SinkError};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Every topic a recording holds and its message type.
pub const TOPICS: [(&str, &str); 6] = [
    ("/clock", Clock::NAME),
    ("/isph/status", SolverStatus::NAME),
    ("/isph/pressure", PressureSensorArray::NAME),
    ("/isph/wave_gauges", WaveGaugeArray::NAME),
    ("/wavemaker/piston", PistonCommand::NAME),
    ("/isph/particles", PointCloud2::NAME),
];

/// The metadata record holding the resolved case.
pub const CASE_METADATA: &str = "isph_r.case";

/// How a run is recorded.
#[derive(Debug, Clone, Copy)]
pub struct RecordOptions {
    /// Record the particle cloud on steps 1, 1 + N, 1 + 2N, … (N ≥ 1). Default 1.
    pub particles_every: u64,
    /// Finish and flush the current chunk when this much wall time has passed since the last
    /// flush (checked after each step). Default 1 s.
    pub flush_interval: Duration,
    /// Finish the chunk after the frame that brings it to this many bytes of (uncompressed)
    /// messages. Default 4 MiB.
    pub chunk_size: u64,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            particles_every: 1,
            flush_interval: Duration::from_secs(1),
            chunk_size: 4 << 20,
        }
    }
}

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: MCAP: {source}")]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("{path}: CDR encoding of a {ty} message: {source}")]
    Cdr {
        path: PathBuf,
        ty: &'static str,
        source: cdr_encoding::Error,
    },
}

/// The MCAP recorder: a [`Sink`] writing each frame's messages on their topics.
pub struct McapRecorder {
    w: Writer<BufWriter<File>>,
    path: PathBuf,
    /// Channel id per entry of [`TOPICS`].
    channels: [u16; 6],
    opts: RecordOptions,
    last_flush: Instant,
    /// Message bytes in the current chunk.
    chunk_bytes: u64,
    messages: u64,
}

impl McapRecorder {
    /// Creates `path` and writes the schemas, channels and the case metadata.
    pub fn create(path: &Path, scene: &Scene, opts: RecordOptions) -> Result<Self, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mc = |source| RecordError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        let mut w = WriteOptions::new()
            .profile("ros2")
            .library(concat!("isph-r ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .chunk_size(None) // chunks end only where `frame` decides: between frames
            .create(BufWriter::new(file))
            .map_err(mc)?;
        let schemas = [
            schema_text::<Clock>(),
            schema_text::<SolverStatus>(),
            schema_text::<PressureSensorArray>(),
            schema_text::<WaveGaugeArray>(),
            schema_text::<PistonCommand>(),
            schema_text::<PointCloud2>(),
        ];
        let mut channels = [0u16; 6];
        for (k, ((topic, ty), text)) in TOPICS.iter().zip(&schemas).enumerate() {
            let sid = w.add_schema(ty, "ros2msg", text.as_bytes()).map_err(mc)?;
            channels[k] = w
                .add_channel(sid, topic, "cdr", &BTreeMap::new())
                .map_err(mc)?;
        }
        let metadata = BTreeMap::from([
            ("case.toml".to_string(), case::resolved_toml(scene)),
            ("case_name".to_string(), scene.name.clone()),
            (
                "producer".to_string(),
                concat!("isph-r ", env!("CARGO_PKG_VERSION")).to_string(),
            ),
            (
                "particles_every".to_string(),
                opts.particles_every.to_string(),
            ),
            ("frame_id".to_string(), crate::msgs::FRAME_ID.to_string()),
        ]);
        w.write_metadata(&Metadata {
            name: CASE_METADATA.into(),
            metadata,
        })
        .map_err(mc)?;
        w.flush().map_err(mc)?;
        Ok(Self {
            w,
            path: path.to_path_buf(),
            channels,
            opts: RecordOptions {
                particles_every: opts.particles_every.max(1),
                ..opts
            },
            last_flush: Instant::now(),
            chunk_bytes: 0,
            messages: 0,
        })
    }

    /// Whether step `step` records the particle cloud.
    pub fn wants_particles(&self, step: u64) -> bool {
        step.saturating_sub(1)
            .is_multiple_of(self.opts.particles_every)
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn write<T: Serialize>(
        &mut self,
        topic: usize,
        step: u64,
        time: f64,
        m: &T,
    ) -> Result<(), RecordError> {
        let bytes = to_cdr(m).map_err(|source| RecordError::Cdr {
            path: self.path.clone(),
            ty: TOPICS[topic].1,
            source,
        })?;
        let t = crate::msgs::Time::nanos_of(time);
        self.w
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.channels[topic],
                    sequence: step as u32,
                    log_time: t,
                    publish_time: t,
                },
                &bytes,
            )
            .map_err(|source| RecordError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        self.messages += 1;
        self.chunk_bytes += bytes.len() as u64;
        Ok(())
    }

    /// Finishes the current chunk and flushes it to the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.last_flush = Instant::now();
        self.chunk_bytes = 0;
        self.w.flush().map_err(|source| RecordError::Mcap {
            path: self.path.clone(),
            source,
        })
    }

    /// Writes the summary section and the footer; returns the number of messages.
    pub fn close(mut self) -> Result<u64, RecordError> {
        self.w.finish().map_err(|source| RecordError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        Ok(self.messages)
    }
}

impl Sink for McapRecorder {
    fn frame(&mut self, f: &Frame) -> Result<(), SinkError> {
        let (s, t) = (f.step, f.time);
        if let Some(m) = &f.clock {
            self.write(0, s, t, m)?;
        }
        if let Some(m) = &f.particles {
            self.write(5, s, t, m)?;
        }
        if let Some(m) = &f.pressure {
            self.write(2, s, t, m)?;
        }
        if let Some(m) = &f.wave_gauges {
            self.write(3, s, t, m)?;
        }
        if let Some(m) = &f.piston {
            self.write(4, s, t, m)?;
        }
        // the status last: a frame is complete when its status is there
        if let Some(m) = &f.status {
            self.write(1, s, t, m)?;
        }
        if self.last_flush.elapsed() >= self.opts.flush_interval
            || self.chunk_bytes >= self.opts.chunk_size
        {
            self.flush()?;
        }
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<(), SinkError> {
        self.close()?;
        Ok(())
    }
}
