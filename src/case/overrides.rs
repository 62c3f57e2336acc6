//! `--set path=value` overrides, applied to the parsed TOML table before it is deserialised.
//!
//! `path` is a dot-separated list of keys; a numeric component indexes an array (of tables), so
//! `sensor.0.every=5` sets `every` of the first `[[sensor]]` (`sensor[0].every=5` is accepted
//! too). `value` is parsed as a TOML value (`0.01`, `"lu"`, `[1.0, 2.0]`, `true`, `nan`); if it
//! is not valid TOML it is taken as a bare string, so `solver.method=lu` works. Missing
//! intermediate tables are created. Indexing a non-array, an index out of range, or descending
//! into a value that is not a table is an error naming the override. Values are not checked
//! here: validation checks them like any value written in the file (non-finite floats included).

use super::Problem;
use toml::{Table, Value};

/// Applies every override in order; returns one problem per override that could not be applied.
pub(super) fn apply(table: &mut Table, overrides: &[String]) -> Vec<Problem> {
    overrides
        .iter()
        .filter_map(|o| apply_one(table, o).err())
        .collect()
}

fn apply_one(table: &mut Table, text: &str) -> Result<(), Problem> {
    let (path_text, value_text) = text.split_once('=').unwrap_or((text, ""));
    let fail = |allowed: String| Problem {
        path: format!("--set {}", path_text.trim()),
        value: value_text.trim().to_owned(),
        allowed,
    };
    let Some((path, value)) = text.split_once('=') else {
        return Err(fail(
            "of the form path=value, e.g. particles.spacing=0.01".into(),
        ));
    };
    let keys = split_path(path.trim());
    if keys.iter().any(|k| k.is_empty()) {
        return Err(fail(format!(
            "a dot-separated path of non-empty keys (got `{}`), e.g. sensor.0.every",
            path.trim()
        )));
    }
    let value = parse_value(value.trim());
    set(table, &keys, value).map_err(fail)
}

/// `a.b[0].c` and `a.b.0.c` both give `["a", "b", "0", "c"]`.
fn split_path(path: &str) -> Vec<String> {
    path.replace('[', ".")
        .replace(']', "")
        .split('.')
        .map(|k| k.trim().to_owned())
        .collect()
}

/// A TOML value if `text` is one, else `text` as a bare string.
fn parse_value(text: &str) -> Value {
    let parsed: Option<Value> = format!("v = {text}")
        .parse::<Table>()
        .ok()
        .filter(|t| t.len() == 1)
        .and_then(|mut t| t.remove("v"));
    parsed.unwrap_or_else(|| Value::String(text.to_owned()))
}

/// Where we are while walking the path: a table or an array, with its dotted name so far.
enum Node<'a> {
    Table(&'a mut Table),
    Array(&'a mut Vec<Value>),
}

fn set(root: &mut Table, keys: &[String], value: Value) -> Result<(), String> {
    let mut node = Node::Table(root);
    let mut walked = String::new();
    for (i, key) in keys.iter().enumerate() {
        let last = i + 1 == keys.len();
        let index = key.parse::<usize>().ok();
        let slot: &mut Value = match (node, index) {
            (Node::Array(items), Some(n)) => {
                let len = items.len();
                match items.get_mut(n) {
                    Some(slot) => slot,
                    None => {
                        return Err(format!(
                            "an index < {len} into `{walked}` (it has {len} element(s); \
                             index {n} is out of range)"
                        ));
                    }
                }
            }
            (Node::Array(_), None) => {
                return Err(format!(
                    "a numeric index into the array `{walked}` (got `{key}`)"
                ));
            }
            (Node::Table(_), Some(n)) if !walked.is_empty() => {
                return Err(format!(
                    "a key of the table `{walked}`: `{walked}` is not an array, so it cannot \
                     be indexed with {n}"
                ));
            }
            (Node::Table(_), Some(n)) => {
                return Err(format!(
                    "a path starting with a key, not an index ({n}): the case is a table"
                ));
            }
            (Node::Table(t), None) => {
                if last {
                    t.insert(key.clone(), value);
                    return Ok(());
                }
                t.entry(key.clone())
                    .or_insert_with(|| Value::Table(Table::new()))
            }
        };
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(key);
        if last {
            *slot = value;
            return Ok(());
        }
        node = match slot {
            Value::Table(t) => Node::Table(t),
            Value::Array(a) => Node::Array(a),
            other => {
                return Err(format!(
                    "a path through tables and arrays: `{walked}` is a {}, not a table",
                    other.type_str()
                ));
            }
        };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        text.parse().unwrap()
    }

    #[test]
    fn values_are_toml_or_bare_strings() {
        assert_eq!(parse_value("0.01"), Value::Float(0.01));
        assert_eq!(parse_value("3"), Value::Integer(3));
        assert_eq!(parse_value("\"lu\""), Value::String("lu".into()));
        assert_eq!(parse_value("lu"), Value::String("lu".into()));
        assert_eq!(parse_value("true"), Value::Boolean(true));
        assert!(matches!(parse_value("nan"), Value::Float(x) if x.is_nan()));
        assert_eq!(
            parse_value("[1.0, 2.0]"),
            Value::Array(vec![Value::Float(1.0), Value::Float(2.0)])
        );
        // Two assignments are not one value: a bare string.
        assert_eq!(parse_value("1\nw = 2"), Value::String("1\nw = 2".into()));
    }

    #[test]
    fn sets_nested_keys_and_array_elements() {
        let mut t = table("[a]\nb = 1\n[[s]]\nn = 1\n[[s]]\nn = 2\n");
        let problems = apply(
            &mut t,
            &[
                "a.b=2".into(),
                "s.1.n=5".into(),
                "s[0].n = 7".into(),
                "new.deep.key=x".into(),
            ],
        );
        assert!(problems.is_empty(), "{problems:?}");
        assert_eq!(t["a"]["b"], Value::Integer(2));
        assert_eq!(t["s"][1]["n"], Value::Integer(5));
        assert_eq!(t["s"][0]["n"], Value::Integer(7));
        assert_eq!(t["new"]["deep"]["key"], Value::String("x".into()));
    }

    #[test]
    fn bad_paths_are_problems_naming_the_override() {
        let mut t = table("[a]\nb = 1\n[[s]]\nn = 1\n");
        let problems = apply(
            &mut t,
            &[
                "s.3.n=1".into(),
                "a.0=1".into(),
                "a.b.c=1".into(),
                "s.n=1".into(),
                "novalue".into(),
                "a..b=1".into(),
            ],
        );
        assert_eq!(problems.len(), 6, "{problems:?}");
        assert_eq!(problems[0].path, "--set s.3.n");
        assert_eq!(problems[0].value, "1");
        assert!(problems[0].allowed.contains("out of range"));
        assert!(problems[1].allowed.contains("not an array"));
        assert!(problems[2].allowed.contains("not a table"));
        assert!(problems[3].allowed.contains("numeric index"));
        assert!(problems[4].allowed.contains("path=value"));
        assert!(problems[5].allowed.contains("non-empty"));
    }
}
