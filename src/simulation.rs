//! The `Simulation`: state, the pipeline built from the scene, and the small surface every
//! front end drives — advance, then read the state and the sensor readings.

use crate::case::Scene;
use crate::diagnostics;
use crate::geometry;
use crate::particles::{Kind, Particles};
use crate::sensors::Sensor;
use crate::solver::effects::{DtLimit, StepSize, time_step};
use crate::solver::pipeline::{Pipeline, StageFailure};
use crate::solver::{Clock, Config, Workspace};
use crate::wavemaker::{PistonMotion, PistonState};
use serde::Serialize;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What one step did.
#[derive(Debug, Clone, Serialize)]
pub struct StepReport {
    pub step: u64,
    /// Simulated time at the end of the step, s.
    pub time: f64,
    pub dt: f64,
    pub dt_limit: DtLimit,
    /// The step the case's rules gave before a target cut it short (`dt` itself where no
    /// target did), s.
    pub uncut_dt: f64,
    pub solver_iterations: usize,
    pub solver_residual: f64,
    pub free_surface_particles: usize,
    pub clamped_particles: usize,
    /// Fluid particles whose pressure was tied to a nearly coincident partner's (closer than
    /// `solver::ppe::TWIN` spacings) instead of a Rankine row of their own.
    pub tied_particles: usize,
    /// Wall time of the step, s.
    pub wall_time: f64,
    /// One entry per sensor: its reading when it was due this step.
    pub readings: Vec<Option<f64>>,
}

/// A step that failed: where, when and why. The simulation keeps the last good state.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "step {step} (t = {time:.6} s → {target:.6} s, dt = {dt:.3e} s) failed in stage '{stage}': {failure}"
)]
pub struct StepError {
    pub step: u64,
    /// Time at the start of the failed step, s.
    pub time: f64,
    pub target: f64,
    pub dt: f64,
    pub stage: String,
    pub failure: Box<StageFailure>,
}

/// Everything a step depends on, so that a run restored from it continues bit for bit as the
/// original would have (the piston's motion source included). Taken by
/// [`Simulation::save_state`], given back by [`Simulation::restore_state`].
#[derive(Debug, Clone)]
pub struct SimState {
    pub particles: Particles,
    /// Simulated time, s.
    pub time: f64,
    pub step: u64,
    /// The last full (not target-clipped) step, s.
    pub dt_prev: Option<f64>,
    pub fallback_solves: u64,
    /// Particles anchored so far because no free-surface row reached their cluster.
    pub floating_particles_anchored: u64,
    /// The piston's motion source at the time of saving (None without a wave maker).
    pub piston: Option<Arc<dyn PistonMotion>>,
}

/// A state that does not belong to this simulation's scene.
#[derive(Debug, Clone, thiserror::Error)]
#[error("the saved state does not fit this case: {0}")]
pub struct StateMismatch(pub String);

/// Checks the positions of a saved state `b` (which may come from a file written by hand)
/// against the simulation's present particles `a`, of the same layout: every wall and dummy
/// particle that is not the piston's where it is now (they do not move), and every fluid
/// particle inside the tank ([`diagnostics::check_containment`]) and below
/// [`Config::height_limit`] (the limit the step's sanity checks apply, so that such a state is
/// refused on resuming, with its reason, rather than by the first step).
fn check_saved_positions(a: &Particles, b: &Particles, cfg: &Config) -> Result<(), StateMismatch> {
    let mut moves = vec![false; a.len()];
    for &i in &a.piston {
        moves[i as usize] = true;
    }
    for i in (0..a.len()).filter(|&i| a.kind[i] != Kind::Fluid) {
        if !moves[i] && a.pos[i] != b.pos[i] {
            let [x, y] = b.pos[i];
            let [x0, y0] = a.pos[i];
            return Err(StateMismatch(format!(
                "its {:?} particle {i} is at ({x}, {y}) m, this case has it at ({x0}, {y0}) m",
                a.kind[i]
            )));
        }
    }
    diagnostics::check_containment(b, &cfg.half_planes, None)
        .map_err(|e| StateMismatch(format!("its water is not inside this tank: {e}")))?;
    let top = cfg.height_limit();
    match b.fluid().find(|&i| b.pos[i][1] > top) {
        Some(i) => Err(StateMismatch(format!(
            "its fluid particle {i} is at y = {} m, more than {} tank sizes above the tank \
             (y = {top} m)",
            b.pos[i][1],
            crate::solver::HEIGHT_LIMIT_TANK_SIZES
        ))),
        None => Ok(()),
    }
}

/// The case has no wave maker, so there is no piston to drive.
#[derive(Debug, Clone, Copy, thiserror::Error)]
#[error("the case has no wave maker: add a [wave_maker] table to drive a piston")]
pub struct NoWaveMaker;

pub struct Simulation {
    scene: Scene,
    cfg: Config,
    ps: Particles,
    last_good: Particles,
    ws: Workspace,
    pipeline: Pipeline,
    sensors: Vec<Sensor>,
    sensor_time: Duration,
    t: f64,
    step: u64,
    dt_prev: Option<f64>,
}

impl Simulation {
    pub fn new(scene: Scene) -> Self {
        let cfg = Config::from_scene(&scene);
        let ps = geometry::build(&scene);
        let pipeline = Pipeline::build(&scene, &ps);
        let sensors = scene
            .sensors
            .iter()
            .map(|s| Sensor::from_spec(s, &scene))
            .collect();
        let mut ws = Workspace::default();
        ws.grid.build(&ps.pos, cfg.search_radius);
        ws.nbr.rebuild(&ws.grid, &ps.pos, cfg.search_radius);
        Self {
            scene,
            cfg,
            last_good: ps.clone(),
            ps,
            ws,
            pipeline,
            sensors,
            sensor_time: Duration::ZERO,
            t: 0.0,
            step: 0,
            dt_prev: None,
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    pub fn config(&self) -> &Config {
        &self.cfg
    }
    pub fn particles(&self) -> &Particles {
        &self.ps
    }
    pub fn workspace(&self) -> &Workspace {
        &self.ws
    }
    pub fn sensors(&self) -> &[Sensor] {
        &self.sensors
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// Solves where the iterative method failed and the direct LU took over.
    pub fn fallback_solves(&self) -> u64 {
        self.ws.fallback_solves
    }
    /// Fluid particles put on the free surface after a failed solve, as a detached blob the
    /// free-surface test missed (`solver::ppe::anchor_floating_clusters`), since this
    /// simulation was made.
    pub fn floating_particles_anchored(&self) -> u64 {
        self.ws.floating_particles_anchored
    }

    /// Replaces the piston's motion source from now on (an external command stream: a ROS 2
    /// topic, an FMU input). The piston is where the new source puts it at the next step.
    pub fn set_piston_motion(&mut self, motion: Arc<dyn PistonMotion>) -> Result<(), NoWaveMaker> {
        let slot = self.pipeline.piston().ok_or(NoWaveMaker)?;
        *slot.write().unwrap_or_else(|e| e.into_inner()) = motion;
        Ok(())
    }

    /// A copy of the state a step depends on (cheap enough to take every communication step
    /// of a co-simulation: one copy of the particle columns).
    pub fn save_state(&self) -> SimState {
        SimState {
            particles: self.ps.clone(),
            time: self.t,
            step: self.step,
            dt_prev: self.dt_prev,
            fallback_solves: self.ws.fallback_solves,
            floating_particles_anchored: self.ws.floating_particles_anchored,
            piston: self
                .pipeline
                .piston()
                .map(|m| m.read().unwrap_or_else(|e| e.into_inner()).clone()),
        }
    }

    /// Puts the simulation back into a saved state; the next steps repeat bit for bit what
    /// followed the save. Refuses a state of another scene (different particle layout).
    pub fn restore_state(&mut self, s: &SimState) -> Result<(), StateMismatch> {
        let (a, b) = (&self.ps, &s.particles);
        if a.len() != b.len() || a.kind != b.kind || a.dx != b.dx || a.piston != b.piston {
            return Err(StateMismatch(format!(
                "it has {} particles (spacing {} m), this case {} (spacing {} m)",
                b.len(),
                b.dx,
                a.len(),
                a.dx
            )));
        }
        if s.piston.is_some() != self.pipeline.piston().is_some() {
            return Err(StateMismatch(
                "one has a wave maker and the other has not".into(),
            ));
        }
        check_saved_positions(a, b, &self.cfg)?;
        self.ps.clone_from(&s.particles);
        self.t = s.time;
        self.step = s.step;
        self.dt_prev = s.dt_prev;
        self.ws.fallback_solves = s.fallback_solves;
        self.ws.floating_particles_anchored = s.floating_particles_anchored;
        // the neighbour lists of the restored positions, for anything read before the next step
        self.ws.grid.build(&self.ps.pos, self.cfg.search_radius);
        self.ws
            .nbr
            .rebuild(&self.ws.grid, &self.ps.pos, self.cfg.search_radius);
        if let (Some(slot), Some(m)) = (self.pipeline.piston(), &s.piston) {
            *slot.write().unwrap_or_else(|e| e.into_inner()) = m.clone();
        }
        Ok(())
    }

    /// The piston's motion at the current time (None without a wave maker).
    pub fn piston_state(&self) -> Option<PistonState> {
        self.pipeline
            .piston()
            .map(|m| m.read().unwrap_or_else(|e| e.into_inner()).state(self.t))
    }

    /// Starts keeping, per stage, the change it makes to the water's kinetic and potential
    /// energy (the energies of [`crate::diagnostics::Monitor`]); a diagnostic that costs two
    /// sums over the fluid per stage and step, off unless called.
    pub fn keep_energy_ledger(&mut self) {
        let f = &self.scene.fluid;
        self.pipeline.keep_energy_ledger(f.density, f.gravity);
    }

    /// (stage, [ΔKE, ΔPE] in J/m) since [`Self::keep_energy_ledger`]; None when not kept.
    pub fn energy_ledger(&self) -> Option<Vec<(String, [f64; 2])>> {
        self.pipeline.energy_ledger()
    }

    /// Names of the stages of a step, physics then sensors.
    pub fn stage_names(&self) -> Vec<String> {
        let mut v = self.pipeline.stage_names();
        v.extend(
            self.sensors
                .iter()
                .map(|s| format!("sensor {} ({})", s.name, s.label())),
        );
        v
    }

    /// Accumulated wall time per stage; the sensors are reported together.
    pub fn stage_timings(&self) -> Vec<(String, Duration)> {
        let mut v = self.pipeline.timings();
        if !self.sensors.is_empty() {
            v.push(("sensors".into(), self.sensor_time));
        }
        v
    }

    /// The time the next [`step_towards`](Self::step_towards)`(t_target)` would end at, without
    /// taking it (the same time-step rule). A front end that must not let the run pass an
    /// input's horizon (the ROS 2 node in lockstep) asks this before stepping, so its steps
    /// are the ones an unconstrained run takes.
    pub fn next_step_end(&self, t_target: f64) -> f64 {
        let StepSize { dt, limit, .. } =
            time_step(&self.ps, &self.cfg, self.dt_prev, self.t, t_target);
        if limit == DtLimit::Target {
            t_target
        } else {
            self.t + dt
        }
    }

    /// Takes one step, no further than `t_target`. On failure the state is rolled back to
    /// the start of the step.
    ///
    /// The step runs on a thread of rayon's pool (`rayon::scope` moves it there when it is
    /// called from outside, as the CLI, the FMU and the ROS 2 node do; inside a pool it runs in
    /// place). From outside, each of the step's hundred or so parallel loops would otherwise
    /// be queued to the pool on its own, the caller sleeping and waking for every one: on this
    /// machine that made the 1 570-particle dam break 1.55× slower on one thread and two
    /// (`benches/results/step_outside_pool.md`).
    pub fn step_towards(&mut self, t_target: f64) -> Result<StepReport, StepError> {
        rayon::scope(|_| self.step_in_pool(t_target))
    }

    fn step_in_pool(&mut self, t_target: f64) -> Result<StepReport, StepError> {
        let start = Instant::now();
        let StepSize {
            dt,
            limit: dt_limit,
            uncut_dt,
        } = time_step(&self.ps, &self.cfg, self.dt_prev, self.t, t_target);
        let clock = Clock {
            t: self.t,
            dt,
            step: self.step + 1,
            gamma: self.cfg.gamma * (dt / uncut_dt).min(1.0),
        };
        self.last_good.clone_from(&self.ps);
        let fail = |stage: String, failure: StageFailure| StepError {
            step: clock.step,
            time: clock.t,
            target: clock.t + dt,
            dt,
            stage,
            failure: Box::new(failure),
        };
        // a step shortened to reach a target is not one the flow forced
        let to_target = matches!(dt_limit, DtLimit::Target | DtLimit::Split);
        if dt < self.cfg.dt_min && !to_target {
            let limit = format!("{dt_limit:?}");
            return Err(fail(
                "time step".into(),
                StageFailure::TimeStepTooSmall {
                    dt,
                    dt_min: self.cfg.dt_min,
                    limit,
                },
            ));
        }
        if let Err((stage, failure)) =
            self.pipeline
                .run(&mut self.ps, &mut self.ws, &self.cfg, &clock)
        {
            std::mem::swap(&mut self.ps, &mut self.last_good);
            return Err(fail(stage, failure));
        }
        // landing sets the target exactly (no round-off drift); a split step ends half-way
        self.t = if dt_limit == DtLimit::Target {
            t_target
        } else {
            self.t + dt
        };
        self.step += 1;
        if !to_target {
            self.dt_prev = Some(dt);
        }
        let s0 = Instant::now();
        let readings = self
            .sensors
            .iter()
            .map(|s| {
                s.due(self.step)
                    .then(|| s.sample(&self.ps, &self.ws, &self.cfg))
            })
            .collect();
        self.sensor_time += s0.elapsed();
        Ok(StepReport {
            step: self.step,
            time: self.t,
            dt,
            dt_limit,
            uncut_dt,
            solver_iterations: self.ws.solve.iterations,
            solver_residual: self.ws.solve.residual,
            free_surface_particles: self.ws.n_free_surface,
            clamped_particles: self.ws.n_clamped,
            tied_particles: self.ws.n_tied,
            wall_time: start.elapsed().as_secs_f64(),
            readings,
        })
    }

    /// Advances to `t_end`, calling `observe` after every step.
    pub fn run_until(
        &mut self,
        t_end: f64,
        mut observe: impl FnMut(&Simulation, &StepReport),
    ) -> Result<(), StepError> {
        while self.t < t_end - 1e-12 {
            let r = self.step_towards(t_end)?;
            observe(self, &r);
        }
        Ok(())
    }
}
