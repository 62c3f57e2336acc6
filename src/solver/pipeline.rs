//! The step as an ordered list of stages built from the scene.
//!
//! "Off means absent": a stage exists only when the scene calls for it (viscosity, shifting,
//! the predicted density when γ > 0, each sensor), so an effect the scene does not name has
//! no code on the hot path. The pipeline lists its stages and accumulates the wall time spent
//! in each.

use super::effects;
use super::linear::{LinearSolver, SolveError};
use super::{Clock, Config, Workspace, corrector, dot, free_surface, norm, ppe};
use crate::case::{FreeSurfaceMethod, Scene};
use crate::diagnostics::energy;
use crate::particles::{Kind, Particles};
use crate::wavemaker::PistonMotion;
use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant};

/// What went wrong inside a stage.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StageFailure {
    #[error(
        "time step {dt:.3e} s (limited by {limit}) is below dt_min = {dt_min:.3e} s: the flow is faster than dt_min allows, or the run is blowing up"
    )]
    TimeStepTooSmall { dt: f64, dt_min: f64, limit: String },
    #[error("pressure solve failed ({0}); the direct fallback failed too ({1})")]
    Solve(SolveError, SolveError),
    #[error("non-finite {what} at particle {particle} ({kind:?}) at ({x:.4}, {y:.4}) m")]
    NonFinite {
        what: &'static str,
        particle: usize,
        kind: Kind,
        x: f64,
        y: f64,
    },
    #[error(
        "fluid particle {particle} left the tank: at ({x:.4}, {y:.4}) m, tank is x ∈ [{x0}, {x1}], y ≥ {y0} m"
    )]
    Escaped {
        particle: usize,
        x: f64,
        y: f64,
        x0: f64,
        x1: f64,
        y0: f64,
    },
    #[error(
        "fluid particle {particle} was flung to y = {y:.4e} m, above y = {limit:.4} m ({tank_sizes} tank sizes above the tank): the run is blowing up"
    )]
    FlungUp {
        particle: usize,
        y: f64,
        limit: f64,
        tank_sizes: f64,
    },
    #[error(
        "fluid particle {particle} at ({x:.4}, {y:.4}) m moves at {speed:.4e} m/s, more than {limit:.1} m/s ({sqrt_gl} √(gL), L the tank's largest extent): the run is blowing up"
    )]
    TooFast {
        particle: usize,
        speed: f64,
        limit: f64,
        sqrt_gl: f64,
        x: f64,
        y: f64,
    },
    #[error(
        "the water gained {gained:.4e} J/m of kinetic and potential energy in one step, more than {fraction} of its potential energy above the bed at the start ({scale:.4e} J/m); the fastest fluid particle, {particle} at ({x:.4}, {y:.4}) m, moves at {speed:.4e} m/s: the run is blowing up"
    )]
    EnergyJump {
        gained: f64,
        fraction: f64,
        scale: f64,
        particle: usize,
        speed: f64,
        x: f64,
        y: f64,
    },
    #[error(
        "the water collapsed at particle {particle}, ({x:.4}, {y:.4}) m: its kernel sum is {alpha:.2} times that of the initial lattice (more than {limit}): particles are piling onto each other"
    )]
    Collapsed {
        particle: usize,
        alpha: f64,
        limit: f64,
        x: f64,
        y: f64,
    },
    #[error(
        "fluid particle {particle} passed through the piston: at ({x:.4}, {y:.4}) m, piston face at x = {face:.4} m"
    )]
    ThroughPiston {
        particle: usize,
        x: f64,
        y: f64,
        face: f64,
    },
}

/// The kernel-sum density ratio beyond which the sanity checks call the water collapsed. The
/// cases of `cases/` stay below 1.2 (the square dam break's overturning jet reaches 1.15).
const COLLAPSE_ALPHA: f64 = 2.0;

/// One stage of the step.
pub trait Stage: Send {
    /// Name as shown in listings and timings.
    fn name(&self) -> String;
    fn run(
        &mut self,
        ps: &mut Particles,
        ws: &mut Workspace,
        cfg: &Config,
        clock: &Clock,
    ) -> Result<(), StageFailure>;
}

/// A stage from a name and a closure.
struct FnStage<F> {
    name: String,
    f: F,
}

impl<F> Stage for FnStage<F>
where
    F: FnMut(&mut Particles, &mut Workspace, &Config, &Clock) -> Result<(), StageFailure> + Send,
{
    fn name(&self) -> String {
        self.name.clone()
    }
    fn run(
        &mut self,
        ps: &mut Particles,
        ws: &mut Workspace,
        cfg: &Config,
        clock: &Clock,
    ) -> Result<(), StageFailure> {
        (self.f)(ps, ws, cfg, clock)
    }
}

fn stage<F>(name: impl Into<String>, f: F) -> Box<dyn Stage>
where
    F: FnMut(&mut Particles, &mut Workspace, &Config, &Clock) -> Result<(), StageFailure>
        + Send
        + 'static,
{
    Box::new(FnStage {
        name: name.into(),
        f,
    })
}

/// The ordered physics stages of one step, with their accumulated timings.
pub struct Pipeline {
    stages: Vec<Box<dyn Stage>>,
    times: Vec<Duration>,
    piston: Option<PistonSlot>,
    ledger: Option<EnergyLedger>,
}

/// Per stage, the change it made to the fluid's kinetic and potential energy, summed over the
/// steps since the ledger was started (J/m): which stage adds the energy that a hard case
/// finds above the work put in. A diagnostic, kept only when asked for (two energy sums over
/// the fluid per stage and step).
#[derive(Debug, Clone)]
struct EnergyLedger {
    rho: f64,
    g: [f64; 2],
    change: Vec<[f64; 2]>,
}

/// The piston's motion source, replaceable while the run goes (a ROS 2 topic, an FMU input).
pub type PistonSlot = Arc<RwLock<Arc<dyn PistonMotion>>>;

/// Solves the assembled pressure system into `ws.solution`, warm-started from `ps.p`. When
/// the iterative method fails, each cluster of the matrix that no free-surface row reaches
/// (water the free-surface test left detached from any surface, which makes the matrix
/// singular) gets its highest particle put on the surface, and the system is re-assembled and
/// solved again; what still fails goes to the direct solver, and the step fails only when
/// that does too.
pub(crate) fn solve_pressure(
    solver: &mut LinearSolver,
    ps: &mut Particles,
    ws: &mut Workspace,
    cfg: &Config,
    clock: &Clock,
) -> Result<crate::solver::linear::SolveStats, StageFailure> {
    // every attempt starts from the last step's pressure
    fn warm_start(ps: &Particles, ws: &mut Workspace) {
        ws.solution.clear();
        ws.solution.extend_from_slice(&ps.p);
    }
    let iterative = |solver: &mut LinearSolver, ps: &Particles, ws: &mut Workspace| {
        warm_start(ps, ws);
        solver.solve(&ws.matrix, &ws.rhs, &mut ws.solution)
    };
    let first = match iterative(solver, ps, ws) {
        Ok(s) => return Ok(s),
        Err(e) => e,
    };
    let flagged = ppe::anchor_floating_clusters(ps, ws, cfg);
    if flagged > 0 {
        ws.floating_particles_anchored += flagged as u64;
        ppe::assemble(ps, ws, cfg, clock);
        if let Ok(s) = iterative(solver, ps, ws) {
            return Ok(s);
        }
    }
    warm_start(ps, ws);
    let s = LinearSolver::solve_direct(&ws.matrix, &ws.rhs, &mut ws.solution)
        .map_err(|e| StageFailure::Solve(first, e))?;
    ws.fallback_solves += 1;
    Ok(s)
}

fn piston_state(slot: &PistonSlot, t: f64) -> crate::wavemaker::PistonState {
    slot.read().unwrap_or_else(|e| e.into_inner()).state(t)
}

impl Pipeline {
    /// Builds the stages the scene calls for; `ps` is the initial particle layout.
    pub fn build(scene: &Scene, ps: &Particles) -> Self {
        let mut stages: Vec<Box<dyn Stage>> = Vec::new();
        let mut piston_motion: Option<(PistonSlot, Vec<f64>, f64)> = None;
        stages.push(stage("neighbour search (cell list)", |ps, ws, cfg, _| {
            ws.grid.build(&ps.pos, cfg.search_radius);
            ws.nbr.rebuild(&ws.grid, &ps.pos, cfg.search_radius);
            Ok(())
        }));
        if let Some(m) = scene.effects.tank_motion {
            stages.push(stage(
                "tank motion: sway, in the tank's frame (Souto-Iglesias 2006)",
                move |_, ws, _, clock| {
                    effects::sway(ws, clock, &m);
                    Ok(())
                },
            ));
        }
        stages.push(stage("predictor: gravity", |ps, ws, cfg, clock| {
            effects::predict_gravity(ps, ws, cfg, clock);
            Ok(())
        }));
        if let Some(v) = scene.effects.viscosity {
            stages.push(stage(
                "predictor: laminar viscosity (Morris 1997)",
                move |ps, ws, cfg, clock| {
                    effects::predict_viscosity(ps, ws, cfg, clock, v.nu);
                    Ok(())
                },
            ));
        }
        if let Some(wm) = &scene.wave_maker {
            let motion: PistonSlot = Arc::new(RwLock::new(Arc::from(
                wm.motion.build(crate::solver::norm(scene.fluid.gravity)),
            )));
            let name = match wm.motion {
                crate::case::PistonMotionSpec::Goring { .. } => "Goring 1978 solitary wave",
                crate::case::PistonMotionSpec::Sinusoidal { .. } => "sinusoidal stroke",
                crate::case::PistonMotionSpec::TimeSeries { .. } => "time series",
            };
            let m = motion.clone();
            stages.push(stage(
                format!("wave maker: piston velocity at tⁿ⁺¹ ({name})"),
                move |ps, ws, _, clock| {
                    let u = piston_state(&m, clock.t + clock.dt).u;
                    for &i in &ps.piston {
                        ps.vel[i as usize] = [u, 0.0];
                        ws.v_star[i as usize] = [u, 0.0];
                    }
                    Ok(())
                },
            ));
            piston_motion = Some((
                motion,
                ps.piston
                    .iter()
                    .map(|&i| ps.pos[i as usize][0])
                    .collect::<Vec<f64>>(),
                wm.x,
            ));
        }
        let fs_name = match scene.pressure.free_surface {
            FreeSurfaceMethod::FiveCondition { .. } => {
                "free surface: five-condition (Zheng, Duan & Ma 2012)"
            }
            FreeSurfaceMethod::PositionDivergence { .. } => {
                "free surface: position divergence (Lee et al. 2008)"
            }
        };
        stages.push(stage(fs_name, |ps, ws, cfg, _| {
            free_surface::visibility(ps, ws, cfg);
            free_surface::density_ratio(ps, ws, cfg);
            free_surface::identify(ps, ws, cfg);
            Ok(())
        }));
        stages.push(stage(
            "wall conditions (seed Eq. 5)",
            |ps, ws, cfg, clock| {
                ppe::wall_values(ps, ws, cfg, clock);
                Ok(())
            },
        ));
        if scene.pressure.gamma > 0.0 {
            stages.push(stage("predicted density ρ*", |ps, ws, cfg, clock| {
                ppe::predicted_density(ps, ws, cfg, clock);
                Ok(())
            }));
        }
        stages.push(stage(
            "pressure assembly (ISPH_R, seed Eq. 3)",
            |ps, ws, cfg, clock| {
                ppe::assemble(ps, ws, cfg, clock);
                Ok(())
            },
        ));
        let mut solver = LinearSolver::new(scene.solver);
        // block ILU(0) cuts the tank across its longer side: the blocks are slabs along it
        let tank = scene.tank.bounds();
        let axis = usize::from(tank.y[1] - tank.y[0] > tank.x[1] - tank.x[0]);
        stages.push(stage(
            format!("pressure solve ({})", solver.name()),
            move |ps, ws, cfg, clock| {
                if solver.is_blocked() {
                    solver.set_row_keys(ps.pos.iter().map(|p| p[axis]));
                }
                ws.solve = solve_pressure(&mut solver, ps, ws, cfg, clock)?;
                ps.p.copy_from_slice(&ws.solution);
                Ok(())
            },
        ));
        if scene.pressure.smoothing {
            stages.push(stage(
                "pressure smoothing (MLS, MLPG_R)",
                |ps, ws, cfg, _| {
                    corrector::smooth_pressure(ps, ws, cfg);
                    Ok(())
                },
            ));
        }
        stages.push(stage("corrector", |ps, ws, cfg, clock| {
            corrector::correct(ps, ws, cfg, clock);
            Ok(())
        }));
        let piston = piston_motion.as_ref().map(|(m, _, _)| m.clone());
        if let Some((m, rest, face)) = piston_motion {
            stages.push(stage(
                "wave maker: piston position at tⁿ⁺¹",
                move |ps, ws, _, clock| {
                    let x = piston_state(&m, clock.t + clock.dt).x;
                    for (&i, &x0) in ps.piston.iter().zip(&rest) {
                        ps.pos[i as usize][0] = x0 + x;
                    }
                    ws.piston_face = Some(face + x);
                    Ok(())
                },
            ));
        }
        if let Some(d) = scene.effects.damping {
            stages.push(stage(
                "damping zone (sponge layer, Israeli & Orszag 1981)",
                move |ps, _, _, clock| {
                    effects::damp(ps, clock, &d);
                    Ok(())
                },
            ));
        }
        if let Some(s) = scene.effects.shifting {
            stages.push(stage(
                "particle shifting (Lind et al. 2012)",
                move |ps, ws, cfg, clock| {
                    effects::shift(ps, ws, cfg, clock, s.coefficient);
                    Ok(())
                },
            ));
        }
        if let Some(c) = scene.effects.collision {
            stages.push(stage(
                "particle collision (Ma & Zhou 2009)",
                move |ps, ws, cfg, _| {
                    effects::collide(ps, ws, cfg, c.distance, c.restitution);
                    Ok(())
                },
            ));
        }
        stages.push(stage("wall clamp", |ps, ws, cfg, _| {
            effects::wall_clamp(ps, ws, cfg);
            Ok(())
        }));
        let scale = energy_scale(
            ps,
            scene.fluid.density,
            scene.fluid.gravity,
            scene.tank.bounds().y[0],
        );
        stages.push(stage("sanity checks", move |ps, ws, cfg, clock| {
            check(ps, cfg)?;
            energy_jump(ps, ws, cfg, clock.dt, scale)?;
            // water that packs twice as densely as it started has collapsed: without shifting,
            // the swaying tank piled particles 146-fold and ran on (measured), and nothing
            // else stopped it
            if let Some(i) = ps
                .fluid()
                .find(|&i| ws.alpha.get(i).is_some_and(|&a| a > COLLAPSE_ALPHA))
            {
                return Err(StageFailure::Collapsed {
                    particle: i,
                    alpha: ws.alpha[i],
                    limit: COLLAPSE_ALPHA,
                    x: ps.pos[i][0],
                    y: ps.pos[i][1],
                });
            }
            // no fluid particle may be behind the piston face (after the wall clamp)
            if let Some(face) = ws.piston_face {
                let tol = 1e-3 * ps.dx;
                if let Some(i) = ps.fluid().find(|&i| ps.pos[i][0] < face - tol) {
                    return Err(StageFailure::ThroughPiston {
                        particle: i,
                        x: ps.pos[i][0],
                        y: ps.pos[i][1],
                        face,
                    });
                }
            }
            Ok(())
        }));
        let times = vec![Duration::ZERO; stages.len()];
        Self {
            ledger: None,
            stages,
            times,
            piston,
        }
    }

    /// The piston's motion source, when the scene has a wave maker.
    pub fn piston(&self) -> Option<&PistonSlot> {
        self.piston.as_ref()
    }

    /// Names of the stages, in order.
    pub fn stage_names(&self) -> Vec<String> {
        self.stages.iter().map(|s| s.name()).collect()
    }

    /// Starts (or restarts) the energy ledger, with the energies of density `rho` and gravity
    /// `g` (those of [`crate::diagnostics::energy`]).
    pub fn keep_energy_ledger(&mut self, rho: f64, g: [f64; 2]) {
        self.ledger = Some(EnergyLedger {
            rho,
            g,
            change: vec![[0.0; 2]; self.stages.len()],
        });
    }

    /// (name, [ΔKE, ΔPE] in J/m) per stage since the ledger started; None when not kept. A
    /// failed step's stages count up to the failure (the state is then rolled back).
    pub fn energy_ledger(&self) -> Option<Vec<(String, [f64; 2])>> {
        let l = self.ledger.as_ref()?;
        Some(
            self.stages
                .iter()
                .map(|s| s.name())
                .zip(l.change.iter().copied())
                .collect(),
        )
    }

    /// (name, accumulated wall time) per stage.
    pub fn timings(&self) -> Vec<(String, Duration)> {
        self.stages
            .iter()
            .map(|s| s.name())
            .zip(self.times.iter().copied())
            .collect()
    }

    /// Runs every stage once; on failure returns the failing stage's name and why.
    pub fn run(
        &mut self,
        ps: &mut Particles,
        ws: &mut Workspace,
        cfg: &Config,
        clock: &Clock,
    ) -> Result<(), (String, StageFailure)> {
        for (k, (s, t)) in self
            .stages
            .iter_mut()
            .zip(self.times.iter_mut())
            .enumerate()
        {
            let start = Instant::now();
            let before = self.ledger.as_ref().map(|l| energy(ps, l.rho, l.g));
            let r = s.run(ps, ws, cfg, clock);
            *t += start.elapsed();
            if let (Some(l), Some(e0)) = (&mut self.ledger, before) {
                let e1 = energy(ps, l.rho, l.g);
                l.change[k][0] += e1.kinetic - e0.kinetic;
                l.change[k][1] += e1.potential - e0.potential;
            }
            r.map_err(|e| (s.name(), e))?;
        }
        Ok(())
    }
}

/// The water's potential energy above the bed, ρ|g|Σ_fluid V (y − y_bed), J/m: the scale of
/// [`energy_jump`]; 0 without gravity, which turns that check off.
fn energy_scale(ps: &Particles, rho: f64, g: [f64; 2], bed: f64) -> f64 {
    let g = norm(g);
    ps.fluid()
        .map(|i| rho * g * ps.vol[i] * (ps.pos[i][1] - bed).max(0.0))
        .sum()
}

/// Fails the step when the water gained more than [`super::ENERGY_JUMP`] × `scale` of
/// mechanical energy in it: the kinetic energy's change from the step's start (`ws.v_old`) plus
/// the potential energy's along the corrector's motion, −Δt Σ m g·uⁿ⁺¹ (g less the tank's
/// acceleration in a swaying tank's frame, so that the frame's work counts as potential).
/// Shifting's displacement is left out, which is small in a step. A piston's work is not
/// subtracted; it is far below the allowance (the fast piston's largest step: 2.1e-3).
fn energy_jump(
    ps: &Particles,
    ws: &Workspace,
    cfg: &Config,
    dt: f64,
    scale: f64,
) -> Result<(), StageFailure> {
    if scale <= 0.0 || ws.v_old.len() != ps.len() {
        return Ok(());
    }
    let g = ws.gravity(cfg);
    let gained: f64 = ps
        .fluid()
        .map(|i| {
            let (v, v0) = (ps.vel[i], ws.v_old[i]);
            let m = cfg.rho0 * ps.vol[i];
            0.5 * m * (dot(v, v) - dot(v0, v0)) - m * dt * dot(g, v)
        })
        .sum();
    if gained <= super::ENERGY_JUMP * scale {
        return Ok(());
    }
    let speed = |i: usize| norm(ps.vel[i]);
    let i = ps
        .fluid()
        .max_by(|&a, &b| speed(a).total_cmp(&speed(b)))
        .expect("water that gained energy has a fluid particle");
    Err(StageFailure::EnergyJump {
        gained,
        fraction: super::ENERGY_JUMP,
        scale,
        particle: i,
        speed: speed(i),
        x: ps.pos[i][0],
        y: ps.pos[i][1],
    })
}

/// NaN guards and the escape checks.
fn check(ps: &Particles, cfg: &Config) -> Result<(), StageFailure> {
    let [x0, x1, y0, _] = cfg.bounds;
    let tol = 1e-3 * ps.dx;
    let top = cfg.height_limit();
    let fastest = cfg.speed_limit();
    for i in 0..ps.len() {
        let (x, v, p) = (ps.pos[i], ps.vel[i], ps.p[i]);
        let bad = |what| StageFailure::NonFinite {
            what,
            particle: i,
            kind: ps.kind[i],
            x: x[0],
            y: x[1],
        };
        if !(x[0].is_finite() && x[1].is_finite()) {
            return Err(bad("position"));
        }
        if !(v[0].is_finite() && v[1].is_finite()) {
            return Err(bad("velocity"));
        }
        if !p.is_finite() {
            return Err(bad("pressure"));
        }
        if ps.kind[i] == Kind::Fluid && super::past_wall(&cfg.half_planes, x, tol).is_some() {
            return Err(StageFailure::Escaped {
                particle: i,
                x: x[0],
                y: x[1],
                x0,
                x1,
                y0,
            });
        }
        let speed = v[0].hypot(v[1]);
        if ps.kind[i] == Kind::Fluid && speed > fastest {
            return Err(StageFailure::TooFast {
                particle: i,
                speed,
                limit: fastest,
                sqrt_gl: super::SPEED_LIMIT_SQRT_GL,
                x: x[0],
                y: x[1],
            });
        }
        if ps.kind[i] == Kind::Fluid && x[1] > top {
            return Err(StageFailure::FlungUp {
                particle: i,
                y: x[1],
                limit: top,
                tank_sizes: super::HEIGHT_LIMIT_TANK_SIZES,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{StageFailure, check, energy_jump, energy_scale};
    use crate::particles::Kind;
    use crate::solver::Config;
    use std::path::Path;

    /// Spray may rise through the open top, but a fluid particle 100 tank sizes above it
    /// stops the run by name: it was flung there by a step that blew up.
    #[test]
    fn a_particle_flung_far_above_the_tank_stops_the_run() {
        let scene = crate::case::load(Path::new("cases/dam_break_square.toml"), &[]).unwrap();
        let cfg = Config::from_scene(&scene);
        let mut ps = crate::geometry::build(&scene);
        assert!(check(&ps, &cfg).is_ok());
        let i = ps.fluid().next().unwrap();
        let [_, x1, _, y1] = cfg.bounds;
        ps.pos[i][1] = y1 + 10.0 * x1; // high spray: allowed
        assert!(check(&ps, &cfg).is_ok());
        ps.pos[i][1] = 1.001 * cfg.height_limit();
        match check(&ps, &cfg) {
            Err(e @ StageFailure::FlungUp { particle, .. }) => {
                assert_eq!(particle, i);
                assert!(e.to_string().contains("100 tank sizes"), "{e}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(ps.kind[i], Kind::Fluid);
    }

    /// A fluid particle faster than 100 √(gL) stops the run by name (the a/80 dam break that
    /// shattered ran on with one at about 440 m/s); one just below the limit does not.
    #[test]
    fn a_particle_faster_than_the_tank_allows_stops_the_run() {
        let scene = crate::case::load(Path::new("cases/dam_break_square.toml"), &[]).unwrap();
        let cfg = Config::from_scene(&scene);
        let limit = cfg.speed_limit();
        // the square tank is 0.4 m long: 100 √(9.81 × 0.4) ≈ 198 m/s
        assert!((150.0..250.0).contains(&limit), "{limit}");
        let mut ps = crate::geometry::build(&scene);
        let i = ps.fluid().nth(7).unwrap();
        ps.vel[i] = [0.6 * limit, -0.79 * limit];
        assert!(check(&ps, &cfg).is_ok());
        ps.vel[i] = [0.6 * limit, -0.81 * limit];
        match check(&ps, &cfg) {
            Err(e @ StageFailure::TooFast { particle, .. }) => {
                assert_eq!(particle, i);
                assert!(e.to_string().contains("100 √(gL)"), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }
    /// A step that gives the water more than a tenth of its potential energy above the bed
    /// stops the run by name (the a/80 dam break without collision gained 0.74 of it in one
    /// step and ran on below the speed limit); a step just below does not, and gravity's own
    /// work, kinetic energy the water gains by falling, does not count.
    #[test]
    fn a_step_that_makes_energy_stops_the_run() {
        use crate::solver::{ENERGY_JUMP, Workspace};
        let scene = crate::case::load(Path::new("cases/dam_break_square.toml"), &[]).unwrap();
        let cfg = Config::from_scene(&scene);
        let mut ps = crate::geometry::build(&scene);
        let scale = energy_scale(&ps, 1000.0, [0.0, -9.81], 0.0);
        // the column a = 57.15 mm: ρ g a³/2 = 0.916 J/m
        assert!((scale / 0.9157 - 1.0).abs() < 0.01, "{scale}");
        let mut ws = Workspace {
            v_old: vec![[0.0; 2]; ps.len()],
            ..Default::default()
        };
        let dt = 1e-3;
        assert!(energy_jump(&ps, &ws, &cfg, dt, scale).is_ok());
        // the whole column falls freely for a step: kinetic energy that gravity gave
        let fluid: Vec<usize> = ps.fluid().collect();
        for &i in &fluid {
            ws.v_old[i] = [0.0, -1.0];
            ps.vel[i] = [0.0, -1.0 - 9.81 * dt];
        }
        assert!(energy_jump(&ps, &ws, &cfg, dt, scale).is_ok());
        for &i in &fluid {
            ws.v_old[i] = [0.0; 2];
            ps.vel[i] = [0.0; 2];
        }
        // one particle given sideways a kinetic energy just below, then just above the limit
        let i = fluid[123];
        let m = 1000.0 * ps.vol[i];
        let at = |f: f64| (2.0 * f * ENERGY_JUMP * scale / m).sqrt();
        ps.vel[i] = [at(0.99), 0.0];
        assert!(energy_jump(&ps, &ws, &cfg, dt, scale).is_ok());
        ps.vel[i] = [at(1.01), 0.0];
        match energy_jump(&ps, &ws, &cfg, dt, scale) {
            Err(e @ StageFailure::EnergyJump { particle, .. }) => {
                assert_eq!(particle, i);
                assert!(e.to_string().contains("blowing up"), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }
}
