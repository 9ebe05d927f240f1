//! Experiment (issue 20 item 2, session 31): the lower body's lumped outlet as a uniform
//! segment ahead of its three-element Windkessel. For every patient file in `DIR/patients`:
//! the patient's `reymond8` and full `reymond96` (known multipliers and stroke volume); then
//! the `reymond8` with the outlet of the removed thoracic aorta B (vessel 27) moved to the end
//! of a uniform vessel of vessel 27's inlet radius and wave speed, whose length (as a delay
//! tau), R1 and C are fitted to the same in-situ impedance as the Windkessel alone (lossless
//! line: Z_in = Z0 (Z_L + i Z0 tan w tau) / (Z0 + i Z_L tan w tau), weights n^2 |Q_n|^2).
//!
//!     cp docs/validation/truncation_session31/segment_outlet.rs models/examples/
//!     cargo run --release -p hemopinn-models --example segment_outlet -- DIR
//!
//! (kept here, not in `models/examples`: the experiment was not adopted). `SEG_TAU_MS=30`
//! fixes the delay instead of fitting it.
//!
//! Prints truncated minus full (central SBP, DBP, MAP, cuff SBP, DBP, MAP; mmHg) for both
//! trees, the fitted delay and both fits' misfits.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use hemopinn_models::Tree;
use hemopinn_models::cohort::solver_config;
use hemopinn_models::linear::C64;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::outlet_fit::{FIT_HARMONICS, OutletCompliance, fit_outlet};
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::in_situ::InSitu;
use hemopinn_models::patient::scaling::patient_tree_known;
use hemopinn_models::solver::{Solver, SolverConfig};
use hemopinn_models::tree::spec::VesselSpec;
use hemopinn_models::tube_law::TubeLaw;

type Error = Box<dyn std::error::Error>;

/// The removed vessel whose outlet gets the segment.
const ROOT: u32 = 27;

fn pressures(tree: &Tree, cfg: &SolverConfig) -> Result<[f64; 6], Error> {
    let s = Solver::new(tree, cfg)?.run_periodic(&mut |_| true)?;
    let m = ClinicalMetrics::of(tree, &s);
    let k = m.cuff.ok_or("no cuff site")?;
    Ok([
        m.central.sbp_mmhg,
        m.central.dbp_mmhg,
        m.central.map_mmhg,
        k.sbp_mmhg,
        k.dbp_mmhg,
        k.map_mmhg,
    ])
}

#[derive(Clone)]
struct SegmentFit {
    omegas: Vec<f64>,
    z: Vec<C64>,
    w: Vec<f64>,
    r_total: f64,
    z0: f64,
    c0: f64,
}

impl SegmentFit {
    /// (tau s, R1, C) from the search variables.
    /// SEG_TAU_MS fixes the delay (ms); otherwise it is fitted too.
    fn params(&self, th: &[f64]) -> (f64, f64, f64) {
        let fixed = std::env::var("SEG_TAU_MS").ok().and_then(|v| v.parse::<f64>().ok());
        let tau = fixed.map_or(0.01 * th[0].abs(), |ms| 1e-3 * ms);
        (tau, self.z0 * th[1].exp(), self.c0 * th[2].exp())
    }
    fn model(&self, om: f64, tau: f64, r1: f64, c: f64) -> C64 {
        let r2 = self.r_total - r1;
        let zl = C64::new(r1, 0.0) + C64::new(r2, 0.0) / C64::new(1.0, om * r2 * c);
        let t = C64::new(0.0, (om * tau).tan());
        let z0 = C64::new(self.z0, 0.0);
        z0 * (zl + z0 * t) / (z0 + zl * t)
    }
    fn misfit_at(&self, tau: f64, r1: f64, c: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for ((&om, &z), &w) in self.omegas.iter().zip(&self.z).zip(&self.w) {
            num += w * (self.model(om, tau, r1, c) - z).norm_sqr();
            den += w * z.norm_sqr();
        }
        (num / den).sqrt()
    }
}

impl CostFunction for SegmentFit {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, th: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let (tau, r1, c) = self.params(th);
        if r1 >= 0.9 * self.r_total {
            return Ok(f64::INFINITY);
        }
        Ok(self.misfit_at(tau, r1, c))
    }
}

fn main() -> Result<(), Error> {
    let dir = std::env::args().nth(1).ok_or("usage: segment_outlet DIR")?;
    let mut files: Vec<_> = std::fs::read_dir(std::path::Path::new(&dir).join("patients"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let full = Tree::named_or_file("reymond96")?;
    let cut = Tree::named_or_file("reymond8")?;
    let cfg = solver_config(&full);
    println!(
        "patient,tree,central SBP,central DBP,central MAP,cuff SBP,cuff DBP,cuff MAP,tau ms,misfit wk3,misfit segment"
    );
    for f in &files {
        let p = Patient::load(f)?;
        let truth = pressures(&patient_tree_known(&full, &full, &p)?.0, &cfg)?;
        let (tree8, scaling) = patient_tree_known(&full, &cut, &p)?;
        let mut fs = scaling.apply(&full)?;
        fs.inflow = tree8.inflow.clone();
        fs.id = format!("{}@{}", full.id, p.id);
        let in_situ = InSitu::solve(&fs, &full)?;
        let i = fs.vessel_index(ROOT).ok_or("no vessel 27")?;
        let spec_cut = in_situ.spectrum(i);
        let constant = fit_outlet(&fs, i, spec_cut, in_situ.period_s(), OutletCompliance::Constant)?;
        let stiff = fit_outlet(&fs, i, spec_cut, in_situ.period_s(), OutletCompliance::Stiffening)?;
        let p_mean = spec_cut.p[0].re;
        let section = fs.section(i, 0.0);
        let omega = 2.0 * std::f64::consts::PI / in_situ.period_s();
        let problem = SegmentFit {
            omegas: (1..=FIT_HARMONICS).map(|n| n as f64 * omega).collect(),
            z: (1..=FIT_HARMONICS).map(|n| spec_cut.p[n] / spec_cut.q[n]).collect(),
            w: (1..=FIT_HARMONICS)
                .map(|n| spec_cut.q[n].norm_sqr() * (n * n) as f64)
                .collect(),
            r_total: constant.r_total,
            z0: section.characteristic_impedance(p_mean),
            c0: constant.c,
        };
        let mut best = (f64::INFINITY, vec![0.0, 0.0, 0.0]);
        for start_ms in [5.0, 15.0, 30.0] {
            let x0 = vec![start_ms / 10.0, (constant.r1 / problem.z0).ln(), 0.0];
            let simplex = vec![
                x0.clone(),
                vec![x0[0] + 0.5, x0[1], x0[2]],
                vec![x0[0], x0[1] + 0.5, x0[2]],
                vec![x0[0], x0[1], x0[2] + 0.5],
            ];
            let res = Executor::new(problem.clone(), NelderMead::new(simplex).with_sd_tolerance(1e-12)?)
                .configure(|s| s.max_iters(3000))
                .run()?;
            let cost = res.state().get_best_cost();
            if cost < best.0 {
                best = (cost, res.state().get_best_param().cloned().unwrap_or(x0));
            }
        }
        let (tau, r1, c) = problem.params(&best.1);
        let mut spec = tree8.to_spec();
        let root_spec = fs
            .to_spec()
            .vessels
            .into_iter()
            .find(|v| v.id == ROOT)
            .ok_or("vessel 27")?;
        let length = tau * section.wave_speed(p_mean);
        spec.vessels.push(VesselSpec {
            id: 1000 + ROOT,
            name: "lower-body segment".into(),
            length_m: length.max(0.005),
            radius_proximal_m: root_spec.radius_proximal_m,
            radius_distal_m: root_spec.radius_proximal_m,
            daughters: vec![],
            ..root_spec
        });
        for v in &mut spec.vessels {
            if v.id == 18 {
                v.daughters = vec![1000 + ROOT];
            }
        }
        for w in &mut spec.windkessels {
            if w.removed_root == Some(ROOT) {
                w.vessel = 1000 + ROOT;
                w.r1_pa_s_m3 = r1;
                w.r2_pa_s_m3 = constant.r_total - r1;
                w.c_m3_pa = c * stiff.c / constant.c;
            }
        }
        let tree9 = Tree::from_spec(spec, tree8.inflow.clone())?;
        for (label, tree) in [("reymond8", &tree8), ("segment", &tree9)] {
            let q = pressures(tree, &cfg)?;
            let d: Vec<String> = q.iter().zip(truth).map(|(a, b)| format!("{:+.2}", a - b)).collect();
            println!(
                "{},{label},{},{:.1},{:.3},{:.3}",
                p.id,
                d.join(","),
                1e3 * tau,
                constant.misfit,
                best.0
            );
        }
    }
    Ok(())
}
