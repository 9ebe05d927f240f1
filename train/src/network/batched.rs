//! P networks of one shape evaluated as one: their parameters as [P, rows, cols] tensors and
//! their inputs as [P, N, F] blocks, so that each layer is one batched matmul over the P
//! networks (what fills a GPU: one patient's network is 2,846 parameters). Every network's
//! rows go through the same operations as [`Net::forward`](super::Net::forward)'s, in the
//! same order.

use burn::tensor::{Device, Tensor};

use super::{Inputs, Outputs, Precision, Shape, layers, tensor, values};

/// P networks' parameters as batched tensors, tracked for gradients.
pub struct Nets {
    weights: Vec<Tensor<3>>,
    biases: Vec<Tensor<3>>,
    embedding: Tensor<3>,
    count: usize,
}

impl Nets {
    /// The networks of the flat parameter vectors `thetas` (each `shape.parameters()` long;
    /// at least one).
    pub fn new(shape: &Shape, thetas: &[&[f64]], device: &Device, precision: Precision) -> Self {
        assert!(!thetas.is_empty(), "at least one network");
        for theta in thetas {
            assert_eq!(theta.len(), shape.parameters(), "parameter vector length");
        }
        let p = thetas.len();
        let mut at = 0;
        // Block `at..at + len` of every network's vector, stacked network by network.
        let mut take = |len: usize| {
            let v: Vec<f64> = thetas.iter().flat_map(|t| t[at..at + len].iter().copied()).collect();
            at += len;
            v
        };
        let (mut weights, mut biases) = (Vec::new(), Vec::new());
        for (r, c) in shape.weight_shapes() {
            weights.push(tensor(take(r * c), [p, r, c], device, precision).require_grad());
            biases.push(tensor(take(c), [p, 1, c], device, precision).require_grad());
        }
        let embedding = tensor(take(shape.vessels), [p, shape.vessels, 1], device, precision).require_grad();
        Self {
            weights,
            biases,
            embedding,
            count: p,
        }
    }

    /// Outputs and tangents of network p at `inputs[p]`'s points; every block has the same
    /// number of points.
    pub fn forward(&self, inputs: &[&Inputs]) -> Vec<Outputs> {
        assert_eq!(inputs.len(), self.count, "one input block per network");
        let n = inputs[0].len();
        assert!(inputs.iter().all(|x| x.len() == n), "input blocks of one size");
        let stack =
            |pick: fn(&Inputs) -> &Tensor<2>| Tensor::stack::<3>(inputs.iter().map(|x| pick(x).clone()).collect(), 0);
        let first = inputs[0];
        let zero = Tensor::<3>::zeros([self.count, n, 1], (&first.features.device(), first.precision.dtype()));
        let e = stack(|x| &x.onehot).matmul(self.embedding.clone());
        let [value, d_dx, d_dt] = layers(
            &self.weights,
            &self.biases,
            [
                Tensor::cat(vec![stack(|x| &x.features), e], 2),
                Tensor::cat(vec![stack(|x| &x.d_dx), zero.clone()], 2),
                Tensor::cat(vec![stack(|x| &x.d_dt), zero], 2),
            ],
        );
        let block = |t: &Tensor<3>, p: usize| t.clone().narrow(0, p, 1).reshape([n, 2]);
        (0..self.count)
            .map(|p| Outputs {
                value: block(&value, p),
                d_dx: block(&d_dx, p),
                d_dt: block(&d_dt, p),
            })
            .collect()
    }

    /// Each network's gradient of the last backward pass, flattened like its parameter
    /// vector.
    pub fn gradients(&self, grads: &burn::tensor::Gradients) -> Vec<Vec<f64>> {
        let p = self.count;
        let grab = |t: &Tensor<3>| {
            let [_, r, c] = t.dims();
            t.grad(grads).map(values).unwrap_or_else(|| vec![0.0; p * r * c])
        };
        let mut blocks: Vec<Vec<f64>> = Vec::new();
        for (w, b) in self.weights.iter().zip(&self.biases) {
            blocks.push(grab(w));
            blocks.push(grab(b));
        }
        blocks.push(grab(&self.embedding));
        (0..p)
            .map(|k| {
                blocks
                    .iter()
                    .flat_map(|block| {
                        let len = block.len() / p;
                        block[k * len..(k + 1) * len].iter().copied()
                    })
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Net, Points, device, xavier};
    use super::*;

    fn points(n: usize, shift: f64) -> Points {
        Points {
            vessel: (0..n).map(|i| i % 3).collect(),
            xi: (0..n).map(|i| (i as f64 * 0.37 + shift).fract()).collect(),
            t: (0..n).map(|i| 0.8 * (i as f64 * 0.61 + shift).fract()).collect(),
            length_m: vec![0.04, 0.2, 0.42],
            period_s: 0.8,
        }
    }

    /// Each of three networks evaluated together gives its own network's outputs and
    /// gradient, to the bit, in both precisions: the batched matmuls run the same gemm per
    /// network and every other operation is elementwise or a per-network reduction.
    #[test]
    fn networks_together_are_each_network_alone_to_the_bit() {
        let shape = Shape {
            harmonics: 4,
            layers: 3,
            width: 12,
            vessels: 3,
        };
        let d = device();
        for precision in [Precision::F64, Precision::F32] {
            let thetas: Vec<Vec<f64>> = (0..3).map(|s| xavier(&shape, 10 + s)).collect();
            let inputs: Vec<Inputs> = (0..3)
                .map(|s| Inputs::new(&shape, &points(37, 0.1 * s as f64), &d, precision))
                .collect();
            let loss = |o: &Outputs| {
                (o.value.clone().mul(o.value.clone()) + o.d_dx.clone().mul(o.d_dt.clone()).mul_scalar(1e-2)).sum()
            };
            let nets = Nets::new(
                &shape,
                &thetas.iter().map(Vec::as_slice).collect::<Vec<_>>(),
                &d,
                precision,
            );
            let outs = nets.forward(&inputs.iter().collect::<Vec<_>>());
            let total = outs.iter().map(loss).reduce(|a, b| a + b).unwrap();
            let together = nets.gradients(&total.backward());
            for p in 0..3 {
                let net = Net::new(&shape, &thetas[p], &d, precision);
                let alone = net.forward(&inputs[p]);
                assert_eq!(
                    values(alone.value.clone()),
                    values(outs[p].value.clone()),
                    "{precision} values"
                );
                assert_eq!(
                    values(alone.d_dx.clone()),
                    values(outs[p].d_dx.clone()),
                    "{precision} d/dx"
                );
                let g = net.gradient(&loss(&alone).backward());
                assert_eq!(g, together[p], "{precision} gradient of network {p}");
            }
        }
    }
}
