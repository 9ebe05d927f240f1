//! The burn-imported `model.onnx` of the reference model against the Rust evaluation of the
//! same frozen model: max |diff| / max |field| <= 1e-5 at 2,000 points.

use burn::tensor::{DType, Device, FloatDType, Int, Tensor, TensorData};
use hemopinn_burn_onnx_check::{WEIGHTS, tiny::Model};

#[test]
fn burn_import_equals_the_rust_evaluation() {
    let reference = hemopinn_export::reference_model();
    let mut device = Device::flex();
    let _ = device.configure(FloatDType::F32);
    let model = Model::from_bytes(burn::tensor::Bytes::from_bytes_vec(WEIGHTS.to_vec()), &device);
    let n = 2000;
    let (mut v, mut x, mut t) = (vec![], vec![], vec![]);
    for i in 0..n {
        let k = i % reference.vessels.len();
        v.push(k as i64);
        x.push(reference.vessels[k].length_m * ((i as f64 * 0.6180339887) % 1.0));
        t.push(reference.period_s * ((i as f64 * 0.4142135623) % 1.0));
    }
    let f32s = |a: &[f64]| {
        Tensor::<1>::from_data(
            TensorData::new(a.iter().map(|&z| z as f32).collect::<Vec<f32>>(), [n]),
            (&device, DType::F32),
        )
    };
    let vt = Tensor::<1, Int>::from_data(TensorData::new(v.clone(), [n]), (&device, DType::I64));
    let (u, p, a, q) = model.forward(vt, f32s(&x), f32s(&t));
    let get = |t: Tensor<1>| t.into_data().convert::<f64>().try_to_vec::<f64>().unwrap();
    let got = [get(u), get(p), get(a), get(q)];
    let want: Vec<_> = (0..n)
        .map(|i| reference.evaluate(v[i] as usize, x[i], t[i]).unwrap())
        .collect();
    for (k, name) in ["u", "P", "A", "Q"].iter().enumerate() {
        let w: Vec<f64> = want.iter().map(|f| [f.u, f.p, f.a, f.q][k]).collect();
        let scale = w.iter().fold(0.0f64, |m, z| m.max(z.abs()));
        let err = (0..n).map(|i| (got[k][i] - w[i]).abs()).fold(0.0, f64::max) / scale;
        println!("burn-onnx import, {name}: max relative error {err:.3e}");
        assert!(err <= 1e-5, "{name}: {err:e}");
    }
}
