//! The loss of a problem at a parameter vector: its terms and its gradient.

use burn::tensor::Tensor;

use super::Problem;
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
        let np = self.shape.parameters();
        let prec = self.settings.precision;
        let net = Net::new(&self.shape, &x[..np], &self.device, prec);
        let extra = (self.extra_len > 0)
            .then(|| tensor(x[np..].to_vec(), [self.extra_len, 1], &self.device, prec).require_grad());
        let out = net.forward(&self.batch.inputs);
        let residuals = self.residuals(&out, extra.as_ref()).into_array();
        let weights = self.settings.weights.into_array();
        let mut total: Option<Tensor<1>> = None;
        let mut values_out = [0.0; 7];
        for (i, r) in residuals.into_iter().enumerate() {
            let Some(r) = r else { continue };
            let sq = r.square().mean();
            values_out[i] = values(sq.clone())[0];
            let weighted = sq.mul_scalar(weights[i]);
            total = Some(match total {
                Some(s) => s + weighted,
                None => weighted,
            });
        }
        let total = total.expect("momentum and continuity are always present");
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
