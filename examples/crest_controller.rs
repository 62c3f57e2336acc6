//! A closed-loop wave-maker controller over ROS 2: it drives an `isph-r node` in lockstep and
//! sets the piston from what the tank's wave gauge reports.
//!
//! Goal: a solitary wave whose crest at a wave gauge reaches a target elevation. The paddle
//! follows the Goring (1978) law for a wave height H; a numerical tank (finite resolution,
//! dissipation, a wave still evolving) makes a crest somewhat different from H, by a factor
//! not known in advance. So the controller runs short experiments: each run it publishes the
//! Goring trajectory for the current H on `/wavemaker/piston` (sampled every `--interval`,
//! a little ahead of the solver as `/isph/status` reports its time), reads the crest (the
//! largest elevation on `/isph/wave_gauges`), and corrects H ← H · target / crest, the
//! proportional correction of a crest that scales with H, until the crest is within
//! `--tolerance` of the target.
//!
//! Run it where the node may start DDS: inside a private network namespace, e.g.
//! ```text
//! unshare -rn sh -c 'ip link set lo up; exec target/release/examples/crest_controller \
//!     --isph-r target/release/isph-r --case tests/cases/ros2_flume.toml --target 0.035'
//! ```
//! It prints one line of JSON on stdout (the runs and whether the target was reached) and
//! exits 0 when it was.

use clap::Parser;
use isph_r::case::{self, PistonMotionSpec, SensorKind};
use isph_r::msgs::{Clock, PistonCommand, PressureSensorArray, SolverStatus, Time, WaveGaugeArray};
use isph_r::ros2::{
    RosNode, TOPIC_CLOCK, TOPIC_PISTON_COMMAND, TOPIC_PRESSURE, TOPIC_STATUS, TOPIC_WAVE_GAUGES,
    reliable_qos,
};
use isph_r::wavemaker::{Goring1978, PistonMotion};
use ros2_client::{Publisher, Subscription};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(about = "Iterate the Goring wave height until the crest at a gauge hits a target")]
struct Args {
    /// The isph-r program.
    #[arg(long = "isph-r", default_value = "isph-r")]
    isph_r: PathBuf,
    /// The case (a Goring wave maker and a wave gauge).
    #[arg(long)]
    case: PathBuf,
    /// Target crest elevation at the gauge above still water, m.
    #[arg(long)]
    target: f64,
    /// Wave height of the first run, m [default: the case's].
    #[arg(long)]
    height: Option<f64>,
    /// Relative tolerance on the crest.
    #[arg(long, default_value_t = 0.03)]
    tolerance: f64,
    /// At most this many runs.
    #[arg(long, default_value_t = 5)]
    max_runs: usize,
    /// Simulated duration of each run, s (long enough for the crest to pass the gauge).
    #[arg(long, default_value_t = 2.8)]
    end: f64,
    /// Piston command interval, s.
    #[arg(long, default_value_t = 0.005)]
    interval: f64,
    /// How far ahead of the solver commands are sent, s.
    #[arg(long, default_value_t = 0.05)]
    lead: f64,
}

/// One experiment: the wave height used and the crest the gauge saw.
struct RunResult {
    height: f64,
    crest: f64,
    crest_time: f64,
}

fn stamp(t: f64) -> Time {
    Time::from_secs(t)
}

fn main() {
    let a = Args::parse();
    let scene = case::load(&a.case, &[]).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let Some(wm) = &scene.wave_maker else {
        eprintln!("{}: no wave maker", a.case.display());
        std::process::exit(2)
    };
    let PistonMotionSpec::Goring { height, depth } = wm.motion else {
        eprintln!(
            "{}: the wave maker is not a Goring paddle",
            a.case.display()
        );
        std::process::exit(2)
    };
    let Some(gauge) = scene
        .sensors
        .iter()
        .find(|s| matches!(s.kind, SensorKind::WaveGauge { .. }))
        .map(|s| s.name.clone())
    else {
        eprintln!("{}: no wave_gauge sensor", a.case.display());
        std::process::exit(2)
    };
    let g = scene.fluid.gravity[1].abs();
    let mut h = a.height.unwrap_or(height);

    let mut runs: Vec<RunResult> = Vec::new();
    let mut reached = false;
    for k in 1..=a.max_runs {
        let law = match Goring1978::new(h, depth, g) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("run {k}: {e}");
                break;
            }
        };
        // each run in its own namespace, with fresh endpoints on both sides: a match left over
        // from the previous run's node cannot pass for the new one
        let ns = format!("/run{k}");
        let (node, cmd, status, gauges, pressure, clock) = endpoints(&ns);
        let mut child = start_node(&a, k, &ns);
        // the node's subscription must be there before the first command goes out
        let t0 = Instant::now();
        while cmd.get_subscription_count(node.node()) == 0 {
            if t0.elapsed() > Duration::from_secs(30) || exited(&mut child) {
                eprintln!("run {k}: the node's piston subscription never matched");
                let _ = child.kill();
                std::process::exit(1);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let (mut sim_t, mut crest, mut crest_time) = (-1.0_f64, f64::NEG_INFINITY, 0.0);
        let mut next = 0u64;
        let last_cmd = ((a.end + a.interval) / a.interval).ceil() as u64;
        let mut last_news = Instant::now();
        while sim_t < a.end - 1e-9 {
            while next <= last_cmd && next as f64 * a.interval <= sim_t.max(0.0) + a.lead {
                let t = next as f64 * a.interval;
                let s = law.state(t);
                let m = PistonCommand {
                    stamp: stamp(t),
                    position: s.x,
                    velocity: s.u,
                    acceleration: vec![],
                };
                if let Err(e) = cmd.publish(m) {
                    eprintln!("run {k}: publishing a command: {e:?}");
                }
                next += 1;
            }
            let mut news = false;
            while let Ok(Some((s, _))) = status.take() {
                sim_t = sim_t.max(s.time);
                news = true;
            }
            while let Ok(Some((m, _))) = gauges.take() {
                for gm in m.gauges.iter().filter(|gm| gm.name == gauge) {
                    if gm.value > crest {
                        crest = gm.value;
                        crest_time = m.header.stamp.as_secs();
                    }
                }
                news = true;
            }
            while let Ok(Some(_)) = pressure.take() {}
            while let Ok(Some(_)) = clock.take() {}
            if news {
                last_news = Instant::now();
            } else {
                if last_news.elapsed() > Duration::from_secs(30) || exited(&mut child) {
                    break;
                }
                std::thread::sleep(Duration::from_micros(500));
            }
        }
        let ok = child.wait().map(|s| s.success()).unwrap_or(false);
        if !ok || sim_t < a.end - 1e-9 {
            eprintln!("run {k}: the node stopped at t = {sim_t} s (exit ok: {ok})");
            std::process::exit(1);
        }
        eprintln!(
            "run {k}: H = {h:.5} m → crest {crest:.5} m at t = {crest_time:.3} s (target {:.5} m)",
            a.target
        );
        runs.push(RunResult {
            height: h,
            crest,
            crest_time,
        });
        if (crest - a.target).abs() <= a.tolerance * a.target {
            reached = true;
            break;
        }
        // proportional correction of H, kept to a sane solitary wave (H/d within [0.04, 0.6])
        h = (h * a.target / crest.max(1e-6)).clamp(0.04 * depth, 0.6 * depth);
    }
    let runs_json: Vec<String> = runs
        .iter()
        .map(|r| {
            format!(
                "{{\"height\":{},\"crest\":{},\"crest_time\":{}}}",
                r.height, r.crest, r.crest_time
            )
        })
        .collect();
    println!(
        "{{\"target\":{},\"gauge\":\"{gauge}\",\"tolerance\":{},\"runs\":[{}],\"reached\":{reached}}}",
        a.target,
        a.tolerance,
        runs_json.join(",")
    );
    std::process::exit(if reached { 0 } else { 1 });
}

type Endpoints = (
    RosNode,
    Publisher<PistonCommand>,
    Subscription<SolverStatus>,
    Subscription<WaveGaugeArray>,
    Subscription<PressureSensorArray>,
    Subscription<Clock>,
);

/// The controller's node in namespace `ns`: the piston publisher and the subscriptions to
/// the status and the gauges, and (so that the node's `--wait-subscribers` sees us on all its
/// history topics) the pressure and the clock.
fn endpoints(ns: &str) -> Endpoints {
    let mut node = RosNode::new("crest_controller", ns).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let qos = reliable_qos(1000);
    let cmd = node
        .publisher::<PistonCommand>(TOPIC_PISTON_COMMAND, qos.clone())
        .expect("piston publisher");
    let status = node
        .subscription::<SolverStatus>(TOPIC_STATUS, qos.clone())
        .expect("status subscription");
    let gauges = node
        .subscription::<WaveGaugeArray>(TOPIC_WAVE_GAUGES, qos.clone())
        .expect("gauge subscription");
    let pressure = node
        .subscription::<PressureSensorArray>(TOPIC_PRESSURE, qos.clone())
        .expect("pressure subscription");
    let clock = node
        .subscription::<Clock>(TOPIC_CLOCK, qos)
        .expect("clock subscription");
    (node, cmd, status, gauges, pressure, clock)
}

fn start_node(a: &Args, k: usize, ns: &str) -> Child {
    Command::new(&a.isph_r)
        .arg("node")
        .arg(&a.case)
        .args(["--namespace", ns])
        .args(["--set", &format!("time.end={}", a.end)])
        .args(["--mode", "lockstep", "--piston", "topic"])
        .args(["--name", &format!("isph_run{k}")])
        .args(["--wait-subscribers", "1", "--lockstep-timeout", "20"])
        .args(["--particles-every", "1000000"])
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| {
            eprintln!("cannot start {}: {e}", a.isph_r.display());
            std::process::exit(1)
        })
}

fn exited(c: &mut Child) -> bool {
    matches!(c.try_wait(), Ok(Some(_)))
}
