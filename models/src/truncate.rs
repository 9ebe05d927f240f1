//! Truncation of a network to a kept set of vessels, with every removed subtree replaced by a
//! three-element Windkessel at the junction where it was cut (the paper's 8-artery domain:
//! `docs/pinn.md`), whose C stiffens with its pressure ([`OutletCompliance`]) and which carries
//! the subtree's wave ([`OutletWave`]) by default.
//!
//! For each removed root (a daughter of a kept vessel that is not kept):
//! - R_T = P_bar / Q_bar at the cut: the mean pressure at the cut over the mean flow into the
//!   removed root, in the *full* network. This keeps the mean flow split and the mean pressures.
//! - R1 and C are fitted (R1 + R2 = R_T held fixed) to the cut's in-situ impedance; a
//!   stiffening outlet (the default) stores the same pulse volume with its C(P_c)
//!   ([`crate::outlet_fit`]).
//! - With [`OutletWave::Fitted`] (the default), the pressure at the cut that those three
//!   elements, driven by the cut's flow, do not give back is kept as the outlet's wave
//!   correction ([`crate::outlet_correction`]): the removed arteries' delayed reflections.
//!   Measured (BENCHMARKS.md): the unscaled `reymond8`'s cuff SBP was 4.1 mmHg below
//!   `reymond96`'s with three elements alone and is 0.3 above it with the waves.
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

use crate::TreeError;
use crate::linear::LinearNetwork;
use crate::outlet_correction::wave_for;
use crate::outlet_fit::{CutSpectrum, fit_outlet};
pub use crate::outlet_fit::{FIT_HARMONICS, OutletCompliance};
use crate::solver::Solution;
use crate::tree::spec::{StiffeningSpec, WaveSpec, WindkesselSpec};
use crate::tree::{Tree, Windkessel};

/// Whether the lumped outlets carry the removed subtrees' pressure wave beyond their three
/// elements ([`crate::tree::WaveCorrection`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutletWave {
    /// Three elements only (the paper's outlet).
    None,
    /// A wave of [`FIT_HARMONICS`] harmonics fitted to the cut (the default of `hemopinn
    /// truncate`, of the built-in `reymond8` and of every patient's tree).
    Fitted,
}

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
    /// Fitted C (at the stiffening's reference pressure when there is one).
    pub c: f64,
    /// How its C follows its pressure (`None`: constant).
    pub stiffening: Option<StiffeningSpec>,
    /// Relative weighted RMS misfit of the impedance.
    pub misfit: f64,
    /// Its wave correction, if it has one.
    pub wave: Option<WaveSpec>,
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

/// Truncates `tree` to the vessels with ids in `keep` using linear-theory spectra at the cuts
/// and constant-C outlets without waves; the result is named `id`.
pub fn truncate(tree: &Tree, keep: &[u32], id: &str) -> Result<(Tree, Vec<LumpedOutlet>), TreeError> {
    truncate_with(
        tree,
        keep,
        id,
        CutSpectra::Linear,
        OutletCompliance::Constant,
        OutletWave::None,
    )
}

/// Truncates `tree` with the cut spectra from `source`, outlets of kind `compliance` and, with
/// [`OutletWave::Fitted`], each outlet's wave correction.
pub fn truncate_with(
    tree: &Tree,
    keep: &[u32],
    id: &str,
    source: CutSpectra,
    compliance: OutletCompliance,
    wave: OutletWave,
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
            let cut = match source {
                CutSpectra::Linear => {
                    let (p, q) = (0..=FIT_HARMONICS).map(|n| sol.node_and_flow(n, node, d)).unzip();
                    CutSpectrum { p, q }
                }
                CutSpectra::Nonlinear(nl) => {
                    let tr = nl.trace(d, 0.0).expect("vessel inlets are always recorded");
                    CutSpectrum::of_samples(&tr.p_pa, &tr.q_m3_s)
                }
            };
            let fit = fit_outlet(tree, d, &cut, sol.period_s, compliance)?;
            let (r_total, r1, c) = (fit.r_total, fit.r1, fit.c);
            let name = tree.vessels[d].name.clone();
            let stiffening = fit.stiffening.map(|st| StiffeningSpec {
                arterial_fraction: round_sig(st.arterial_fraction),
                reference_pressure_pa: round_sig(st.reference_pressure_pa),
            });
            let wave = (wave == OutletWave::Fitted).then(|| {
                let outlet = Windkessel {
                    vessel: p,
                    name: name.clone(),
                    r1_pa_s_m3: r1,
                    r2_pa_s_m3: r_total - r1,
                    c_m3_pa: c,
                    removed_root: Some(tree.vessels[d].id),
                    stiffening: fit.stiffening,
                    wave: None,
                };
                let w = wave_for(
                    &outlet,
                    &cut,
                    sol.period_s,
                    tree.venous_pressure_pa,
                    tree.inflow.pulse_rms_m3_s(),
                );
                WaveSpec {
                    period_s: w.period_s,
                    fitted_pulse_m3_s: round_sig(w.fitted_pulse_m3_s),
                    re_pa: w.harmonics.iter().map(|h| round_sig(h.re)).collect(),
                    im_pa: w.harmonics.iter().map(|h| round_sig(h.im)).collect(),
                }
            });
            outlets.push(LumpedOutlet {
                at_vessel: v.id,
                removed_root: tree.vessels[d].id,
                name: name.clone(),
                r_total,
                r1,
                c,
                stiffening,
                misfit: fit.misfit,
                wave: wave.clone(),
            });
            spec.windkessels.push(WindkesselSpec {
                vessel: v.id,
                name: format!("lumped: {name} (removed root {})", tree.vessels[d].id),
                r1_pa_s_m3: round_sig(r1),
                r2_pa_s_m3: round_sig(r_total - r1),
                c_m3_pa: round_sig(c),
                removed_root: Some(tree.vessels[d].id),
                stiffening,
                wave,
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
pub fn truncated_toml(
    tree: &Tree,
    keep: &[u32],
    id: &str,
    source: CutSpectra,
    compliance: OutletCompliance,
    wave: OutletWave,
) -> Result<String, TreeError> {
    let (cut, outlets) = truncate_with(tree, keep, id, source, compliance, wave)?;
    let mut text = format!(
        "# Generated by `hemopinn truncate --tree {} --keep {} --id {id} --spectra {} --outlet-compliance {} --outlet-wave {}`;\n\
         # do not edit. Lumped outlets: R_T = mean P / mean Q at each cut of the full network, R1 and\n\
         # C fitted to the in-situ impedance over {FIT_HARMONICS} harmonics, and a wave correction: the\n\
         # pressure at the cut the three elements miss (models/src/truncate.rs).\n",
        tree.id,
        keep.iter().map(u32::to_string).collect::<Vec<_>>().join(","),
        match source {
            CutSpectra::Linear => "linear",
            CutSpectra::Nonlinear(_) => "nonlinear",
        },
        match compliance {
            OutletCompliance::Constant => "constant",
            OutletCompliance::Stiffening => "stiffening",
        },
        match wave {
            OutletWave::None => "none",
            OutletWave::Fitted => "fitted",
        },
    );
    for o in &outlets {
        text.push_str(&format!(
            "#   at vessel {:>3}: {:<28} R_T {:.4e}  R1 {:.4e}  C {:.4e}  impedance misfit {:.2}%{}\n",
            o.at_vessel,
            o.name,
            o.r_total,
            o.r1,
            o.c,
            100.0 * o.misfit,
            o.stiffening.map_or(String::new(), |st| format!(
                "\n#                                                 C at P_r {:.1} mmHg, arterial fraction {:.3}",
                crate::units::pa_to_mmhg(st.reference_pressure_pa),
                st.arterial_fraction
            )),
        ));
    }
    let body = toml::to_string(&cut.to_spec()).map_err(|e| TreeError::Parse {
        origin: id.to_string(),
        message: e.to_string(),
    })?;
    text.push_str(&body);
    Ok(text)
}
