//! The PINN (`docs/pinn.md`) on burn: one MLP for all vessels with input
//! `[cos(k w t), sin(k w t) (k = 1..M), xi, e_v]`, tanh hidden layers and two outputs mapped to
//! u and P by fixed affine scales.
//!
//! Space and time derivatives are propagated forward through the layers as tensor ops
//! (burn's autodiff is first-order only; differentiating a gradient again silently gives zero,
//! `docs/stack.md`): for z = a W + b, a' = tanh z, s = 1 - a'^2, each tangent direction
//! t becomes (t W) * s. Parameters live in one flat f64 vector (the optimisers' view); each
//! evaluation builds the parameter tensors from it and returns the gradient flattened the same
//! way.

use burn::tensor::{DType, Device, FloatDType, Tensor, TensorData};

pub mod batched;

pub use batched::Nets;

/// Network shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// Fourier harmonics M (inputs 2M + 2).
    pub harmonics: usize,
    /// Hidden layers.
    pub layers: usize,
    /// Neurons per hidden layer.
    pub width: usize,
    /// Vessels (embedding size).
    pub vessels: usize,
}

impl Shape {
    /// The paper's network (`docs/pinn.md`): M = 4, 4 x 28 tanh, 8 vessels.
    pub fn spec() -> Self {
        Self {
            harmonics: 4,
            layers: 4,
            width: 28,
            vessels: 8,
        }
    }

    fn inputs(&self) -> usize {
        2 * self.harmonics + 2
    }

    /// (rows, cols) of each weight matrix, input layer first, output layer last.
    pub fn weight_shapes(&self) -> Vec<(usize, usize)> {
        let mut w = vec![(self.inputs(), self.width)];
        w.extend((1..self.layers).map(|_| (self.width, self.width)));
        w.push((self.width, 2));
        w
    }

    /// Number of trainable scalars: weights, biases, embedding.
    pub fn parameters(&self) -> usize {
        self.weight_shapes().iter().map(|(r, c)| r * c + c).sum::<usize>() + self.vessels
    }
}

/// Collocation points of one evaluation.
#[derive(Debug, Clone)]
pub struct Points {
    /// Vessel index of each point.
    pub vessel: Vec<usize>,
    /// xi = x / L.
    pub xi: Vec<f64>,
    /// Time, s.
    pub t: Vec<f64>,
    /// Vessel lengths L, m (indexed by vessel).
    pub length_m: Vec<f64>,
    /// Period T, s.
    pub period_s: f64,
}

/// Largest |z| at which [`tanh`] evaluates its formula: tanh(20) = 1 - 8.5e-18 is 1 in f64
/// and f32, and its slope there, 1.7e-17, is 0 to any sum it enters.
const TANH_CLAMP: f64 = 20.0;

/// tanh(z) as 1 - 2 / (e^{2z} + 1), z clamped to [`TANH_CLAMP`] so that e^{2z} stays finite in
/// the forward and the backward pass. Written out because burn's flex backend evaluates
/// `Tensor::tanh` element by element through libm (35% of the loss threads' time in a
/// profile) and its exp much faster: the default problem's loss and gradient take 12 ms instead
/// of 22 (f64), 7 instead of 17 (f32) (`cargo bench -p hemopinn-train --bench network`).
/// Exact to rounding: against libm's tanh the absolute error is at most 1.5 ulp of 1 (3.3e-16
/// in f64, 1.8e-7 in f32, over z in [-25, 25]).
fn tanh<const D: usize>(z: Tensor<D>) -> Tensor<D> {
    z.clamp(-TANH_CLAMP, TANH_CLAMP)
        .mul_scalar(2.0)
        .exp()
        .add_scalar(1.0)
        .recip()
        .mul_scalar(-2.0)
        .add_scalar(1.0)
}

/// The layers on the network's input and its two tangent directions (value, d/dx, d/dt of
/// the input features): for z = a W + b, a' = tanh z, s = 1 - a'^2, each tangent t becomes
/// (t W) * s; the output layer is affine. Rank 2 is one network on N x F inputs, rank 3 is P
/// networks at once, each on its own N x F block ([`batched`]): the same operations, so each
/// network's rows come out the same either way.
fn layers<const D: usize>(weights: &[Tensor<D>], biases: &[Tensor<D>], input: [Tensor<D>; 3]) -> [Tensor<D>; 3] {
    let [mut a, mut tx, mut tt] = input;
    let last = weights.len() - 1;
    for (l, (w, b)) in weights.iter().zip(biases).enumerate() {
        let z = a.matmul(w.clone()) + b.clone();
        if l == last {
            return [z, tx.matmul(w.clone()), tt.matmul(w.clone())];
        }
        a = tanh(z);
        let s = a.clone().mul(a.clone()).neg().add_scalar(1.0);
        tx = tx.matmul(w.clone()).mul(s.clone());
        tt = tt.matmul(w.clone()).mul(s);
    }
    unreachable!("the network has an output layer")
}

/// Network outputs at the points: raw outputs (u_hat, p_hat) and their x and t derivatives.
#[derive(Debug, Clone)]
pub struct Fields {
    /// Per point [u_hat, p_hat].
    pub value: Vec<[f64; 2]>,
    /// d/dx (per metre).
    pub d_dx: Vec<[f64; 2]>,
    /// d/dt (per second).
    pub d_dt: Vec<[f64; 2]>,
}

/// The f64 autodiff device (burn flex, CPU), configured once.
pub fn device() -> Device {
    static DEVICE: std::sync::OnceLock<Device> = std::sync::OnceLock::new();
    DEVICE
        .get_or_init(|| {
            let mut d = Device::flex().autodiff();
            // Only fails if already configured, which this OnceLock rules out.
            let _ = d.configure(FloatDType::F64);
            d
        })
        .clone()
}

/// Where the tensors live: burn flex on the CPU (default, f32 and f64) or burn wgpu on a GPU
/// (f32 only: f64 tanh is wrong there, `docs/stack.md`; needs the `wgpu` cargo feature).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// burn flex (CPU).
    #[default]
    Flex,
    /// burn wgpu (GPU).
    Wgpu,
}

/// The autodiff device of a backend, configured once.
pub fn device_for(backend: Backend) -> Result<Device, crate::TrainError> {
    match backend {
        Backend::Flex => Ok(device()),
        #[cfg(feature = "wgpu")]
        Backend::Wgpu => {
            // Acquired once: burn's lazy `Device::wgpu` would panic inside cubecl on the first
            // tensor when the machine has no adapter; `init` returns that as an error instead.
            static DEVICE: std::sync::OnceLock<Result<Device, String>> = std::sync::OnceLock::new();
            DEVICE
                .get_or_init(|| {
                    let mut d = Device::wgpu_options().init().map_err(|e| e.to_string())?.autodiff();
                    // Only fails if already configured, which this OnceLock rules out.
                    let _ = d.configure(FloatDType::F32);
                    Ok(d)
                })
                .clone()
                .map_err(|detail| crate::TrainError::NoAdapter { detail })
        }
        #[cfg(not(feature = "wgpu"))]
        Backend::Wgpu => Err(crate::TrainError::Backend {
            backend: "wgpu",
            reason: "this build has none: rebuild with `--features wgpu`",
        }),
    }
}

impl std::str::FromStr for Backend {
    type Err = crate::TrainError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "flex" => Ok(Self::Flex),
            "wgpu" => Ok(Self::Wgpu),
            other => Err(hemopinn_inverse::InverseError::Unknown {
                what: "backend",
                value: other.into(),
                expected: "'flex' or 'wgpu'",
            }
            .into()),
        }
    }
}

/// Floating-point precision of the tensors: f64 is the reference (parity, the pre-trained
/// network), f32 the default of training for speed ([`crate::problem::Settings::default`]).
/// Either way the optimiser's parameters, gradient and inverse Hessian are f64; only the
/// network's and the loss's tensors take this precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// 64-bit floats.
    F64,
    /// 32-bit floats.
    F32,
}

impl std::str::FromStr for Precision {
    type Err = crate::TrainError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "f64" => Ok(Self::F64),
            "f32" => Ok(Self::F32),
            other => Err(hemopinn_inverse::InverseError::Unknown {
                what: "precision",
                value: other.into(),
                expected: "'f64' or 'f32'",
            }
            .into()),
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::F64 => "f64",
            Self::F32 => "f32",
        })
    }
}

impl Precision {
    /// The burn dtype.
    pub fn dtype(self) -> DType {
        match self {
            Self::F64 => DType::F64,
            Self::F32 => DType::F32,
        }
    }
}

/// A constant tensor of the given precision from f64 values.
pub fn tensor<const D: usize>(values: Vec<f64>, shape: [usize; D], device: &Device, precision: Precision) -> Tensor<D> {
    let data = match precision {
        Precision::F64 => TensorData::new(values, shape),
        Precision::F32 => TensorData::new(values.into_iter().map(|v| v as f32).collect::<Vec<f32>>(), shape),
    };
    Tensor::from_data(data, (device, precision.dtype()))
}

/// The values of a tensor as f64, whatever its precision.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f64> {
    t.into_data()
        .convert::<f64>()
        .try_to_vec::<f64>()
        .expect("float tensor")
}

/// Network inputs at a fixed set of points: features, their x and t tangents and the vessel
/// one-hot matrix, built once (constant tensors) and reused by every evaluation.
#[derive(Clone)]
pub struct Inputs {
    features: Tensor<2>,
    d_dx: Tensor<2>,
    d_dt: Tensor<2>,
    onehot: Tensor<2>,
    precision: Precision,
}

impl Inputs {
    /// Inputs at `pts` on `device`.
    pub fn new(shape: &Shape, pts: &Points, device: &Device, precision: Precision) -> Self {
        let n = pts.t.len();
        let m = shape.harmonics;
        let w = 2.0 * std::f64::consts::PI / pts.period_s;
        let k_in = 2 * m + 1; // Fourier features + xi; the embedding column is appended later.
        let (mut f, mut fx, mut ft) = (vec![0.0; n * k_in], vec![0.0; n * k_in], vec![0.0; n * k_in]);
        let mut onehot = vec![0.0; n * shape.vessels];
        for i in 0..n {
            for k in 1..=m {
                let (s, c) = (k as f64 * w * pts.t[i]).sin_cos();
                f[i * k_in + 2 * (k - 1)] = c;
                f[i * k_in + 2 * (k - 1) + 1] = s;
                ft[i * k_in + 2 * (k - 1)] = -(k as f64) * w * s;
                ft[i * k_in + 2 * (k - 1) + 1] = (k as f64) * w * c;
            }
            f[i * k_in + 2 * m] = pts.xi[i];
            fx[i * k_in + 2 * m] = 1.0 / pts.length_m[pts.vessel[i]];
            onehot[i * shape.vessels + pts.vessel[i]] = 1.0;
        }
        Self {
            features: tensor(f, [n, k_in], device, precision),
            d_dx: tensor(fx, [n, k_in], device, precision),
            d_dt: tensor(ft, [n, k_in], device, precision),
            onehot: tensor(onehot, [n, shape.vessels], device, precision),
            precision,
        }
    }

    /// The inputs at points `start..start + len` only.
    pub fn rows(&self, start: usize, len: usize) -> Self {
        let cut = |t: &Tensor<2>| t.clone().narrow(0, start, len);
        Self {
            features: cut(&self.features),
            d_dx: cut(&self.d_dx),
            d_dt: cut(&self.d_dt),
            onehot: cut(&self.onehot),
            precision: self.precision,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.features.dims()[0]
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Raw network outputs (u_hat, p_hat) and their x and t derivatives, N x 2 tensors.
#[derive(Clone)]
pub struct Outputs {
    /// Values.
    pub value: Tensor<2>,
    /// d/dx, per metre.
    pub d_dx: Tensor<2>,
    /// d/dt, per second.
    pub d_dt: Tensor<2>,
}

/// The network with its parameters as tracked tensors (built from the flat vector).
pub struct Net {
    weights: Vec<Tensor<2>>,
    biases: Vec<Tensor<2>>,
    embedding: Tensor<2>,
}

impl Net {
    /// Parameter tensors from the flat vector `theta` (tracked for gradients).
    pub fn new(shape: &Shape, theta: &[f64], device: &Device, precision: Precision) -> Self {
        assert_eq!(theta.len(), shape.parameters(), "parameter vector length");
        let mut at = 0;
        let mut take = |len: usize| {
            let v = theta[at..at + len].to_vec();
            at += len;
            v
        };
        let (mut weights, mut biases) = (Vec::new(), Vec::new());
        for (r, c) in shape.weight_shapes() {
            weights.push(tensor(take(r * c), [r, c], device, precision).require_grad());
            biases.push(tensor(take(c), [1, c], device, precision).require_grad());
        }
        let embedding = tensor(take(shape.vessels), [shape.vessels, 1], device, precision).require_grad();
        Self {
            weights,
            biases,
            embedding,
        }
    }

    /// Outputs and tangents at the inputs' points.
    pub fn forward(&self, x: &Inputs) -> Outputs {
        let n = x.len();
        let e = x.onehot.clone().matmul(self.embedding.clone());
        let zero = Tensor::<2>::zeros([n, 1], (&x.features.device(), x.precision.dtype()));
        let [value, d_dx, d_dt] = layers(
            &self.weights,
            &self.biases,
            [
                Tensor::cat(vec![x.features.clone(), e], 1),
                Tensor::cat(vec![x.d_dx.clone(), zero.clone()], 1),
                Tensor::cat(vec![x.d_dt.clone(), zero], 1),
            ],
        );
        Outputs { value, d_dx, d_dt }
    }

    /// The gradient of the last backward pass, flattened like the parameter vector.
    pub fn gradient(&self, grads: &burn::tensor::Gradients) -> Vec<f64> {
        let mut g = Vec::new();
        let grab = |t: &Tensor<2>| {
            let dims = t.dims();
            t.grad(grads)
                .map(values)
                .unwrap_or_else(|| vec![0.0; dims[0] * dims[1]])
        };
        for (w, b) in self.weights.iter().zip(&self.biases) {
            g.extend(grab(w));
            g.extend(grab(b));
        }
        g.extend(grab(&self.embedding));
        g
    }
}

fn rows(t: Tensor<2>) -> Vec<[f64; 2]> {
    values(t).chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

/// Outputs and derivatives at the points (no gradient), f64.
pub fn evaluate(shape: &Shape, theta: &[f64], pts: &Points) -> Fields {
    let device = device();
    let net = Net::new(shape, theta, &device, Precision::F64);
    let out = net.forward(&Inputs::new(shape, pts, &device, Precision::F64));
    Fields {
        value: rows(out.value),
        d_dx: rows(out.d_dx),
        d_dt: rows(out.d_dt),
    }
}

/// A scalar built from the fields (the loss), as tensor ops on (value, d/dx, d/dt).
pub type LossFn<'a> = dyn Fn(Tensor<2>, Tensor<2>, Tensor<2>) -> Tensor<1> + 'a;

/// Loss and its gradient with respect to every trainable scalar (f64).
pub fn loss_and_gradient(shape: &Shape, theta: &[f64], pts: &Points, loss: &LossFn) -> (f64, Vec<f64>) {
    let device = device();
    let net = Net::new(shape, theta, &device, Precision::F64);
    let out = net.forward(&Inputs::new(shape, pts, &device, Precision::F64));
    let l = loss(out.value, out.d_dx, out.d_dt);
    let value = values(l.clone())[0];
    let grads = l.backward();
    (value, net.gradient(&grads))
}

/// Xavier (Glorot) uniform initialisation from a seed (ChaCha8); biases start at 0 and the
/// vessel embedding evenly spread over [-1, 1] so that vessels start distinguishable.
pub fn xavier(shape: &Shape, seed: u64) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = move || rng.random::<f64>();
    let mut theta = Vec::with_capacity(shape.parameters());
    for (r, c) in shape.weight_shapes() {
        let a = (6.0 / (r + c) as f64).sqrt();
        theta.extend((0..r * c).map(|_| a * (2.0 * uniform() - 1.0)));
        theta.extend(std::iter::repeat_n(0.0, c));
    }
    let nv = shape.vessels;
    theta.extend((0..nv).map(|v| {
        if nv > 1 {
            -1.0 + 2.0 * v as f64 / (nv - 1) as f64
        } else {
            0.0
        }
    }));
    theta
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points() -> Points {
        let n = 24;
        Points {
            vessel: (0..n).map(|i| i % 3).collect(),
            xi: (0..n).map(|i| (i as f64 * 0.37).fract()).collect(),
            t: (0..n).map(|i| 0.8 * (i as f64 * 0.61).fract()).collect(),
            length_m: vec![0.04, 0.2, 0.42],
            period_s: 0.8,
        }
    }

    fn small() -> Shape {
        Shape {
            harmonics: 4,
            layers: 3,
            width: 12,
            vessels: 3,
        }
    }

    #[test]
    fn tanh_from_exp_is_libms_to_rounding_and_finite_far_out() {
        let z: Vec<f64> = (0..=4000)
            .map(|i| -25.0 + 0.0125 * i as f64)
            .chain([1e-12, -1e-9, 1e3, -1e300])
            .collect();
        let n = z.len();
        for (precision, eps) in [(Precision::F64, f64::EPSILON), (Precision::F32, f32::EPSILON as f64)] {
            let got = values(tanh(tensor(z.clone(), [n, 1], &device(), precision)));
            for (&zi, &g) in z.iter().zip(&got) {
                let exact = match precision {
                    Precision::F64 => zi.tanh(),
                    Precision::F32 => (zi as f32 as f64).tanh(),
                };
                assert!(
                    (g - exact).abs() <= 1.5 * eps,
                    "{precision:?} tanh({zi}) = {g}, libm {exact}"
                );
            }
        }
    }

    #[test]
    fn tangents_match_central_differences() {
        let shape = small();
        let theta = xavier(&shape, 3);
        let pts = points();
        let f = evaluate(&shape, &theta, &pts);
        let (hx, ht) = (1e-6, 1e-6);
        let shifted = |dxi: &dyn Fn(usize) -> f64, dt: f64| {
            let mut p = pts.clone();
            for i in 0..p.t.len() {
                p.xi[i] += dxi(p.vessel[i]);
                p.t[i] += dt;
            }
            evaluate(&shape, &theta, &p).value
        };
        let step = |v: usize| hx / pts.length_m[v];
        let (xp, xm) = (shifted(&step, 0.0), shifted(&|v| -step(v), 0.0));
        let (tp, tm) = (shifted(&|_| 0.0, ht), shifted(&|_| 0.0, -ht));
        let mut worst: f64 = 0.0;
        for i in 0..pts.t.len() {
            for k in 0..2 {
                let fdx = (xp[i][k] - xm[i][k]) / (2.0 * hx);
                let fdt = (tp[i][k] - tm[i][k]) / (2.0 * ht);
                worst = worst.max((fdx - f.d_dx[i][k]).abs() / f.d_dx[i][k].abs().max(1e-3));
                worst = worst.max((fdt - f.d_dt[i][k]).abs() / f.d_dt[i][k].abs().max(1e-3));
            }
        }
        assert!(worst <= 1e-7, "worst relative tangent error {worst:e}");
    }

    #[test]
    fn parameter_gradient_matches_central_differences() {
        let shape = small();
        let theta = xavier(&shape, 5);
        let pts = points();
        // A loss that uses values and both tangents, like the PDE residuals.
        let loss = |v: Tensor<2>, dx: Tensor<2>, dt: Tensor<2>| {
            (v.clone().mul(v) + dx.clone().mul(dx).mul_scalar(1e-2) + dt.clone().mul(dt).mul_scalar(1e-2)).sum()
        };
        let (_, g) = loss_and_gradient(&shape, &theta, &pts, &loss);
        assert_eq!(g.len(), shape.parameters());
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for j in (0..theta.len()).step_by(7).chain([theta.len() - 1]) {
            let (mut a, mut b) = (theta.clone(), theta.clone());
            a[j] += h;
            b[j] -= h;
            let fd = (loss_and_gradient(&shape, &a, &pts, &loss).0 - loss_and_gradient(&shape, &b, &pts, &loss).0)
                / (2.0 * h);
            worst = worst.max((fd - g[j]).abs() / g[j].abs().max(1e-3));
        }
        assert!(worst <= 1e-7, "worst relative gradient error {worst:e}");
    }

    #[test]
    fn spec_network_size_and_seeded_init() {
        let s = Shape::spec();
        // 10x28 + 3 x 28x28 + 28x2 weights, 4 x 28 + 2 biases, 8 embeddings.
        assert_eq!(s.parameters(), 280 + 3 * 784 + 56 + 4 * 28 + 2 + 8);
        assert_eq!(xavier(&s, 1), xavier(&s, 1));
        assert_ne!(xavier(&s, 1), xavier(&s, 2));
    }
}
