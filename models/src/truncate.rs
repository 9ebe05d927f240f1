//! Truncation of a network to a kept set of vessels, with every removed subtree replaced by a
//! three-element Windkessel at the junction where it was cut (the paper's 8-artery domain:
//! `docs/pinn.md`).
//!
//! For each removed root (a daughter of a kept vessel that is not kept):
//! - R_T = P_bar / Q_bar at the cut: the mean pressure at the cut over the mean flow into the
//!   removed root, in the *full* network. This keeps the mean flow split and the mean pressures.
//! - R1 and C are fitted (R1 + R2 = R_T held fixed) to the in-situ impedance
//!   Z_k(w_n) = P_cut(w_n) / Q_root(w_n) over the first 15 harmonics, by least squares weighted
//!   by n^2 |Q_root(w_n)|^2 (the residual is then the error each harmonic would make in dP/dt,
//!   which sets the systolic peak), with Nelder-Mead (argmin). R1 is kept within a factor 2 of
//!   the removed root's characteristic impedance rho c / A (see `FitProblem`).
//!
//! The spectra at the cuts come either from the full network's linear transmission-line
//! solution ([`CutSpectra::Linear`]) or from its nonlinear forward solution
//! ([`CutSpectra::Nonlinear`], the default of `hemopinn truncate` and what the built-in
//! `reymond8` uses). Measured on `reymond96` (BENCHMARKS.md): linear spectra put the truncated
//! network's cuff SBP 8.9 mmHg below the full network's, because linear theory freezes the
//! compliance of the removed vessels at the mean pressure while the Reymond law stiffens
//! them at systolic pressure; nonlinear spectra halve that error and make MAP exact.
//!
//! Anastomoses: a removed subnetwork reached from two kept parents (the vertebral-basilar
//! circle: right vertebral from the right subclavian, left vertebral inside the removed left
//! subclavian subtree) is split by what actually flows into each cut in the full network. Using
//! the in-situ P/Q at each cut (rather than the impedance of the subtree in isolation) assigns
//! the shared beds to the cuts in proportion to the flows that reach them, so the outlets'
//! mean flows and impedances reproduce the full network at each cut.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::TreeError;
use crate::linear::{C64, LinearNetwork};
use crate::solver::Solution;
use crate::tree::Tree;
use crate::tree::spec::WindkesselSpec;

/// Harmonics used for the R1, C fit.
pub const FIT_HARMONICS: usize = 15;

/// One lumped outlet as fitted.
#[derive(Debug, Clone)]
pub struct LumpedOutlet {
    /// Kept vessel it hangs from.
    pub at_vessel: u32,
    /// Removed root vessel.
    pub removed_root: u32,
    /// Its name.
    pub name: String,
    /// R_T, R1, C.
    pub r_total: f64,
    /// Fitted R1.
    pub r1: f64,
    /// Fitted C.
    pub c: f64,
    /// Relative weighted RMS misfit of the impedance.
    pub misfit: f64,
}

struct FitProblem<'a> {
    omegas: &'a [f64],
    z: &'a [C64],
    w: &'a [f64],
    r_total: f64,
    /// Characteristic impedance rho c / A of the removed root.
    z_root: f64,
    c0: f64,
}

impl FitProblem<'_> {
    /// R1 = z_root 4^(tanh th0 - ...) stays within [z_root / 2, 2 z_root] (and below R_T / 2):
    /// an outlet whose R1 strays far from the removed root's characteristic impedance reflects
    /// high frequencies that the removed branch does not (seen for the vertebral cut, where the
    /// unconstrained fit drives R1 to 0).
    fn params(&self, th: &[f64]) -> (f64, f64) {
        let r1 = (self.z_root * 2f64.powf(th[0].tanh())).min(0.5 * self.r_total);
        (r1, self.c0 * th[1].exp())
    }
    fn misfit(&self, th: &[f64]) -> f64 {
        let (r1, c) = self.params(th);
        let r2 = self.r_total - r1;
        let (mut num, mut den) = (0.0, 0.0);
        for ((&om, &z), &w) in self.omegas.iter().zip(self.z).zip(self.w) {
            let zw = C64::new(r1, 0.0) + C64::new(r2, 0.0) / C64::new(1.0, om * r2 * c);
            num += w * (zw - z).norm_sqr();
            den += w * z.norm_sqr();
        }
        (num / den).sqrt()
    }
}

impl CostFunction for FitProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, th: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.misfit(th))
    }
}

/// Where the pressure and flow spectra at the cuts come from.
#[derive(Clone, Copy)]
pub enum CutSpectra<'a> {
    /// The full network's linear (transmission-line) periodic solution.
    Linear,
    /// A periodic solution of the full network by the nonlinear forward solver (its waveforms
    /// at the removed roots' inlets). This captures the pressure dependence of the removed
    /// vessels' compliance, which linear theory misses.
    Nonlinear(&'a Solution),
}

/// Harmonics c_0..c_n of a periodic sampled signal (Q(t) = c_0 + 2 Re sum c_k e^{i k w t}).
fn dft(x: &[f64], harmonics: usize) -> Vec<C64> {
    let m = x.len();
    (0..=harmonics)
        .map(|n| {
            x.iter()
                .enumerate()
                .map(|(i, &v)| v * C64::from_polar(1.0, -2.0 * std::f64::consts::PI * (n * i) as f64 / m as f64))
                .sum::<C64>()
                / m as f64
        })
        .collect()
}

/// Truncates `tree` to the vessels with ids in `keep` using linear-theory spectra at the cuts;
/// the result is named `id`.
pub fn truncate(tree: &Tree, keep: &[u32], id: &str) -> Result<(Tree, Vec<LumpedOutlet>), TreeError> {
    truncate_with(tree, keep, id, CutSpectra::Linear)
}

/// Truncates `tree` with the cut spectra from `source`.
pub fn truncate_with(
    tree: &Tree,
    keep: &[u32],
    id: &str,
    source: CutSpectra,
) -> Result<(Tree, Vec<LumpedOutlet>), TreeError> {
    let mut kept = vec![false; tree.vessels.len()];
    for &k in keep {
        let i = tree.vessel_index(k).ok_or(TreeError::UnknownVessel {
            item: "--keep".into(),
            vessel: k,
        })?;
        kept[i] = true;
    }
    if !kept[tree.inlet_vessel] {
        return Err(TreeError::Value {
            item: "--keep".into(),
            field: "inlet_vessel",
            value: tree.vessels[tree.inlet_vessel].id as f64,
            expected: "the inlet vessel must be kept",
        });
    }
    for (i, v) in tree.vessels.iter().enumerate() {
        if kept[i] && i != tree.inlet_vessel && !tree.parents(i).iter().any(|&p| kept[p]) {
            return Err(TreeError::Orphan {
                vessel: v.id,
                inlet: tree.vessels[tree.inlet_vessel].id,
            });
        }
    }
    let net = LinearNetwork::new(tree, None);
    let sol = net.periodic(FIT_HARMONICS);
    let p_out = tree.venous_pressure_pa;
    let mut spec = tree.to_spec();
    spec.id = id.to_string();
    spec.description = format!(
        "{} truncated to vessels {:?}; removed subtrees lumped into fitted WK3 outlets",
        tree.id, keep
    );
    spec.source = format!("hemopinn truncate --tree {} (models/src/truncate.rs)", tree.id);
    let kept_ids: Vec<u32> = tree
        .vessels
        .iter()
        .zip(&kept)
        .filter(|(_, k)| **k)
        .map(|(v, _)| v.id)
        .collect();
    spec.vessels.retain(|v| kept_ids.contains(&v.id));
    for v in &mut spec.vessels {
        v.daughters.retain(|d| kept_ids.contains(d));
    }
    spec.windkessels.retain(|w| kept_ids.contains(&w.vessel));
    spec.sites.retain(|s| kept_ids.contains(&s.vessel));
    let mut outlets = Vec::new();
    for (p, v) in tree.vessels.iter().enumerate() {
        if !kept[p] {
            continue;
        }
        for &d in &v.daughters {
            if kept[d] {
                continue;
            }
            let node = tree.proximal_node(d);
            let (p_hat, q_hat): (Vec<C64>, Vec<C64>) = match source {
                CutSpectra::Linear => (0..=FIT_HARMONICS).map(|n| sol.node_and_flow(n, node, d)).unzip(),
                CutSpectra::Nonlinear(nl) => {
                    let tr = nl.trace(d, 0.0).expect("vessel inlets are always recorded");
                    (dft(&tr.p_pa, FIT_HARMONICS), dft(&tr.q_m3_s, FIT_HARMONICS))
                }
            };
            let r_total = (p_hat[0].re - p_out) / q_hat[0].re;
            let omegas: Vec<f64> = sol.harmonics[1..].iter().map(|h| h.omega).collect();
            let z: Vec<C64> = (1..=FIT_HARMONICS).map(|n| p_hat[n] / q_hat[n]).collect();
            let w: Vec<f64> = (1..=FIT_HARMONICS)
                .map(|n| q_hat[n].norm_sqr() * (n * n) as f64)
                .collect();
            // Starting values: R1 = rho c / A at the removed root, C = R_T-scaled compliance
            // estimate from the impedance at the first harmonic.
            let s = tree.section(d, 0.0);
            use crate::tube_law::TubeLaw;
            let p_ref = net.mean_pressure()[d];
            let z_root = s.characteristic_impedance(p_ref);
            let r1_0 = z_root.min(0.5 * r_total);
            let c0 = {
                // |Z(w1)| ~ R_T / sqrt(1 + (w1 R2 C)^2): solve for C.
                let ratio = (r_total / z[0].norm()).powi(2) - 1.0;
                let r2 = r_total - r1_0;
                (ratio.max(1e-6).sqrt() / (omegas[0] * r2)).max(1e-14)
            };
            let problem = FitProblem {
                omegas: &omegas,
                z: &z,
                w: &w,
                r_total,
                z_root: r1_0,
                c0,
            };
            let th0 = vec![0.0, 0.0];
            let simplex = vec![th0.clone(), vec![th0[0] + 0.5, th0[1]], vec![th0[0], th0[1] + 0.5]];
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-12)
                .expect("valid tolerance");
            let res = Executor::new(problem, solver)
                .configure(|s| s.max_iters(2000))
                .run()
                .expect("Nelder-Mead on a finite cost does not fail");
            let best = res.state().get_best_param().cloned().unwrap_or(th0);
            let problem = res.problem.problem.as_ref().expect("executor returns the problem");
            let (r1, c) = problem.params(&best);
            let name = tree.vessels[d].name.clone();
            outlets.push(LumpedOutlet {
                at_vessel: v.id,
                removed_root: tree.vessels[d].id,
                name: name.clone(),
                r_total,
                r1,
                c,
                misfit: problem.misfit(&best),
            });
            spec.windkessels.push(WindkesselSpec {
                vessel: v.id,
                name: format!("lumped: {name} (removed root {})", tree.vessels[d].id),
                r1_pa_s_m3: round_sig(r1),
                r2_pa_s_m3: round_sig(r_total - r1),
                c_m3_pa: round_sig(c),
                removed_root: Some(tree.vessels[d].id),
            });
        }
    }
    let out = Tree::from_spec(spec, tree.inflow.clone())?;
    Ok((out, outlets))
}

/// Rounds to 12 significant digits so that the written tree file is stable across
/// last-bit differences of the fit.
fn round_sig(x: f64) -> f64 {
    format!("{x:.11e}").parse().expect("formatted float parses")
}

/// The truncated tree as TOML text with a header listing the fitted outlets (what the
/// built-in `reymond8` is: `hemopinn truncate` writes exactly this).
pub fn truncated_toml(tree: &Tree, keep: &[u32], id: &str, source: CutSpectra) -> Result<String, TreeError> {
    let (cut, outlets) = truncate_with(tree, keep, id, source)?;
    let mut text = format!(
        "# Generated by `hemopinn truncate --tree {} --keep {} --id {id} --spectra {}`; do not edit.\n\
         # Lumped outlets: R_T = mean P / mean Q at each cut of the full network, R1 and C fitted to\n\
         # the in-situ impedance over {FIT_HARMONICS} harmonics (models/src/truncate.rs).\n",
        tree.id,
        keep.iter().map(u32::to_string).collect::<Vec<_>>().join(","),
        match source {
            CutSpectra::Linear => "linear",
            CutSpectra::Nonlinear(_) => "nonlinear",
        },
    );
    for o in &outlets {
        text.push_str(&format!(
            "#   at vessel {:>3}: {:<28} R_T {:.4e}  R1 {:.4e}  C {:.4e}  impedance misfit {:.2}%\n",
            o.at_vessel,
            o.name,
            o.r_total,
            o.r1,
            o.c,
            100.0 * o.misfit
        ));
    }
    let body = toml::to_string(&cut.to_spec()).map_err(|e| TreeError::Parse {
        origin: id.to_string(),
        message: e.to_string(),
    })?;
    text.push_str(&body);
    Ok(text)
}
