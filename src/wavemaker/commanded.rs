//! A piston trajectory fed from outside while the run goes: commands from a ROS 2 topic or
//! an FMU input, each a stamped position with an optional velocity.
//!
//! Between the last two accepted commands the paddle follows a cubic Hermite segment (the
//! given velocities, or the chord's slope where a command has none), so position, velocity
//! and acceleration stay consistent; past the newest command it either holds its position
//! ([`Hold::Position`]) or moves on at the newest velocity ([`Hold::Extrapolate`]). Before
//! the first command it rests at 0, like every other source.
//!
//! Commands that the paddle could not follow are refused, and the motion keeps the last
//! valid ones: non-finite values, stamps that do not increase, and jumps that would need more
//! than the allowed speed ([`Commanded::with_max_speed`]).

use super::{PistonMotion, PistonState};

/// What the paddle does after the newest command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Stay at the newest position (velocity and acceleration 0).
    Position,
    /// Go on at the newest velocity (position extrapolated linearly).
    Extrapolate,
}

/// One piston command: at time `t` (s) be at `x` (m), moving at `u` (m/s) if given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub t: f64,
    pub x: f64,
    pub u: Option<f64>,
}

/// Why a command was refused. The motion is unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("piston command at t = {t}: {field} = {value} is not finite")]
    NonFinite {
        t: f64,
        field: &'static str,
        value: f64,
    },
    #[error(
        "piston command stamped {t} s is not after the previous one ({previous} s); stamps must increase"
    )]
    NotIncreasing { t: f64, previous: f64 },
    #[error(
        "piston command at t = {t} s: moving {from} m → {to} m in {dt} s needs {speed:.3} m/s, above the limit {limit} m/s"
    )]
    TooFast {
        t: f64,
        from: f64,
        to: f64,
        dt: f64,
        speed: f64,
        limit: f64,
    },
}

/// The externally commanded trajectory (keeps only the last two commands).
#[derive(Debug, Clone)]
pub struct Commanded {
    prev: Option<Command>,
    last: Option<Command>,
    hold: Hold,
    max_speed: f64,
}

impl Commanded {
    pub fn new(hold: Hold) -> Self {
        Self {
            prev: None,
            last: None,
            hold,
            max_speed: f64::INFINITY,
        }
    }

    /// Refuse commands whose mean speed from the previous command exceeds `limit` (m/s).
    pub fn with_max_speed(mut self, limit: f64) -> Self {
        self.max_speed = limit;
        self
    }

    /// The newest accepted command.
    pub fn last(&self) -> Option<Command> {
        self.last
    }

    /// Accepts a command, or refuses it and leaves the motion as it was.
    pub fn push(&mut self, c: Command) -> Result<(), CommandError> {
        for (field, value) in [("t", c.t), ("x", c.x), ("u", c.u.unwrap_or(0.0))] {
            if !value.is_finite() {
                return Err(CommandError::NonFinite {
                    t: c.t,
                    field,
                    value,
                });
            }
        }
        let from = self.last.map_or((0.0, 0.0), |l| (l.t, l.x));
        if let Some(l) = self.last
            && c.t <= l.t
        {
            return Err(CommandError::NotIncreasing {
                t: c.t,
                previous: l.t,
            });
        }
        let dt = c.t - from.0;
        if dt > 0.0 {
            let speed = (c.x - from.1).abs() / dt;
            if speed > self.max_speed {
                return Err(CommandError::TooFast {
                    t: c.t,
                    from: from.1,
                    to: c.x,
                    dt,
                    speed,
                    limit: self.max_speed,
                });
            }
        }
        self.prev = self.last.or(Some(Command {
            t: c.t.min(0.0),
            x: 0.0,
            u: Some(0.0),
        }));
        self.last = Some(c);
        Ok(())
    }
}

fn hermite(a: Command, b: Command, t: f64) -> PistonState {
    let h = b.t - a.t;
    if h <= 0.0 {
        return PistonState {
            x: b.x,
            u: b.u.unwrap_or(0.0),
            a: 0.0,
        };
    }
    let chord = (b.x - a.x) / h;
    let (m0, m1) = (a.u.unwrap_or(chord) * h, b.u.unwrap_or(chord) * h);
    let s = ((t - a.t) / h).clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    let x = (2.0 * s3 - 3.0 * s2 + 1.0) * a.x
        + (s3 - 2.0 * s2 + s) * m0
        + (-2.0 * s3 + 3.0 * s2) * b.x
        + (s3 - s2) * m1;
    let dx = (6.0 * s2 - 6.0 * s) * (a.x - b.x)
        + (3.0 * s2 - 4.0 * s + 1.0) * m0
        + (3.0 * s2 - 2.0 * s) * m1;
    let ddx = (12.0 * s - 6.0) * (a.x - b.x) + (6.0 * s - 4.0) * m0 + (6.0 * s - 2.0) * m1;
    PistonState {
        x,
        u: dx / h,
        a: ddx / (h * h),
    }
}

impl PistonMotion for Commanded {
    fn is_external(&self) -> bool {
        true
    }
    fn state(&self, t: f64) -> PistonState {
        let (Some(prev), Some(last)) = (self.prev, self.last) else {
            return PistonState::rest(0.0);
        };
        if t <= prev.t {
            return PistonState::rest(prev.x);
        }
        if t <= last.t {
            return hermite(prev, last, t);
        }
        match self.hold {
            Hold::Position => PistonState::rest(last.x),
            Hold::Extrapolate => {
                // the chord of the last segment (none when both commands share a stamp)
                let span = last.t - prev.t;
                let chord = if span > 0.0 {
                    (last.x - prev.x) / span
                } else {
                    0.0
                };
                let u = last.u.unwrap_or(chord);
                PistonState {
                    x: last.x + u * (t - last.t),
                    u,
                    a: 0.0,
                }
            }
        }
    }

    fn max_speed(&self) -> f64 {
        self.max_speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(t: f64, x: f64, u: Option<f64>) -> Command {
        Command { t, x, u }
    }

    #[test]
    fn follows_commands_and_holds() {
        let mut m = Commanded::new(Hold::Position);
        assert_eq!(m.state(0.5), PistonState::rest(0.0));
        m.push(cmd(0.1, 0.01, Some(0.1))).unwrap();
        m.push(cmd(0.2, 0.02, Some(0.1))).unwrap();
        // a straight line with matching velocities is reproduced exactly
        let s = m.state(0.15);
        assert!((s.x - 0.015).abs() < 1e-15 && (s.u - 0.1).abs() < 1e-12 && s.a.abs() < 1e-9);
        assert_eq!(m.state(0.3), PistonState::rest(0.02));
        let mut e = m.clone();
        e.hold = Hold::Extrapolate;
        assert!((e.state(0.3).x - 0.03).abs() < 1e-15);
    }

    #[test]
    fn velocity_is_the_derivative_of_position() {
        let mut m = Commanded::new(Hold::Position);
        m.push(cmd(0.0, 0.0, Some(0.0))).unwrap();
        m.push(cmd(1.0, 0.3, None)).unwrap();
        let (t, h) = (0.37, 1e-6);
        let fd = (m.state(t + h).x - m.state(t - h).x) / (2.0 * h);
        let fa = (m.state(t + h).u - m.state(t - h).u) / (2.0 * h);
        assert!((fd - m.state(t).u).abs() < 1e-8);
        assert!((fa - m.state(t).a).abs() < 1e-6);
    }

    #[test]
    fn refuses_bad_commands_and_keeps_the_last_good_ones() {
        let mut m = Commanded::new(Hold::Position).with_max_speed(1.0);
        m.push(cmd(0.1, 0.01, None)).unwrap();
        let before = m.state(0.05);
        assert!(matches!(
            m.push(cmd(0.2, f64::NAN, None)),
            Err(CommandError::NonFinite { field: "x", .. })
        ));
        assert!(matches!(
            m.push(cmd(0.2, 0.0, Some(f64::INFINITY))),
            Err(CommandError::NonFinite { field: "u", .. })
        ));
        assert!(matches!(
            m.push(cmd(0.05, 0.0, None)),
            Err(CommandError::NotIncreasing { .. })
        ));
        assert!(matches!(
            m.push(cmd(0.2, 5.0, None)),
            Err(CommandError::TooFast { .. })
        ));
        assert_eq!(m.state(0.05), before);
        assert_eq!(m.last(), Some(cmd(0.1, 0.01, None)));
    }

    #[test]
    fn a_first_command_at_time_zero_without_velocity_extrapolates_at_rest() {
        let mut m = Commanded::new(Hold::Extrapolate);
        m.push(cmd(0.0, 0.01, None)).unwrap();
        let s = m.state(0.5);
        assert!(s.x.is_finite() && s.u.is_finite(), "{s:?}");
        assert_eq!(s, PistonState::rest(0.01));
    }
}
