//! The ROS 2 node (`isph-r node CASE`): the piston trajectory in on `wavemaker/piston`, every
//! step's particle cloud, sensor readings, solver status and simulated clock out; and the
//! publisher that `isph-r replay --ros2` republishes a recording through.
//!
//! * Middleware: `ros2-client` (Atostek) on RustDDS, with the DDS participant built here so
//!   that its network use is decided here ([`participant`]). Topic and type names follow the
//!   ROS 2 DDS mapping (ROS 2 design, "Topic and Service name mapping to DDS",
//!   <https://design.ros2.org/articles/topic_and_service_names.html>): topic `/isph/pressure`
//!   is DDS topic `rt/isph/pressure`, type `isph_msgs/msg/PressureSensorArray` is DDS type
//!   `isph_msgs::msg::dds_::PressureSensorArray_`; messages are the CDR of [`crate::msgs`],
//!   byte for byte what the MCAP recorder stores.
//! * Network: DDS discovers and sends by multicast on every interface unless told otherwise.
//!   This node is limited to loopback (127.0.0.1) unless `ROS_AUTOMATIC_DISCOVERY_RANGE`
//!   widens it (the variable of ROS 2 Iron and later, REP-2009-era "improved discovery
//!   options"; see [`DiscoveryRange`]). `ROS_DOMAIN_ID` picks the domain.
//! * QoS: the particle cloud is sensor data in the sense of REP-2003 ("Sensor data and map
//!   QoS settings", <https://ros.org/reps/rep-2003.html>): best effort, keep last
//!   [`SENSOR_DEPTH`], volatile, so a slow viewer drops clouds instead of slowing the solver.
//!   Sensor readings, status, the piston's motion and `/clock` are reliable, keep last
//!   [`RELIABLE_DEPTH`] (a subscriber that falls that many steps behind loses the oldest).
//!   The piston subscription is reliable, keep last [`COMMAND_DEPTH`], and is drained by its
//!   own thread, so no command is lost while the solver steps.
//! * Coordinates: REP-103 (SI units, x along the tank, z up, y = 0), frame `tank`.
//! * Time: every stamp and `/clock` is simulated time since t = 0, so subscribers can run
//!   with `use_sim_time`.
//!
//! The physics core knows nothing of this module: the node drives
//! [`Simulation`](crate::Simulation) through `set_piston_motion` / `step_towards` and
//! publishes the [`Frame`] every other output gets.

mod node;
pub mod piston;

pub use node::{Mode, NodeArgs, NodeError, PistonSource, ReplayPublish, run_node};

use crate::msgs::{
    Clock, PistonCommand, PointCloud2, PressureSensorArray, RosMessage, SolverStatus,
    WaveGaugeArray,
};
use crate::sink::{Frame, Sink, SinkError};
use ros2_client::dds::rustdds::{DomainParticipant, DomainParticipantBuilder, Topic};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
    qos::{Durability, History, WhenFull},
};
use std::net::Ipv4Addr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Depth of the particle cloud's keep-last history (REP-2003 sensor data: 5).
pub const SENSOR_DEPTH: usize = 5;
/// Depth of the reliable topics' keep-last history.
pub const RELIABLE_DEPTH: usize = 100;
/// Depth of the piston subscription's keep-last history.
pub const COMMAND_DEPTH: usize = 1000;

/// Topic names, relative to the node's namespace (`/clock` is absolute: there is one
/// simulated clock per ROS graph).
pub const TOPIC_PISTON_COMMAND: &str = "wavemaker/piston";
pub const TOPIC_PARTICLES: &str = "isph/particles";
pub const TOPIC_PRESSURE: &str = "isph/pressure";
pub const TOPIC_WAVE_GAUGES: &str = "isph/wave_gauges";
pub const TOPIC_STATUS: &str = "isph/status";
/// The motion the piston made (what the recorder stores as `/wavemaker/piston`); published on
/// its own topic so it never feeds back into the command subscription.
pub const TOPIC_PISTON_STATE: &str = "isph/piston";
pub const TOPIC_CLOCK: &str = "/clock";

/// Why the node could not talk ROS 2.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE={0:?} is not supported: use LOCALHOST (the default: loopback only) or SUBNET (every interface; SYSTEM_DEFAULT means the same here)"
    )]
    DiscoveryRange(String),
    #[error("ROS_DOMAIN_ID={0:?}: must be an integer in 0..=232")]
    DomainId(String),
    #[error("namespace {0:?}: must be absolute, e.g. /tank1 (letters, digits, _ and /)")]
    Namespace(String),
    #[error("node name {0:?}: must start with a letter and hold only letters, digits and _")]
    NodeName(String),
    #[error("DDS: {0}")]
    Dds(String),
    #[error("interrupted by signal {0} while waiting for subscribers")]
    Interrupted(usize),
    #[error("waited {waited:.1} s for {want} subscriber(s) of {topic}, {have} matched")]
    NoSubscribers {
        topic: String,
        want: usize,
        have: usize,
        waited: f64,
    },
}

fn dds<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> Ros2Error + '_ {
    move |e| Ros2Error::Dds(format!("{what}: {e}"))
}

/// Which networks the DDS participant uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Loopback only: multicast, discovery and locators on 127.0.0.1. The default here (ROS 2
    /// defaults to SUBNET; a simulation component should not talk to the network unasked).
    Localhost,
    /// Every interface, RustDDS's own default (multicast 239.255.0.1 on each).
    Subnet,
}

impl DiscoveryRange {
    /// From `ROS_AUTOMATIC_DISCOVERY_RANGE` (unset or empty: LOCALHOST) and the older
    /// `ROS_LOCALHOST_ONLY=1`, which forces LOCALHOST.
    pub fn from_env() -> Result<Self, Ros2Error> {
        let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
        let localhost_only = std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1");
        Self::parse(&range, localhost_only)
    }

    pub fn parse(range: &str, localhost_only: bool) -> Result<Self, Ros2Error> {
        let r = match range.trim().to_ascii_uppercase().as_str() {
            "" | "LOCALHOST" => Self::Localhost,
            "SUBNET" | "SYSTEM_DEFAULT" => Self::Subnet,
            _ => return Err(Ros2Error::DiscoveryRange(range.to_string())),
        };
        Ok(if localhost_only { Self::Localhost } else { r })
    }
}

/// The DDS domain from `ROS_DOMAIN_ID` (unset or empty: 0).
pub fn domain_from_env() -> Result<u16, Ros2Error> {
    let v = std::env::var("ROS_DOMAIN_ID").unwrap_or_default();
    if v.trim().is_empty() {
        return Ok(0);
    }
    match v.trim().parse::<u16>() {
        Ok(d) if d <= 232 => Ok(d),
        _ => Err(Ros2Error::DomainId(v)),
    }
}

/// The DDS participant of `domain`, limited to loopback for [`DiscoveryRange::Localhost`].
pub fn participant(domain: u16, range: DiscoveryRange) -> Result<DomainParticipant, Ros2Error> {
    let b = DomainParticipantBuilder::new(domain);
    let b = match range {
        DiscoveryRange::Localhost => b.with_only_networks([Ipv4Addr::LOCALHOST]),
        DiscoveryRange::Subnet => b,
    };
    b.build().map_err(dds("creating the DDS participant"))
}

/// The ROS 2 type name of a message (`isph_msgs/msg/SolverStatus` → package, type).
pub fn type_name<T: RosMessage>() -> MessageTypeName {
    let (pkg, ty) = T::NAME.split_once("/msg/").expect("pkg/msg/Type");
    MessageTypeName::new(pkg, ty)
}

/// The fully qualified name of `topic` in `namespace` (`/clock` stays absolute).
pub fn qualified(namespace: &str, topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("{}/{topic}", namespace.trim_end_matches('/'))
    }
}

/// REP-2003 sensor data QoS.
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: SENSOR_DEPTH,
        })
}

/// Reliable, volatile, keep last `depth`.
pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// A ROS 2 node on its own participant, with its spinner running on a thread.
pub struct RosNode {
    node: Node,
    spinner: Option<std::thread::JoinHandle<()>>,
    namespace: String,
}

impl RosNode {
    /// Creates node `name` in `namespace` on domain `ROS_DOMAIN_ID`, networks as
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` says.
    pub fn new(name: &str, namespace: &str) -> Result<Self, Ros2Error> {
        let range = DiscoveryRange::from_env()?;
        let domain = domain_from_env()?;
        if std::env::var("ROS_STATIC_PEERS").is_ok_and(|v| !v.trim().is_empty()) {
            eprintln!(
                "warning: ROS_STATIC_PEERS is not supported by this node and is ignored (peers are found by discovery within ROS_AUTOMATIC_DISCOVERY_RANGE)"
            );
        }
        if !namespace.starts_with('/')
            || namespace.contains("//")
            || !namespace
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
        {
            return Err(Ros2Error::Namespace(namespace.into()));
        }
        let node_name =
            NodeName::new(namespace, name).map_err(|_| Ros2Error::NodeName(name.into()))?;
        let ctx = Context::from_domain_participant(participant(domain, range)?)
            .map_err(dds("creating the ROS 2 context"))?;
        let mut node = ctx
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(dds("creating the node"))?;
        let spinner = node.spinner().map_err(dds("starting the node's spinner"))?;
        let spinner = std::thread::Builder::new()
            .name("ros2-spinner".into())
            .spawn(move || {
                let _ = smol::block_on(spinner.spin());
            })
            .map_err(dds("starting the spinner thread"))?;
        eprintln!(
            "ROS 2 node {} on domain {domain}, networks: {}",
            node.fully_qualified_name(),
            match range {
                DiscoveryRange::Localhost => "loopback only (127.0.0.1)",
                DiscoveryRange::Subnet => "all interfaces (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET)",
            }
        );
        Ok(Self {
            node,
            spinner: Some(spinner),
            namespace: namespace.to_string(),
        })
    }

    fn topic<T: RosMessage>(&self, name: &str, qos: &QosProfile) -> Result<Topic, Ros2Error> {
        let full = qualified(&self.namespace, name);
        let n = Name::parse(&full).map_err(dds(&full))?;
        self.node
            .create_topic(&n, type_name::<T>(), qos)
            .map_err(dds(&full))
    }

    /// A publisher of `T` on `name` (relative to the namespace) with `qos`.
    pub fn publisher<T: RosMessage>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<ros2_client::Publisher<T>, Ros2Error> {
        let t = self.topic::<T>(name, &qos)?;
        self.node
            .create_publisher::<T>(&t, None)
            .map_err(dds(&qualified(&self.namespace, name)))
    }

    /// A subscription of `T` on `name` with `qos`.
    pub fn subscription<T: RosMessage + 'static>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<ros2_client::Subscription<T>, Ros2Error> {
        let t = self.topic::<T>(name, &qos)?;
        self.node
            .create_subscription::<T>(&t, None)
            .map_err(dds(&qualified(&self.namespace, name)))
    }

    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The ros2-client node (for matched-count queries on its publishers and subscriptions).
    pub fn node(&self) -> &Node {
        &self.node
    }
}

impl Drop for RosNode {
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(h) = self.spinner.take() {
            let _ = h.join();
        }
    }
}

/// The [`Sink`] that publishes each frame's messages on the node's topics.
pub struct RosPublisher {
    clock: ros2_client::Publisher<Clock>,
    status: ros2_client::Publisher<SolverStatus>,
    pressure: ros2_client::Publisher<PressureSensorArray>,
    gauges: ros2_client::Publisher<WaveGaugeArray>,
    piston: ros2_client::Publisher<PistonCommand>,
    particles: ros2_client::Publisher<PointCloud2>,
    last_status: Option<SolverStatus>,
    messages: u64,
    started: Option<Instant>,
    /// Kept last so the publishers go before the node.
    node: RosNode,
}

fn publish<T: serde::Serialize + Clone>(
    p: &ros2_client::Publisher<T>,
    m: &T,
    topic: &str,
) -> Result<(), SinkError> {
    p.publish(m.clone())
        .map_err(|e| format!("publishing on {topic}: {e}").into())
}

impl RosPublisher {
    /// Publishers for every topic of a frame on `node`.
    pub fn new(mut node: RosNode) -> Result<Self, Ros2Error> {
        let rel = reliable_qos(RELIABLE_DEPTH);
        Ok(Self {
            clock: node.publisher(TOPIC_CLOCK, rel.clone())?,
            status: node.publisher(TOPIC_STATUS, rel.clone())?,
            pressure: node.publisher(TOPIC_PRESSURE, rel.clone())?,
            gauges: node.publisher(TOPIC_WAVE_GAUGES, rel.clone())?,
            piston: node.publisher(TOPIC_PISTON_STATE, rel)?,
            particles: node.publisher(TOPIC_PARTICLES, sensor_qos())?,
            last_status: None,
            messages: 0,
            started: None,
            node,
        })
    }

    /// Waits until `n` subscriptions have matched each of the reliable topics a consumer of
    /// the history needs (`/clock`, `isph/status`, `isph/pressure`, `isph/wave_gauges`; 0: no
    /// wait), at most `timeout`, then `settle` more; gives up with [`Ros2Error::Interrupted`]
    /// as soon as `signal` (the flag of [`crate::signals::stop_on_signals`]) is set.
    ///
    /// Volatile samples published before a match are not delivered, so this is how a
    /// subscriber started at the same time misses nothing. A match is one-sided: we see the
    /// subscriber when its announcement reaches us, and it sees us, and keeps what we send,
    /// only when ours reaches it. If ours went out before it listened, it comes again with
    /// the discovery writers' next heartbeat (once a second in RustDDS), so a subscriber we
    /// matched can still drop the first messages for about a second: `settle` covers that.
    pub fn wait_for_subscribers(
        &self,
        n: usize,
        timeout: Duration,
        settle: Duration,
        signal: Option<&AtomicUsize>,
    ) -> Result<(), Ros2Error> {
        if n == 0 {
            return Ok(());
        }
        let node = &self.node.node;
        let start = Instant::now();
        let interrupted = || {
            signal
                .map(|s| s.load(Ordering::Relaxed))
                .filter(|&s| s != 0)
                .map(Ros2Error::Interrupted)
        };
        loop {
            if let Some(e) = interrupted() {
                return Err(e);
            }
            let counts = [
                (TOPIC_CLOCK, self.clock.get_subscription_count(node)),
                (TOPIC_STATUS, self.status.get_subscription_count(node)),
                (TOPIC_PRESSURE, self.pressure.get_subscription_count(node)),
                (TOPIC_WAVE_GAUGES, self.gauges.get_subscription_count(node)),
            ];
            let (topic, have) = counts
                .iter()
                .copied()
                .min_by_key(|&(_, c)| c)
                .expect("four topics");
            if have >= n {
                eprintln!(
                    "{n} subscriber(s) matched on /clock, status, pressure and wave_gauges after {:.2} s; publishing in {:.2} s",
                    start.elapsed().as_secs_f64(),
                    settle.as_secs_f64()
                );
                break;
            }
            if start.elapsed() >= timeout {
                return Err(Ros2Error::NoSubscribers {
                    topic: qualified(self.node.namespace(), topic),
                    want: n,
                    have,
                    waited: start.elapsed().as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let settled = Instant::now() + settle;
        while Instant::now() < settled {
            if let Some(e) = interrupted() {
                return Err(e);
            }
            std::thread::sleep(
                Duration::from_millis(20).min(settled.saturating_duration_since(Instant::now())),
            );
        }
        Ok(())
    }

    /// Publishes a last status (after an early stop: the last step's, with the final count of
    /// refused inputs; or step 0 when no step was taken).
    pub fn final_status(&mut self, rejected_inputs: u64) -> Result<(), SinkError> {
        let mut s = self.last_status.clone().unwrap_or_default();
        s.rejected_inputs = rejected_inputs;
        publish(&self.status, &s, TOPIC_STATUS)?;
        self.messages += 1;
        Ok(())
    }

    /// Messages published so far, and per second of wall time since the first.
    pub fn rate(&self) -> (u64, f64) {
        let secs = self.started.map_or(0.0, |s| s.elapsed().as_secs_f64());
        (
            self.messages,
            if secs > 0.0 {
                self.messages as f64 / secs
            } else {
                0.0
            },
        )
    }

    pub fn node_mut(&mut self) -> &mut RosNode {
        &mut self.node
    }
}

impl Sink for RosPublisher {
    fn frame(&mut self, f: &Frame) -> Result<(), SinkError> {
        self.started.get_or_insert_with(Instant::now);
        let mut n = 0;
        if let Some(m) = &f.clock {
            publish(&self.clock, m, TOPIC_CLOCK)?;
            n += 1;
        }
        if let Some(m) = &f.particles {
            publish(&self.particles, m, TOPIC_PARTICLES)?;
            n += 1;
        }
        if let Some(m) = &f.pressure {
            publish(&self.pressure, m, TOPIC_PRESSURE)?;
            n += 1;
        }
        if let Some(m) = &f.wave_gauges {
            publish(&self.gauges, m, TOPIC_WAVE_GAUGES)?;
            n += 1;
        }
        if let Some(m) = &f.piston {
            publish(&self.piston, m, TOPIC_PISTON_STATE)?;
            n += 1;
        }
        // the status last: a subscriber that has a step's status has the rest of its frame
        if let Some(m) = &f.status {
            publish(&self.status, m, TOPIC_STATUS)?;
            self.last_status = Some(m.clone());
            n += 1;
        }
        self.messages += n;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<(), SinkError> {
        // reliable samples still in flight are resent until acknowledged: give them a moment
        std::thread::sleep(Duration::from_millis(500));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discovery_range_defaults_to_loopback_and_refuses_unknown_values() {
        assert_eq!(
            DiscoveryRange::parse("", false).unwrap(),
            DiscoveryRange::Localhost
        );
        assert_eq!(
            DiscoveryRange::parse("localhost", false).unwrap(),
            DiscoveryRange::Localhost
        );
        assert_eq!(
            DiscoveryRange::parse("SUBNET", false).unwrap(),
            DiscoveryRange::Subnet
        );
        assert_eq!(
            DiscoveryRange::parse("SUBNET", true).unwrap(),
            DiscoveryRange::Localhost
        );
        let e = DiscoveryRange::parse("OFF", false).unwrap_err().to_string();
        assert!(e.contains("OFF") && e.contains("LOCALHOST"), "{e}");
    }

    #[test]
    fn names_follow_the_ros2_dds_mapping() {
        let t = type_name::<PressureSensorArray>();
        assert_eq!(
            t.dds_msg_type(),
            "isph_msgs::msg::dds_::PressureSensorArray_"
        );
        assert_eq!(
            type_name::<PointCloud2>().dds_msg_type(),
            "sensor_msgs::msg::dds_::PointCloud2_"
        );
        assert_eq!(qualified("/", TOPIC_PRESSURE), "/isph/pressure");
        assert_eq!(qualified("/tank1", TOPIC_PRESSURE), "/tank1/isph/pressure");
        assert_eq!(qualified("/tank1", TOPIC_CLOCK), "/clock");
    }
}
