//! The byte layout of the two shared-memory payloads, written in place by the publisher and
//! read in place by consumers (Rust: [`super::consumer`]; Python: numpy over the sample's
//! memory, `tests/python/shm_consumer.py`).
//!
//! Both payloads are iceoryx2 slices of `u8` (type name `u8`, so any language binding can open
//! them), created with an 8-byte payload alignment. Every multi-byte value is little-endian
//! (the crate refuses to build on big-endian targets) and every `f64` sits at a multiple of 8
//! bytes from the start of the payload, so a consumer can view a column as `&[f64]` /
//! `numpy.float64` without copying.
//!
//! # Particle cloud (`<prefix>particles`), version 1
//!
//! | offset | size | field | meaning |
//! |---|---|---|---|
//! | 0 | 8 | `magic` | `b"ISPHCLD\0"` |
//! | 8 | 4 | `version` u32 | [`CLOUD_VERSION`] (1) |
//! | 12 | 4 | `column_count` u32 | number of column descriptors that follow the header |
//! | 16 | 8 | `step` u64 | step number, 1-based |
//! | 24 | 8 | `time` f64 | simulated time at the end of the step, s |
//! | 32 | 8 | `particle_count` u64 | n, the length of every column |
//! | 40 | 8 | `payload_bytes` u64 | total bytes of this payload |
//! | 48 | 8 | `publish_wall_ns` u64 | wall clock (`CLOCK_REALTIME`, ns since 1970) just before send |
//! | 56 | 8 | `spacing` f64 | initial particle spacing Δx, m (the size to draw a particle) |
//! | 64 | 40 × `column_count` | descriptors | see below |
//!
//! Each column descriptor (40 bytes): `name` (16 bytes, ASCII, NUL-padded), `unit` (8 bytes,
//! ASCII, NUL-padded; empty for flags), `dtype` u32 (the `sensor_msgs/PointField` code:
//! 8 = float64, 2 = uint8), `element_size` u32 (bytes), `offset` u64 (bytes from the start of
//! the payload, a multiple of 8). Version 1 has these columns, in this order; a consumer should
//! still look them up by name:
//!
//! | name | dtype | unit | meaning |
//! |---|---|---|---|
//! | `x` | float64 | m | horizontal position, along the tank |
//! | `z` | float64 | m | vertical position, up |
//! | `vx` | float64 | m/s | velocity, x |
//! | `vz` | float64 | m/s | velocity, z |
//! | `pressure` | float64 | Pa | pressure relative to the atmosphere |
//! | `kind` | uint8 | | 0 fluid, 1 wall, 2 dummy |
//! | `free_surface` | uint8 | | 1 when the particle was on the free surface |
//!
//! A `uint8` column is padded with zeros to a multiple of 8 bytes.
//!
//! # Sensor readings (`<prefix>sensors`), version 1
//!
//! | offset | size | field | meaning |
//! |---|---|---|---|
//! | 0 | 8 | `magic` | `b"ISPHSEN\0"` |
//! | 8 | 4 | `version` u32 | [`SENSORS_VERSION`] (1) |
//! | 12 | 4 | `sensor_count` u32 | m |
//! | 16 | 8 | `step` u64 | step number |
//! | 24 | 8 | `time` f64 | s |
//! | 32 | 8 | `publish_wall_ns` u64 | as in the cloud |
//! | 40 | 4 | `names_offset` u32 | = 48 + 8 m |
//! | 44 | 4 | `names_bytes` u32 | length of the names block |
//! | 48 | 8 m | values | f64 per sensor in the case's order; NaN: not sampled on this step |
//! | `names_offset` | `names_bytes` | names | per sensor `name\0unit\0` (UTF-8), same order |
//!
//! The names travel in every sample (a few hundred bytes), so a consumer that joins late
//! needs no separate description.

use crate::particles::Particles;
use std::mem::MaybeUninit;

#[cfg(not(target_endian = "little"))]
compile_error!("the shared-memory layout is little-endian; big-endian targets are not supported");

pub const CLOUD_MAGIC: [u8; 8] = *b"ISPHCLD\0";
pub const CLOUD_VERSION: u32 = 1;
pub const SENSORS_MAGIC: [u8; 8] = *b"ISPHSEN\0";
pub const SENSORS_VERSION: u32 = 1;

/// Bytes of the fixed cloud header.
pub const CLOUD_HEADER_BYTES: usize = 64;
/// Bytes of one column descriptor.
pub const DESCRIPTOR_BYTES: usize = 40;
/// Bytes of the fixed sensor header.
pub const SENSORS_HEADER_BYTES: usize = 48;

/// `sensor_msgs/PointField` datatype codes used by the columns.
pub const DTYPE_UINT8: u32 = 2;
pub const DTYPE_FLOAT64: u32 = 8;

/// The columns of a version-1 cloud: name, unit, dtype.
pub const COLUMNS: [(&str, &str, u32); 7] = [
    ("x", "m", DTYPE_FLOAT64),
    ("z", "m", DTYPE_FLOAT64),
    ("vx", "m/s", DTYPE_FLOAT64),
    ("vz", "m/s", DTYPE_FLOAT64),
    ("pressure", "Pa", DTYPE_FLOAT64),
    ("kind", "", DTYPE_UINT8),
    ("free_surface", "", DTYPE_UINT8),
];

/// The payload alignment the services are created with, bytes.
pub const ALIGNMENT: usize = 8;

fn round8(n: usize) -> usize {
    n.div_ceil(8) * 8
}

fn element_size(dtype: u32) -> usize {
    if dtype == DTYPE_FLOAT64 { 8 } else { 1 }
}

/// Byte offsets of the columns of a cloud of `n` particles, and the total payload size.
pub fn cloud_layout(n: usize) -> ([usize; 7], usize) {
    let mut off = [0; 7];
    let mut at = CLOUD_HEADER_BYTES + COLUMNS.len() * DESCRIPTOR_BYTES;
    for (k, &(_, _, dtype)) in COLUMNS.iter().enumerate() {
        off[k] = at;
        at += round8(n * element_size(dtype));
    }
    (off, at)
}

/// Size of a sensor payload for these names and units, bytes.
pub fn sensors_bytes(names: &[(String, String)]) -> usize {
    SENSORS_HEADER_BYTES + 8 * names.len() + names_block(names).len()
}

fn names_block(names: &[(String, String)]) -> Vec<u8> {
    let mut b = Vec::new();
    for (n, u) in names {
        b.extend_from_slice(n.as_bytes());
        b.push(0);
        b.extend_from_slice(u.as_bytes());
        b.push(0);
    }
    b
}

/// Where a cloud's values come from: the solver's columns, or a decoded `PointCloud2` (replay).
pub enum CloudSource<'a> {
    /// The particle arrays themselves (`run`, the node): each column is written straight from
    /// the structure of arrays into shared memory.
    Particles(&'a Particles),
    /// A cloud in isph-r's `PointCloud2` layout ([`crate::msgs::build::POINT_FIELDS`]), as
    /// `replay` decodes it: de-interleaved into the columns.
    PointCloud(&'a crate::msgs::PointCloud2),
}

impl CloudSource<'_> {
    pub fn len(&self) -> usize {
        match self {
            CloudSource::Particles(p) => p.len(),
            CloudSource::PointCloud(pc) => (pc.width as usize) * (pc.height as usize),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A writer over loaned, uninitialised payload bytes that initialises every byte exactly as the
/// layout says; [`Self::finish`] reports whether it covered the whole buffer.
struct Writer<'a> {
    buf: &'a mut [MaybeUninit<u8>],
}

impl Writer<'_> {
    fn bytes(&mut self, at: usize, b: &[u8]) {
        for (d, &s) in self.buf[at..at + b.len()].iter_mut().zip(b) {
            d.write(s);
        }
    }
    fn u32(&mut self, at: usize, v: u32) {
        self.bytes(at, &v.to_le_bytes());
    }
    fn u64(&mut self, at: usize, v: u64) {
        self.bytes(at, &v.to_le_bytes());
    }
    fn f64(&mut self, at: usize, v: f64) {
        self.bytes(at, &v.to_le_bytes());
    }
    fn zeros(&mut self, from: usize, to: usize) {
        for d in &mut self.buf[from..to] {
            d.write(0);
        }
    }
    fn name(&mut self, at: usize, s: &str, width: usize) {
        debug_assert!(s.len() < width);
        self.bytes(at, s.as_bytes());
        self.zeros(at + s.len(), at + width);
    }
    /// The bytes `[at, at + 8n)` as `n` slots of f64.
    fn f64_slots(&mut self, at: usize, n: usize) -> &mut [MaybeUninit<f64>] {
        let region = &mut self.buf[at..at + 8 * n];
        // SAFETY: `MaybeUninit<f64>` has no validity requirement, so any bytes may be viewed
        // as it; the split below only yields a middle part that is properly aligned, and we
        // check that it is the whole region (the services are created 8-byte aligned and
        // every f64 offset is a multiple of 8).
        let (pre, mid, post) = unsafe { region.align_to_mut::<MaybeUninit<f64>>() };
        assert!(
            pre.is_empty() && post.is_empty(),
            "shared-memory payload is not 8-byte aligned (offset {at})"
        );
        mid
    }
}

/// Writes a version-1 cloud into `buf` (exactly [`cloud_layout`]`(n).1` bytes), initialising
/// every byte. `publish_wall_ns` is written last by [`stamp`].
pub fn write_cloud(
    buf: &mut [MaybeUninit<u8>],
    step: u64,
    time: f64,
    spacing: f64,
    src: &CloudSource<'_>,
) {
    let n = src.len();
    let (off, total) = cloud_layout(n);
    assert_eq!(buf.len(), total, "cloud buffer size");
    let mut w = Writer { buf };
    w.bytes(0, &CLOUD_MAGIC);
    w.u32(8, CLOUD_VERSION);
    w.u32(12, COLUMNS.len() as u32);
    w.u64(16, step);
    w.f64(24, time);
    w.u64(32, n as u64);
    w.u64(40, total as u64);
    w.u64(48, 0);
    w.f64(56, spacing);
    for (k, &(name, unit, dtype)) in COLUMNS.iter().enumerate() {
        let d = CLOUD_HEADER_BYTES + k * DESCRIPTOR_BYTES;
        w.name(d, name, 16);
        w.name(d + 16, unit, 8);
        w.u32(d + 24, dtype);
        w.u32(d + 28, element_size(dtype) as u32);
        w.u64(d + 32, off[k] as u64);
    }
    match src {
        CloudSource::Particles(ps) => {
            // one plain loop per column: the compiler vectorises these
            for (d, p) in w.f64_slots(off[0], n).iter_mut().zip(&ps.pos) {
                d.write(p[0]);
            }
            for (d, p) in w.f64_slots(off[1], n).iter_mut().zip(&ps.pos) {
                d.write(p[1]);
            }
            for (d, v) in w.f64_slots(off[2], n).iter_mut().zip(&ps.vel) {
                d.write(v[0]);
            }
            for (d, v) in w.f64_slots(off[3], n).iter_mut().zip(&ps.vel) {
                d.write(v[1]);
            }
            for (d, &p) in w.f64_slots(off[4], n).iter_mut().zip(&ps.p) {
                d.write(p);
            }
            for (d, &k) in w.buf[off[5]..off[5] + n].iter_mut().zip(&ps.kind) {
                d.write(k as u8);
            }
            for (d, &f) in w.buf[off[6]..off[6] + n].iter_mut().zip(&ps.free_surface) {
                d.write(f as u8);
            }
        }
        CloudSource::PointCloud(pc) => {
            use crate::msgs::build::POINT_STEP;
            let step = POINT_STEP as usize;
            // source byte offset of x, z, vx, vz, pressure, kind, free_surface in a point
            let from = [0usize, 16, 24, 32, 40];
            for (k, &f) in from.iter().enumerate() {
                for (d, pt) in w
                    .f64_slots(off[k], n)
                    .iter_mut()
                    .zip(pc.data.chunks_exact(step))
                {
                    d.write(f64::from_le_bytes(pt[f..f + 8].try_into().unwrap()));
                }
            }
            for (k, f) in [(5, 48), (6, 49)] {
                for (d, pt) in w.buf[off[k]..off[k] + n]
                    .iter_mut()
                    .zip(pc.data.chunks_exact(step))
                {
                    d.write(pt[f]);
                }
            }
        }
    }
    w.zeros(off[5] + n, off[6]);
    w.zeros(off[6] + n, total);
}

/// Writes the publish wall-clock time into a finished cloud or sensor payload.
pub fn stamp(buf: &mut [u8], cloud: bool, wall_ns: u64) {
    let at = if cloud { 48 } else { 32 };
    buf[at..at + 8].copy_from_slice(&wall_ns.to_le_bytes());
}

/// Writes a version-1 sensor payload (exactly [`sensors_bytes`]`(names)` bytes).
pub fn write_sensors(
    buf: &mut [MaybeUninit<u8>],
    step: u64,
    time: f64,
    names: &[(String, String)],
    values: &[Option<f64>],
) {
    assert_eq!(names.len(), values.len(), "one value per sensor");
    let block = names_block(names);
    let m = names.len();
    let names_offset = SENSORS_HEADER_BYTES + 8 * m;
    assert_eq!(buf.len(), names_offset + block.len(), "sensor buffer size");
    let mut w = Writer { buf };
    w.bytes(0, &SENSORS_MAGIC);
    w.u32(8, SENSORS_VERSION);
    w.u32(12, m as u32);
    w.u64(16, step);
    w.f64(24, time);
    w.u64(32, 0);
    w.u32(40, names_offset as u32);
    w.u32(44, block.len() as u32);
    for (k, v) in values.iter().enumerate() {
        w.f64(SENSORS_HEADER_BYTES + 8 * k, v.unwrap_or(f64::NAN));
    }
    w.bytes(names_offset, &block);
}

/// Why a payload could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    #[error("payload of {got} bytes is shorter than its {need}-byte header")]
    Short { got: usize, need: usize },
    #[error("payload does not start with {expected:?} (not an isph-r {what} sample)")]
    Magic {
        what: &'static str,
        expected: &'static str,
    },
    #[error("{what} layout version {got}, this reader knows version {known}")]
    Version {
        what: &'static str,
        got: u32,
        known: u32,
    },
    #[error("{0}")]
    Inconsistent(String),
    #[error("column {name:?}: {reason}")]
    Column { name: String, reason: String },
}

fn rd_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}
fn rd_u64(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}
fn rd_f64(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}
fn rd_str(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// The fixed part of a cloud payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudHeader {
    pub step: u64,
    pub time: f64,
    pub particle_count: usize,
    pub publish_wall_ns: u64,
    pub spacing: f64,
}

/// One column descriptor of a cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub unit: String,
    pub dtype: u32,
    pub offset: usize,
}

/// Checks a cloud payload and returns its header and column descriptors.
pub fn read_cloud(b: &[u8]) -> Result<(CloudHeader, Vec<Column>), LayoutError> {
    let short = |need| LayoutError::Short { got: b.len(), need };
    if b.len() < CLOUD_HEADER_BYTES {
        return Err(short(CLOUD_HEADER_BYTES));
    }
    if b[0..8] != CLOUD_MAGIC {
        return Err(LayoutError::Magic {
            what: "particle cloud",
            expected: "ISPHCLD\\0",
        });
    }
    let version = rd_u32(b, 8);
    if version != CLOUD_VERSION {
        return Err(LayoutError::Version {
            what: "particle cloud",
            got: version,
            known: CLOUD_VERSION,
        });
    }
    let ncol = rd_u32(b, 12) as usize;
    let h = CloudHeader {
        step: rd_u64(b, 16),
        time: rd_f64(b, 24),
        particle_count: rd_u64(b, 32) as usize,
        publish_wall_ns: rd_u64(b, 48),
        spacing: rd_f64(b, 56),
    };
    let total = rd_u64(b, 40) as usize;
    if total != b.len() {
        return Err(LayoutError::Inconsistent(format!(
            "header says {total} payload bytes, the sample has {}",
            b.len()
        )));
    }
    let need = CLOUD_HEADER_BYTES + ncol * DESCRIPTOR_BYTES;
    if b.len() < need {
        return Err(short(need));
    }
    let mut cols = Vec::with_capacity(ncol);
    for k in 0..ncol {
        let d = CLOUD_HEADER_BYTES + k * DESCRIPTOR_BYTES;
        let c = Column {
            name: rd_str(&b[d..d + 16]),
            unit: rd_str(&b[d + 16..d + 24]),
            dtype: rd_u32(b, d + 24),
            offset: rd_u64(b, d + 32) as usize,
        };
        let size = rd_u32(b, d + 28) as usize;
        let bad = |reason: String| LayoutError::Column {
            name: c.name.clone(),
            reason,
        };
        if size != element_size(c.dtype) || !matches!(c.dtype, DTYPE_FLOAT64 | DTYPE_UINT8) {
            return Err(bad(format!("dtype {} of {size} bytes", c.dtype)));
        }
        if !c.offset.is_multiple_of(ALIGNMENT) || c.offset + size * h.particle_count > b.len() {
            return Err(bad(format!(
                "offset {} + {} × {size} bytes outside the {}-byte payload or misaligned",
                c.offset,
                h.particle_count,
                b.len()
            )));
        }
        cols.push(c);
    }
    Ok((h, cols))
}

/// The fixed part of a sensor payload.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorsHeader {
    pub step: u64,
    pub time: f64,
    pub publish_wall_ns: u64,
}

/// Checks a sensor payload; its header, `(name, unit)` per sensor and the values (NaN: not
/// sampled this step).
#[allow(clippy::type_complexity)]
pub fn read_sensors(
    b: &[u8],
) -> Result<(SensorsHeader, Vec<(String, String)>, Vec<f64>), LayoutError> {
    if b.len() < SENSORS_HEADER_BYTES {
        return Err(LayoutError::Short {
            got: b.len(),
            need: SENSORS_HEADER_BYTES,
        });
    }
    if b[0..8] != SENSORS_MAGIC {
        return Err(LayoutError::Magic {
            what: "sensor",
            expected: "ISPHSEN\\0",
        });
    }
    let version = rd_u32(b, 8);
    if version != SENSORS_VERSION {
        return Err(LayoutError::Version {
            what: "sensor",
            got: version,
            known: SENSORS_VERSION,
        });
    }
    let m = rd_u32(b, 12) as usize;
    let (no, nb) = (rd_u32(b, 40) as usize, rd_u32(b, 44) as usize);
    if no != SENSORS_HEADER_BYTES + 8 * m || no + nb != b.len() {
        return Err(LayoutError::Inconsistent(format!(
            "sensor payload of {} bytes: {m} sensors, names at {no} ({nb} bytes)",
            b.len()
        )));
    }
    let values = (0..m)
        .map(|k| rd_f64(b, SENSORS_HEADER_BYTES + 8 * k))
        .collect();
    let strings: Vec<String> = b[no..no + nb]
        .split(|&c| c == 0)
        .map(|s| String::from_utf8_lossy(s).into_owned())
        .collect();
    // `a\0b\0` splits into a, b and a trailing empty piece
    if strings.len() != 2 * m + 1 {
        return Err(LayoutError::Inconsistent(format!(
            "names block holds {} strings, expected {} (name and unit per sensor)",
            strings.len().saturating_sub(1),
            2 * m
        )));
    }
    let names = strings
        .chunks_exact(2)
        .map(|c| (c[0].clone(), c[1].clone()))
        .collect();
    Ok((
        SensorsHeader {
            step: rd_u64(b, 16),
            time: rd_f64(b, 24),
            publish_wall_ns: rd_u64(b, 32),
        },
        names,
        values,
    ))
}

/// The f64 column `c` of a checked cloud payload, viewed in place.
pub fn f64_column<'a>(b: &'a [u8], c: &Column, n: usize) -> Result<&'a [f64], LayoutError> {
    if c.dtype != DTYPE_FLOAT64 {
        return Err(LayoutError::Column {
            name: c.name.clone(),
            reason: "is not float64".into(),
        });
    }
    bytemuck::try_cast_slice(&b[c.offset..c.offset + 8 * n]).map_err(|e| LayoutError::Column {
        name: c.name.clone(),
        reason: format!("cannot be viewed as f64 in place: {e} (payload not 8-byte aligned?)"),
    })
}

/// The u8 column `c` of a checked cloud payload.
pub fn u8_column<'a>(b: &'a [u8], c: &Column, n: usize) -> Result<&'a [u8], LayoutError> {
    if c.dtype != DTYPE_UINT8 {
        return Err(LayoutError::Column {
            name: c.name.clone(),
            reason: "is not uint8".into(),
        });
    }
    Ok(&b[c.offset..c.offset + n])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    fn particles(n: usize) -> Particles {
        let mut ps = Particles::default();
        for i in 0..n {
            let kind = [Kind::Fluid, Kind::Wall, Kind::Dummy][i % 3];
            ps.push(kind, [i as f64 * 0.5, -(i as f64)], 1.0, [0.0; 2], i as u32);
            ps.vel[i] = [i as f64 + 0.25, 2.0 * i as f64];
            ps.p[i] = 1000.0 + i as f64 / 3.0;
            ps.free_surface[i] = i % 2 == 1;
        }
        ps
    }

    /// An 8-aligned buffer of `len` uninitialised bytes.
    fn aligned(len: usize) -> Vec<u64> {
        vec![0xA5A5_A5A5_A5A5_A5A5; len.div_ceil(8)]
    }

    fn as_uninit(v: &mut [u64], len: usize) -> &mut [MaybeUninit<u8>] {
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(v);
        // SAFETY: initialised bytes are valid MaybeUninit bytes
        unsafe { &mut *(&mut bytes[..len] as *mut [u8] as *mut [MaybeUninit<u8>]) }
    }

    #[test]
    fn cloud_round_trips_from_particles_and_from_point_cloud() {
        for n in [0, 1, 7, 8, 9, 100] {
            let ps = particles(n);
            let pc = crate::msgs::build::particle_cloud(&ps, 0.5);
            let (off, total) = cloud_layout(n);
            assert!(off.iter().all(|o| o % 8 == 0));
            for src in [CloudSource::Particles(&ps), CloudSource::PointCloud(&pc)] {
                let mut v = aligned(total);
                write_cloud(as_uninit(&mut v, total), 42, 0.5, 0.01, &src);
                let b: &mut [u8] = &mut bytemuck::cast_slice_mut(&mut v)[..total];
                stamp(b, true, 123);
                let (h, cols) = read_cloud(b).unwrap();
                assert_eq!(
                    h,
                    CloudHeader {
                        step: 42,
                        time: 0.5,
                        particle_count: n,
                        publish_wall_ns: 123,
                        spacing: 0.01
                    }
                );
                let names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
                assert_eq!(names, COLUMNS.map(|c| c.0));
                let f = |k: usize| f64_column(b, &cols[k], n).unwrap().to_vec();
                assert_eq!(f(0), ps.pos.iter().map(|p| p[0]).collect::<Vec<_>>());
                assert_eq!(f(1), ps.pos.iter().map(|p| p[1]).collect::<Vec<_>>());
                assert_eq!(f(2), ps.vel.iter().map(|p| p[0]).collect::<Vec<_>>());
                assert_eq!(f(3), ps.vel.iter().map(|p| p[1]).collect::<Vec<_>>());
                assert_eq!(f(4), ps.p);
                let kind: Vec<u8> = ps.kind.iter().map(|&k| k as u8).collect();
                assert_eq!(u8_column(b, &cols[5], n).unwrap(), &kind[..]);
                let fs: Vec<u8> = ps.free_surface.iter().map(|&k| k as u8).collect();
                assert_eq!(u8_column(b, &cols[6], n).unwrap(), &fs[..]);
                // the padding after the flag columns is zero, not left over memory
                assert!(b[off[5] + n..off[6]].iter().all(|&c| c == 0));
                assert!(b[off[6] + n..].iter().all(|&c| c == 0));
            }
        }
    }

    #[test]
    fn bad_cloud_payloads_are_refused() {
        let ps = particles(5);
        let (_, total) = cloud_layout(5);
        let mut v = aligned(total);
        write_cloud(
            as_uninit(&mut v, total),
            1,
            0.0,
            0.01,
            &CloudSource::Particles(&ps),
        );
        let b: Vec<u8> = bytemuck::cast_slice(&v)[..total].to_vec();
        assert!(matches!(
            read_cloud(&b[..10]),
            Err(LayoutError::Short { .. })
        ));
        let mut m = b.clone();
        m[0] = b'X';
        assert!(matches!(read_cloud(&m), Err(LayoutError::Magic { .. })));
        let mut m = b.clone();
        m[8] = 2;
        assert!(matches!(
            read_cloud(&m),
            Err(LayoutError::Version { got: 2, .. })
        ));
        assert!(matches!(
            read_cloud(&b[..total - 8]),
            Err(LayoutError::Inconsistent(_))
        ));
    }

    #[test]
    fn sensors_round_trip() {
        let names = vec![
            ("p1".to_string(), "Pa".to_string()),
            ("gauge é".to_string(), "m".to_string()),
        ];
        let len = sensors_bytes(&names);
        let mut v = aligned(len);
        write_sensors(as_uninit(&mut v, len), 9, 1.25, &names, &[Some(3.5), None]);
        let b: &mut [u8] = &mut bytemuck::cast_slice_mut(&mut v)[..len];
        stamp(b, false, 77);
        let (h, n, vals) = read_sensors(b).unwrap();
        assert_eq!(
            h,
            SensorsHeader {
                step: 9,
                time: 1.25,
                publish_wall_ns: 77
            }
        );
        assert_eq!(n, names);
        assert_eq!(vals[0], 3.5);
        assert!(vals[1].is_nan());
        assert!(read_sensors(&b[..len - 1]).is_err());
    }
}
