//! Each topic's message, made from the simulation's state and the step's report.
//!
//! Coordinates follow REP-103 (x forward, y left, z up): the tank's horizontal axis is x, its
//! vertical is z, and every point lies in the plane y = 0 of frame [`FRAME_ID`]. Stamps are
//! simulated time since t = 0.

use super::{
    Clock, Header, PistonCommand, Point, PointCloud2, PointField, PressureSensor,
    PressureSensorArray, SolverStatus, Time, WaveGauge, WaveGaugeArray,
};
use crate::case::SensorKind;
use crate::particles::Particles;
use crate::simulation::{Simulation, StepReport};

/// The frame every message is in: the case's coordinates, x along the tank, z up.
pub const FRAME_ID: &str = "tank";

/// Bytes per particle in the cloud: six float64 fields, two uint8 fields, 6 bytes padding
/// (so each point's float64s stay 8-byte aligned).
pub const POINT_STEP: u32 = 56;

/// The particle cloud's fields: name, byte offset, `PointField` datatype.
pub const POINT_FIELDS: [(&str, u32, u8); 8] = [
    ("x", 0, PointField::FLOAT64),
    ("y", 8, PointField::FLOAT64),
    ("z", 16, PointField::FLOAT64),
    ("vx", 24, PointField::FLOAT64),
    ("vz", 32, PointField::FLOAT64),
    ("pressure", 40, PointField::FLOAT64),
    ("kind", 48, PointField::UINT8),
    ("free_surface", 49, PointField::UINT8),
];

fn header(t: f64) -> Header {
    Header {
        stamp: Time::from_secs(t),
        frame_id: FRAME_ID.into(),
    }
}

fn point(p: [f64; 2]) -> Point {
    Point {
        x: p[0],
        y: 0.0,
        z: p[1],
    }
}

/// Every particle as one point (x, 0, z), velocity (vx, vz) in m/s, pressure in Pa, kind
/// (0 fluid, 1 wall, 2 dummy) and the free-surface flag; little-endian, unordered (height 1).
pub fn particle_cloud(ps: &Particles, t: f64) -> PointCloud2 {
    let n = ps.len();
    let mut data = vec![0u8; n * POINT_STEP as usize];
    for (i, d) in data.chunks_exact_mut(POINT_STEP as usize).enumerate() {
        let v = [
            ps.pos[i][0],
            0.0,
            ps.pos[i][1],
            ps.vel[i][0],
            ps.vel[i][1],
            ps.p[i],
        ];
        for (k, x) in v.iter().enumerate() {
            d[8 * k..8 * k + 8].copy_from_slice(&x.to_le_bytes());
        }
        d[48] = ps.kind[i] as u8;
        d[49] = ps.free_surface[i] as u8;
    }
    PointCloud2 {
        header: header(t),
        height: 1,
        width: n as u32,
        fields: POINT_FIELDS
            .iter()
            .map(|&(name, offset, datatype)| PointField {
                name: name.into(),
                offset,
                datatype,
                count: 1,
            })
            .collect(),
        is_bigendian: false,
        point_step: POINT_STEP,
        row_step: POINT_STEP * n as u32,
        data,
        is_dense: true,
    }
}

/// The particles of a cloud written by [`particle_cloud`], back in the tank's 2D plane.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CloudColumns {
    /// Position (x, z), m.
    pub pos: Vec<[f64; 2]>,
    /// Velocity (vx, vz), m/s.
    pub vel: Vec<[f64; 2]>,
    /// Pressure, Pa.
    pub p: Vec<f64>,
    /// 0 fluid, 1 wall, 2 dummy.
    pub kind: Vec<u8>,
    pub free_surface: Vec<u8>,
}

/// Unpacks a cloud written by [`particle_cloud`] (for sinks fed by `replay`); checks the
/// layout first.
pub fn point_cloud_columns(pc: &PointCloud2) -> Result<CloudColumns, String> {
    let expected: Vec<(&str, u32, u8)> = POINT_FIELDS.to_vec();
    let got: Vec<(&str, u32, u8)> = pc
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.datatype))
        .collect();
    if got != expected || pc.point_step != POINT_STEP || pc.is_bigendian {
        return Err(format!(
            "point cloud layout {got:?} (point_step {}) is not isph-r's {expected:?} (point_step {POINT_STEP})",
            pc.point_step
        ));
    }
    let n = (pc.width * pc.height) as usize;
    if pc.data.len() != n * POINT_STEP as usize {
        return Err(format!(
            "point cloud of {n} points has {} data bytes, expected {}",
            pc.data.len(),
            n * POINT_STEP as usize
        ));
    }
    let f = |d: &[u8], k: usize| f64::from_le_bytes(d[8 * k..8 * k + 8].try_into().unwrap());
    let mut c = CloudColumns::default();
    for d in pc.data.chunks_exact(POINT_STEP as usize) {
        c.pos.push([f(d, 0), f(d, 2)]);
        c.vel.push([f(d, 3), f(d, 4)]);
        c.p.push(f(d, 5));
        c.kind.push(d[48]);
        c.free_surface.push(d[49]);
    }
    Ok(c)
}

pub fn clock(t: f64) -> Clock {
    Clock {
        clock: Time::from_secs(t),
    }
}

/// The step's solver status; `rejected_inputs` is the front end's count of refused inputs.
pub fn status(sim: &Simulation, r: &StepReport, rejected_inputs: u64) -> SolverStatus {
    SolverStatus {
        stamp: Time::from_secs(r.time),
        step: r.step,
        time: r.time,
        dt: r.dt,
        solver_iterations: r.solver_iterations as u32,
        residual: r.solver_residual,
        particle_count: sim.particles().len() as u32,
        wall_time: r.wall_time,
        rejected_inputs,
    }
}

/// Whether a sensor kind reads pressure (it goes on `/isph/pressure`; the others, lengths, go
/// on `/isph/wave_gauges`).
pub fn is_pressure(kind: &SensorKind) -> bool {
    matches!(
        kind,
        SensorKind::PressureProbe { .. } | SensorKind::WallPressure { .. }
    )
}

/// The `kind` string of a length sensor in [`WaveGauge`].
pub fn gauge_kind(kind: &SensorKind) -> &'static str {
    match kind {
        SensorKind::WaveGauge { .. } => "wave_gauge",
        SensorKind::SurgeFront { .. } => "surge_front",
        SensorKind::ColumnHeight { .. } => "column_height",
        SensorKind::RunUp => "run_up",
        SensorKind::PressureProbe { .. } | SensorKind::WallPressure { .. } => "pressure",
    }
}

/// The pressure sensors that sampled this step (None when none did).
pub fn pressure(sim: &Simulation, r: &StepReport) -> Option<PressureSensorArray> {
    let sensors: Vec<PressureSensor> = sim
        .sensors()
        .iter()
        .zip(&r.readings)
        .filter(|(s, v)| is_pressure(&s.kind) && v.is_some())
        .map(|(s, v)| PressureSensor {
            name: s.name.clone(),
            position: point(s.position(sim.config())),
            pressure: v.unwrap_or(f64::NAN),
        })
        .collect();
    (!sensors.is_empty()).then(|| PressureSensorArray {
        header: header(r.time),
        sensors,
    })
}

/// The length sensors that sampled this step (None when none did).
pub fn wave_gauges(sim: &Simulation, r: &StepReport) -> Option<WaveGaugeArray> {
    let gauges: Vec<WaveGauge> = sim
        .sensors()
        .iter()
        .zip(&r.readings)
        .filter(|(s, v)| !is_pressure(&s.kind) && v.is_some())
        .map(|(s, v)| WaveGauge {
            name: s.name.clone(),
            kind: gauge_kind(&s.kind).into(),
            position: point(s.position(sim.config())),
            value: v.unwrap_or(f64::NAN),
        })
        .collect();
    (!gauges.is_empty()).then(|| WaveGaugeArray {
        header: header(r.time),
        gauges,
    })
}

/// The motion the piston made, at the end of the step (None without a wave maker).
pub fn piston(sim: &Simulation) -> Option<PistonCommand> {
    sim.piston_state().map(|s| PistonCommand {
        stamp: Time::from_secs(sim.time()),
        position: s.x,
        velocity: s.u,
        acceleration: vec![s.a],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    #[test]
    fn a_cloud_unpacks_to_the_particles_it_was_made_of() {
        let mut ps = Particles::default();
        ps.push(Kind::Fluid, [0.5, 0.25], 1e-4, [0.0; 2], 0);
        ps.push(Kind::Dummy, [-0.01, -0.02], 1e-4, [0.0, -1.0], 0);
        ps.vel[0] = [0.1, -0.2];
        ps.p[0] = 981.0;
        ps.free_surface[0] = true;
        let pc = particle_cloud(&ps, 0.5);
        assert_eq!((pc.width, pc.row_step), (2, 2 * POINT_STEP));
        let c = point_cloud_columns(&pc).unwrap();
        assert_eq!(c.pos, ps.pos);
        assert_eq!(c.vel, ps.vel);
        assert_eq!(c.p, ps.p);
        assert_eq!(c.kind, [0, 2]);
        assert_eq!(c.free_surface, [1, 0]);
        let mut bad = pc.clone();
        bad.data.pop();
        assert!(
            point_cloud_columns(&bad)
                .unwrap_err()
                .contains("data bytes")
        );
        bad = pc;
        bad.fields.swap(0, 1);
        assert!(point_cloud_columns(&bad).unwrap_err().contains("layout"));
    }
}
