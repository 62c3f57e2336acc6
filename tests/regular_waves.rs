//! Regular waves from a sinusoidal piston (`cases/regular_waves.toml`, d = 0.25 m, Δx = d/20,
//! a damping zone over the last 2 m) against linear wave-maker theory: the incident wave height
//! over the stroke, H/S = 2(cosh 2kd − 1)/(sinh 2kd + 2kd) (Biesel & Suquet 1951), within 10 %
//! (issue 3) for two periods.
//!
//! The incident height is separated from what the damping zone reflects by the two-gauge
//! method of Goda & Suzuki (1976): with complex first-harmonic amplitudes A₁, A₂ at x₁, x₂
//! (η = Re(A e^{iωt})), A_j = a_I e^{−ikx_j} + a_R e^{ikx_j}, so
//! a_I = (A₁e^{ikx₂} − A₂e^{ikx₁}) / (2i sin kΔx). The window starts once the fully ramped
//! wave has reached the gauges and spans whole periods.

use isph_r::Simulation;
use isph_r::case;
use isph_r::wavemaker::{linear_wavenumber, piston_height_over_stroke};
use std::f64::consts::PI;
use std::path::Path;

/// Complex first-harmonic amplitude (re, im) of η(t) at ω over [a, b] (trapezoidal rule).
fn first_harmonic(s: &[(f64, f64)], omega: f64, a: f64, b: f64) -> (f64, f64) {
    let pts: Vec<&(f64, f64)> = s.iter().filter(|p| (a..=b).contains(&p.0)).collect();
    let (mut re, mut im) = (0.0, 0.0);
    for w in pts.windows(2) {
        let ((t0, y0), (t1, y1)) = (*w[0], *w[1]);
        let h = 0.5 * (t1 - t0);
        re += h * (y0 * (omega * t0).cos() + y1 * (omega * t1).cos());
        im -= h * (y0 * (omega * t0).sin() + y1 * (omega * t1).sin());
    }
    let span = pts.last().unwrap().0 - pts[0].0;
    (2.0 * re / span, 2.0 * im / span)
}

/// Incident wave height at the two gauges by Goda & Suzuki (1976), and the reflection
/// coefficient |a_R|/|a_I|.
fn incident_height(a1: (f64, f64), a2: (f64, f64), k: f64, x1: f64, x2: f64) -> (f64, f64) {
    let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let e = |x: f64| ((k * x).cos(), (k * x).sin());
    let num = {
        let (p, q) = (mul(a1, e(x2)), mul(a2, e(x1)));
        (p.0 - q.0, p.1 - q.1)
    };
    let den = 2.0 * (k * (x2 - x1)).sin(); // num / (i den)
    let a_i = (num.1 / den, -num.0 / den);
    // a_R = (A₁ − a_I e^{−ikx₁}) e^{−ikx₁}
    let t = mul(a_i, e(-x1));
    let a_r = mul((a1.0 - t.0, a1.1 - t.1), e(-x1));
    let m = |a: (f64, f64)| a.0.hypot(a.1);
    (2.0 * m(a_i), m(a_r) / m(a_i))
}

/// Runs the case at period `t` (s) with stroke `s` (m) and a ramp of `ramp` s; the incident
/// height over [a, b], its ratio to linear theory and the reflection coefficient.
fn measure(period: f64, stroke: f64, ramp: f64, a: f64, b: f64) -> (f64, f64, f64) {
    let scene = case::load(
        Path::new("cases/regular_waves.toml"),
        &[
            format!("wave_maker.period={period}"),
            format!("wave_maker.amplitude={}", 0.5 * stroke),
            format!("wave_maker.ramp={ramp}"),
            format!("time.end={b}"),
            "output.snapshots=[]".into(),
        ],
    )
    .unwrap();
    let depth = 0.25;
    let xs: Vec<f64> = scene
        .sensors
        .iter()
        .map(|s| match s.kind {
            case::SensorKind::WaveGauge { x } => x,
            _ => panic!("the case's sensors are wave gauges"),
        })
        .collect();
    let g = 9.81;
    let mut sim = Simulation::new(scene);
    let mut eta = [Vec::new(), Vec::new()];
    sim.run_until(b, |_, r| {
        for (k, e) in eta.iter_mut().enumerate() {
            e.push((r.time, r.readings[k].unwrap()));
        }
    })
    .unwrap_or_else(|e| panic!("T = {period} s: {e}"));
    let omega = 2.0 * PI / period;
    let k = linear_wavenumber(omega, depth, g);
    let (h, refl) = incident_height(
        first_harmonic(&eta[0], omega, a, b),
        first_harmonic(&eta[1], omega, a, b),
        k,
        xs[0],
        xs[1],
    );
    let theory = stroke * piston_height_over_stroke(k * depth);
    eprintln!(
        "regular waves T = {period} s (kd = {:.3}): incident H = {h:.5} m over t ∈ [{a}, {b}] s, linear theory {theory:.5} m (ratio {:.3}), reflection {refl:.2}",
        k * depth,
        h / theory
    );
    (h, h / theory, refl)
}

/// The stroke that linear theory says makes a wave of height `h` at period `t` in 0.25 m.
fn stroke_for(h: f64, period: f64) -> f64 {
    let k = linear_wavenumber(2.0 * PI / period, 0.25, 9.81);
    h / piston_height_over_stroke(k * 0.25)
}

#[test]
fn goda_suzuki_separates_incident_and_reflected_waves() {
    // synthetic record: incident 1.0, reflected 0.3, known phases
    let (k, omega, x1, x2) = (4.0, 2.0 * PI, 1.1, 1.6);
    let series = |x: f64| -> Vec<(f64, f64)> {
        (0..=4000)
            .map(|n| {
                let t = n as f64 * 1e-3;
                let eta = 0.5 * (k * x - omega * t).cos() + 0.15 * (k * x + omega * t + 0.7).cos();
                (t, eta)
            })
            .collect()
    };
    let (h, r) = incident_height(
        first_harmonic(&series(x1), omega, 0.0, 4.0),
        first_harmonic(&series(x2), omega, 0.0, 4.0),
        k,
        x1,
        x2,
    );
    assert!((h - 1.0).abs() < 1e-4, "incident height {h}");
    assert!((r - 0.3).abs() < 1e-4, "reflection {r}");
}

#[test]
fn wave_height_matches_linear_wavemaker_theory_at_two_periods() {
    let target = 0.02; // m: H/d = 0.08, steepness H/L ≤ 0.011
    // ramp: one period; window: two periods from when the fully ramped wave reaches the
    // second gauge (1.5 m from the paddle at the group velocity)
    for (period, a, b) in [(1.25, 2.6, 5.1), (1.5, 2.7, 5.7)] {
        let ramp = period;
        let (_, ratio, refl) = measure(period, stroke_for(target, period), ramp, a, b);
        assert!(
            (ratio - 1.0).abs() <= 0.10,
            "T = {period} s: incident height {ratio:.3} × linear theory"
        );
        assert!(
            refl < 0.2,
            "T = {period} s: the damping zone reflects {refl:.2}"
        );
    }
}
