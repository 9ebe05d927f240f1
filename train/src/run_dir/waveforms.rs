//! The traces of a finished run: `waveforms.csv` (the network's fields over one cycle at the
//! [`WAVEFORM_SITES`]) and `resolve.csv` (the forward re-solve's pressure at the compared
//! sites against the network's, [`crate::check::ResolveTraces`]).

use std::fmt::Write as _;

use hemopinn_models::units::{m3s_to_mls, pa_to_mmhg};

use super::RunDir;
use crate::TrainError;
use crate::check::ResolveTraces;
use crate::problem::Problem;

/// The sites of `waveforms.csv`.
pub const WAVEFORM_SITES: [&str; 3] = ["aortic_root", "cuff", "radial"];

/// Samples per cycle of `waveforms.csv`.
pub const WAVEFORM_SAMPLES: usize = 256;

/// Fields over one cycle at the [`WAVEFORM_SITES`].
pub struct Waveforms {
    /// Sample times, s.
    pub times: Vec<f64>,
    /// Per site: its name and the fields u (m/s), P (Pa), A (m^2), Q (m^3/s) at each time.
    pub sites: Vec<(&'static str, Vec<[f64; 4]>)>,
}

impl RunDir {
    /// Writes `waveforms.csv`: the fields of the network at `x` over one cycle at the
    /// [`WAVEFORM_SITES`], [`WAVEFORM_SAMPLES`] times.
    pub fn write_waveforms(&self, problem: &Problem, x: &[f64]) -> Result<Waveforms, TrainError> {
        let tree = &problem.tree;
        let n = WAVEFORM_SAMPLES;
        let period = tree.inflow.period_s();
        let times: Vec<f64> = (0..n).map(|k| k as f64 * period / n as f64).collect();
        let mut csv = String::from("site,vessel_id,xi,t_s,p_mmhg,u_m_s,q_ml_s,a_m2\n");
        let mut sites = vec![];
        for site in WAVEFORM_SITES {
            let s = tree.site(site)?;
            let f = problem.fields(x, &vec![s.vessel; n], &vec![s.xi; n], &times);
            for (t, v) in times.iter().zip(&f) {
                writeln!(
                    csv,
                    "{site},{},{},{t:.6},{:.4},{:.5},{:.5},{:.6e}",
                    tree.vessels[s.vessel].id,
                    s.xi,
                    pa_to_mmhg(v[1]),
                    v[0],
                    m3s_to_mls(v[3]),
                    v[2]
                )
                .expect("writing to a String");
            }
            sites.push((site, f));
        }
        hemopinn_export::write_atomic(&self.file("waveforms.csv"), csv.as_bytes())?;
        Ok(Waveforms { times, sites })
    }

    /// Writes `resolve.csv`: per site and re-solve sample time, the re-solve's and the
    /// network's pressure, mmHg.
    pub fn write_resolve(&self, traces: &ResolveTraces) -> Result<(), TrainError> {
        let mut csv = String::from("site,t_s,p_forward_mmhg,p_pinn_mmhg\n");
        for (site, forward, net) in &traces.sites {
            for ((t, f), p) in traces.times.iter().zip(forward).zip(net) {
                writeln!(csv, "{site},{t:.6},{:.4},{:.4}", pa_to_mmhg(*f), pa_to_mmhg(*p))
                    .expect("writing to a String");
            }
        }
        Ok(hemopinn_export::write_atomic(
            &self.file("resolve.csv"),
            csv.as_bytes(),
        )?)
    }
}
