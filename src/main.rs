//! The `isph-r` command line: run a case, check a case, package a case as an FMU.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use isph_r::Simulation;
use isph_r::case;
use isph_r::output::RunRecorder;
use isph_r::particles::Kind;
use std::path::PathBuf;
use std::process::ExitCode;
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
    },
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
        } => run(case, out, set, quiet),
        Command::Fmu {
            case,
            output,
            fmi,
            set,
            library,
        } => fmu(case, output, &fmi, set, library),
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

fn run(case_path: PathBuf, out: Option<PathBuf>, set: Vec<String>, quiet: bool) -> ExitCode {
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
    for target in snapshots.iter().copied().chain(std::iter::once(end)) {
        result = sim.run_until(target, |sim, r| {
            if let Err(e) = rec.record(r) {
                io_error.get_or_insert(e);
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
        });
        if result.is_err() {
            break;
        }
        if (target < end || snapshots.contains(&end))
            && let Err(e) = rec.snapshot(&sim)
        {
            eprintln!("warning: snapshot at t = {target}: {e}");
        }
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let error = result.as_ref().err().map(|e| e.to_string());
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
    if result.is_err() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
