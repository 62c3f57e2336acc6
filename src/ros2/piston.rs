//! The piston input of the node: `isph_msgs/PistonCommand` messages checked, kept in order,
//! and turned into the paddle's motion.
//!
//! Each message is checked by a [`Commanded`] (the project's rules for external commands:
//! finite values, increasing stamps, no jump faster than the speed limit) and, here, against
//! the stroke the tank allows. An accepted command is appended to the track; a refused one is
//! counted and leaves the motion as it was.
//!
//! The motion ([`TrackMotion`]) is the same cubic Hermite segment [`Commanded`] follows
//! between two consecutive accepted commands, over the *whole* track, not just its last two
//! commands: commands may arrive ahead of the solver (a controller publishing its trajectory
//! a few samples ahead), and a step must still see the segment its time falls in. Past the
//! newest command the paddle holds or extrapolates ([`Hold`]). The motion depends only on
//! the accepted commands, never on when they arrived, so the same command stream gives the
//! same run bit for bit.

use crate::case::Scene;
use crate::msgs::PistonCommand;
use crate::wavemaker::{Command, CommandError, Commanded, Hold, PistonMotion, PistonState};

/// Why a piston message was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    #[error(transparent)]
    Command(#[from] CommandError),
    #[error(
        "piston command at t = {t} s: position {x} m puts the piston face at {face:.4} m, outside the tank's allowed stroke [{lo:.4}, {hi:.4}] m (x in [{xmin:.4}, {xmax:.4}] m)"
    )]
    OutOfStroke {
        t: f64,
        x: f64,
        face: f64,
        lo: f64,
        hi: f64,
        xmin: f64,
        xmax: f64,
    },
    #[error(
        "piston command at t = {t} s carries {count} accelerations; its float64[<=1] field allows none or one"
    )]
    TooManyAccelerations { t: f64, count: usize },
}

/// The limits a command must keep, derived from the case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PistonLimits {
    /// Largest mean speed between consecutive commands, m/s. Default √(g d), the celerity of
    /// shallow-water waves in the still-water depth d at the paddle: a piston wave maker moves
    /// at a fraction of it (the Goring solitary paddle at most cH/(d + H) ≈ 0.18 √(g d) for
    /// H/d = 0.2), so a command beyond it is a fault, not a wave.
    pub max_speed: f64,
    /// Allowed displacement range from rest, m: the face stays between the tank's left wall
    /// (x = 0) and the middle of the tank.
    pub x_range: [f64; 2],
    /// Rest position of the piston face, m.
    pub rest: f64,
}

impl PistonLimits {
    /// The default limits of a scene with a wave maker (None without one).
    pub fn from_scene(scene: &Scene) -> Option<Self> {
        let wm = scene.wave_maker.as_ref()?;
        let depth = scene
            .fluid_blocks
            .iter()
            .map(|b| b.y[1])
            .fold(0.0_f64, f64::max);
        let g = (scene.fluid.gravity[0].powi(2) + scene.fluid.gravity[1].powi(2)).sqrt();
        let length = tank_length(scene);
        Some(Self {
            max_speed: (g * depth).sqrt(),
            x_range: [-wm.x, 0.5 * length - wm.x],
            rest: wm.x,
        })
    }
}

fn tank_length(scene: &Scene) -> f64 {
    let b = scene.tank.bounds();
    b.x[1] - b.x[0]
}

/// A message as a [`Command`]: stamp in s, position, velocity (the optional acceleration is
/// not used: the Hermite segment makes its own).
pub fn command_of(m: &PistonCommand) -> Command {
    Command {
        t: m.stamp.as_secs(),
        x: m.position,
        u: Some(m.velocity),
    }
}

/// The accepted commands, in order, and the checker of new ones.
#[derive(Debug, Clone)]
pub struct CommandTrack {
    checker: Commanded,
    limits: PistonLimits,
    hold: Hold,
    cmds: Vec<Command>,
    rejected: u64,
    changed: bool,
}

impl CommandTrack {
    pub fn new(limits: PistonLimits, hold: Hold) -> Self {
        Self {
            checker: Commanded::new(hold).with_max_speed(limits.max_speed),
            limits,
            hold,
            cmds: Vec::new(),
            rejected: 0,
            changed: false,
        }
    }

    /// Checks a received message and appends its command, or counts and returns why it was
    /// refused. The CDR decoder does not enforce the `float64[<=1]` bound of the acceleration
    /// (found by fuzzing), so it is checked here.
    pub fn push_message(&mut self, m: &PistonCommand) -> Result<(), Rejection> {
        if m.acceleration.len() > 1 {
            self.rejected += 1;
            return Err(Rejection::TooManyAccelerations {
                t: m.stamp.as_secs(),
                count: m.acceleration.len(),
            });
        }
        self.push(command_of(m))
    }

    /// Checks a command and appends it, or counts and returns why it was refused.
    pub fn push(&mut self, c: Command) -> Result<(), Rejection> {
        let r = self.check(c);
        match &r {
            Ok(()) => {
                self.cmds.push(c);
                self.changed = true;
            }
            Err(_) => self.rejected += 1,
        }
        r
    }

    fn check(&mut self, c: Command) -> Result<(), Rejection> {
        let [xmin, xmax] = self.limits.x_range;
        // NaN fails neither comparison: Commanded reports it as not finite below
        if c.x < xmin || c.x > xmax {
            let rest = self.limits.rest;
            return Err(Rejection::OutOfStroke {
                t: c.t,
                x: c.x,
                face: rest + c.x,
                lo: rest + xmin,
                hi: rest + xmax,
                xmin,
                xmax,
            });
        }
        self.checker.push(c)?;
        Ok(())
    }

    /// Commands refused so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
    /// Stamp of the newest accepted command, s (None before the first).
    pub fn horizon(&self) -> Option<f64> {
        self.cmds.last().map(|c| c.t)
    }
    pub fn last(&self) -> Option<Command> {
        self.cmds.last().copied()
    }

    /// The motion of the accepted commands.
    pub fn motion(&self) -> TrackMotion {
        TrackMotion {
            cmds: self.cmds.clone(),
            hold: self.hold,
            max_speed: self.limits.max_speed,
        }
    }

    /// The motion of the accepted commands, when it changed since the last call; commands
    /// whose segments end before `t_now` are dropped first (no step can ask for them again).
    pub fn take_motion(&mut self, t_now: f64) -> Option<TrackMotion> {
        if !self.changed {
            return None;
        }
        self.changed = false;
        // keep the segment t_now is in: the last command stamped before t_now and all later
        let first_after = self.cmds.partition_point(|c| c.t < t_now);
        if first_after > 1 {
            self.cmds.drain(..first_after - 1);
        }
        Some(self.motion())
    }
}

/// The paddle's motion along a track of accepted commands (see the module docs).
#[derive(Debug, Clone)]
pub struct TrackMotion {
    cmds: Vec<Command>,
    hold: Hold,
    max_speed: f64,
}

impl PistonMotion for TrackMotion {
    fn state(&self, t: f64) -> PistonState {
        let n = self.cmds.len();
        if n == 0 {
            return PistonState::rest(0.0);
        }
        // the segment (c[a], c[b]] that t falls in, as the Commanded of just those commands:
        // before the first, the first alone (from rest); past the newest, the last two
        let i = self.cmds.partition_point(|c| c.t < t);
        let (a, b) = match i {
            0 => (0, 0),
            i if i == n => (n.saturating_sub(2), n - 1),
            i => (i - 1, i),
        };
        let mut seg = Commanded::new(self.hold);
        for c in &self.cmds[a..=b] {
            // accepted once already; a checker without a speed limit cannot refuse them
            let _ = seg.push(*c);
        }
        seg.state(t)
    }

    fn max_speed(&self) -> f64 {
        self.max_speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> PistonLimits {
        PistonLimits {
            max_speed: 1.5,
            x_range: [-0.1, 1.2],
            rest: 0.1,
        }
    }
    fn c(t: f64, x: f64, u: f64) -> Command {
        Command { t, x, u: Some(u) }
    }

    #[test]
    fn a_message_with_two_accelerations_is_refused_and_counted() {
        use crate::msgs::Time;
        let mut tr = CommandTrack::new(limits(), Hold::Position);
        let mut m = PistonCommand {
            stamp: Time::from_secs(0.1),
            position: 0.01,
            velocity: 0.1,
            acceleration: vec![1.0, 2.0],
        };
        assert!(matches!(
            tr.push_message(&m),
            Err(Rejection::TooManyAccelerations { count: 2, .. })
        ));
        assert_eq!(tr.rejected(), 1);
        m.acceleration = vec![1.0];
        tr.push_message(&m).unwrap();
        m.stamp = Time::from_secs(0.2);
        m.acceleration.clear();
        tr.push_message(&m).unwrap();
        assert_eq!(tr.rejected(), 1);
    }

    #[test]
    fn the_whole_track_is_followed_not_only_its_last_segment() {
        let mut tr = CommandTrack::new(limits(), Hold::Position);
        // samples of x = t²/2 (u = t): each segment's Hermite cubic reproduces it exactly
        for k in 0..=10 {
            let t = 0.1 * k as f64;
            tr.push(c(t, 0.5 * t * t, t)).unwrap();
        }
        let m = tr.take_motion(0.0).unwrap();
        for t in [0.03, 0.15, 0.42, 0.77, 0.999] {
            let s = m.state(t);
            assert!((s.x - 0.5 * t * t).abs() < 1e-12, "t = {t}: {s:?}");
            assert!((s.u - t).abs() < 1e-10, "t = {t}: {s:?}");
            assert!((s.a - 1.0).abs() < 1e-8, "t = {t}: {s:?}");
        }
        assert_eq!(m.state(1.5), PistonState::rest(0.5));
        assert!(tr.take_motion(0.5).is_none(), "unchanged");
    }

    #[test]
    fn pruning_keeps_the_segment_of_the_current_time() {
        let mut tr = CommandTrack::new(limits(), Hold::Position);
        for k in 0..=10 {
            let t = 0.1 * k as f64;
            tr.push(c(t, 0.5 * t * t, t)).unwrap();
        }
        let full = tr.clone().take_motion(0.0).unwrap();
        let pruned = tr.take_motion(0.55).unwrap();
        assert!(pruned.cmds.len() < full.cmds.len());
        for t in [0.55, 0.58, 0.61, 0.9, 1.3] {
            assert_eq!(pruned.state(t), full.state(t), "t = {t}");
        }
    }

    #[test]
    fn refusals_are_counted_and_leave_the_track_unchanged() {
        let mut tr = CommandTrack::new(limits(), Hold::Position);
        tr.push(c(0.1, 0.01, 0.1)).unwrap();
        assert!(tr.push(c(0.2, f64::NAN, 0.0)).is_err());
        assert!(tr.push(c(0.2, 0.0, f64::INFINITY)).is_err());
        assert!(tr.push(c(0.05, 0.0, 0.0)).is_err());
        assert!(tr.push(c(0.2, 0.9, 0.0)).is_err(), "9 m/s > 1.5 m/s");
        assert!(matches!(
            tr.push(c(100.0, 5.0, 0.0)),
            Err(Rejection::OutOfStroke { .. })
        ));
        assert_eq!(tr.rejected(), 5);
        assert_eq!(tr.last(), Some(c(0.1, 0.01, 0.1)));
        tr.push(c(0.2, 0.02, 0.1)).unwrap();
        assert_eq!(tr.horizon(), Some(0.2));
    }
}
