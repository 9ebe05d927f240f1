//! Several problems evaluated at once ([`Problem::evaluate_together`]): P patients' networks
//! as one batched network ([`Nets`]) per half of their designs, each half's loss the sum of
//! the P patients' shares, one backward pass per half. A patient's share is built by the
//! same operations as in [`Problem::evaluate`], so on the CPU backend each patient's loss,
//! terms and gradient are its own evaluation's, to the bit, whichever patients it is
//! evaluated with.

use burn::tensor::Tensor;

use super::Problem;
use super::evaluate::{Evaluation, Share, read};
use crate::network::Nets;

impl Problem {
    /// The loss, terms and gradient of each `(problem, x)` of `jobs`, as
    /// [`Problem::evaluate`] gives them: problems of one network shape, precision, backend
    /// and design size share one batched graph, other problems are evaluated in graphs of
    /// their own kind. Results are in the jobs' order.
    pub fn evaluate_together(jobs: &[(&Problem, &[f64])]) -> Vec<Evaluation> {
        let mut results: Vec<Option<Evaluation>> = vec![None; jobs.len()];
        let mut left: Vec<usize> = (0..jobs.len()).collect();
        while let Some(&first) = left.first() {
            let (group, rest): (Vec<usize>, Vec<usize>) =
                left.iter().partition(|&&j| jobs[j].0.batches_with(jobs[first].0));
            let members: Vec<(&Problem, &[f64])> = group.iter().map(|&j| jobs[j]).collect();
            for (j, e) in group.into_iter().zip(evaluate_group(&members)) {
                results[j] = Some(e);
            }
            left = rest;
        }
        results
            .into_iter()
            .map(|r| r.expect("every job is in a group"))
            .collect()
    }

    /// Whether this problem and `other` can share one batched graph: the same network shape,
    /// precision and backend, and halves of the same sizes.
    fn batches_with(&self, other: &Problem) -> bool {
        let rows = |p: &Problem| p.halves.each_ref().map(|h| h.inputs.len());
        self.shape == other.shape
            && self.settings.precision == other.settings.precision
            && self.settings.backend == other.settings.backend
            && rows(self) == rows(other)
    }
}

/// The evaluations of one group of jobs that batch together: each half on its own graph
/// (the two side by side on rayon's pool, as [`Problem::evaluate`] does), then the halves'
/// shares added.
fn evaluate_group(jobs: &[(&Problem, &[f64])]) -> Vec<Evaluation> {
    let (a, b) = rayon::join(|| evaluate_half(jobs, 0), || evaluate_half(jobs, 1));
    a.into_iter().zip(b).map(|(a, b)| a.plus(b)).collect()
}

/// Every job's share of half `h` of its design: one batched network over the jobs, the sum
/// of their shares as the graph's loss, one backward pass, and every value read in one
/// transfer.
fn evaluate_half(jobs: &[(&Problem, &[f64])], h: usize) -> Vec<Evaluation> {
    let lead = jobs[0].0;
    let np = lead.shape.parameters();
    let thetas: Vec<&[f64]> = jobs.iter().map(|(_, x)| &x[..np]).collect();
    let nets = Nets::new(&lead.shape, &thetas, &lead.device, lead.settings.precision);
    let extras: Vec<Option<Tensor<2>>> = jobs.iter().map(|(p, x)| p.extra_leaf(x)).collect();
    let inputs: Vec<_> = jobs.iter().map(|(p, _)| &p.halves[h].inputs).collect();
    let outs = nets.forward(&inputs);
    let shares: Vec<Share> = jobs
        .iter()
        .zip(&outs)
        .zip(&extras)
        .map(|(((p, _), out), extra)| p.share(&p.halves[h], out, extra.as_ref()))
        .collect();
    let read_back = read(&shares);
    let total = shares
        .into_iter()
        .map(|s| s.total)
        .reduce(|a, b| a + b)
        .expect("at least one job");
    let grads = total.backward();
    jobs.iter()
        .zip(&extras)
        .zip(nets.gradients(&grads))
        .zip(read_back)
        .map(|((((p, _), extra), mut gradient), (loss, terms))| {
            gradient.extend(p.extra_gradient(extra.as_ref(), &grads));
            Evaluation { loss, terms, gradient }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use hemopinn_models::patient::Patient;

    use super::super::{Mode, Problem, Settings, parity::perturbed};
    use crate::network::Precision;

    /// Four patients, two modes and two design sizes evaluated together give each one's own
    /// evaluation to the bit, in both precisions: loss, every term and the gradient.
    #[test]
    fn problems_together_are_each_problem_alone_to_the_bit() {
        let base = Patient::default_patient();
        let older = Patient {
            id: "older".into(),
            age_years: 67.0,
            cuff_sbp_mmhg: 152.0,
            cuff_dbp_mmhg: 78.0,
            ..base.clone()
        };
        for precision in [Precision::F64, Precision::F32] {
            let settings = |interior_points| Settings {
                interior_points,
                boundary_times: 8,
                cuff_times: 8,
                outlet_harmonics: 2,
                precision,
                ..Settings::default()
            };
            let problems: Vec<Problem> = [
                (&base, Mode::Clinical, 24),
                (&older, Mode::Clinical, 24),
                (&older, Mode::Validation, 24),
                (&base, Mode::Clinical, 40),
            ]
            .into_iter()
            .map(|(patient, mode, n)| Problem::for_patient(patient, mode, settings(n)).unwrap().0)
            .collect();
            let xs: Vec<Vec<f64>> = problems
                .iter()
                .enumerate()
                .map(|(k, p)| perturbed(&p.initial(), 0.05, k as u64))
                .collect();
            let jobs: Vec<(&Problem, &[f64])> = problems.iter().zip(&xs).map(|(p, x)| (p, x.as_slice())).collect();
            let together = Problem::evaluate_together(&jobs);
            for ((p, x), t) in jobs.iter().zip(&together) {
                let alone = p.evaluate(x);
                let denser = p.settings.interior_points == 40;
                assert_eq!(
                    p.batches_with(jobs[0].0),
                    !denser,
                    "the denser design is a group of its own"
                );
                assert_eq!(
                    alone.loss.to_bits(),
                    t.loss.to_bits(),
                    "{precision} loss of {}",
                    p.patient_id
                );
                assert_eq!(alone.terms.into_array(), t.terms.into_array(), "{precision} terms");
                assert_eq!(
                    alone.gradient, t.gradient,
                    "{precision} gradient of {} ({:?})",
                    p.patient_id, p.mode
                );
            }
        }
    }
}
