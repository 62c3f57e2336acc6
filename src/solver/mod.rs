//! The ISPH_R time step: a projection method (Chorin 1968; Shao & Lo 2003) whose pressure
//! equation is the Rankine-source integral form of seed Eq. 3 (Ma 2005; Ma & Zhou 2009;
//! Zheng, Ma & Duan 2014), assembled and solved every step.
//!
//! The step is a list of [`pipeline::Stage`]s built from the scene: only the effects the
//! scene names are constructed. In order (METHOD.md §1.7):
//!
//! 1. neighbour search (cell-linked list) and the adaptive time step;
//! 2. predictor u* = uⁿ + Δt g (+ Δt ν∇²uⁿ when viscosity is on);
//! 3. kernel-sum density ratio and free-surface identification;
//! 4. predicted density ρ* at r* = rⁿ + Δt u* (only when γ > 0);
//! 5. assembly of the ISPH_R pressure equation ([`ppe`]) and its sparse solve ([`linear`]);
//! 6. corrector uⁿ⁺¹ = u* − Δt ∇p/ρ, rⁿ⁺¹ = rⁿ + Δt uⁿ⁺¹ (symplectic: see [`corrector`]);
//! 7. particle shifting (only when on), wall clamp, sanity checks.

pub mod amg;
pub mod corrector;
pub mod effects;
pub mod free_surface;
pub mod interp;
pub mod linear;
pub mod pipeline;
pub mod ppe;

use crate::case::{CentreTerm, FreeSurfaceMethod, Interpolation, Scene};
use crate::kernel::Kernel;
use crate::neighbors::{CellGrid, NeighborLists};
use linear::{Csr, SolveStats};

/// Numerical parameters of a run, derived once from the scene (SI units).
#[derive(Debug, Clone)]
pub struct Config {
    pub kernel: Kernel,
    /// Initial particle spacing Δx, m.
    pub dx: f64,
    /// Reference density ρ₀, kg/m³.
    pub rho0: f64,
    pub gravity: [f64; 2],
    /// The largest body force per unit mass the water feels in the tank's frame, |g − a|max,
    /// m/s²: |g| in a fixed tank, √(g² + (Aω²)²) in a swaying one (its acceleration is
    /// horizontal, at most Aω²). The time step's body-force limit uses it.
    pub body_force: f64,
    /// Rankine-source radius R_I, m.
    pub r_i: f64,
    /// Integration points M on the circle.
    pub m_points: usize,
    pub gamma: f64,
    /// The density term reads Voronoi cells where they are closed (`pressure.density_measure`).
    pub voronoi_density: bool,
    pub centre: CentreTerm,
    pub interp: Interpolation,
    pub free_surface: FreeSurfaceMethod,
    /// Kernel sum of a fully supported particle on the initial lattice.
    pub lattice_sum: f64,
    /// Neighbours inside the support of a particle on the initial lattice.
    pub lattice_count: usize,
    /// Neighbour search radius: kernel support plus R_I, m.
    pub search_radius: f64,
    pub cfl: f64,
    pub dt_max: f64,
    pub dt_min: f64,
    pub nu: Option<f64>,
    /// Wall rows in the extrapolated (Adami 2012) form rather than the WLS normal derivative.
    pub wall_extrapolated: bool,
    /// Surface rows put p = 0 half a spacing beyond the particle rather than at it.
    pub surface_extrapolated: bool,
    /// Tank bounds [x0, x1, y0, y1], m.
    pub bounds: [f64; 4],
    /// The water domain as half-planes (point on the wall surface, outward normal): a fluid
    /// particle outside any of them has crossed a wall.
    pub half_planes: Vec<([f64; 2], [f64; 2])>,
}

/// How far above the tank's top a fluid particle may rise, in tank sizes (the larger of the
/// tank's width and height). The top is open and spray may rise, but not this far: a particle
/// there was flung by a step that blew up (the cell grid would still find its neighbours,
/// [`crate::neighbors::MAX_CELLS`], but nothing physical is left to compute).
pub const HEIGHT_LIMIT_TANK_SIZES: f64 = 100.0;

/// A fluid particle faster than this many times √(g L), L the tank's largest extent, stops the
/// run (the sanity checks). Water that gravity, a piston or a sway drives moves at a few √(gL)
/// at most. The square dam break at a/80, run to T = 10, shattered while its run-up jet fell
/// back; its CFL step fell to about 4e-7 s, a particle at about 440 m/s (220 √(gL)). No other
/// check fired, and it ran on for 180 000 steps (docs/hard_cases.md).
pub const SPEED_LIMIT_SQRT_GL: f64 = 100.0;

/// A step that gives the water more than this fraction of its potential energy above the bed
/// at the start, ρ|g|Σ V (y − y_bed), as kinetic and potential energy together stops the run
/// (the sanity checks). Without the collision model the a/80 square dam break gained 0.74 of
/// it in one step (t = 0.6117 s, a near-coincident particle pair given −383 kPa) and ran on
/// to 4.8 times it with particles at 17 m/s, below [`SPEED_LIMIT_SQRT_GL`]. The largest gain of
/// one step measured in the shipped cases and the hard cases was 6.5e-3 (the wide dam break at
/// t = 1.42 s, a pair too, before the pressure equation tied pairs; 2.9e-4 since), the square
/// one at a/10 and CFL 0.4 4.8e-3, the fast piston 2.1e-3 with its work (docs/hard_cases.md).
pub const ENERGY_JUMP: f64 = 0.1;

impl Config {
    /// The fastest a fluid particle may move, m/s ([`SPEED_LIMIT_SQRT_GL`]); infinite without
    /// gravity or a swaying tank.
    pub fn speed_limit(&self) -> f64 {
        let [x0, x1, y0, y1] = self.bounds;
        let g = norm(self.gravity).max(self.body_force);
        if g > 0.0 {
            SPEED_LIMIT_SQRT_GL * (g * (x1 - x0).max(y1 - y0)).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// The highest y a fluid particle may reach, m ([`HEIGHT_LIMIT_TANK_SIZES`]).
    pub fn height_limit(&self) -> f64 {
        let [x0, x1, y0, y1] = self.bounds;
        y1 + HEIGHT_LIMIT_TANK_SIZES * (x1 - x0).max(y1 - y0)
    }

    pub fn from_scene(scene: &Scene) -> Self {
        let dx = scene.particles.spacing;
        let kernel = Kernel::new(scene.particles.kernel, scene.particles.h_over_dx * dx);
        let r_i = scene.pressure.rankine_radius * dx;
        let b = scene.tank.bounds();
        Self {
            kernel,
            dx,
            rho0: scene.fluid.density,
            gravity: scene.fluid.gravity,
            body_force: body_force(scene),
            r_i,
            m_points: scene.pressure.integration_points,
            gamma: scene.pressure.gamma,
            voronoi_density: scene.pressure.density_measure == crate::case::DensityMeasure::Voronoi,
            centre: scene.pressure.centre_term,
            interp: scene.pressure.interpolation,
            free_surface: scene.pressure.free_surface,
            lattice_sum: kernel.lattice_sum(dx),
            lattice_count: kernel.lattice_count(dx),
            search_radius: kernel.support() + r_i,
            cfl: scene.time.cfl,
            dt_max: scene.time.dt_max,
            dt_min: scene.time.dt_min,
            nu: scene.effects.viscosity.map(|v| v.nu),
            bounds: [b.x[0], b.x[1], b.y[0], b.y[1]],
            half_planes: scene.tank.half_planes(),
            surface_extrapolated: scene.pressure.surface_condition
                == crate::case::SurfaceCondition::Extrapolated,
            wall_extrapolated: scene.pressure.wall_condition
                == crate::case::WallCondition::Extrapolated,
        }
    }
}

/// [`Config::body_force`] of `scene`.
fn body_force(scene: &Scene) -> f64 {
    let g = scene.fluid.gravity;
    let a = scene
        .effects
        .tank_motion
        .map_or(0.0, |m| m.peak_acceleration());
    (g[0].abs() + a).hypot(g[1])
}

/// Time of the step being taken.
#[derive(Debug, Clone, Copy, Default)]
pub struct Clock {
    /// Time at the start of the step, s.
    pub t: f64,
    /// Step size, s.
    pub dt: f64,
    /// Number of this step (1 for the first).
    pub step: u64,
    /// Weight γ of the density-invariance term in this step (seed Eq. 3): the case's
    /// `pressure.gamma` × Δt / Δt_uncut, Δt_uncut the step the case's rules gave before a
    /// target cut it ([`effects::StepSize::uncut_dt`]): γ itself except in a step that lands
    /// on a target (a co-simulation master's communication point, a snapshot, the end). The
    /// term removes about γ of the density error a step, so with γ in every cut step a master
    /// that communicates more often than the tank's own step made it correct faster per second,
    /// and a Voronoi cell's error then turns into velocity noise (docs/hard_cases.md): the
    /// physics must not depend on how often the tank is asked for its state.
    pub gamma: f64,
}

/// Per-step scratch shared by the stages; sized once, reused every step.
#[derive(Default)]
pub struct Workspace {
    pub grid: CellGrid,
    pub nbr: NeighborLists,
    /// Velocity at the start of the step, uⁿ, m/s.
    pub v_old: Vec<[f64; 2]>,
    /// Predicted velocity u* (walls and dummies: the wall velocity), m/s.
    pub v_star: Vec<[f64; 2]>,
    /// Particles the free-surface test sees: fluid, and walls (with their dummies) near water.
    pub visible: Vec<bool>,
    /// Kernel-sum density ratio at rⁿ (1 for a fully supported particle at rest).
    pub alpha: Vec<f64>,
    /// Kernel-sum density ratio at r* (only filled when γ > 0).
    pub alpha_star: Vec<f64>,
    /// With [`Config::voronoi_density`]: each fluid particle's Voronoi cell at r*, as its
    /// volume error (A*_i − V_i)/V_i and the weight (0 to 1) the density term gives it over
    /// the kernel sum: 1 for a cell that closes well inside its reach, 0 for an open one.
    pub cell_error: Vec<f64>,
    pub cell_weight: Vec<f64>,
    /// Whether a fluid particle is clearly interior: not free surface and no free-surface
    /// neighbour within the kernel support (its kernel sum is not truncated).
    pub interior: Vec<bool>,
    /// Velocity interpolated in the divergence term: u* for fluid, the fluid's u* extrapolated
    /// to the wall for wall and dummy particles, m/s.
    pub u_div: Vec<[f64; 2]>,
    /// Neumann right-hand side n·∇p of each wall particle (0 when dry), Pa/m.
    pub wall_dpdn: Vec<f64>,
    /// Whether a wall particle has fluid within its kernel support.
    pub wet: Vec<bool>,
    pub matrix: Csr,
    pub rhs: Vec<f64>,
    pub solution: Vec<f64>,
    /// The assembly's row blocks and per-block scratch (see [`ppe::RowBlock`]).
    pub blocks: Vec<ppe::RowBlock>,
    /// Smoothed pressure (scratch of the MLS smoothing), Pa.
    pub p_smooth: Vec<f64>,
    /// Per-particle displacement or velocity change of the shifting and collision stages
    /// (scratch).
    pub delta: Vec<[f64; 2]>,
    pub solve: SolveStats,
    /// Solves the iterative method failed and the direct fallback completed.
    pub fallback_solves: u64,
    /// Fluid particles put on the free surface after a failed solve, one for each cluster of
    /// the pressure matrix that no free-surface row reached
    /// ([`ppe::anchor_floating_clusters`]), since the simulation was made (not checkpointed).
    pub floating_particles_anchored: u64,
    /// Position of the piston face after the step, m (with a wave maker).
    pub piston_face: Option<f64>,
    /// Acceleration of the tank in this step, m/s² (zero unless the tank moves,
    /// `effects.tank_motion`): the step is solved in the tank's frame, where the water feels
    /// gravity minus this.
    pub frame_accel: [f64; 2],
    /// Fluid particles on the free surface in this step.
    pub n_free_surface: usize,
    /// Fluid particles pushed back by the wall clamp in this step.
    pub n_clamped: usize,
    /// Fluid particles whose pressure row tied them to a nearly coincident partner in this
    /// step (`ppe::TWIN`).
    pub n_tied: usize,
}

/// The first wall of `half_planes` (a point on its surface, the outward normal) that `x` lies
/// more than `tol` beyond, with how far beyond, m; `None` when `x` is in the water domain.
/// The sanity checks and `diagnostics::check_containment` both ask this.
pub fn past_wall(
    half_planes: &[([f64; 2], [f64; 2])],
    x: [f64; 2],
    tol: f64,
) -> Option<(f64, [f64; 2], [f64; 2])> {
    half_planes.iter().find_map(|&(q, n)| {
        let depth = (x[0] - q[0]) * n[0] + (x[1] - q[1]) * n[1];
        (depth > tol).then_some((depth, q, n))
    })
}

impl Workspace {
    /// The body force per unit mass in the tank's frame, g − a_tank, m/s².
    #[inline]
    pub fn gravity(&self, cfg: &Config) -> [f64; 2] {
        sub(cfg.gravity, self.frame_accel)
    }
}

#[inline]
pub(crate) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[inline]
pub(crate) fn norm(a: [f64; 2]) -> f64 {
    dot(a, a).sqrt()
}
