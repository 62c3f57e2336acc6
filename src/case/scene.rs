//! The validated scene: the only form of a case the solver ever sees.
//!
//! Every value here has been range-checked by [`super::validate`]; the fields are public for
//! reading, but a `Scene` can only be built by validating a raw case (its constructor is
//! crate-private), so holding one means holding a runnable scene. SI units throughout.

use serde::Serialize;
use std::path::PathBuf;

/// A runnable, validated scene.
#[derive(Debug, Clone, Serialize)]
pub struct Scene {
    pub name: String,
    pub description: String,
    pub time: TimeControl,
    pub fluid: FluidProps,
    pub particles: Resolution,
    pub tank: Tank,
    /// Rectangles of water at rest at t = 0 (at least one).
    pub fluid_blocks: Vec<Rect>,
    pub pressure: PressureScheme,
    pub solver: LinearSolverChoice,
    pub effects: Effects,
    pub sensors: Vec<SensorSpec>,
    pub output: OutputSpec,
    /// The piston wave maker, when the scene has one.
    pub wave_maker: Option<WaveMaker>,
    /// Directory the case file was read from; relative paths in the case (reference data)
    /// are resolved against it when they do not exist relative to the working directory.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct TimeControl {
    /// Simulated end time, s (> 0).
    pub end: f64,
    /// Courant number on h / |u|max (0 < cfl ≤ 1).
    pub cfl: f64,
    /// Largest time step allowed, s (> 0).
    pub dt_max: f64,
    /// A step smaller than this is a blow-up, s (> 0, < dt_max).
    pub dt_min: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct FluidProps {
    /// Reference density ρ₀, kg/m³ (> 0).
    pub density: f64,
    /// Gravitational acceleration, m/s² (finite).
    pub gravity: [f64; 2],
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Wendland C2, support 2h.
    WendlandC2,
    /// Cubic B-spline (Monaghan & Lattanzio 1985), support 2h.
    CubicSpline,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Resolution {
    /// Initial particle spacing Δx, m (> 0).
    pub spacing: f64,
    /// Smoothing length over spacing, h/Δx (in [1.0, 2.5]).
    pub h_over_dx: f64,
    pub kernel: KernelKind,
    /// Number of dummy-particle layers behind each wall (≥ 1); enough to fill the kernel
    /// support plus R_I.
    pub boundary_layers: usize,
}

/// An axis-aligned rectangle [x0, x1] × [y0, y1], m, with x0 < x1 and y0 < y1.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Rect {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Tank {
    /// An open-topped rectangular tank with its bottom-left inner corner at the origin.
    Box { length: f64, height: f64 },
    /// A flat bed from x = 0 to the toe at x = `length`, then a straight wall rising from the
    /// toe at `angle` degrees (in (0, 180)) from the bed ahead of it, up to `height`.
    Slope {
        length: f64,
        height: f64,
        angle: f64,
    },
}

impl Tank {
    /// The rectangle that holds the tank's water domain.
    pub fn bounds(&self) -> Rect {
        match *self {
            Tank::Box { length, height } => Rect {
                x: [0.0, length],
                y: [0.0, height],
            },
            Tank::Slope {
                length,
                height,
                angle,
            } => {
                let run = height / angle.to_radians().tan();
                Rect {
                    x: [0.0, length + run.max(0.0)],
                    y: [0.0, height],
                }
            }
        }
    }

    /// The water domain as half-planes (a point on the wall surface, the outward normal):
    /// a point p is inside when (p − q)·n ≤ 0 for all of them.
    pub fn half_planes(&self) -> Vec<([f64; 2], [f64; 2])> {
        match *self {
            Tank::Box { length, .. } => vec![
                ([0.0, 0.0], [-1.0, 0.0]),
                ([0.0, 0.0], [0.0, -1.0]),
                ([length, 0.0], [1.0, 0.0]),
            ],
            Tank::Slope { length, angle, .. } => {
                let a = angle.to_radians();
                vec![
                    ([0.0, 0.0], [-1.0, 0.0]),
                    ([0.0, 0.0], [0.0, -1.0]),
                    ([length, 0.0], [a.sin(), -a.cos()]),
                ]
            }
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CentreTerm {
    /// −p̃(x_I) from the same interpolant as the circle points (MLPG_R practice).
    Interpolated,
    /// −p_I, the particle's own unknown.
    Particle,
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Moving least squares with a linear basis (first-order consistent).
    Mls,
    /// Moving least squares with a quadratic basis (second-order consistent): the Rankine row
    /// of a quadratic pressure is then exact, and the row converges to the Laplacian.
    MlsQuadratic,
    /// Shepard-normalised kernel sum (zeroth-order consistent).
    Shepard,
}

#[derive(Debug, Clone, Copy, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum FreeSurfaceMethod {
    /// The seed's five-condition sequence, as reconstructed in METHOD.md §2.1.
    FiveCondition {
        /// Density-ratio threshold α (seed: 0.90).
        alpha: f64,
        /// Off-centre threshold of the auxiliary function f_sp_a (in (0, 1)).
        offcentre: f64,
        /// Count threshold for NumB / NumC in condition (e) (seed: 2).
        sparse_count: usize,
    },
    /// Divergence of position ∇·r below a threshold (Lee et al. 2008; Lind et al. 2012).
    PositionDivergence { threshold: f64 },
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct PressureScheme {
    /// Rankine-source radius over spacing, R_I/Δx (in (0, 1]).
    pub rankine_radius: f64,
    /// Number M of integration points on the circle (≥ 4).
    pub integration_points: usize,
    /// Density-invariance blend γ of seed Eq. 3 (in [0, 1)).
    pub gamma: f64,
    pub centre_term: CentreTerm,
    pub interpolation: Interpolation,
    pub free_surface: FreeSurfaceMethod,
    /// MLS smoothing of the solved pressure before the corrector (MLPG_R practice).
    pub smoothing: bool,
    pub wall_condition: WallCondition,
    pub surface_condition: SurfaceCondition,
    pub density_measure: DensityMeasure,
}

/// What the density-invariance term of seed Eq. 3 reads as the predicted density ρ*/ρ₀.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DensityMeasure {
    /// The kernel sum Σ_j V_j W(r*_ij) over the lattice's (the seed's): within the support of
    /// a surface particle it is truncated, so there it acts on compression only.
    KernelSum,
    /// The volume error (A*_i − V_i)/V_i, A*_i the particle's Voronoi cell among the fluid at
    /// r*, wherever that cell is closed, both ways (Hess & Springel 2010; [`crate::voronoi`]);
    /// the kernel sum where it is open (surface particles, the fluid's edge at a wall), with a
    /// ramp between the two (`solver::ppe`). A disordered arrangement raises the kernel sum (a
    /// lattice jittered by ±0.2 Δx reads 1.4 % compressed), and the band under the surface,
    /// where the kernel sum is cut off, is not held against expansion by it at all. The
    /// default.
    Voronoi,
}

/// Where the free-surface rows put p = 0.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceCondition {
    /// Half a spacing beyond the surface particle along the outward normal (the surface of
    /// the water the particle stands for): p_i + (Δx/2) n·∇p_i = 0, n along −∇p of the last
    /// step ([`crate::solver::ppe`]).
    Extrapolated,
    /// At the surface particle's centre, p_i = 0 (the seed's condition).
    Centre,
}

/// How the wall rows discretise the Neumann condition of seed Eq. 5.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WallCondition {
    /// p_w extrapolated from the fluid with the gradient Eq. 5 prescribes (Adami et al. 2012).
    Extrapolated,
    /// n·∇p by the weighted-least-squares gradient at the wall particle (MLPG_R).
    Wls,
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Preconditioner {
    Jacobi,
    Ilu0,
    /// ILU(0) of `blocks` diagonal blocks (block Jacobi), factorised and applied in parallel.
    BlockIlu0 {
        blocks: usize,
    },
    /// Smoothed aggregation algebraic multigrid (src/solver/amg.rs), set up afresh for each
    /// matrix: its coarse levels around two-block ILU(0) smoothing of the finest level
    /// (src/solver/linear.rs).
    Amg,
    /// Block ILU(0) (`blocks` blocks) for a system of fewer than `amg_from` rows, AMG from
    /// there: chosen for each solve from its size alone, so that a resumed run chooses as the
    /// first did.
    Auto {
        amg_from: usize,
        blocks: usize,
    },
}

/// A preconditioner as one solve applies it: a [`Preconditioner`] with `auto`'s choice made,
/// so that code which applies it has no `auto` case to handle.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AppliedPreconditioner {
    Jacobi,
    Ilu0,
    BlockIlu0 { blocks: usize },
    Amg,
}

impl Preconditioner {
    /// The preconditioner a system of `rows` unknowns is solved with: `self`, or the choice
    /// of [`Preconditioner::Auto`].
    pub fn for_rows(self, rows: usize) -> AppliedPreconditioner {
        match self {
            Preconditioner::Jacobi => AppliedPreconditioner::Jacobi,
            Preconditioner::Ilu0 => AppliedPreconditioner::Ilu0,
            Preconditioner::BlockIlu0 { blocks } => AppliedPreconditioner::BlockIlu0 { blocks },
            Preconditioner::Amg => AppliedPreconditioner::Amg,
            Preconditioner::Auto { amg_from, .. } if rows >= amg_from => AppliedPreconditioner::Amg,
            Preconditioner::Auto { blocks, .. } => AppliedPreconditioner::BlockIlu0 { blocks },
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum LinearSolverChoice {
    /// faer's sparse LU (direct).
    Lu,
    /// BiCGSTAB (van der Vorst 1992), warm-started from the last pressure.
    Bicgstab {
        preconditioner: Preconditioner,
        /// Relative residual tolerance (in (0, 1)).
        tolerance: f64,
        /// Iteration limit (≥ 1).
        max_iterations: usize,
    },
}

impl LinearSolverChoice {
    /// The preconditioner the solves of a scene of `particles` particles use (one pressure
    /// row per particle), `auto` resolved; none for the direct LU.
    pub fn preconditioner_for(&self, particles: usize) -> Option<AppliedPreconditioner> {
        match *self {
            LinearSolverChoice::Bicgstab { preconditioner, .. } => {
                Some(preconditioner.for_rows(particles))
            }
            LinearSolverChoice::Lu => None,
        }
    }
}

/// Optional physics. `None` means the effect is off and is not built into the pipeline.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct Effects {
    pub viscosity: Option<Viscosity>,
    pub shifting: Option<Shifting>,
    pub collision: Option<Collision>,
    pub damping: Option<Damping>,
    pub tank_motion: Option<TankMotion>,
}

/// The tank sways along x as x_T(t) = A sin(2πt/T) (forced sloshing). The water is solved in
/// the tank's frame, where it feels gravity minus the tank's acceleration
/// ([`crate::solver::effects::sway`]); positions, velocities and sensors are relative to the
/// tank.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TankMotion {
    /// A, m (> 0).
    pub amplitude: f64,
    /// T, s (> 0).
    pub period: f64,
}

impl TankMotion {
    /// ω = 2π/T, rad/s.
    pub fn angular_frequency(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.period
    }

    /// The largest acceleration of the tank, Aω², m/s².
    pub fn peak_acceleration(&self) -> f64 {
        let omega = self.angular_frequency();
        self.amplitude * omega * omega
    }
}

/// A damping zone (absorbing beach): a sponge layer in which the velocity relaxes to rest,
/// du/dt = −σ(x) u with σ = strength·s², s = (x − x_start)/(x_end − x_start) ∈ [0, 1]
/// (Israeli & Orszag 1981; the quadratic ramp keeps the zone's entrance from reflecting).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Damping {
    /// Where the zone begins and ends along the tank, m (x_start < x_end).
    pub x_start: f64,
    pub x_end: f64,
    /// Relaxation rate at x_end, 1/s (> 0).
    pub strength: f64,
}

/// The collision model of the MLPG_R code (Ma & Zhou 2009, `collision_v1.f95`): two fluid
/// particles closer than `distance`·Δx that approach each other exchange the approaching part
/// of their relative velocity.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Collision {
    /// Trigger distance over spacing (in (0, 1]).
    pub distance: f64,
    /// Restitution coefficient (in [0, 1]; 1 = elastic exchange, as in the MLPG_R code).
    pub restitution: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Viscosity {
    /// Kinematic viscosity ν, m²/s (> 0). Laminar, Morris et al. (1997).
    pub nu: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Shifting {
    /// Fickian shifting coefficient A of Lind et al. (2012), D = A h |u| Δt (in (0, 20]).
    pub coefficient: f64,
}

/// How a sensor's recorded series compares with a reference data file.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    /// CSV file (comment lines start with '#', first other line is the header).
    pub file: PathBuf,
    /// Column holding the (possibly non-dimensional) time.
    pub time_column: String,
    /// Column holding the (possibly non-dimensional) value.
    pub value_column: String,
    /// t[s] = time_scale * file_time (> 0).
    pub time_scale: f64,
    /// value[SI] = value_scale * file_value (≠ 0).
    pub value_scale: f64,
    /// Label of the reference series in plots.
    pub label: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct SensorSpec {
    /// Unique name, `[A-Za-z0-9_]+`; also the CSV column name.
    pub name: String,
    pub kind: SensorKind,
    /// Sample every this many steps (≥ 1).
    pub every: usize,
    pub reference: Option<Reference>,
}

#[derive(Debug, Clone, Copy, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorKind {
    /// Leading edge of the surge along the bed, measured from `origin_x`, m.
    SurgeFront { origin_x: f64 },
    /// Height of the water column at the wall at `wall_x`, m.
    ColumnHeight { wall_x: f64 },
    /// Pressure at a point, interpolated from nearby particles, Pa.
    PressureProbe { position: [f64; 2] },
    /// Free-surface elevation above the still-water level at `x`, m.
    WaveGauge { x: f64 },
    /// Pressure on the slope's surface at still-water depth `depth`, Pa.
    WallPressure { depth: f64 },
    /// Highest wetted elevation on the slope above the still-water level, m.
    RunUp,
}

#[derive(Debug, Clone, Serialize, Default)]
pub struct OutputSpec {
    /// Simulated times (s, within [0, end]) at which particle snapshots are drawn.
    pub snapshots: Vec<f64>,
}

/// A piston wave maker: a vertical wall whose face rests at `x` and moves by the motion's
/// displacement.
#[derive(Debug, Clone, Serialize)]
pub struct WaveMaker {
    /// Rest position of the piston face, m.
    pub x: f64,
    pub motion: PistonMotionSpec,
}

#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PistonMotionSpec {
    /// Goring (1978) solitary wave of height H in water of depth d, m.
    Goring { height: f64, depth: f64 },
    /// x = A sin(2πt/T) with a start-up ramp, m, s, s.
    Sinusoidal {
        amplitude: f64,
        period: f64,
        ramp: f64,
    },
    /// A CSV time series (t, x[, u]); the samples were read and checked at validation.
    TimeSeries {
        file: PathBuf,
        #[serde(skip)]
        samples: Vec<(f64, f64, Option<f64>)>,
    },
}

impl PistonMotionSpec {
    /// The motion law this spec describes (the values were validated with the case).
    pub fn build(&self, gravity: f64) -> Box<dyn crate::wavemaker::PistonMotion> {
        use crate::wavemaker::{Goring1978, Sinusoidal, TimeSeries};
        match self {
            Self::Goring { height, depth } => Box::new(
                Goring1978::new(*height, *depth, gravity).expect("validated Goring parameters"),
            ),
            Self::Sinusoidal {
                amplitude,
                period,
                ramp,
            } => Box::new(
                Sinusoidal::new(*amplitude, *period, *ramp).expect("validated sinusoid parameters"),
            ),
            Self::TimeSeries { samples, .. } => {
                Box::new(TimeSeries::from_samples(samples.clone()).expect("validated time series"))
            }
        }
    }
}
