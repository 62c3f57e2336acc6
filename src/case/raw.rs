//! The case file as written: serde structs that mirror the TOML exactly.
//!
//! Nothing here is checked beyond its TOML type; validation range-checks every value, resolves
//! the defaults and builds a [`super::Scene`]. Every struct denies unknown keys, every
//! choice is a tagged enum or a string enum, and every key that has a default is an `Option`.
//! Integers are read as `i64` so that a negative or out-of-range count is reported by validation
//! (together with every other problem) rather than by the deserialiser.
//!
//! # Case file reference
//!
//! SI units throughout. Keys marked *provisional* are numerical tunables whose defaults are still
//! being measured; see [`super::defaults`].
//!
//! ```toml
//! name = "dam_break_square"        # required; [A-Za-z0-9_-]+
//! description = "..."              # optional, default ""
//!
//! [time]                           # required
//! end = 0.3          # s, required, > 0
//! cfl = 0.2          # Courant number on h/|u|max, default 0.2, in (0, 1]
//! dt_max = 1e-3      # s, default 0.01, > 0
//! dt_min = 1e-8      # s, default 1e-8, > 0 and < dt_max
//!
//! [fluid]            # whole table optional
//! density = 1000.0   # kg/m^3, default 1000, > 0
//! gravity = [0.0, -9.81]  # m/s^2, default [0, -9.81], finite
//!
//! [particles]                # required
//! spacing = 0.002            # m, required, > 0
//! h_over_dx = 1.3            # default 1.3 (provisional), in [1.0, 2.5]
//! kernel = "wendland_c2"     # "wendland_c2" | "cubic_spline", default wendland_c2 (provisional)
//! boundary_layers = 4        # optional, integer in [1, 8]; default max(2, ceil(2 h_over_dx +
//!                            # rankine_radius)): enough layers to cover the kernel support 2h plus
//!                            # the Rankine radius R_I (both in units of spacing)
//!
//! [tank]                     # required
//! kind = "box"               # required; only "box" for now
//! length = 0.3               # m, > 0 (inner extent [0, length] x [0, height])
//! height = 0.2               # m, > 0
//!
//! [[fluid_block]]            # at least one; rectangles of water at rest, inside the tank
//! x = [0.0, 0.05715]         # m, x0 < x1
//! y = [0.0, 0.05715]         # m, y0 < y1
//!
//! [pressure]                 # whole table optional
//! rankine_radius = 0.5       # R_I / spacing, default 0.5 (provisional), in (0, 1]
//! integration_points = 8     # M, default 8 (provisional), integer in [4, 64]
//! gamma = 0.1                # default 0.5 × time.cfl: the seed's 0.1 at the default CFL 0.2, in [0, 1); a step cut short to land on a target takes γ × Δt/Δt_uncut
//! centre_term = "interpolated"   # "interpolated" | "particle", default interpolated
//! surface_condition = "extrapolated"  # p = 0 half a spacing beyond the surface particles
//!                                # ("extrapolated", default) or at their centres ("centre")
//! interpolation = "mls"          # "mls" | "shepard", default mls
//! density_measure = "voronoi"   # the density term's ρ*: the Voronoi cell where it is closed
//!                                # ("voronoi", default) or the kernel sum ("kernel_sum")
//! [pressure.free_surface]        # optional; default five_condition with its defaults
//! method = "five_condition"      # "five_condition" | "position_divergence", default five_condition
//! alpha = 0.9                    # five_condition: density-ratio threshold, default 0.90, in (0, 1)
//! offcentre = 0.2                # five_condition: default 0.2 (provisional), in (0, 1)
//! sparse_count = 2               # five_condition: default 2, integer in [0, 20]
//! # threshold = 1.5              # position_divergence: default 1.5, in (0, 2)
//! # (the keys of the other method are an error)
//!
//! [solver]                       # optional
//! method = "bicgstab"            # "bicgstab" | "lu", default bicgstab
//! preconditioner = "auto"        # bicgstab only: "jacobi" | "ilu0" | "block_ilu0" | "amg" | "auto", default auto
//!                                # (auto: block_ilu0 below 40 000 particles, amg from there)
//! blocks = 2                     # block_ilu0 and auto only: diagonal blocks, integer in [2, 1024], default 2
//! tolerance = 1e-8               # bicgstab only: relative residual, in (0, 1), default 1e-8
//! max_iterations = 1000          # bicgstab only: integer >= 1, default 1000
//! # (for method = "lu" the bicgstab-only keys are an error)
//!
//! [effects]                      # optional; an effect not named here is OFF
//! viscosity = { kind = "laminar", nu = 1.0e-6 }       # nu: m^2/s, required, > 0
//! shifting = { kind = "lind2012", coefficient = 2.0 } # coefficient: required, in (0, 20]
//! collision = { kind = "ma_zhou_2009", distance = 0.5, restitution = 1.0 }
//!                                # distance: of spacing, default 0.5, in (0, 1]; restitution: default 1, in [0, 1]
//! damping = { kind = "sponge", x_start = 3.0, x_end = 4.6, strength = 10.0 }
//! tank_motion = { kind = "sway", amplitude = 0.005, period = 1.2 }  # forced sloshing: the
//!                             # tank moves as A sin(2πt/T) along x; solved in its frame
//!                                # an absorbing beach: velocities relax at rate strength·s² (1/s),
//!                                # s = (x − x_start)/(x_end − x_start); x_start < x_end, both within
//!                                # the tank (m); strength: default 10, > 0
//!
//! [[sensor]]                     # zero or more
//! name = "front"                 # required, unique, [A-Za-z0-9_]+
//! kind = "surge_front"           # required, one of:
//!   # "surge_front":    origin_x = 0.0 (m, default 0.0, within [0, tank.length])
//!   # "column_height":  wall_x = 0.0   (m, default 0.0, within [0, tank.length])
//!   # "pressure_probe": position = [x, y] (m, required, inside the tank, wall lines included)
//! every = 1                      # sample every N steps, default 1, integer >= 1
//! [sensor.reference]             # optional
//! file = "../tests/data/martin_moyce_1952_n2_1_front.csv"  # relative to this file's directory;
//!                                # must exist. CSV: '#' lines are comments, the first other line
//!                                # is a comma-separated header
//! time_column = "T"              # required; a column of the header
//! value_column = "Z"             # required; a column of the header
//! time_scale = 0.07636           # t[s] = time_scale * T, > 0, default 1
//! value_scale = 0.05715          # value[SI] = value_scale * Z, finite and != 0, default 1
//! label = "Martin & Moyce (1952)"  # default: the file stem
//!
//! [output]                       # optional
//! snapshots = [0.05, 0.1]        # s, each within [0, time.end]; default []
//! ```
//!
//! Cross-checks made by validation: at least one fluid block; every fluid block inside the tank
//! (1e-9 m tolerance); every fluid block at least 4 spacings in x and in y and the tank at least
//! 8 spacings long and high; at most 5 000 000 particles (estimated from the fluid area and the
//! boundary layers); sensors inside the tank; sensor names unique; snapshots within the run.
//! Every float must be finite.

pub use super::scene::{DensityMeasure, SurfaceCondition, WallCondition};
use serde::{Deserialize, Serialize};

/// A whole case file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawCase {
    pub name: String,
    pub description: Option<String>,
    pub time: RawTime,
    pub fluid: Option<RawFluid>,
    pub particles: RawParticles,
    pub tank: RawTank,
    /// `[[fluid_block]]`; `None` (no fluid) is reported by validation.
    pub fluid_block: Option<Vec<RawFluidBlock>>,
    pub pressure: Option<RawPressure>,
    pub solver: Option<RawSolver>,
    pub effects: Option<RawEffects>,
    /// `[[sensor]]`
    pub sensor: Option<Vec<RawSensor>>,
    pub output: Option<RawOutput>,
    pub wave_maker: Option<RawWaveMaker>,
}

/// `[time]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTime {
    pub end: f64,
    pub cfl: Option<f64>,
    pub dt_max: Option<f64>,
    pub dt_min: Option<f64>,
}

/// `[fluid]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawFluid {
    pub density: Option<f64>,
    pub gravity: Option<Vec<f64>>,
}

/// `kernel = "..."`
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawKernel {
    WendlandC2,
    CubicSpline,
}

/// `[particles]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawParticles {
    pub spacing: f64,
    pub h_over_dx: Option<f64>,
    pub kernel: Option<RawKernel>,
    pub boundary_layers: Option<i64>,
}

/// `[tank]`, tagged by `kind`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawTank {
    Box {
        length: f64,
        height: f64,
    },
    /// A flat bed from x = 0 to the toe at x = `length`, then a straight wall rising from the
    /// toe at `angle` degrees from the bed ahead of it (30 = a beach, 90 = a vertical wall,
    /// 150 = a wall leaning over the water), up to `height`.
    Slope {
        length: f64,
        height: f64,
        angle: f64,
    },
}

/// One `[[fluid_block]]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawFluidBlock {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// `centre_term = "..."`
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawCentreTerm {
    Interpolated,
    Particle,
}

/// `interpolation = "..."`
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawInterpolation {
    Mls,
    MlsQuadratic,
    Shepard,
}

/// `[pressure]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawPressure {
    pub rankine_radius: Option<f64>,
    pub integration_points: Option<i64>,
    pub gamma: Option<f64>,
    pub centre_term: Option<RawCentreTerm>,
    pub interpolation: Option<RawInterpolation>,
    pub free_surface: Option<RawFreeSurface>,
    /// MLS smoothing of the solved pressure before the corrector (MLPG_R practice).
    pub smoothing: Option<bool>,
    /// How the wall rows discretise seed Eq. 5: "extrapolated" (Adami 2012) or "wls".
    pub wall_condition: Option<WallCondition>,
    /// Where the surface rows put p = 0: "extrapolated" (half a spacing out) or "centre".
    pub surface_condition: Option<SurfaceCondition>,
    /// What the density term reads as ρ*: "kernel_sum" or "voronoi".
    pub density_measure: Option<DensityMeasure>,
}

/// `[pressure.free_surface] method = "..."`
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawFreeSurfaceMethod {
    FiveCondition,
    PositionDivergence,
}

/// `[pressure.free_surface]`. The method has a default, so this is a struct with an optional
/// `method` rather than a tagged enum; validation rejects the keys of the other method.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawFreeSurface {
    pub method: Option<RawFreeSurfaceMethod>,
    /// five_condition only.
    pub alpha: Option<f64>,
    /// five_condition only.
    pub offcentre: Option<f64>,
    /// five_condition only.
    pub sparse_count: Option<i64>,
    /// position_divergence only.
    pub threshold: Option<f64>,
}

/// `[solver] method = "..."`
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawSolverMethod {
    Bicgstab,
    Lu,
}

/// `preconditioner = "..."`
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawPreconditioner {
    Jacobi,
    Ilu0,
    BlockIlu0,
    /// Smoothed aggregation algebraic multigrid (src/solver/amg.rs).
    Amg,
    /// block_ilu0 for small systems, amg for large (validate.rs `defaults::AMG_FROM`).
    Auto,
}

/// `[solver]`. The method has a default, so this is a struct with an optional `method`;
/// validation rejects the bicgstab-only keys for `method = "lu"`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSolver {
    pub method: Option<RawSolverMethod>,
    /// bicgstab only.
    pub preconditioner: Option<RawPreconditioner>,
    /// bicgstab only.
    pub tolerance: Option<f64>,
    /// bicgstab only.
    pub max_iterations: Option<i64>,
    /// block_ilu0 and auto only.
    pub blocks: Option<i64>,
}

/// `[effects]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawEffects {
    pub viscosity: Option<RawViscosity>,
    pub shifting: Option<RawShifting>,
    pub collision: Option<RawCollision>,
    pub damping: Option<RawDamping>,
    pub tank_motion: Option<RawTankMotion>,
}

/// `tank_motion = { kind = "sway", amplitude = .., period = .. }`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawTankMotion {
    Sway { amplitude: f64, period: f64 },
}

/// `damping = { kind = "sponge", x_start = .., x_end = .., strength = .. }`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawDamping {
    Sponge {
        x_start: f64,
        x_end: f64,
        strength: Option<f64>,
    },
}

/// `collision = { kind = "ma_zhou_2009", distance = 0.5, restitution = 1.0 }`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawCollision {
    #[serde(rename = "ma_zhou_2009")]
    MaZhou2009 {
        distance: Option<f64>,
        restitution: Option<f64>,
    },
}

/// `viscosity = { kind = "...", ... }`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawViscosity {
    Laminar { nu: f64 },
}

/// `shifting = { kind = "...", ... }`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawShifting {
    Lind2012 { coefficient: f64 },
}

/// One `[[sensor]]`, tagged by `kind`. The keys common to every kind (`name`, `every`,
/// `reference`) are repeated in each variant because serde cannot deny unknown keys through a
/// flattened enum.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawSensor {
    SurgeFront {
        name: String,
        every: Option<i64>,
        origin_x: Option<f64>,
        reference: Option<RawReference>,
    },
    ColumnHeight {
        name: String,
        every: Option<i64>,
        wall_x: Option<f64>,
        reference: Option<RawReference>,
    },
    PressureProbe {
        name: String,
        every: Option<i64>,
        position: Vec<f64>,
        reference: Option<RawReference>,
    },
    WaveGauge {
        name: String,
        every: Option<i64>,
        x: f64,
        reference: Option<RawReference>,
    },
    /// Pressure on the slope at a still-water depth (m) below the still level.
    WallPressure {
        name: String,
        every: Option<i64>,
        depth: f64,
        reference: Option<RawReference>,
    },
    /// Run-up: highest wetted elevation on the slope above the still level.
    RunUp {
        name: String,
        every: Option<i64>,
        reference: Option<RawReference>,
    },
}

/// `[wave_maker]`: a piston wave maker at the left of the water.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawWaveMaker {
    /// Goring (1978) solitary-wave paddle law.
    Goring { x: f64, height: f64, depth: f64 },
    /// Ramped sinusoidal stroke.
    Sinusoidal {
        x: f64,
        amplitude: f64,
        period: f64,
        ramp: Option<f64>,
    },
    /// Positions (and optionally velocities) from a CSV file.
    TimeSeries { x: f64, file: String },
}

/// `[sensor.reference]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawReference {
    pub file: String,
    pub time_column: String,
    pub value_column: String,
    pub time_scale: Option<f64>,
    pub value_scale: Option<f64>,
    pub label: Option<String>,
}

/// `[output]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    pub snapshots: Option<Vec<f64>>,
}
