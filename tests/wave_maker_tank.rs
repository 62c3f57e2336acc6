//! The piston wave maker as a moving wall, in a flat flume (`cases/solitary_flume.toml`):
//! a Goring solitary wave, H/d = 0.2 in d = 0.25 m, Δx = d/20.
//!
//! Gates (issue 3): the crest at the gauge 2 m from the piston within 10 % of H and within
//! 0.1 s of the crest of `tests/data/solitary_gauge_2m_h0.2.csv`; no fluid particle behind the
//! piston face at any step (the sanity-check stage stops the run if one is).

use isph_r::Simulation;
use isph_r::case;
use isph_r::output::reference::read_columns;
use std::path::Path;

#[test]
fn goring_piston_makes_the_solitary_wave_at_the_2m_gauge() {
    let scene = case::load(
        Path::new("cases/solitary_flume.toml"),
        &["time.end=3.0".into()],
    )
    .unwrap();
    let h = 0.05;
    let face0 = scene.wave_maker.as_ref().unwrap().x;
    let end = scene.time.end;
    let mut sim = Simulation::new(scene);
    let k = sim
        .sensors()
        .iter()
        .position(|s| s.name == "gauge_2m")
        .unwrap();
    let mut eta = Vec::new();
    let mut min_gap = f64::INFINITY;
    sim.run_until(end, |sim, r| {
        eta.push((r.time, r.readings[k].unwrap()));
        let ps = sim.particles();
        let face = sim.workspace().piston_face.unwrap();
        let xmin = ps
            .fluid()
            .map(|i| ps.pos[i][0])
            .fold(f64::INFINITY, f64::min);
        min_gap = min_gap.min(xmin - face);
    })
    .unwrap();
    let (t_crest, crest) =
        eta.iter().copied().fold(
            (0.0, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let (tr, er) = read_columns(
        Path::new("tests/data/solitary_gauge_2m_h0.2.csv"),
        "t_s",
        "eta_m",
    )
    .unwrap();
    // the reference's crest: its largest tabulated value (0.0500 at t = 2.60 s)
    let (t_ref, _) =
        tr.iter()
            .copied()
            .zip(er.iter().copied())
            .fold(
                (0.0, f64::NEG_INFINITY),
                |a, b| if b.1 > a.1 { b } else { a },
            );
    let stroke = sim.workspace().piston_face.unwrap() - face0;
    eprintln!(
        "solitary flume: crest {crest:.4} m at t = {t_crest:.3} s (reference H = {h} m at {t_ref} s); piston stroke {stroke:.4} m; closest fluid particle {min_gap:.5} m in front of the piston face"
    );
    assert!((crest - h).abs() <= 0.1 * h, "crest height {crest} m");
    assert!((t_crest - t_ref).abs() <= 0.1, "crest time {t_crest} s");
    assert!(
        min_gap >= -1e-9,
        "a fluid particle was {min_gap} m behind the piston face"
    );
    // the piston made its stroke √(16Hd/3) = 0.258 m
    assert!(
        (stroke - (16.0 * 0.05 * 0.25 / 3.0_f64).sqrt()).abs() < 1e-3,
        "stroke {stroke}"
    );
}

#[test]
fn bad_wave_maker_settings_are_refused() {
    let text = std::fs::read_to_string("cases/solitary_flume.toml").unwrap();
    let base = Path::new("cases");
    let e = case::from_str(&text, base, &["wave_maker.height=0.22".into()]).unwrap_err();
    assert!(e.has("wave_maker.height"), "{e}");
    let e = case::from_str(&text, base, &["wave_maker.x=0.5".into()]).unwrap_err();
    assert!(e.has("fluid_block[0].x"), "water behind the piston: {e}");
    let e = case::from_str(&text, base, &["wave_maker.x=9.0".into()]).unwrap_err();
    assert!(e.has("wave_maker.x"), "{e}");
    // a time series whose times go backwards names the row
    let dir = std::env::temp_dir().join(format!("isph_r_wm_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("p.csv"), "t,x\n0,0\n1,0.1\n0.5,0.2\n").unwrap();
    let ts = text.replace(
        "kind = \"goring\"\nx = 0.1\nheight = 0.05\ndepth = 0.25",
        "kind = \"time_series\"\nx = 0.1\nfile = \"p.csv\"",
    );
    assert_ne!(ts, text);
    let e = case::from_str(&ts, &dir, &[]).unwrap_err();
    assert!(
        e.has("wave_maker.file") && e.to_string().contains("row 3"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
