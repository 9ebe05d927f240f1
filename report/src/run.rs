//! A PINN run's figures: `convergence.png` ([`convergence_png`]) and `waveforms.png`
//! ([`waveforms_png`]: the fields, the forward re-solve, the cuff reading and the central
//! pressure's 90% interval).

use std::path::Path;

use hemopinn_models::units::pa_to_mmhg;
use hemopinn_plot::{Band, Marker, Panel, PlotError, Result, Series, panels_png};
use hemopinn_train::problem::Terms;
use hemopinn_train::run_dir::Finished;
use hemopinn_train::trainer::Record;

/// `convergence.png`: every loss term (log10) and CO over the iterations of `records`.
pub fn convergence_png(records: &[Record], path: &Path) -> Result<()> {
    let it: Vec<f64> = records.iter().map(|r| r.iteration as f64).collect();
    let log = |f: &dyn Fn(&Record) -> f64| records.iter().map(|r| f(r).max(1e-30).log10()).collect::<Vec<_>>();
    let mut series = vec![Series {
        dashed_as: None,
        label: "total".into(),
        x: &it,
        y: log(&|r| r.loss),
    }];
    for (k, name) in Terms::<f64>::NAMES.iter().enumerate() {
        if records.iter().any(|r| r.terms.into_array()[k] > 0.0) {
            series.push(Series {
                dashed_as: None,
                label: (*name).into(),
                x: &it,
                y: log(&|r| r.terms.into_array()[k]),
            });
        }
    }
    let co = Series {
        dashed_as: None,
        label: "CO".into(),
        x: &it,
        y: records.iter().map(|r| r.co_l_min).collect(),
    };
    panels_png(
        path,
        &[
            Panel {
                title: "Loss terms".into(),
                x_label: "iteration".into(),
                y_label: "log10 loss".into(),
                series,
                ..Panel::default()
            },
            Panel {
                title: "Cardiac output".into(),
                x_label: "iteration".into(),
                y_label: "CO, L/min".into(),
                series: vec![co],
                ..Panel::default()
            },
        ],
    )
}

/// Pressure and velocity over one cycle at the sites of `waveforms.csv`, with the forward
/// re-solve's pressure at its sites dashed (on top of the PINN's when the PINN is physical).
pub fn waveforms_png(f: &Finished, path: &Path) -> Result<()> {
    let w = &f.waveforms;
    if w.sites.is_empty() {
        return Err(PlotError {
            path: path.into(),
            reason: "no waveform sites to plot".into(),
        });
    }
    let series = |k: usize, scale: fn(f64) -> f64| {
        w.sites
            .iter()
            .map(|(site, v)| Series {
                label: (*site).into(),
                x: &w.times,
                y: v.iter().map(|f| scale(f[k])).collect(),
                dashed_as: None,
            })
            .collect::<Vec<_>>()
    };
    let mut pressure = series(1, pa_to_mmhg);
    let r = &f.resolve;
    for (site, forward, _) in &r.sites {
        if let Some(k) = w.sites.iter().position(|(s, _)| s == site) {
            pressure.push(Series {
                label: format!("{site} (forward re-solve)"),
                x: &r.times,
                y: forward.iter().map(|&p| pa_to_mmhg(p)).collect(),
                dashed_as: Some(k),
            });
        }
    }
    panels_png(
        path,
        &[
            Panel {
                title: "Pressure (PINN solid, forward solver at the PINN's parameters dashed)".into(),
                x_label: "t, s".into(),
                y_label: "P, mmHg".into(),
                series: pressure,
                markers: reading(f).into_iter().collect(),
                bands: central_band(f).into_iter().collect(),
            },
            Panel {
                title: "Velocity (PINN)".into(),
                x_label: "t, s".into(),
                y_label: "u, m/s".into(),
                series: series(0, |u| u),
                ..Panel::default()
            },
        ],
    )
}

/// The cuff reading as two markers on the cuff trace: SBP at the trace's peak, DBP at its foot.
fn reading(f: &Finished) -> Option<Marker> {
    let w = &f.waveforms;
    let k = w.sites.iter().position(|(s, _)| *s == "cuff")?;
    let p: Vec<f64> = w.sites[k].1.iter().map(|v| pa_to_mmhg(v[1])).collect();
    let at = |better: fn(f64, f64) -> bool| (0..p.len()).reduce(|a, b| if better(p[b], p[a]) { b } else { a });
    let (peak, foot) = (at(|a, b| a > b)?, at(|a, b| a < b)?);
    let patient = &f.summary.patient;
    Some(Marker {
        label: format!(
            "cuff reading {:.0}/{:.0} mmHg",
            patient.cuff_sbp_mmhg, patient.cuff_dbp_mmhg
        ),
        points: vec![
            (w.times[peak], patient.cuff_sbp_mmhg),
            (w.times[foot], patient.cuff_dbp_mmhg),
        ],
        colour_of: k,
    })
}

/// The 90% credible interval of central SBP as a band, in the aortic root's colour, when the
/// posterior gives one (clinical mode).
fn central_band(f: &Finished) -> Option<Band> {
    let u = f.summary.uncertainty.as_ref()?;
    let k = f.waveforms.sites.iter().position(|(s, _)| *s == "aortic_root")?;
    let i = &u.central_sbp_mmhg;
    (i.high > i.low).then(|| Band {
        label: format!("central SBP 90% interval {:.0}-{:.0} mmHg", i.low, i.high),
        low: i.low,
        high: i.high,
        colour_of: k,
    })
}
