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
use crate::network::{Net, Outputs, tensor, values};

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
        a.plus(b)
    }

    /// The share of batch `b` (one of the halves) in the loss, its terms and the gradient:
    /// each term's sum of squares over the rows of `b` divided by the term's row count in the
    /// whole batch.
    pub(super) fn evaluate_rows(&self, b: &Batch, x: &[f64]) -> Evaluation {
        let np = self.shape.parameters();
        let prec = self.settings.precision;
        let net = Net::new(&self.shape, &x[..np], &self.device, prec);
        let extra = self.extra_leaf(x);
        let out = net.forward(&b.inputs);
        let share = self.share(b, &out, extra.as_ref());
        let [(loss, terms)] = read(std::slice::from_ref(&share)).try_into().expect("one share read");
        let grads = share.total.backward();
        let mut gradient = net.gradient(&grads);
        gradient.extend(self.extra_gradient(extra.as_ref(), &grads));
        Evaluation { loss, terms, gradient }
    }

    /// The tracked tensor of the parameters after the network's (physics thetas and outlet
    /// flow coefficients), none when there are none.
    pub(super) fn extra_leaf(&self, x: &[f64]) -> Option<Tensor<2>> {
        let np = self.shape.parameters();
        (self.extra_len > 0).then(|| {
            tensor(
                x[np..].to_vec(),
                [self.extra_len, 1],
                &self.device,
                self.settings.precision,
            )
            .require_grad()
        })
    }

    /// The gradient of the parameters after the network's from `grads`.
    pub(super) fn extra_gradient(&self, extra: Option<&Tensor<2>>, grads: &burn::tensor::Gradients) -> Vec<f64> {
        extra.map_or_else(Vec::new, |e| {
            let dims = e.dims();
            e.grad(grads).map(values).unwrap_or_else(|| vec![0.0; dims[0]])
        })
    }

    /// The share of batch `b` in the loss as tensors, from the network's outputs `out` there:
    /// the weighted total and each term's (unweighted) share, none where `b` holds no rows
    /// of the term.
    pub(super) fn share(&self, b: &Batch, out: &Outputs, extra: Option<&Tensor<2>>) -> Share {
        let residuals = self.residuals(b, out, extra);
        // The PDE terms' rows are split between the halves; every other term lies in one.
        let pde_rows = Terms {
            momentum: Some(self.batch.n_interior),
            continuity: Some(self.batch.n_interior),
            ..Terms::splat(None)
        };
        let weights = self.settings.weights.into_array();
        let mut total: Option<Tensor<1>> = None;
        let mut terms: [Option<Tensor<1>>; 7] = Default::default();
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
            terms[i] = Some(sq.clone());
            let weighted = sq.mul_scalar(weights[i]);
            total = Some(match total {
                Some(s) => s + weighted,
                None => weighted,
            });
        }
        Share {
            total: total.expect("each half holds the rows of some term"),
            terms,
        }
    }
}

impl Evaluation {
    /// The evaluation of two parts of one batch that together hold each row once (the
    /// halves): their losses, terms and gradients added.
    pub(super) fn plus(self, other: Evaluation) -> Evaluation {
        let (ta, tb) = (self.terms.into_array(), other.terms.into_array());
        Evaluation {
            loss: self.loss + other.loss,
            terms: Terms::from_array(std::array::from_fn(|i| ta[i] + tb[i])),
            gradient: self.gradient.iter().zip(&other.gradient).map(|(p, q)| p + q).collect(),
        }
    }
}

/// Each share's weighted total and unweighted terms (0 where the share has none), read from
/// the device in one transfer.
pub(super) fn read(shares: &[Share]) -> Vec<(f64, Terms<f64>)> {
    let scalars: Vec<Tensor<1>> = shares
        .iter()
        .flat_map(|s| std::iter::once(&s.total).chain(s.terms.iter().flatten()))
        .map(|t| t.clone().detach())
        .collect();
    let mut read = values(Tensor::cat(scalars, 0)).into_iter();
    let mut next = || read.next().expect("one value per tensor read");
    shares
        .iter()
        .map(|s| {
            let loss = next();
            let terms = s.terms.each_ref().map(|t| if t.is_some() { next() } else { 0.0 });
            (loss, Terms::from_array(terms))
        })
        .collect()
}

/// A batch's share in the loss as tensors ([`Problem::share`]).
pub(super) struct Share {
    /// The weighted sum of the terms' shares.
    pub(super) total: Tensor<1>,
    /// Each term's unweighted share, in [`Terms`]' order; none where the batch has no rows.
    pub(super) terms: [Option<Tensor<1>>; 7],
}
