//! Checkpoint files: a [`SimState`] on disk with the case that made it, so that `isph-r resume`
//! rebuilds the same scene and continues the run bit for bit. At the edge: the physics core
//! does no I/O; this module only reads and writes bytes around
//! [`Simulation::save_state`] / [`Simulation::restore_state`].
//!
//! # Format (version 2; every number little-endian)
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `ISPHRCKP` |
//! | 4 | format version, u32 (2; version 1 is read too) |
//! | 8 | length of the body that follows, u64 (without the 4-byte checksum at the end) |
//! | 4 + n | program version (u32 length, UTF-8) |
//! | 4 + n + 4 | the resolved case as TOML (u32 length, UTF-8), then its CRC-32 |
//! | 4 | scene fingerprint: CRC-32 of the scene as the solver sees it (output-only sensor reference data and the end time left out; a time-series piston's samples included) |
//! | 1 + 8 | `--checkpoint-every` interval, s (flag, f64 bits) |
//! | 8, 8, 1 + 8, 8, 8 | time (f64), step (u64), last full time step (flag, f64), LU fall-back solves (u64), floating particles anchored (u64; not in version 1) |
//! | 8, 8, 8 | particle spacing Δx (f64), particle count n (u64), piston particle count m (u64) |
//! | columns | pos (2n f64), vel (2n f64), p (n f64), vol (n f64), kind (n u8), normal (2n f64), surface_offset (n f64), parent (n u32), free_surface (n u8), piston (m u32) |
//! | 4 | CRC-32 of every byte before it |
//!
//! Every f64 is written as its raw bits, so what is read back is exactly what was saved.
//! The case text has every default written out and its data-file paths made absolute, so a
//! checkpoint can be resumed from any working directory on the same machine; a time-series
//! piston is read again from its CSV and the fingerprint refuses it if the file changed. A
//! sensor's reference data (used only by plots and the summary) that has gone is dropped
//! with a warning.
//!
//! A piston driven from outside ([`PistonMotion::is_external`]: a ROS 2 topic, an FMU input)
//! is not a function of the case, so such a simulation cannot be checkpointed; writing one
//! is refused ([`CheckpointError::ExternalPiston`]).
//!
//! [`PistonMotion::is_external`]: crate::wavemaker::PistonMotion::is_external

use crate::case::{self, CaseError, PistonMotionSpec, Scene};
use crate::particles::{Kind, Particles};
use crate::simulation::{SimState, Simulation, StateMismatch};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first eight bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"ISPHRCKP";
/// The format version this program writes; it reads this one and every earlier one.
pub const VERSION: u32 = 2;
/// The name the run command gives its checkpoint in the output directory.
pub const FILE_NAME: &str = "checkpoint.bin";

/// Why a checkpoint could not be written or used. Each names what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "not an isph-r checkpoint: it starts with {found:?}, a checkpoint starts with \"ISPHRCKP\""
    )]
    NotACheckpoint { found: String },
    #[error("checkpoint format version {found}; this program reads versions 1 to {VERSION}")]
    UnsupportedVersion { found: u32 },
    #[error(
        "the checkpoint is truncated: it has {found} bytes and needs {expected} (it was cut short, e.g. by a crash while copying it)"
    )]
    Truncated { expected: u64, found: u64 },
    #[error(
        "the checkpoint has {extra} bytes after its end (its header says {expected} bytes in all)"
    )]
    TrailingBytes { expected: u64, extra: u64 },
    #[error(
        "the checkpoint is damaged: its checksum is {stored:08x} but its bytes give {computed:08x}"
    )]
    Checksum { stored: u32, computed: u32 },
    #[error("the checkpoint is damaged: {0}")]
    Malformed(String),
    #[error("the checkpoint's case no longer loads:\n{0}")]
    Case(#[from] CaseError),
    #[error(
        "the checkpoint's case builds a different scene now (fingerprint {now:08x}, saved {saved:08x}): {why}"
    )]
    SceneChanged { saved: u32, now: u32, why: String },
    #[error("the checkpoint does not fit the scene its case builds: {0}")]
    Mismatch(#[from] StateMismatch),
    #[error(
        "the piston is driven from outside (a ROS 2 topic or an FMU input), not by the case's law, so the run cannot be resumed from a file; checkpoints need a case-defined wave maker or none"
    )]
    ExternalPiston,
}

/// A checkpoint read back: the case, the state and the run settings it was written with.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// The `isph-r` version that wrote it.
    pub program_version: String,
    /// The resolved case (TOML, every default written out).
    pub case_toml: String,
    pub fingerprint: u32,
    /// The run's `--checkpoint-every` interval, s (the resumed run keeps it, so that it lands
    /// on the same times and stays bit-identical to the run not interrupted).
    pub checkpoint_every: Option<f64>,
    pub time: f64,
    pub step: u64,
    pub dt_prev: Option<f64>,
    pub fallback_solves: u64,
    /// Particles anchored before the checkpoint (0 from a version 1 file, which did not
    /// record them).
    pub floating_particles_anchored: u64,
    /// The format version the file was written in.
    pub format_version: u32,
    pub particles: Particles,
}

/// The scene as the solver sees it, as a number: its serialisation without the sensors'
/// reference data (plots only), the end time and the snapshot times (`resume --until` changes
/// them; the case text, checksummed, keeps them) and the time-series file's path, plus that
/// series' samples (not serialised with the scene).
pub fn fingerprint(scene: &Scene) -> u32 {
    let mut s = scene.clone();
    s.time.end = 0.0;
    s.output.snapshots.clear();
    for sensor in &mut s.sensors {
        sensor.reference = None;
    }
    if let Some(w) = &mut s.wave_maker
        && let PistonMotionSpec::TimeSeries { file, .. } = &mut w.motion
    {
        *file = PathBuf::new();
    }
    let mut h = crc32fast::Hasher::new();
    h.update(
        serde_json::to_string(&s)
            .unwrap_or_else(|e| format!("unserialisable scene: {e}"))
            .as_bytes(),
    );
    if let Some(w) = &s.wave_maker
        && let PistonMotionSpec::TimeSeries { samples, .. } = &w.motion
    {
        for &(t, x, u) in samples {
            h.update(&t.to_bits().to_le_bytes());
            h.update(&x.to_bits().to_le_bytes());
            h.update(&u.map_or(u64::MAX, f64::to_bits).to_le_bytes());
        }
    }
    h.finalize()
}

/// The case with its data-file paths made absolute (those that resolve), so that it loads
/// from any working directory.
fn with_absolute_paths(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let abs = |p: &mut PathBuf| {
        if let Ok(a) = std::fs::canonicalize(&*p) {
            *p = a;
        }
    };
    for sensor in &mut s.sensors {
        if let Some(r) = &mut sensor.reference {
            abs(&mut r.file);
        }
    }
    if let Some(w) = &mut s.wave_maker
        && let PistonMotionSpec::TimeSeries { file, .. } = &mut w.motion
    {
        abs(file);
    }
    s
}

/// The checkpoint of `sim` as bytes (see [`Checkpoint::of`]).
pub fn encode(sim: &Simulation, checkpoint_every: Option<f64>) -> Result<Vec<u8>, CheckpointError> {
    Ok(Checkpoint::of(sim, checkpoint_every)?.to_bytes())
}

/// Writes the checkpoint of `sim` to `path` atomically: to `path` + `.tmp`, synced, then
/// renamed over `path`, so a crash leaves the previous checkpoint or the new one, never a
/// part. Returns the file's size in bytes.
pub fn write(
    sim: &Simulation,
    checkpoint_every: Option<f64>,
    path: &Path,
) -> Result<u64, CheckpointError> {
    let bytes = encode(sim, checkpoint_every)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| CheckpointError::Io { path: p, source }
    };
    let mut file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    file.write_all(&bytes).map_err(io(&tmp))?;
    file.sync_all().map_err(io(&tmp))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io(path))?;
    Ok(bytes.len() as u64)
}

/// Reads and checks the checkpoint file at `path` (see [`decode`]).
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(&bytes)
}

/// A cursor over the body that turns running out of bytes into a named error.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CheckpointError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(CheckpointError::Malformed(format!(
                "{what} needs {n} bytes at offset {}, only {} are left",
                self.at,
                self.b.len() - self.at
            )));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> Result<u8, CheckpointError> {
        Ok(self.take(1, what)?[0])
    }
    fn u32(&mut self, what: &str) -> Result<u32, CheckpointError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }
    fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
    fn f64(&mut self, what: &str) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    fn flag(&mut self, what: &str) -> Result<bool, CheckpointError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(CheckpointError::Malformed(format!(
                "{what} is {v}, must be 0 or 1"
            ))),
        }
    }
    fn opt_f64(&mut self, what: &str) -> Result<Option<f64>, CheckpointError> {
        let some = self.flag(what)?;
        let x = self.f64(what)?;
        Ok(some.then_some(x))
    }
    fn text(&mut self, what: &str) -> Result<String, CheckpointError> {
        let n = self.u32(what)? as usize;
        let s = self.take(n, what)?;
        String::from_utf8(s.to_vec())
            .map_err(|e| CheckpointError::Malformed(format!("{what} is not UTF-8 ({e})")))
    }
    /// A count of items of `size` bytes each that must fit in what is left.
    fn count(&mut self, size: u64, what: &str) -> Result<usize, CheckpointError> {
        let n = self.u64(what)?;
        let left = (self.b.len() - self.at) as u64;
        if n.checked_mul(size).is_none_or(|need| need > left) {
            return Err(CheckpointError::Malformed(format!(
                "{what} is {n}, more than the {left} bytes left can hold"
            )));
        }
        Ok(n as usize)
    }
    fn pairs(&mut self, n: usize, what: &str) -> Result<Vec<[f64; 2]>, CheckpointError> {
        (0..n)
            .map(|_| Ok([self.f64(what)?, self.f64(what)?]))
            .collect()
    }
    fn reals(&mut self, n: usize, what: &str) -> Result<Vec<f64>, CheckpointError> {
        (0..n).map(|_| self.f64(what)).collect()
    }
    fn indices(&mut self, n: usize, len: usize, what: &str) -> Result<Vec<u32>, CheckpointError> {
        (0..n)
            .map(|k| {
                let i = self.u32(what)?;
                if (i as usize) < len {
                    Ok(i)
                } else {
                    Err(CheckpointError::Malformed(format!(
                        "{what}[{k}] = {i}, must be a particle index < {len}"
                    )))
                }
            })
            .collect()
    }
}

/// Checks and decodes a checkpoint: magic, version, length (a cut file), checksum (a damaged
/// one), then each field.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    let head = &bytes[..bytes.len().min(8)];
    if head != MAGIC {
        return Err(CheckpointError::NotACheckpoint {
            found: String::from_utf8_lossy(head).into_owned(),
        });
    }
    if bytes.len() < 20 {
        return Err(CheckpointError::Truncated {
            expected: 24,
            found: bytes.len() as u64,
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if !(1..=VERSION).contains(&version) {
        return Err(CheckpointError::UnsupportedVersion { found: version });
    }
    let body = u64::from_le_bytes(bytes[12..20].try_into().unwrap());
    let expected = body.saturating_add(24);
    let found = bytes.len() as u64;
    if found < expected {
        return Err(CheckpointError::Truncated { expected, found });
    }
    if found > expected {
        return Err(CheckpointError::TrailingBytes {
            expected,
            extra: found - expected,
        });
    }
    let (data, crc) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes(crc.try_into().unwrap());
    let computed = crc32fast::hash(data);
    if stored != computed {
        return Err(CheckpointError::Checksum { stored, computed });
    }
    let mut r = Reader { b: data, at: 20 };
    let program_version = r.text("the program version")?;
    let case_toml = r.text("the case text")?;
    let case_crc = r.u32("the case text's checksum")?;
    if case_crc != crc32fast::hash(case_toml.as_bytes()) {
        return Err(CheckpointError::Malformed(
            "the case text does not match its checksum".into(),
        ));
    }
    let fingerprint = r.u32("the scene fingerprint")?;
    let checkpoint_every = r.opt_f64("the checkpoint interval")?;
    let time = r.f64("the time")?;
    let step = r.u64("the step")?;
    let dt_prev = r.opt_f64("the last time step")?;
    let fallback_solves = r.u64("the fall-back solve count")?;
    let floating_particles_anchored = if version >= 2 {
        r.u64("the count of floating particles anchored")?
    } else {
        0
    };
    let dx = r.f64("the particle spacing")?;
    // a particle takes 78 bytes of columns
    let n = r.count(78, "the particle count")?;
    let m = r.count(4, "the piston particle count")?;
    let pos = r.pairs(n, "pos")?;
    let vel = r.pairs(n, "vel")?;
    let p = r.reals(n, "p")?;
    let vol = r.reals(n, "vol")?;
    let kind = (0..n)
        .map(|i| match r.u8("kind")? {
            0 => Ok(Kind::Fluid),
            1 => Ok(Kind::Wall),
            2 => Ok(Kind::Dummy),
            k => Err(CheckpointError::Malformed(format!(
                "kind[{i}] = {k}, must be 0 (fluid), 1 (wall) or 2 (dummy)"
            ))),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let normal = r.pairs(n, "normal")?;
    let surface_offset = r.reals(n, "surface_offset")?;
    let parent = r.indices(n, n, "parent")?;
    let free_surface = (0..n)
        .map(|_| r.flag("free_surface"))
        .collect::<Result<Vec<_>, _>>()?;
    let piston = r.indices(m, n, "piston")?;
    if r.at != data.len() {
        return Err(CheckpointError::Malformed(format!(
            "{} bytes after the last column",
            data.len() - r.at
        )));
    }
    for (what, x) in [("time", time), ("particle spacing", dx)] {
        if !x.is_finite() || x < 0.0 {
            return Err(CheckpointError::Malformed(format!(
                "the {what} is {x}, must be a finite number ≥ 0"
            )));
        }
    }
    // a zero or negative step would never reach the end time; a zero interval would
    // checkpoint without end
    for (what, x) in [
        ("last time step", dt_prev),
        ("checkpoint interval", checkpoint_every),
    ] {
        if let Some(x) = x.filter(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(CheckpointError::Malformed(format!(
                "the {what} is {x} s, must be a finite number > 0"
            )));
        }
    }
    // a checkpoint is a state a step accepted: every number in it is finite
    // (column, its numbers, numbers per particle)
    let columns = [
        ("pos", pos.as_flattened(), 2),
        ("vel", vel.as_flattened(), 2),
        ("p", &p[..], 1),
        ("vol", &vol[..], 1),
    ];
    for (what, col, per) in columns {
        if let Some(k) = col.iter().position(|x| !x.is_finite()) {
            return Err(CheckpointError::Malformed(format!(
                "{what} of particle {} is {}, must be finite (a checkpoint holds a state that a \
                 step accepted)",
                k / per,
                col[k]
            )));
        }
    }
    Ok(Checkpoint {
        program_version,
        case_toml,
        fingerprint,
        checkpoint_every,
        time,
        step,
        dt_prev,
        fallback_solves,
        floating_particles_anchored,
        format_version: version,
        particles: Particles {
            pos,
            vel,
            p,
            vol,
            kind,
            normal,
            surface_offset,
            parent,
            free_surface,
            dx,
            piston,
        },
    })
}

impl Checkpoint {
    /// The checkpoint of `sim`; `checkpoint_every` is the run's interval (kept for the
    /// resumed run). Refuses a simulation whose piston is driven from outside.
    pub fn of(sim: &Simulation, checkpoint_every: Option<f64>) -> Result<Self, CheckpointError> {
        let state = sim.save_state();
        if state.piston.as_ref().is_some_and(|m| m.is_external()) {
            return Err(CheckpointError::ExternalPiston);
        }
        Ok(Self {
            program_version: env!("CARGO_PKG_VERSION").to_owned(),
            case_toml: case::resolved_toml(&with_absolute_paths(sim.scene())),
            fingerprint: fingerprint(sim.scene()),
            checkpoint_every,
            time: state.time,
            step: state.step,
            dt_prev: state.dt_prev,
            fallback_solves: state.fallback_solves,
            floating_particles_anchored: state.floating_particles_anchored,
            format_version: VERSION,
            particles: state.particles,
        })
    }

    /// The file's bytes (the format at the top of this module).
    pub fn to_bytes(&self) -> Vec<u8> {
        let ps = &self.particles;
        let n = ps.len();
        let mut b = Vec::with_capacity(128 + self.case_toml.len() + n * 78);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&0u64.to_le_bytes()); // body length, filled in below
        let text = |b: &mut Vec<u8>, s: &str| {
            b.extend_from_slice(&(s.len() as u32).to_le_bytes());
            b.extend_from_slice(s.as_bytes());
        };
        let f = |b: &mut Vec<u8>, x: f64| b.extend_from_slice(&x.to_bits().to_le_bytes());
        let u = |b: &mut Vec<u8>, x: u64| b.extend_from_slice(&x.to_le_bytes());
        let opt = |b: &mut Vec<u8>, x: Option<f64>| {
            b.push(x.is_some() as u8);
            f(b, x.unwrap_or(0.0));
        };
        text(&mut b, &self.program_version);
        text(&mut b, &self.case_toml);
        b.extend_from_slice(&crc32fast::hash(self.case_toml.as_bytes()).to_le_bytes());
        b.extend_from_slice(&self.fingerprint.to_le_bytes());
        opt(&mut b, self.checkpoint_every);
        f(&mut b, self.time);
        u(&mut b, self.step);
        opt(&mut b, self.dt_prev);
        u(&mut b, self.fallback_solves);
        u(&mut b, self.floating_particles_anchored);
        f(&mut b, ps.dx);
        u(&mut b, n as u64);
        u(&mut b, ps.piston.len() as u64);
        for col in [&ps.pos, &ps.vel] {
            for v in col {
                f(&mut b, v[0]);
                f(&mut b, v[1]);
            }
        }
        for col in [&ps.p, &ps.vol] {
            for &x in col {
                f(&mut b, x);
            }
        }
        b.extend(ps.kind.iter().map(|&k| k as u8));
        for v in &ps.normal {
            f(&mut b, v[0]);
            f(&mut b, v[1]);
        }
        for &x in &ps.surface_offset {
            f(&mut b, x);
        }
        for &i in &ps.parent {
            b.extend_from_slice(&i.to_le_bytes());
        }
        b.extend(ps.free_surface.iter().map(|&s| s as u8));
        for &i in &ps.piston {
            b.extend_from_slice(&i.to_le_bytes());
        }
        let body = (b.len() - 20) as u64;
        b[12..20].copy_from_slice(&body.to_le_bytes());
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    /// Rebuilds the simulation: loads the case (with its end time set to `until` when given),
    /// checks that it builds the scene that was saved, and restores the state. Returns the
    /// simulation and warnings (reference data dropped, another program version).
    pub fn simulation(
        &self,
        until: Option<f64>,
    ) -> Result<(Simulation, Vec<String>), CheckpointError> {
        let mut warnings = Vec::new();
        if self.program_version != env!("CARGO_PKG_VERSION") {
            warnings.push(format!(
                "the checkpoint was written by isph-r {}, this is {}; the run continues, but \
                 only the same build promises bit-identical results",
                self.program_version,
                env!("CARGO_PKG_VERSION")
            ));
        }
        let mut table: toml::Table = self.case_toml.parse().map_err(|e: toml::de::Error| {
            CheckpointError::Malformed(format!("the case text is not TOML ({})", e.message()))
        })?;
        // reference data only feeds plots: a file that has gone is dropped, not fatal
        if let Some(toml::Value::Array(sensors)) = table.get_mut("sensor") {
            for (k, s) in sensors.iter_mut().enumerate() {
                let Some(t) = s.as_table_mut() else { continue };
                let gone = t
                    .get("reference")
                    .and_then(|r| r.get("file"))
                    .and_then(|f| f.as_str())
                    .filter(|f| !Path::new(f).is_file())
                    .map(str::to_owned);
                if let Some(f) = gone {
                    t.remove("reference");
                    warnings.push(format!(
                        "sensor[{k}]: its reference data {f} is not there; plotted without it"
                    ));
                }
            }
        }
        if let Some(until) = until
            && let Some(toml::Value::Table(out)) = table.get_mut("output")
            && let Some(toml::Value::Array(snaps)) = out.get_mut("snapshots")
        {
            let before = snaps.len();
            snaps.retain(|v| v.as_float().is_none_or(|t| t <= until));
            if snaps.len() < before {
                warnings.push(format!(
                    "{} snapshot time(s) after t = {until} s dropped",
                    before - snaps.len()
                ));
            }
        }
        let overrides: Vec<String> = until
            .map(|t| format!("time.end={t:?}"))
            .into_iter()
            .collect();
        let text = toml::to_string(&table).map_err(|e| {
            CheckpointError::Malformed(format!("the case cannot be written back ({e})"))
        })?;
        let scene = case::from_str(&text, Path::new("."), &overrides)?;
        let now = fingerprint(&scene);
        if now != self.fingerprint {
            let why = match &scene.wave_maker {
                Some(w) if matches!(w.motion, PistonMotionSpec::TimeSeries { .. }) => {
                    "the piston's time-series file may have changed since the checkpoint, or \
                     this program resolves the case differently"
                }
                _ => "this program resolves the case differently from the one that wrote it",
            };
            return Err(CheckpointError::SceneChanged {
                saved: self.fingerprint,
                now,
                why: why.into(),
            });
        }
        let mut sim = Simulation::new(scene);
        let piston = sim.save_state().piston;
        sim.restore_state(&SimState {
            particles: self.particles.clone(),
            time: self.time,
            step: self.step,
            dt_prev: self.dt_prev,
            fallback_solves: self.fallback_solves,
            floating_particles_anchored: self.floating_particles_anchored,
            piston,
        })?;
        if self.format_version < 2 {
            warnings.push(format!(
                "the checkpoint is format version {}, which did not record how many floating \
                 particles were anchored before it; the run's count starts again at 0",
                self.format_version
            ));
        }
        Ok((sim, warnings))
    }
}
