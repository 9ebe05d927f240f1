//! The candle runtime against the plain-Rust reference evaluation of the same frozen model
//! (`hemopinn-export`), bad files, and a bounded mutation fuzz of the loader.

use hemopinn_export::weights::{CONTENT_HASH_KEY, content_hash};
use hemopinn_runtime::{Model, Precision, RuntimeError};
use rand::{Rng, SeedableRng};
use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};

mod common;
use common::frozen;

/// Picks one field of the reference evaluation.
type Pick = fn(&hemopinn_export::evaluate::Fields) -> f64;

/// max |candle - reference| / max |reference| of u, P, A, Q.
fn relative_errors(
    f: &hemopinn_runtime::Fields,
    refs: &[hemopinn_export::evaluate::Fields],
) -> [(&'static str, f64); 4] {
    let fields: [(&str, &Vec<f64>, Pick); 4] = [
        ("u", &f.u, |r| r.u),
        ("P", &f.p, |r| r.p),
        ("A", &f.a, |r| r.a),
        ("Q", &f.q, |r| r.q),
    ];
    fields.map(|(name, got, want)| {
        let scale = refs.iter().map(|r| want(r).abs()).fold(0.0, f64::max);
        let err = (0..refs.len())
            .map(|i| (got[i] - want(&refs[i])).abs())
            .fold(0.0, f64::max)
            / scale;
        (name, err)
    })
}

fn bytes() -> Vec<u8> {
    hemopinn_export::weights::to_safetensors(&frozen()).unwrap()
}

#[test]
fn candle_equals_the_reference_evaluation_in_f64_and_f32() {
    let m = frozen();
    let b = bytes();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let n = 5000;
    let (mut v, mut x, mut t) = (vec![], vec![], vec![]);
    for _ in 0..n {
        let k = rng.random_range(0..8);
        v.push(k);
        x.push(rng.random::<f64>() * m.vessels[k].length_m);
        t.push(rng.random::<f64>() * m.period_s);
    }
    let refs: Vec<_> = (0..n).map(|i| m.evaluate(v[i], x[i], t[i]).unwrap()).collect();
    for (precision, tol) in [(Precision::F64, 1e-12), (Precision::F32, 1e-5)] {
        let rt = Model::from_bytes(&b, precision).unwrap();
        let f = rt.evaluate(&v, &x, &t).unwrap();
        for (name, err) in relative_errors(&f, &refs) {
            println!("{precision:?} {name}: max relative error {err:.3e}");
            assert!(err <= tol, "{precision:?} {name}: {err:e} > {tol:e}");
        }
    }
}

/// The committed `models/reference/tiny/model.safetensors` loads and evaluates as the seeded
/// model it was written from (`hemopinn_export::reference_model`).
#[test]
fn the_committed_reference_model_equals_its_fixture() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/reference/tiny/model.safetensors");
    let rt = Model::load(&path, Precision::F64).unwrap();
    let m = hemopinn_export::reference_model();
    assert_eq!(rt.metadata()["tree_id"], m.tree_id);
    let v: Vec<usize> = (0..300).map(|i| i % 3).collect();
    let x: Vec<f64> = (0..300)
        .map(|i| m.vessels[i % 3].length_m * (i as f64 / 299.0))
        .collect();
    let t: Vec<f64> = (0..300).map(|i| 0.003 * i as f64).collect();
    let f = rt.evaluate(&v, &x, &t).unwrap();
    let refs: Vec<_> = (0..v.len()).map(|i| m.evaluate(v[i], x[i], t[i]).unwrap()).collect();
    for (name, err) in relative_errors(&f, &refs) {
        assert!(err <= 1e-12, "{name}: {err:e}");
    }
}

/// Rebuilds the file with one tensor replaced or removed, and optional metadata changes, its
/// content hash made again (so that the loader sees the change itself, not a corrupt file).
fn rebuild(b: &[u8], name: &str, with: Option<(Vec<usize>, Vec<f64>)>, meta: Option<(&str, &str)>) -> Vec<u8> {
    let st = SafeTensors::deserialize(b).unwrap();
    let (_, header) = SafeTensors::read_metadata(b).unwrap();
    let mut md = header.metadata().clone().unwrap();
    if let Some((k, v)) = meta {
        md.insert(k.into(), v.into());
    }
    let replacement: Option<(Vec<usize>, Vec<u8>)> =
        with.map(|(s, v)| (s, v.iter().flat_map(|x| x.to_le_bytes()).collect()));
    let mut tensors: Vec<(String, TensorView)> = vec![];
    for (n, t) in st.tensors() {
        if n == name {
            if let Some((s, data)) = &replacement {
                tensors.push((n, TensorView::new(Dtype::F64, s.clone(), data).unwrap()));
            }
        } else {
            tensors.push((n, t));
        }
    }
    let unsealed = safetensors::serialize(tensors.clone(), Some(md.clone())).unwrap();
    let n = u64::from_le_bytes(unsealed[..8].try_into().unwrap()) as usize;
    let sorted: std::collections::BTreeMap<String, String> = md.clone().into_iter().collect();
    md.insert(CONTENT_HASH_KEY.into(), content_hash(&sorted, &unsealed[8 + n..]));
    safetensors::serialize(tensors, Some(md)).unwrap()
}

#[test]
fn bad_files_and_inputs_are_clear_errors() {
    let b = bytes();
    let err = |bytes: &[u8]| {
        Model::from_bytes(bytes, Precision::F64)
            .err()
            .expect("refused")
            .to_string()
    };
    assert!(err(&b[..b.len() - 100]).contains("safetensors"), "truncated");
    assert!(err(&b[..5]).contains("safetensors"));
    assert!(err(&rebuild(&b, "lambda", None, None)).contains("missing tensor 'lambda'"));
    assert!(err(&rebuild(&b, "vessel.pwv_m_s", None, None)).contains("missing tensor 'vessel.pwv_m_s'"));
    assert!(err(&rebuild(&b, "net.1.bias", Some((vec![27], vec![0.0; 27])), None)).contains("shape [27]"));
    let mut nan = vec![0.1; 28 * 28];
    nan[5] = f64::NAN;
    assert!(err(&rebuild(&b, "net.2.weight", Some((vec![28, 28], nan)), None)).contains("NaN"));
    assert!(err(&rebuild(&b, "x", None, Some(("schema_version", "2.0")))).contains("schema version 2.0"));
    let m = Model::from_bytes(&b, Precision::F64).unwrap();
    let e = m.evaluate(&[8], &[0.0], &[0.0]).unwrap_err().to_string();
    assert!(e.contains("vessel index 8 out of range"), "{e}");
    let e = m.evaluate(&[0], &[0.5], &[0.0]).unwrap_err().to_string();
    assert!(e.contains("outside [0, 0.02] m"), "{e}");
    assert!(matches!(
        m.evaluate(&[0, 1], &[0.0], &[0.0]),
        Err(RuntimeError::Lengths {
            vessels: 2,
            positions: 1,
            times: 1
        })
    ));
    let e = m
        .evaluate(&[0, 1], &[0.0, 0.0], &[0.0, f64::NAN])
        .unwrap_err()
        .to_string();
    assert!(e.contains("point 1: t = NaN"), "{e}");
    assert!(matches!(
        Model::load(std::path::Path::new("/nonexistent/model.safetensors"), Precision::F64),
        Err(RuntimeError::Io { .. })
    ));
}

/// Bounded fuzz: 4000 mutated files (byte flips in the header and the data, truncations,
/// random garbage); the loader must return Ok or Err, never panic.
#[test]
fn mutated_files_never_panic_the_loader() {
    let b = bytes();
    let header = 8 + u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let mut loaded = 0;
    for case in 0..4000 {
        let mut m = b.clone();
        match case % 4 {
            0 => {
                let i = rng.random_range(8..header);
                m[i] = rng.random();
            }
            1 => {
                for _ in 0..8 {
                    let i = rng.random_range(0..m.len());
                    m[i] ^= 1 << rng.random_range(0..8);
                }
            }
            2 => m.truncate(rng.random_range(0..m.len())),
            _ => m = (0..rng.random_range(0..256)).map(|_| rng.random()).collect(),
        }
        let r = std::panic::catch_unwind(|| Model::from_bytes(&m, Precision::F64).map(|_| ()));
        assert!(r.is_ok(), "case {case}: the loader panicked");
        loaded += usize::from(matches!(r, Ok(Ok(()))));
    }
    println!("4000 mutated files: no panic; {loaded} still loaded (data-section flips)");
}
