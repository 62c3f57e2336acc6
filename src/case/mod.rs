//! Case files: TOML in, a validated [`Scene`] out.
//!
//! A case goes through four steps: the text is parsed into a `toml::Table`, the `--set`
//! overrides are applied to that table, the table is deserialised into the
//! [`raw`] structs (which mirror the file format, documented there), and validation checks
//! every value, collects all problems and resolves the defaults ([`defaults`]) into a [`Scene`].
//! Any failure, from an unreadable file to a sensor outside the tank, is a [`CaseError`] listing
//! [`Problem`]s.

pub mod raw;
pub mod scene;
pub use scene::*;
mod overrides;
mod validate;

pub use validate::defaults;

use raw::RawCase;
use serde::de::DeserializeOwned;
use std::fmt;
use std::path::Path;
use toml::{Table, Value};

/// One thing wrong with a case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Where: a key path such as `particles.spacing`, `fluid_block[0].x` or `sensor[2].name`,
    /// `--set <override>` for an override, or `(file)` for the case file itself.
    pub path: String,
    /// The value as written (`(missing)` / `(none)` when there is none).
    pub value: String,
    /// What would be allowed, phrased to follow "must be", e.g. "a finite number > 0".
    pub allowed: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {}: must be {}",
            self.path, self.value, self.allowed
        )
    }
}

/// Why a case could not be loaded: every problem found (serde stops at the first type error;
/// range and consistency problems are all collected in one pass).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}", render(.file, .problems))]
pub struct CaseError {
    /// The case file's path, or `<text>` for a case given as text.
    pub file: String,
    pub problems: Vec<Problem>,
}

fn render(file: &str, problems: &[Problem]) -> String {
    let mut out = format!("case {file}: {} problem(s)", problems.len());
    for p in problems {
        out.push_str("\n  ");
        out.push_str(&p.to_string());
    }
    out
}

impl CaseError {
    fn new(problems: Vec<Problem>) -> Self {
        CaseError {
            file: TEXT_FILE.to_owned(),
            problems,
        }
    }

    /// Whether some problem is at exactly `path`.
    pub fn has(&self, path: &str) -> bool {
        self.problems.iter().any(|p| p.path == path)
    }

    /// The first problem at exactly `path`.
    pub fn get(&self, path: &str) -> Option<&Problem> {
        self.problems.iter().find(|p| p.path == path)
    }
}

const TEXT_FILE: &str = "<text>";

/// Reads, overrides and validates the case file at `path`; relative paths inside it (reference
/// data) are resolved against its directory.
pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, CaseError> {
    let with_file = |mut e: CaseError| {
        e.file = path.display().to_string();
        e
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        with_file(CaseError::new(vec![Problem {
            path: "(file)".into(),
            value: path.display().to_string(),
            allowed: format!("a readable case file ({e})"),
        }]))
    })?;
    let base_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    from_str(&text, base_dir, overrides).map_err(with_file)
}

/// Parses, overrides and validates a case given as TOML text; `base_dir` stands for the
/// directory of the case file.
pub fn from_str(text: &str, base_dir: &Path, overrides: &[String]) -> Result<Scene, CaseError> {
    let mut table: Table = text
        .parse()
        .map_err(|e| CaseError::new(vec![syntax_problem(text, &e)]))?;
    let problems = overrides::apply(&mut table, overrides);
    if !problems.is_empty() {
        return Err(CaseError::new(problems));
    }
    let raw: RawCase = table
        .clone()
        .try_into()
        .map_err(|e| CaseError::new(vec![deserialise_problem(&table, &e)]))?;
    validate::validate(raw, base_dir)
}

/// The resolved scene (every default filled in) as TOML text in the case-file format, so it can
/// be printed, stored with results and loaded again. Falls back to pretty JSON of the [`Scene`]
/// if TOML cannot represent it.
pub fn resolved_toml(scene: &Scene) -> String {
    match toml::to_string_pretty(&validate::unresolve(scene)) {
        Ok(text) => text,
        Err(_) => serde_json::to_string_pretty(scene)
            .unwrap_or_else(|e| format!("# could not serialise the scene: {e}\n")),
    }
}

// ---------------------------------------------------------------------------------------------
// Turning toml / serde errors into problems.

/// A TOML syntax error: the key path is guessed from the table headers and the offending line.
fn syntax_problem(text: &str, err: &toml::de::Error) -> Problem {
    let start = err.span().map_or(text.len(), |s| s.start).min(text.len());
    let line_no = text[..start].matches('\n').count();
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let column = text[line_start..start].chars().count();
    let line = text.lines().nth(line_no).unwrap_or("").trim();
    let at = format!("line {}, column {}", line_no + 1, column + 1);
    let (path, value) = match key_at_line(text, line_no) {
        Some((path, value)) => (path, value),
        None if line.is_empty() => (format!("line {}", line_no + 1), "(end of line)".into()),
        None => (format!("line {}", line_no + 1), line.to_owned()),
    };
    Problem {
        path,
        value,
        allowed: format!("valid TOML ({} at {at})", err.message().trim()),
    }
}

/// The dotted key on line `line_no` (0-based), prefixed by the table header above it, and the
/// text of its value; or a table header on that line and the header as written.
fn key_at_line(text: &str, line_no: usize) -> Option<(String, String)> {
    let mut header = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    for (n, line) in text.lines().enumerate().take(line_no + 1) {
        let l = line.trim();
        let name = if let Some(name) = l.strip_prefix("[[").and_then(|s| s.split("]]").next()) {
            let name = name.trim().to_owned();
            let count = counts.entry(name.clone()).or_insert(0);
            *count += 1;
            format!("{name}[{}]", *count - 1)
        } else if let Some(name) = l.strip_prefix('[').and_then(|s| s.split(']').next()) {
            name.trim().to_owned()
        } else {
            continue;
        };
        if n == line_no {
            // an empty header (`[]`, found by fuzzing) names no table: say the line
            let at = if name
                .trim_matches(|c| c == '[' || c == ']' || c == '0')
                .is_empty()
            {
                format!("line {}", n + 1)
            } else {
                name
            };
            return Some((at, l.to_owned()));
        }
        header = name;
    }
    let line = text.lines().nth(line_no)?.trim();
    let (key, value) = line.split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.starts_with('#') {
        return None;
    }
    let path = if header.is_empty() {
        key.to_owned()
    } else {
        format!("{header}.{key}")
    };
    Some((path, value.trim().to_owned()))
}

/// The key path an error from `Table::try_into` names (`in `a.b`` on its last line).
fn error_keys(err: &toml::de::Error) -> Vec<String> {
    err.to_string()
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("in `").and_then(|l| l.strip_suffix('`')))
        .map(|k| k.split('.').map(str::to_owned).collect())
        .unwrap_or_default()
}

/// The first element of `items` that does not deserialise as `T`, and its error.
fn failing_element<T: DeserializeOwned>(items: &[Value]) -> Option<(usize, toml::de::Error)> {
    items
        .iter()
        .enumerate()
        .find_map(|(i, v)| T::deserialize(v.clone()).err().map(|e| (i, e)))
}

/// Where a serde error points: `prefix` (an array element such as `sensor[1]`, or empty) then
/// `keys`, looked up from `base` (the element, or the whole case).
struct At<'a> {
    base: &'a Value,
    prefix: String,
    keys: Vec<String>,
}

impl At<'_> {
    fn path(&self, extra: &[&str]) -> String {
        let mut parts: Vec<&str> = Vec::new();
        if !self.prefix.is_empty() {
            parts.push(&self.prefix);
        }
        parts.extend(self.keys.iter().map(String::as_str));
        parts.extend(extra.iter().copied());
        if parts.is_empty() {
            "(case)".into()
        } else {
            parts.join(".")
        }
    }

    fn lookup(&self, extra: &[&str]) -> Option<&Value> {
        let mut v = self.base;
        for k in self
            .keys
            .iter()
            .map(String::as_str)
            .chain(extra.iter().copied())
        {
            v = v.as_table()?.get(k)?;
        }
        Some(v)
    }

    fn value(&self, extra: &[&str]) -> String {
        self.lookup(extra)
            .map_or_else(|| "(missing)".to_owned(), render_value)
    }
}

/// `expected one of `a`, `b`` / `expected `a`` → "`a`, `b`" / "`a`".
fn expected_list(rest: &str) -> Option<&str> {
    let rest = rest.trim_start_matches(',').trim();
    rest.strip_prefix("expected one of ")
        .or_else(|| rest.strip_prefix("expected "))
}

/// A serde error (unknown field, wrong type, missing field, unknown variant) as a problem.
fn deserialise_problem(table: &Table, err: &toml::de::Error) -> Problem {
    let mut message = err.message().trim().to_owned();
    let root = Value::Table(table.clone());
    let mut at = At {
        base: &root,
        prefix: String::new(),
        keys: error_keys(err),
    };
    // Serde does not name array indices: find the failing [[fluid_block]] / [[sensor]].
    if let Some(first) = at.keys.first()
        && let Some(Value::Array(items)) = table.get(first)
    {
        let found = match first.as_str() {
            "fluid_block" => failing_element::<raw::RawFluidBlock>(items),
            "sensor" => failing_element::<raw::RawSensor>(items),
            _ => None,
        };
        if let Some((i, inner)) = found {
            message = inner.message().trim().to_owned();
            at = At {
                base: &items[i],
                prefix: format!("{first}[{i}]"),
                keys: error_keys(&inner),
            };
        }
    }

    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (field, expected) = rest.split_once('`').unwrap_or((rest, ""));
        let known = expected_list(expected)
            .map_or_else(|| "no key here".to_owned(), |l| format!("one of {l}"));
        return Problem {
            path: at.path(&[field]),
            value: at.value(&[field]),
            allowed: format!("a known key: {known} (unknown field `{field}`)"),
        };
    }
    if let Some(rest) = message.strip_prefix("missing field `") {
        let field = rest.split('`').next().unwrap_or(rest);
        return Problem {
            path: at.path(&[field]),
            value: "(missing)".into(),
            allowed: "present (a required key: missing field)".into(),
        };
    }
    if let Some(rest) = message.strip_prefix("unknown variant `") {
        let (variant, expected) = rest.split_once('`').unwrap_or((rest, ""));
        let one_of = expected_list(expected).unwrap_or(expected);
        // An internally tagged enum reports at its table: the tag is `kind`.
        let tagged = matches!(at.lookup(&[]), Some(Value::Table(_)));
        let extra: &[&str] = if tagged { &["kind"] } else { &[] };
        return Problem {
            path: at.path(extra),
            value: at
                .lookup(extra)
                .map_or_else(|| format!("\"{variant}\""), render_value),
            allowed: format!("one of {one_of}"),
        };
    }
    let (found, expected) = match message.split_once(", expected ") {
        Some((found, expected)) => {
            let found = found
                .strip_prefix("invalid type: ")
                .or_else(|| found.strip_prefix("invalid value: "))
                .unwrap_or(found);
            (found.to_owned(), describe_type(expected))
        }
        None => (String::new(), message.clone()),
    };
    // An internally tagged enum (tank, sensor, effects) loses the key of a wrongly typed value:
    // find the one key of its table holding what serde says it found.
    if !found.is_empty()
        && let Some(Value::Table(t)) = at.lookup(&[])
    {
        let mut hits = Vec::new();
        matching_keys(t, &found, &mut Vec::new(), &mut hits);
        if let [hit] = hits.as_slice() {
            let hit = hit.clone();
            at.keys.extend(hit);
        }
    }
    Problem {
        path: at.path(&[]),
        value: at.value(&[]),
        allowed: if found.is_empty() {
            expected
        } else {
            format!("{expected} (found {found})")
        },
    }
}

/// Serde's type names in words.
fn describe_type(expected: &str) -> String {
    match expected.trim() {
        "f64" | "f32" => "a number".into(),
        "i64" | "i32" | "u64" | "usize" => "an integer".into(),
        "a string" | "a sequence" | "a boolean" => expected.trim().to_owned(),
        other => other.to_owned(),
    }
}

/// A TOML value rendered on one line.
fn render_value(v: &Value) -> String {
    match v {
        Value::Table(t) => {
            let inner: Vec<String> = t
                .iter()
                .map(|(k, v)| format!("{k} = {}", render_value(v)))
                .collect();
            format!("{{ {} }}", inner.join(", "))
        }
        Value::Array(a) => {
            let inner: Vec<String> = a.iter().map(render_value).collect();
            format!("[{}]", inner.join(", "))
        }
        other => other.to_string(),
    }
}

/// Key paths (below `t`) whose value is what serde describes as `found` ("integer `3`",
/// "floating point `1.5`", "string \"a\"", "boolean `true`", "sequence", "map").
fn matching_keys(t: &Table, found: &str, at: &mut Vec<String>, hits: &mut Vec<Vec<String>>) {
    for (k, v) in t {
        at.push(k.clone());
        let hit = match v {
            Value::Float(f) => found
                .strip_prefix("floating point `")
                .and_then(|s| s.strip_suffix('`'))
                .and_then(|s| s.parse::<f64>().ok())
                .is_some_and(|x| x == *f || (x.is_nan() && f.is_nan())),
            Value::Integer(i) => found == format!("integer `{i}`"),
            Value::String(s) => found == format!("string {s:?}"),
            Value::Boolean(b) => found == format!("boolean `{b}`"),
            Value::Array(_) => found == "sequence",
            Value::Table(_) => found == "map",
            Value::Datetime(_) => false,
        };
        if hit {
            hits.push(at.clone());
        }
        if let Value::Table(sub) = v {
            matching_keys(sub, found, at, hits);
        }
        at.pop();
    }
}
