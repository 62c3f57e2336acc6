//! The one flow every output shares: after each step the front end builds a [`Frame`] (the
//! step's messages, made once) and hands it to each [`Sink`]. The MCAP recorder, the CSV and
//! plots of a run, and the ROS 2 and shared-memory publishers are sinks; `replay` feeds sinks
//! frames decoded from a recording.

use crate::msgs::{
    self, Clock, PistonCommand, PointCloud2, PressureSensorArray, SolverStatus, WaveGaugeArray,
};
use crate::output::RunRecorder;
use crate::simulation::{Simulation, StepReport};

/// An error of a sink, boxed so each transport keeps its own error type.
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// One step's output: every topic's message, each absent when it was not produced (a cloud on
/// a step it was decimated away, sensors none of which was due, the piston of a tank without
/// a wave maker, or a topic filtered out of a replay).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Step number, 1-based.
    pub step: u64,
    /// Simulated time at the end of the step, s.
    pub time: f64,
    pub clock: Option<Clock>,
    pub status: Option<SolverStatus>,
    pub pressure: Option<PressureSensorArray>,
    pub wave_gauges: Option<WaveGaugeArray>,
    pub piston: Option<PistonCommand>,
    pub particles: Option<PointCloud2>,
}

impl Frame {
    /// The frame of the step `r` just taken by `sim`; the particle cloud only when
    /// `with_particles` (it is the costly message). `rejected_inputs` is the front end's
    /// count of refused external inputs.
    pub fn from_step(
        sim: &Simulation,
        r: &StepReport,
        with_particles: bool,
        rejected_inputs: u64,
    ) -> Self {
        Self {
            step: r.step,
            time: r.time,
            clock: Some(msgs::build::clock(r.time)),
            status: Some(msgs::build::status(sim, r, rejected_inputs)),
            pressure: msgs::build::pressure(sim, r),
            wave_gauges: msgs::build::wave_gauges(sim, r),
            piston: msgs::build::piston(sim),
            particles: with_particles.then(|| msgs::build::particle_cloud(sim.particles(), r.time)),
        }
    }

    /// The sensor readings of this frame in the order of `names` (None: not sampled).
    pub fn readings(&self, names: &[String]) -> Vec<Option<f64>> {
        names
            .iter()
            .map(|n| {
                let p = self
                    .pressure
                    .iter()
                    .flat_map(|a| &a.sensors)
                    .find(|s| &s.name == n)
                    .map(|s| s.pressure);
                p.or_else(|| {
                    self.wave_gauges
                        .iter()
                        .flat_map(|a| &a.gauges)
                        .find(|g| &g.name == n)
                        .map(|g| g.value)
                })
            })
            .collect()
    }
}

/// A consumer of frames: a file, a transport, a plot.
pub trait Sink {
    /// Takes one step's frame.
    fn frame(&mut self, f: &Frame) -> Result<(), SinkError>;
    /// Ends the output (writes summaries, closes files). Called once, after the last frame.
    fn finish(self: Box<Self>) -> Result<(), SinkError>;
}

/// The CSV and plots of a run as a sink (what `replay` writes): a row of `sensors.csv` per
/// frame with readings; on finish, the sensor plots.
pub struct CsvPlots {
    rec: RunRecorder,
    scene: crate::case::Scene,
    sensors: Vec<crate::sensors::Sensor>,
}

impl CsvPlots {
    /// Writes into `dir` for the sensors of `scene`.
    pub fn create(dir: &std::path::Path, scene: crate::case::Scene) -> std::io::Result<Self> {
        let sensors: Vec<crate::sensors::Sensor> = scene
            .sensors
            .iter()
            .map(|s| crate::sensors::Sensor::from_spec(s, &scene))
            .collect();
        Ok(Self {
            rec: RunRecorder::create_for(dir, &scene, &sensors)?,
            scene,
            sensors,
        })
    }
}

impl Sink for CsvPlots {
    fn frame(&mut self, f: &Frame) -> Result<(), SinkError> {
        let names = self.rec.names().to_vec();
        self.rec.row(f.time, &f.readings(&names))?;
        Ok(())
    }
    fn finish(mut self: Box<Self>) -> Result<(), SinkError> {
        self.rec.finish_plots(&self.scene, &self.sensors)?;
        Ok(())
    }
}
