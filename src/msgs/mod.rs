//! ROS 2 messages: Rust mirrors of `msgs/*.msg` (package `isph_msgs`) and of the standard
//! types they use, their `ros2msg` schema text, and CDR encoding.
//!
//! * Each message struct is declared once with [`ros_message!`], which also derives its field
//!   list ([`RosMessage::fields`]) from the Rust field types, so `tests/msgs.rs` can compare the
//!   layout with the `.msg` files and the two cannot drift. The `.msg` text itself is built in
//!   with `include_str!`, so the schema stored in a recording is the file in `msgs/`.
//! * Serde field order is the `.msg` order, so the same structs serialise to the ROS 2 wire
//!   format through `cdr-encoding` (what RustDDS, and so ros2-client, uses): OMG CDR
//!   (XCDR1, *Common Object Request Broker Architecture* 3.x, ch. 9 "CDR Transfer Syntax"),
//!   little-endian, behind the 4-byte encapsulation header `00 01 00 00`.
//! * The standard types (`std_msgs/Header`, `builtin_interfaces/Time`, `geometry_msgs/Point`,
//!   `sensor_msgs/PointField`, `sensor_msgs/PointCloud2`, `rosgraph_msgs/Clock`) are copies of
//!   the ROS 2 definitions, kept in `msgs/std/<package>/<Type>.msg`.
//! * Schema text (`ros2msg` encoding of the rosbag2 MCAP profile,
//!   <https://mcap.dev/spec/registry#ros2msg>): the top type's `.msg` text, then each dependency
//!   once, after a line of 80 `=` and `MSG: pkg/Type`.
//!
//! The coordinate frame (`tank`) follows REP-103: the tank's 2D plane is x (along the tank,
//! away from the wave maker) and z (up); y = 0. See `msgs/README.md`.

pub mod build;

pub use build::FRAME_ID;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The ROS type name of a Rust type as a `.msg` file writes it: `float64`, `uint8[]`,
/// `std_msgs/Header`.
pub trait RosType {
    fn ros_type() -> String;
}

macro_rules! primitive {
    ($($t:ty => $n:literal),* $(,)?) => {
        $(impl RosType for $t { fn ros_type() -> String { $n.into() } })*
    };
}
primitive!(bool => "bool", u8 => "uint8", i8 => "int8", u16 => "uint16", i16 => "int16",
    u32 => "uint32", i32 => "int32", u64 => "uint64", i64 => "int64", f32 => "float32",
    f64 => "float64", String => "string");

impl<T: RosType> RosType for Vec<T> {
    fn ros_type() -> String {
        format!("{}[]", T::ros_type())
    }
}

/// A message type: its full name, its `.msg` text and its fields.
pub trait RosMessage: RosType + Serialize + DeserializeOwned {
    /// `pkg/msg/Type`, the name in MCAP schemas and DDS type names.
    const NAME: &'static str;
    /// The `.msg` file's text.
    const DEFINITION: &'static str;
    /// `(ROS type, field name)` in declaration (= serialisation) order, from the Rust types.
    fn fields() -> Vec<(String, &'static str)>;
}

/// Declares a message struct together with its [`RosMessage`] description.
macro_rules! ros_message {
    (
        $(#[$m:meta])*
        $name:ident = $pkg:literal / $file:literal {
            $( $(#[$fm:meta])* $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$m])*
        #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
        pub struct $name {
            $( $(#[$fm])* pub $field: $ty, )*
        }
        impl RosType for $name {
            fn ros_type() -> String {
                concat!($pkg, "/", stringify!($name)).into()
            }
        }
        impl RosMessage for $name {
            const NAME: &'static str = concat!($pkg, "/msg/", stringify!($name));
            const DEFINITION: &'static str = include_str!(concat!("../../msgs/", $file));
            fn fields() -> Vec<(String, &'static str)> {
                vec![$( (<$ty as RosType>::ros_type(), stringify!($field)) ),*]
            }
        }
    };
}

ros_message! {
    /// `builtin_interfaces/Time`: seconds and nanoseconds (here: of simulated time since t = 0).
    Time = "builtin_interfaces" / "std/builtin_interfaces/Time.msg" { sec: i32, nanosec: u32 }
}
ros_message! {
    /// `std_msgs/Header`.
    Header = "std_msgs" / "std/std_msgs/Header.msg" { stamp: Time, frame_id: String }
}
ros_message! {
    /// `geometry_msgs/Point`, m.
    Point = "geometry_msgs" / "std/geometry_msgs/Point.msg" { x: f64, y: f64, z: f64 }
}
ros_message! {
    /// `sensor_msgs/PointField`: one field of a point in a [`PointCloud2`].
    PointField = "sensor_msgs" / "std/sensor_msgs/PointField.msg" {
        name: String, offset: u32, datatype: u8, count: u32,
    }
}
ros_message! {
    /// `sensor_msgs/PointCloud2`.
    PointCloud2 = "sensor_msgs" / "std/sensor_msgs/PointCloud2.msg" {
        header: Header,
        height: u32,
        width: u32,
        fields: Vec<PointField>,
        is_bigendian: bool,
        point_step: u32,
        row_step: u32,
        #[serde(with = "serde_bytes")]
        data: Vec<u8>,
        is_dense: bool,
    }
}
ros_message! {
    /// `rosgraph_msgs/Clock`.
    Clock = "rosgraph_msgs" / "std/rosgraph_msgs/Clock.msg" { clock: Time }
}
ros_message! {
    /// `isph_msgs/PistonCommand`: a paddle motion, m, m/s, m/s² (acceleration optional: a
    /// bounded sequence of at most one).
    PistonCommand = "isph_msgs" / "PistonCommand.msg" {
        stamp: Time, position: f64, velocity: f64, acceleration: Vec<f64>,
    }
}
ros_message! {
    /// `isph_msgs/PressureSensor`: one pressure reading, Pa.
    PressureSensor = "isph_msgs" / "PressureSensor.msg" {
        name: String, position: Point, pressure: f64,
    }
}
ros_message! {
    /// `isph_msgs/PressureSensorArray`.
    PressureSensorArray = "isph_msgs" / "PressureSensorArray.msg" {
        header: Header, sensors: Vec<PressureSensor>,
    }
}
ros_message! {
    /// `isph_msgs/WaveGauge`: one length reading, m.
    WaveGauge = "isph_msgs" / "WaveGauge.msg" {
        name: String, kind: String, position: Point, value: f64,
    }
}
ros_message! {
    /// `isph_msgs/WaveGaugeArray`.
    WaveGaugeArray = "isph_msgs" / "WaveGaugeArray.msg" {
        header: Header, gauges: Vec<WaveGauge>,
    }
}
ros_message! {
    /// `isph_msgs/SolverStatus`: what one step did.
    SolverStatus = "isph_msgs" / "SolverStatus.msg" {
        stamp: Time,
        step: u64,
        time: f64,
        dt: f64,
        solver_iterations: u32,
        residual: f64,
        particle_count: u32,
        wall_time: f64,
        rejected_inputs: u64,
    }
}

impl PointField {
    pub const INT8: u8 = 1;
    pub const UINT8: u8 = 2;
    pub const INT16: u8 = 3;
    pub const UINT16: u8 = 4;
    pub const INT32: u8 = 5;
    pub const UINT32: u8 = 6;
    pub const FLOAT32: u8 = 7;
    pub const FLOAT64: u8 = 8;
}

impl Time {
    /// From seconds (simulated time is ≥ 0); rounded to the nearest nanosecond.
    pub fn from_secs(t: f64) -> Self {
        let ns = Self::nanos_of(t);
        Self {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
    /// Nanoseconds of a time in seconds, clamped at 0 (the MCAP log time of a message).
    pub fn nanos_of(t: f64) -> u64 {
        (t.max(0.0) * 1e9).round() as u64
    }
    pub fn as_secs(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
    pub fn as_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}

/// A message type this crate mirrors: its `pkg/Type`, `.msg` text and Rust field layout.
#[derive(Debug, Clone)]
pub struct TypeInfo {
    pub ros_type: String,
    pub definition: &'static str,
    pub fields: Vec<(String, &'static str)>,
}

/// Every message type this crate mirrors (`isph_msgs` and the standard types they use).
pub fn types() -> Vec<TypeInfo> {
    fn d<T: RosMessage>() -> TypeInfo {
        TypeInfo {
            ros_type: T::ros_type(),
            definition: T::DEFINITION,
            fields: T::fields(),
        }
    }
    vec![
        d::<Time>(),
        d::<Header>(),
        d::<Point>(),
        d::<PointField>(),
        d::<PointCloud2>(),
        d::<Clock>(),
        d::<PistonCommand>(),
        d::<PressureSensor>(),
        d::<PressureSensorArray>(),
        d::<WaveGauge>(),
        d::<WaveGaugeArray>(),
        d::<SolverStatus>(),
    ]
}

/// A field line of a `.msg` file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MsgField {
    /// The type, with a package-less message type resolved to `pkg/Type`, and the array
    /// suffix kept (`uint8[]`, `float64[<=1]`).
    pub ty: String,
    pub name: String,
}

impl MsgField {
    /// The element type without an array suffix.
    pub fn base(&self) -> &str {
        self.ty.split('[').next().unwrap_or(&self.ty)
    }
    /// The type as its Rust mirror sees it: a bounded sequence `T[<=N]` is a sequence `T[]`
    /// (the same on the CDR wire).
    pub fn wire_type(&self) -> String {
        match self.ty.find("[<=") {
            Some(i) => format!("{}[]", &self.ty[..i]),
            None => self.ty.clone(),
        }
    }
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "wstring",
];

/// Parses the fields of a `.msg` text of package `pkg`: comments, blank lines and constants
/// (`uint8 FLOAT32 = 7`) are skipped, a default value after the name is ignored; a message type without a package is resolved to `pkg`.
pub fn parse_fields(text: &str, pkg: &str) -> Vec<MsgField> {
    text.lines()
        .filter_map(|line| {
            let line = line.split('#').next().unwrap_or("").trim();
            let mut parts = line.split_whitespace();
            let ty = parts.next()?;
            let name = parts.next()?;
            if line[ty.len()..].contains('=') {
                return None; // a constant: `uint8 FLOAT64 = 8`
            }
            let base = ty.split('[').next().unwrap_or(ty);
            let ty = if PRIMITIVES.contains(&base) || base.contains('/') {
                ty.to_string()
            } else {
                format!("{pkg}/{ty}")
            };
            Some(MsgField {
                ty,
                name: name.to_string(),
            })
        })
        .collect()
}

/// The `ros2msg` schema text of `T`: its `.msg` text, then every message type it uses, each
/// once, in depth-first order.
pub fn schema_text<T: RosMessage>() -> String {
    fn visit(ty: &str, defs: &[TypeInfo], seen: &mut Vec<String>, out: &mut String) {
        let text = defs
            .iter()
            .find(|d| d.ros_type == ty)
            .map(|d| d.definition)
            .unwrap_or_else(|| panic!("no .msg text for {ty} (add it to msgs::types)"));
        if !seen.is_empty() {
            if !out.ends_with('\n') {
                out.push('\n');
            }
            out.push_str(&"=".repeat(80));
            out.push_str("\nMSG: ");
            out.push_str(ty);
            out.push('\n');
        }
        out.push_str(text);
        seen.push(ty.to_string());
        let pkg = ty.split('/').next().unwrap_or("");
        for f in parse_fields(text, pkg) {
            let base = f.base();
            if !PRIMITIVES.contains(&base) && !seen.iter().any(|s| s == base) {
                visit(base, defs, seen, out);
            }
        }
    }
    let mut out = String::new();
    visit(&T::ros_type(), &types(), &mut Vec::new(), &mut out);
    out
}

/// The CDR encapsulation header: CDR, little-endian, no options (OMG DDS-XTypes 1.3, 7.6.3.1.2).
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Serialises `m` as ROS 2 sends it: the encapsulation header, then little-endian CDR.
pub fn to_cdr<T: Serialize>(m: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(m)?;
    let mut v = Vec::with_capacity(4 + body.len());
    v.extend_from_slice(&CDR_LE);
    v.extend_from_slice(&body);
    Ok(v)
}

/// Why bytes could not be decoded as a message.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("message of {len} bytes is shorter than the 4-byte CDR encapsulation header")]
    Short { len: usize },
    #[error(
        "unsupported CDR encapsulation {0:02x?}: expected 00 01 (CDR little-endian) or 00 00 (CDR big-endian)"
    )]
    Encapsulation([u8; 2]),
    #[error("CDR: {0}")]
    Cdr(#[from] cdr_encoding::Error),
}

/// Decodes a CDR message with its encapsulation header (either byte order).
pub fn from_cdr<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    if bytes.len() < 4 {
        return Err(DecodeError::Short { len: bytes.len() });
    }
    let body = &bytes[4..];
    Ok(match [bytes[0], bytes[1]] {
        [0, 1] => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body)?.0,
        [0, 0] => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body)?.0,
        e => return Err(DecodeError::Encapsulation(e)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_lists_each_dependency_once_after_the_top_type() {
        let s = schema_text::<PointCloud2>();
        assert!(s.starts_with(PointCloud2::DEFINITION));
        for dep in [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "sensor_msgs/PointField",
        ] {
            assert_eq!(
                s.matches(&format!("\nMSG: {dep}\n")).count(),
                1,
                "{dep}: {s}"
            );
        }
        assert_eq!(s.matches(&"=".repeat(80)).count(), 3);
    }

    #[test]
    fn cdr_round_trip_and_layout() {
        let m = PistonCommand {
            stamp: Time::from_secs(1.25),
            position: 0.5,
            velocity: -0.25,
            acceleration: vec![2.0],
        };
        let b = to_cdr(&m).unwrap();
        assert_eq!(&b[..4], &CDR_LE);
        // Time (8) + pad to 8 → position at body offset 8, velocity 16, count at 24, pad, 32
        assert_eq!(b.len(), 4 + 8 + 8 + 8 + 4 + 4 + 8);
        assert_eq!(from_cdr::<PistonCommand>(&b).unwrap(), m);
        assert!(matches!(
            from_cdr::<PistonCommand>(&[0, 7, 0, 0, 1]),
            Err(DecodeError::Encapsulation(_))
        ));
        assert!(from_cdr::<PistonCommand>(&b[..10]).is_err());
    }

    #[test]
    fn time_carries_nanoseconds() {
        let t = Time::from_secs(2.999_999_999_9);
        assert_eq!((t.sec, t.nanosec), (3, 0));
        let t = Time::from_secs(0.123_456_789);
        assert_eq!((t.sec, t.nanosec), (0, 123_456_789));
    }
}
