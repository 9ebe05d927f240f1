//! A problem in words ([`Problem::describe_start`]): what `hemopinn invert` prints as training
//! begins.

use std::fmt::Write as _;

use super::Problem;

impl Problem {
    /// Two lines: the patient, the mode and the problem's size; the loss and its terms at `x0`,
    /// iteration `done`.
    pub fn describe_start(&self, x0: &[f64], done: usize) -> [String; 2] {
        let p = self.patient();
        let what = format!(
            "patient {}: {:.1} y, HR {:.1} bpm, cfPWV {:.2} m/s, cuff {:.1}/{:.1} mmHg; mode {:?}; {} parameters; {} points",
            p.id,
            p.age_years,
            p.heart_rate_bpm,
            p.cfpwv_m_s,
            p.cuff_sbp_mmhg,
            p.cuff_dbp_mmhg,
            self.mode,
            self.parameters(),
            self.points()
        );
        let e0 = self.evaluate(x0);
        let mut loss = format!("iteration {done}: loss {:.4e} =", e0.loss);
        for (name, v) in e0.terms.named() {
            write!(loss, " {name} {v:.3e}").expect("writing to a String");
        }
        [what, loss]
    }
}
