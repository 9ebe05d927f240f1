//! The model card: what a frozen model's answer is worth, for whoever deploys it. The
//! estimates with their 90% credible intervals, the fit to the cuff, and every check the
//! answer passed or failed, each with its figure and its limit. Training builds it from the
//! run's summary (`hemopinn_train::run_dir::Summary::card`); `model.json` and the
//! safetensors metadata carry it; `hemopinn eval --summary` shows it.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// One estimated quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The answer (the posterior mode).
    pub value: f64,
    /// The 90% credible interval [low, high]; absent where none was computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_90: Option<[f64; 2]>,
    /// Whether the quantity was learned (false: fixed at a known value, e.g. lambda_RT and
    /// lambda_CT in validation mode).
    pub learned: bool,
}

/// The answer's cuff pressures against the reading it was fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CuffFit {
    /// The reading, SBP and DBP, mmHg.
    pub reading_mmhg: [f64; 2],
    /// The model's cuff SBP and DBP, mmHg.
    pub model_mmhg: [f64; 2],
    /// Largest |model - reading| of SBP and DBP, mmHg.
    pub misfit_mmhg: f64,
    /// The misfit above which the answer is flagged, mmHg.
    pub limit_mmhg: f64,
}

/// The answer's radial beat against a recorded radial waveform (clinical mode with one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RadialFit {
    /// RMS of the model's calibrated beat minus the recorded one over the compared phases,
    /// mmHg.
    pub rms_mmhg: f64,
    /// The SD each compared phase was weighted by, mmHg (the stated uncertainty).
    pub sd_mmhg: f64,
    /// The model time of the recording's first sample (the fitted delay), s.
    pub delay_s: f64,
}

/// One check of the answer: a figure against its limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// What was checked (e.g. `mass conservation`).
    pub name: String,
    /// Whether the figure is within the limit.
    pub passed: bool,
    /// The figure.
    pub figure: f64,
    /// Its limit.
    pub limit: f64,
    /// Unit of figure and limit (`mmHg`, `fraction`, `ratio`).
    pub unit: String,
    /// Where or what the figure is (e.g. `worst at vessel 7`).
    pub detail: String,
}

/// The card of one frozen model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Card {
    /// What was learned (`clinical`: lambda_u, lambda_RT and lambda_CT; `validation`:
    /// lambda_u with the Windkessels known).
    pub mode: String,
    /// Whether every check passed: only a trusted answer should be used.
    pub trusted: bool,
    /// Cardiac output, L/min.
    pub cardiac_output_l_min: Estimate,
    /// Central (aortic root) systolic pressure, mmHg.
    pub central_sbp_mmhg: Estimate,
    /// Inflow multiplier.
    pub lambda_u: Estimate,
    /// Terminal resistance multiplier.
    pub lambda_rt: Estimate,
    /// Terminal compliance multiplier.
    pub lambda_ct: Estimate,
    /// The fit to the cuff.
    pub cuff: CuffFit,
    /// The fit to the radial waveform; absent when the patient had none (or it was left out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial: Option<RadialFit>,
    /// The checks, in the order they are shown.
    pub checks: Vec<Check>,
    /// Warnings a user must read (e.g. a reading the model cannot reach within the prior).
    pub warnings: Vec<String>,
}

impl Card {
    /// The card as text for people: one line per estimate and per check, then the verdict.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let est = |e: &Estimate, digits: usize| {
            let interval = match (e.learned, e.interval_90) {
                (true, Some([lo, hi])) => format!("90% interval {lo:.digits$} - {hi:.digits$}"),
                (true, None) => "no interval computed".into(),
                (false, _) => "known, not estimated".into(),
            };
            format!("{:>9.digits$}   {interval}", e.value)
        };
        let _ = writeln!(s, "mode               {}", self.mode);
        let _ = writeln!(s, "cardiac output     {} L/min", est(&self.cardiac_output_l_min, 2));
        let _ = writeln!(s, "central SBP        {} mmHg", est(&self.central_sbp_mmhg, 1));
        let _ = writeln!(s, "lambda_u           {}", est(&self.lambda_u, 3));
        let _ = writeln!(s, "lambda_RT          {}", est(&self.lambda_rt, 3));
        let _ = writeln!(s, "lambda_CT          {}", est(&self.lambda_ct, 3));
        let c = &self.cuff;
        let _ = writeln!(
            s,
            "cuff fit           model {:.1}/{:.1} mmHg against the reading {:.1}/{:.1}: misfit {:.2} mmHg (limit {:.1})",
            c.model_mmhg[0], c.model_mmhg[1], c.reading_mmhg[0], c.reading_mmhg[1], c.misfit_mmhg, c.limit_mmhg
        );
        if let Some(r) = &self.radial {
            let _ = writeln!(
                s,
                "radial fit         calibrated beat RMS misfit {:.2} mmHg (each phase weighted by SD {:.1}), delay {:.3} s",
                r.rms_mmhg, r.sd_mmhg, r.delay_s
            );
        }
        for k in &self.checks {
            let _ = writeln!(
                s,
                "check  {:<28} {:<6} {} (limit {}; {})",
                k.name,
                if k.passed { "passed" } else { "FAILED" },
                figure(k.figure, &k.unit),
                figure(k.limit, &k.unit),
                k.detail
            );
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        let _ = writeln!(
            s,
            "verdict            {}",
            if self.trusted && self.warnings.is_empty() {
                "TRUSTED: the answer passed every check"
            } else if self.trusted {
                "TRUSTED as a solution of its equations, but read the warnings above"
            } else {
                "NOT TRUSTED: a check failed; do not use these numbers"
            }
        );
        s
    }
}

/// A figure with its unit, fractions as percentages.
fn figure(v: f64, unit: &str) -> String {
    match unit {
        "fraction" => format!("{:.3}%", 100.0 * v),
        "mmHg" => format!("{v:.2} mmHg"),
        _ => format!("{v:.2}"),
    }
}

/// An example card (`passed`: its one check and the verdict), for tests.
#[cfg(test)]
pub(crate) fn example(passed: bool) -> Card {
    let e = |value: f64, learned: bool| Estimate {
        value,
        interval_90: learned.then_some([value * 0.9, value * 1.1]),
        learned,
    };
    Card {
        mode: "clinical".into(),
        trusted: passed,
        cardiac_output_l_min: e(5.1, true),
        central_sbp_mmhg: e(118.0, true),
        lambda_u: e(1.02, true),
        lambda_rt: e(1.1, false),
        lambda_ct: e(0.9, true),
        cuff: CuffFit {
            reading_mmhg: [120.0, 80.0],
            model_mmhg: [119.5, 80.2],
            misfit_mmhg: 0.5,
            limit_mmhg: 8.0,
        },
        radial: Some(RadialFit {
            rms_mmhg: 0.84,
            sd_mmhg: 2.0,
            delay_s: 0.315,
        }),
        checks: vec![Check {
            name: "mass conservation".into(),
            passed,
            figure: 0.0012,
            limit: 0.005,
            unit: "fraction".into(),
            detail: "worst at vessel 7".into(),
        }],
        warnings: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_text_shows_intervals_checks_and_the_verdict() {
        let t = example(true).text();
        assert!(t.contains("5.10   90% interval 4.59 - 5.61 L/min"), "{t}");
        assert!(t.contains("1.100   known, not estimated"), "{t}");
        assert!(t.contains("passed 0.120% (limit 0.500%; worst at vessel 7)"), "{t}");
        assert!(t.contains("misfit 0.50 mmHg (limit 8.0)"), "{t}");
        assert!(
            t.contains("beat RMS misfit 0.84 mmHg (each phase weighted by SD 2.0), delay 0.315 s"),
            "{t}"
        );
        assert!(t.contains("TRUSTED"), "{t}");
        let t = example(false).text();
        assert!(t.contains("FAILED") && t.contains("NOT TRUSTED"), "{t}");
    }

    #[test]
    fn a_card_round_trips_through_json() {
        let c = example(true);
        let back: Card = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        // A cuff-only card has no radial field, and reads back as such.
        let cuff_only = Card { radial: None, ..c };
        let json = serde_json::to_string(&cuff_only).unwrap();
        assert!(
            !json.contains("radial") && !cuff_only.text().contains("radial fit"),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<Card>(&json).unwrap(), cuff_only);
    }
}
