//! The Rust message types mirror `msgs/` exactly: every `.msg` file (the package's own and the
//! copies of the standard types in `msgs/std/<package>/`) has a Rust type with the same fields,
//! in the same order, of matching types, and the schema text a recording carries is the file.
//! Adding, removing, renaming, retyping or reordering a field on one side only fails here.

use isph_r::msgs::{self, MsgField, parse_fields};
use std::path::{Path, PathBuf};

/// `(package, Type, path)` of every `.msg` file under `msgs/`.
fn msg_files() -> Vec<(String, String, PathBuf)> {
    let mut out = Vec::new();
    let mut add = |pkg: &str, dir: &Path| {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().and_then(|e| e.to_str()) == Some("msg") {
                let ty = p.file_stem().unwrap().to_str().unwrap().to_string();
                out.push((pkg.to_string(), ty, p));
            }
        }
    };
    add("isph_msgs", Path::new("msgs"));
    for e in std::fs::read_dir("msgs/std").unwrap() {
        let d = e.unwrap().path();
        add(d.file_name().unwrap().to_str().unwrap(), &d);
    }
    out
}

#[test]
fn every_msg_file_has_a_rust_mirror_with_the_same_layout() {
    let files = msg_files();
    let types = msgs::types();
    assert!(files.len() >= 12, "{files:?}");
    for (pkg, ty, path) in &files {
        let name = format!("{pkg}/{ty}");
        let t = types
            .iter()
            .find(|t| t.ros_type == name)
            .unwrap_or_else(|| panic!("{}: no Rust mirror {name} in src/msgs", path.display()));
        let text = std::fs::read_to_string(path).unwrap();
        let in_file: Vec<(String, String)> = parse_fields(&text, pkg)
            .iter()
            .map(|f| (f.wire_type(), f.name.clone()))
            .collect();
        let in_rust: Vec<(String, String)> = t
            .fields
            .iter()
            .map(|(ty, n)| (ty.clone(), n.to_string()))
            .collect();
        assert!(!in_file.is_empty(), "{}: no fields parsed", path.display());
        assert_eq!(
            in_rust,
            in_file,
            "{}: the Rust type's fields differ from the file's",
            path.display()
        );
        assert_eq!(
            t.definition,
            text,
            "{}: the schema text built in is not this file",
            path.display()
        );
    }
    for t in &types {
        assert!(
            files
                .iter()
                .any(|(p, n, _)| format!("{p}/{n}") == t.ros_type),
            "{} has no .msg file under msgs/",
            t.ros_type
        );
    }
}

#[test]
fn the_msg_parser_reads_constants_comments_arrays_and_local_types() {
    let text = "# comment\nuint8 FLOAT64 = 8\n  float64[<=1] a   # optional\nuint8[] data\nstring s=\"x\"\nWaveGauge[] gauges\nstd_msgs/Header header\n\nint32[3] fixed\n";
    let f = parse_fields(text, "isph_msgs");
    let got: Vec<(&str, &str)> = f.iter().map(|f| (f.ty.as_str(), f.name.as_str())).collect();
    assert_eq!(
        got,
        [
            ("float64[<=1]", "a"),
            ("uint8[]", "data"),
            ("isph_msgs/WaveGauge[]", "gauges"),
            ("std_msgs/Header", "header"),
            ("int32[3]", "fixed"),
        ]
    );
    assert_eq!(f[0].wire_type(), "float64[]");
    assert_eq!(f[2].base(), "isph_msgs/WaveGauge");
    let m = MsgField {
        ty: "uint8[]".into(),
        name: "d".into(),
    };
    assert_eq!(m.wire_type(), "uint8[]");
}

#[test]
fn each_topic_schema_holds_its_type_then_every_dependency_once() {
    use isph_r::msgs::{RosMessage, schema_text};
    let s = schema_text::<msgs::PressureSensorArray>();
    assert!(s.starts_with(msgs::PressureSensorArray::DEFINITION));
    let sep = "=".repeat(80);
    let deps: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(
        deps,
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "isph_msgs/PressureSensor",
            "geometry_msgs/Point"
        ]
    );
    assert_eq!(s.lines().filter(|l| *l == sep).count(), deps.len());
}
