//! The `isph-r` command line: run a case (optionally recording it to MCAP and publishing it
//! over shared memory), check a case, inspect and replay a recording, run the ROS 2 node,
//! package a case as an FMU.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use isph_r::Simulation;
use isph_r::case;
use isph_r::output::RunRecorder;
use isph_r::particles::Kind;
use isph_r::record::{self, McapRecorder, RecordOptions, ReplayOptions};
use isph_r::shm::{ServiceNames, ShmArgs, ShmPublisher, ShmStream};
use isph_r::signals::stop_on_signals;
use isph_r::sink::{CsvPlots, Frame, Sink};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "isph-r",
    version,
    about = "A 2D numerical wave tank: incompressible SPH with the Rankine-source pressure equation (ISPH_R)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case to its end time and write sensors.csv, summary.json and PNG plots.
    Run {
        /// The case file (TOML), e.g. cases/dam_break_square.toml.
        case: PathBuf,
        /// Output directory [default: runs/<case name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a case value, e.g. --set particles.spacing=0.01 (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// No progress bar (a line every 10 % instead).
        #[arg(long)]
        quiet: bool,
        /// Also record every topic to this MCAP file (rosbag2 MCAP profile, CDR, zstd).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
        /// Record the particle cloud every N steps (sensors and status go out every step).
        #[arg(long, value_name = "N", default_value_t = 1,
              value_parser = clap::value_parser!(u64).range(1..))]
        record_particles_every: u64,
        #[command(flatten)]
        shm: ShmArgs,
        /// Write OUT/checkpoint.bin every S simulated seconds (the run lands exactly on
        /// S, 2S, …), at the end, on SIGINT/SIGTERM and, on a failed step, the last good state.
        #[arg(long, value_name = "S", value_parser = parse_interval)]
        checkpoint_every: Option<f64>,
    },
    /// Continue a run from its checkpoint file (bit-identical to the run not interrupted).
    Resume {
        /// The checkpoint, e.g. runs/dam_break_square/checkpoint.bin.
        checkpoint: PathBuf,
        /// Output directory [default: the checkpoint's directory]; its sensors.csv is
        /// continued (rows up to the checkpoint's time kept, the rest written again).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run to this simulated time, s [default: the case's time.end].
        #[arg(long, value_name = "T", value_parser = parse_interval)]
        until: Option<f64>,
        /// No progress bar (a line every 10 % instead).
        #[arg(long)]
        quiet: bool,
    },
    /// Show a recording's topics, types, message counts, time range and case metadata.
    Inspect {
        /// The recording, e.g. out.mcap.
        file: PathBuf,
    },
    /// Play a recording back through the CSV and plots outputs (sensors.csv, PNG plots).
    Replay {
        /// The recording, e.g. out.mcap.
        file: PathBuf,
        /// Output directory [default: runs/<case name>-replay].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulated seconds per wall second (0: as fast as possible).
        #[arg(long, default_value_t = 1.0, value_parser = parse_rate)]
        rate: f64,
        /// As fast as possible (the same as --rate 0).
        #[arg(long)]
        fast: bool,
        /// Only these topics, comma-separated (default: all).
        #[arg(long, value_delimiter = ',', value_name = "TOPIC,...")]
        topics: Vec<String>,
        #[command(flatten)]
        shm: ShmArgs,
        #[command(flatten)]
        ros2: isph_r::ros2::ReplayPublish,
    },
    /// Run a case as a ROS 2 node: piston commands in on /wavemaker/piston; particles,
    /// pressure, wave gauges, status and /clock out every step. DDS stays on loopback unless
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET.
    Node(isph_r::ros2::NodeArgs),
    /// Validate a case without running it; print the resolved case and the step's stages.
    Check {
        case: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Package a case (it needs a wave maker) as a co-simulation FMU: the piston follows the
    /// inputs piston_position [and piston_velocity], the outputs are the case's sensors.
    Fmu {
        /// The case file (TOML), e.g. cases/solitary_slope_90.toml.
        case: PathBuf,
        /// The FMU file to write, e.g. tank.fmu.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// FMI version: 2 (FMI 2.0) or 3 (FMI 3.0).
        #[arg(long, default_value = "2", value_parser = ["2", "3"])]
        fmi: String,
        /// Override a case value before packaging (repeatable), as for `run`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// The FMU's shared library [default: libisph_r.so next to this executable].
        #[arg(long)]
        library: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { case, set } => match case::load(&case, &set) {
            Ok(scene) => {
                print!("{}", case::resolved_toml(&scene));
                let sim = Simulation::new(scene);
                let ps = sim.particles();
                println!(
                    "\n# particles: {} fluid, {} wall, {} dummy",
                    ps.count(Kind::Fluid),
                    ps.count(Kind::Wall),
                    ps.count(Kind::Dummy)
                );
                if let case::LinearSolverChoice::Bicgstab {
                    preconditioner: case::Preconditioner::Auto { amg_from, .. },
                    ..
                } = sim.scene().solver
                {
                    let rows = ps.len();
                    let taken = match sim.scene().solver.preconditioner_for(rows) {
                        Some(case::AppliedPreconditioner::Amg) => "AMG",
                        _ => "block ILU(0)",
                    };
                    println!(
                        "# preconditioner: auto takes {taken} for {rows} rows (AMG from {amg_from})"
                    );
                }
                println!("# stages of a step:");
                for s in sim.stage_names() {
                    println!("#   {s}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("{e}");
                ExitCode::from(2)
            }
        },
        Command::Run {
            case,
            out,
            set,
            quiet,
            record,
            record_particles_every,
            shm,
            checkpoint_every,
        } => run(
            case,
            out,
            set,
            quiet,
            record.map(|p| {
                (
                    p,
                    RecordOptions {
                        particles_every: record_particles_every,
                        ..RecordOptions::default()
                    },
                )
            }),
            shm,
            checkpoint_every,
        ),
        Command::Resume {
            checkpoint,
            out,
            until,
            quiet,
        } => resume(checkpoint, out, until, quiet),
        Command::Inspect { file } => match record::inspect(&file) {
            Ok(r) => {
                println!("{}: {r}", file.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
            }
        },
        Command::Replay {
            file,
            out,
            rate,
            fast,
            topics,
            shm,
            ros2,
        } => replay(file, out, if fast { 0.0 } else { rate }, topics, shm, ros2),
        Command::Node(args) => isph_r::ros2::run_node(args),
        Command::Fmu {
            case,
            output,
            fmi,
            set,
            library,
        } => fmu(case, output, &fmi, set, library),
    }
}

fn parse_rate(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(r) if r.is_finite() && r >= 0.0 => Ok(r),
        _ => Err(format!(
            "{s}: must be a number ≥ 0 (simulated seconds per wall second; 0 = as fast as possible)"
        )),
    }
}

fn parse_interval(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!(
            "{s}: must be a finite number of simulated seconds > 0"
        )),
    }
}

fn replay(
    file: PathBuf,
    out: Option<PathBuf>,
    rate: f64,
    topics: Vec<String>,
    shm: ShmArgs,
    ros2: isph_r::ros2::ReplayPublish,
) -> ExitCode {
    let shm = match shm.target(ServiceNames::default()) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut dir = None;
    let opts = ReplayOptions { rate, topics };
    let result = record::replay(&file, &opts, |scene| {
        let d = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-replay", scene.name)));
        eprintln!(
            "replaying {} ({}) → {}",
            file.display(),
            scene.name,
            d.display()
        );
        let mut sinks: Vec<Box<dyn Sink>> = Vec::new();
        if let Some((names, opts)) = &shm {
            let p = ShmPublisher::create(names, &scene, *opts, 0)?;
            eprintln!("publishing on shared memory: {}particles", names.prefix());
            sinks.push(Box::new(p));
        }
        let sink = CsvPlots::create(&d, scene).map_err(|e| format!("{}: {e}", d.display()))?;
        dir = Some(d);
        sinks.push(Box::new(sink));
        if ros2.ros2 {
            sinks.push(Box::new(ros2.publisher().map_err(|e| e.to_string())?));
        }
        Ok(sinks)
    });
    match result {
        Ok(n) => {
            eprintln!(
                "replayed {n} frames; wrote {}",
                dir.unwrap_or_default().display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn run(
    case_path: PathBuf,
    out: Option<PathBuf>,
    set: Vec<String>,
    quiet: bool,
    record: Option<(PathBuf, RecordOptions)>,
    shm: ShmArgs,
    checkpoint_every: Option<f64>,
) -> ExitCode {
    // from the start, so that a signal during the set-up also ends the run cleanly
    let signal = stop_on_signals();
    let shm = match shm.target(ServiceNames::default()) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let scene = match case::load(&case_path, &set) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&scene.name));
    let sim = Simulation::new(scene);
    let ps = sim.particles();
    eprintln!(
        "{}: {} fluid + {} wall + {} dummy particles, Δx = {} m, to t = {} s → {}",
        sim.scene().name,
        ps.count(Kind::Fluid),
        ps.count(Kind::Wall),
        ps.count(Kind::Dummy),
        ps.dx,
        sim.scene().time.end,
        dir.display()
    );
    let rec = match RunRecorder::create(&dir, &sim) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cannot write to {}: {e}", dir.display());
            return ExitCode::from(1);
        }
    };
    drive(
        sim,
        rec,
        dir,
        quiet,
        Streams { record, shm },
        checkpoint_every,
        signal,
    )
}

/// The per-step streams a run may feed besides its CSV and plots.
struct Streams {
    /// MCAP recording: the file and what goes in it.
    record: Option<(PathBuf, RecordOptions)>,
    /// Shared-memory publishing: the services and their settings.
    shm: Option<(ServiceNames, isph_r::shm::ShmOptions)>,
}

fn resume(checkpoint: PathBuf, out: Option<PathBuf>, until: Option<f64>, quiet: bool) -> ExitCode {
    let signal = stop_on_signals();
    let refused = |e: &dyn std::fmt::Display| {
        eprintln!("cannot resume from {}: {e}", checkpoint.display());
        ExitCode::from(2)
    };
    let ck = match isph_r::checkpoint::read(&checkpoint) {
        Ok(c) => c,
        Err(e) => return refused(&e),
    };
    if let Some(t) = until
        && t <= ck.time
    {
        return refused(&format!(
            "--until {t} is not after the checkpoint's time t = {} s; give a later time",
            ck.time
        ));
    }
    let (sim, warnings) = match ck.simulation(until) {
        Ok(s) => s,
        Err(e) => return refused(&e),
    };
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if sim.time() >= sim.scene().time.end - 1e-12 {
        return refused(&format!(
            "the run already reached its end, t = {} s; give a later time with --until",
            sim.scene().time.end
        ));
    }
    let dir = out.unwrap_or_else(|| match checkpoint.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    });
    let (rec, kept) = match RunRecorder::resume(&dir, &sim, ck.time) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cannot write to {}: {e}", dir.display());
            return ExitCode::from(1);
        }
    };
    eprintln!(
        "{}: resuming at t = {} s (step {}) to t = {} s → {} (sensors.csv: {kept} earlier rows kept)",
        sim.scene().name,
        ck.time,
        ck.step,
        sim.scene().time.end,
        dir.display()
    );
    let streams = Streams {
        record: None,
        shm: None,
    };
    drive(sim, rec, dir, quiet, streams, ck.checkpoint_every, signal)
}

/// The step targets from the current time: snapshot times (for a fresh run also those at the
/// current time), checkpoint times k·S (k = 1, 2, …, the same products in a run and in its
/// resumption) and the end, each once, in order.
fn targets(now: f64, fresh: bool, end: f64, snapshots: &[f64], every: Option<f64>) -> Vec<f64> {
    let mut v: Vec<f64> = snapshots
        .iter()
        .copied()
        .filter(|&t| t > now || (fresh && t >= now))
        .collect();
    if let Some(s) = every {
        v.extend(
            (1..)
                .map(|k| k as f64 * s)
                .take_while(|&t| t < end)
                .filter(|&t| t > now),
        );
    }
    v.push(end);
    v.retain(|&t| t <= end);
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Steps `sim` to its case's end time, feeding the outputs; writes checkpoints when
/// `checkpoint_every` is set.
fn drive(
    mut sim: Simulation,
    mut rec: RunRecorder,
    dir: PathBuf,
    quiet: bool,
    streams: Streams,
    checkpoint_every: Option<f64>,
    signal: Arc<AtomicUsize>,
) -> ExitCode {
    let Streams { record, shm } = streams;
    let end = sim.scene().time.end;
    let snapshots: Vec<f64> = sim.scene().output.snapshots.clone();
    let checkpoint_path = dir.join(isph_r::checkpoint::FILE_NAME);
    let checkpoint = |sim: &Simulation, why: &str| match checkpoint_every {
        None => true,
        Some(every) => match isph_r::checkpoint::write(sim, Some(every), &checkpoint_path) {
            Ok(_) => {
                if why != "periodic" {
                    eprintln!(
                        "checkpoint ({why}) at t = {:.6} s written to {}",
                        sim.time(),
                        checkpoint_path.display()
                    );
                }
                true
            }
            Err(e) => {
                eprintln!(
                    "error writing the checkpoint at t = {:.6} s: {e}",
                    sim.time()
                );
                false
            }
        },
    };
    let mut checkpoint_failed = false;
    let start_steps = sim.steps();
    let start_time = sim.time();
    let mut mcap = match &record {
        Some((path, opts)) => match McapRecorder::create(path, sim.scene(), *opts) {
            Ok(m) => Some(m),
            Err(e) => {
                eprintln!("cannot record: {e}");
                return ExitCode::from(1);
            }
        },
        None => None,
    };
    let mut shm = match &shm {
        Some((names, opts)) => {
            match ShmStream::start(names, *opts, sim.scene(), sim.particles().len()) {
                Ok(p) => Some(p),
                Err(e) => {
                    eprintln!("cannot publish on shared memory: {e}");
                    return ExitCode::from(1);
                }
            }
        }
        None => None,
    };
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(1000)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} t = {msg} [{elapsed_precise} < {eta_precise}]")
            .unwrap(),
    );
    let start = Instant::now();
    let mut io_error = None;
    let mut last_decile = 0;
    let mut result = Ok(());
    let mut record_error = None;
    let mut interrupted = None;
    'targets: for target in targets(
        sim.time(),
        start_steps == 0,
        end,
        &snapshots,
        checkpoint_every,
    ) {
        while sim.time() < target - 1e-12 {
            let sig = signal.load(Ordering::Relaxed);
            if sig != 0 {
                interrupted = Some(sig);
                break 'targets;
            }
            let r = match sim.step_towards(target) {
                Ok(r) => r,
                Err(e) => {
                    result = Err(e);
                    break 'targets;
                }
            };
            if let Err(e) = rec.record(&r) {
                io_error.get_or_insert(e);
            }
            let mcap_on = mcap.as_ref().filter(|_| record_error.is_none());
            let shm_on = shm.as_ref().is_some_and(ShmStream::active);
            if mcap_on.is_some() || shm_on {
                // the cloud message only for the recorder: shm writes it from the arrays
                let cloud = mcap_on.is_some_and(|m| m.wants_particles(r.step));
                let f = Frame::from_step(&sim, &r, cloud, 0);
                if let Some(m) = mcap.as_mut().filter(|_| record_error.is_none())
                    && let Err(e) = m.frame(&f)
                {
                    eprintln!("error recording: {e}; recording stops here");
                    record_error = Some(e);
                }
                if let Some(p) = shm.as_mut() {
                    p.publish(&f, sim.particles());
                }
            }
            let frac = sim.time() / end;
            bar.set_position((frac * 1000.0) as u64);
            let elapsed = start.elapsed().as_secs_f64();
            let sps = (sim.steps() - start_steps) as f64 / elapsed;
            // simulated seconds per wall second: ≥ 1 keeps up with a controller in the loop
            let rt = real_time((sim.time() - start_time) / elapsed);
            bar.set_message(format!(
                "{:.4} s, step {}, dt = {:.2e} s, {} it, {sps:.1} steps/s, {rt}× real time",
                sim.time(),
                r.step,
                r.dt,
                r.solver_iterations
            ));
            if quiet && (frac * 10.0) as u32 > last_decile {
                last_decile = (frac * 10.0) as u32;
                eprintln!(
                    "  t = {:.4} s ({:.0} %), step {}, {sps:.1} steps/s, {rt}× real time",
                    sim.time(),
                    frac * 100.0,
                    r.step
                );
            }
        }
        if snapshots.contains(&target)
            && let Err(e) = rec.snapshot(&sim)
        {
            eprintln!("warning: snapshot at t = {target}: {e}");
        }
        if target < end && checkpoint_every.is_some_and(|s| target == (target / s).round() * s) {
            checkpoint_failed |= !checkpoint(&sim, "periodic");
        }
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    if let Some(sig) = interrupted {
        let name = if sig == signal_hook::consts::SIGINT as usize {
            "SIGINT"
        } else {
            "SIGTERM"
        };
        eprintln!(
            "interrupted by {name} at t = {:.6} s (step {}); finishing the outputs",
            sim.time(),
            sim.steps()
        );
    }
    // the state the run stopped in: its end, the step before a signal, or the last good one
    let why = match (&result, interrupted) {
        (Err(_), _) => "last good state",
        (_, Some(_)) => "interrupted",
        _ => "end",
    };
    checkpoint_failed |= !checkpoint(&sim, why);
    if let Some((path, _)) = &record
        && let Some(m) = mcap.take()
    {
        match m.close() {
            Ok(n) => eprintln!("recorded {n} messages to {}", path.display()),
            Err(e) => eprintln!("error finishing the recording: {e}"),
        }
    }
    // the end of the stream lingers a moment for late consumers (shm::publisher::LINGER):
    // in the background, while the outputs are finished
    let shm_closing = shm.take().map(ShmStream::close_in_background);
    let error = result
        .as_ref()
        .err()
        .map(|e| e.to_string())
        .or(interrupted.map(|s| format!("interrupted by signal {s}")));
    if let Err(e) = &result {
        eprintln!("error: {e}");
        let path = rec.dir().join("last_good_state.png");
        let _ = isph_r::output::draw_snapshot(
            sim.particles(),
            sim.scene(),
            &format!("last good state, t = {:.5} s", sim.time()),
            &path,
        );
        let _ = isph_r::output::write_particles_csv(
            sim.particles(),
            &rec.dir().join("last_good_state.csv"),
        );
        eprintln!(
            "the last good state (t = {:.6} s) is in {}",
            sim.time(),
            rec.dir().join("last_good_state.csv").display()
        );
    }
    if let Some(e) = io_error {
        eprintln!("error writing sensors.csv: {e}");
    }
    match rec.finish(&sim, wall, error) {
        Ok(s) => {
            eprintln!(
                "{} steps to t = {:.4} s in {:.1} s ({:.0} particle-steps/s, {}× real time); solver iterations mean {:.1}, max {}",
                s.steps,
                s.simulated_time,
                s.wall_time,
                s.particle_steps_per_second,
                real_time((s.simulated_time - start_time) / s.wall_time.max(1e-9)),
                s.solver.mean_iterations,
                s.solver.max_iterations
            );
            for ss in &s.sensors {
                if let Some(c) = ss.reference.filter(|c| c.points > 0) {
                    eprintln!(
                        "  {}: max |error| against reference {:.4} {} over {} points",
                        ss.name, c.max_abs_error, ss.unit, c.points
                    );
                }
            }
            eprintln!("wrote {}", dir.display());
        }
        Err(e) => eprintln!("error writing results: {e}"),
    }
    let shm_failed = shm_closing.is_some_and(|c| c.finish().is_err());
    if let Some(sig) = interrupted {
        ExitCode::from(128 + sig as u8)
    } else if result.is_err() || record_error.is_some() || shm_failed || checkpoint_failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn fmu(
    case_path: PathBuf,
    output: PathBuf,
    fmi: &str,
    set: Vec<String>,
    library: Option<PathBuf>,
) -> ExitCode {
    let scene = match case::load(&case_path, &set) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let version = if fmi == "3" {
        isph_r::fmu::FmiVersion::V3
    } else {
        isph_r::fmu::FmiVersion::V2
    };
    let library = match library {
        Some(l) => l,
        None => {
            let exe = std::env::current_exe().unwrap_or_default();
            let lib = exe
                .parent()
                .map(|d| d.join("libisph_r.so"))
                .unwrap_or_default();
            if !lib.is_file() {
                eprintln!(
                    "the FMU library {} was not found next to this executable; build it with \
                     `cargo build --release` (the library is also built as a cdylib) or give \
                     its path with --library",
                    lib.display()
                );
                return ExitCode::from(2);
            }
            lib
        }
    };
    match isph_r::fmu::write_fmu(&scene, version, &library, &output) {
        Ok(guid) => {
            eprintln!(
                "wrote {} (FMI {} co-simulation, case '{}', GUID {guid})",
                output.display(),
                version.as_str(),
                scene.name
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// A real-time factor (simulated seconds per wall second) for the progress line: two
/// decimals from 0.1 up, two significant digits below.
fn real_time(x: f64) -> String {
    if x >= 0.1 {
        format!("{x:.2}")
    } else {
        format!("{x:.1e}")
    }
}
