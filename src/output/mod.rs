//! Run outputs at the edge of the core: the sensor CSV, the summary JSON and the plots.
//! Nothing here is called by the solver; the `run` command feeds it what the simulation
//! reports.

pub mod reference;

use crate::case::{self, Scene};
use crate::particles::{Kind, Particles};
use crate::plot::{Figure, Snapshot};
use crate::sensors::Sensor;
use crate::simulation::{Simulation, StepReport};
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Streams sensor readings to `sensors.csv` and keeps the series for plots and the summary.
pub struct RunRecorder {
    dir: PathBuf,
    csv: BufWriter<File>,
    names: Vec<String>,
    units: Vec<&'static str>,
    pub series: Vec<Vec<(f64, f64)>>,
    rows_since_flush: usize,
    stats: Stats,
    /// The time a resumed run continued from (None for a run from t = 0).
    resumed_from: Option<f64>,
}

#[derive(Debug, Default, Clone, Serialize)]
struct Stats {
    steps: u64,
    iterations_sum: u64,
    iterations_max: usize,
    residual_max: f64,
    dt_min: f64,
    dt_max: f64,
    free_surface_max: usize,
    clamped_sum: u64,
    tied_sum: u64,
    tied_max: usize,
}

impl RunRecorder {
    pub fn create(dir: &Path, sim: &Simulation) -> std::io::Result<Self> {
        Self::create_for(dir, sim.scene(), sim.sensors())
    }

    /// For a scene and its sensors without a simulation (a replay).
    pub fn create_for(dir: &Path, scene: &Scene, sensors: &[Sensor]) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let mut csv = BufWriter::new(File::create(dir.join("sensors.csv"))?);
        let names: Vec<String> = sensors.iter().map(|s| s.name.clone()).collect();
        let units = sensors.iter().map(|s| s.unit()).collect();
        write!(csv, "time")?;
        for n in &names {
            write!(csv, ",{n}")?;
        }
        writeln!(csv)?;
        std::fs::write(dir.join("case.resolved.toml"), case::resolved_toml(scene))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            csv,
            series: vec![Vec::new(); names.len()],
            names,
            units,
            rows_since_flush: 0,
            stats: Stats {
                dt_min: f64::INFINITY,
                ..Default::default()
            },
            resumed_from: None,
        })
    }

    /// Continues the outputs of a run resumed at time `t` in `dir`. When `dir/sensors.csv` is
    /// there with the same columns, its rows up to `t` are kept (those an interrupted run wrote
    /// after its checkpoint are dropped, since the resumed run writes them again) and the new
    /// rows follow, so the file ends as the run's would have without the interruption; the
    /// kept rows also go into the plots. Otherwise `sensors.csv` is a new file with the
    /// header and the rows after `t`. Returns the recorder and the number of rows kept.
    pub fn resume(dir: &Path, sim: &Simulation, t: f64) -> std::io::Result<(Self, usize)> {
        let path = dir.join("sensors.csv");
        let old = std::fs::read_to_string(&path).ok();
        let mut rec = Self::create(dir, sim)?;
        rec.resumed_from = Some(t);
        let header = std::iter::once("time".to_owned())
            .chain(rec.names.iter().cloned())
            .collect::<Vec<_>>()
            .join(",");
        let mut kept = 0;
        let mut lines = old.as_deref().unwrap_or("").lines();
        if old.is_some() && lines.next() == Some(header.as_str()) {
            // rows carry the time to 9 decimals: compare in that precision
            let until: f64 = format!("{t:.9}").parse().unwrap_or(t);
            for line in lines {
                let mut cells = line.split(',');
                let Some(Ok(time)) = cells.next().map(str::parse::<f64>) else {
                    break;
                };
                if time > until {
                    break;
                }
                let readings: Vec<Option<f64>> =
                    cells.map(|c| c.trim().parse::<f64>().ok()).collect();
                if readings.len() != rec.names.len() {
                    break;
                }
                writeln!(rec.csv, "{line}")?;
                for (k, v) in readings.iter().enumerate() {
                    if let Some(v) = v {
                        rec.series[k].push((time, *v));
                    }
                }
                kept += 1;
            }
            rec.csv.flush()?;
        }
        Ok((rec, kept))
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The sensor names, the CSV's columns after time.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Records one step's report (a CSV row when any sensor sampled).
    pub fn record(&mut self, r: &StepReport) -> std::io::Result<()> {
        let s = &mut self.stats;
        s.steps += 1;
        s.iterations_sum += r.solver_iterations as u64;
        s.iterations_max = s.iterations_max.max(r.solver_iterations);
        s.residual_max = s.residual_max.max(r.solver_residual);
        s.dt_min = s.dt_min.min(r.dt);
        s.dt_max = s.dt_max.max(r.dt);
        s.free_surface_max = s.free_surface_max.max(r.free_surface_particles);
        s.clamped_sum += r.clamped_particles as u64;
        s.tied_sum += r.tied_particles as u64;
        s.tied_max = s.tied_max.max(r.tied_particles);
        self.row(r.time, &r.readings)
    }

    /// Writes a CSV row of readings at time `time` (none when no sensor sampled).
    pub fn row(&mut self, time: f64, readings: &[Option<f64>]) -> std::io::Result<()> {
        if readings.iter().all(Option::is_none) {
            return Ok(());
        }
        write!(self.csv, "{time:.9}")?;
        for (k, v) in readings.iter().enumerate() {
            match v {
                Some(v) => {
                    write!(self.csv, ",{v:.9e}")?;
                    self.series[k].push((time, *v));
                }
                None => write!(self.csv, ",")?,
            }
        }
        writeln!(self.csv)?;
        self.rows_since_flush += 1;
        if self.rows_since_flush >= 200 {
            self.csv.flush()?;
            self.rows_since_flush = 0;
        }
        Ok(())
    }

    /// Draws the particles coloured by pressure into `snapshot_<t>s.png`.
    pub fn snapshot(&self, sim: &Simulation) -> std::io::Result<PathBuf> {
        let path = self.dir.join(format!("snapshot_{:.3}s.png", sim.time()));
        draw_snapshot(
            sim.particles(),
            sim.scene(),
            &format!("{} at t = {:.3} s", sim.scene().name, sim.time()),
            &path,
        )?;
        Ok(path)
    }

    /// Flushes `sensors.csv` and draws one plot per sensor (with its reference data, where the
    /// case names some); returns the sensors' summaries.
    pub fn finish_plots(
        &mut self,
        scene: &Scene,
        sensors: &[Sensor],
    ) -> std::io::Result<Vec<SensorSummary>> {
        self.csv.flush()?;
        let mut out = Vec::new();
        for (k, name) in self.names.iter().enumerate() {
            let spec = &scene.sensors[k];
            let series = &self.series[k];
            let (t_max, v_max) =
                series
                    .iter()
                    .copied()
                    .fold(
                        (f64::NAN, f64::NEG_INFINITY),
                        |a, b| if b.1 > a.1 { b } else { a },
                    );
            let mut fig = Figure::new(
                &format!("{}: {} ({})", scene.name, name, sensors[k].label()),
                "t (s)",
                &format!("{name} ({})", self.units[k]),
            )
            .line("isph-r", series);
            let mut comparison = None;
            if let Some(r) = &spec.reference {
                match reference::load(r) {
                    Ok(rs) => {
                        comparison = Some(reference::compare(series, &rs.points));
                        fig = fig.markers(&rs.label, &rs.points);
                    }
                    Err(e) => eprintln!("warning: reference for sensor {name}: {e}"),
                }
            }
            fig.save_png(&self.dir.join(format!("{name}.png")), 900, 560)?;
            out.push(SensorSummary {
                name: name.clone(),
                unit: self.units[k],
                samples: series.len(),
                max: if series.is_empty() { f64::NAN } else { v_max },
                time_of_max: t_max,
                reference: comparison,
            });
        }
        Ok(out)
    }

    /// Writes the plots and `summary.json`; returns the summary.
    pub fn finish(
        mut self,
        sim: &Simulation,
        wall_time: f64,
        error: Option<String>,
    ) -> std::io::Result<Summary> {
        let sensors = self.finish_plots(sim.scene(), sim.sensors())?;
        let scene = sim.scene();
        let ps = sim.particles();
        let s = &self.stats;
        let total = ps.len();
        let summary = Summary {
            case: scene.name.clone(),
            error,
            resumed_from: self.resumed_from,
            particles: Counts {
                fluid: ps.count(Kind::Fluid),
                wall: ps.count(Kind::Wall),
                dummy: ps.count(Kind::Dummy),
                total,
            },
            steps: s.steps,
            simulated_time: sim.time(),
            wall_time,
            particle_steps_per_second: total as f64 * s.steps as f64 / wall_time.max(1e-9),
            solver: SolverSummary {
                method: format!("{:?}", scene.solver),
                preconditioner: scene.solver.preconditioner_for(total),
                mean_iterations: s.iterations_sum as f64 / s.steps.max(1) as f64,
                max_iterations: s.iterations_max,
                max_residual: s.residual_max,
                fallback_solves: sim.fallback_solves(),
                floating_particles_anchored: sim.floating_particles_anchored(),
            },
            dt_min: s.dt_min,
            dt_max: s.dt_max,
            max_free_surface_particles: s.free_surface_max,
            clamped_particle_steps: s.clamped_sum,
            tied_particle_steps: s.tied_sum,
            max_tied_particles: s.tied_max,
            fluid_area_change: ps.fluid_area() / initial_area(scene) - 1.0,
            stages: sim
                .stage_timings()
                .into_iter()
                .map(|(n, d)| StageTime {
                    stage: n,
                    seconds: d.as_secs_f64(),
                })
                .collect(),
            sensors,
        };
        let mut f = BufWriter::new(File::create(self.dir.join("summary.json"))?);
        serde_json::to_writer_pretty(&mut f, &summary)?;
        writeln!(f)?;
        f.flush()?;
        Ok(summary)
    }
}

fn initial_area(scene: &Scene) -> f64 {
    scene
        .fluid_blocks
        .iter()
        .map(|b| (b.x[1] - b.x[0]) * (b.y[1] - b.y[0]))
        .sum()
}

/// Particles coloured by pressure, walls and dummies in grey.
pub fn draw_snapshot(
    ps: &Particles,
    scene: &Scene,
    title: &str,
    path: &Path,
) -> std::io::Result<()> {
    let x: Vec<f64> = ps.pos.iter().map(|p| p[0]).collect();
    let y: Vec<f64> = ps.pos.iter().map(|p| p[1]).collect();
    let grey: Vec<bool> = ps.kind.iter().map(|&k| k != Kind::Fluid).collect();
    let b = scene.tank.bounds();
    let pad = (scene.particles.boundary_layers as f64 + 1.0) * ps.dx;
    let fluid_top = ps.fluid().map(|i| ps.pos[i][1]).fold(0.0, f64::max);
    let top = b.y[1].min(fluid_top * 1.3 + pad).max(b.y[0] + 4.0 * pad);
    let pmax = ps.fluid().map(|i| ps.p[i]).fold(0.0, f64::max);
    Snapshot {
        title,
        x: &x,
        y: &y,
        value: &ps.p,
        value_label: "p (Pa)",
        bounds: [b.x[0] - pad, b.x[1] + pad, b.y[0] - pad, top],
        radius_m: 0.5 * ps.dx,
        value_range: Some((0.0, pmax.max(1.0))),
        grey: Some(&grey),
    }
    .save_png(path, 1200)
}

#[derive(Debug, Clone, Serialize)]
pub struct Counts {
    pub fluid: usize,
    pub wall: usize,
    pub dummy: usize,
    pub total: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct SolverSummary {
    pub method: String,
    /// The preconditioner the solves used: `auto`'s choice for this many rows (one per
    /// particle); none for the direct LU.
    pub preconditioner: Option<case::AppliedPreconditioner>,
    pub mean_iterations: f64,
    pub max_iterations: usize,
    pub max_residual: f64,
    pub fallback_solves: u64,
    /// Fluid particles put on the free surface after a failed solve (a detached blob the
    /// free-surface test missed, which left the pressure matrix singular).
    pub floating_particles_anchored: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct StageTime {
    pub stage: String,
    pub seconds: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SensorSummary {
    pub name: String,
    pub unit: &'static str,
    pub samples: usize,
    pub max: f64,
    pub time_of_max: f64,
    /// Against the case's reference data, over the reference points inside the run.
    pub reference: Option<reference::Comparison>,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub case: String,
    /// Set when the run stopped on a failed step.
    pub error: Option<String>,
    /// For a resumed run, the checkpoint's time, s: the steps, wall time and solver figures
    /// below cover the run since then.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resumed_from: Option<f64>,
    pub particles: Counts,
    pub steps: u64,
    pub simulated_time: f64,
    /// Wall time of the stepping loop, s.
    pub wall_time: f64,
    /// Total particles × steps / wall time.
    pub particle_steps_per_second: f64,
    pub solver: SolverSummary,
    pub dt_min: f64,
    pub dt_max: f64,
    pub max_free_surface_particles: usize,
    pub clamped_particle_steps: u64,
    /// Particle-steps whose pressure was tied to a nearly coincident partner's (`ppe::TWIN`),
    /// and the most in one step.
    pub tied_particle_steps: u64,
    pub max_tied_particles: usize,
    /// Relative change of the fluid area (volume per unit depth) since t = 0.
    pub fluid_area_change: f64,
    pub stages: Vec<StageTime>,
    pub sensors: Vec<SensorSummary>,
}

/// Writes every particle (kind, position, velocity, pressure, free-surface flag) as CSV.
pub fn write_particles_csv(ps: &Particles, path: &Path) -> std::io::Result<()> {
    let mut f = BufWriter::new(File::create(path)?);
    writeln!(f, "kind,x,y,vx,vy,p,free_surface")?;
    for i in 0..ps.len() {
        let k = match ps.kind[i] {
            Kind::Fluid => "fluid",
            Kind::Wall => "wall",
            Kind::Dummy => "dummy",
        };
        writeln!(
            f,
            "{k},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{}",
            ps.pos[i][0],
            ps.pos[i][1],
            ps.vel[i][0],
            ps.vel[i][1],
            ps.p[i],
            ps.free_surface[i] as u8
        )?;
    }
    f.flush()
}
