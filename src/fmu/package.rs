//! Packaging: the `.fmu` archive of a case (FMI 2.0.4 §2.3 / FMI 3.0 §2.5):
//!
//! * `modelDescription.xml`, generated from the variable table ([`super::description`]);
//! * `binaries/linux64/isph_r.so` (FMI 2) or `binaries/x86_64-linux/isph_r.so` (FMI 3): this
//!   crate's cdylib, which exports both the `fmi2*` and the `fmi3*` functions;
//! * `resources/case.toml`: the resolved case (every default written out), so the FMU does
//!   not depend on the case file it was made from. Sensor reference data are dropped (the FMU
//!   does not compare against them); a time-series piston file is copied next to it, although
//!   the piston then follows the FMU's inputs, because the case must validate as written.

use super::description::{self, FmiVersion, MODEL_IDENTIFIER};
use crate::case::{self, Scene};
use std::path::Path;
use toml::{Table, Value};

/// A file under `resources/`: its name and contents.
type Resource = (String, Vec<u8>);

/// The packaged case text (and an extra resource file, for a time-series wave maker).
fn packaged_case(scene: &Scene) -> Result<(String, Option<Resource>), String> {
    let mut table: Table = case::resolved_toml(scene)
        .parse()
        .map_err(|e| format!("the resolved case does not parse back as TOML: {e}"))?;
    if let Some(Value::Array(sensors)) = table.get_mut("sensor") {
        for s in sensors.iter_mut().filter_map(Value::as_table_mut) {
            s.remove("reference");
        }
    }
    let mut extra = None;
    if let Some(Value::Table(w)) = table.get_mut("wave_maker")
        && w.get("kind").and_then(Value::as_str) == Some("time_series")
        && let Some(case::PistonMotionSpec::TimeSeries { file, .. }) =
            scene.wave_maker.as_ref().map(|w| &w.motion)
    {
        let path = [file.clone(), scene.base_dir.join(file)]
            .into_iter()
            .find(|p| p.is_file())
            .ok_or_else(|| format!("the piston time series {} cannot be read", file.display()))?;
        let bytes = std::fs::read(&path)
            .map_err(|e| format!("reading the piston time series {}: {e}", path.display()))?;
        let name = "piston_time_series.csv".to_owned();
        w.insert("file".into(), Value::String(name.clone()));
        extra = Some((name, bytes));
    }
    let text = toml::to_string_pretty(&table)
        .map_err(|e| format!("the packaged case cannot be written as TOML: {e}"))?;
    Ok((text, extra))
}

/// The platform directory of the binary inside the FMU.
fn platform_dir(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::V2 => "linux64",
        FmiVersion::V3 => "x86_64-linux",
    }
}

/// Writes the FMU of `scene` to `out`, with `library` (this crate's cdylib) as its binary.
/// Returns the GUID.
pub fn write_fmu(
    scene: &Scene,
    version: FmiVersion,
    library: &Path,
    out: &Path,
) -> Result<String, String> {
    if !cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        return Err(
            "FMUs are built for x86-64 Linux only (the library this tool finds is \
            for its own platform)"
                .into(),
        );
    }
    if scene.wave_maker.is_none() {
        return Err(format!(
            "case '{}' has no wave maker: the FMU's inputs drive a piston, so the case needs a \
             [wave_maker] table",
            scene.name
        ));
    }
    let (text, extra) = packaged_case(scene)?;
    // the packaged case must load as the FMU will load it
    let check_dir = std::env::temp_dir().join(format!("isph-r-fmu-check-{}", std::process::id()));
    std::fs::create_dir_all(&check_dir).map_err(|e| format!("{}: {e}", check_dir.display()))?;
    if let Some((name, bytes)) = &extra {
        std::fs::write(check_dir.join(name), bytes)
            .map_err(|e| format!("{}: {e}", check_dir.display()))?;
    }
    let checked = case::from_str(&text, &check_dir, &[]);
    let _ = std::fs::remove_dir_all(&check_dir);
    let checked = checked.map_err(|e| format!("the packaged case does not validate: {e}"))?;
    let guid = description::guid(version, &text);
    let xml = description::model_description(version, &checked, &guid);
    let lib = std::fs::read(library).map_err(|e| {
        format!(
            "cannot read the FMU library {}: {e} (it is built with the crate: cargo build --release)",
            library.display()
        )
    })?;
    let mut entries = vec![
        ("modelDescription.xml".to_owned(), xml.into_bytes()),
        (
            format!("binaries/{}/{MODEL_IDENTIFIER}.so", platform_dir(version)),
            lib,
        ),
        ("resources/case.toml".to_owned(), text.into_bytes()),
    ];
    if let Some((name, bytes)) = extra {
        entries.push((format!("resources/{name}"), bytes));
    }
    let mut file = std::io::BufWriter::new(
        std::fs::File::create(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?,
    );
    super::zip::write(&mut file, &entries)
        .and_then(|()| std::io::Write::flush(&mut file))
        .map_err(|e| format!("writing {}: {e}", out.display()))?;
    Ok(guid)
}
