//! Reference data files: CSV with `#` comment lines, a header line, then numbers.

use crate::case::Reference;
use std::path::Path;

/// A reference series in SI units: (t [s], value [SI]).
#[derive(Debug, Clone)]
pub struct RefSeries {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// Reads two columns of a reference CSV and scales them to SI.
pub fn load(r: &Reference) -> Result<RefSeries, String> {
    let (t, v) = read_columns(&r.file, &r.time_column, &r.value_column)?;
    Ok(RefSeries {
        label: r.label.clone(),
        points: t
            .iter()
            .zip(&v)
            .map(|(t, v)| (t * r.time_scale, v * r.value_scale))
            .collect(),
    })
}

/// Reads two named columns of a `#`-commented CSV file.
pub fn read_columns(path: &Path, a: &str, b: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: no header line", path.display()))?
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            format!(
                "{}: no column '{name}' (columns: {})",
                path.display(),
                header.join(", ")
            )
        })
    };
    let (ia, ib) = (col(a)?, col(b)?);
    let (mut va, mut vb) = (Vec::new(), Vec::new());
    for (n, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let num = |i: usize| -> Result<f64, String> {
            f.get(i).and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| {
                format!(
                    "{}: data line {}: not a number in column {}",
                    path.display(),
                    n + 1,
                    i + 1
                )
            })
        };
        va.push(num(ia)?);
        vb.push(num(ib)?);
    }
    Ok((va, vb))
}

/// Linear interpolation of a sampled series at `t`; None outside its range.
pub fn interpolate(series: &[(f64, f64)], t: f64) -> Option<f64> {
    let k = series.partition_point(|p| p.0 < t);
    if k == 0 {
        return (series.first()?.0 == t).then(|| series[0].1);
    }
    if k == series.len() {
        return None;
    }
    let (a, b) = (series[k - 1], series[k]);
    Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
}

/// How a simulated series compares with reference points inside its time range.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Comparison {
    pub points: usize,
    pub max_abs_error: f64,
    pub rms_error: f64,
}

pub fn compare(sim: &[(f64, f64)], reference: &[(f64, f64)]) -> Comparison {
    let errs: Vec<f64> = reference
        .iter()
        .filter_map(|&(t, v)| interpolate(sim, t).map(|s| s - v))
        .collect();
    let n = errs.len();
    Comparison {
        points: n,
        max_abs_error: errs.iter().map(|e| e.abs()).fold(0.0, f64::max),
        rms_error: if n > 0 {
            (errs.iter().map(|e| e * e).sum::<f64>() / n as f64).sqrt()
        } else {
            0.0
        },
    }
}
