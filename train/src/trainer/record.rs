//! What a training run reports of each iteration ([`Record`], a row of `history.csv`) and who
//! receives it ([`Monitor`]).

use serde::{Deserialize, Serialize};

use crate::problem::{Lambdas, Terms};

/// The optimiser of a stretch of the schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// The Rprop warm-up (the multipliers held at the prior).
    Rprop,
    /// SSBroyden2, in segments between design redraws.
    Ssbroyden,
}

impl Phase {
    /// Its name (as in `history.csv` and checkpoints).
    pub fn name(self) -> &'static str {
        match self {
            Self::Rprop => "rprop",
            Self::Ssbroyden => "ssbroyden",
        }
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One iteration's record (a row of `history.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Iteration, 1-based over the whole schedule.
    pub iteration: usize,
    /// The optimiser that made it.
    pub phase: Phase,
    /// Weighted loss.
    pub loss: f64,
    /// Unweighted loss terms.
    pub terms: Terms<f64>,
    /// Learned multipliers.
    pub lambdas: Lambdas,
    /// Cardiac output at this iterate, L/min.
    pub co_l_min: f64,
    /// Loss evaluations so far (line-search trials included).
    pub evaluations: usize,
    /// Wall time since the start of this run, s.
    pub wall_s: f64,
}

impl Record {
    /// CSV header matching [`Record::csv_row`].
    pub fn csv_header() -> String {
        let mut h = String::from("iteration,phase,loss");
        for t in Terms::<f64>::NAMES {
            h.push(',');
            h.push_str(t);
        }
        h.push_str(",lambda_u,lambda_rt,lambda_ct,co_l_min,evaluations,wall_s");
        h
    }

    /// One CSV row.
    pub fn csv_row(&self) -> String {
        let mut r = format!("{},{},{:e}", self.iteration, self.phase, self.loss);
        for t in self.terms.into_array() {
            r.push_str(&format!(",{t:e}"));
        }
        let l = self.lambdas;
        r.push_str(&format!(
            ",{},{},{},{},{},{:.3}",
            l.u, l.rt, l.ct, self.co_l_min, self.evaluations, self.wall_s
        ));
        r
    }
}

/// Receives every iteration; returning false stops the run (a checkpoint is the caller's).
pub trait Monitor {
    /// The record of the iteration just done and its parameters.
    fn iteration(&mut self, record: &Record, x: &[f64]) -> bool;
}

/// A monitor that records nothing and never stops the run.
#[derive(Debug, Default, Clone, Copy)]
pub struct Unmonitored;

impl Monitor for Unmonitored {
    fn iteration(&mut self, _: &Record, _: &[f64]) -> bool {
        true
    }
}
