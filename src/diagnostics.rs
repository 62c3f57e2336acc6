//! Whole-state measures of a run's health: how much the water has been compressed, its
//! mechanical energy, the power the wave maker puts in, and whether every fluid particle is
//! still inside the water domain. The hard-case suite (`tests/hard_cases.rs`) judges runs
//! with them; they do no I/O and cost nothing unless called.
//!
//! * **Compression.** A fluid particle carries a fixed volume V_i in ISPH, so Σ V_i cannot
//!   tell whether the water keeps its area; what can change is how densely the particles
//!   pack. Two measures:
//!   - the **Voronoi density ratio** ⟨α⟩_V = Σ V_i / Σ A_i, A_i the area of particle i's
//!     Voronoi cell among the fluid particles (Voronoi 1908; the cells of a set of points tile
//!     the region they span), summed over every fluid particle whose cell is closed by its
//!     neighbours (not a surface particle, not one whose cell opens onto a wall). It is 1 on
//!     the initial lattice, reads a uniform compression exactly, and does not move when the
//!     particles disorder at a fixed area, since the cells still tile the same region. The
//!     hard cases judge the water's area by it.
//!   - the **kernel-sum density ratio** α_i = Σ_j V_j W_ij / Σ_lattice (the number density of
//!     Koshizuka & Oka 1996, normalised by the sum of a full support on the initial lattice),
//!     averaged over the clearly interior fluid particles (no free-surface particle within
//!     the support; walls and their dummies complete the support near a wall). It also
//!     reads disorder as compression: a lattice jittered by up to ±0.2 Δx, at the same area,
//!     reads ⟨α⟩ 1.4 % high with the Wendland kernel at h = 1.3 Δx (0.14 % at h = 2.6 Δx;
//!     the unit test `disorder_moves_the_kernel_sum_not_the_voronoi_ratio`), which is the
//!     size of the hard cases' 1 % criterion, so it is kept for comparison only.
//! * **Energy** per metre of tank width: kinetic ½ρV|u|² and potential −ρV g·r of the fluid
//!   particles (the potential of gravity g, zero at the origin).
//! * **Piston power**: the force of the piston face on the water, Σ p_i Δx over its wet wall
//!   particles (the pressure on a face of length Δx each, pushing along −n, n the wall's
//!   outward normal), times the face's velocity. Negative pressures are left out: a dry wall
//!   particle already has p = 0 (no fluid within its support, `solver::ppe`), and p < 0 is
//!   suction: above the waterline, where the wall condition (seed Eq. 5) continues the
//!   hydrostatic line past the surface, and on a face drawn back faster than the water
//!   follows. Whether it should count is open. Counted, it raised the fast piston's work from
//!   644 to 706 J/m and lowered its largest energy excess from 1.89e-3 to 1.39e-3 of ρgΣVy,
//!   still above the hard cases' 1e-3 (2026-12-22); neither is the discrete work exactly,
//!   which is what the wall particles' pressures do to the fluid through its gradient.

use crate::kernel::Kernel;
use crate::neighbors::{CellGrid, NeighborLists};
use crate::particles::{Kind, Particles};
use crate::simulation::{Simulation, StepReport};
use crate::solver::past_wall;
use crate::voronoi;

/// Mechanical energy of the fluid, J per metre of tank width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    /// −ρ V g·r summed: zero for water at the origin's height.
    pub potential: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// Kinetic and potential energy of the fluid particles for density `rho` (kg/m³) and gravity
/// `g` (m/s²).
pub fn energy(ps: &Particles, rho: f64, g: [f64; 2]) -> Energy {
    let (mut kinetic, mut potential) = (0.0, 0.0);
    for i in ps.fluid() {
        let m = rho * ps.vol[i];
        let [u, w] = ps.vel[i];
        kinetic += 0.5 * m * (u * u + w * w);
        potential -= m * (g[0] * ps.pos[i][0] + g[1] * ps.pos[i][1]);
    }
    Energy { kinetic, potential }
}

/// Power the piston puts into the water, W per metre of tank width (0 without a piston).
pub fn piston_power(ps: &Particles) -> f64 {
    ps.piston
        .iter()
        .map(|&i| i as usize)
        .filter(|&i| ps.kind[i] == Kind::Wall)
        .map(|i| {
            let [nx, ny] = ps.normal[i];
            let [u, w] = ps.vel[i];
            // force on the water p Δx (−n), times the wall's velocity; suction (p < 0) is
            // left out (module comment)
            -ps.p[i].max(0.0) * ps.dx * (nx * u + ny * w)
        })
        .sum()
}

/// Mean kernel-sum density ratio ⟨α⟩ of the clearly interior fluid particles at their present
/// positions, and how many there are; `None` when there are none. ⟨α⟩ − 1 is the water's
/// compression relative to the initial lattice: the water's area is Σ V_i / ⟨α⟩.
///
/// `nbr` must hold every particle within the kernel support of each (the step's lists, which
/// reach the support plus the Rankine radius, still do after the step's motion), and
/// `interior` flags the interior particles (the step's `Workspace::interior`).
pub fn mean_density_ratio(
    ps: &Particles,
    nbr: &NeighborLists,
    interior: &[bool],
    kernel: &Kernel,
    lattice_sum: f64,
) -> Option<(f64, usize)> {
    let (mut sum, mut count) = (0.0, 0usize);
    for i in ps
        .fluid()
        .filter(|&i| interior.get(i).copied().unwrap_or(false))
    {
        let xi = ps.pos[i];
        let mut s = kernel.w(0.0) * ps.vol[i];
        for &j in nbr.of(i) {
            let j = j as usize;
            let d = [ps.pos[j][0] - xi[0], ps.pos[j][1] - xi[1]];
            s += kernel.w((d[0] * d[0] + d[1] * d[1]).sqrt()) * ps.vol[j];
        }
        sum += s / lattice_sum;
        count += 1;
    }
    (count > 0).then(|| (sum / count as f64, count))
}

/// Voronoi density ratio ⟨α⟩_V = Σ V_i / Σ A_i of the fluid particles whose Voronoi cell among
/// the fluid is closed and determined by `nbr` (module comment), and how many there are;
/// `None` when there are none. ⟨α⟩_V − 1 is the compression of the water those cells tile.
///
/// `nbr` must hold, for every particle, the particles within `nbr.radius` of its present
/// position; a cell counts when it closes within half of that ([`crate::voronoi::cell_area`]),
/// so it is exact. A surface particle's cell, or one with only a wall beyond it, is open and
/// left out.
pub fn voronoi_density_ratio(ps: &Particles, nbr: &NeighborLists) -> Option<(f64, usize)> {
    voronoi_density_ratios(ps, nbr, &[])[0]
}

/// [`voronoi_density_ratio`] of all the closed cells and of those of the particles `flagged`
/// marks, each cell cut once.
pub fn voronoi_density_ratios(
    ps: &Particles,
    nbr: &NeighborLists,
    flagged: &[bool],
) -> [Option<(f64, usize)>; 2] {
    let half = 0.5 * nbr.radius;
    // volume, area and count of all closed cells and of the flagged ones
    let mut sums = [(0.0, 0.0, 0usize); 2];
    for i in ps.fluid() {
        let xi = ps.pos[i];
        let fluid = nbr
            .of(i)
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| ps.kind[j] == Kind::Fluid)
            .map(|j| [ps.pos[j][0] - xi[0], ps.pos[j][1] - xi[1]]);
        if let Some(a) = voronoi::cell_area(fluid, half) {
            let sets = if flagged.get(i).copied().unwrap_or(false) {
                2
            } else {
                1
            };
            for s in &mut sums[..sets] {
                *s = (s.0 + ps.vol[i], s.1 + a, s.2 + 1);
            }
        }
    }
    sums.map(|(vol, area, count)| (count > 0 && area > 0.0).then(|| (vol / area, count)))
}

/// A fluid particle that is not where water can be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Containment {
    #[error("fluid particle {particle} has a non-finite position or velocity")]
    NonFinite { particle: usize },
    #[error(
        "fluid particle {particle} at ({x:.4}, {y:.4}) m is {depth:.2e} m inside the wall through ({qx:.3}, {qy:.3}) m with normal ({nx:.3}, {ny:.3})"
    )]
    InsideWall {
        particle: usize,
        x: f64,
        y: f64,
        depth: f64,
        qx: f64,
        qy: f64,
        nx: f64,
        ny: f64,
    },
    #[error("fluid particle {particle} at x = {x:.4} m is behind the piston face at {face:.4} m")]
    BehindPiston { particle: usize, x: f64, face: f64 },
}

/// How far past a wall surface a particle may be and still count as on it, m: the wall clamp
/// puts particles exactly on the surface, which round-off leaves up to ~1e-19 m beyond.
const WALL_TOLERANCE: f64 = 1e-12;

/// Checks every fluid particle against the water domain: finite, on the water side of every
/// wall surface (`half_planes`: a point on the surface and the outward normal, as in
/// [`crate::solver::Config::half_planes`]) and in front of the piston face (when there is one).
/// An open top is not a wall: water may rise as high as it likes.
pub fn check_containment(
    ps: &Particles,
    half_planes: &[([f64; 2], [f64; 2])],
    piston_face: Option<f64>,
) -> Result<(), Containment> {
    for i in ps.fluid() {
        let [x, y] = ps.pos[i];
        let [u, w] = ps.vel[i];
        if !(x.is_finite() && y.is_finite() && u.is_finite() && w.is_finite()) {
            return Err(Containment::NonFinite { particle: i });
        }
        if let Some((depth, q, n)) = past_wall(half_planes, [x, y], WALL_TOLERANCE) {
            return Err(Containment::InsideWall {
                particle: i,
                x,
                y,
                depth,
                qx: q[0],
                qy: q[1],
                nx: n[0],
                ny: n[1],
            });
        }
        if let Some(face) = piston_face
            && x < face
        {
            return Err(Containment::BehindPiston {
                particle: i,
                x,
                face,
            });
        }
    }
    Ok(())
}

/// Watches a run step by step: containment after every step, the worst compression, the
/// largest solver iteration count, and the energy budget — the work W the piston and a
/// swaying tank have put in (over each step: the piston's pressure force times its velocity,
/// trapezoidal; the frame's impulse −m a_tank Δt times the mean of the water's velocity at
/// the step's two ends, exact for the step's constant a_tank) against the
/// change of the water's mechanical energy. Without viscosity and with a pressure that only
/// does work through the walls, E − E₀ − W can only fall (dissipation); a rise is energy
/// the scheme made up.
#[derive(Debug)]
pub struct Monitor {
    rho: f64,
    g: [f64; 2],
    /// Energy at the start, J/m.
    pub initial: Energy,
    /// Energy now, J/m.
    pub energy: Energy,
    /// Work put in so far, J/m.
    pub work: f64,
    /// The largest E − E₀ − W seen, J/m (0 at the start).
    pub max_excess: f64,
    /// When it was seen, s.
    pub max_excess_at: f64,
    /// The largest |⟨α⟩_V − 1| (see [`voronoi_density_ratio`]): the water's area criterion.
    pub worst_area_change: f64,
    /// When the worst compression was seen (s) and over how many closed cells: a thin jet or
    /// sheet may leave only a handful, and then ⟨α⟩_V is the packing of those few, not of the
    /// water.
    pub worst_area_change_at: (f64, usize),
    /// ⟨α⟩_V then: below 1, the water had expanded; above 1, it was compressed.
    pub worst_ratio: f64,
    /// The largest |⟨α⟩_V − 1| over the clearly interior fluid alone, the particles the
    /// kernel sum below averages: beside it, it shows what disorder does to the kernel sum;
    /// beside the whole water's, how much of a change lies in the band under the surface.
    pub worst_interior_area_change: f64,
    /// The largest |⟨α⟩ − 1| of the kernel sum over the interior fluid (see
    /// [`mean_density_ratio`]), kept for comparison: it also reads disorder as compression.
    pub worst_kernel_area_change: f64,
    /// When it was seen (s) and over how many interior particles.
    pub worst_kernel_area_change_at: (f64, usize),
    /// The largest pressure-solver iteration count of a step.
    pub max_iterations: usize,
    /// The most fluid particles a step tied to a nearly coincident partner's pressure
    /// ([`StepReport::tied_particles`]), and the particle-steps so tied over the run.
    pub max_tied: usize,
    pub tied_particle_steps: u64,
    pub steps: u64,
    /// Simulated time, s.
    pub time: f64,
    /// The piston's power at the last state seen, W/m.
    piston_power: f64,
    /// The water's momentum at the last state seen, kg m/s per m; kept only for a swaying
    /// tank, whose frame's work needs it.
    momentum: Option<[f64; 2]>,
    /// Neighbour lists at the state's present positions for the Voronoi cells (the step's
    /// own lists were built before the step's motion).
    grid: CellGrid,
    cells: NeighborLists,
}

/// The reach of the Voronoi cells' neighbour lists, in particle spacings: a cell is counted
/// when its vertices lie within half of it, 1.5 Δx (a lattice cell's reach 0.71 Δx).
const CELL_REACH: f64 = 3.0;

impl Monitor {
    /// Starts watching `sim` in its present state.
    pub fn new(sim: &Simulation) -> Self {
        let scene = sim.scene();
        let (rho, g) = (scene.fluid.density, scene.fluid.gravity);
        let e = energy(sim.particles(), rho, g);
        Self {
            rho,
            g,
            initial: e,
            energy: e,
            work: 0.0,
            max_excess: 0.0,
            max_excess_at: sim.time(),
            worst_area_change: 0.0,
            worst_area_change_at: (sim.time(), 0),
            worst_ratio: 1.0,
            worst_interior_area_change: 0.0,
            worst_kernel_area_change: 0.0,
            worst_kernel_area_change_at: (sim.time(), 0),
            max_iterations: 0,
            max_tied: 0,
            tied_particle_steps: 0,
            steps: 0,
            time: sim.time(),
            piston_power: piston_power(sim.particles()),
            momentum: scene.effects.tank_motion.map(|_| Self::momentum(sim)),
            grid: CellGrid::default(),
            cells: NeighborLists::default(),
        }
    }

    /// The water's momentum Σ m u, kg m/s per m.
    fn momentum(sim: &Simulation) -> [f64; 2] {
        let ps = sim.particles();
        let rho = sim.scene().fluid.density;
        ps.fluid().fold([0.0; 2], |m, i| {
            let mi = rho * ps.vol[i];
            [m[0] + mi * ps.vel[i][0], m[1] + mi * ps.vel[i][1]]
        })
    }

    /// Takes in the step `r` that `sim` has just made; an error when a fluid particle has left
    /// the water domain.
    pub fn observe(&mut self, sim: &Simulation, r: &StepReport) -> Result<(), Containment> {
        let ps = sim.particles();
        let ws = sim.workspace();
        let cfg = sim.config();
        check_containment(ps, &cfg.half_planes, ws.piston_face)?;
        // the piston: its pressure force times its speed, trapezoidal over the step
        let p = piston_power(ps);
        self.work += 0.5 * (self.piston_power + p) * r.dt;
        self.piston_power = p;
        // the frame: the body force −m a_tank is constant over the step (the acceleration at
        // its midpoint), and an impulse F Δt changes ½m|u|² by F Δt·(uⁿ + uⁿ⁺¹)/2 exactly, so
        // its share of the kinetic energy's change is −a·(Σ m uⁿ + Σ m uⁿ⁺¹)/2 Δt
        if let Some(m0) = self.momentum {
            let a = ws.frame_accel;
            let m = Self::momentum(sim);
            let mean = [0.5 * (m0[0] + m[0]), 0.5 * (m0[1] + m[1])];
            self.work -= (a[0] * mean[0] + a[1] * mean[1]) * r.dt;
            self.momentum = Some(m);
        }
        self.energy = energy(ps, self.rho, self.g);
        let excess = self.energy.total() - self.initial.total() - self.work;
        if excess > self.max_excess {
            self.max_excess = excess;
            self.max_excess_at = r.time;
        }
        let reach = CELL_REACH * ps.dx;
        self.grid.build(&ps.pos, reach);
        self.cells.rebuild(&self.grid, &ps.pos, reach);
        let [all, interior] = voronoi_density_ratios(ps, &self.cells, &ws.interior);
        if let Some((a, closed)) = all {
            let c = (a - 1.0).abs();
            if c > self.worst_area_change {
                self.worst_area_change = c;
                self.worst_area_change_at = (r.time, closed);
                self.worst_ratio = a;
            }
        }
        if let Some((a, _)) = interior {
            self.worst_interior_area_change = self.worst_interior_area_change.max((a - 1.0).abs());
        }
        if let Some((a, interior)) =
            mean_density_ratio(ps, &ws.nbr, &ws.interior, &cfg.kernel, cfg.lattice_sum)
        {
            let c = (a - 1.0).abs();
            if c > self.worst_kernel_area_change {
                self.worst_kernel_area_change = c;
                self.worst_kernel_area_change_at = (r.time, interior);
            }
        }
        self.max_iterations = self.max_iterations.max(r.solver_iterations);
        self.max_tied = self.max_tied.max(r.tied_particles);
        self.tied_particle_steps += r.tied_particles as u64;
        self.steps += 1;
        self.time = r.time;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_fluid(pos: [f64; 2], vel: [f64; 2]) -> Particles {
        let mut ps = Particles {
            dx: 0.1,
            ..Default::default()
        };
        ps.push(Kind::Fluid, pos, 0.01, [0.0; 2], 0);
        ps.vel[0] = vel;
        ps
    }

    #[test]
    fn energy_of_one_particle() {
        let ps = one_fluid([0.0, 2.0], [3.0, 4.0]);
        let e = energy(&ps, 1000.0, [0.0, -9.81]);
        assert!((e.kinetic - 0.5 * 10.0 * 25.0).abs() < 1e-12);
        assert!((e.potential - 10.0 * 9.81 * 2.0).abs() < 1e-9);
    }

    #[test]
    fn containment_names_the_wall_and_the_piston() {
        let floor = ([0.0, 0.0], [0.0, -1.0]);
        assert_eq!(
            check_containment(&one_fluid([0.5, 0.1], [0.0; 2]), &[floor], None),
            Ok(())
        );
        let below = check_containment(&one_fluid([0.5, -0.01], [0.0; 2]), &[floor], None);
        assert!(matches!(
            below,
            Err(Containment::InsideWall { particle: 0, .. })
        ));
        let behind = check_containment(&one_fluid([0.05, 0.1], [0.0; 2]), &[floor], Some(0.1));
        assert!(matches!(behind, Err(Containment::BehindPiston { .. })));
        let nan = check_containment(&one_fluid([0.5, 0.1], [f64::NAN, 0.0]), &[floor], None);
        assert!(matches!(nan, Err(Containment::NonFinite { .. })));
    }

    /// A lattice of `n` × `n` fluid particles `dx` apart along x and `dy` along y, each of
    /// volume `vol`, moved by `jitter(k)` (k the particle's index).
    fn lattice(
        n: usize,
        dx: f64,
        dy: f64,
        vol: f64,
        jitter: impl Fn(usize) -> [f64; 2],
    ) -> Particles {
        let mut ps = Particles {
            dx,
            ..Default::default()
        };
        for k in 0..n * n {
            let [jx, jy] = jitter(k);
            let pos = [(k % n) as f64 * dx + jx, (k / n) as f64 * dy + jy];
            ps.push(Kind::Fluid, pos, vol, [0.0; 2], 0);
        }
        ps
    }

    fn lists(ps: &Particles, radius: f64) -> NeighborLists {
        let mut grid = CellGrid::default();
        let mut nbr = NeighborLists::default();
        grid.build(&ps.pos, radius);
        nbr.rebuild(&grid, &ps.pos, radius);
        nbr
    }

    #[test]
    fn voronoi_ratio_reads_the_lattice_and_a_uniform_compression_exactly() {
        let dx = 0.01;
        let ps = lattice(30, dx, dx, dx * dx, |_| [0.0; 2]);
        let (a, closed) = voronoi_density_ratio(&ps, &lists(&ps, CELL_REACH * dx)).unwrap();
        assert!((a - 1.0).abs() < 1e-12, "{a}");
        // the edge particles' cells are open
        assert_eq!(closed, 28 * 28);
        // the same particles 2 % closer along x: 2 % less area
        let ps = lattice(30, 0.98 * dx, dx, dx * dx, |_| [0.0; 2]);
        let (a, _) = voronoi_density_ratio(&ps, &lists(&ps, CELL_REACH * dx)).unwrap();
        assert!((a - 1.0 / 0.98).abs() < 1e-12, "{a}");
    }

    #[test]
    fn disorder_moves_the_kernel_sum_not_the_voronoi_ratio() {
        // a 40 × 40 lattice, each particle moved by up to ±0.2 Δx in x and y (a fixed
        // pseudo-random sequence): the same water, disordered
        let (n, dx) = (40, 0.01);
        let mut state = 12345u64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let offsets: Vec<[f64; 2]> = (0..n * n)
            .map(|_| [0.2 * dx * uniform(), 0.2 * dx * uniform()])
            .collect();
        let ordered = lattice(n, dx, dx, dx * dx, |_| [0.0; 2]);
        let disordered = lattice(n, dx, dx, dx * dx, |k| offsets[k]);
        let (a, _) =
            voronoi_density_ratio(&disordered, &lists(&disordered, CELL_REACH * dx)).unwrap();
        assert!((a - 1.0).abs() < 3e-3, "Voronoi ratio {a}");
        // the kernel sum over the particles whose support lies inside the block
        let kernel = Kernel::new(crate::case::KernelKind::WendlandC2, 1.3 * dx);
        let sum = |ps: &Particles| {
            let nbr = lists(ps, kernel.support());
            let margin = kernel.support() + 0.3 * dx;
            let inner: Vec<bool> = ps
                .pos
                .iter()
                .map(|p| {
                    p.iter()
                        .all(|&c| c > margin && c < (n - 1) as f64 * dx - margin)
                })
                .collect();
            mean_density_ratio(ps, &nbr, &inner, &kernel, 1.0)
                .unwrap()
                .0
        };
        let kernel_ratio = sum(&disordered) / sum(&ordered);
        assert!(kernel_ratio > 1.01, "kernel-sum ratio {kernel_ratio}");
    }

    #[test]
    fn piston_power_is_pressure_times_face_times_speed() {
        let mut ps = Particles {
            dx: 0.1,
            ..Default::default()
        };
        // a piston face at the left, normal −x (out of the water), moving +x at 2 m/s
        ps.push(Kind::Wall, [0.0, 0.05], 0.01, [-1.0, 0.0], 0);
        ps.push(Kind::Dummy, [-0.1, 0.05], 0.01, [-1.0, 0.0], 0);
        ps.vel = vec![[2.0, 0.0]; 2];
        ps.p = vec![500.0, 9999.0];
        ps.piston = vec![0, 1];
        assert!((piston_power(&ps) - 500.0 * 0.1 * 2.0).abs() < 1e-12);
    }
}
