//! Case files: every bad case gives a problem at the right path, every shipped case loads.

use isph_r::case::{
    AppliedPreconditioner, CaseError, FreeSurfaceMethod, LinearSolverChoice, Preconditioner, Scene,
    SensorKind, defaults, from_str, load, resolved_toml,
};
use std::path::Path;

/// The smallest valid case: everything else defaulted.
const MINIMAL: &str = r#"
name = "minimal"

[time]
end = 0.5

[particles]
spacing = 0.01

[tank]
kind = "box"
length = 1.0
height = 0.5

[[fluid_block]]
x = [0.0, 0.4]
y = [0.0, 0.2]
"#;

fn ok(text: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    from_str(text, Path::new("cases"), &overrides).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str, overrides: &[&str]) -> CaseError {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match from_str(text, Path::new("cases"), &overrides) {
        Ok(_) => panic!("the case validated, but should not have:\n{text}\n{overrides:?}"),
        Err(e) => e,
    }
}

/// Asserts a problem at exactly `path` whose text contains every phrase; returns its line.
fn assert_problem(e: &CaseError, path: &str, phrases: &[&str]) -> String {
    let p = e
        .get(path)
        .unwrap_or_else(|| panic!("no problem at `{path}` in:\n{e}"));
    let line = p.to_string();
    for phrase in phrases {
        assert!(line.contains(phrase), "`{phrase}` not in `{line}`");
    }
    line
}

fn square() -> String {
    std::fs::read_to_string("cases/dam_break_square.toml").unwrap()
}

// ---------------------------------------------------------------------------------------------
// Bad cases.

#[test]
fn unknown_field_names_the_field_and_the_known_ones() {
    let e = err(&MINIMAL.replace("spacing = 0.01", "spacingg = 0.01"), &[]);
    assert_eq!(e.problems.len(), 1, "{e}");
    let p = &e.problems[0];
    assert_eq!(p.path, "particles.spacingg");
    assert_eq!(p.value, "0.01");
    assert!(p.allowed.contains("unknown field"), "{p}");
    for known in ["`spacing`", "`h_over_dx`", "`kernel`", "`boundary_layers`"] {
        assert!(p.allowed.contains(known), "{known} not listed in {p}");
    }
}

#[test]
fn unknown_field_in_a_sensor_names_its_index() {
    let text = square().replace("wall_x = 0.0", "wall_x = 0.0\nwal_x = 1.0");
    let e = err(&text, &[]);
    assert_problem(&e, "sensor[1].wal_x", &["unknown field", "`wall_x`"]);
}

#[test]
fn wrong_type_in_a_sensor_names_the_key() {
    let text = square().replace("wall_x = 0.0", "wall_x = 0.0\nevery = 1.5");
    let e = err(&text, &[]);
    assert_problem(&e, "sensor[1].every", &["1.5", "integer"]);
}

#[test]
fn wrong_type_in_a_fluid_block_names_its_index() {
    let e = err(
        &MINIMAL.replace("y = [0.0, 0.2]", "y = [0.0, \"top\"]"),
        &[],
    );
    assert_problem(&e, "fluid_block[0].y", &["a number", "\"top\""]);
}

#[test]
fn missing_required_key_is_a_problem() {
    let e = err(&MINIMAL.replace("end = 0.5", ""), &[]);
    assert_problem(&e, "time.end", &["(missing)", "required"]);
}

#[test]
fn unknown_tank_kind_lists_the_kinds() {
    let e = err(&MINIMAL.replace("\"box\"", "\"cylinder\""), &[]);
    assert_problem(&e, "tank.kind", &["\"cylinder\"", "`box`"]);
}

#[test]
fn toml_syntax_error_is_a_problem_at_its_key() {
    let e = err(&MINIMAL.replace("end = 0.5", "end = 0.5 s"), &[]);
    assert_problem(&e, "time.end", &["valid TOML", "line 5"]);
}

#[test]
fn negative_density() {
    let text = format!("{MINIMAL}\n[fluid]\ndensity = -1000.0\n");
    let e = err(&text, &[]);
    assert_eq!(e.problems.len(), 1, "{e}");
    assert_eq!(
        assert_problem(&e, "fluid.density", &[]),
        "fluid.density = -1000.0: must be a finite number > 0"
    );
}

#[test]
fn zero_spacing() {
    let e = err(&MINIMAL.replace("spacing = 0.01", "spacing = 0.0"), &[]);
    // Only the spacing itself: the geometry checks that need a valid spacing stay quiet.
    assert_eq!(e.problems.len(), 1, "{e}");
    assert_problem(&e, "particles.spacing", &["0.0", "> 0"]);
}

#[test]
fn negative_spacing_display() {
    let e = err(&MINIMAL.replace("spacing = 0.01", "spacing = -0.01"), &[]);
    let text = e.to_string();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("case <text>: 1 problem(s)"));
    assert_eq!(
        lines.next().map(str::trim),
        Some("particles.spacing = -0.01: must be a finite number > 0")
    );
}

#[test]
fn body_outside_the_tank() {
    let e = err(&MINIMAL.replace("x = [0.0, 0.4]", "x = [0.7, 1.2]"), &[]);
    assert_problem(
        &e,
        "fluid_block[0]",
        &["outside the tank", "[0, 1] x [0, 0.5]"],
    );
}

#[test]
fn empty_or_inverted_block() {
    let e = err(&MINIMAL.replace("x = [0.0, 0.4]", "x = [0.4, 0.0]"), &[]);
    assert_problem(&e, "fluid_block[0].x", &["x0 < x1"]);
    let e = err(&MINIMAL.replace("x = [0.0, 0.4]", "x = [0.4]"), &[]);
    assert_problem(&e, "fluid_block[0].x", &["two finite numbers"]);
}

#[test]
fn spacing_too_coarse_for_a_block() {
    // 0.2 m of water at 0.06 m is 3.3 spacings; the tank is 16.7 x 8.3 spacings: fine.
    let e = err(&MINIMAL.replace("spacing = 0.01", "spacing = 0.06"), &[]);
    assert_eq!(e.problems.len(), 1, "{e}");
    assert_problem(
        &e,
        "particles.spacing",
        &["fluid_block[0]", "too coarse", "6.7 x 3.3 spacings"],
    );
}

#[test]
fn spacing_too_coarse_for_the_tank() {
    // The block is 0.6 x 0.3 m: 4.3 spacings high at 0.07 m; the tank is 0.5 m = 7.1 spacings.
    let text = std::fs::read_to_string("cases/hydrostatic.toml").unwrap();
    let e = err(&text, &["particles.spacing=0.07"]);
    assert_eq!(e.problems.len(), 1, "{e}");
    assert_problem(
        &e,
        "particles.spacing",
        &["the tank", "too coarse", "7.1 spacings"],
    );
}

#[test]
fn spacing_too_fine() {
    let e = err(MINIMAL, &["particles.spacing=1e-4"]);
    assert_problem(&e, "particles.spacing", &["too fine", "particles"]);
}

#[test]
fn no_fluid() {
    let text = MINIMAL.replace("[[fluid_block]]\nx = [0.0, 0.4]\ny = [0.0, 0.2]\n", "");
    assert!(!text.contains("fluid_block"));
    let e = err(&text, &[]);
    assert_problem(&e, "fluid_block", &["no fluid"]);
    // An empty array from an override is no fluid too.
    let e = err(MINIMAL, &["fluid_block=[]"]);
    assert_problem(&e, "fluid_block", &["no fluid"]);
}

#[test]
fn nan_from_an_override() {
    let e = err(MINIMAL, &["particles.spacing=nan"]);
    assert_problem(&e, "particles.spacing", &["NaN", "finite"]);
    let e = err(MINIMAL, &["fluid.gravity=[0.0, -inf]"]);
    assert_problem(&e, "fluid.gravity", &["inf", "finite"]);
}

#[test]
fn several_problems_at_once() {
    let text = format!("{MINIMAL}\n[fluid]\ndensity = -1.0\n")
        .replace("end = 0.5", "end = 0.5\ncfl = 0.0");
    let e = err(
        &text,
        &[
            "pressure.gamma=1.0",
            "sensor=[{name = \"a b\", kind = \"surge_front\"}]",
        ],
    );
    assert_problem(&e, "fluid.density", &["> 0"]);
    assert_problem(&e, "time.cfl", &["(0, 1]"]);
    assert_problem(&e, "pressure.gamma", &["[0, 1)"]);
    assert_problem(&e, "sensor[0].name", &["[A-Za-z0-9_]+"]);
    assert_eq!(e.problems.len(), 4, "{e}");
    assert!(
        e.to_string().starts_with("case <text>: 4 problem(s)\n"),
        "{e}"
    );
}

#[test]
fn bad_override_paths() {
    let e = err(&square(), &["sensor.5.every=2"]);
    assert_problem(
        &e,
        "--set sensor.5.every",
        &["out of range", "2 element(s)"],
    );
    let e = err(&square(), &["particles.spacing.fine=1"]);
    assert_problem(&e, "--set particles.spacing.fine", &["not a table"]);
    let e = err(&square(), &["time.0=1"]);
    assert_problem(&e, "--set time.0", &["not an array"]);
    let e = err(&square(), &["particles.spacing"]);
    assert_problem(&e, "--set particles.spacing", &["path=value"]);
}

#[test]
fn sensor_problems() {
    let e = err(
        &square(),
        &[
            "sensor.1.name=\"front\"",
            "sensor.0.origin_x=0.5",
            "sensor.0.every=0",
            "output.snapshots=[0.1, 0.3]",
        ],
    );
    assert_problem(&e, "sensor[1].name", &["unique", "sensor[0]"]);
    assert_problem(&e, "sensor[0].origin_x", &["within the tank"]);
    assert_problem(&e, "sensor[0].every", &[">= 1"]);
    assert_problem(
        &e,
        "output.snapshots[1]",
        &["[0, time.end = 0.2]", "--set 'output.snapshots=[]'"],
    );
    assert_eq!(e.problems.len(), 4, "{e}");

    let wide = std::fs::read_to_string("cases/dam_break_wide.toml").unwrap();
    let e = err(&wide, &["sensor.0.position=[3.23, 0.16]"]);
    assert_problem(&e, "sensor[0].position", &["inside the tank"]);
}

#[test]
fn reference_problems() {
    let e = err(
        &square(),
        &[
            "sensor.0.reference.value_column=\"X\"",
            "sensor.1.reference.file=\"../tests/data/nope.csv\"",
            "sensor.0.reference.value_scale=0",
        ],
    );
    assert_problem(&e, "sensor[0].reference.value_column", &["T, Z"]);
    assert_problem(&e, "sensor[1].reference.file", &["not found"]);
    assert_problem(&e, "sensor[0].reference.value_scale", &["!= 0"]);
}

#[test]
fn method_specific_keys_are_denied() {
    let e = err(MINIMAL, &["solver.method=lu", "solver.tolerance=1e-6"]);
    assert_problem(&e, "solver.tolerance", &["absent", "bicgstab"]);
    // blocks belong to block ILU(0) (and auto, which uses it for small systems) only, and are
    // counted from 2
    let e = err(
        MINIMAL,
        &["solver.preconditioner=\"ilu0\"", "solver.blocks=4"],
    );
    assert_problem(&e, "solver.blocks", &["absent", "block_ilu0"]);
    let e = err(
        MINIMAL,
        &["solver.preconditioner=\"amg\"", "solver.blocks=2"],
    );
    assert_problem(&e, "solver.blocks", &["absent", "block_ilu0"]);
    let s = ok(MINIMAL, &["solver.preconditioner=\"amg\""]);
    assert!(matches!(
        s.solver,
        LinearSolverChoice::Bicgstab {
            preconditioner: Preconditioner::Amg,
            ..
        }
    ));
    let e = err(
        MINIMAL,
        &["solver.method=lu", "solver.preconditioner=\"amg\""],
    );
    assert_problem(&e, "solver.preconditioner", &["absent", "bicgstab"]);
    let e = err(
        MINIMAL,
        &["solver.preconditioner=\"block_ilu0\"", "solver.blocks=1"],
    );
    assert_problem(&e, "solver.blocks", &["2"]);
    let s = ok(MINIMAL, &["solver.blocks=3"]);
    assert!(matches!(
        s.solver,
        LinearSolverChoice::Bicgstab {
            preconditioner: Preconditioner::Auto {
                amg_from: defaults::AMG_FROM,
                blocks: 3
            },
            ..
        }
    ));
    let s = ok(
        MINIMAL,
        &["solver.preconditioner=\"block_ilu0\"", "solver.blocks=3"],
    );
    assert!(matches!(
        s.solver,
        LinearSolverChoice::Bicgstab {
            preconditioner: Preconditioner::BlockIlu0 { blocks: 3 },
            ..
        }
    ));
    // auto: block ILU(0) below AMG_FROM rows, AMG from there
    let s = ok(MINIMAL, &["solver.preconditioner=\"auto\""]);
    let LinearSolverChoice::Bicgstab { preconditioner, .. } = s.solver else {
        panic!("{:?}", s.solver)
    };
    assert_eq!(
        preconditioner.for_rows(defaults::AMG_FROM - 1),
        AppliedPreconditioner::BlockIlu0 {
            blocks: defaults::BLOCKS
        }
    );
    assert_eq!(
        preconditioner.for_rows(defaults::AMG_FROM),
        AppliedPreconditioner::Amg
    );
    assert_eq!(Preconditioner::Amg.for_rows(10), AppliedPreconditioner::Amg);
    let e = err(
        MINIMAL,
        &[
            "pressure.free_surface.method=position_divergence",
            "pressure.free_surface.alpha=0.9",
        ],
    );
    assert_problem(
        &e,
        "pressure.free_surface.alpha",
        &["absent", "five_condition"],
    );
}

#[test]
fn unreadable_file() {
    let e = load(Path::new("cases/does_not_exist.toml"), &[]).unwrap_err();
    assert_eq!(e.file, "cases/does_not_exist.toml");
    assert_problem(&e, "(file)", &["readable"]);
    assert!(
        e.to_string()
            .starts_with("case cases/does_not_exist.toml: 1 problem(s)")
    );
}

// ---------------------------------------------------------------------------------------------
// Good cases.

#[test]
fn every_shipped_case_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir("cases").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let scene = load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                Some(scene.name.as_str()),
                path.file_stem().and_then(|s| s.to_str()),
                "a case's name is its file name"
            );
            for sensor in &scene.sensors {
                if let Some(r) = &sensor.reference {
                    assert!(r.file.is_file(), "{}", r.file.display());
                }
            }
            n += 1;
        }
    }
    assert!(n >= 3, "only {n} cases");
}

#[test]
fn dam_break_square_resolves_as_written() {
    let s = load(Path::new("cases/dam_break_square.toml"), &[]).unwrap();
    assert_eq!(s.particles.spacing, 0.05715 / 40.0);
    assert!(s.effects.viscosity.is_none());
    assert_eq!(s.effects.shifting.map(|sh| sh.coefficient), Some(2.0));
    assert_eq!(s.output.snapshots, vec![0.05, 0.1, 0.15]);
    let front = &s.sensors[0];
    assert!(matches!(front.kind, SensorKind::SurgeFront { origin_x } if origin_x == 0.0));
    let r = front.reference.as_ref().unwrap();
    assert_eq!(
        (r.time_column.as_str(), r.value_column.as_str()),
        ("T", "Z")
    );
    assert!((r.time_scale - (0.05715f64 / 9.81).sqrt()).abs() < 1e-6);
    assert_eq!(r.value_scale, 0.05715);
    let height = &s.sensors[1];
    assert!(matches!(height.kind, SensorKind::ColumnHeight { .. }));
    assert_eq!(height.reference.as_ref().unwrap().time_column, "tau");
    assert_eq!(s.base_dir, Path::new("cases"));
}

#[test]
fn defaults_fill_a_minimal_case() {
    let s = ok(MINIMAL, &[]);
    assert_eq!(s.description, "");
    assert_eq!(s.time.cfl, defaults::CFL);
    assert_eq!(s.time.dt_max, defaults::DT_MAX);
    assert_eq!(s.time.dt_min, defaults::DT_MIN);
    assert_eq!(s.fluid.density, defaults::DENSITY);
    assert_eq!(s.fluid.gravity, defaults::GRAVITY);
    assert_eq!(s.particles.h_over_dx, defaults::H_OVER_DX);
    assert_eq!(s.particles.kernel, defaults::KERNEL);
    // ceil(2 * 1.3 + 0.5) = 4 layers.
    assert_eq!(s.particles.boundary_layers, 4);
    assert_eq!(s.pressure.rankine_radius, defaults::RANKINE_RADIUS);
    assert_eq!(s.pressure.integration_points, defaults::INTEGRATION_POINTS);
    assert_eq!(s.pressure.gamma, defaults::GAMMA);
    assert!(matches!(
        s.pressure.free_surface,
        FreeSurfaceMethod::FiveCondition { alpha, sparse_count: 2, .. } if alpha == 0.9
    ));
    assert!(matches!(
        s.solver,
        LinearSolverChoice::Bicgstab {
            preconditioner: Preconditioner::Auto {
                amg_from: 40_000,
                blocks: 2
            },
            max_iterations: 1000,
            ..
        }
    ));
    assert!(s.effects.viscosity.is_none() && s.effects.shifting.is_none());
    assert!(s.sensors.is_empty() && s.output.snapshots.is_empty());
    // The layers follow h/dx and R_I: ceil(2 * 2.0 + 1.0) = 5.
    let s = ok(
        MINIMAL,
        &["particles.h_over_dx=2.0", "pressure.rankine_radius=1.0"],
    );
    assert_eq!(s.particles.boundary_layers, 5);
}

/// The density term's weight follows the time-step factor unless the case sets it: 0.5 × CFL
/// (src/case/validate.rs, `defaults::GAMMA_PER_CFL`), the seed's 0.1 at the default CFL.
#[test]
fn the_default_gamma_follows_the_cfl_and_a_given_gamma_is_kept() {
    assert_eq!(ok(MINIMAL, &[]).pressure.gamma, 0.1);
    assert_eq!(ok(MINIMAL, &["time.cfl=0.4"]).pressure.gamma, 0.2);
    assert_eq!(ok(MINIMAL, &["time.cfl=0.1"]).pressure.gamma, 0.05);
    assert_eq!(ok(MINIMAL, &["time.cfl=1.0"]).pressure.gamma, 0.5);
    let set = ok(MINIMAL, &["time.cfl=0.4", "pressure.gamma=0.1"]);
    assert_eq!(set.pressure.gamma, 0.1);
    assert_eq!(set.time.cfl, 0.4);
}

#[test]
fn override_changes_the_spacing() {
    let s = load(
        Path::new("cases/dam_break_square.toml"),
        &["particles.spacing=0.01".into()],
    )
    .unwrap();
    assert_eq!(s.particles.spacing, 0.01);
}

#[test]
fn override_bare_string_solver_method() {
    let s = load(
        Path::new("cases/dam_break_square.toml"),
        &["solver.method=lu".into()],
    )
    .unwrap();
    assert!(matches!(s.solver, LinearSolverChoice::Lu), "{:?}", s.solver);
}

#[test]
fn overrides_reach_arrays_of_tables_and_nested_tables() {
    let s = ok(
        &square(),
        &[
            "sensor.0.every=5",
            "sensor[1].every=3",
            "pressure.free_surface.method=\"position_divergence\"",
        ],
    );
    assert_eq!((s.sensors[0].every, s.sensors[1].every), (5, 3));
    assert!(matches!(
        s.pressure.free_surface,
        FreeSurfaceMethod::PositionDivergence { threshold } if threshold == defaults::FS_DIVERGENCE_THRESHOLD
    ));
}

#[test]
fn resolved_toml_round_trips() {
    for case in [
        "cases/dam_break_square.toml",
        "cases/dam_break_wide.toml",
        "cases/hydrostatic.toml",
    ] {
        let first = load(Path::new(case), &["solver.method=lu".into()]).unwrap();
        let text = resolved_toml(&first);
        // The reference files are written resolved, so the text loads from any directory.
        let second = from_str(&text, Path::new("/"), &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(second.particles.spacing, first.particles.spacing);
        assert_eq!(second.sensors.len(), first.sensors.len());
        assert_eq!(
            resolved_toml(&second),
            text,
            "resolving twice changes nothing"
        );
    }
}

/// Found by fuzzing (tests/fuzz_case.rs): an empty table header gave a problem with an empty
/// path; it names the line instead.
#[test]
fn an_empty_table_header_names_its_line() {
    for text in ["[]", "name = \"x\"\n[]\n", "[[]]"] {
        let e = err(text, &[]);
        let p = &e.problems[0];
        assert!(p.path.starts_with("line "), "{text:?}: {p:?}");
        assert!(p.allowed.contains("valid TOML"), "{text:?}: {p:?}");
    }
}

/// The density term's measure: Voronoi cells by default, the seed's kernel sum on request, and
/// anything else refused with the allowed values.
#[test]
fn density_measure_defaults_to_voronoi_and_names_the_choices() {
    use isph_r::case::DensityMeasure;
    assert_eq!(
        ok(MINIMAL, &[]).pressure.density_measure,
        DensityMeasure::Voronoi
    );
    let kernel = ok(MINIMAL, &["pressure.density_measure=\"kernel_sum\""]);
    assert_eq!(kernel.pressure.density_measure, DensityMeasure::KernelSum);
    let e = err(MINIMAL, &["pressure.density_measure=\"voxel\""]);
    assert_problem(
        &e,
        "pressure.density_measure",
        &["voxel", "kernel_sum", "voronoi"],
    );
}
