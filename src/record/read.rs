//! Reading a recording back: `inspect` (what it holds) and `replay` (its frames through sinks).
//!
//! Both read the file front to back with the MCAP streaming reader, so a damaged file is
//! reported where it breaks, with how much came before; nothing here panics on bad input.

use super::{CASE_METADATA, TOPICS};
use crate::case::{self, Scene};
use crate::msgs::{DecodeError, from_cdr};
use crate::sink::{Frame, Sink, SinkError};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "{path}: not a complete MCAP file ({source}){hint}; {messages} messages were readable before it"
    )]
    Damaged {
        path: PathBuf,
        source: mcap::McapError,
        messages: u64,
        hint: &'static str,
    },
    #[error("{path}: message {sequence} on {topic}: {source}")]
    Decode {
        path: PathBuf,
        topic: String,
        sequence: u32,
        source: DecodeError,
    },
    #[error("{path}: topic {topic} has type {found}, expected {expected}")]
    WrongType {
        path: PathBuf,
        topic: String,
        found: String,
        expected: &'static str,
    },
    #[error(
        "{path}: no '{CASE_METADATA}' metadata: not an isph-r recording (or it was cut before the case was written)"
    )]
    NoCase { path: PathBuf },
    #[error("{path}: the recorded case does not load: {source}")]
    Case {
        path: PathBuf,
        source: Box<case::CaseError>,
    },
    #[error("unknown topic {0:?} in --topics: allowed are {allowed}", allowed = allowed_topics())]
    UnknownTopic(String),
    #[error("sink: {0}")]
    Sink(SinkError),
}

fn allowed_topics() -> String {
    TOPICS.map(|(t, _)| t).join(", ")
}

/// Chunk CRCs are checked, so a corrupt chunk is an error rather than wrong values.
const CRC: mcap::read::Options = mcap::read::Options::ValidateChunkCrcs;

/// What a reader error says about the file.
fn hint(e: &mcap::McapError) -> &'static str {
    use mcap::McapError as E;
    match e {
        E::UnexpectedEof
        | E::UnexpectedEoc
        | E::BadChunkLength { .. }
        | E::RecordTooLarge { .. } => {
            ": it is cut short, as when its writer was killed; the complete chunks before the cut \
             can be read by a streaming reader"
        }
        E::BadMagic => ": it does not start with the MCAP magic bytes, so it is not an MCAP file",
        E::BadChunkCrc { .. } | E::BadDataCrc { .. } | E::BadSummaryCrc { .. } => {
            ": a checksum does not match, the file is corrupt"
        }
        _ => "",
    }
}

fn damaged(path: &Path, source: mcap::McapError, messages: u64) -> ReadError {
    ReadError::Damaged {
        path: path.to_path_buf(),
        hint: hint(&source),
        source,
        messages,
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Per topic: type, message count, first and last log time.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub topic: String,
    pub ty: String,
    pub encoding: String,
    pub messages: u64,
    /// Log times of the first and last message, ns.
    pub first: Option<u64>,
    pub last: Option<u64>,
}

/// What `inspect` finds in a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct InspectReport {
    pub profile: String,
    pub library: String,
    pub topics: Vec<TopicInfo>,
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub chunks: u64,
    /// Whether the file ends with its summary section (it was closed properly).
    pub has_summary: bool,
}

impl InspectReport {
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.messages).sum()
    }
    /// Log-time range over all messages, s.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        let first = self.topics.iter().filter_map(|t| t.first).min()?;
        let last = self.topics.iter().filter_map(|t| t.last).max()?;
        Some((first as f64 * 1e-9, last as f64 * 1e-9))
    }
}

impl std::fmt::Display for InspectReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "profile: {}   library: {}", self.profile, self.library)?;
        write!(f, "messages: {} in {} chunks", self.messages(), self.chunks)?;
        match self.time_range() {
            Some((a, b)) => writeln!(f, ", simulated time {a:.9} s to {b:.9} s")?,
            None => writeln!(f)?,
        }
        writeln!(
            f,
            "summary: {}",
            if self.has_summary {
                "present (closed properly)"
            } else {
                "absent"
            }
        )?;
        writeln!(f, "topics:")?;
        for t in &self.topics {
            let range = match (t.first, t.last) {
                (Some(a), Some(b)) => {
                    format!("{:.6} s to {:.6} s", a as f64 * 1e-9, b as f64 * 1e-9)
                }
                _ => "-".into(),
            };
            writeln!(
                f,
                "  {:<20} {:<34} {:>8} msgs  {range}",
                t.topic, t.ty, t.messages
            )?;
        }
        for (name, m) in &self.metadata {
            writeln!(f, "metadata {name}:")?;
            for (k, v) in m {
                if v.contains('\n') {
                    writeln!(f, "  {k}:")?;
                    for line in v.lines() {
                        writeln!(f, "    {line}")?;
                    }
                } else {
                    writeln!(f, "  {k}: {v}")?;
                }
            }
        }
        Ok(())
    }
}

/// Reads the whole recording and reports topics, types, counts, time range and metadata.
pub fn inspect(path: &Path) -> Result<InspectReport, ReadError> {
    let buf = read_file(path)?;
    let mut r = InspectReport {
        profile: String::new(),
        library: String::new(),
        topics: Vec::new(),
        metadata: BTreeMap::new(),
        chunks: 0,
        has_summary: false,
    };
    let damaged = |source, messages| damaged(path, source, messages);
    // top level, without decompressing: header, chunks, metadata, summary
    let mut messages = 0;
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut channels: BTreeMap<u16, usize> = BTreeMap::new();
    let records = mcap::read::ChunkFlattener::new_with_options(&buf, CRC.into())
        .map_err(|e| damaged(e, 0))?;
    let mut in_summary = false;
    for rec in records {
        match rec.map_err(|e| damaged(e, messages))? {
            Record::Header(h) => {
                r.profile = h.profile;
                r.library = h.library;
            }
            Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                if let std::collections::btree_map::Entry::Vacant(e) = channels.entry(c.id) {
                    e.insert(r.topics.len());
                    r.topics.push(TopicInfo {
                        topic: c.topic,
                        ty: schemas.get(&c.schema_id).cloned().unwrap_or_default(),
                        encoding: c.message_encoding,
                        messages: 0,
                        first: None,
                        last: None,
                    });
                }
            }
            Record::Message { header, .. } => {
                messages += 1;
                if let Some(&k) = channels.get(&header.channel_id) {
                    let t = &mut r.topics[k];
                    t.messages += 1;
                    t.first = Some(t.first.map_or(header.log_time, |a| a.min(header.log_time)));
                    t.last = Some(t.last.map_or(header.log_time, |a| a.max(header.log_time)));
                }
            }
            Record::ChunkIndex(_) => {}
            Record::Metadata(m) if !in_summary => {
                r.metadata.insert(m.name, m.metadata);
            }
            Record::DataEnd(_) => in_summary = true,
            Record::Statistics(_) => r.has_summary = true,
            Record::Footer(_) => {}
            _ => {}
        }
    }
    // chunks: from the top-level records (cheap)
    r.chunks = mcap::read::LinearReader::new(&buf)
        .map_err(|e| damaged(e, messages))?
        .filter(|rec| matches!(rec, Ok(Record::Chunk { .. })))
        .count() as u64;
    Ok(r)
}

/// How to replay.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// Simulated seconds per wall second; 0 plays as fast as possible.
    pub rate: f64,
    /// Only these topics (empty: all).
    pub topics: Vec<String>,
}

/// The resolved case stored in a recording.
pub fn recorded_case(path: &Path, buf: &[u8]) -> Result<Scene, ReadError> {
    let mut text = None;
    for rec in mcap::read::LinearReader::new(buf).map_err(|e| damaged(path, e, 0))? {
        match rec {
            Ok(Record::Metadata(m)) if m.name == CASE_METADATA => {
                text = m.metadata.get("case.toml").cloned();
                break;
            }
            Ok(_) => {}
            Err(e) => return Err(damaged(path, e, 0)),
        }
    }
    let text = text.ok_or_else(|| ReadError::NoCase {
        path: path.to_path_buf(),
    })?;
    case::from_str(&text, Path::new("."), &[]).map_err(|e| ReadError::Case {
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// Plays a recording into sinks made from its case by `make_sinks`: frames in order, paced
/// at `opts.rate` × real time. Every sink is finished, also when the file is damaged part
/// way (the error is returned after). Returns the number of frames.
pub fn replay(
    path: &Path,
    opts: &ReplayOptions,
    make_sinks: impl FnOnce(Scene) -> Result<Vec<Box<dyn Sink>>, SinkError>,
) -> Result<u64, ReadError> {
    for t in &opts.topics {
        if !TOPICS.iter().any(|(n, _)| n == t) {
            return Err(ReadError::UnknownTopic(t.clone()));
        }
    }
    let buf = read_file(path)?;
    let scene = recorded_case(path, &buf)?;
    let mut sinks = make_sinks(scene).map_err(ReadError::Sink)?;
    let mut frames = 0;
    let result = play(path, &buf, opts, &mut sinks, &mut frames);
    let mut finished = Ok(());
    for s in sinks {
        if let Err(e) = s.finish() {
            finished = finished.and(Err(ReadError::Sink(e)));
        }
    }
    result.and(finished).map(|_| frames)
}

fn play(
    path: &Path,
    buf: &[u8],
    opts: &ReplayOptions,
    sinks: &mut [Box<dyn Sink>],
    frames: &mut u64,
) -> Result<(), ReadError> {
    let start = Instant::now();
    let mut t0 = None;
    let mut emit = |f: &Frame| -> Result<(), ReadError> {
        if opts.rate > 0.0 {
            let t0 = *t0.get_or_insert(f.time);
            let due = Duration::from_secs_f64(((f.time - t0) / opts.rate).max(0.0));
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        for s in sinks.iter_mut() {
            s.frame(f).map_err(ReadError::Sink)?;
        }
        *frames += 1;
        Ok(())
    };
    let mut frame: Option<(u32, Frame)> = None;
    let stream = mcap::MessageStream::new_with_options(buf, CRC.into())
        .map_err(|source| damaged(path, source, 0))?;
    for (read, m) in stream.enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(source) => {
                // the damage ends the stream: a frame whose status (its last message) came
                // through is whole, and is played
                if let Some((_, f)) = frame.take().filter(|(_, f)| f.status.is_some()) {
                    emit(&f)?;
                }
                return Err(damaged(path, source, read as u64));
            }
        };
        let topic = m.channel.topic.as_str();
        if !opts.topics.is_empty() && !opts.topics.iter().any(|t| t == topic) {
            continue;
        }
        let Some(&(_, expected)) = TOPICS.iter().find(|(t, _)| *t == topic) else {
            continue; // a topic isph-r does not know: not ours to replay
        };
        let found = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or("");
        if found != expected {
            return Err(ReadError::WrongType {
                path: path.to_path_buf(),
                topic: topic.into(),
                found: found.into(),
                expected,
            });
        }
        if frame.as_ref().is_some_and(|(seq, _)| *seq != m.sequence) {
            let (_, f) = frame.take().expect("checked");
            emit(&f)?;
        }
        let (_, f) = frame.get_or_insert_with(|| {
            (
                m.sequence,
                Frame {
                    step: m.sequence as u64,
                    time: m.log_time as f64 * 1e-9,
                    ..Frame::default()
                },
            )
        });
        let dec = |source| ReadError::Decode {
            path: path.to_path_buf(),
            topic: topic.into(),
            sequence: m.sequence,
            source,
        };
        let d = &m.data;
        match topic {
            "/clock" => f.clock = Some(from_cdr(d).map_err(dec)?),
            "/isph/status" => {
                let s: crate::msgs::SolverStatus = from_cdr(d).map_err(dec)?;
                f.step = s.step;
                f.time = s.time;
                f.status = Some(s);
            }
            "/isph/pressure" => f.pressure = Some(from_cdr(d).map_err(dec)?),
            "/isph/wave_gauges" => f.wave_gauges = Some(from_cdr(d).map_err(dec)?),
            "/wavemaker/piston" => f.piston = Some(from_cdr(d).map_err(dec)?),
            "/isph/particles" => f.particles = Some(from_cdr(d).map_err(dec)?),
            _ => {}
        }
    }
    if let Some((_, f)) = frame {
        emit(&f)?;
    }
    Ok(())
}
