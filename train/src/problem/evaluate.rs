//! The loss of a problem at a parameter vector: its terms and its gradient.
//!
//! The batch is evaluated in its two halves ([`super::design::Batch::halves`]), each with its
//! own network tensors and autodiff graph, side by side on rayon's pool (`rayon::join`: on
//! two threads when one is free, one after the other when not). Every term is a sum over
//! rows, so the halves' values and gradients add up to the whole batch's; the split is fixed,
//! so the arithmetic, and with it every run, is the same on any number of cores.

use burn::tensor::Tensor;

use super::Problem;
use super::design::Batch;
use super::terms::Terms;
use crate::network::{Net, tensor, values};

/// Loss value, its terms (unweighted) and the gradient.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Weighted total.
    pub loss: f64,
    /// Unweighted terms, each the mean of its squared residuals (0 where a term is absent).
    pub terms: Terms<f64>,
    /// Gradient with respect to the whole parameter vector.
    pub gradient: Vec<f64>,
}

impl Problem {
    /// Loss terms, weighted loss and gradient at `x`.
    pub fn evaluate(&self, x: &[f64]) -> Evaluation {
        let [first, rest] = &self.halves;
        let (a, b) = rayon::join(|| self.evaluate_rows(first, x), || self.evaluate_rows(rest, x));
        let (ta, tb) = (a.terms.into_array(), b.terms.into_array());
        let terms = Terms::from_array(std::array::from_fn(|i| ta[i] + tb[i]));
        let gradient = a.gradient.iter().zip(&b.gradient).map(|(p, q)| p + q).collect();
        Evaluation {
            loss: a.loss + b.loss,
            terms,
            gradient,
        }
    }

    /// The share of batch `b` (one of the halves) in the loss, its terms and the gradient:
    /// each term's sum of squares over the rows of `b` divided by the term's row count in the
    /// whole batch.
    pub(super) fn evaluate_rows(&self, b: &Batch, x: &[f64]) -> Evaluation {
        let np = self.shape.parameters();
        let prec = self.settings.precision;
        let net = Net::new(&self.shape, &x[..np], &self.device, prec);
        let extra = (self.extra_len > 0)
            .then(|| tensor(x[np..].to_vec(), [self.extra_len, 1], &self.device, prec).require_grad());
        let out = net.forward(&b.inputs);
        let residuals = self.residuals(b, &out, extra.as_ref());
        // The PDE terms' rows are split between the halves; every other term lies in one.
        let pde_rows = Terms {
            momentum: Some(self.batch.n_interior),
            continuity: Some(self.batch.n_interior),
            ..Terms::splat(None)
        };
        let weights = self.settings.weights.into_array();
        let mut total: Option<Tensor<1>> = None;
        let mut values_out = [0.0; 7];
        for (i, (r, rows)) in residuals
            .into_array()
            .into_iter()
            .zip(pde_rows.into_array())
            .enumerate()
        {
            let Some(r) = r else { continue };
            let [own_rows, cols] = r.dims();
            let count = rows.unwrap_or(own_rows) * cols;
            let sq = r.square().sum().mul_scalar(1.0 / count as f64);
            values_out[i] = values(sq.clone())[0];
            let weighted = sq.mul_scalar(weights[i]);
            total = Some(match total {
                Some(s) => s + weighted,
                None => weighted,
            });
        }
        let total = total.expect("each half holds the rows of some term");
        let loss = values(total.clone())[0];
        let grads = total.backward();
        let mut gradient = net.gradient(&grads);
        if let Some(e) = &extra {
            let dims = e.dims();
            gradient.extend(e.grad(&grads).map(values).unwrap_or_else(|| vec![0.0; dims[0]]));
        }
        Evaluation {
            loss,
            terms: Terms::from_array(values_out),
            gradient,
        }
    }
}
