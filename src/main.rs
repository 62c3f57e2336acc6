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
use isph_r::shm::{ServiceNames, ShmArgs, ShmPublisher};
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
        ),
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

/// SIGINT and SIGTERM set this to the signal's number; the run loop stops at the next step.
fn stop_on_signals() -> Arc<AtomicUsize> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let flag = Arc::new(AtomicUsize::new(0));
    let armed = Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // the first signal arms this, and a second one then ends the process at once
        let _ = signal_hook::flag::register_conditional_default(sig, Arc::clone(&armed));
        let _ = signal_hook::flag::register(sig, Arc::clone(&armed));
        let _ = signal_hook::flag::register_usize(sig, Arc::clone(&flag), sig as usize);
    }
    flag
}

fn run(
    case_path: PathBuf,
    out: Option<PathBuf>,
    set: Vec<String>,
    quiet: bool,
    record: Option<(PathBuf, RecordOptions)>,
    shm: ShmArgs,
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
    let end = scene.time.end;
    let mut snapshots: Vec<f64> = scene.output.snapshots.clone();
    snapshots.sort_by(f64::total_cmp);
    let mut sim = Simulation::new(scene);
    let ps = sim.particles();
    eprintln!(
        "{}: {} fluid + {} wall + {} dummy particles, Δx = {} m, to t = {end} s → {}",
        sim.scene().name,
        ps.count(Kind::Fluid),
        ps.count(Kind::Wall),
        ps.count(Kind::Dummy),
        ps.dx,
        dir.display()
    );
    let mut rec = match RunRecorder::create(&dir, &sim) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cannot write to {}: {e}", dir.display());
            return ExitCode::from(1);
        }
    };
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
            match ShmPublisher::create(names, sim.scene(), *opts, sim.particles().len()) {
                Ok(p) => {
                    eprintln!(
                        "publishing on shared memory: {0}particles, {0}sensors, {0}events",
                        names.prefix()
                    );
                    Some(p)
                }
                Err(e) => {
                    eprintln!("cannot publish on shared memory: {e}");
                    return ExitCode::from(1);
                }
            }
        }
        None => None,
    };
    let mut shm_error = None;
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
    'targets: for target in snapshots.iter().copied().chain(std::iter::once(end)) {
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
            let shm_on = shm.is_some() && shm_error.is_none();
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
                if let Some(p) = shm.as_mut().filter(|_| shm_on)
                    && let Err(e) = p.publish(&f, Some(sim.particles()))
                {
                    eprintln!("error publishing on shared memory: {e}; publishing stops here");
                    shm_error = Some(e);
                }
            }
            let frac = sim.time() / end;
            bar.set_position((frac * 1000.0) as u64);
            let sps = sim.steps() as f64 / start.elapsed().as_secs_f64();
            bar.set_message(format!(
                "{:.4} s, step {}, dt = {:.2e} s, {} it, {sps:.1} steps/s",
                sim.time(),
                r.step,
                r.dt,
                r.solver_iterations
            ));
            if quiet && (frac * 10.0) as u32 > last_decile {
                last_decile = (frac * 10.0) as u32;
                eprintln!(
                    "  t = {:.4} s ({:.0} %), step {}, {sps:.1} steps/s",
                    sim.time(),
                    frac * 100.0,
                    r.step
                );
            }
        }
        if (target < end || snapshots.contains(&end))
            && let Err(e) = rec.snapshot(&sim)
        {
            eprintln!("warning: snapshot at t = {target}: {e}");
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
    let shm_closing = shm.take().map(|p| {
        let names = p.names().clone();
        (names, std::thread::spawn(move || p.close()))
    });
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
                "{} steps to t = {:.4} s in {:.1} s ({:.0} particle-steps/s); solver iterations mean {:.1}, max {}",
                s.steps,
                s.simulated_time,
                s.wall_time,
                s.particle_steps_per_second,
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
    if let Some((names, closing)) = shm_closing {
        match closing
            .join()
            .expect("the shared-memory publisher panicked")
        {
            Ok(s) => eprintln!(
                "published {} clouds and {} sensor samples on {}particles ({:.1} µs per frame)",
                s.clouds,
                s.sensor_samples,
                names.prefix(),
                s.busy.as_secs_f64() * 1e6 / s.frames.max(1) as f64
            ),
            Err(e) => {
                eprintln!("error ending the shared-memory stream: {e}");
                shm_error.get_or_insert(e);
            }
        }
    }
    if let Some(sig) = interrupted {
        ExitCode::from(128 + sig as u8)
    } else if result.is_err() || record_error.is_some() || shm_error.is_some() {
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
