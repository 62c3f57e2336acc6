//! Bad input across the front ends (issue 9, item 5), through the `isph-r` command line: each
//! is refused with an exit status and a message naming what is wrong and what is allowed,
//! nothing panics and nothing is run or written.
//!
//! Covered elsewhere, not repeated here:
//! * every kind of case problem at the library level (unknown keys, wrong types, ranges, bad
//!   overrides, several problems at once): `tests/case_errors.rs`;
//! * a truncated, damaged, empty or non-MCAP recording given to `inspect` and `replay`
//!   (exit 1, "cut short" / "not an MCAP file", the count of messages before the damage):
//!   `tests/record.rs`, `damaged_recordings_are_refused_with_a_clear_error`;
//! * FMU calls out of order, bad value references, NaN inputs, bad step sizes:
//!   `tests/fmu.rs`;
//! * damaged and cut checkpoints at the library level, and a cut one to `resume`:
//!   `tests/checkpoint_file.rs`;
//! * a piston time-series CSV's row errors at the library level: `tests/wavemaker.rs`;
//! * a piston topic that goes silent in lockstep: the ROS 2 node (branch `ros2`, not on main).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_isph-r");

fn isph(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph_r_bad_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `args`, expects exit `code` and a message holding every phrase; no panic.
fn refused(args: &[&str], code: i32, phrases: &[&str]) -> String {
    let o = isph(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for p in phrases {
        assert!(err.contains(p), "{args:?}: {p:?} not in\n{err}");
    }
    err
}

const GOOD: &str = r#"
name = "bad_input"
[time]
end = 0.05
[particles]
spacing = 0.02
[tank]
kind = "box"
length = 0.6
height = 0.4
[[fluid_block]]
x = [0.0, 0.3]
y = [0.0, 0.2]
"#;

#[test]
fn malformed_cases_exit_2_naming_the_problem() {
    let d = scratch("cases");
    let out = d.join("out");
    let cases = [
        // a syntax error: the key and the line
        (
            "syntax",
            GOOD.replace("end = 0.05", "end = 0.05 0.1"),
            vec!["time.end", "valid TOML", "line 4"],
        ),
        // an unknown key, with the known ones
        (
            "unknown",
            GOOD.replace("spacing = 0.02", "spacing = 0.02\nspacng = 0.01"),
            vec!["particles.spacng", "a known key", "spacing"],
        ),
        // a wrong type
        (
            "type",
            GOOD.replace("length = 0.6", "length = \"long\""),
            vec!["tank.length", "a number"],
        ),
        // several problems at once, all reported
        (
            "several",
            GOOD.replace("spacing = 0.02", "spacing = -0.02")
                .replace("end = 0.05", "end = 0.0"),
            vec!["2 problem(s)", "particles.spacing", "time.end"],
        ),
        // not a case at all
        (
            "binary",
            "\u{0}\u{1}PK\u{3}\u{4}".into(),
            vec!["valid TOML"],
        ),
        ("empty", String::new(), vec!["name", "missing"]),
    ];
    for (name, text, phrases) in cases {
        let f = d.join(format!("{name}.toml"));
        std::fs::write(&f, text).unwrap();
        let f = f.to_str().unwrap();
        for cmd in ["check", "run"] {
            let mut args = vec![cmd, f];
            if cmd == "run" {
                args.extend(["--quiet", "--out", out.to_str().unwrap()]);
            }
            refused(&args, 2, &phrases);
        }
        assert!(!out.exists(), "{name}: a refused case wrote outputs");
    }
    refused(
        &["check", d.join("missing.toml").to_str().unwrap()],
        2,
        &["missing.toml", "a readable case file"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn nan_and_infinite_overrides_exit_2_naming_the_path_and_what_is_allowed() {
    let d = scratch("overrides");
    let out = d.join("out");
    let overrides = [
        ("particles.spacing=nan", "particles.spacing", "finite"),
        ("time.end=inf", "time.end", "finite"),
        ("time.end=-inf", "time.end", "finite"),
        ("fluid.gravity=[0.0, -inf]", "fluid.gravity", "finite"),
        ("fluid.density=nan", "fluid.density", "finite"),
        ("tank.length=+inf", "tank.length", "finite"),
        ("fluid_block.0.x=[0.0, nan]", "fluid_block[0].x", "finite"),
        (
            "sensor.0.position=[inf, 0.1]",
            "sensor[0].position",
            "finite",
        ),
        ("pressure.gamma=nan", "pressure.gamma", "finite"),
        // a literal past f64's range is not a TOML number: refused as a string
        ("time.cfl=1e999", "time.cfl", "a number"),
        // an integer key given a NaN: the type is named
        ("sensor.0.every=nan", "sensor[0].every", "an integer"),
    ];
    for (set, path, allowed) in overrides {
        let err = refused(
            &[
                "run",
                "cases/dam_break_wide.toml",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
                "--set",
                set,
            ],
            2,
            &[path, allowed, "must be"],
        );
        assert!(
            !out.exists(),
            "--set {set}: a refused case wrote outputs ({err})"
        );
        refused(
            &["check", "cases/dam_break_wide.toml", "--set", set],
            2,
            &[path, allowed],
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_piston_csv_with_unsorted_times_exits_2_naming_the_row() {
    let d = scratch("piston");
    let case = Path::new("tests/fuzz_corpus/case/time_series_unsorted.toml");
    let out = d.join("out");
    let err = refused(
        &[
            "run",
            case.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        2,
        &["wave_maker.file", "piston_unsorted.csv", "row 3"],
    );
    assert!(!out.exists(), "{err}");
    // the same case with the sorted file loads
    let o = isph(&["check", "tests/fuzz_corpus/case/time_series_piston.toml"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // and the FMU packager refuses it the same way
    refused(
        &[
            "fmu",
            case.to_str().unwrap(),
            "-o",
            d.join("t.fmu").to_str().unwrap(),
        ],
        2,
        &["row 3"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_checkpoints_and_run_options_are_refused() {
    let d = scratch("resume");
    let out = d.join("out");
    let garbage = d.join("garbage.bin");
    std::fs::write(&garbage, (0..=255u8).cycle().take(5000).collect::<Vec<_>>()).unwrap();
    let mut header_only = b"ISPHRCKP".to_vec();
    header_only.extend(1u32.to_le_bytes());
    header_only.extend(u64::MAX.to_le_bytes());
    let huge = d.join("huge.bin");
    std::fs::write(&huge, &header_only).unwrap();
    let o = out.to_str().unwrap();
    for (file, phrases) in [
        (garbage.to_str().unwrap(), vec!["not an isph-r checkpoint"]),
        ("cases/hydrostatic.toml", vec!["not an isph-r checkpoint"]),
        (huge.to_str().unwrap(), vec!["truncated"]),
        (
            d.join("none.bin").to_str().unwrap(),
            vec!["none.bin", "No such file"],
        ),
    ] {
        let mut phrases = phrases;
        phrases.push("cannot resume from");
        refused(&["resume", file, "--out", o], 2, &phrases);
    }
    assert!(!out.exists(), "a refused checkpoint wrote outputs");
    // numbers on the command line: finite and > 0
    for v in ["nan", "inf", "-1", "0", "x"] {
        let every = format!("--checkpoint-every={v}");
        refused(
            &["run", "cases/hydrostatic.toml", &every],
            2,
            &["--checkpoint-every", "finite number"],
        );
        let until = format!("--until={v}");
        refused(
            &["resume", garbage.to_str().unwrap(), &until],
            2,
            &["--until", "finite number"],
        );
    }
    refused(
        &["replay", "none.mcap", "--rate", "nan"],
        2,
        &["--rate", "≥ 0"],
    );
    // the subscriber waits of `node` and `replay --ros2`: finite and ≥ 0 (refused before any
    // DDS starts, so no namespace is needed)
    for v in ["nan", "inf", "-1", "x"] {
        for flag in ["--wait-timeout", "--wait-settle"] {
            let opt = format!("{flag}={v}");
            refused(
                &["node", "cases/hydrostatic.toml", &opt],
                2,
                &[flag, "finite number of seconds ≥ 0"],
            );
            refused(
                &["replay", "none.mcap", "--ros2", &opt],
                2,
                &[flag, "finite number of seconds ≥ 0"],
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
