//! The tank as the FMU sees it, free of FFI: the case, the variable values, the simulation
//! built from them, and the communication step.
//!
//! **Piston input.** On `DoStep(t, h)` the inputs set at time t are one stamped command
//! ([`Command`]: position, and velocity if `piston_velocity` was ever set) pushed into a
//! [`Commanded`] trajectory with [`Hold::Extrapolate`]: over [t, t + h] the piston moves on
//! from the commanded position at the commanded velocity, x(τ) = x(t) + u(t)(τ − t) (without a
//! velocity input, u is the slope between the last two commanded positions, and 0 for the
//! first command). At t + h the next
//! command takes over. Inputs are therefore sampled once per communication step, as FMI
//! co-simulation defines; against a piston following its law exactly the position is off by up
//! to ½|a|h² at the end of each step and the velocity by up to |a|h, which shrink with the
//! communication step.
//!
//! **Outputs.** After each step every sensor is sampled (its `every` in the case is ignored:
//! the master's communication points are the sampling times), as is the simulated time.
//!
//! **Time.** The tank's time 0 is the experiment's start time; the case's `time.end` and
//! output snapshots are not used (the master decides how far to go).
//!
//! **Communication steps much shorter than the tank's own.** `DoStep` runs the tank to t + h,
//! so a communication step shorter than the tank's own step cuts every step short. At a
//! fifth or a tenth of its own step the tank's water spreads and its results drift (the d/5
//! slope tank: its cells 1.5 % and 5.4 % larger over 9 s, the 2 m gauge 22–36 % above the
//! crest; README, *The density term's weight*). The first `DoStep` whose h is under half of
//! the tank's own step says so, once, as a warning through the host's logger
//! ([`Tank::take_notice`]).

use super::guard::State;
use super::variables::{Binding, VariableTable};
use crate::case::{self, Scene};
use crate::wavemaker::{Command, Commanded, Hold};
use crate::{SimState, Simulation};
use std::path::PathBuf;
use std::sync::Arc;

/// The running part: built at the end of initialization from the case and the parameters.
struct Run {
    sim: Simulation,
    motion: Commanded,
    /// The value of every sensor at the end of the last step (index = sensor index).
    readings: Vec<f64>,
}

/// A saved FMU state (`fmi2GetFMUstate` / `fmi3GetFMUState`).
pub struct Snapshot {
    sim: SimState,
    motion: Commanded,
    readings: Vec<f64>,
    inputs: [f64; 2],
    velocity_given: bool,
}

/// Everything an FMU instance holds apart from its FFI surroundings.
pub struct Tank {
    case_text: String,
    base_dir: PathBuf,
    table: VariableTable,
    case_spacing: f64,
    spacing: f64,
    /// piston_position, piston_velocity
    inputs: [f64; 2],
    velocity_given: bool,
    start_time: f64,
    run: Option<Run>,
    /// Whether a communication step under [`CUT_NOTICE_RATIO`] of the tank's own step has
    /// been reported.
    cut_reported: bool,
    /// A warning for the host about the last `DoStep`, taken by the FFI layer.
    notice: Option<String>,
}

/// A communication step under this fraction of the tank's own step is reported (once): at
/// half of it the d/5 slope tank still reads as a free run; at a fifth or a tenth its water
/// spreads (module comment).
const CUT_NOTICE_RATIO: f64 = 0.5;

/// Two communication points closer than this (relative to max(1, |t|)) are the same.
const TIME_TOLERANCE: f64 = 1e-9;

impl Tank {
    /// The tank of the case `case_text` (resources/case.toml); `base_dir` is the resources
    /// directory. The case must validate and have a wave maker.
    pub fn new(case_text: String, base_dir: PathBuf) -> Result<Self, String> {
        let scene = case::from_str(&case_text, &base_dir, &[]).map_err(|e| e.to_string())?;
        if scene.wave_maker.is_none() {
            return Err(
                "the case has no wave maker: the FMU drives the piston of a \
                [wave_maker] table, so the case needs one"
                    .into(),
            );
        }
        let spacing = scene.particles.spacing;
        Ok(Self {
            table: VariableTable::new(&scene),
            case_text,
            base_dir,
            case_spacing: spacing,
            spacing,
            inputs: [0.0; 2],
            velocity_given: false,
            start_time: 0.0,
            run: None,
            cut_reported: false,
            notice: None,
        })
    }

    pub fn table(&self) -> &VariableTable {
        &self.table
    }

    /// Back to the state right after instantiation (`Reset`).
    pub fn reset(&mut self) {
        self.spacing = self.case_spacing;
        self.inputs = [0.0; 2];
        self.velocity_given = false;
        self.start_time = 0.0;
        self.run = None;
    }

    pub fn set_start_time(&mut self, t: f64) -> Result<(), String> {
        if !t.is_finite() {
            return Err(format!("start time {t} is not a finite number"));
        }
        self.start_time = t;
        Ok(())
    }

    /// The experiment time: the start time plus the tank's simulated time.
    pub fn time(&self) -> f64 {
        self.start_time + self.run.as_ref().map_or(0.0, |r| r.sim.time())
    }

    fn scene(&self) -> Result<Scene, String> {
        let set = [format!("particles.spacing={}", self.spacing)];
        case::from_str(&self.case_text, &self.base_dir, &set).map_err(|e| {
            format!(
                "the case with particle_spacing = {} m is not valid: {e}",
                self.spacing
            )
        })
    }

    /// Builds the simulation from the case and the parameters, if not built yet.
    pub fn ensure_run(&mut self) -> Result<(), String> {
        if self.run.is_some() {
            return Ok(());
        }
        let sim = Simulation::new(self.scene()?);
        let motion = Commanded::new(Hold::Extrapolate);
        let mut run = Run {
            sim,
            motion,
            readings: Vec::new(),
        };
        run.sim
            .set_piston_motion(Arc::new(run.motion.clone()))
            .map_err(|e| e.to_string())?;
        sample(&mut run);
        self.run = Some(run);
        Ok(())
    }

    /// Reads the values of `vrs` into `out` (same length). In initialization mode this builds
    /// the simulation so that the initial outputs exist.
    pub fn get(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), String> {
        let mut bindings = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            bindings.push(self.table.get(vr)?.binding);
        }
        if bindings.iter().any(|b| matches!(b, Binding::Sensor(_))) {
            self.ensure_run()?;
        }
        for (b, o) in bindings.into_iter().zip(out) {
            *o = match b {
                Binding::Time | Binding::SimulatedTime => self.time(),
                Binding::PistonPosition => self.inputs[0],
                Binding::PistonVelocity => self.inputs[1],
                Binding::ParticleSpacing => self.spacing,
                Binding::Sensor(k) => self.run.as_ref().map_or(f64::NAN, |r| r.readings[k]),
            };
        }
        Ok(())
    }

    /// Sets `vrs` to `values`: all or nothing. Every value must be finite and every variable
    /// settable in `state` ([`super::guard::may_set`]).
    pub fn set(&mut self, state: State, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        for (&vr, &v) in vrs.iter().zip(values) {
            let var = self.table.get(vr)?;
            super::guard::may_set(state, var.causality)
                .map_err(|e| format!("{} (value reference {vr}) {e}", var.name))?;
            if !v.is_finite() {
                return Err(format!(
                    "{} (value reference {vr}) = {v} refused: values must be finite numbers \
                     (nothing was set; the simulation is unchanged)",
                    var.name
                ));
            }
            if var.binding == Binding::ParticleSpacing && v <= 0.0 {
                return Err(format!(
                    "particle_spacing (value reference {vr}) = {v} m refused: it must be > 0"
                ));
            }
        }
        for (&vr, &v) in vrs.iter().zip(values) {
            match self.table.get(vr)?.binding {
                Binding::PistonPosition => self.inputs[0] = v,
                Binding::PistonVelocity => {
                    self.inputs[1] = v;
                    self.velocity_given = true;
                }
                Binding::ParticleSpacing => {
                    if v != self.spacing {
                        self.spacing = v;
                        self.run = None;
                    }
                }
                _ => unreachable!("may_set refused the other causalities"),
            }
        }
        Ok(())
    }

    /// Advances from the communication point `t` by `h` (`DoStep`). A usage error
    /// (`Err(Usage)`) changes nothing; a failed step (`Err(Failed)`) leaves the simulation at
    /// its last good step.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepFailure> {
        let now = self.time();
        if !(h.is_finite() && h > 0.0) {
            return Err(StepFailure::Usage(format!(
                "communication step size {h} s: must be a finite number > 0"
            )));
        }
        if !t.is_finite() || (t - now).abs() > TIME_TOLERANCE * now.abs().max(1.0) {
            return Err(StepFailure::Usage(format!(
                "communication point {t} s is not the FMU's time {now} s: DoStep goes on from \
                 where the previous step ended (to go back, restore a saved FMU state)"
            )));
        }
        self.ensure_run().map_err(StepFailure::Usage)?;
        let start = self.start_time;
        let run = self.run.as_mut().expect("ensured");
        // Without a velocity input the piston moves at the slope between the last two
        // commands; the first command has none before it (the slope from rest would be a
        // division by a zero time span), so the piston holds its position then.
        let velocity = if self.velocity_given {
            Some(self.inputs[1])
        } else if run.motion.last().is_none() {
            Some(0.0)
        } else {
            None
        };
        let mut motion = run.motion.clone();
        motion
            .push(Command {
                t: run.sim.time(),
                x: self.inputs[0],
                u: velocity,
            })
            .map_err(|e| StepFailure::Usage(format!("piston input refused: {e}")))?;
        run.motion = motion;
        run.sim
            .set_piston_motion(Arc::new(run.motion.clone()))
            .map_err(|e| StepFailure::Failed(e.to_string()))?;
        let target = t + h - start;
        // the tank's own step where this communication step began
        let mut own = None;
        let result = run.sim.run_until(target, |_, r| {
            own.get_or_insert(r.uncut_dt);
        });
        sample(run);
        if let Some(own) = own
            && h < CUT_NOTICE_RATIO * own
            && !self.cut_reported
        {
            self.cut_reported = true;
            self.notice = Some(format!(
                "the communication step h = {h} s (from t = {t} s) is under half the tank's own \
                 step, {own:.3e} s, so each DoStep cuts it short. Stepped at a fifth or a tenth \
                 of its own step the tank's water spreads and its results drift (the d/5 slope \
                 tank: 1.5 % and 5.4 % more area over 9 s, its 2 m gauge 22-36 % above the \
                 crest); where that matters keep h at or above about {half:.3e} s (README, \
                 FMU). Reported once per instance.",
                half = CUT_NOTICE_RATIO * own
            ));
        }
        result.map_err(|e| StepFailure::Failed(format!("the tank's solver failed: {e}")))
    }

    /// The warning the last `DoStep` left for the host, if any (see the module comment).
    pub fn take_notice(&mut self) -> Option<String> {
        self.notice.take()
    }

    /// A copy of the whole state (only once the simulation runs, i.e. in step mode).
    pub fn save(&self) -> Result<Snapshot, String> {
        let run = self
            .run
            .as_ref()
            .ok_or("there is no simulation to save before initialization ends")?;
        Ok(Snapshot {
            sim: run.sim.save_state(),
            motion: run.motion.clone(),
            readings: run.readings.clone(),
            inputs: self.inputs,
            velocity_given: self.velocity_given,
        })
    }

    /// Puts back a state saved from this instance (the simulation refuses one of another
    /// particle layout).
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), String> {
        let run = self
            .run
            .as_mut()
            .ok_or("there is no simulation to restore into before initialization ends")?;
        run.sim
            .restore_state(&s.sim)
            .map_err(|e| format!("the saved state belongs to another tank: {e}"))?;
        // the simulation's state holds the piston's motion source too; this copy is the one
        // the next commands are pushed into
        run.motion = s.motion.clone();
        run.readings.clone_from(&s.readings);
        self.inputs = s.inputs;
        self.velocity_given = s.velocity_given;
        Ok(())
    }
}

/// Why a step did not happen or did not finish.
#[derive(Debug)]
pub enum StepFailure {
    /// Bad arguments or inputs: nothing changed.
    Usage(String),
    /// The solver failed during the step.
    Failed(String),
}

fn sample(run: &mut Run) {
    let sim = &run.sim;
    run.readings = sim
        .sensors()
        .iter()
        .map(|s| s.sample(sim.particles(), sim.workspace(), sim.config()))
        .collect();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tank() -> Tank {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/cases");
        let text = std::fs::read_to_string(format!("{dir}/fmu_tank.toml")).unwrap();
        let mut t = Tank::new(text, dir.into()).unwrap();
        // coarser than the case, for speed
        let spacing = t.table().vr_of(Binding::ParticleSpacing).unwrap();
        t.set(State::Instantiated, &[spacing], &[0.05]).unwrap();
        t.ensure_run().unwrap();
        t
    }

    fn outputs(t: &mut Tank) -> Vec<f64> {
        let vrs: Vec<u32> = (0..t.table().variables().len() as u32).collect();
        let mut out = vec![0.0; vrs.len()];
        t.get(&vrs, &mut out).unwrap();
        out
    }

    #[test]
    fn the_spacing_parameter_builds_the_tank_and_a_bad_one_is_named() {
        let mut t = tank();
        assert_eq!(t.run.as_ref().unwrap().sim.particles().dx, 0.05);
        let spacing = t.table().vr_of(Binding::ParticleSpacing).unwrap();
        // in range for the setter, too coarse for the case (the validation says why)
        t.set(State::InitializationMode, &[spacing], &[0.3])
            .unwrap();
        assert!(t.run.is_none());
        let e = t.ensure_run().unwrap_err();
        assert!(
            e.contains("particle_spacing = 0.3 m") && e.contains("particles.spacing"),
            "{e}"
        );
        assert!(
            t.set(State::InitializationMode, &[spacing], &[-1.0])
                .is_err()
        );
    }

    #[test]
    fn refused_inputs_and_steps_change_nothing() {
        let mut t = tank();
        let x = t.table().vr_of(Binding::PistonPosition).unwrap();
        let u = t.table().vr_of(Binding::PistonVelocity).unwrap();
        t.set(State::StepMode, &[x], &[0.001]).unwrap();
        let before = outputs(&mut t);
        let e = t
            .set(State::StepMode, &[x, u], &[0.002, f64::NAN])
            .unwrap_err();
        assert!(e.contains("piston_velocity") && e.contains("NaN"), "{e}");
        assert!(matches!(t.do_step(0.3, 0.01), Err(StepFailure::Usage(_))));
        assert!(matches!(t.do_step(0.0, -1.0), Err(StepFailure::Usage(_))));
        assert!(t.get(&[99], &mut [0.0]).is_err());
        assert_eq!(outputs(&mut t), before);
        t.do_step(0.0, 0.01).unwrap();
        assert_eq!(t.time(), 0.01);
    }

    #[test]
    fn a_communication_step_under_half_the_tanks_own_is_reported_once() {
        let mut t = tank();
        let dt_max = t.run.as_ref().unwrap().sim.config().dt_max;
        // h at the tank's largest step: never under half of its own
        t.do_step(0.0, dt_max).unwrap();
        assert_eq!(t.take_notice(), None);
        let h = 0.1 * dt_max;
        t.do_step(dt_max, h).unwrap();
        let m = t
            .take_notice()
            .expect("h a tenth of the tank's step is reported");
        assert!(
            m.contains(&format!("h = {h} s")) && m.contains("under half the tank's own step"),
            "{m}"
        );
        assert_eq!(t.take_notice(), None, "taken once");
        t.do_step(dt_max + h, h).unwrap();
        assert_eq!(t.take_notice(), None, "reported once per instance");
    }

    #[test]
    fn a_restored_state_repeats_the_steps_exactly() {
        let mut t = tank();
        let x = t.table().vr_of(Binding::PistonPosition).unwrap();
        let go = |t: &mut Tank, k: usize| {
            let time = k as f64 * 0.02;
            t.set(State::StepMode, &[x], &[0.01 * time]).unwrap();
            t.do_step(time, 0.02).unwrap();
            outputs(t)
        };
        for k in 0..3 {
            go(&mut t, k);
        }
        let saved = t.save().unwrap();
        let first: Vec<_> = (3..6).map(|k| go(&mut t, k)).collect();
        t.restore(&saved).unwrap();
        assert_eq!(t.time(), 3.0 * 0.02);
        let second: Vec<_> = (3..6).map(|k| go(&mut t, k)).collect();
        assert_eq!(first, second);
        assert_ne!(first[0], first[2]);
    }
}
