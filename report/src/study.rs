//! The study's figures: `correlation.png` (each method's estimate against the truth) and
//! `bland_altman.png` (the PINN's, or in a classical-only study the baseline's, difference from
//! the truth with its bias and 1.96 SD limits).

use std::path::Path;

use hemopinn_plot::{Result, ScatterPanel, scatter_png};
use hemopinn_train::study::{Agreement, Estimate, SubjectResult};

/// Writes `correlation.png` and `bland_altman.png` into `out`.
pub fn study_figures(results: &[SubjectResult], out: &Path) -> Result<()> {
    type Get = fn(&Estimate) -> f64;
    type Truth = fn(&SubjectResult) -> f64;
    let quantities: [(&str, Get, Truth); 2] = [
        ("CO, L/min", |e| e.co_l_min, |r| r.true_co_l_min),
        ("cSBP, mmHg", |e| e.csbp_mmhg, |r| r.true_csbp_mmhg),
    ];
    let with_pinn = results.iter().all(|r| r.pinn.is_some());
    type Of = fn(&SubjectResult) -> &Estimate;
    let mut methods: Vec<(&str, Of)> = vec![];
    if with_pinn {
        methods.push(("PINN", |r| r.pinn.as_ref().expect("checked: every subject has one")));
    }
    methods.push(("classical", |r| &r.classical));
    let (main, main_of) = methods[0];
    let mut corr = vec![];
    let mut ba = vec![];
    for (name, get, truth) in quantities {
        corr.push(ScatterPanel {
            title: format!("{name}: estimate against truth"),
            x_label: format!("true {name}"),
            y_label: format!("estimated {name}"),
            series: methods
                .iter()
                .map(|&(m, of)| (m.into(), results.iter().map(|r| (truth(r), get(of(r)))).collect()))
                .collect(),
            identity: true,
            hlines: vec![],
        });
        let est: Vec<f64> = results.iter().map(|r| get(main_of(r))).collect();
        let tru: Vec<f64> = results.iter().map(truth).collect();
        let a = Agreement::of(&est, &tru);
        ba.push(ScatterPanel {
            title: format!("{name}: Bland-Altman ({main}; bias and 1.96 SD limits)"),
            x_label: format!("mean of {main} and truth, {name}"),
            y_label: format!("{main} - truth, {name}"),
            series: vec![(
                main.into(),
                est.iter().zip(&tru).map(|(&e, &t)| (0.5 * (t + e), e - t)).collect(),
            )],
            identity: false,
            hlines: vec![a.bias, a.loa_low, a.loa_high],
        });
    }
    scatter_png(&out.join("correlation.png"), &corr)?;
    scatter_png(&out.join("bland_altman.png"), &ba)?;
    Ok(())
}
