//! Prescribed inflow Q(t) at the network inlet: one period, repeated.
//!
//! Tabulated waveforms are interpolated linearly between samples, as openBF does with its inlet
//! files (a researcher comparing with openBF expects the same waveform); the integral over a
//! period is then exactly the trapezoidal sum of the samples. Smooth analytic waveforms
//! (a Fourier series) are offered for convergence studies.

use crate::TreeError;

/// A periodic volumetric inflow Q(t), m^3/s.
#[derive(Debug, Clone, PartialEq)]
pub struct Inflow {
    period_s: f64,
    shape: Shape,
}

#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// Samples over [0, T]; first at t = 0, last at t = T (equal to the first).
    Table { t_s: Vec<f64>, q_m3_s: Vec<f64> },
    /// Q(t) = mean + sum_k (a_k cos(k w t) + b_k sin(k w t)).
    Fourier { mean: f64, cos: Vec<f64>, sin: Vec<f64> },
}

impl Inflow {
    /// A tabulated period. `t_s` must start at 0 and increase strictly; its last value is the
    /// period T, and the last flow value must equal the first (the waveform is periodic).
    pub fn from_samples(origin: &str, t_s: Vec<f64>, q_m3_s: Vec<f64>) -> Result<Self, TreeError> {
        let err = |message: String| TreeError::Inflow {
            origin: origin.to_string(),
            message,
        };
        if t_s.len() != q_m3_s.len() {
            return Err(err("time and flow columns differ in length".into()));
        }
        if t_s.len() < 3 {
            return Err(err(format!("needs at least 3 rows, found {}", t_s.len())));
        }
        for (i, (&t, &q)) in t_s.iter().zip(&q_m3_s).enumerate() {
            if !t.is_finite() || !q.is_finite() {
                return Err(err(format!("row {}: non-finite value (t = {t}, q = {q})", i + 1)));
            }
        }
        if t_s[0] != 0.0 {
            return Err(err(format!("first time must be 0, found {}", t_s[0])));
        }
        for i in 1..t_s.len() {
            if t_s[i] <= t_s[i - 1] {
                return Err(err(format!(
                    "time column is not strictly increasing at row {} (t = {} after {}); rows must be sorted by time",
                    i + 1,
                    t_s[i],
                    t_s[i - 1]
                )));
            }
        }
        let (q0, qn) = (q_m3_s[0], q_m3_s[q_m3_s.len() - 1]);
        let scale = q_m3_s
            .iter()
            .fold(0.0_f64, |m, q| m.max(q.abs()))
            .max(f64::MIN_POSITIVE);
        if (q0 - qn).abs() > 1e-9 * scale {
            return Err(err(format!(
                "last row (t = T) must repeat the first flow value for a periodic waveform: {qn} != {q0}"
            )));
        }
        let period_s = t_s[t_s.len() - 1];
        Ok(Self {
            period_s,
            shape: Shape::Table { t_s, q_m3_s },
        })
    }

    /// Parses a CSV file with header `t_s,q_m3_s` (see [`Inflow::from_samples`]).
    pub fn from_csv(origin: &str, text: &str) -> Result<Self, TreeError> {
        let err = |message: String| TreeError::Inflow {
            origin: origin.to_string(),
            message,
        };
        let (t, q) = crate::columns::two_columns(text, ["t_s", "q_m3_s"], "inflow").map_err(err)?;
        Self::from_samples(origin, t, q)
    }

    /// A smooth waveform `mean + sum_k a_k cos(k w t) + b_k sin(k w t)`, w = 2 pi / T.
    pub fn fourier(period_s: f64, mean_m3_s: f64, cos: Vec<f64>, sin: Vec<f64>) -> Self {
        Self {
            period_s,
            shape: Shape::Fourier {
                mean: mean_m3_s,
                cos,
                sin,
            },
        }
    }

    /// Period T, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Q(t), m^3/s, for any t (periodic extension).
    pub fn at(&self, t: f64) -> f64 {
        let tau = t.rem_euclid(self.period_s);
        match &self.shape {
            Shape::Table { t_s, q_m3_s } => {
                let k = t_s.partition_point(|&ti| ti <= tau).clamp(1, t_s.len() - 1);
                let (t0, t1) = (t_s[k - 1], t_s[k]);
                let w = (tau - t0) / (t1 - t0);
                q_m3_s[k - 1] + w * (q_m3_s[k] - q_m3_s[k - 1])
            }
            Shape::Fourier { mean, cos, sin } => {
                let w = 2.0 * std::f64::consts::PI / self.period_s;
                let mut q = *mean;
                for (k, (a, b)) in cos.iter().zip(sin).enumerate() {
                    let phase = (k + 1) as f64 * w * t;
                    q += a * phase.cos() + b * phase.sin();
                }
                q
            }
        }
    }

    /// Volume delivered over one period, m^3 (exact for both shapes).
    pub fn stroke_volume_m3(&self) -> f64 {
        match &self.shape {
            Shape::Table { t_s, q_m3_s } => t_s
                .windows(2)
                .zip(q_m3_s.windows(2))
                .map(|(t, q)| 0.5 * (t[1] - t[0]) * (q[0] + q[1]))
                .sum(),
            Shape::Fourier { mean, .. } => mean * self.period_s,
        }
    }

    /// Mean flow over a period, m^3/s.
    pub fn mean_m3_s(&self) -> f64 {
        self.stroke_volume_m3() / self.period_s
    }

    /// The same waveform with every flow value multiplied by `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        let shape = match &self.shape {
            Shape::Table { t_s, q_m3_s } => Shape::Table {
                t_s: t_s.clone(),
                q_m3_s: q_m3_s.iter().map(|q| q * factor).collect(),
            },
            Shape::Fourier { mean, cos, sin } => Shape::Fourier {
                mean: mean * factor,
                cos: cos.iter().map(|a| a * factor).collect(),
                sin: sin.iter().map(|b| b * factor).collect(),
            },
        };
        Self {
            period_s: self.period_s,
            shape,
        }
    }

    /// The RMS of the flow about its mean over a cycle, m^3/s (4096 samples): the scale of the
    /// pulse, which a lumped outlet's wave correction follows.
    pub fn pulse_rms_m3_s(&self) -> f64 {
        let m = 4096;
        let mean = self.mean_m3_s();
        let ss: f64 = (0..m)
            .map(|i| (self.at(self.period_s * i as f64 / m as f64) - mean).powi(2))
            .sum();
        (ss / m as f64).sqrt()
    }

    /// The waveform as a small-amplitude perturbation of its mean:
    /// `Q_mean + fraction (Q(t) - Q_mean)` (used to compare with linear theory).
    pub fn with_pulsatility(&self, fraction: f64) -> Self {
        let mean = self.mean_m3_s();
        let shape = match &self.shape {
            Shape::Table { t_s, q_m3_s } => Shape::Table {
                t_s: t_s.clone(),
                q_m3_s: q_m3_s.iter().map(|q| mean + fraction * (q - mean)).collect(),
            },
            Shape::Fourier { mean, cos, sin } => Shape::Fourier {
                mean: *mean,
                cos: cos.iter().map(|a| a * fraction).collect(),
                sin: sin.iter().map(|b| b * fraction).collect(),
            },
        };
        Self {
            period_s: self.period_s,
            shape,
        }
    }

    /// The samples of a tabulated waveform (None for an analytic one).
    pub fn samples(&self) -> Option<(&[f64], &[f64])> {
        match &self.shape {
            Shape::Table { t_s, q_m3_s } => Some((t_s, q_m3_s)),
            Shape::Fourier { .. } => None,
        }
    }

    /// Writes the waveform as CSV `t_s,q_m3_s` (tabulated waveforms only).
    pub fn to_csv(&self) -> Option<String> {
        let (t, q) = self.samples()?;
        let mut s = String::from("t_s,q_m3_s\n");
        for (t, q) in t.iter().zip(q) {
            s.push_str(&format!("{t:?},{q:?}\n"));
        }
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_integrates_exactly() {
        let f = Inflow::from_samples("t", vec![0.0, 0.25, 0.5, 1.0], vec![0.0, 2.0, 1.0, 0.0]).unwrap();
        assert_eq!(f.at(0.125), 1.0);
        assert_eq!(f.at(1.125), 1.0);
        assert!((f.stroke_volume_m3() - (0.25 + 0.375 + 0.25)).abs() < 1e-15);
    }

    #[test]
    fn non_monotone_time_is_rejected_with_row() {
        let e = Inflow::from_csv("bad.csv", "t_s,q_m3_s\n0,0\n0.5,1\n0.4,1\n1,0\n").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("bad.csv") && msg.contains("row 3") && msg.contains("strictly increasing"),
            "{msg}"
        );
    }

    #[test]
    fn bad_number_names_the_line() {
        let e = Inflow::from_csv("x.csv", "t_s,q_m3_s\n0,0\n0.5,abc\n1,0\n").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }

    #[test]
    fn fourier_mean_is_exact() {
        let f = Inflow::fourier(0.8, 1e-4, vec![1e-4, 2e-5], vec![0.0, 1e-5]);
        let n = 4000;
        let avg: f64 = (0..n).map(|i| f.at(0.8 * i as f64 / n as f64)).sum::<f64>() / n as f64;
        assert!((avg - f.mean_m3_s()).abs() < 1e-15);
    }
}
