//! `isph-r node`: the stepping loop of the ROS 2 node, its three modes, and the options of
//! `isph-r replay --ros2`.
//!
//! * **lockstep**: before each step the node asks the simulation where that step will end
//!   ([`Simulation::next_step_end`]) and takes it only once a piston command stamped at or
//!   after that time has been accepted. The steps are therefore exactly those of
//!   `isph-r run` on the same case, and the piston is on the Hermite segment between accepted
//!   commands: the same command stream gives bit-identical outputs however the messages were
//!   timed. Waiting longer than `--lockstep-timeout` is an error that stops the run cleanly.
//! * **free**: as fast as possible, with whatever commands have arrived (past the newest, the
//!   paddle holds or extrapolates, `--hold`).
//! * **realtime**: like free, but never ahead of the wall clock (`--rate` simulated seconds
//!   per wall second); when the solver falls behind by more than [`BEHIND_REPORT`] it says so
//!   (at most once a second).
//!
//! SIGINT or SIGTERM stops the run after the current step (or the wait for subscribers): a
//! final `/isph/status`, the recording finalised, the shared-memory end event (`--shm`), exit
//! status 128 + signal.

use super::piston::{CommandTrack, PistonLimits};
use super::{
    COMMAND_DEPTH, Ros2Error, RosNode, RosPublisher, TOPIC_PISTON_COMMAND, qualified, reliable_qos,
};
use crate::case;
use crate::msgs::PistonCommand;
use crate::record::{McapRecorder, RecordOptions};
use crate::shm::{ServiceNames, ShmArgs, ShmError, ShmStream};
use crate::simulation::{Simulation, StepError};
use crate::sink::{Frame, Sink, SinkError};
use crate::wavemaker::Hold;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How the solver's steps are paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Advance to t only once a piston command stamped at or after t has arrived.
    Lockstep,
    /// As fast as possible with the latest commands.
    Free,
    /// Paced to the wall clock.
    Realtime,
}

/// Where the piston's motion comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PistonSource {
    /// The commands on `wavemaker/piston`.
    Topic,
    /// The case file's own wave-maker law.
    Case,
}

/// What the paddle does past the newest command (free and realtime modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HoldArg {
    /// Stay at the newest commanded position.
    Position,
    /// Go on at the newest commanded velocity.
    Extrapolate,
}

/// `isph-r node` options.
#[derive(Debug, Clone, clap::Args)]
pub struct NodeArgs {
    /// The case file (TOML), e.g. cases/solitary_flume.toml.
    pub case: PathBuf,
    /// Override a case value, e.g. --set time.end=1.0 (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Node name [default: isph_<case name>].
    #[arg(long)]
    pub name: Option<String>,
    /// Node namespace; the topics (except /clock) are relative to it.
    #[arg(long, default_value = "/")]
    pub namespace: String,
    /// Stepping mode.
    #[arg(long, value_enum, default_value_t = Mode::Free)]
    pub mode: Mode,
    /// The piston's motion source (lockstep needs `topic`).
    #[arg(long, value_enum, default_value_t = PistonSource::Case)]
    pub piston: PistonSource,
    /// Past the newest piston command: hold the position or extrapolate at its velocity.
    #[arg(long, value_enum, default_value_t = HoldArg::Position)]
    pub hold: HoldArg,
    /// Lockstep: give up when no usable piston command arrives for this long, s.
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    pub lockstep_timeout: f64,
    /// Realtime: simulated seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Refuse piston commands faster than this, m/s [default: √(g d), d the still-water depth].
    #[arg(long, value_name = "M_PER_S")]
    pub max_piston_speed: Option<f64>,
    /// Publish the particle cloud every N steps.
    #[arg(long, default_value_t = 1, value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub particles_every: u64,
    #[command(flatten)]
    pub wait: SubscriberWait,
    /// Also record every topic to this MCAP file (as `run --record`).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Record the particle cloud every N steps.
    #[arg(long, default_value_t = 1, value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub record_particles_every: u64,
    /// Also publish every step over shared memory (as `run --shm`); the prefix defaults to
    /// the node's namespace and name (`/lab` + `tank` → `lab/tank/`).
    #[command(flatten)]
    pub shm: ShmArgs,
}

/// `isph-r replay --ros2` options: republish the recording on the node's topics.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayPublish {
    /// Publish the recording on the ROS 2 topics (with /clock), as the node does.
    #[arg(long)]
    pub ros2: bool,
    /// Node name of the replaying node.
    #[arg(long = "ros2-name", default_value = "isph_replay")]
    pub name: String,
    /// Namespace of the replaying node.
    #[arg(long = "ros2-namespace", default_value = "/")]
    pub namespace: String,
    #[command(flatten)]
    pub wait: SubscriberWait,
}

/// `--wait-subscribers`: hold the first message until subscribers are there.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct SubscriberWait {
    /// Before the first message, wait for this many subscribers on each of /clock,
    /// isph/status, isph/pressure and isph/wave_gauges.
    #[arg(long = "wait-subscribers", default_value_t = 0, value_name = "N")]
    pub subscribers: usize,
    /// How long to wait for them, s.
    #[arg(long = "wait-timeout", default_value_t = 30.0, value_name = "S",
          value_parser = wall_seconds)]
    pub timeout: f64,
    /// After they matched, wait this long more, s: a subscriber may see us only at the next
    /// discovery resend (once a second), and drops what we sent before that.
    #[arg(long = "wait-settle", default_value_t = DEFAULT_SETTLE, value_name = "S",
          value_parser = wall_seconds)]
    pub settle: f64,
}

impl SubscriberWait {
    /// Waits on `p` as asked, giving up when `signal` is set.
    pub fn on(&self, p: &RosPublisher, signal: Option<&AtomicUsize>) -> Result<(), Ros2Error> {
        let secs = |s: f64| Duration::try_from_secs_f64(s).unwrap_or(Duration::ZERO);
        p.wait_for_subscribers(
            self.subscribers,
            secs(self.timeout),
            secs(self.settle),
            signal,
        )
    }
}

/// A wall-clock duration option: a finite number of seconds ≥ 0.
fn wall_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("{s}: must be a finite number of seconds ≥ 0")),
    }
}

/// Default `--wait-settle`, s: one resend period of RustDDS's discovery writers (1 s) and half
/// of one more.
pub const DEFAULT_SETTLE: f64 = 1.5;

impl ReplayPublish {
    /// The publishing sink, once its subscribers (if asked) are there.
    pub fn publisher(&self) -> Result<RosPublisher, Ros2Error> {
        let p = RosPublisher::new(RosNode::new(&self.name, &self.namespace)?)?;
        self.wait.on(&p, None)?;
        Ok(p)
    }
}

/// Realtime mode reports when it is this far behind the wall clock, s.
pub const BEHIND_REPORT: f64 = 0.1;

/// Why the node stopped before the end of the case.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("{0}")]
    Setup(String),
    #[error(transparent)]
    Ros2(#[from] Ros2Error),
    #[error(
        "lockstep: no piston command stamped at or after t = {need:.6} s arrived on {topic} within {timeout} s (newest accepted command: {newest}; {rejected} refused); stopping at t = {time:.6} s"
    )]
    LockstepTimeout {
        need: f64,
        time: f64,
        timeout: f64,
        topic: String,
        newest: String,
        rejected: u64,
    },
    #[error(transparent)]
    Step(#[from] StepError),
    #[error("output: {0}")]
    Sink(SinkError),
    #[error("cannot publish on shared memory: {0}")]
    Shm(ShmError),
    #[error("the piston subscription ended")]
    SubscriptionEnded,
    #[error("interrupted by signal {0}")]
    Interrupted(usize),
}

impl NodeError {
    fn exit_code(&self) -> ExitCode {
        match self {
            Self::Ros2(Ros2Error::Interrupted(sig)) => ExitCode::from(128 + *sig as u8),
            Self::Setup(_) | Self::Ros2(_) => ExitCode::from(2),
            Self::LockstepTimeout { .. } => ExitCode::from(3),
            Self::Interrupted(sig) => ExitCode::from(128 + *sig as u8),
            _ => ExitCode::from(1),
        }
    }
}

/// A node name from a case name: `isph_` and the name's letters, digits and `_`.
fn default_name(case_name: &str) -> String {
    let mut s: String = case_name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    format!("isph_{}", s.trim_matches('_'))
}

/// The piston input: commands from the subscription thread, checked into a track.
struct PistonInput {
    rx: Receiver<Result<PistonCommand, String>>,
    track: CommandTrack,
    topic: String,
}

impl PistonInput {
    fn handle(&mut self, m: Result<PistonCommand, String>) {
        match m {
            Ok(m) => {
                if let Err(e) = self.track.push_message(&m) {
                    let n = self.track.rejected();
                    if n <= 20 || n.is_multiple_of(100) {
                        eprintln!("warning: refused piston command ({n} so far): {e}");
                    }
                }
            }
            Err(e) => eprintln!("warning: unreadable message on {}: {e}", self.topic),
        }
    }
    fn drain(&mut self) -> Result<(), NodeError> {
        loop {
            match self.rx.try_recv() {
                Ok(m) => self.handle(m),
                Err(std::sync::mpsc::TryRecvError::Empty) => return Ok(()),
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    return Err(NodeError::SubscriptionEnded);
                }
            }
        }
    }
}

/// The outputs the stepping loop fills in as it creates them, so that [`run_node`] finishes
/// each on every way out of the loop.
#[derive(Default)]
struct Outputs {
    publisher: Option<RosPublisher>,
    recorder: Option<(PathBuf, McapRecorder)>,
    shm: Option<ShmStream>,
}

/// Runs `isph-r node`; prints what it does and why it stopped.
pub fn run_node(args: NodeArgs) -> ExitCode {
    let mut out = Outputs::default();
    let result = run(&args, &mut out);
    let Outputs {
        mut publisher,
        mut recorder,
        shm,
    } = out;
    // the end event now (also after an error or a signal); the ports linger for late
    // consumers while the other outputs are finished
    let shm_closing = shm.map(ShmStream::close_in_background);
    let rejected = result.as_ref().map_or_else(|(_, r)| *r, |r| *r);
    let error = result.err().map(|(e, _)| e);
    if let Some(e) = &error {
        eprintln!("error: {e}");
    }
    if let Some(p) = publisher.as_mut() {
        if error.is_some()
            && let Err(e) = p.final_status(rejected)
        {
            eprintln!("error publishing the final status: {e}");
        }
        let (n, rate) = p.rate();
        eprintln!("published {n} messages ({rate:.0} messages/s)");
    }
    if let Some((path, r)) = recorder.take() {
        match r.close() {
            Ok(n) => eprintln!("recorded {n} messages to {}", path.display()),
            Err(e) => eprintln!("error finishing the recording: {e}"),
        }
    }
    if let Some(p) = publisher {
        let _ = Box::new(p).finish();
    }
    let shm_failed = shm_closing.is_some_and(|c| c.finish().is_err());
    match error {
        Some(e) => e.exit_code(),
        None if shm_failed => ExitCode::from(1),
        None => ExitCode::SUCCESS,
    }
}

type RunResult = Result<u64, (NodeError, u64)>;

fn run(args: &NodeArgs, out: &mut Outputs) -> RunResult {
    // from the start, as `run`: a signal during the set-up or the wait for subscribers also
    // stops cleanly (the outputs made so far finished, the shared-memory end event sent)
    let signal = crate::signals::stop_on_signals();
    let fail = |e: NodeError| Err((e, 0));
    let scene = match case::load(&args.case, &args.set) {
        Ok(s) => s,
        Err(e) => return fail(NodeError::Setup(e.to_string())),
    };
    if args.mode == Mode::Lockstep && args.piston != PistonSource::Topic {
        return fail(NodeError::Setup(
            "--mode lockstep paces the solver by the piston commands: it needs --piston topic"
                .into(),
        ));
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return fail(NodeError::Setup(format!(
            "--rate {}: must be a number > 0 (simulated seconds per wall second)",
            args.rate
        )));
    }
    if !(args.lockstep_timeout.is_finite() && args.lockstep_timeout > 0.0) {
        return fail(NodeError::Setup(format!(
            "--lockstep-timeout {}: must be a number of seconds > 0",
            args.lockstep_timeout
        )));
    }
    let mut limits = PistonLimits::from_scene(&scene);
    if let (Some(l), Some(v)) = (limits.as_mut(), args.max_piston_speed) {
        if !(v.is_finite() && v > 0.0) {
            return fail(NodeError::Setup(format!(
                "--max-piston-speed {v}: must be a speed > 0 (m/s)"
            )));
        }
        l.max_speed = v;
    }
    if args.piston == PistonSource::Topic && limits.is_none() {
        return fail(NodeError::Setup(format!(
            "--piston topic: {}",
            crate::NoWaveMaker
        )));
    }
    let end = scene.time.end;
    let mut targets: Vec<f64> = scene.output.snapshots.clone();
    targets.sort_by(f64::total_cmp);
    targets.push(end);
    let name = args
        .name
        .clone()
        .unwrap_or_else(|| default_name(&scene.name));
    let shm = match args
        .shm
        .target_with(|| ServiceNames::for_ros_node(&args.namespace, &name))
    {
        Ok(t) => t,
        Err(e) => return fail(NodeError::Setup(e.to_string())),
    };
    let mut sim = Simulation::new(scene);

    let mut node = RosNode::new(&name, &args.namespace).map_err(|e| (e.into(), 0))?;
    let mut input = None;
    if args.piston == PistonSource::Topic {
        let limits = limits.expect("checked above");
        let sub = node
            .subscription::<PistonCommand>(TOPIC_PISTON_COMMAND, reliable_qos(COMMAND_DEPTH))
            .map_err(|e| (e.into(), 0))?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("piston-commands".into())
            .spawn(move || {
                use smol::stream::StreamExt;
                smol::block_on(async {
                    let mut s = std::pin::pin!(sub.async_stream());
                    while let Some(m) = s.next().await {
                        let m = m.map(|(m, _)| m).map_err(|e| format!("{e:?}"));
                        if tx.send(m).is_err() {
                            break;
                        }
                    }
                })
            })
            .map_err(|e| {
                (
                    NodeError::Setup(format!("starting the subscriber thread: {e}")),
                    0,
                )
            })?;
        let hold = match args.hold {
            HoldArg::Position => Hold::Position,
            HoldArg::Extrapolate => Hold::Extrapolate,
        };
        let topic = qualified(node.namespace(), TOPIC_PISTON_COMMAND);
        eprintln!(
            "piston: commands on {topic}, refused beyond {:.3} m/s or outside x in [{:.3}, {:.3}] m",
            limits.max_speed, limits.x_range[0], limits.x_range[1]
        );
        let track = CommandTrack::new(limits, hold);
        sim.set_piston_motion(Arc::new(track.motion()))
            .map_err(|e| (NodeError::Setup(e.to_string()), 0))?;
        input = Some(PistonInput { rx, track, topic });
    }
    let publisher = out
        .publisher
        .insert(RosPublisher::new(node).map_err(|e| (e.into(), 0))?);
    if let Some(path) = &args.record {
        let opts = RecordOptions {
            particles_every: args.record_particles_every,
            ..RecordOptions::default()
        };
        match McapRecorder::create(path, sim.scene(), opts) {
            Ok(r) => out.recorder = Some((path.clone(), r)),
            Err(e) => return fail(NodeError::Setup(format!("cannot record: {e}"))),
        }
    }
    if let Some((names, opts)) = &shm {
        match ShmStream::start(names, *opts, sim.scene(), sim.particles().len()) {
            Ok(s) => out.shm = Some(s),
            Err(e) => return fail(NodeError::Shm(e)),
        }
    }
    args.wait
        .on(publisher, Some(&signal))
        .map_err(|e| (e.into(), 0))?;
    eprintln!(
        "{}: stepping to t = {end} s, mode {:?}, piston from {:?}",
        sim.scene().name,
        args.mode,
        args.piston
    );
    let rejected = |input: &Option<PistonInput>| input.as_ref().map_or(0, |i| i.track.rejected());
    let timeout = Duration::from_secs_f64(args.lockstep_timeout);
    let start = Instant::now();
    let mut last_behind_report: Option<Instant> = None;
    let mut worst_behind = 0.0_f64;
    let mut waiting_said = false;
    for target in targets {
        while sim.time() < target - 1e-12 {
            let sig = signal.load(Ordering::Relaxed);
            if sig != 0 {
                return Err((NodeError::Interrupted(sig), rejected(&input)));
            }
            if let Some(inp) = input.as_mut() {
                inp.drain().map_err(|e| (e, inp.track.rejected()))?;
                if args.mode == Mode::Lockstep {
                    let need = sim.next_step_end(target);
                    let wait = Instant::now();
                    while inp.track.horizon().is_none_or(|h| h < need) {
                        if !waiting_said && inp.track.horizon().is_none() {
                            eprintln!("lockstep: waiting for the first command on {}", inp.topic);
                            waiting_said = true;
                        }
                        let sig = signal.load(Ordering::Relaxed);
                        if sig != 0 {
                            return Err((NodeError::Interrupted(sig), inp.track.rejected()));
                        }
                        let left = timeout.saturating_sub(wait.elapsed());
                        if left.is_zero() {
                            let e = NodeError::LockstepTimeout {
                                need,
                                time: sim.time(),
                                timeout: args.lockstep_timeout,
                                topic: inp.topic.clone(),
                                newest: inp.track.last().map_or("none".into(), |c| {
                                    format!("t = {:.6} s, x = {} m", c.t, c.x)
                                }),
                                rejected: inp.track.rejected(),
                            };
                            return Err((e, inp.track.rejected()));
                        }
                        match inp.rx.recv_timeout(left.min(Duration::from_millis(100))) {
                            Ok(m) => inp.handle(m),
                            Err(RecvTimeoutError::Timeout) => {}
                            Err(RecvTimeoutError::Disconnected) => {
                                return Err((NodeError::SubscriptionEnded, inp.track.rejected()));
                            }
                        }
                    }
                }
                if let Some(m) = inp.track.take_motion(sim.time()) {
                    sim.set_piston_motion(Arc::new(m))
                        .map_err(|e| (NodeError::Setup(e.to_string()), 0))?;
                }
            }
            if args.mode == Mode::Realtime {
                let ahead = sim.time() / args.rate - start.elapsed().as_secs_f64();
                if ahead > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(ahead));
                }
            }
            let r = sim
                .step_towards(target)
                .map_err(|e| (NodeError::Step(e), rejected(&input)))?;
            let wants_particles = r
                .step
                .saturating_sub(1)
                .is_multiple_of(args.particles_every);
            let rec_particles = out
                .recorder
                .as_ref()
                .is_some_and(|(_, m)| m.wants_particles(r.step));
            let frame =
                Frame::from_step(&sim, &r, wants_particles || rec_particles, rejected(&input));
            if let Some((_, m)) = out.recorder.as_mut() {
                let mut f = frame.clone();
                if !rec_particles {
                    f.particles = None;
                }
                m.frame(&f)
                    .map_err(|e| (NodeError::Sink(e), rejected(&input)))?;
            }
            let mut f = frame;
            if !wants_particles {
                f.particles = None;
            }
            publisher
                .frame(&f)
                .map_err(|e| (NodeError::Sink(e), rejected(&input)))?;
            // every step's cloud, whatever --particles-every (it is written from the arrays)
            if let Some(s) = out.shm.as_mut() {
                s.publish(&f, sim.particles());
            }
            if args.mode == Mode::Realtime {
                let behind = start.elapsed().as_secs_f64() - sim.time() / args.rate;
                worst_behind = worst_behind.max(behind);
                if behind > BEHIND_REPORT
                    && last_behind_report.is_none_or(|t| t.elapsed() >= Duration::from_secs(1))
                {
                    eprintln!(
                        "realtime: {behind:.3} s behind the wall clock at t = {:.4} s (step {}, last step took {:.4} s for dt = {:.4} s)",
                        sim.time(),
                        r.step,
                        r.wall_time,
                        r.dt
                    );
                    last_behind_report = Some(Instant::now());
                }
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    eprintln!(
        "{} steps to t = {:.4} s in {wall:.2} s of wall time{}; {} piston command(s) refused",
        sim.steps(),
        sim.time(),
        if args.mode == Mode::Realtime {
            format!(
                ", at most {:.3} s behind the wall clock",
                worst_behind.max(0.0)
            )
        } else {
            String::new()
        },
        rejected(&input)
    );
    Ok(rejected(&input))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_names_from_case_names() {
        assert_eq!(default_name("solitary_flume"), "isph_solitary_flume");
        assert_eq!(default_name("dam-break 2"), "isph_dam_break_2");
    }
}
