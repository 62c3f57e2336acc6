//! Raw case → [`Scene`]: every value checked, every problem collected, every default resolved.
//!
//! Each section is checked in full before anything is built, so one run reports every range
//! problem; cross-checks (geometry, particle count, sensor positions, snapshot times) run when
//! the values they depend on are themselves valid, so one mistake is not reported many times.

use super::raw::*;
use super::scene::*;
use super::{CaseError, Problem};
use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

/// Every default of the case format and the limits of its cross-checks, in one place.
///
/// Defaults marked *provisional* are numerical tunables: the solver's convergence and
/// validation runs will measure them and may change them.
pub mod defaults {
    use crate::case::raw::RawPreconditioner;
    use crate::case::scene::{
        CentreTerm, FreeSurfaceMethod, Interpolation, KernelKind, LinearSolverChoice,
        Preconditioner,
    };

    /// `time.cfl`: Courant number on h/|u|max (dimensionless). 0.2 keeps the explicit
    /// advection well inside its stability limit without wasting steps.
    pub const CFL: f64 = 0.2;
    /// `time.dt_max`, s: a cap on the step while the flow is still at rest (|u|max ≈ 0).
    pub const DT_MAX: f64 = 0.01;
    /// `time.dt_min`, s: a step below this means the run has blown up.
    pub const DT_MIN: f64 = 1e-8;

    /// `effects.damping.strength`, 1/s: the sponge's relaxation rate at its far end. About
    /// twice the angular frequency of the waves it is meant for (T ≈ 1–1.5 s), so that a wave
    /// loses most of its energy crossing a zone of about one wavelength.
    pub const DAMPING_STRENGTH: f64 = 10.0;

    /// `fluid.density`, kg/m³: fresh water.
    pub const DENSITY: f64 = 1000.0;
    /// `fluid.gravity`, m/s²: standard gravity, pointing down (−y).
    pub const GRAVITY: [f64; 2] = [0.0, -9.81];

    /// `particles.h_over_dx`, smoothing length over spacing (dimensionless). Provisional: the
    /// usual ISPH choice (≈ 1.3); to be measured with the solver.
    pub const H_OVER_DX: f64 = 1.3;
    /// `particles.kernel`. Provisional: Wendland C2 resists pairing at h/Δx ≥ 1.3; to be
    /// compared with the cubic spline.
    pub const KERNEL: KernelKind = KernelKind::WendlandC2;
    /// `particles.boundary_layers` is by default `max(MIN_BOUNDARY_LAYERS, ceil(2 h/Δx + R_I/Δx))`
    /// (layers of spacing): enough dummy layers to fill the kernel support 2h plus the Rankine
    /// radius R_I. This is the floor of that default.
    pub const MIN_BOUNDARY_LAYERS: usize = 2;

    /// `pressure.rankine_radius`, R_I/Δx (dimensionless). Provisional: the seed's value; to be
    /// measured with the solver.
    pub const RANKINE_RADIUS: f64 = 0.5;
    /// `pressure.integration_points`, M points on the Rankine circle. Provisional: to be
    /// measured (accuracy of the circle integral against cost).
    pub const INTEGRATION_POINTS: usize = 8;
    /// `pressure.gamma`, density-invariance blend γ (dimensionless), by default in proportion
    /// to the time-step factor: γ = `GAMMA_PER_CFL` × `time.cfl`, the seed's 0.1 at the
    /// default CFL 0.2. The density term removes a fraction of about γ of the density error a
    /// step, so it acts at a rate of about γ/Δt, and Δt is in proportion to C:
    /// * above the default CFL the error a step brings in grows with the step (the water moves
    ///   C h a step), and a fixed γ lets the steady compression grow with C. Measured
    ///   (`benches/results/gamma_cfl.md`): the d/40 solitary tank at CFL 0.4 collapsed at
    ///   t = 2.47 s with γ = 0.1 and runs to 9 s with 0.2;
    /// * below it a fixed γ corrects ever faster as the step shrinks. The Voronoi cells'
    ///   errors carry the particles' disorder, cell by cell, and at γ = 0.1 and CFL 0.1 their
    ///   correction became velocity noise: the d/5 solitary tank read a crest 39 % high at
    ///   the 2 m gauge and the a/80 square dam break's shifted front error rose to 0.209
    ///   (0.080 with the kernel-sum term). With γ = 0.05 they read −5.2 % and 0.096 (README,
    ///   *The density term's weight*). Until 2026-12-22 the seed's 0.1 was the floor.
    ///
    /// This is the weight of a step the case's rules set; a step cut shorter to land on a
    /// target takes it in proportion ([`crate::solver::Clock::gamma`]).
    pub const GAMMA_PER_CFL: f64 = 0.5;
    /// The seed's γ, where `time.cfl` is itself invalid (the case is refused then anyway).
    pub const GAMMA: f64 = 0.1;
    /// `pressure.smoothing`: MLS smoothing of the solved pressure of interior fluid particles
    /// before the corrector, as the MLPG_R code does (`PRESSURE_SMOOTH_SHA`). On by default:
    /// without it the hydrostatic tank develops an odd–even pressure pattern and a growing
    /// motion along the side walls (measured, see README).
    pub const PRESSURE_SMOOTHING: bool = true;
    /// `pressure.wall_condition`: seed Eq. 5 in the extrapolated form of Adami et al. (2012).
    /// Chosen by measurement on the hydrostatic tank: with the WLS normal-derivative rows the
    /// side-wall/free-surface corners develop a motion that grows by ×10 every 0.3 s; with
    /// the extrapolated rows the kinetic energy stays below 1e-4 ρgd³ for 2 s (README).
    pub const WALL_CONDITION: crate::case::WallCondition = crate::case::WallCondition::Extrapolated;
    /// `pressure.surface_condition`: p = 0 half a spacing beyond the surface particles. With
    /// p = 0 at their centres (the seed's condition) the hydrostatic pressure is ρgΔx/2 low
    /// everywhere (2 % at the probe of the resting tank at Δx = 10 mm; 0.004 % extrapolated).
    pub const SURFACE_CONDITION: crate::case::SurfaceCondition =
        crate::case::SurfaceCondition::Extrapolated;
    /// `pressure.density_measure`: Voronoi cells where they close. Measured on the hard cases
    /// (2026-12-22, README *Hard cases*): against the seed's kernel sum the water's area is
    /// kept 2–4× better (the 150° overhang 0.34 % against 1.31 %) and the energy made up falls
    /// 1.5–7× (the sloshing tank 6.3–7.1e-3 against 2.4e-2 of ρgΣVy); at the CI resolution the
    /// run-ups come within 1.2 % of the references (11.7 % above at 90° with the kernel sum)
    /// and the regular waves within 1 % of theory (2 %). It costs about 0.2 µs a particle-step
    /// (the predicted-density stage 3.5× the kernel sum's; the default square dam break 12 %
    /// slower).
    pub const DENSITY_MEASURE: crate::case::DensityMeasure = crate::case::DensityMeasure::Voronoi;
    /// `pressure.centre_term`. Provisional: MLPG_R practice (interpolated centre value).
    pub const CENTRE_TERM: CentreTerm = CentreTerm::Interpolated;
    /// `pressure.interpolation`. Provisional: MLS (first-order consistent) rather than Shepard.
    pub const INTERPOLATION: Interpolation = Interpolation::Mls;

    /// `pressure.free_surface.alpha`, five-condition density-ratio threshold (dimensionless).
    /// Provisional: the seed's 0.90.
    pub const FS_ALPHA: f64 = 0.9;
    /// `pressure.free_surface.offcentre`, five-condition off-centre threshold (dimensionless).
    /// Measured on the resting lattice (Wendland C2, h = 1.3Δx): 0.215 for the top layer, 0.008
    /// for the second, 0 below. 0.1 sits between them; the umbrella and slab tests then decide
    /// the candidates whose density ratio is above α. (0.2 let disordered surface particles
    /// through as interior, and their rows gave −160 kPa in the wide dam break.)
    pub const FS_OFFCENTRE: f64 = 0.1;
    /// `pressure.free_surface.sparse_count`, five-condition count threshold (particles).
    /// Provisional: the seed's 2.
    pub const FS_SPARSE_COUNT: usize = 2;
    /// `pressure.free_surface.threshold`, position-divergence threshold on ∇·r (2 inside the
    /// fluid in 2D). Provisional: Lee et al. (2008) use about 1.5.
    pub const FS_DIVERGENCE_THRESHOLD: f64 = 1.5;
    /// `[pressure.free_surface]` when absent. Provisional: the seed's five-condition detector
    /// with the thresholds above.
    pub const FREE_SURFACE: FreeSurfaceMethod = FreeSurfaceMethod::FiveCondition {
        alpha: FS_ALPHA,
        offcentre: FS_OFFCENTRE,
        sparse_count: FS_SPARSE_COUNT,
    };

    /// `solver.preconditioner`: `auto`, block ILU(0) below [`AMG_FROM`] rows and AMG from
    /// there (README, Speed: AMG against block ILU(0)).
    pub const PRECONDITIONER: Preconditioner = Preconditioner::Auto {
        amg_from: AMG_FROM,
        blocks: BLOCKS,
    };
    /// `solver.preconditioner` when `[solver]` is there without it: [`PRECONDITIONER`].
    pub const RAW_PRECONDITIONER: RawPreconditioner = RawPreconditioner::Auto;
    /// `preconditioner = "auto"`: AMG for systems of this many rows (one per particle) and
    /// more, block ILU(0) below. Over the developed slope flow on two threads (2026-12-22,
    /// `benches/results/amg_developed_flow.md`) block ILU(0)'s solve was 1.06× faster at
    /// 37 522 particles and AMG's 1.36× at 72 594; the break-even interpolates to about
    /// 41 000. (The step bench's first steps favour AMG from about 20 000.)
    pub const AMG_FROM: usize = 40_000;
    /// Diagonal blocks of `block_ilu0` (and of `auto` below [`AMG_FROM`]): one per core of
    /// the 2-core machine it was measured on. Block ILU(0): on two threads 3–30 % faster a
    /// step than ILU(0) from 5k to 200k particles (README, Speed), though 5–27 % slower on one.
    pub const BLOCKS: usize = 2;
    /// `solver.tolerance`, relative residual (dimensionless). Provisional.
    pub const TOLERANCE: f64 = 1e-8;
    /// `solver.max_iterations`. Provisional: generous for the systems of a few 10⁵ unknowns.
    pub const MAX_ITERATIONS: usize = 1000;
    /// `[solver]` when absent (method `bicgstab`). Provisional.
    pub const SOLVER: LinearSolverChoice = LinearSolverChoice::Bicgstab {
        preconditioner: PRECONDITIONER,
        tolerance: TOLERANCE,
        max_iterations: MAX_ITERATIONS,
    };

    /// `sensor.every`, steps between samples: every step.
    pub const SENSOR_EVERY: usize = 1;
    /// `sensor.origin_x` of a surge_front sensor, m: the left wall.
    pub const SURGE_ORIGIN_X: f64 = 0.0;
    /// `sensor.wall_x` of a column_height sensor, m: the left wall.
    pub const COLUMN_WALL_X: f64 = 0.0;
    /// `sensor.reference.time_scale` (s per file unit): the file is in seconds.
    pub const REFERENCE_TIME_SCALE: f64 = 1.0;
    /// `sensor.reference.value_scale` (SI per file unit): the file is in SI.
    pub const REFERENCE_VALUE_SCALE: f64 = 1.0;

    /// Tolerance, m, of the geometric containment checks (a body on a wall line is inside).
    pub const GEOMETRY_TOLERANCE: f64 = 1e-9;
    /// A fluid block must be at least this many spacings wide and high (a coarser one is not
    /// resolved: no interior particle has a full kernel support).
    pub const MIN_BLOCK_SPACINGS: f64 = 4.0;
    /// The tank must be at least this many spacings long and high.
    pub const MIN_TANK_SPACINGS: f64 = 8.0;
    /// Largest estimated particle count (fluid + boundary) a case may ask for.
    pub const MAX_PARTICLES: f64 = 5_000_000.0;
}

use defaults as d;

// ---------------------------------------------------------------------------------------------
// Checking helpers.

/// One end of an allowed interval.
#[derive(Clone, Copy)]
enum End {
    Unbounded,
    Open(f64),
    Closed(f64),
}

/// An allowed interval of finite numbers.
#[derive(Clone, Copy)]
struct Interval(End, End);

const ANY: Interval = Interval(End::Unbounded, End::Unbounded);
const POSITIVE: Interval = Interval(End::Open(0.0), End::Unbounded);
const NON_NEGATIVE: Interval = Interval(End::Closed(0.0), End::Unbounded);

const fn open_closed(lo: f64, hi: f64) -> Interval {
    Interval(End::Open(lo), End::Closed(hi))
}
const fn open(lo: f64, hi: f64) -> Interval {
    Interval(End::Open(lo), End::Open(hi))
}
const fn closed(lo: f64, hi: f64) -> Interval {
    Interval(End::Closed(lo), End::Closed(hi))
}
const fn closed_open(lo: f64, hi: f64) -> Interval {
    Interval(End::Closed(lo), End::Open(hi))
}

impl Interval {
    fn contains(self, v: f64) -> bool {
        let lo = match self.0 {
            End::Unbounded => true,
            End::Open(a) => v > a,
            End::Closed(a) => v >= a,
        };
        let hi = match self.1 {
            End::Unbounded => true,
            End::Open(b) => v < b,
            End::Closed(b) => v <= b,
        };
        v.is_finite() && lo && hi
    }

    /// "a finite number > 0", "a finite number in (0, 1]", ...
    fn describe(self, what: &str) -> String {
        let range = match (self.0, self.1) {
            (End::Unbounded, End::Unbounded) => String::new(),
            (End::Open(a), End::Unbounded) => format!(" > {a}"),
            (End::Closed(a), End::Unbounded) => format!(" >= {a}"),
            (End::Unbounded, End::Open(b)) => format!(" < {b}"),
            (End::Unbounded, End::Closed(b)) => format!(" <= {b}"),
            (lo, hi) => {
                let (l, a) = match lo {
                    End::Open(a) => ('(', a),
                    End::Closed(a) => ('[', a),
                    End::Unbounded => unreachable!(),
                };
                let (h, b) = match hi {
                    End::Open(b) => (')', b),
                    End::Closed(b) => (']', b),
                    End::Unbounded => unreachable!(),
                };
                format!(" in {l}{a}, {b}{h}")
            }
        };
        format!("{what}{range}")
    }
}

/// A float as written in a problem: Rust's shortest round-trip form (`0.01`, `1e-8`, `NaN`).
fn num(v: f64) -> String {
    format!("{v:?}")
}

fn nums(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", parts.join(", "))
}

fn quoted(s: &str) -> String {
    format!("{s:?}")
}

/// Collects problems.
#[derive(Default)]
struct Checker {
    problems: Vec<Problem>,
}

impl Checker {
    fn push(
        &mut self,
        path: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.problems.push(Problem {
            path: path.into(),
            value: value.into(),
            allowed: allowed.into(),
        });
    }

    /// `Some(v)` if `v` is finite and in `range`, else a problem.
    fn real(&mut self, path: &str, v: f64, range: Interval) -> Option<f64> {
        if range.contains(v) {
            Some(v)
        } else {
            self.push(path, num(v), range.describe("a finite number"));
            None
        }
    }

    /// `Some(v)` if `v` is an integer in `[lo, hi]` (`hi = None`: unbounded), else a problem.
    fn int(&mut self, path: &str, v: i64, lo: i64, hi: Option<i64>) -> Option<usize> {
        let ok = v >= lo && hi.is_none_or(|h| v <= h);
        match usize::try_from(v) {
            Ok(u) if ok => Some(u),
            _ => {
                let allowed = match hi {
                    Some(h) => format!("an integer in [{lo}, {h}]"),
                    None => format!("an integer >= {lo}"),
                };
                self.push(path, v.to_string(), allowed);
                None
            }
        }
    }

    /// `Some([a, b])` if `v` holds exactly two finite numbers, else a problem.
    fn pair(&mut self, path: &str, v: &[f64], what: &str) -> Option<[f64; 2]> {
        match v {
            [a, b] if a.is_finite() && b.is_finite() => Some([*a, *b]),
            _ => {
                self.push(path, nums(v), format!("two finite numbers {what}"));
                None
            }
        }
    }

    /// A value that must be absent (a key of another method).
    fn absent<T: ToString>(&mut self, path: &str, v: Option<T>, why: &str) {
        if let Some(v) = v {
            self.push(path, v.to_string(), format!("absent ({why})"));
        }
    }
}

fn is_name(s: &str, extra: &[char]) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || extra.contains(&c))
}

// ---------------------------------------------------------------------------------------------
// Validation.

/// `[wave_maker]`: the piston's rest position must be inside the tank, with room behind it for
/// its dummy layers and the stroke, and all the water in front of it.
fn wave_maker(
    c: &mut Checker,
    w: Option<&RawWaveMaker>,
    tank: Option<&Tank>,
    blocks: Option<&[Rect]>,
    base_dir: &Path,
) -> Option<Option<WaveMaker>> {
    let Some(w) = w else { return Some(None) };
    const P: &str = "wave_maker";
    let x = match w {
        RawWaveMaker::Goring { x, .. }
        | RawWaveMaker::Sinusoidal { x, .. }
        | RawWaveMaker::TimeSeries { x, .. } => *x,
    };
    let mut x = c.real(&format!("{P}.x"), x, ANY);
    if let (Some(xv), Some(t)) = (x, tank) {
        let b = t.bounds();
        if xv <= b.x[0] || xv >= b.x[1] {
            c.push(
                format!("{P}.x"),
                num(xv),
                format!("inside the tank's x-range ({}, {}) m", b.x[0], b.x[1]),
            );
            x = None;
        }
    }
    if let (Some(xv), Some(bl)) = (x, blocks) {
        for (i, b) in bl.iter().enumerate() {
            if b.x[0] < xv - d::GEOMETRY_TOLERANCE {
                c.push(
                    format!("fluid_block[{i}].x"),
                    nums(&b.x),
                    format!("in front of the wave maker (x0 >= wave_maker.x = {xv} m)"),
                );
            }
        }
    }
    let motion = match w {
        RawWaveMaker::Goring { height, depth, .. } => {
            let h = c.real(&format!("{P}.height"), *height, POSITIVE);
            let dd = c.real(&format!("{P}.depth"), *depth, POSITIVE);
            match (h, dd) {
                (Some(h), Some(dd)) if h / dd >= 0.8 => {
                    c.push(
                        format!("{P}.height"),
                        num(h),
                        format!(
                            "below 0.8 × depth ({} m): a solitary wave breaks above H/d ≈ 0.78",
                            0.8 * dd
                        ),
                    );
                    None
                }
                (Some(height), Some(depth)) => Some(PistonMotionSpec::Goring { height, depth }),
                _ => None,
            }
        }
        RawWaveMaker::Sinusoidal {
            amplitude,
            period,
            ramp,
            ..
        } => {
            let a = c.real(&format!("{P}.amplitude"), *amplitude, POSITIVE);
            let t = c.real(&format!("{P}.period"), *period, POSITIVE);
            let r = c.real(
                &format!("{P}.ramp"),
                ramp.unwrap_or(0.0),
                closed(0.0, f64::MAX),
            );
            match (a, t, r) {
                (Some(amplitude), Some(period), Some(ramp)) => Some(PistonMotionSpec::Sinusoidal {
                    amplitude,
                    period,
                    ramp,
                }),
                _ => None,
            }
        }
        RawWaveMaker::TimeSeries { file, .. } => {
            let path = base_dir.join(file);
            if path.is_file() {
                match crate::wavemaker::TimeSeries::from_csv_file(&path) {
                    Ok(ts) => {
                        let v = ts
                            .has_given_velocities()
                            .then(|| ts.knot_velocities().to_vec());
                        let samples = (0..ts.times().len())
                            .map(|k| (ts.times()[k], ts.positions()[k], v.as_ref().map(|v| v[k])))
                            .collect();
                        Some(PistonMotionSpec::TimeSeries {
                            file: path,
                            samples,
                        })
                    }
                    Err(e) => {
                        c.push(
                            format!("{P}.file"),
                            quoted(file),
                            format!("a valid piston time series ({e})"),
                        );
                        None
                    }
                }
            } else {
                c.push(
                    format!("{P}.file"),
                    quoted(file),
                    format!(
                        "an existing CSV file (relative to the case file: {} not found)",
                        path.display()
                    ),
                );
                None
            }
        }
    };
    Some(Some(WaveMaker {
        x: x?,
        motion: motion?,
    }))
}

/// Checks `raw` and builds the scene; relative reference paths are resolved against `base_dir`.
pub(super) fn validate(raw: RawCase, base_dir: &Path) -> Result<Scene, CaseError> {
    let mut c = Checker::default();

    if !is_name(&raw.name, &['-']) {
        c.push(
            "name",
            quoted(&raw.name),
            "a non-empty name of letters, digits, '_' and '-' ([A-Za-z0-9_-]+)",
        );
    }
    let time = time(&mut c, &raw.time);
    let fluid = fluid(&mut c, raw.fluid.as_ref());
    let pressure = pressure(&mut c, raw.pressure.as_ref(), time.as_ref().map(|t| t.cfl));
    let particles = particles(&mut c, &raw.particles, pressure.as_ref());
    let tank = tank(&mut c, &raw.tank);
    let blocks = fluid_blocks(&mut c, raw.fluid_block.as_deref(), tank.as_ref());
    let solver = solver(&mut c, raw.solver.as_ref());
    let effects = effects(&mut c, raw.effects.as_ref(), tank.as_ref());
    let sensors = sensors(&mut c, raw.sensor.as_deref(), tank.as_ref(), base_dir);
    let output = output(&mut c, raw.output.as_ref(), time.as_ref());
    let wave_maker = wave_maker(
        &mut c,
        raw.wave_maker.as_ref(),
        tank.as_ref(),
        blocks.as_deref(),
        base_dir,
    );
    if let (Some(p), Some(t), Some(b)) = (particles.as_ref(), tank.as_ref(), blocks.as_ref()) {
        resolution(&mut c, p, t, b);
    }

    let scene = (|| {
        Some(Scene {
            name: raw.name.clone(),
            description: raw.description.clone().unwrap_or_default(),
            time: time?,
            fluid: fluid?,
            particles: particles?,
            tank: tank?,
            fluid_blocks: blocks?,
            pressure: pressure?,
            solver: solver?,
            effects: effects?,
            sensors: sensors?,
            output: output?,
            wave_maker: wave_maker?,
            base_dir: base_dir.to_path_buf(),
        })
    })();
    match scene {
        Some(scene) if c.problems.is_empty() => Ok(scene),
        _ => {
            if c.problems.is_empty() {
                c.push(
                    "(case)",
                    "(valid)",
                    "buildable (internal error: no problem found)",
                );
            }
            Err(CaseError::new(c.problems))
        }
    }
}

fn time(c: &mut Checker, t: &RawTime) -> Option<TimeControl> {
    let end = c.real("time.end", t.end, POSITIVE);
    let cfl = c.real("time.cfl", t.cfl.unwrap_or(d::CFL), open_closed(0.0, 1.0));
    let dt_max = c.real("time.dt_max", t.dt_max.unwrap_or(d::DT_MAX), POSITIVE);
    let mut dt_min = c.real("time.dt_min", t.dt_min.unwrap_or(d::DT_MIN), POSITIVE);
    if let (Some(lo), Some(hi)) = (dt_min, dt_max)
        && lo >= hi
    {
        c.push(
            "time.dt_min",
            num(lo),
            format!("< time.dt_max = {}", num(hi)),
        );
        dt_min = None;
    }
    Some(TimeControl {
        end: end?,
        cfl: cfl?,
        dt_max: dt_max?,
        dt_min: dt_min?,
    })
}

fn fluid(c: &mut Checker, f: Option<&RawFluid>) -> Option<FluidProps> {
    let density = f.and_then(|f| f.density).unwrap_or(d::DENSITY);
    let density = c.real("fluid.density", density, POSITIVE);
    let gravity = match f.and_then(|f| f.gravity.as_deref()) {
        Some(g) => c.pair("fluid.gravity", g, "[gx, gy] in m/s^2"),
        None => Some(d::GRAVITY),
    };
    Some(FluidProps {
        density: density?,
        gravity: gravity?,
    })
}

fn particles(
    c: &mut Checker,
    p: &RawParticles,
    pressure: Option<&PressureScheme>,
) -> Option<Resolution> {
    let spacing = c.real("particles.spacing", p.spacing, POSITIVE);
    let h_over_dx = c.real(
        "particles.h_over_dx",
        p.h_over_dx.unwrap_or(d::H_OVER_DX),
        closed(1.0, 2.5),
    );
    let kernel = match p.kernel {
        None => d::KERNEL,
        Some(RawKernel::WendlandC2) => KernelKind::WendlandC2,
        Some(RawKernel::CubicSpline) => KernelKind::CubicSpline,
    };
    let boundary_layers = match p.boundary_layers {
        Some(n) => c.int("particles.boundary_layers", n, 1, Some(8)),
        None => h_over_dx
            .zip(pressure)
            .map(|(h, pr)| default_boundary_layers(h, pr.rankine_radius)),
    };
    Some(Resolution {
        spacing: spacing?,
        h_over_dx: h_over_dx?,
        kernel,
        boundary_layers: boundary_layers?,
    })
}

/// `max(MIN_BOUNDARY_LAYERS, ceil(2 h/Δx + R_I/Δx))`: layers to cover the kernel support 2h
/// plus the Rankine radius R_I.
fn default_boundary_layers(h_over_dx: f64, rankine_radius: f64) -> usize {
    let cover = (2.0 * h_over_dx + rankine_radius - 1e-9).ceil();
    (cover as usize).max(d::MIN_BOUNDARY_LAYERS)
}

fn tank(c: &mut Checker, t: &RawTank) -> Option<Tank> {
    match *t {
        RawTank::Box { length, height } => {
            let length = c.real("tank.length", length, POSITIVE);
            let height = c.real("tank.height", height, POSITIVE);
            Some(Tank::Box {
                length: length?,
                height: height?,
            })
        }
        RawTank::Slope {
            length,
            height,
            angle,
        } => {
            let length = c.real("tank.length", length, POSITIVE);
            let height = c.real("tank.height", height, POSITIVE);
            let angle = c.real("tank.angle", angle, open(0.0, 180.0));
            let (length, height, angle) = (length?, height?, angle?);
            // an overhang must not reach back over the left wall
            let reach = height / angle.to_radians().tan();
            if length + reach <= 0.0 {
                c.push("tank.angle", num(angle), format!("an overhang that stays right of the left wall (at {angle}° it reaches back {:.3} m over a {length} m bed)", -reach));
                return None;
            }
            Some(Tank::Slope {
                length,
                height,
                angle,
            })
        }
    }
}

fn rect_text(r: &Rect) -> String {
    format!("{{ x = {}, y = {} }}", nums(&r.x), nums(&r.y))
}

fn inside(r: &Rect, bounds: &Rect) -> bool {
    let tol = d::GEOMETRY_TOLERANCE;
    r.x[0] >= bounds.x[0] - tol
        && r.x[1] <= bounds.x[1] + tol
        && r.y[0] >= bounds.y[0] - tol
        && r.y[1] <= bounds.y[1] + tol
}

fn bounds_text(b: &Rect) -> String {
    format!("[{}, {}] x [{}, {}] m", b.x[0], b.x[1], b.y[0], b.y[1])
}

fn fluid_blocks(
    c: &mut Checker,
    blocks: Option<&[RawFluidBlock]>,
    tank: Option<&Tank>,
) -> Option<Vec<Rect>> {
    let blocks = blocks.unwrap_or_default();
    if blocks.is_empty() {
        c.push(
            "fluid_block",
            "(none)",
            "at least one fluid block (no fluid): add a [[fluid_block]] with x = [x0, x1], \
             y = [y0, y1]",
        );
        return None;
    }
    let mut out = Some(Vec::with_capacity(blocks.len()));
    for (i, b) in blocks.iter().enumerate() {
        let mut axis = |name: &str, v: &[f64]| {
            let path = format!("fluid_block[{i}].{name}");
            let pair = c.pair(
                &path,
                v,
                &format!("[{name}0, {name}1] with {name}0 < {name}1"),
            )?;
            if pair[0] < pair[1] {
                Some(pair)
            } else {
                c.push(
                    path,
                    nums(v),
                    format!("[{name}0, {name}1] with {name}0 < {name}1"),
                );
                None
            }
        };
        let x = axis("x", &b.x);
        let y = axis("y", &b.y);
        let rect = x.zip(y).map(|(x, y)| Rect { x, y });
        if let (Some(r), Some(t)) = (rect.as_ref(), tank)
            && !inside(r, &t.bounds())
        {
            c.push(
                format!("fluid_block[{i}]"),
                rect_text(r),
                format!(
                    "inside the tank {} (a body outside the tank)",
                    bounds_text(&t.bounds())
                ),
            );
            out = None;
        }
        match (rect, out.as_mut()) {
            (Some(r), Some(v)) => v.push(r),
            _ => out = None,
        }
    }
    out
}

/// Spacing against the geometry: blocks and tank resolved, particle count bounded.
fn resolution(c: &mut Checker, p: &Resolution, tank: &Tank, blocks: &[Rect]) {
    let dx = p.spacing;
    let eps = 1e-9;
    let min_b = d::MIN_BLOCK_SPACINGS;
    for (i, b) in blocks.iter().enumerate() {
        let nx = (b.x[1] - b.x[0]) / dx;
        let ny = (b.y[1] - b.y[0]) / dx;
        if nx < min_b - eps || ny < min_b - eps {
            let finest = (b.x[1] - b.x[0]).min(b.y[1] - b.y[0]) / min_b;
            c.push(
                "particles.spacing",
                num(dx),
                format!(
                    "<= {} m so that fluid_block[{i}] is at least {min_b} spacings in x and in y \
                     (spacing too coarse for the geometry: it is {nx:.1} x {ny:.1} spacings)",
                    num(finest)
                ),
            );
        }
    }
    let b = tank.bounds();
    let (length, height) = (b.x[1] - b.x[0], b.y[1] - b.y[0]);
    let (nl, nh) = (length / dx, height / dx);
    let min_t = d::MIN_TANK_SPACINGS;
    if nl < min_t - eps || nh < min_t - eps {
        c.push(
            "particles.spacing",
            num(dx),
            format!(
                "<= {} m so that the tank is at least {min_t} spacings long and high \
                 (spacing too coarse for the geometry: it is {nl:.1} x {nh:.1} spacings)",
                num(length.min(height) / min_t)
            ),
        );
    }
    let n = estimated_particles(p, tank, blocks);
    if n > d::MAX_PARTICLES {
        // Both terms scale as 1/dx² or slower, so scaling dx by sqrt(n / max) is enough.
        let coarsest = dx * (n / d::MAX_PARTICLES).sqrt();
        c.push(
            "particles.spacing",
            num(dx),
            format!(
                ">= {coarsest:.3e} m (too fine: an estimated {n:.0} particles, at most {})",
                d::MAX_PARTICLES
            ),
        );
    }
}

/// Fluid particles (block area / Δx², overlaps counted twice) plus the boundary layers behind
/// the bottom and the two side walls.
fn estimated_particles(p: &Resolution, tank: &Tank, blocks: &[Rect]) -> f64 {
    let dx = p.spacing;
    let fluid: f64 = blocks
        .iter()
        .map(|b| (b.x[1] - b.x[0]) * (b.y[1] - b.y[0]) / (dx * dx))
        .sum();
    let b = tank.bounds();
    let layers = p.boundary_layers as f64;
    let (length, height) = (b.x[1] - b.x[0], b.y[1] - b.y[0]);
    let wall = (length + 2.0 * layers * dx) + 2.0 * height;
    fluid + layers * wall / dx
}

/// `cfl`: the run's `time.cfl` (when valid), on which the default γ depends.
fn pressure(c: &mut Checker, p: Option<&RawPressure>, cfl: Option<f64>) -> Option<PressureScheme> {
    let get = |f: fn(&RawPressure) -> Option<f64>, default| p.and_then(f).unwrap_or(default);
    let rankine_radius = c.real(
        "pressure.rankine_radius",
        get(|p| p.rankine_radius, d::RANKINE_RADIUS),
        open_closed(0.0, 1.0),
    );
    let integration_points = match p.and_then(|p| p.integration_points) {
        Some(m) => c.int("pressure.integration_points", m, 4, Some(64)),
        None => Some(d::INTEGRATION_POINTS),
    };
    let gamma = c.real(
        "pressure.gamma",
        get(|p| p.gamma, cfl.map_or(d::GAMMA, |c| d::GAMMA_PER_CFL * c)),
        closed_open(0.0, 1.0),
    );
    let centre_term = match p.and_then(|p| p.centre_term) {
        None => d::CENTRE_TERM,
        Some(RawCentreTerm::Interpolated) => CentreTerm::Interpolated,
        Some(RawCentreTerm::Particle) => CentreTerm::Particle,
    };
    let interpolation = match p.and_then(|p| p.interpolation) {
        None => d::INTERPOLATION,
        Some(RawInterpolation::Mls) => Interpolation::Mls,
        Some(RawInterpolation::MlsQuadratic) => Interpolation::MlsQuadratic,
        Some(RawInterpolation::Shepard) => Interpolation::Shepard,
    };
    let free_surface = match p.and_then(|p| p.free_surface.as_ref()) {
        None => Some(d::FREE_SURFACE),
        Some(fs) => free_surface(c, fs),
    };
    Some(PressureScheme {
        rankine_radius: rankine_radius?,
        integration_points: integration_points?,
        gamma: gamma?,
        centre_term,
        interpolation,
        free_surface: free_surface?,
        smoothing: p.and_then(|p| p.smoothing).unwrap_or(d::PRESSURE_SMOOTHING),
        wall_condition: p
            .and_then(|p| p.wall_condition)
            .unwrap_or(d::WALL_CONDITION),
        surface_condition: p
            .and_then(|p| p.surface_condition)
            .unwrap_or(d::SURFACE_CONDITION),
        density_measure: p
            .and_then(|p| p.density_measure)
            .unwrap_or(d::DENSITY_MEASURE),
    })
}

fn free_surface(c: &mut Checker, fs: &RawFreeSurface) -> Option<FreeSurfaceMethod> {
    const P: &str = "pressure.free_surface";
    match fs.method.unwrap_or(RawFreeSurfaceMethod::FiveCondition) {
        RawFreeSurfaceMethod::FiveCondition => {
            let why = "a position_divergence key; method is five_condition";
            c.absent(&format!("{P}.threshold"), fs.threshold.map(num), why);
            let alpha = c.real(
                &format!("{P}.alpha"),
                fs.alpha.unwrap_or(d::FS_ALPHA),
                open(0.0, 1.0),
            );
            let offcentre = c.real(
                &format!("{P}.offcentre"),
                fs.offcentre.unwrap_or(d::FS_OFFCENTRE),
                open(0.0, 1.0),
            );
            let sparse_count = match fs.sparse_count {
                Some(n) => c.int(&format!("{P}.sparse_count"), n, 0, Some(20)),
                None => Some(d::FS_SPARSE_COUNT),
            };
            if fs.threshold.is_some() {
                return None;
            }
            Some(FreeSurfaceMethod::FiveCondition {
                alpha: alpha?,
                offcentre: offcentre?,
                sparse_count: sparse_count?,
            })
        }
        RawFreeSurfaceMethod::PositionDivergence => {
            let why = "a five_condition key; method is position_divergence";
            c.absent(&format!("{P}.alpha"), fs.alpha.map(num), why);
            c.absent(&format!("{P}.offcentre"), fs.offcentre.map(num), why);
            c.absent(&format!("{P}.sparse_count"), fs.sparse_count, why);
            let threshold = c.real(
                &format!("{P}.threshold"),
                fs.threshold.unwrap_or(d::FS_DIVERGENCE_THRESHOLD),
                open(0.0, 2.0),
            );
            if fs.alpha.is_some() || fs.offcentre.is_some() || fs.sparse_count.is_some() {
                return None;
            }
            Some(FreeSurfaceMethod::PositionDivergence {
                threshold: threshold?,
            })
        }
    }
}

fn solver(c: &mut Checker, s: Option<&RawSolver>) -> Option<LinearSolverChoice> {
    let Some(s) = s else {
        return Some(d::SOLVER);
    };
    match s.method.unwrap_or(RawSolverMethod::Bicgstab) {
        RawSolverMethod::Lu => {
            let why = "a bicgstab-only key; method is lu";
            let pre = s.preconditioner.map(|p| match p {
                RawPreconditioner::Jacobi => "\"jacobi\"",
                RawPreconditioner::Ilu0 => "\"ilu0\"",
                RawPreconditioner::BlockIlu0 => "\"block_ilu0\"",
                RawPreconditioner::Amg => "\"amg\"",
                RawPreconditioner::Auto => "\"auto\"",
            });
            c.absent("solver.preconditioner", pre, why);
            c.absent("solver.tolerance", s.tolerance.map(num), why);
            c.absent("solver.max_iterations", s.max_iterations, why);
            c.absent("solver.blocks", s.blocks, why);
            let clean = s.preconditioner.is_none()
                && s.tolerance.is_none()
                && s.max_iterations.is_none()
                && s.blocks.is_none();
            clean.then_some(LinearSolverChoice::Lu)
        }
        RawSolverMethod::Bicgstab => {
            let raw = s.preconditioner.unwrap_or(d::RAW_PRECONDITIONER);
            if !matches!(raw, RawPreconditioner::BlockIlu0 | RawPreconditioner::Auto)
                && s.blocks.is_some()
            {
                c.absent(
                    "solver.blocks",
                    s.blocks,
                    "a key of block_ilu0 and auto only; the preconditioner is neither",
                );
                return None;
            }
            let blocks = match s.blocks {
                Some(b) => c.int("solver.blocks", b, 2, Some(1024)),
                None => Some(d::BLOCKS),
            };
            let preconditioner = match raw {
                RawPreconditioner::Jacobi => Preconditioner::Jacobi,
                RawPreconditioner::Ilu0 => Preconditioner::Ilu0,
                RawPreconditioner::Amg => Preconditioner::Amg,
                RawPreconditioner::BlockIlu0 => Preconditioner::BlockIlu0 { blocks: blocks? },
                RawPreconditioner::Auto => Preconditioner::Auto {
                    amg_from: d::AMG_FROM,
                    blocks: blocks?,
                },
            };
            let tolerance = c.real(
                "solver.tolerance",
                s.tolerance.unwrap_or(d::TOLERANCE),
                open(0.0, 1.0),
            );
            let max_iterations = match s.max_iterations {
                Some(n) => c.int("solver.max_iterations", n, 1, None),
                None => Some(d::MAX_ITERATIONS),
            };
            Some(LinearSolverChoice::Bicgstab {
                preconditioner,
                tolerance: tolerance?,
                max_iterations: max_iterations?,
            })
        }
    }
}

fn effects(c: &mut Checker, e: Option<&RawEffects>, tank: Option<&Tank>) -> Option<Effects> {
    let Some(e) = e else {
        return Some(Effects::default());
    };
    let viscosity = match e.viscosity {
        None => Some(None),
        Some(RawViscosity::Laminar { nu }) => c
            .real("effects.viscosity.nu", nu, POSITIVE)
            .map(|nu| Some(Viscosity { nu })),
    };
    let shifting = match e.shifting {
        None => Some(None),
        Some(RawShifting::Lind2012 { coefficient }) => c
            .real(
                "effects.shifting.coefficient",
                coefficient,
                open_closed(0.0, 20.0),
            )
            .map(|coefficient| Some(Shifting { coefficient })),
    };
    let collision = match e.collision {
        None => Some(None),
        Some(RawCollision::MaZhou2009 {
            distance,
            restitution,
        }) => {
            let d = c.real(
                "effects.collision.distance",
                distance.unwrap_or(0.5),
                open_closed(0.0, 1.0),
            );
            let e = c.real(
                "effects.collision.restitution",
                restitution.unwrap_or(1.0),
                closed(0.0, 1.0),
            );
            match (d, e) {
                (Some(distance), Some(restitution)) => Some(Some(Collision {
                    distance,
                    restitution,
                })),
                _ => None,
            }
        }
    };
    let damping = match e.damping {
        None => Some(None),
        Some(RawDamping::Sponge {
            x_start,
            x_end,
            strength,
        }) => {
            let within = tank.map_or(ANY, |t| closed(t.bounds().x[0], t.bounds().x[1]));
            let a = c.real("effects.damping.x_start", x_start, within);
            let b = c.real("effects.damping.x_end", x_end, within);
            let s = c.real(
                "effects.damping.strength",
                strength.unwrap_or(d::DAMPING_STRENGTH),
                POSITIVE,
            );
            match (a, b, s) {
                (Some(x_start), Some(x_end), Some(strength)) if x_start < x_end => {
                    Some(Some(Damping {
                        x_start,
                        x_end,
                        strength,
                    }))
                }
                (Some(a), Some(_), Some(_)) => {
                    c.push(
                        "effects.damping.x_end",
                        num(x_end),
                        format!("a position beyond x_start = {} m", num(a)),
                    );
                    None
                }
                _ => None,
            }
        }
    };
    let tank_motion = match e.tank_motion {
        None => Some(None),
        Some(RawTankMotion::Sway { amplitude, period }) => {
            let a = c.real("effects.tank_motion.amplitude", amplitude, POSITIVE);
            let t = c.real("effects.tank_motion.period", period, POSITIVE);
            match (a, t) {
                (Some(amplitude), Some(period)) => Some(Some(TankMotion { amplitude, period })),
                _ => None,
            }
        }
    };
    Some(Effects {
        viscosity: viscosity?,
        shifting: shifting?,
        collision: collision?,
        damping: damping?,
        tank_motion: tank_motion?,
    })
}

fn sensors(
    c: &mut Checker,
    sensors: Option<&[RawSensor]>,
    tank: Option<&Tank>,
    base_dir: &Path,
) -> Option<Vec<SensorSpec>> {
    let mut out = Some(Vec::new());
    let mut names: HashMap<&str, usize> = HashMap::new();
    for (i, s) in sensors.unwrap_or_default().iter().enumerate() {
        let p = format!("sensor[{i}]");
        let (name, every, reference) = match s {
            RawSensor::SurgeFront {
                name,
                every,
                reference,
                ..
            }
            | RawSensor::ColumnHeight {
                name,
                every,
                reference,
                ..
            }
            | RawSensor::PressureProbe {
                name,
                every,
                reference,
                ..
            }
            | RawSensor::WaveGauge {
                name,
                every,
                reference,
                ..
            }
            | RawSensor::WallPressure {
                name,
                every,
                reference,
                ..
            }
            | RawSensor::RunUp {
                name,
                every,
                reference,
            } => (name, every, reference),
        };
        let mut ok = true;
        if !is_name(name, &[]) {
            c.push(
                format!("{p}.name"),
                quoted(name),
                "a non-empty name of letters, digits and '_' ([A-Za-z0-9_]+)",
            );
            ok = false;
        } else if let Some(first) = names.get(name.as_str()) {
            c.push(
                format!("{p}.name"),
                quoted(name),
                format!("unique (a duplicate sensor name: sensor[{first}] is also {name:?})"),
            );
            ok = false;
        } else {
            names.insert(name, i);
        }
        let every = match every {
            Some(n) => c.int(&format!("{p}.every"), *n, 1, None),
            None => Some(d::SENSOR_EVERY),
        };
        let bounds = tank.map(Tank::bounds);
        let tol = d::GEOMETRY_TOLERANCE;
        let mut along_x = |key: &str, x: f64| {
            let path = format!("{p}.{key}");
            let x = c.real(&path, x, ANY)?;
            match bounds {
                Some(b) if x < b.x[0] - tol || x > b.x[1] + tol => {
                    c.push(
                        path,
                        num(x),
                        format!("within the tank's x-range [{}, {}] m", b.x[0], b.x[1]),
                    );
                    None
                }
                _ => Some(x),
            }
        };
        let kind = match s {
            RawSensor::SurgeFront { origin_x, .. } => {
                along_x("origin_x", origin_x.unwrap_or(d::SURGE_ORIGIN_X))
                    .map(|origin_x| SensorKind::SurgeFront { origin_x })
            }
            RawSensor::ColumnHeight { wall_x, .. } => {
                along_x("wall_x", wall_x.unwrap_or(d::COLUMN_WALL_X))
                    .map(|wall_x| SensorKind::ColumnHeight { wall_x })
            }
            RawSensor::WaveGauge { x, .. } => along_x("x", *x).map(|x| SensorKind::WaveGauge { x }),
            RawSensor::WallPressure { depth, .. } => {
                if !matches!(tank, Some(Tank::Slope { .. })) {
                    c.push(
                        format!("{p}.kind"),
                        quoted("wall_pressure"),
                        "a sensor of a tank with a slope (tank.kind = \"slope\")",
                    );
                    None
                } else {
                    c.real(&format!("{p}.depth"), *depth, POSITIVE)
                        .map(|depth| SensorKind::WallPressure { depth })
                }
            }
            RawSensor::RunUp { .. } => {
                if !matches!(tank, Some(Tank::Slope { .. })) {
                    c.push(
                        format!("{p}.kind"),
                        quoted("run_up"),
                        "a sensor of a tank with a slope (tank.kind = \"slope\")",
                    );
                    None
                } else {
                    Some(SensorKind::RunUp)
                }
            }
            RawSensor::PressureProbe { position, .. } => {
                let path = format!("{p}.position");
                match (c.pair(&path, position, "[x, y] in m"), bounds) {
                    (Some(pos), Some(b))
                        if pos[0] < b.x[0] - tol
                            || pos[0] > b.x[1] + tol
                            || pos[1] < b.y[0] - tol
                            || pos[1] > b.y[1] + tol =>
                    {
                        c.push(
                            path,
                            nums(&pos),
                            format!("inside the tank {} (wall lines included)", bounds_text(&b)),
                        );
                        None
                    }
                    (pos, _) => pos.map(|position| SensorKind::PressureProbe { position }),
                }
            }
        };
        let reference = match reference {
            None => Some(None),
            Some(r) => reference_spec(c, &format!("{p}.reference"), r, base_dir).map(Some),
        };
        match (ok, kind, every, reference, out.as_mut()) {
            (true, Some(kind), Some(every), Some(reference), Some(v)) => v.push(SensorSpec {
                name: name.clone(),
                kind,
                every,
                reference,
            }),
            _ => out = None,
        }
    }
    out
}

fn reference_spec(
    c: &mut Checker,
    p: &str,
    r: &RawReference,
    base_dir: &Path,
) -> Option<Reference> {
    let time_scale = c.real(
        &format!("{p}.time_scale"),
        r.time_scale.unwrap_or(d::REFERENCE_TIME_SCALE),
        POSITIVE,
    );
    let value_scale = r.value_scale.unwrap_or(d::REFERENCE_VALUE_SCALE);
    let value_scale = if value_scale.is_finite() && value_scale != 0.0 {
        Some(value_scale)
    } else {
        c.push(
            format!("{p}.value_scale"),
            num(value_scale),
            "a finite number != 0",
        );
        None
    };
    let joined = base_dir.join(&r.file);
    let file = if joined.is_file() {
        // Absolute, so the resolved case loads from anywhere.
        Some(std::fs::canonicalize(&joined).unwrap_or(joined))
    } else {
        c.push(
            format!("{p}.file"),
            quoted(&r.file),
            format!(
                "an existing file, relative to the case file's directory ({} not found)",
                joined.display()
            ),
        );
        None
    };
    let mut columns_ok = true;
    if let Some(file) = file.as_ref() {
        match csv_header(file) {
            Ok(header) => {
                for (key, column) in [
                    ("time_column", &r.time_column),
                    ("value_column", &r.value_column),
                ] {
                    if !header.iter().any(|h| h == column) {
                        c.push(
                            format!("{p}.{key}"),
                            quoted(column),
                            format!("a column of {}: one of {}", r.file, header.join(", ")),
                        );
                        columns_ok = false;
                    }
                }
            }
            Err(why) => {
                c.push(
                    format!("{p}.file"),
                    quoted(&r.file),
                    format!("a CSV file with a header line ({why})"),
                );
                columns_ok = false;
            }
        }
    }
    let label = r.label.clone().unwrap_or_else(|| {
        Path::new(&r.file)
            .file_stem()
            .map_or_else(|| r.file.clone(), |s| s.to_string_lossy().into_owned())
    });
    if !columns_ok {
        return None;
    }
    Some(Reference {
        file: file?,
        time_column: r.time_column.clone(),
        value_column: r.value_column.clone(),
        time_scale: time_scale?,
        value_scale: value_scale?,
        label,
    })
}

/// The column names of a reference CSV: its first line that is neither blank nor a `#` comment.
fn csv_header(file: &Path) -> Result<Vec<String>, String> {
    let f = std::fs::File::open(file).map_err(|e| e.to_string())?;
    for line in std::io::BufReader::new(f).lines() {
        let line = line.map_err(|e| e.to_string())?;
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        return Ok(l
            .split(',')
            .map(|h| h.trim().trim_matches('"').to_owned())
            .collect());
    }
    Err("no header line found".into())
}

fn output(
    c: &mut Checker,
    o: Option<&RawOutput>,
    time: Option<&TimeControl>,
) -> Option<OutputSpec> {
    let snapshots = o.and_then(|o| o.snapshots.as_deref()).unwrap_or_default();
    let mut ok = true;
    for (k, &t) in snapshots.iter().enumerate() {
        let path = format!("output.snapshots[{k}]");
        let fine = match time {
            // (the bound named: a run shortened with `--set time.end=…` trips on this)
            Some(tc) if t.is_finite() && t > tc.end && t >= 0.0 => {
                c.push(
                    &path,
                    num(t),
                    format!(
                        "a time within the run, in [0, time.end = {}] (shorten or clear the \
                         list, e.g. --set 'output.snapshots=[]')",
                        num(tc.end)
                    ),
                );
                false
            }
            Some(tc) => c.real(&path, t, closed(0.0, tc.end)).is_some(),
            None => c.real(&path, t, NON_NEGATIVE).is_some(),
        };
        ok &= fine;
    }
    let mut snapshots = snapshots.to_vec();
    snapshots.sort_by(f64::total_cmp);
    ok.then_some(OutputSpec { snapshots })
}

// ---------------------------------------------------------------------------------------------
// Scene → raw, for printing the resolved case.

/// The scene in the case-file format with every default written out (it validates back to an
/// equal scene).
pub(super) fn unresolve(s: &Scene) -> RawCase {
    let (free_surface, pressure) = (s.pressure.free_surface, &s.pressure);
    let free_surface = match free_surface {
        FreeSurfaceMethod::FiveCondition {
            alpha,
            offcentre,
            sparse_count,
        } => RawFreeSurface {
            method: Some(RawFreeSurfaceMethod::FiveCondition),
            alpha: Some(alpha),
            offcentre: Some(offcentre),
            sparse_count: Some(sparse_count as i64),
            threshold: None,
        },
        FreeSurfaceMethod::PositionDivergence { threshold } => RawFreeSurface {
            method: Some(RawFreeSurfaceMethod::PositionDivergence),
            alpha: None,
            offcentre: None,
            sparse_count: None,
            threshold: Some(threshold),
        },
    };
    let solver = match s.solver {
        LinearSolverChoice::Lu => RawSolver {
            method: Some(RawSolverMethod::Lu),
            preconditioner: None,
            tolerance: None,
            max_iterations: None,
            blocks: None,
        },
        LinearSolverChoice::Bicgstab {
            preconditioner,
            tolerance,
            max_iterations,
        } => RawSolver {
            method: Some(RawSolverMethod::Bicgstab),
            preconditioner: Some(match preconditioner {
                Preconditioner::Jacobi => RawPreconditioner::Jacobi,
                Preconditioner::Ilu0 => RawPreconditioner::Ilu0,
                Preconditioner::BlockIlu0 { .. } => RawPreconditioner::BlockIlu0,
                Preconditioner::Amg => RawPreconditioner::Amg,
                Preconditioner::Auto { .. } => RawPreconditioner::Auto,
            }),
            tolerance: Some(tolerance),
            max_iterations: Some(max_iterations as i64),
            blocks: match preconditioner {
                Preconditioner::BlockIlu0 { blocks } | Preconditioner::Auto { blocks, .. } => {
                    Some(blocks as i64)
                }
                _ => None,
            },
        },
    };
    let sensors = s
        .sensors
        .iter()
        .map(|sn| {
            let name = sn.name.clone();
            let every = Some(sn.every as i64);
            let reference = sn.reference.as_ref().map(|r| RawReference {
                file: path_text(&r.file),
                time_column: r.time_column.clone(),
                value_column: r.value_column.clone(),
                time_scale: Some(r.time_scale),
                value_scale: Some(r.value_scale),
                label: Some(r.label.clone()),
            });
            match sn.kind {
                SensorKind::SurgeFront { origin_x } => RawSensor::SurgeFront {
                    name,
                    every,
                    origin_x: Some(origin_x),
                    reference,
                },
                SensorKind::ColumnHeight { wall_x } => RawSensor::ColumnHeight {
                    name,
                    every,
                    wall_x: Some(wall_x),
                    reference,
                },
                SensorKind::PressureProbe { position } => RawSensor::PressureProbe {
                    name,
                    every,
                    position: position.to_vec(),
                    reference,
                },
                SensorKind::WaveGauge { x } => RawSensor::WaveGauge {
                    name,
                    every,
                    x,
                    reference,
                },
                SensorKind::WallPressure { depth } => RawSensor::WallPressure {
                    name,
                    every,
                    depth,
                    reference,
                },
                SensorKind::RunUp => RawSensor::RunUp {
                    name,
                    every,
                    reference,
                },
            }
        })
        .collect();
    RawCase {
        name: s.name.clone(),
        description: Some(s.description.clone()),
        time: RawTime {
            end: s.time.end,
            cfl: Some(s.time.cfl),
            dt_max: Some(s.time.dt_max),
            dt_min: Some(s.time.dt_min),
        },
        fluid: Some(RawFluid {
            density: Some(s.fluid.density),
            gravity: Some(s.fluid.gravity.to_vec()),
        }),
        particles: RawParticles {
            spacing: s.particles.spacing,
            h_over_dx: Some(s.particles.h_over_dx),
            kernel: Some(match s.particles.kernel {
                KernelKind::WendlandC2 => RawKernel::WendlandC2,
                KernelKind::CubicSpline => RawKernel::CubicSpline,
            }),
            boundary_layers: Some(s.particles.boundary_layers as i64),
        },
        tank: match s.tank {
            Tank::Box { length, height } => RawTank::Box { length, height },
            Tank::Slope {
                length,
                height,
                angle,
            } => RawTank::Slope {
                length,
                height,
                angle,
            },
        },
        fluid_block: Some(
            s.fluid_blocks
                .iter()
                .map(|b| RawFluidBlock {
                    x: b.x.to_vec(),
                    y: b.y.to_vec(),
                })
                .collect(),
        ),
        pressure: Some(RawPressure {
            rankine_radius: Some(pressure.rankine_radius),
            integration_points: Some(pressure.integration_points as i64),
            gamma: Some(pressure.gamma),
            centre_term: Some(match pressure.centre_term {
                CentreTerm::Interpolated => RawCentreTerm::Interpolated,
                CentreTerm::Particle => RawCentreTerm::Particle,
            }),
            interpolation: Some(match pressure.interpolation {
                Interpolation::Mls => RawInterpolation::Mls,
                Interpolation::MlsQuadratic => RawInterpolation::MlsQuadratic,
                Interpolation::Shepard => RawInterpolation::Shepard,
            }),
            free_surface: Some(free_surface),
            smoothing: Some(pressure.smoothing),
            wall_condition: Some(pressure.wall_condition),
            surface_condition: Some(pressure.surface_condition),
            density_measure: Some(pressure.density_measure),
        }),
        solver: Some(solver),
        effects: Some(RawEffects {
            viscosity: s
                .effects
                .viscosity
                .map(|v| RawViscosity::Laminar { nu: v.nu }),
            shifting: s.effects.shifting.map(|sh| RawShifting::Lind2012 {
                coefficient: sh.coefficient,
            }),
            collision: s.effects.collision.map(|c| RawCollision::MaZhou2009 {
                distance: Some(c.distance),
                restitution: Some(c.restitution),
            }),
            damping: s.effects.damping.map(|d| RawDamping::Sponge {
                x_start: d.x_start,
                x_end: d.x_end,
                strength: Some(d.strength),
            }),
            tank_motion: s.effects.tank_motion.map(|m| RawTankMotion::Sway {
                amplitude: m.amplitude,
                period: m.period,
            }),
        }),
        sensor: (!s.sensors.is_empty()).then_some(sensors),
        output: Some(RawOutput {
            snapshots: Some(s.output.snapshots.clone()),
        }),
        wave_maker: s.wave_maker.as_ref().map(|w| match &w.motion {
            PistonMotionSpec::Goring { height, depth } => RawWaveMaker::Goring {
                x: w.x,
                height: *height,
                depth: *depth,
            },
            PistonMotionSpec::Sinusoidal {
                amplitude,
                period,
                ramp,
            } => RawWaveMaker::Sinusoidal {
                x: w.x,
                amplitude: *amplitude,
                period: *period,
                ramp: Some(*ramp),
            },
            PistonMotionSpec::TimeSeries { file, .. } => RawWaveMaker::TimeSeries {
                x: w.x,
                file: path_text(file),
            },
        }),
    }
}

fn path_text(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}
