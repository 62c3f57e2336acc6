//! The shared-memory path: every frame's particle cloud and sensor readings published over
//! [iceoryx2](https://iceoryx.io) publish-subscribe, for consumers on the same machine (a
//! visualiser, a controller) that want every cloud without a copy or a serialisation.
//!
//! # How it is zero-copy
//!
//! iceoryx2 (docs: <https://docs.rs/iceoryx2/0.10.0>, design:
//! <https://github.com/eclipse-iceoryx/iceoryx2/tree/main/doc>) gives the publisher a sample
//! *loaned* from a shared-memory segment that subscribers map read-only; sending a sample only
//! passes an offset through a lock-free queue. The publisher ([`ShmPublisher`]) writes each
//! column of the cloud straight from the solver's structure of arrays into the loaned sample
//! (no intermediate buffer, no encoding: [`layout`]), and a consumer reads the columns in
//! place as `&[f64]` ([`CloudSample`]) or as numpy arrays over the sample's memory.
//!
//! # Services (names from a prefix, default `isph/`)
//!
//! | service | pattern | payload |
//! |---|---|---|
//! | `<prefix>particles` | publish-subscribe, `[u8]`, 8-byte aligned | one cloud per frame ([`layout`]) |
//! | `<prefix>sensors` | publish-subscribe, `[u8]`, 8-byte aligned | the sensor readings of a frame in which any sensor sampled |
//! | `<prefix>events` | event | [`EVENT_FRAME`] after each frame, [`EVENT_END`] when the publisher finishes |
//!
//! The prefix keeps two tanks on one machine apart (`--shm-prefix tank_a/`); a ROS 2 node's
//! prefix comes from its namespace and name ([`ServiceNames::for_ros_node`]). iceoryx2 services
//! are machine-wide: state lives in `/tmp/iceoryx2/` and `/dev/shm/iox2_*`.
//!
//! # Overflow policy: a consumer never slows the solver
//!
//! The services use *safe overflow*: each subscriber has a queue of at most
//! [`ShmOptions::buffer`] samples, and when it is full the publisher replaces the **oldest**
//! sample in it instead of waiting. A slow consumer therefore loses the oldest clouds (it sees a
//! gap in the step numbers) and the publisher never blocks; a consumer holds at most
//! [`SUBSCRIBER_MAX_BORROWED`] samples at once, so it cannot exhaust the publisher's memory
//! either. A consumer that dies is only a dead subscriber: sending to it costs nothing more and
//! its resources are reclaimed by iceoryx2's dead-node cleanup. A late consumer receives the
//! last [`ShmOptions::history`] samples on connecting.
//!
//! # Crashes, restarts and start order
//!
//! * A solver killed without cleaning up leaves a dead node; the next node created on the
//!   machine (the restarted solver, or any consumer) removes its stale resources (iceoryx2's
//!   `node.cleanup_dead_nodes_on_creation`, on by default), and the publisher additionally
//!   sweeps dead nodes before creating its ports, so a restarted solver can always publish.
//! * A consumer may start before the solver: it opens **or creates** the services with the
//!   same settings as the solver ([`ShmOptions`]); the solver then opens them. Settings must be
//!   compatible (iceoryx2 refuses to open a service whose queues are smaller than requested):
//!   a consumer that creates the service with other settings (e.g. Python's defaults) makes
//!   the solver fail with an error that says so. Consumers that only *open* (poll until the
//!   service exists) need no settings at all.
//! * One publisher per prefix: a second solver on the same prefix is refused.
//! * A consumer connects to a publisher that appeared only when it next looks for samples
//!   ([`Consumer::wait`] does); from then on, what was queued for it stays readable after the
//!   publisher has gone. So that a consumer slow to look still gets a short stream, the
//!   publisher keeps its ports open [`publisher::LINGER`] (0.5 s) after the end event when
//!   anyone subscribes (`run` and `node` do it while they write their other outputs).
//!
//! # Front ends
//!
//! A front end flattens [`ShmArgs`] into its options and turns them into names and settings
//! with [`ShmArgs::target`]. A front end that steps a simulation (`run`, `node`) then uses
//! [`ShmStream`]: created before the first step, [`ShmStream::publish`] after each step with
//! the step's [`crate::sink::Frame`] and the solver's particles (the cloud is written from the
//! arrays, so the frame need not carry a `PointCloud2`), and on every way out of the loop (end,
//! failed step, signal) [`ShmStream::close_in_background`], which sends [`EVENT_END`].
//! `replay` uses [`ShmPublisher`] as a plain [`crate::sink::Sink`] (clouds from the recorded
//! `PointCloud2`). The ROS 2 node's default prefix is [`ServiceNames::for_ros_node`] of its
//! namespace and name.

pub mod consumer;
pub mod layout;
pub mod publisher;
pub mod stream;

pub use consumer::{CloudSample, Consumer, SensorSample, Wake};
pub use publisher::ShmPublisher;
pub use stream::{ShmClosing, ShmStream};

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe};

/// The iceoryx2 service flavour: inter-process, with ports that may move between threads (the
/// same shared-memory format as `ipc::Service`, which the Python bindings use).
pub type Ipc = ipc_threadsafe::Service;

// A front end may make the publisher on one thread and step on another (the ROS 2 node).
const _: fn() = || {
    fn send<T: Send>() {}
    send::<ShmPublisher>();
    send::<Consumer>();
};

/// Event id sent after each frame (once its cloud and sensor samples are out).
pub const EVENT_FRAME: usize = 1;
/// Event id sent when the publisher finishes (end of the run or of the replay).
pub const EVENT_END: usize = 2;

/// The default prefix of the service names.
pub const DEFAULT_PREFIX: &str = "isph/";

/// Samples a subscriber may hold at once (iceoryx2's default).
pub const SUBSCRIBER_MAX_BORROWED: usize = 2;

/// The settings of the services. The solver creates the services with these; a consumer that
/// may start first must use the same values (or larger), see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShmOptions {
    /// Queue length of each subscriber, samples (≥ 1; default 8). When full, the oldest
    /// sample is dropped for the newest (safe overflow).
    pub buffer: usize,
    /// Samples a subscriber receives from the past when it connects (default 1: the latest
    /// cloud, so a visualiser started late has something to draw).
    pub history: usize,
    /// Subscribers per service at most (default 8).
    pub max_subscribers: usize,
}

impl Default for ShmOptions {
    fn default() -> Self {
        Self {
            buffer: 8,
            history: 1,
            max_subscribers: 8,
        }
    }
}

/// Why the shared-memory path failed.
#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    #[error("shared-memory prefix {prefix:?}: {reason}")]
    Prefix { prefix: String, reason: String },
    #[error("iceoryx2 node: {0}")]
    Node(String),
    #[error("iceoryx2 service {service}: {action}: {detail}")]
    Service {
        service: String,
        action: &'static str,
        detail: String,
    },
    #[error("iceoryx2 service {service}: {detail}")]
    Layout {
        service: String,
        detail: layout::LayoutError,
    },
}

impl ShmError {
    fn service(service: &str, action: &'static str, e: impl std::fmt::Debug) -> Self {
        let detail = format!("{e:?}");
        let hint = if detail.contains("DoesNotSupport") || detail.contains("Incompatible") {
            " (the service exists with other settings, probably created by a consumer: start \
             consumers with the solver's settings, or let them only open the service)"
        } else if detail.contains("ExceedsMaxSupportedPublishers") {
            " (another solver is publishing on this prefix; use another --shm-prefix)"
        } else {
            ""
        };
        ShmError::Service {
            service: service.into(),
            action,
            detail: format!("{detail}{hint}"),
        }
    }
}

/// The command-line options of the shared-memory path, for every front end that publishes
/// (`run`, `replay`, `node`): flatten into the subcommand's arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct ShmArgs {
    /// Publish every frame over shared memory.
    #[arg(
        long,
        help = "Publish every frame over iceoryx2 shared memory: services <PREFIX>particles, \
                <PREFIX>sensors and <PREFIX>events (see README, \"Shared memory\")"
    )]
    pub shm: bool,
    /// Prefix of the service names (None: the front end's default).
    #[arg(
        long,
        value_name = "PREFIX",
        requires = "shm",
        help = "Prefix of the shared-memory service names; two tanks on one machine need two \
                prefixes [default: isph/; for `node`: <namespace>/<node name>/]"
    )]
    pub shm_prefix: Option<String>,
    /// Queue length of each consumer, samples (≥ 1).
    #[arg(long, value_name = "N", default_value_t = ShmOptions::default().buffer as u64,
          value_parser = clap::value_parser!(u64).range(1..), requires = "shm",
          help = "Queue length of each shared-memory consumer, samples; when it is full the \
                  oldest sample is dropped, so a slow consumer never holds the solver back")]
    pub shm_buffer: u64,
}

impl ShmArgs {
    /// The service names and settings when `--shm` is on (None when off); `default` names
    /// the services when no `--shm-prefix` was given.
    pub fn target(
        &self,
        default: ServiceNames,
    ) -> Result<Option<(ServiceNames, ShmOptions)>, ShmError> {
        self.target_with(|| Ok(default))
    }

    /// As [`Self::target`], with the default made only when it is needed (`--shm` without
    /// `--shm-prefix`), so that a default that cannot be made (e.g. from a node name too long
    /// for a service name) is no error when a prefix was given.
    pub fn target_with(
        &self,
        default: impl FnOnce() -> Result<ServiceNames, ShmError>,
    ) -> Result<Option<(ServiceNames, ShmOptions)>, ShmError> {
        if !self.shm {
            return Ok(None);
        }
        let names = match &self.shm_prefix {
            Some(p) => ServiceNames::new(p)?,
            None => default()?,
        };
        let opts = ShmOptions {
            buffer: self.shm_buffer as usize,
            ..ShmOptions::default()
        };
        Ok(Some((names, opts)))
    }
}

/// The names of the three services of one tank.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    prefix: String,
}

impl ServiceNames {
    /// Names under `prefix`, which must be non-empty, end in `/`, and contain no whitespace
    /// (e.g. `isph/`, `lab/tank_a/`).
    pub fn new(prefix: &str) -> Result<Self, ShmError> {
        let bad = |reason: &str| ShmError::Prefix {
            prefix: prefix.into(),
            reason: reason.into(),
        };
        if prefix.is_empty() || !prefix.ends_with('/') {
            return Err(bad("must be non-empty and end in '/', e.g. \"isph/\""));
        }
        if prefix.chars().any(char::is_whitespace) {
            return Err(bad("must not contain whitespace"));
        }
        // iceoryx2 bounds service names; check the longest of ours
        let names = Self {
            prefix: prefix.into(),
        };
        ServiceName::new(&names.particles()).map_err(|e| bad(&format!("{e:?}")))?;
        Ok(names)
    }

    /// The prefix of a ROS 2 node: its namespace and name as a path, e.g. namespace `/lab`,
    /// name `isph` → `lab/isph/`; the root namespace `/` with name `isph` gives the default
    /// `isph/`.
    pub fn for_ros_node(namespace: &str, name: &str) -> Result<Self, ShmError> {
        let ns = namespace.trim_matches('/');
        let prefix = if ns.is_empty() {
            format!("{name}/")
        } else {
            format!("{ns}/{name}/")
        };
        Self::new(&prefix)
    }

    pub fn prefix(&self) -> &str {
        &self.prefix
    }
    pub fn particles(&self) -> String {
        format!("{}particles", self.prefix)
    }
    pub fn sensors(&self) -> String {
        format!("{}sensors", self.prefix)
    }
    pub fn events(&self) -> String {
        format!("{}events", self.prefix)
    }
}

impl Default for ServiceNames {
    fn default() -> Self {
        Self {
            prefix: DEFAULT_PREFIX.into(),
        }
    }
}

pub(crate) type PubSub = publish_subscribe::PortFactory<Ipc, [u8], ()>;
pub(crate) type EventService = event_factory::PortFactory<Ipc>;

/// iceoryx2 logs a warning when no config file exists (the defaults are what we want), on
/// the first use of its global config; `IOX2_LOG_LEVEL` still overrides.
fn quiet_log() {
    set_log_level_from_env_or(LogLevel::Error);
}

pub(crate) fn node(role: &str) -> Result<Node<Ipc>, ShmError> {
    quiet_log();
    let name = NodeName::new(role).map_err(|e| ShmError::Node(format!("{role}: {e:?}")))?;
    NodeBuilder::new()
        .name(&name)
        // the front ends handle SIGINT/SIGTERM themselves (the run loop stops between steps)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| ShmError::Node(format!("{e:?}")))
}

/// Opens or creates a `[u8]` service with the settings of `o` (solver and consumers alike).
pub(crate) fn open_pubsub(
    node: &Node<Ipc>,
    name: &str,
    o: &ShmOptions,
    max_publishers: usize,
) -> Result<PubSub, ShmError> {
    let sn = ServiceName::new(name).map_err(|e| ShmError::service(name, "bad name", e))?;
    node.service_builder(&sn)
        .publish_subscribe::<[u8]>()
        .payload_alignment(Alignment::new(layout::ALIGNMENT).expect("8 is a power of two"))
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(o.buffer.max(1))
        .history_size(o.history)
        .subscriber_max_borrowed_samples(SUBSCRIBER_MAX_BORROWED)
        .max_subscribers(o.max_subscribers.max(1))
        .max_publishers(max_publishers)
        .open_or_create()
        .map_err(|e| ShmError::service(name, "open or create", e))
}

pub(crate) fn open_events(node: &Node<Ipc>, name: &str) -> Result<EventService, ShmError> {
    let sn = ServiceName::new(name).map_err(|e| ShmError::service(name, "bad name", e))?;
    node.service_builder(&sn)
        .event()
        .open_or_create()
        .map_err(|e| ShmError::service(name, "open or create", e))
}

/// Removes the stale resources of every dead iceoryx2 node on the machine (a crashed solver
/// or consumer); returns how many were removed. iceoryx2 also does this whenever a node is
/// created; calling it before creating ports makes a restart after a crash independent of
/// that default.
pub fn remove_dead_nodes() -> usize {
    quiet_log();
    let mut removed = 0;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            removed += 1;
        }
        CallbackProgression::Continue
    });
    removed
}

/// Wall-clock nanoseconds since 1970 (the clock of `publish_wall_ns`).
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes() {
        assert_eq!(ServiceNames::default().particles(), "isph/particles");
        let n = ServiceNames::new("lab/tank_a/").unwrap();
        assert_eq!(n.sensors(), "lab/tank_a/sensors");
        assert_eq!(n.events(), "lab/tank_a/events");
        assert!(ServiceNames::new("isph").is_err());
        assert!(ServiceNames::new("").is_err());
        assert!(ServiceNames::new("a b/").is_err());
        assert_eq!(
            ServiceNames::for_ros_node("/", "isph").unwrap().prefix(),
            "isph/"
        );
        assert_eq!(
            ServiceNames::for_ros_node("/lab/", "tank")
                .unwrap()
                .prefix(),
            "lab/tank/"
        );
    }
}
