//! The hard cases as longer runs (issue 9): the cases of `tests/hard_cases.rs`, each on a
//! ladder of spacings, so that a reader sees whether the volume and energy criteria that the
//! coarse tests fail converge with resolution, and what the finer runs cost.
//!
//! `cargo bench --bench hard_cases [-- --cases KEY,… --refine F,… --out FILE]` runs each case
//! (keys: hydrostatic, dam_break, overhang, fast_piston, sloshing; default all) at the test's
//! spacing divided by each factor F (default 1,2) on the default rayon pool, under the same
//! monitor as the tests, and writes a markdown table to `benches/results/hard_cases.md` (or
//! `--out`). `--set KEY=VALUE` (repeatable) overrides a case key after the suite's own
//! overrides, as `isph-r run --set` does; `--unset KEY` drops the suite's override of KEY (e.g.
//! `--unset effects.collision` runs the dam break without the collision model). Under
//! `cargo test --all-targets` (no `--bench`) it smoke-runs the dam break at a/10 for a few
//! hundredths of a second and writes nothing.

mod common;
#[path = "../tests/common/hard_case_suite.rs"]
mod suite;

use std::fmt::Write as _;
use std::time::Instant;

/// The comma-separated list after `flag`, if the flag is given.
fn list(args: &[String], flag: &str) -> Option<Vec<String>> {
    if !args.iter().any(|a| a == flag) {
        return None;
    }
    let v = common::flag_value(args, flag)
        .unwrap_or_else(|| panic!("{flag} takes a comma-separated list"));
    Some(v.split(',').map(|s| s.trim().to_string()).collect())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let bench = args.iter().any(|a| a == "--bench");
    let all = suite::all();
    let keys: Vec<&str> = all.iter().map(|c| c.key).collect();
    let cases: Vec<suite::HardCase> = match list(&args, "--cases") {
        Some(want) => {
            for w in &want {
                assert!(
                    keys.contains(&w.as_str()),
                    "--cases: no hard case {w:?}; the cases are {}",
                    keys.join(", ")
                );
            }
            all.into_iter()
                .filter(|c| want.iter().any(|w| w == c.key))
                .collect()
        }
        None => all,
    };
    let refine: Vec<f64> = list(&args, "--refine")
        .unwrap_or_else(|| vec!["1".into(), "2".into()])
        .iter()
        .map(|v| match v.parse::<f64>() {
            Ok(f) if f.is_finite() && f >= 1.0 => f,
            _ => panic!("--refine takes factors of at least 1 (the test's spacing divided by each), not {v:?}"),
        })
        .collect();
    let extra = common::flag_values(&args, "--set");
    let unset = common::flag_values(&args, "--unset");
    let key_of = |s: &str| s.split('=').next().unwrap_or_default().trim().to_string();
    for u in &unset {
        assert!(
            cases.iter().any(|c| c.sets.iter().any(|s| key_of(s) == *u)),
            "--unset {u}: none of the chosen cases overrides it; their overrides are {:?}",
            cases
                .iter()
                .flat_map(|c| c.sets.iter().map(|s| key_of(s)))
                .collect::<Vec<_>>()
        );
    }
    // what the table's heading says of the overrides changed
    let variant = {
        let mut v: Vec<String> = unset
            .iter()
            .map(|u| format!("without the suite's `{u}`"))
            .collect();
        v.extend(extra.iter().map(|e| format!("`--set {e}`")));
        if v.is_empty() {
            String::new()
        } else {
            format!(" ({})", v.join(", "))
        }
    };
    let cases: Vec<suite::HardCase> = cases
        .into_iter()
        .map(|mut c| {
            c.sets.retain(|s| !unset.contains(&key_of(s)));
            c.sets.extend(extra.iter().cloned());
            c
        })
        .collect();
    let out = common::flag_value(&args, "--out").map_or("benches/results/hard_cases.md", |v| v);
    let (cases, refine) = if bench {
        (cases, refine)
    } else {
        println!("smoke run (cargo bench --bench hard_cases measures)");
        let mut c = suite::dam_break();
        c.t_end = 0.02;
        c.spacing *= 2.0;
        (vec![c], vec![1.0])
    };
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();

    let mut table = String::new();
    let _ = writeln!(
        table,
        "| case | Δx, mm | particles (fluid) | steps | simulated, s | wall, s | particle-steps/s | largest area change | largest energy excess, of ρgΣVy | work in, J/m | shifting's ΔPE, J/m | most solver iterations | tied pairs, most in a step / particle-steps | criteria (area ≤ 1 %, excess ≤ 1e-3) |"
    );
    let _ = writeln!(
        table,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in &cases {
        for &f in &refine {
            let dx = c.spacing / f;
            eprintln!("{} at Δx = {:.3} mm, to {} s", c.label, 1e3 * dx, c.t_end);
            let t0 = Instant::now();
            let mut next = 0.1;
            let o = c.run(dx, |s| {
                if s.time() >= next * c.t_end {
                    next += 0.1;
                    eprintln!(
                        "  t = {:.3} s, {:.0} s",
                        s.time(),
                        t0.elapsed().as_secs_f64()
                    );
                }
            });
            let wall = t0.elapsed().as_secs_f64();
            let m = &o.monitor;
            let change = if m.worst_area_change == 0.0 {
                "0.000 %".to_string()
            } else {
                format!(
                    "{:.3} % {} (t = {:.2} s)",
                    100.0 * m.worst_area_change,
                    if m.worst_ratio < 1.0 {
                        "expanded"
                    } else {
                        "compressed"
                    },
                    m.worst_area_change_at.0
                )
            };
            let verdict = match &o.failure {
                Some(e) => format!("stopped: {e}"),
                None => match (o.keeps_area(), o.keeps_energy()) {
                    (true, true) => "both met".to_string(),
                    (false, true) => "area fails".to_string(),
                    (true, false) => "energy fails".to_string(),
                    (false, false) => "both fail".to_string(),
                },
            };
            // shifting is where the energy ledger puts most of the excess (docs/hard_cases.md)
            let lift = o
                .ledger
                .iter()
                .find(|(name, _)| name.starts_with("particle shifting"))
                .map_or("—".to_string(), |(_, [_, pe])| format!("{pe:+.3}"));
            let row = format!(
                "| {} | {:.3} | {} ({}) | {} | {:.3} | {:.1} | {:.0} | {change} | {:.2e} (t = {:.2} s) | {:.3} | {lift} | {} | {} / {} | {verdict} |",
                c.key,
                1e3 * dx,
                o.particles,
                o.fluid,
                m.steps,
                m.time,
                wall,
                o.particles as f64 * m.steps as f64 / wall,
                m.max_excess / o.scale,
                m.max_excess_at,
                m.work,
                m.max_iterations,
                m.max_tied,
                m.tied_particle_steps,
            );
            eprintln!("{row}");
            let _ = writeln!(table, "{row}");
        }
    }
    let text = format!(
        "# The hard cases on a ladder of spacings\n\n\
         `cargo bench --bench hard_cases` ({} rayon threads; load average at the start: {}). \
         Each case as in `tests/hard_cases.rs`{}, at the test's spacing divided by {}; \
         the area is the closed Voronoi cells' (Σ V / Σ A), the excess E − E₀ − W as a \
         fraction of the water's potential energy above the bed at the start.\n\n{table}",
        rayon::current_num_threads(),
        variant,
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" "),
        refine
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    );
    println!("{text}");
    if bench {
        std::fs::write(out, &text).unwrap_or_else(|e| panic!("{out}: {e}"));
        eprintln!("wrote {out}");
    }
}
