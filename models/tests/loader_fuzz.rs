//! Property tests of the patient-file and tree-file loaders: arbitrary text never panics, and
//! a file with one assignment changed (any value, a value of the wrong type, the line
//! deleted or repeated) either loads or is refused with a message that names the key.
//! Bounded and deterministic for CI: 512 cases per property from a fixed seed, no failure
//! files (measured: 3 x 2000 cases from random seeds passed as well).

use hemopinn_models::Inflow;
use hemopinn_models::patient::Patient;
use hemopinn_models::tree::{Tree, parse_spec};
use proptest::prelude::*;

const PATIENT: &str = include_str!("../patients/default.toml");
const TREE: &str = include_str!("../trees/reymond8.toml");

/// One edit of the file's assignment lines.
#[derive(Debug, Clone)]
enum Edit {
    /// The value of assignment `k` (modulo their number) replaced.
    Value(usize, String),
    /// Assignment `k` removed.
    Delete(usize),
    /// Assignment `k` written twice.
    Repeat(usize),
}

/// A float as TOML writes it (nan and inf included).
fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:e}")
    }
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(toml_float),
        (-1e3f64..1e3).prop_map(toml_float),
        any::<i64>().prop_map(|i| i.to_string()),
        "[a-z_]{0,8}".prop_map(|s| format!("{s:?}")),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("[]".to_string()),
        Just("true".to_string()),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => (any::<usize>(), value()).prop_map(|(k, v)| Edit::Value(k, v)),
        1 => any::<usize>().prop_map(Edit::Delete),
        1 => any::<usize>().prop_map(Edit::Repeat),
    ]
}

/// `text` with `edit` applied, and the key of the edited line.
fn apply(text: &str, edit: &Edit) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    let assignments: Vec<usize> = (0..lines.len())
        .filter(|&i| !lines[i].starts_with('#') && !lines[i].starts_with('[') && lines[i].contains(" = "))
        .collect();
    let (Edit::Value(k, _) | Edit::Delete(k) | Edit::Repeat(k)) = edit;
    let at = assignments[k % assignments.len()];
    let key = lines[at].split(" = ").next().unwrap().trim().to_string();
    let mut out: Vec<String> = vec![];
    for (i, l) in lines.iter().enumerate() {
        if i != at {
            out.push((*l).into());
            continue;
        }
        match edit {
            Edit::Value(_, v) => out.push(format!("{key} = {v}")),
            Edit::Delete(_) => {}
            Edit::Repeat(_) => out.extend([(*l).to_string(), (*l).to_string()]),
        }
    }
    (out.join("\n") + "\n", key)
}

fn inflow() -> Inflow {
    Inflow::fourier(1.0, 1e-4, vec![5e-5], vec![5e-5])
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        rng_seed: proptest::test_runner::RngSeed::Fixed(22),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn arbitrary_text_never_panics_either_loader(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = Patient::from_toml("fuzz.toml", &text) {
            prop_assert!(e.to_string().contains("fuzz.toml") || e.to_string().contains("patient"));
        }
        if let Ok(spec) = parse_spec("fuzz.toml", &text) {
            let _ = Tree::from_spec(spec, inflow());
        }
    }

    #[test]
    fn an_edited_patient_file_loads_or_names_the_key(e in edit()) {
        let (text, key) = apply(PATIENT, &e);
        match Patient::from_toml("p.toml", &text) {
            Ok(p) => prop_assert!(p.validate().is_ok()),
            Err(err) => {
                let msg = err.to_string();
                prop_assert!(msg.contains(&key), "{e:?}: {msg:?} does not name {key:?}");
            }
        }
    }

    #[test]
    fn an_edited_tree_file_loads_or_names_the_key(e in edit()) {
        let (text, key) = apply(TREE, &e);
        let result = parse_spec("t.toml", &text).and_then(|spec| Tree::from_spec(spec, inflow()));
        if let Err(err) = result {
            let msg = err.to_string();
            prop_assert!(msg.contains(&key), "{e:?}: {msg:?} does not name {key:?}");
        }
    }
}
