//! The aortic inflow template of a patient: the reference (Reymond 2009) waveform re-timed to
//! the patient's heart rate and scaled to a stroke volume.
//!
//! Ejection lasts LVET = 0.413 - 0.0017 HR s (Weissler et al. 1968, men); the template's own
//! ejection (up to the zero crossing after peak flow) is stretched linearly onto [0, LVET] and
//! the rest of its cycle onto [LVET, T], T = 60 / HR. The result is normalised to unit stroke
//! volume and multiplied by SV, so it integrates to SV exactly (piecewise-linear waveform).

use crate::Inflow;

/// Left-ventricular ejection time (Weissler 1968), s.
pub fn lvet_s(hr_bpm: f64) -> f64 {
    0.413 - 0.0017 * hr_bpm
}

/// End of ejection of a tabulated waveform: the first zero crossing after peak flow, s.
pub fn ejection_end_s(inflow: &Inflow) -> f64 {
    let (t, q) = inflow.samples().expect("the template is tabulated");
    let peak = (0..q.len()).max_by(|&a, &b| q[a].total_cmp(&q[b])).expect("non-empty");
    for i in peak + 1..q.len() {
        if q[i] <= 0.0 {
            let w = q[i - 1] / (q[i - 1] - q[i]);
            return t[i - 1] + w * (t[i] - t[i - 1]);
        }
    }
    t[t.len() - 1]
}

/// The template for heart rate `hr_bpm` and stroke volume `sv_m3`.
pub fn inflow_template(reference: &Inflow, hr_bpm: f64, sv_m3: f64) -> Inflow {
    let (t, q) = reference.samples().expect("the template is tabulated");
    let t_ref = reference.period_s();
    let t_es = ejection_end_s(reference);
    let period = 60.0 / hr_bpm;
    let lvet = lvet_s(hr_bpm).clamp(0.1 * period, 0.8 * period);
    // Insert the ejection end as a sample so that the two stretches meet exactly there.
    let mut pts: Vec<(f64, f64)> = t.iter().copied().zip(q.iter().copied()).collect();
    if !pts.iter().any(|&(ti, _)| (ti - t_es).abs() < 1e-12) {
        let k = pts.partition_point(|&(ti, _)| ti < t_es);
        pts.insert(k, (t_es, 0.0));
    }
    let map = |ti: f64| {
        if ti <= t_es {
            ti * lvet / t_es
        } else {
            lvet + (ti - t_es) * (period - lvet) / (t_ref - t_es)
        }
    };
    let (nt, nq): (Vec<f64>, Vec<f64>) = pts.iter().map(|&(ti, qi)| (map(ti), qi)).unzip();
    let shaped = Inflow::from_samples("template", nt, nq).expect("a monotone map of a valid waveform");
    shaped.scaled(sv_m3 / shaped.stroke_volume_m3())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Tree;

    #[test]
    fn template_integrates_to_sv_is_periodic_and_follows_weissler() {
        let reference = Tree::named_or_file("reymond96").unwrap().inflow;
        for hr in [45.0, 60.0, 75.0, 100.0, 140.0] {
            let sv = 70e-6;
            let f = inflow_template(&reference, hr, sv);
            assert!(
                (f.stroke_volume_m3() - sv).abs() < 1e-15 * 1e3,
                "HR {hr}: SV {}",
                f.stroke_volume_m3()
            );
            assert!((f.period_s() - 60.0 / hr).abs() < 1e-12);
            let (_, q) = f.samples().unwrap();
            assert_eq!(q[0], q[q.len() - 1], "periodic");
            let es = ejection_end_s(&f);
            assert!(
                (es - lvet_s(hr)).abs() < 1e-12,
                "HR {hr}: ejection ends at {es}, LVET {}",
                lvet_s(hr)
            );
            assert!(
                (es / f.period_s() - lvet_s(hr) * hr / 60.0).abs() < 1e-12,
                "systolic fraction"
            );
        }
    }
}
