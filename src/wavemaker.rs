//! Piston wave-maker motion sources: where the paddle is, how fast it moves and how it
//! accelerates at time t, behind one interface ([`PistonMotion`]) so that the solver, a ROS 2
//! topic or an FMU input can all drive the paddle later.
//!
//! Sources:
//! * [`Goring1978`] — the first-order solitary-wave paddle law of Goring (1978);
//! * [`Sinusoidal`] — a regular (monochromatic) piston stroke with a smooth start-up ramp;
//! * [`TimeSeries`] — a recorded or prescribed trajectory, interpolated by a cubic spline
//!   (Hermite with given velocities, natural C² spline without), loadable from CSV;
//! * [`Commanded`] — commands fed while the run goes (ROS 2 topic, FMU input), with the
//!   refusal of commands the paddle cannot follow.
//!
//! Conventions: SI units (m, m/s, m/s²); `x` is the displacement from the rest position,
//! positive into the tank. Every source is at rest at `x = 0` before t = 0 (the time series:
//! at its first sample's position before its first time). Nothing here does I/O except
//! [`TimeSeries::from_csv_file`].

mod commanded;
pub use commanded::{Command, CommandError, Commanded, Hold};

use std::f64::consts::PI;
use std::path::Path;
use std::sync::Arc;

/// A piston wave-maker trajectory.
pub trait PistonMotion: Send + Sync + std::fmt::Debug {
    /// Displacement from the rest position, velocity, acceleration at time t (s).
    fn state(&self, t: f64) -> PistonState;
    /// Largest |velocity| over the motion (for time-step limits), m/s.
    fn max_speed(&self) -> f64;
    /// Whether the motion is fed from outside while the run goes (a ROS 2 topic, an FMU
    /// input) rather than being the case's own law, a pure function of time; such a motion
    /// cannot be rebuilt from the case, so a checkpoint refuses it (`crate::checkpoint`).
    fn is_external(&self) -> bool {
        false
    }
}

impl<M: PistonMotion + ?Sized> PistonMotion for Box<M> {
    fn state(&self, t: f64) -> PistonState {
        (**self).state(t)
    }
    fn max_speed(&self) -> f64 {
        (**self).max_speed()
    }
    fn is_external(&self) -> bool {
        (**self).is_external()
    }
}

impl<M: PistonMotion + ?Sized> PistonMotion for Arc<M> {
    fn state(&self, t: f64) -> PistonState {
        (**self).state(t)
    }
    fn max_speed(&self) -> f64 {
        (**self).max_speed()
    }
    fn is_external(&self) -> bool {
        (**self).is_external()
    }
}

/// Paddle kinematics at one instant.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PistonState {
    /// Displacement from the rest position, m.
    pub x: f64,
    /// Velocity, m/s.
    pub u: f64,
    /// Acceleration, m/s².
    pub a: f64,
}

impl PistonState {
    /// At rest at `x`.
    pub const fn rest(x: f64) -> Self {
        Self { x, u: 0.0, a: 0.0 }
    }
}

/// Why a wave-maker source could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WavemakerError {
    /// A constructor parameter is out of range.
    #[error("{motion}: {name} = {value}: must be {allowed}")]
    InvalidParameter {
        /// The source, e.g. `Goring1978`.
        motion: &'static str,
        /// The parameter, e.g. `height`.
        name: &'static str,
        value: f64,
        /// What would be allowed, phrased to follow "must be".
        allowed: String,
    },
    /// The CSV file could not be read.
    #[error("time series {path}: cannot read: {message}")]
    Io { path: String, message: String },
    /// The CSV text has no header line (only comments or blank lines).
    #[error(
        "time series: no header line (need columns t/time, x/position and optionally u/velocity)"
    )]
    MissingHeader,
    /// A required column is not in the header.
    #[error("time series: no {wanted} column in the header; found columns [{}]", .found.join(", "))]
    MissingColumn {
        /// The wanted column, e.g. `t/time`.
        wanted: &'static str,
        /// The header's column names as written.
        found: Vec<String>,
    },
    /// Two header columns name the same quantity.
    #[error("time series: columns {first:?} and {second:?} both name {wanted}")]
    AmbiguousColumn {
        wanted: &'static str,
        first: String,
        second: String,
    },
    /// A data row has the wrong number of fields.
    #[error("time series row {row}: {found} field(s), the header has {expected}")]
    FieldCount {
        /// 1-based data row (comment, blank and header lines not counted).
        row: usize,
        expected: usize,
        found: usize,
    },
    /// A field is not a number.
    #[error("time series row {row}, column {column}: cannot parse {text:?} as a number")]
    Unparsable {
        /// 1-based data row.
        row: usize,
        column: &'static str,
        text: String,
    },
    /// A value is NaN or infinite.
    #[error("time series row {row}, column {column}: {value} is not finite")]
    NonFinite {
        /// 1-based data row.
        row: usize,
        column: &'static str,
        value: f64,
    },
    /// A time is not larger than the previous row's.
    #[error(
        "time series row {row}: time {t} is before the previous row's {previous} (times must increase)"
    )]
    Unsorted {
        /// 1-based data row.
        row: usize,
        t: f64,
        previous: f64,
    },
    /// A time equals the previous row's.
    #[error("time series row {row}: time {t} repeats the previous row's (times must increase)")]
    DuplicateTime {
        /// 1-based data row.
        row: usize,
        t: f64,
    },
    /// Some rows give a velocity and this one does not (or the other way round).
    #[error("time series row {row}: velocity {}, but row 1 {}; give it for all rows or none",
        if *.has { "given" } else { "missing" }, if *.has { "has none" } else { "has one" })]
    MixedVelocity {
        /// 1-based data row.
        row: usize,
        /// Whether this row has a velocity.
        has: bool,
    },
    /// Fewer than two samples.
    #[error("time series: {found} row(s), need at least 2")]
    TooFewRows { found: usize },
}

fn check(
    motion: &'static str,
    name: &'static str,
    value: f64,
    ok: bool,
    allowed: &str,
) -> Result<(), WavemakerError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(WavemakerError::InvalidParameter {
            motion,
            name,
            value,
            allowed: allowed.to_owned(),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Goring (1978)
// ---------------------------------------------------------------------------------------------

/// κλ of [`Goring1978`]: the half-length of the motion in units of 1/κ, chosen so that the
/// paddle moves while the target wave's η/H ≥ 0.002 (sech²(3.80) ≈ 0.002).
pub const GORING_KAPPA_LAMBDA: f64 = 3.80;

/// First-order solitary-wave piston law of Goring (1978).
///
/// Reference: D. G. Goring, *Tsunamis — the propagation of long waves onto a shelf*, Report
/// KH-R-38, W. M. Keck Laboratory of Hydraulics and Water Resources, California Institute of
/// Technology, 1978 (the piston trajectory that generates a Boussinesq solitary wave).
///
/// With wave height H, still-water depth d and gravity g:
/// κ = √(3H/(4d³)), c = √(g(d+H)), λ = 3.80/κ, and the paddle displacement x_p solves
///
/// x_p = (H/(κd)) [tanh χ + tanh(κλ)],  χ = κ(ct − x_p − λ),
///
/// which is implicit in x_p (solved here by a bracketed Newton iteration to 1e-12 m or better;
/// the residual's derivative 1 + (H/d)sech²χ lies in [1, 1 + H/d], so the root is unique).
/// Velocity and acceleration are exact: u_p = (cH/d)/(cosh²χ + H/d) and, with
/// dχ/dt = κ(c − u_p), a_p = du_p/dt = −(2cHκ(c − u_p)/d)·cosh χ sinh χ/(cosh²χ + H/d)².
///
/// Time window: the law is used for 0 ≤ t ≤ T with T the time at which χ = +κλ, i.e. the end
/// of the η/H ≥ 0.002 window, symmetric to the start where χ = −κλ. There x_p = S·tanh(κλ)
/// (within 0.1 % of the stroke S = 2H/(κd) = √(16Hd/3)), which gives the closed form
/// T = (2λ + S tanh κλ)/c ([`duration`](Self::duration); 3.01 s for H = 0.05 m, d = 0.25 m).
/// Before t = 0 the paddle is at rest at 0; after T it holds the law's position x_p(T)
/// (no jump in position). Velocity steps at both ends by the same small amount
/// u_p(χ = ±κλ) = (cH/d)/(cosh²(3.8) + H/d) ≈ 0.0014·cH/d, as in the original law.
#[derive(Debug, Clone, PartialEq)]
pub struct Goring1978 {
    height: f64,
    depth: f64,
    gravity: f64,
    kappa: f64,
    celerity: f64,
    lambda: f64,
    stroke: f64,
    duration: f64,
    end_x: f64,
}

impl Goring1978 {
    /// Wave height H (m), still-water depth d (m), gravity g (m/s²).
    /// Requires H > 0, d > 0, H/d < 0.8, g > 0, all finite.
    pub fn new(height: f64, depth: f64, gravity: f64) -> Result<Self, WavemakerError> {
        const M: &str = "Goring1978";
        check(M, "height", height, height > 0.0, "a finite number > 0 (m)")?;
        check(M, "depth", depth, depth > 0.0, "a finite number > 0 (m)")?;
        check(
            M,
            "gravity",
            gravity,
            gravity > 0.0,
            "a finite number > 0 (m/s²)",
        )?;
        let ratio = height / depth;
        check(
            M,
            "height / depth",
            ratio,
            ratio < 0.8,
            "< 0.8 (a solitary wave breaks above H/d ≈ 0.78)",
        )?;
        let kappa = (3.0 * height / (4.0 * depth.powi(3))).sqrt();
        let celerity = (gravity * (depth + height)).sqrt();
        let lambda = GORING_KAPPA_LAMBDA / kappa;
        let stroke = 2.0 * height / (kappa * depth);
        let end_x = stroke * GORING_KAPPA_LAMBDA.tanh();
        let duration = (2.0 * lambda + end_x) / celerity;
        Ok(Self {
            height,
            depth,
            gravity,
            kappa,
            celerity,
            lambda,
            stroke,
            duration,
            end_x,
        })
    }

    pub fn height(&self) -> f64 {
        self.height
    }
    pub fn depth(&self) -> f64 {
        self.depth
    }
    pub fn gravity(&self) -> f64 {
        self.gravity
    }
    /// κ = √(3H/(4d³)), 1/m.
    pub fn kappa(&self) -> f64 {
        self.kappa
    }
    /// Wave celerity c = √(g(d+H)), m/s.
    pub fn celerity(&self) -> f64 {
        self.celerity
    }
    /// The law's asymptotic stroke S = 2H/(κd) = √(16Hd/3), m.
    pub fn stroke(&self) -> f64 {
        self.stroke
    }
    /// End of the motion T = (2λ + S tanh κλ)/c, s: where χ = +κλ (see the type's docs).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Solve x = (H/(κd))[tanh(κ(ct − x − λ)) + tanh κλ] for x at time t.
    fn solve_x(&self, t: f64) -> f64 {
        let amp = self.height / (self.kappa * self.depth);
        let tkl = GORING_KAPPA_LAMBDA.tanh();
        let k = self.kappa;
        let ct = self.celerity * t;
        // The residual f(x) = x − amp(tanh χ(x) + tanh κλ) has f' = 1 + (H/d)sech²χ ∈ [1, 1 + H/d],
        // and the right-hand side lies in [amp(tanh κλ − 1), 2amp): so the root is unique and
        // bracketed by [amp(tanh κλ − 1), S]. Newton from the explicit guess (x dropped inside
        // χ), falling back to bisection if a step leaves the bracket.
        let mut lo = amp * (tkl - 1.0);
        let mut hi = self.stroke;
        let mut x = (amp * ((k * (ct - self.lambda)).tanh() + tkl)).clamp(lo, hi);
        for _ in 0..100 {
            let chi = k * (ct - x - self.lambda);
            let f = x - amp * (chi.tanh() + tkl);
            if f == 0.0 {
                break;
            }
            if f > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let sech2 = 1.0 / chi.cosh().powi(2);
            let df = 1.0 + amp * k * sech2;
            let mut next = x - f / df;
            if !(next >= lo && next <= hi) {
                next = 0.5 * (lo + hi);
            }
            let step = (next - x).abs();
            x = next;
            if step < 1e-14 {
                break;
            }
        }
        x
    }
}

impl PistonMotion for Goring1978 {
    fn state(&self, t: f64) -> PistonState {
        if t.is_nan() || t < 0.0 {
            return PistonState::rest(0.0);
        }
        if t > self.duration {
            return PistonState::rest(self.end_x);
        }
        let x = self.solve_x(t);
        let chi = self.kappa * (self.celerity * t - x - self.lambda);
        let r = self.height / self.depth;
        let c = self.celerity;
        let (sh, ch) = (chi.sinh(), chi.cosh());
        let den = ch * ch + r;
        let u = c * r / den;
        let a = -2.0 * c * r * self.kappa * (c - u) * ch * sh / (den * den);
        PistonState { x, u, a }
    }

    /// At χ = 0: cH/(d + H).
    fn max_speed(&self) -> f64 {
        self.celerity * self.height / (self.depth + self.height)
    }
}

// ---------------------------------------------------------------------------------------------
// Sinusoidal
// ---------------------------------------------------------------------------------------------

/// Regular piston motion x = A sin(2πt/T)·r(t) with a smooth start-up ramp
/// r(t) = ½(1 − cos(πt/t_r)) for 0 ≤ t < t_r, r = 1 after (r = 1 from t = 0 when t_r = 0).
///
/// Reference: the monochromatic piston wave-maker of linear wave-maker theory,
/// R. G. Dean & R. A. Dalrymple, *Water Wave Mechanics for Engineers and Scientists*,
/// World Scientific 1991, ch. 6 "Wavemaker theory" (the piston stroke S = 2A then gives the
/// wave height through the Biésel transfer function); the half-cosine ramp is the usual numerical-tank start-up that
/// makes x, u and a all start from zero.
///
/// u and a are the exact derivatives including the ramp terms:
/// u = A(ω cos ωt·r + sin ωt·r'), a = A(−ω² sin ωt·r + 2ω cos ωt·r' + sin ωt·r''),
/// with r' = (π/(2t_r)) sin(πt/t_r), r'' = (π²/(2t_r²)) cos(πt/t_r) inside the ramp.
/// x and u are continuous everywhere; a steps at t = t_r by A sin(ωt_r)·π²/(2t_r²) (r'' does),
/// which vanishes when the ramp is a whole number of half periods. At rest at 0 before t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Sinusoidal {
    amplitude: f64,
    period: f64,
    ramp: f64,
    max_speed: f64,
}

impl Sinusoidal {
    /// Amplitude A (m, half the stroke; any finite value, its sign sets the first direction),
    /// period T > 0 (s), ramp duration t_r ≥ 0 (s).
    pub fn new(amplitude: f64, period: f64, ramp: f64) -> Result<Self, WavemakerError> {
        const M: &str = "Sinusoidal";
        check(M, "amplitude", amplitude, true, "a finite number (m)")?;
        check(M, "period", period, period > 0.0, "a finite number > 0 (s)")?;
        check(M, "ramp", ramp, ramp >= 0.0, "a finite number ≥ 0 (s)")?;
        let mut s = Self {
            amplitude,
            period,
            ramp,
            max_speed: 0.0,
        };
        s.max_speed = s.compute_max_speed();
        Ok(s)
    }

    pub fn amplitude(&self) -> f64 {
        self.amplitude
    }
    pub fn period(&self) -> f64 {
        self.period
    }
    pub fn ramp(&self) -> f64 {
        self.ramp
    }
    /// Angular frequency ω = 2π/T, rad/s.
    pub fn omega(&self) -> f64 {
        2.0 * PI / self.period
    }

    /// r, r', r'' at t ≥ 0.
    fn ramp_terms(&self, t: f64) -> (f64, f64, f64) {
        if t >= self.ramp {
            (1.0, 0.0, 0.0)
        } else {
            let k = PI / self.ramp;
            let (s, c) = (k * t).sin_cos();
            (0.5 * (1.0 - c), 0.5 * k * s, 0.5 * k * k * c)
        }
    }

    /// |u| is |A|ω after the ramp (a full sine follows); inside the ramp it can be larger
    /// for a short ramp, so scan the ramp and refine each local maximum of |u| (a root of a).
    fn compute_max_speed(&self) -> f64 {
        let after = self.amplitude.abs() * self.omega();
        if self.ramp == 0.0 || self.amplitude == 0.0 {
            return after;
        }
        let n = ((self.ramp / self.period * 400.0).ceil() as usize).clamp(400, 1_000_000);
        let h = self.ramp / n as f64;
        let mut best = after;
        let mut prev_t = 0.0;
        let mut prev = self.state(0.0);
        for i in 1..=n {
            let t = if i == n { self.ramp } else { i as f64 * h };
            // Evaluate just inside the ramp at its end so a is the ramp branch's.
            let te = if i == n { self.ramp * (1.0 - 1e-15) } else { t };
            let s = self.state(te);
            best = best.max(s.u.abs());
            // d|u|/dt = sign(u)·a changes from + to −: a local maximum of |u| in between.
            let g0 = prev.u.signum() * prev.a;
            let g1 = s.u.signum() * s.a;
            if g0 > 0.0 && g1 <= 0.0 && prev.u.signum() == s.u.signum() {
                let (mut lo, mut hi) = (prev_t, te);
                let sign = prev.u.signum();
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if sign * self.state(mid).a > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                best = best.max(self.state(0.5 * (lo + hi)).u.abs());
            }
            prev_t = te;
            prev = s;
        }
        best
    }
}

impl PistonMotion for Sinusoidal {
    fn state(&self, t: f64) -> PistonState {
        if t.is_nan() || t < 0.0 {
            return PistonState::rest(0.0);
        }
        let w = self.omega();
        let (s, c) = (w * t).sin_cos();
        let (r, r1, r2) = self.ramp_terms(t);
        let amp = self.amplitude;
        PistonState {
            x: amp * s * r,
            u: amp * (w * c * r + s * r1),
            a: amp * (-w * w * s * r + 2.0 * w * c * r1 + s * r2),
        }
    }

    fn max_speed(&self) -> f64 {
        self.max_speed
    }
}

// ---------------------------------------------------------------------------------------------
// Linear wave-maker theory
// ---------------------------------------------------------------------------------------------

/// Wavenumber k (1/m) of a linear wave of angular frequency ω (rad/s) in depth d (m): the root
/// of the dispersion relation ω² = g k tanh(kd), by Newton's method from the deep-water guess
/// (converges monotonically; 1e-14 relative).
pub fn linear_wavenumber(omega: f64, depth: f64, gravity: f64) -> f64 {
    let mut k = (omega * omega / gravity).max(omega / (gravity * depth).sqrt());
    for _ in 0..100 {
        let th = (k * depth).tanh();
        let f = gravity * k * th - omega * omega;
        let df = gravity * th + gravity * k * depth * (1.0 - th * th);
        let step = f / df;
        k -= step;
        if step.abs() < 1e-14 * k {
            break;
        }
    }
    k
}

/// Wave height over piston stroke, H/S = 2(cosh 2kd − 1)/(sinh 2kd + 2kd), of a piston wave
/// maker in linear theory (Biesel & Suquet 1951; Dean & Dalrymple 1991, §6.2), far enough
/// from the paddle for the evanescent modes to have died out.
pub fn piston_height_over_stroke(kd: f64) -> f64 {
    2.0 * ((2.0 * kd).cosh() - 1.0) / ((2.0 * kd).sinh() + 2.0 * kd)
}

// ---------------------------------------------------------------------------------------------
// Time series
// ---------------------------------------------------------------------------------------------

/// A prescribed trajectory from (time, position[, velocity]) samples.
///
/// Interpolation (both C¹ in position, so u is continuous):
/// * with velocities: the cubic Hermite spline through the positions with the given
///   velocities at the knots (acceleration may step at the knots);
/// * without: the natural cubic spline through the positions (C², zero second derivative at
///   the ends), the standard tridiagonal construction, e.g. W. H. Press et al., *Numerical
///   Recipes*, 3rd ed., Cambridge University Press 2007, §3.3.
///
/// The natural spline is stored in the same Hermite form, with knot slopes from its second
/// derivatives, so one evaluator serves both; acceleration is the spline's second derivative.
/// The spline passes through every sample exactly (at a knot the evaluation reduces to the
/// sample's position). Before the first sample: the first position, at rest; after the last:
/// the last position, at rest (so velocity steps there unless the end velocities are 0).
///
/// CSV format ([`from_csv_str`](Self::from_csv_str)): comma-separated; blank lines and lines
/// whose first non-blank character is `#` are skipped; the first other line is the header.
/// Columns, case-insensitive, matched by name or name plus a unit suffix after `_`, ` `, `[`
/// or `(` (so `t_s`, `x [m]`, `velocity_m_per_s` work): `t`/`time`, `x`/`position`, optional
/// `u`/`velocity`; other columns are ignored. Rows are numbered from 1 over the data lines
/// only. An empty velocity field counts as "no velocity" (then every row must lack it).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    t: Vec<f64>,
    x: Vec<f64>,
    /// Knot slopes of the Hermite form (given, or from the natural spline).
    v: Vec<f64>,
    given_velocity: bool,
    max_speed: f64,
}

impl TimeSeries {
    /// From (t, x, u) samples in increasing time; `u` for every sample (Hermite) or none
    /// (natural spline). Errors name the 1-based sample index as `row`.
    pub fn from_samples(samples: Vec<(f64, f64, Option<f64>)>) -> Result<Self, WavemakerError> {
        if samples.len() < 2 {
            return Err(WavemakerError::TooFewRows {
                found: samples.len(),
            });
        }
        let has = samples[0].2.is_some();
        let mut prev_t = f64::NAN;
        for (i, &(t, x, u)) in samples.iter().enumerate() {
            let row = i + 1;
            for (column, value) in [("t", t), ("x", x)] {
                if !value.is_finite() {
                    return Err(WavemakerError::NonFinite { row, column, value });
                }
            }
            if let Some(value) = u
                && !value.is_finite()
            {
                return Err(WavemakerError::NonFinite {
                    row,
                    column: "u",
                    value,
                });
            }
            if u.is_some() != has {
                return Err(WavemakerError::MixedVelocity {
                    row,
                    has: u.is_some(),
                });
            }
            if i > 0 {
                if t == prev_t {
                    return Err(WavemakerError::DuplicateTime { row, t });
                }
                if t < prev_t {
                    return Err(WavemakerError::Unsorted {
                        row,
                        t,
                        previous: prev_t,
                    });
                }
            }
            prev_t = t;
        }
        let t: Vec<f64> = samples.iter().map(|s| s.0).collect();
        let x: Vec<f64> = samples.iter().map(|s| s.1).collect();
        let v = if has {
            samples.iter().map(|s| s.2.unwrap_or(0.0)).collect()
        } else {
            natural_spline_slopes(&t, &x)
        };
        let mut ts = Self {
            t,
            x,
            v,
            given_velocity: has,
            max_speed: 0.0,
        };
        ts.max_speed = ts.compute_max_speed();
        Ok(ts)
    }

    /// Parse CSV text (format in the type's docs).
    pub fn from_csv_str(text: &str) -> Result<Self, WavemakerError> {
        let mut lines = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'));
        let header = lines.next().ok_or(WavemakerError::MissingHeader)?;
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_owned()).collect();
        let find =
            |aliases: &[&str], wanted: &'static str| -> Result<Option<usize>, WavemakerError> {
                let mut hit: Option<usize> = None;
                for (i, n) in names.iter().enumerate() {
                    if column_matches(n, aliases) {
                        if let Some(j) = hit {
                            return Err(WavemakerError::AmbiguousColumn {
                                wanted,
                                first: names[j].clone(),
                                second: n.clone(),
                            });
                        }
                        hit = Some(i);
                    }
                }
                Ok(hit)
            };
        let missing = |wanted| WavemakerError::MissingColumn {
            wanted,
            found: names.clone(),
        };
        let it = find(&["t", "time"], "t/time")?.ok_or_else(|| missing("t/time"))?;
        let ix = find(&["x", "position"], "x/position")?.ok_or_else(|| missing("x/position"))?;
        let iu = find(&["u", "velocity"], "u/velocity")?;

        let mut samples = Vec::new();
        for (k, line) in lines.enumerate() {
            let row = k + 1;
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != names.len() {
                return Err(WavemakerError::FieldCount {
                    row,
                    expected: names.len(),
                    found: fields.len(),
                });
            }
            let num = |i: usize, column: &'static str| -> Result<f64, WavemakerError> {
                fields[i]
                    .parse::<f64>()
                    .map_err(|_| WavemakerError::Unparsable {
                        row,
                        column,
                        text: fields[i].to_owned(),
                    })
            };
            let t = num(it, "t")?;
            let x = num(ix, "x")?;
            let u = match iu {
                Some(i) if !fields[i].is_empty() => Some(num(i, "u")?),
                _ => None,
            };
            samples.push((t, x, u));
        }
        Self::from_samples(samples)
    }

    /// Read and parse a CSV file (format in the type's docs).
    pub fn from_csv_file(path: impl AsRef<Path>) -> Result<Self, WavemakerError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| WavemakerError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_csv_str(&text)
    }

    /// Sample times, s.
    pub fn times(&self) -> &[f64] {
        &self.t
    }
    /// Sample positions, m.
    pub fn positions(&self) -> &[f64] {
        &self.x
    }
    /// Knot velocities, m/s: the given ones, or the natural spline's slopes.
    pub fn knot_velocities(&self) -> &[f64] {
        &self.v
    }
    /// Whether velocities were given (Hermite) rather than derived (natural spline).
    pub fn has_given_velocities(&self) -> bool {
        self.given_velocity
    }
    pub fn start_time(&self) -> f64 {
        self.t[0]
    }
    pub fn end_time(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// Interval index i with t_i ≤ t ≤ t_{i+1}, for t inside [t_0, t_n].
    fn interval(&self, t: f64) -> usize {
        let n = self.t.len();
        // First index with t_j > t, minus one; clamp so the last knot uses the last interval.
        (self.t.partition_point(|&tj| tj <= t).max(1) - 1).min(n - 2)
    }

    fn eval(&self, i: usize, t: f64) -> PistonState {
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let (x0, x1) = (self.x[i], self.x[i + 1]);
        let h = t1 - t0;
        let (m0, m1) = (self.v[i] * h, self.v[i + 1] * h);
        let s = (t - t0) / h;
        let s2 = s * s;
        let s3 = s2 * s;
        let x = (2.0 * s3 - 3.0 * s2 + 1.0) * x0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * x1
            + (s3 - s2) * m1;
        let dx = (6.0 * s2 - 6.0 * s) * (x0 - x1)
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (3.0 * s2 - 2.0 * s) * m1;
        let ddx = (12.0 * s - 6.0) * (x0 - x1) + (6.0 * s - 4.0) * m0 + (6.0 * s - 2.0) * m1;
        PistonState {
            x,
            u: dx / h,
            a: ddx / (h * h),
        }
    }

    /// |u| on each interval is a quadratic: its extremes are at the knots or where a = 0.
    fn compute_max_speed(&self) -> f64 {
        let mut best = 0.0_f64;
        for i in 0..self.t.len() - 1 {
            let (t0, t1) = (self.t[i], self.t[i + 1]);
            let a0 = self.eval(i, t0).a;
            let a1 = self.eval(i, t1).a;
            best = best
                .max(self.eval(i, t0).u.abs())
                .max(self.eval(i, t1).u.abs());
            if (a0 > 0.0) != (a1 > 0.0) && a0 != a1 {
                let s = a0 / (a0 - a1);
                best = best.max(self.eval(i, t0 + s * (t1 - t0)).u.abs());
            }
        }
        best
    }
}

impl PistonMotion for TimeSeries {
    fn state(&self, t: f64) -> PistonState {
        if t.is_nan() || t < self.t[0] {
            return PistonState::rest(self.x[0]);
        }
        if t > self.end_time() {
            return PistonState::rest(self.x[self.x.len() - 1]);
        }
        self.eval(self.interval(t), t)
    }

    fn max_speed(&self) -> f64 {
        self.max_speed
    }
}

/// Whether header name `name` is one of `aliases`, bare or followed by a unit suffix.
fn column_matches(name: &str, aliases: &[&str]) -> bool {
    let n = name.trim().to_ascii_lowercase();
    aliases.iter().any(|a| match n.strip_prefix(a) {
        Some(rest) => rest.is_empty() || rest.starts_with(['_', ' ', '[', '(']),
        None => false,
    })
}

/// Knot slopes of the natural cubic spline through (t, x): solve the tridiagonal system for
/// the second derivatives M (M_0 = M_n = 0), then x'(t_i) = Δ_i − h_i(2M_i + M_{i+1})/6
/// (and at the last knot Δ_{n−1} + h_{n−1}(M_{n−1} + 2M_n)/6).
fn natural_spline_slopes(t: &[f64], x: &[f64]) -> Vec<f64> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (x[i + 1] - x[i]) / h[i]).collect();
    let mut m = vec![0.0; n];
    if n > 2 {
        // Interior equations i = 1..n-2:
        // h_{i-1} M_{i-1} + 2(h_{i-1}+h_i) M_i + h_i M_{i+1} = 6(d_i − d_{i-1}).
        let k = n - 2;
        let mut diag = vec![0.0; k];
        let mut rhs = vec![0.0; k];
        for j in 0..k {
            let i = j + 1;
            diag[j] = 2.0 * (h[i - 1] + h[i]);
            rhs[j] = 6.0 * (d[i] - d[i - 1]);
        }
        // Thomas algorithm (diagonally dominant, so stable without pivoting).
        for j in 1..k {
            let w = h[j] / diag[j - 1]; // sub-diagonal of row j is h_{j} (= h_{i-1}, i = j+1)
            diag[j] -= w * h[j]; // super-diagonal of row j-1 is h_{j}
            rhs[j] -= w * rhs[j - 1];
        }
        m[k] = rhs[k - 1] / diag[k - 1];
        for j in (0..k - 1).rev() {
            m[j + 1] = (rhs[j] - h[j + 1] * m[j + 2]) / diag[j];
        }
    }
    let mut v: Vec<f64> = (0..n - 1)
        .map(|i| d[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0)
        .collect();
    v.push(d[n - 2] + h[n - 2] * (m[n - 2] + 2.0 * m[n - 1]) / 6.0);
    v
}
