//! What a user wants from a frozen model: the waveform at a site over one cycle, a vessel's
//! space-time field on a grid, and the clinical summary computed from the fields.

// Pa per mmHg, the models crate's (a test holds them equal), so that the runtime's summary and
// the training summary agree digit for digit.
use hemopinn_export::summary::PA_PER_MMHG;
use serde_json::json;

use crate::{Fields, Model, RuntimeError};

/// Uniform times over one cycle, s.
pub fn cycle_times(model: &Model, samples: usize) -> Vec<f64> {
    (0..samples)
        .map(|k| k as f64 * model.period_s() / samples as f64)
        .collect()
}

/// Fields at (vessel, xi) over one cycle.
pub fn waveform(model: &Model, vessel: usize, xi: f64, samples: usize) -> Result<Fields, RuntimeError> {
    let len = model.vessel(vessel)?.length_m;
    if !(0.0..=1.0).contains(&xi) {
        return Err(RuntimeError::Xi { xi });
    }
    let t = cycle_times(model, samples);
    model.evaluate(&vec![vessel; samples], &vec![xi * len; samples], &t)
}

/// A vessel's fields on an `nx` x `nt` grid (x fastest): returns (x, t, fields).
pub fn grid(model: &Model, vessel: usize, nx: usize, nt: usize) -> Result<(Vec<f64>, Vec<f64>, Fields), RuntimeError> {
    let len = model.vessel(vessel)?.length_m;
    let times = cycle_times(model, nt);
    let (mut xs, mut ts) = (Vec::with_capacity(nx * nt), Vec::with_capacity(nx * nt));
    for &t in &times {
        for i in 0..nx {
            xs.push((len * (i as f64 / (nx.max(2) - 1) as f64)).min(len));
            ts.push(t);
        }
    }
    let f = model.evaluate(&vec![vessel; xs.len()], &xs, &ts)?;
    Ok((xs, ts, f))
}

/// Fewest samples per cycle [`summary`] accepts (`hemopinn_export::summary`).
pub use hemopinn_export::summary::MIN_SUMMARY_SAMPLES;

/// CO, SV, central (aortic root) and cuff SBP/DBP/MAP from the fields, as JSON (mmHg, L/min,
/// ml), from `samples` (at least [`MIN_SUMMARY_SAMPLES`]) times over the cycle. CO and SV are
/// named `co_root_flow_l_min` and `sv_root_flow_ml`: they integrate the network's Q over the
/// cycle at the aortic root, whereas `summary.json`'s `co_l_min` and `sv_ml` are lambda_u
/// times the prior SV (the inflow the inlet condition imposes); the two differ by the inlet
/// residual (0.18% measured on a 600-iteration default run). `card` is the model's card
/// ([`Model::card`]: the training run's estimates with their 90% intervals, cuff fit and
/// checks; null in files before schema 1.2).
pub fn summary(model: &Model, samples: usize) -> Result<serde_json::Value, RuntimeError> {
    if samples < MIN_SUMMARY_SAMPLES {
        return Err(RuntimeError::Samples {
            samples,
            min: MIN_SUMMARY_SAMPLES,
        });
    }
    let site = |name: &'static str| {
        model
            .sites()
            .get(name)
            .copied()
            .ok_or_else(|| RuntimeError::UnknownSite {
                site: name,
                known: model.sites().keys().cloned().collect(),
            })
    };
    let pressures = |f: &Fields| {
        let sbp = f.p.iter().copied().fold(f64::MIN, f64::max) / PA_PER_MMHG;
        let dbp = f.p.iter().copied().fold(f64::MAX, f64::min) / PA_PER_MMHG;
        let map = f.p.iter().sum::<f64>() / f.p.len() as f64 / PA_PER_MMHG;
        json!({"sbp_mmhg": sbp, "dbp_mmhg": dbp, "map_mmhg": map, "pp_mmhg": sbp - dbp})
    };
    let (rv, rxi) = site("aortic_root")?;
    let root = waveform(model, rv, rxi, samples)?;
    let sv_m3 = root.q.iter().sum::<f64>() * model.period_s() / samples as f64;
    let hr = 60.0 / model.period_s();
    let (cv, cxi) = site("cuff")?;
    let cuff = waveform(model, cv, cxi, samples)?;
    Ok(json!({
        "co_root_flow_l_min": sv_m3 * 1e3 * hr,
        "sv_root_flow_ml": sv_m3 * 1e6,
        "hr_bpm": hr,
        "central": pressures(&root),
        "cuff": pressures(&cuff),
        "card": model.card(),
    }))
}

#[cfg(test)]
mod tests {
    #[test]
    fn mmhg_is_the_models_crates() {
        assert_eq!(super::PA_PER_MMHG, hemopinn_models::units::PA_PER_MMHG);
    }
}
