//! Per-stage profile of the step and its scaling with the particle count (issue 8, part 3).
//!
//! `cargo bench --bench step [-- --sizes 5000,10000,... --work PARTICLE_STEPS --set KEY=VALUE
//! ... --out FILE]` builds the
//! solitary flume (`cases/solitary_flume.toml`: a moving piston, shifting, a gauge) at spacings
//! chosen for about 5k, 10k, 20k, 50k, 100k and 200k particles, warms each up for a few steps,
//! then times about `--work` (default 2·10⁶) particle-steps on one and on two rayon threads
//! (a local `ThreadPool` per count, the whole run inside its `install`). It prints markdown
//! tables — the scaling ladder, the 1-thread/2-thread ratio, the share of each stage and an
//! estimate of the non-solver stages' memory traffic against the machine's ≈ 36 GB/s — and
//! writes them to `benches/results/step.md` (or `--out`). `--set` overrides a case key, as
//! `isph-r run --set` does (e.g. `solver.preconditioner="block_ilu0"`). Under `cargo test --all-targets` (no `--bench`)
//! it smoke-runs two steps of the smallest scene and writes nothing.
//!
//! The traffic model counts what the non-solver stages must stream at least once per step,
//! assuming every gather from a neighbour hits cache (the particles of neighbouring cells are
//! close in memory while the order stays near the initial lattice): the neighbour lists
//! written once and read by each neighbour loop (`NBR_PASSES`, counted in the stages of this
//! scene: search (write), density ratio, free surface, interior flags, predicted density,
//! assembly, smoothing, corrector, shifting, wall clamp), the matrix written (12 B per entry,
//! column and value) and per-particle columns (`COLUMN_BYTES` per particle, the SoA arrays
//! read or written by the stages, about 20 f64/[f64; 2] columns). It is a lower bound on the
//! bytes: the time it implies at 36 GB/s is the bandwidth floor the "within 3×"
//! target refers to.

mod common;

use isph_r::Simulation;
use isph_r::case;
use std::fmt::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

const NBR_PASSES: f64 = 10.0;
const COLUMN_BYTES: f64 = 320.0;
const BANDWIDTH: f64 = 36e9;
/// Particles of the flume as shipped (spacing 0.0125 m).
const BASE_N: f64 = 10_800.0;
const BASE_SPACING: f64 = 0.0125;
const WARM_STEPS: usize = 5;

/// Time the calling thread has been on a CPU, ns (Linux `/proc/thread-self/schedstat`).
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

struct Run {
    particles: usize,
    /// CPU time of the pool's thread over the timed steps (one-thread runs: all the work runs
    /// there, so unlike the wall time it does not count the time other processes held the
    /// core; the number to compare across runs on a loaded machine).
    cpu: Option<Duration>,
    fluid: usize,
    steps: usize,
    threads: usize,
    wall: Duration,
    stages: Vec<(String, Duration)>,
    iterations: usize,
    pairs: usize,
    nnz: usize,
}

impl Run {
    fn us_per_step(&self) -> f64 {
        self.wall.as_secs_f64() * 1e6 / self.steps as f64
    }
    fn solver(&self) -> Duration {
        common::solve_time(&self.stages)
    }
    fn non_solver_us(&self) -> f64 {
        (self.wall.saturating_sub(self.solver())).as_secs_f64() * 1e6 / self.steps as f64
    }
    /// Bytes the non-solver stages stream per step at least (see the module comment).
    fn bytes(&self) -> f64 {
        NBR_PASSES * 4.0 * self.pairs as f64
            + 12.0 * self.nnz as f64
            + COLUMN_BYTES * self.particles as f64
    }
}

/// The flume at the spacing that gives about `target` particles (walls grow as 1/Δx, water as
/// 1/Δx², so a few fixed-point steps on the built layout).
fn scene(target: usize, sets: &[String]) -> case::Scene {
    let at = |s: f64| {
        let mut all = vec![format!("particles.spacing={s:.6e}")];
        all.extend_from_slice(sets);
        case::load(Path::new("cases/solitary_flume.toml"), &all).unwrap()
    };
    let mut s = BASE_SPACING * (BASE_N / target as f64).sqrt();
    for _ in 0..4 {
        let n = isph_r::geometry::build(&at(s)).len();
        s *= (n as f64 / target as f64).sqrt();
    }
    at(s)
}

fn measure(scene: &case::Scene, threads: usize, work: f64, smoke: bool) -> Run {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(scene.clone());
        let n = sim.particles().len();
        let (warm, steps) = if smoke {
            (1, 1)
        } else {
            (
                WARM_STEPS,
                ((work / n as f64).round() as usize).clamp(5, 400),
            )
        };
        for _ in 0..warm {
            sim.step_towards(f64::INFINITY).unwrap();
        }
        let before = sim.stage_timings();
        let mut iterations = 0;
        let cpu0 = thread_cpu_ns();
        let start = Instant::now();
        for _ in 0..steps {
            iterations += sim.step_towards(f64::INFINITY).unwrap().solver_iterations;
        }
        let wall = start.elapsed();
        let cpu = (threads == 1)
            .then(|| Some(Duration::from_nanos(thread_cpu_ns()? - cpu0?)))
            .flatten();
        let stages = sim
            .stage_timings()
            .into_iter()
            .zip(before)
            .map(|((name, t1), (_, t0))| (name, t1 - t0))
            .collect();
        let ws = sim.workspace();
        Run {
            particles: n,
            cpu,
            fluid: sim.particles().count(isph_r::particles::Kind::Fluid),
            steps,
            threads,
            wall,
            stages,
            iterations,
            pairs: ws.nbr.pairs(),
            nnz: ws.matrix.nnz(),
        }
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let bench = args.iter().any(|a| a == "--bench");
    let value = |flag: &str| common::flag_value(&args, flag);
    let sizes: Vec<usize> = match value("--sizes") {
        Some(s) => s.split(',').map(|v| v.parse().unwrap()).collect(),
        None if bench => vec![5_000, 10_000, 20_000, 50_000, 100_000, 200_000],
        None => vec![5_000],
    };
    let work: f64 = value("--work").map_or(2e6, |v| v.parse().unwrap());
    let sets = common::flag_values(&args, "--set");
    let out = value("--out").map_or("benches/results/step.md", |v| v.as_str());
    let smoke = !bench;
    if smoke {
        println!("smoke run (cargo bench --bench step measures)");
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let mut runs: Vec<(Run, Run)> = Vec::new();
    for &target in &sizes {
        let sc = scene(target, &sets);
        let one = measure(&sc, 1, work, smoke);
        eprintln!(
            "{} particles, 1 thread: {:.0} µs/step ({:.0} µs CPU)",
            one.particles,
            one.us_per_step(),
            one.cpu
                .map_or(f64::NAN, |c| c.as_secs_f64() * 1e6 / one.steps as f64)
        );
        let two = measure(&sc, 2, work, smoke);
        eprintln!(
            "{} particles, 2 threads: {:.0} µs/step",
            two.particles,
            two.us_per_step()
        );
        runs.push((one, two));
    }
    let load_after = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Step profile (`cargo bench --bench step`)\n\n\
         Solitary flume (`cases/solitary_flume.toml`, spacing scaled{}), {WARM_STEPS} warm-up steps, \
         then about {work:.0} particle-steps timed per row (at least 5 steps). Load average \
         (1, 5, 15 min) before: {}; after: {}.\n",
        sets.iter().map(|s| format!(", `{s}`")).collect::<String>(),
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" "),
        load_after
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" "),
    );
    let _ = writeln!(
        md,
        "| particles (fluid) | steps | µs/step 1 thread (CPU) | µs/step 2 threads | 1t/2t | ns/particle-step 2t | solver iterations/step | non-solver µs/step 1t / 2t | non-solver ns/particle-step 2t | non-solver bytes/step (model) | at 36 GB/s µs | non-solver / bandwidth floor 2t |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (a, b) in &runs {
        let floor = b.bytes() / BANDWIDTH * 1e6;
        let _ = writeln!(
            md,
            "| {} ({}) | {} / {} | {:.0} ({}) | {:.0} | {:.2} | {:.0} | {:.1} | {:.0} / {:.0} | {:.0} | {:.2e} | {:.0} | {:.1}× |",
            a.particles,
            a.fluid,
            a.steps,
            b.steps,
            a.us_per_step(),
            a.cpu.map_or("–".into(), |c| format!(
                "{:.0}",
                c.as_secs_f64() * 1e6 / a.steps as f64
            )),
            b.us_per_step(),
            a.us_per_step() / b.us_per_step(),
            b.us_per_step() * 1e3 / b.particles as f64,
            b.iterations as f64 / b.steps as f64,
            a.non_solver_us(),
            b.non_solver_us(),
            b.non_solver_us() * 1e3 / b.particles as f64,
            b.bytes(),
            floor,
            b.non_solver_us() / floor,
        );
    }
    for (label, pick) in [("1 thread", 0), ("2 threads", 1)] {
        let _ = writeln!(
            md,
            "\n**Share of the step per stage, {label}** (ns per particle-step in brackets)\n"
        );
        let mut head = "| stage |".to_string();
        let mut rule = "|---|".to_string();
        for (a, _) in &runs {
            let _ = write!(head, " {} |", a.particles);
            rule.push_str("---|");
        }
        let _ = writeln!(md, "{head}\n{rule}");
        let names: Vec<String> = runs[0].0.stages.iter().map(|(n, _)| n.clone()).collect();
        for (k, name) in names.iter().enumerate() {
            let mut line = format!("| {name} |");
            for pair in &runs {
                let r = if pick == 0 { &pair.0 } else { &pair.1 };
                let t = r.stages[k].1.as_secs_f64();
                let _ = write!(
                    line,
                    " {:.1} % ({:.0}) |",
                    100.0 * t / r.wall.as_secs_f64(),
                    t * 1e9 / (r.steps * r.particles) as f64
                );
            }
            let _ = writeln!(md, "{line}");
        }
        let mut line = "| outside the stages (time step, state copy, report) |".to_string();
        for pair in &runs {
            let r = if pick == 0 { &pair.0 } else { &pair.1 };
            let staged: Duration = r.stages.iter().map(|(_, d)| *d).sum();
            let t = r.wall.saturating_sub(staged).as_secs_f64();
            let _ = write!(
                line,
                " {:.1} % ({:.0}) |",
                100.0 * t / r.wall.as_secs_f64(),
                t * 1e9 / (r.steps * r.particles) as f64
            );
        }
        let _ = writeln!(md, "{line}");
    }
    println!("{md}");
    if bench {
        if let Some(dir) = Path::new(out).parent() {
            std::fs::create_dir_all(dir).unwrap();
        }
        std::fs::write(out, &md).unwrap();
        println!("wrote {out}");
    }
    // keep the thread count in the output honest
    debug_assert!(runs.iter().all(|(a, b)| a.threads == 1 && b.threads == 2));
}
