//! Fuzzing the case parser (issue 9, item 4) with proptest: `case::from_str` on arbitrary
//! text, on TOML-shaped text, on structured mutations of every shipped case (keys deleted,
//! values replaced by NaN, ±inf, huge, negative, strings, arrays, tables) and with arbitrary
//! `--set` overrides. Nothing may panic; every refusal is an `Err` whose problems each name a
//! path and what is allowed; a case that loads loads again from its resolved TOML.
//!
//! The seeds are the files of `cases/`, `tests/cases/` and `tests/fuzz_corpus/case/`, each
//! also checked as it is. The number of generated inputs per property is proptest's
//! `PROPTEST_CASES` (default here 64, a few seconds), drawn from a fixed seed so that every run
//! tries the same inputs (`tests/common/fuzz.rs`); a longer campaign with new inputs:
//! `PROPTEST_RNG_SEED=$(date +%s) PROPTEST_CASES=20000 cargo test --release --test fuzz_case`. A failure is shrunk and saved
//! to `tests/fuzz_case.proptest-regressions` (keep it in git: it is replayed first).

#[path = "common/fuzz.rs"]
mod fuzz;

use isph_r::case::{self, CaseError};
use proptest::prelude::*;
use proptest::sample::Index;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// (file, its directory, its text) of every seed case.
fn seeds() -> Vec<(PathBuf, PathBuf, String)> {
    let mut v = Vec::new();
    for dir in ["cases", "tests/cases", "tests/fuzz_corpus/case"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            v.push((f, PathBuf::from(dir), text));
        }
    }
    assert!(v.len() >= 10, "the seed corpus is missing");
    v
}

/// The properties every outcome must have.
fn check(result: Result<case::Scene, CaseError>, what: &str) {
    match result {
        Err(e) => {
            assert!(!e.problems.is_empty(), "{what}: an error without problems");
            for p in &e.problems {
                assert!(
                    !p.path.is_empty() && !p.allowed.is_empty(),
                    "{what}: a problem without a path or what is allowed: {p:?}"
                );
            }
            let _ = e.to_string();
        }
        Ok(scene) => {
            // the resolved case's data paths are already joined to the case's directory
            let again = case::resolved_toml(&scene);
            if let Err(e) = case::from_str(&again, Path::new("."), &[]) {
                panic!(
                    "{what}: a case that loads does not load from its resolved TOML:\n{e}\n{again}"
                );
            }
        }
    }
}

/// Key paths of every value in `t` (array elements by index), tables included.
fn paths(v: &Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Table(t) => {
            for (k, v) in t {
                at.push(k.clone());
                out.push(at.clone());
                paths(v, at, out);
                at.pop();
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                at.push(i.to_string());
                out.push(at.clone());
                paths(v, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

/// The value at `path`, for replacing or deleting.
fn edit(root: &mut Value, path: &[String], new: Option<Value>) {
    let (last, parents) = path.split_last().unwrap();
    let mut v = root;
    for k in parents {
        v = match v {
            Value::Table(t) => t.get_mut(k).unwrap(),
            Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
            _ => unreachable!(),
        };
    }
    match (v, new) {
        (Value::Table(t), Some(n)) => {
            t.insert(last.clone(), n);
        }
        (Value::Table(t), None) => {
            t.remove(last);
        }
        (Value::Array(a), Some(n)) => a[last.parse::<usize>().unwrap()] = n,
        (Value::Array(a), None) => {
            a.remove(last.parse::<usize>().unwrap());
        }
        _ => unreachable!(),
    }
}

/// Values a case might be handed: the awkward floats, integers at the ends of their range,
/// strings, booleans, arrays and tables.
fn any_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e308),
            Just(-1e308),
            Just(1e-308),
            Just(0.0),
            Just(-0.0),
            Just(-1.0),
            Just(0.5),
            any::<f64>(),
            -10.0..10.0f64,
        ]
        .prop_map(Value::Float),
        prop_oneof![
            Just(i64::MAX),
            Just(i64::MIN),
            Just(0),
            Just(-1),
            Just(1),
            Just(1 << 40),
            any::<i64>(),
            -5..100i64
        ]
        .prop_map(Value::Integer),
        "[a-z_0-9 ./é\\-]{0,16}".prop_map(Value::String),
        any::<bool>().prop_map(Value::Boolean),
    ];
    leaf.prop_recursive(2, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,8}", inner, 0..3)
                .prop_map(|m| Value::Table(m.into_iter().collect())),
        ]
    })
}

/// One mutation: delete the key at a path, or put a value there.
#[derive(Debug, Clone)]
enum Mutation {
    Delete(Index),
    Replace(Index, Value),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<Index>().prop_map(Mutation::Delete),
        (any::<Index>(), any_value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
    ]
}

/// Arbitrary `--set` overrides: paths from the keys the cases use, indices and junk.
fn override_text() -> impl Strategy<Value = String> {
    let key = prop_oneof![
        prop::sample::select(vec![
            "time",
            "end",
            "cfl",
            "dt_max",
            "dt_min",
            "particles",
            "spacing",
            "h_over_dx",
            "kernel",
            "tank",
            "kind",
            "length",
            "height",
            "angle",
            "fluid_block",
            "x",
            "y",
            "sensor",
            "every",
            "name",
            "reference",
            "file",
            "wave_maker",
            "effects",
            "shifting",
            "pressure",
            "solver",
            "method",
            "output",
            "snapshots",
            "0",
            "1",
            "7",
            "",
        ])
        .prop_map(str::to_owned),
        "[a-z_\\[\\]0-9]{0,6}",
    ];
    let value = prop_oneof![
        prop::sample::select(vec![
            "nan",
            "inf",
            "-inf",
            "+inf",
            "1e308",
            "-1e308",
            "0",
            "-1",
            "1e-300",
            "[]",
            "[nan, 1.0]",
            "[0.0, inf]",
            "\"lu\"",
            "lu",
            "true",
            "{}",
            "{ kind = \"box\" }",
            "9223372036854775807",
            "-9223372036854775808",
            "\"\"",
            "[[1]]",
            "=",
            "",
        ])
        .prop_map(str::to_owned),
        "\\PC{0,12}",
    ];
    (prop::collection::vec(key, 1..5), value, any::<bool>()).prop_map(|(keys, value, eq)| {
        if eq {
            format!("{}={value}", keys.join("."))
        } else {
            keys.join(".")
        }
    })
}

#[test]
fn every_seed_case_gives_a_scene_or_problems() {
    for (file, dir, text) in seeds() {
        check(
            case::from_str(&text, &dir, &[]),
            &file.display().to_string(),
        );
    }
}

proptest! {
    #![proptest_config(fuzz::config(64, 1))]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        check(case::from_str(&text, Path::new("."), &[]), &text);
    }

    #[test]
    fn toml_shaped_text_never_panics(
        lines in prop::collection::vec(
            prop_oneof![
                "\\[{1,2}[a-z_.]{0,14}\\]{1,2}",
                "[a-z_]{1,12} = [-+0-9.eE]{1,8}",
                "[a-z_]{1,12} = (nan|inf|-inf|true|\"[a-z]{0,6}\"|\\[[-0-9., ]{0,12}\\]|\\{ kind = \"[a-z_]{0,10}\" \\})",
                "[a-z_]{1,12}\\.[a-z_]{1,12} = [0-9.]{1,5}",
            ],
            0..24,
        )
    ) {
        let text = lines.join("\n");
        check(case::from_str(&text, Path::new("."), &[]), &text);
    }

    #[test]
    fn mutated_cases_never_panic(
        seed in any::<Index>(),
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let seeds = seeds();
        let (file, dir, text) = &seeds[seed.index(seeds.len())];
        // seeds that are not TOML at all are fuzzed as text above
        let Ok(table) = text.parse::<Table>() else { return Ok(()) };
        let mut root = Value::Table(table);
        let mut done = Vec::new();
        for m in &mutations {
            let mut all = Vec::new();
            paths(&root, &mut Vec::new(), &mut all);
            if all.is_empty() {
                break;
            }
            match m {
                Mutation::Delete(i) => {
                    let p = &all[i.index(all.len())];
                    done.push(format!("delete {}", p.join(".")));
                    edit(&mut root, p, None);
                }
                Mutation::Replace(i, v) => {
                    let p = &all[i.index(all.len())];
                    done.push(format!("{} = {v}", p.join(".")));
                    edit(&mut root, p, Some(v.clone()));
                }
            }
        }
        let what = format!("{} with {done:?}", file.display());
        // through the text, as a file would hold it
        if let Ok(mutated) = toml::to_string(&root) {
            check(case::from_str(&mutated, dir, &[]), &what);
        }
    }

    #[test]
    fn arbitrary_overrides_never_panic(
        seed in any::<Index>(),
        overrides in prop::collection::vec(override_text(), 1..4),
    ) {
        let seeds = seeds();
        let (file, dir, text) = &seeds[seed.index(seeds.len())];
        let what = format!("{} with --set {overrides:?}", file.display());
        let result = case::from_str(text, dir, &overrides);
        // a non-finite number put anywhere by an override is never accepted
        if overrides.iter().any(|o| {
            o.split_once('=').is_some_and(|(_, v)| matches!(v.trim(), "nan" | "inf" | "+inf" | "-inf"))
        }) && let Ok(scene) = &result {
            let text = format!("{scene:?}");
            let bad = text
                .split(|c: char| !c.is_ascii_alphanumeric())
                .any(|w| w == "NaN" || w == "inf");
            prop_assert!(!bad, "{what}: a non-finite value was accepted: {text}");
        }
        check(result, &what);
    }
}
