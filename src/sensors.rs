//! Sensors: read-only probes of the state, each sampled on its own schedule (every N steps).
//!
//! * **surge front** — the leading edge of the water along the bed, measured from `origin_x`:
//!   the largest x of a fluid particle in the bed band (centre below 2.5Δx above the bed) that
//!   has at least two fluid neighbours within 1.5Δx (so a lone droplet ahead does not count),
//!   plus Δx/2 because a particle stands for the cell around it (at t = 0 this gives the
//!   column's width exactly);
//! * **column height** — the top of the water at the wall at `wall_x`: the largest y of a
//!   connected fluid particle within Δx of the wall line, plus Δx/2;
//! * **wave gauge** — free-surface elevation above the still-water level at `x`: the largest y
//!   of a connected fluid particle within Δx of the gauge line, plus Δx/2, minus the still-water
//!   level there (the top of the fluid block under the gauge at t = 0);
//! * **slope pressure** — the pressure probe below, at the point of the slope's surface whose
//!   still-water depth is `depth`;
//! * **run-up** — the highest connected fluid particle within 1.5Δx of the slope's surface,
//!   plus Δx/2, above the still-water level;
//! * **pressure probe** — pressure at a point, Pa: the linear-basis MLS interpolant over the
//!   fluid, wall and dummy particles within the kernel support of the point, 0 when no fluid
//!   particle is within the support (a dry probe).

use crate::case::{Interpolation, Scene, SensorKind, SensorSpec};
use crate::particles::{Kind, Particles};
use crate::solver::interp::weights;
use crate::solver::{Config, Workspace, norm, sub};

/// A configured sensor.
#[derive(Debug, Clone)]
pub struct Sensor {
    pub name: String,
    pub kind: SensorKind,
    pub every: usize,
    /// Still-water level under a wave gauge or at the slope, m (0 for other sensors).
    still_level: f64,
    /// The slope's toe, direction up the slope and outward normal (slope sensors).
    slope: Option<([f64; 2], [f64; 2], [f64; 2])>,
}

impl Sensor {
    pub fn from_spec(s: &SensorSpec, scene: &Scene) -> Self {
        let level_at = |x: f64| {
            scene
                .fluid_blocks
                .iter()
                .filter(|b| b.x[0] <= x && x <= b.x[1])
                .map(|b| b.y[1])
                .fold(scene.tank.bounds().y[0], f64::max)
        };
        let slope = match scene.tank {
            crate::case::Tank::Slope { length, angle, .. } => {
                let a = angle.to_radians();
                Some(([length, 0.0], [a.cos(), a.sin()], [a.sin(), -a.cos()]))
            }
            _ => None,
        };
        let still_level = match s.kind {
            SensorKind::WaveGauge { x } => level_at(x),
            // the water level at the slope: the highest fluid block
            SensorKind::WallPressure { .. } | SensorKind::RunUp => scene
                .fluid_blocks
                .iter()
                .map(|b| b.y[1])
                .fold(0.0, f64::max),
            _ => 0.0,
        };
        Self {
            name: s.name.clone(),
            kind: s.kind,
            every: s.every,
            still_level,
            slope,
        }
    }

    /// SI unit of the reading.
    pub fn unit(&self) -> &'static str {
        match self.kind {
            SensorKind::PressureProbe { .. } | SensorKind::WallPressure { .. } => "Pa",
            _ => "m",
        }
    }

    pub fn label(&self) -> &'static str {
        match self.kind {
            SensorKind::SurgeFront { .. } => "surge front",
            SensorKind::ColumnHeight { .. } => "column height",
            SensorKind::PressureProbe { .. } => "pressure probe",
            SensorKind::WaveGauge { .. } => "wave gauge",
            SensorKind::WallPressure { .. } => "slope pressure",
            SensorKind::RunUp => "run-up",
        }
    }

    /// Whether the sensor samples after step number `step` (1-based).
    pub fn due(&self, step: u64) -> bool {
        step.is_multiple_of(self.every as u64)
    }

    /// The point of the slope's surface whose still-water depth is `depth`.
    fn slope_point(&self, depth: f64) -> [f64; 2] {
        let (toe, dir, _) = self.slope.expect("validated: a slope tank");
        let s = (self.still_level - depth) / dir[1];
        [toe[0] + s * dir[0], toe[1] + s * dir[1]]
    }

    /// The sensor's reference point, m: where a pressure probe measures; a wave gauge's line
    /// at the still-water level; the surge front's origin and the column height's wall line on
    /// the bed; the slope's toe for run-up.
    pub fn position(&self, cfg: &Config) -> [f64; 2] {
        let bed = cfg.bounds[2];
        match self.kind {
            SensorKind::SurgeFront { origin_x } => [origin_x, bed],
            SensorKind::ColumnHeight { wall_x } => [wall_x, bed],
            SensorKind::WaveGauge { x } => [x, self.still_level],
            SensorKind::PressureProbe { position } => position,
            SensorKind::WallPressure { depth } => self.slope_point(depth),
            SensorKind::RunUp => self.slope.map_or([0.0, bed], |(toe, _, _)| toe),
        }
    }

    pub fn sample(&self, ps: &Particles, ws: &Workspace, cfg: &Config) -> f64 {
        let dx = cfg.dx;
        let connected = |i: usize| {
            ws.nbr
                .of(i)
                .iter()
                .filter(|&&j| {
                    ps.kind[j as usize] == Kind::Fluid
                        && norm(sub(ps.pos[j as usize], ps.pos[i])) < 1.5 * dx
                })
                .count()
                >= 2
        };
        // The top (or front) of the water in a region: the largest coordinate of a connected
        // fluid particle there, plus Δx/2 for the cell the particle stands for.
        let edge = |axis: usize, region: &dyn Fn([f64; 2]) -> bool| {
            ps.fluid()
                .filter(|&i| region(ps.pos[i]) && connected(i))
                .map(|i| ps.pos[i][axis])
                .fold(f64::NAN, f64::max)
                + 0.5 * dx
        };
        let bed = cfg.bounds[2];
        match self.kind {
            SensorKind::SurgeFront { origin_x } => edge(0, &|p| p[1] < bed + 2.5 * dx) - origin_x,
            SensorKind::ColumnHeight { wall_x } => edge(1, &|p| (p[0] - wall_x).abs() < dx) - bed,
            SensorKind::WaveGauge { x } => edge(1, &|p| (p[0] - x).abs() < dx) - self.still_level,
            SensorKind::PressureProbe { position } => probe_pressure(ps, ws, cfg, position),
            SensorKind::WallPressure { depth } => {
                probe_pressure(ps, ws, cfg, self.slope_point(depth))
            }
            SensorKind::RunUp => {
                let (toe, _, n) = self.slope.expect("validated: a slope tank");
                // within 1.5Δx of the slope's surface
                edge(1, &|p| {
                    -((p[0] - toe[0]) * n[0] + (p[1] - toe[1]) * n[1]) < 1.5 * dx
                }) - self.still_level
            }
        }
    }
}

/// A probe's candidates and their interpolation weights.
type ProbeScratch = (Vec<u32>, Vec<(u32, f64)>);

thread_local! {
    /// The probe's candidates and weights, kept per thread so a sample allocates nothing once
    /// they have grown.
    static PROBE_SCRATCH: std::cell::RefCell<ProbeScratch> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Pressure at `x` from the particles around it; 0 when no fluid is within the support.
pub fn probe_pressure(ps: &Particles, ws: &Workspace, cfg: &Config, x: [f64; 2]) -> f64 {
    PROBE_SCRATCH.with_borrow_mut(|(cand, w)| {
        cand.clear();
        let mut wet = false;
        ws.grid
            .for_each_near(&ps.pos, x, cfg.kernel.support(), |j| {
                wet |= ps.kind[j] == Kind::Fluid;
                cand.push(j as u32);
            });
        if !wet {
            return 0.0;
        }
        if !weights(
            Interpolation::Mls,
            &cfg.kernel,
            x,
            cand,
            &ps.pos,
            &ps.vol,
            w,
        ) {
            return 0.0;
        }
        w.iter()
            .map(|&(s, wt)| wt * ps.p[cand[s as usize] as usize])
            .sum()
    })
}
