//! A local consumer of the shared-memory path: prints one line per particle cloud (step,
//! time, particle count, pressure range, publish → receive latency) and the sensor readings,
//! reading everything in place from shared memory.
//!
//! ```text
//! cargo run --release --example shm_consumer -- --prefix isph/
//! isph-r run cases/dam_break_square.toml --shm        # in another terminal, before or after
//! ```
//!
//! It may start before the solver: it then creates the services with the solver's default
//! settings (pass `--buffer` when the solver was given `--shm-buffer`). It stops when the
//! solver says the stream ended, after `--frames` clouds, or after `--idle` seconds without a
//! frame.

use clap::Parser;
use isph_r::shm::{Consumer, ServiceNames, ShmOptions, Wake, wall_ns};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
struct Args {
    /// Prefix of the service names (the solver's --shm-prefix).
    #[arg(long, default_value = isph_r::shm::DEFAULT_PREFIX)]
    prefix: String,
    /// The solver's --shm-buffer (only matters when this consumer starts first).
    #[arg(long, default_value_t = ShmOptions::default().buffer)]
    buffer: usize,
    /// Stop after this many clouds.
    #[arg(long)]
    frames: Option<u64>,
    /// Stop after this many seconds without a frame.
    #[arg(long, default_value_t = 30.0)]
    idle: f64,
}

fn main() -> ExitCode {
    let a = Args::parse();
    match consume(&a) {
        Ok(n) => {
            eprintln!("received {n} clouds");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn consume(a: &Args) -> Result<u64, Box<dyn std::error::Error>> {
    let names = ServiceNames::new(&a.prefix)?;
    let opts = ShmOptions {
        buffer: a.buffer,
        ..ShmOptions::default()
    };
    let c = Consumer::connect(&names, &opts)?;
    eprintln!("listening on {}particles", names.prefix());
    let mut clouds = 0u64;
    let mut last_step = None;
    let mut last_frame = Instant::now();
    loop {
        let wake = c.wait(Duration::from_millis(200))?;
        while let Some(cloud) = c.next_cloud()? {
            let h = *cloud.header();
            let latency_us = wall_ns().saturating_sub(h.publish_wall_ns) as f64 * 1e-3;
            let p = cloud.pressure()?;
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, u), &v| {
                    (l.min(v), u.max(v))
                });
            if let Some(prev) = last_step
                && h.step > prev + 1
            {
                println!(
                    "  (lost {} clouds: this consumer was slow)",
                    h.step - prev - 1
                );
            }
            println!(
                "step {:>6}  t = {:.5} s  {} particles  p in [{lo:.1}, {hi:.1}] Pa  latency {latency_us:.0} µs",
                h.step, h.time, h.particle_count
            );
            last_step = Some(h.step);
            last_frame = Instant::now();
            clouds += 1;
            if a.frames.is_some_and(|n| clouds >= n) {
                return Ok(clouds);
            }
        }
        while let Some(s) = c.next_sensors()? {
            let readings: Vec<String> = s
                .names
                .iter()
                .zip(&s.values)
                .filter(|(_, v)| !v.is_nan())
                .map(|((n, u), v)| format!("{n} = {v:.4} {u}"))
                .collect();
            println!(
                "  sensors at step {}: {}",
                s.header.step,
                readings.join(", ")
            );
        }
        if wake == Wake::End {
            eprintln!("the solver ended the stream");
            return Ok(clouds);
        }
        if last_frame.elapsed().as_secs_f64() > a.idle {
            eprintln!("no frame for {} s; stopping", a.idle);
            return Ok(clouds);
        }
    }
}
