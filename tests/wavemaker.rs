//! Piston wave-maker sources: the Goring (1978) law against its test vector, derivative
//! consistency of every source, and the time-series loader's behaviour and errors.

use isph_r::wavemaker::{
    Goring1978, PistonMotion, PistonState, Sinusoidal, TimeSeries, WavemakerError,
};
use std::f64::consts::PI;

fn data(name: &str) -> String {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Rows of a comma-separated table, comment lines and the header skipped.
fn table(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|f| f.trim().parse().unwrap()).collect())
        .collect()
}

fn goring() -> Goring1978 {
    Goring1978::new(0.05, 0.25, 9.81).unwrap()
}

/// Central differences of x against u and of u against a at `times`, with step `h`; errors
/// are measured against `u_scale` / `a_scale` (the motion's typical magnitudes).
fn check_fd(m: &dyn PistonMotion, times: &[f64], h: f64, rel: f64, check_a: bool, what: &str) {
    let (mut u_scale, mut a_scale) = (0.0_f64, 0.0_f64);
    for &t in times {
        let s = m.state(t);
        u_scale = u_scale.max(s.u.abs());
        a_scale = a_scale.max(s.a.abs());
    }
    assert!(u_scale > 0.0, "{what}: no motion at the test times");
    for &t in times {
        let (p, s, n) = (m.state(t + h), m.state(t), m.state(t - h));
        let du = (p.x - n.x) / (2.0 * h);
        assert!(
            (du - s.u).abs() <= rel * u_scale,
            "{what}: t = {t}: dx/dt ≈ {du}, u = {} (scale {u_scale})",
            s.u
        );
        if check_a {
            let da = (p.u - n.u) / (2.0 * h);
            assert!(
                (da - s.a).abs() <= rel * a_scale,
                "{what}: t = {t}: du/dt ≈ {da}, a = {} (scale {a_scale})",
                s.a
            );
        }
    }
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

// --------------------------------------------------------------------------------------------
// Goring (1978)
// --------------------------------------------------------------------------------------------

#[test]
fn goring_reproduces_the_test_vector() {
    let g = goring();
    let rows = table(&data("goring_piston_h0.2.csv"));
    assert!(rows.len() >= 9, "test vector has {} rows", rows.len());
    for r in &rows {
        let s = g.state(r[0]);
        // The exact law gives x(1.5 s) = 0.1275397 (this solver, and an independent
        // fixed-point solve of the same equation): the table's 0.12755 is one unit high in its
        // last decimal, so that row gets one unit on top of the 1e-5 tolerance.
        let x_tol = if r[0] == 1.5 { 2e-5 } else { 1e-5 };
        assert!(
            (s.x - r[1]).abs() <= x_tol,
            "t = {}: x = {} vs {}",
            r[0],
            s.x,
            r[1]
        );
        assert!(
            (s.u - r[2]).abs() <= 1e-5,
            "t = {}: u = {} vs {}",
            r[0],
            s.u,
            r[2]
        );
        assert!(
            (s.a - r[3]).abs() <= 1e-4,
            "t = {}: a = {} vs {}",
            r[0],
            s.a,
            r[3]
        );
    }
}

#[test]
fn goring_stroke_duration_and_ends() {
    let (h, d) = (0.05, 0.25);
    let g = goring();
    let stroke = (16.0 * h * d / 3.0_f64).sqrt();
    assert!(
        (g.stroke() - stroke).abs() <= 1e-12,
        "stroke {}",
        g.stroke()
    );
    // The table's header gives the duration as 3.01 s.
    assert!(
        (g.duration() - 3.01).abs() < 0.005,
        "duration {}",
        g.duration()
    );
    // At the end of the motion the law is within 0.2 % of the stroke, and holds there.
    let end = g.state(g.duration());
    assert!(end.x < stroke && end.x > 0.998 * stroke, "x(T) = {}", end.x);
    for t in [g.duration() + 1e-9, g.duration() + 1.0, 100.0] {
        let s = g.state(t);
        assert!(
            (s.x - end.x).abs() < 1e-12,
            "t = {t}: x = {} (no jump)",
            s.x
        );
        assert_eq!((s.u, s.a), (0.0, 0.0), "t = {t}: at rest after T");
    }
    // Approaches the stroke monotonically.
    let xs: Vec<f64> = linspace(0.0, g.duration(), 301)
        .iter()
        .map(|&t| g.state(t).x)
        .collect();
    assert!(xs.windows(2).all(|w| w[1] >= w[0]), "x_p not monotone");
    // At rest at 0 before t = 0; x = 0 at t = 0 (χ = −κλ there).
    assert_eq!(g.state(-0.5), PistonState::rest(0.0));
    assert!(g.state(0.0).x.abs() < 1e-12);
    // Peak speed cH/(d+H) at χ = 0.
    let c = (9.81_f64 * (d + h)).sqrt();
    assert!((g.max_speed() - c * h / (d + h)).abs() < 1e-15);
    let sampled = linspace(0.0, g.duration(), 20001)
        .iter()
        .map(|&t| g.state(t).u)
        .fold(0.0, f64::max);
    assert!(sampled <= g.max_speed() + 1e-15 && sampled > g.max_speed() - 1e-6);
}

#[test]
fn goring_solves_its_implicit_law() {
    let g = goring();
    let amp = g.height() / (g.kappa() * g.depth());
    let lambda = 3.80 / g.kappa();
    for t in linspace(0.0, g.duration(), 97) {
        let x = g.state(t).x;
        let chi = g.kappa() * (g.celerity() * t - x - lambda);
        let rhs = amp * (chi.tanh() + 3.80_f64.tanh());
        assert!((x - rhs).abs() <= 1e-12, "t = {t}: residual {}", x - rhs);
    }
}

#[test]
fn goring_derivatives_are_consistent() {
    let g = goring();
    let times = linspace(0.01, g.duration() - 0.01, 200);
    check_fd(&g, &times, 1e-5, 1e-7, true, "Goring1978");
}

#[test]
fn goring_rejects_bad_parameters() {
    for (h, d, grav, name) in [
        (0.0, 0.25, 9.81, "height"),
        (-0.1, 0.25, 9.81, "height"),
        (f64::NAN, 0.25, 9.81, "height"),
        (0.05, 0.0, 9.81, "depth"),
        (0.05, 0.25, 0.0, "gravity"),
        (0.05, 0.25, f64::INFINITY, "gravity"),
        (0.2, 0.25, 9.81, "height / depth"),
    ] {
        match Goring1978::new(h, d, grav) {
            Err(WavemakerError::InvalidParameter { name: n, .. }) => {
                assert_eq!(n, name, "H = {h}, d = {d}, g = {grav}")
            }
            other => panic!("H = {h}, d = {d}, g = {grav}: {other:?}"),
        }
    }
    assert!(Goring1978::new(0.19, 0.25, 9.81).is_ok());
}

// --------------------------------------------------------------------------------------------
// Sinusoidal
// --------------------------------------------------------------------------------------------

#[test]
fn sinusoid_starts_at_rest_and_reaches_amplitude() {
    let (amp, period, ramp) = (0.08, 1.4, 3.3);
    let s = Sinusoidal::new(amp, period, ramp).unwrap();
    let s0 = s.state(0.0);
    assert!(
        s0.x.abs() < 1e-12 && s0.u.abs() < 1e-12 && s0.a.abs() < 1e-12,
        "{s0:?}"
    );
    assert_eq!(s.state(-1.0), PistonState::rest(0.0));
    // Inside the ramp the motion is smaller than the amplitude …
    let early = linspace(0.0, 0.3 * ramp, 500)
        .iter()
        .map(|&t| s.state(t).x.abs())
        .fold(0.0, f64::max);
    assert!(early < 0.5 * amp, "early max {early}");
    // … after it, the full sine: x = A sin ωt exactly.
    let w = 2.0 * PI / period;
    for t in linspace(ramp, ramp + 3.0 * period, 777) {
        let st = s.state(t);
        assert!((st.x - amp * (w * t).sin()).abs() < 1e-14);
        assert!((st.u - amp * w * (w * t).cos()).abs() < 1e-13);
    }
    let late = linspace(ramp, ramp + period, 100_001)
        .iter()
        .map(|&t| s.state(t).x.abs())
        .fold(0.0, f64::max);
    assert!((late - amp).abs() < 1e-8, "late max {late}");
    // A long ramp: the peak speed is the sine's, Aω.
    assert!((s.max_speed() - amp * w).abs() < 1e-12, "{}", s.max_speed());
}

#[test]
fn sinusoid_max_speed_bounds_the_motion() {
    // A short ramp overshoots Aω inside the ramp; max_speed must see it.
    for (amp, period, ramp) in [(0.1, 2.0, 0.3), (-0.05, 1.0, 0.0), (0.1, 1.0, 1.7)] {
        let s = Sinusoidal::new(amp, period, ramp).unwrap();
        let sampled = linspace(0.0, ramp + 2.0 * period, 200_001)
            .iter()
            .map(|&t| s.state(t).u.abs())
            .fold(0.0, f64::max);
        assert!(
            s.max_speed() >= sampled - 1e-12 && s.max_speed() <= sampled * (1.0 + 1e-6),
            "A = {amp}, T = {period}, ramp = {ramp}: max_speed {} vs sampled {sampled}",
            s.max_speed()
        );
    }
}

#[test]
fn sinusoid_derivatives_are_consistent_in_and_after_the_ramp() {
    let ramp = 3.3;
    let s = Sinusoidal::new(0.08, 1.4, ramp).unwrap();
    let h = 1e-5;
    // a steps at the ramp's end (r'' does): keep the stencil off t = ramp.
    let times: Vec<f64> = linspace(0.001, 10.0, 1000)
        .into_iter()
        .filter(|t| (t - ramp).abs() > 2.0 * h)
        .collect();
    assert!(times.iter().filter(|&&t| t < ramp).count() > 300);
    check_fd(&s, &times, h, 1e-7, true, "Sinusoidal");
    // x and u are continuous across the ramp's end, so x' = u holds there too.
    check_fd(
        &s,
        &[ramp, ramp + 0.5 * h],
        h,
        1e-6,
        false,
        "Sinusoidal at ramp end",
    );
}

#[test]
fn sinusoid_rejects_bad_parameters() {
    for (a, p, r, name) in [
        (f64::NAN, 1.0, 1.0, "amplitude"),
        (0.1, 0.0, 1.0, "period"),
        (0.1, -1.0, 1.0, "period"),
        (0.1, 1.0, -0.1, "ramp"),
        (0.1, 1.0, f64::INFINITY, "ramp"),
    ] {
        match Sinusoidal::new(a, p, r) {
            Err(WavemakerError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{a}, {p}, {r}: {other:?}"),
        }
    }
}

// --------------------------------------------------------------------------------------------
// Time series
// --------------------------------------------------------------------------------------------

const KNOTS_T: [f64; 8] = [0.0, 0.3, 0.7, 1.2, 1.25, 2.0, 3.1, 3.5];
const KNOTS_X: [f64; 8] = [0.0, 0.02, 0.07, 0.05, 0.052, -0.03, 0.01, 0.0];
const KNOTS_U: [f64; 8] = [0.0, 0.1, 0.05, -0.1, 0.0, -0.02, 0.04, 0.0];

fn natural() -> TimeSeries {
    TimeSeries::from_samples(
        KNOTS_T
            .iter()
            .zip(KNOTS_X)
            .map(|(&t, x)| (t, x, None))
            .collect(),
    )
    .unwrap()
}

fn hermite() -> TimeSeries {
    TimeSeries::from_samples(
        (0..KNOTS_T.len())
            .map(|i| (KNOTS_T[i], KNOTS_X[i], Some(KNOTS_U[i])))
            .collect(),
    )
    .unwrap()
}

/// Test times: a fine grid plus the knots and points just either side of them.
fn series_times(h: f64) -> (Vec<f64>, Vec<f64>) {
    let interior: Vec<f64> = linspace(0.001, 3.499, 700)
        .into_iter()
        .filter(|t| KNOTS_T.iter().all(|k| (t - k).abs() > 2.0 * h))
        .collect();
    let mut across = Vec::new();
    for &k in &KNOTS_T[1..KNOTS_T.len() - 1] {
        across.extend([k - 0.7 * h, k, k + 0.3 * h]);
    }
    (interior, across)
}

#[test]
fn series_passes_through_the_samples() {
    for ts in [natural(), hermite()] {
        for (i, (&t, &x)) in KNOTS_T.iter().zip(&KNOTS_X).enumerate() {
            assert_eq!(
                ts.state(t).x,
                x,
                "knot {i} (given u: {})",
                ts.has_given_velocities()
            );
        }
        // Hold before the first and after the last sample.
        assert_eq!(ts.state(-1.0), PistonState::rest(KNOTS_X[0]));
        assert_eq!(ts.state(10.0), PistonState::rest(KNOTS_X[7]));
    }
    let h = hermite();
    for (i, (&t, &u)) in KNOTS_T.iter().zip(&KNOTS_U).enumerate() {
        assert!(
            (h.state(t).u - u).abs() < 1e-12,
            "knot {i}: u = {}",
            h.state(t).u
        );
    }
}

#[test]
fn natural_spline_is_c2_with_free_ends() {
    let ts = natural();
    let e = 1e-9;
    for &k in &KNOTS_T[1..KNOTS_T.len() - 1] {
        let (l, r) = (ts.state(k - e), ts.state(k + e));
        assert!(
            (l.u - r.u).abs() < 1e-6,
            "u jumps at {k}: {} vs {}",
            l.u,
            r.u
        );
        assert!(
            (l.a - r.a).abs() < 1e-5,
            "a jumps at {k}: {} vs {}",
            l.a,
            r.a
        );
    }
    // Natural end conditions: zero second derivative at both ends.
    assert!(ts.state(KNOTS_T[0]).a.abs() < 1e-10);
    assert!(ts.state(KNOTS_T[7]).a.abs() < 1e-10);
}

#[test]
fn series_derivatives_are_consistent() {
    // Inside the intervals the splines are cubics: truncation error is O(h²).
    let h = 1e-5;
    let (interior, _) = series_times(h);
    check_fd(&natural(), &interior, h, 1e-7, true, "natural spline");
    check_fd(&hermite(), &interior, h, 1e-7, true, "Hermite spline");
    // Across a knot the next derivative steps (a' for the C² natural spline, a for the C¹
    // Hermite spline), so the central difference is off by O(h × step): a smaller step.
    // Natural spline: both x' = u and u' = a hold across knots; Hermite: x' = u only.
    let h = 1e-7;
    let (_, across) = series_times(h);
    check_fd(
        &natural(),
        &across,
        h,
        1e-5,
        true,
        "natural spline across knots",
    );
    check_fd(
        &hermite(),
        &across,
        h,
        1e-5,
        false,
        "Hermite spline across knots",
    );
}

#[test]
fn series_max_speed_is_the_spline_peak() {
    for ts in [natural(), hermite()] {
        let sampled = linspace(0.0, 3.5, 350_001)
            .iter()
            .map(|&t| ts.state(t).u.abs())
            .fold(0.0, f64::max);
        assert!(
            ts.max_speed() >= sampled - 1e-12 && ts.max_speed() <= sampled + 1e-8,
            "max_speed {} vs sampled {sampled}",
            ts.max_speed()
        );
    }
}

#[test]
fn series_reconstructs_smooth_motions() {
    // Hermite through dense samples of the Goring law reproduces it between the samples.
    let g = goring();
    let dt = 0.01;
    let n = (g.duration() / dt) as usize;
    let samples = (0..=n)
        .map(|i| {
            let s = g.state(i as f64 * dt);
            (i as f64 * dt, s.x, Some(s.u))
        })
        .collect();
    let ts = TimeSeries::from_samples(samples).unwrap();
    for i in 0..n {
        let t = (i as f64 + 0.5) * dt;
        let (a, b) = (ts.state(t), g.state(t));
        assert!((a.x - b.x).abs() < 1e-8, "t = {t}: {} vs {}", a.x, b.x);
        assert!((a.u - b.u).abs() < 1e-5, "t = {t}: {} vs {}", a.u, b.u);
        assert!((a.a - b.a).abs() < 1e-2, "t = {t}: {} vs {}", a.a, b.a);
    }
    // Natural spline through samples of a sine: close to it away from the free ends.
    let samples = (0..=200)
        .map(|i| {
            let t = i as f64 * 0.05;
            (t, t.sin(), None)
        })
        .collect();
    let ts = TimeSeries::from_samples(samples).unwrap();
    for t in linspace(2.0, 8.0, 123) {
        let s = ts.state(t);
        assert!((s.x - t.sin()).abs() < 1e-6);
        assert!((s.u - t.cos()).abs() < 1e-4);
        assert!((s.a + t.sin()).abs() < 1e-2);
    }
}

#[test]
fn series_loads_the_goring_table_by_unit_suffixed_columns() {
    // Columns t_s, x_p_m, u_p_m_per_s (a_p_m_per_s2 ignored): a Hermite series.
    let ts = TimeSeries::from_csv_str(&data("goring_piston_h0.2.csv")).unwrap();
    assert!(ts.has_given_velocities());
    let rows = table(&data("goring_piston_h0.2.csv"));
    assert_eq!(ts.times().len(), rows.len());
    for r in &rows {
        assert_eq!(ts.state(r[0]).x, r[1]);
    }
}

#[test]
fn series_csv_file_loads() {
    let path =
        std::env::temp_dir().join(format!("isph_r_wavemaker_test_{}.csv", std::process::id()));
    let text = "# a recorded paddle trajectory\n\
                # second comment\n\
                \n\
                Time, Position, Velocity\n\
                0.0, 0.000, 0.00\n\
                0.5, 0.010, 0.04\n\
                # a comment between rows\n\
                1.0, 0.030, 0.02\n\
                1.5, 0.035, 0.00\n";
    std::fs::write(&path, text).unwrap();
    let loaded = TimeSeries::from_csv_file(&path);
    std::fs::remove_file(&path).unwrap();
    let ts = loaded.unwrap();
    assert_eq!(ts.times(), &[0.0, 0.5, 1.0, 1.5]);
    assert_eq!(ts.positions(), &[0.0, 0.01, 0.03, 0.035]);
    assert_eq!(ts.knot_velocities(), &[0.0, 0.04, 0.02, 0.0]);
    assert!((ts.state(1.0).u - 0.02).abs() < 1e-12);
    // Positions only: a natural spline.
    let ts = TimeSeries::from_csv_str("t,x\n0,0\n1,1\n2,0\n").unwrap();
    assert!(!ts.has_given_velocities());
    assert_eq!(ts.state(1.0).x, 1.0);
    // A missing file is an I/O error naming it.
    let err = TimeSeries::from_csv_file(&path).unwrap_err();
    assert!(matches!(err, WavemakerError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("isph_r_wavemaker_test_"), "{err}");
}

#[test]
fn series_errors_name_the_row() {
    let csv = |body: &str| TimeSeries::from_csv_str(&format!("# c\nt,x,u\n{body}"));
    let e = csv("0,0,0\n1,0.1,0\n0.5,0.2,0\n").unwrap_err();
    assert!(
        matches!(e, WavemakerError::Unsorted { row: 3, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("row 3"), "{e}");

    let e = csv("0,0,0\n0,0.1,0\n").unwrap_err();
    assert!(
        matches!(e, WavemakerError::DuplicateTime { row: 2, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("row 2"), "{e}");

    let e = csv("0,0,0\n1,0.1,0\n2,0.2,0\n3,NaN,0\n").unwrap_err();
    assert!(
        matches!(
            e,
            WavemakerError::NonFinite {
                row: 4,
                column: "x",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("row 4"), "{e}");

    let e = csv("0,0,0\n1,0.1,inf\n").unwrap_err();
    assert!(
        matches!(
            e,
            WavemakerError::NonFinite {
                row: 2,
                column: "u",
                ..
            }
        ),
        "{e:?}"
    );

    let e = csv("0,0,0\n1,abc,0\n").unwrap_err();
    assert!(
        matches!(&e, WavemakerError::Unparsable { row: 2, column: "x", text } if text == "abc"),
        "{e:?}"
    );

    let e = csv("0,0,0\n1,0.1\n").unwrap_err();
    assert!(
        matches!(
            e,
            WavemakerError::FieldCount {
                row: 2,
                expected: 3,
                found: 2
            }
        ),
        "{e:?}"
    );

    let e = csv("0,0,0\n1,0.1,\n").unwrap_err();
    assert!(
        matches!(e, WavemakerError::MixedVelocity { row: 2, has: false }),
        "{e:?}"
    );

    let e = csv("0,0,0\n").unwrap_err();
    assert_eq!(e, WavemakerError::TooFewRows { found: 1 });

    let e = TimeSeries::from_csv_str("# only comments\n\n").unwrap_err();
    assert_eq!(e, WavemakerError::MissingHeader);

    let e = TimeSeries::from_csv_str("time,elevation\n0,0\n1,1\n").unwrap_err();
    assert!(
        matches!(&e, WavemakerError::MissingColumn { wanted: "x/position", found }
            if found == &["time", "elevation"]),
        "{e:?}"
    );
    assert!(e.to_string().contains("[time, elevation]"), "{e}");

    let e = TimeSeries::from_csv_str("t,x,position\n0,0,0\n1,1,1\n").unwrap_err();
    assert!(matches!(e, WavemakerError::AmbiguousColumn { .. }), "{e:?}");

    // from_samples reports the 1-based sample as the row too.
    let e = TimeSeries::from_samples(vec![(0.0, 0.0, None), (1.0, 0.0, None), (0.5, 0.0, None)])
        .unwrap_err();
    assert!(
        matches!(e, WavemakerError::Unsorted { row: 3, .. }),
        "{e:?}"
    );
    let e = TimeSeries::from_samples(vec![(0.0, 0.0, None), (f64::NAN, 0.0, None)]).unwrap_err();
    assert!(
        matches!(
            e,
            WavemakerError::NonFinite {
                row: 2,
                column: "t",
                ..
            }
        ),
        "{e:?}"
    );
    let e = TimeSeries::from_samples(vec![(0.0, 0.0, Some(0.0)), (1.0, 0.0, None)]).unwrap_err();
    assert!(
        matches!(e, WavemakerError::MixedVelocity { row: 2, has: false }),
        "{e:?}"
    );
}

#[test]
fn sources_work_behind_the_trait_object() {
    let sources: Vec<Box<dyn PistonMotion>> = vec![
        Box::new(goring()),
        Box::new(Sinusoidal::new(0.05, 1.0, 2.0).unwrap()),
        Box::new(natural()),
    ];
    for s in &sources {
        assert!(s.max_speed() > 0.0 && s.max_speed().is_finite(), "{s:?}");
        let st = s.state(0.4);
        assert!(st.x.is_finite() && st.u.is_finite() && st.a.is_finite());
        assert!(st.u.abs() <= s.max_speed() + 1e-12);
    }
    let json = serde_json::to_string(&PistonState {
        x: 1.0,
        u: 2.0,
        a: 3.0,
    })
    .unwrap();
    assert_eq!(json, r#"{"x":1.0,"u":2.0,"a":3.0}"#);
}

#[test]
fn linear_dispersion_and_the_piston_transfer_function() {
    use isph_r::wavemaker::{linear_wavenumber, piston_height_over_stroke};
    let g = 9.81;
    for (t, d) in [(1.0, 0.25), (1.5, 0.25), (0.5, 2.0), (10.0, 0.5)] {
        let w = 2.0 * std::f64::consts::PI / t;
        let k = linear_wavenumber(w, d, g);
        let residual = g * k * (k * d).tanh() - w * w;
        assert!(
            residual.abs() < 1e-10 * w * w,
            "T = {t}, d = {d}: residual {residual}"
        );
    }
    // T = 1 s in 0.25 m: L = 1.304 m (solved independently)
    let k = linear_wavenumber(2.0 * std::f64::consts::PI, 0.25, g);
    assert!((2.0 * std::f64::consts::PI / k - 1.304).abs() < 5e-4);
    // limits: shallow water H/S → kd, deep water H/S → 2
    assert!((piston_height_over_stroke(1e-3) / 1e-3 - 1.0).abs() < 1e-5);
    assert!((piston_height_over_stroke(20.0) - 2.0).abs() < 1e-12);
    assert!((piston_height_over_stroke(1.205) - 1.163).abs() < 1e-3);
}
