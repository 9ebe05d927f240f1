//! The on-disk tree format (TOML, `schema_version = 1`). These types mirror the file one to
//! one; [`crate::Tree::from_spec`] validates them into the in-memory model.
//!
//! All values are SI: metres, pascal, m^3/s, kg/m^3, Pa s. Radii are at the tube law's reference
//! pressure (Reymond: `p_ref_pa`, 100 mmHg; elastic: the external pressure).

use serde::{Deserialize, Serialize};

/// Schema version written and read by this build.
pub const SCHEMA_VERSION: u32 = 1;

/// A whole tree file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TreeSpec {
    /// File format version; must equal [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Short identifier, e.g. `reymond96`.
    pub id: String,
    /// One line saying what the network is.
    pub description: String,
    /// Where the data come from.
    #[serde(default)]
    pub source: String,
    /// Id of the vessel whose proximal end receives the inflow.
    pub inlet_vessel: u32,
    /// Venous (outflow) pressure of every Windkessel, Pa.
    #[serde(default)]
    pub venous_pressure_pa: f64,
    /// Inflow waveform Q(t) at the inlet.
    pub inflow: InflowSpec,
    /// Blood properties.
    pub blood: BloodSpec,
    /// Velocity-profile constants.
    pub profile: ProfileSpec,
    /// Wall law shared by all vessels.
    pub tube_law: TubeLawSpec,
    /// Named measurement sites.
    #[serde(default, rename = "site")]
    pub sites: Vec<SiteSpec>,
    /// The vessels.
    #[serde(rename = "vessel")]
    pub vessels: Vec<VesselSpec>,
    /// Three-element Windkessel outlets at vessels' distal ends (terminals and lumped branches).
    #[serde(default, rename = "windkessel")]
    pub windkessels: Vec<WindkesselSpec>,
}

/// Where the inflow waveform is.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InflowSpec {
    /// CSV file `t_s,q_m3_s` covering one period, first row t = 0, last row t = T; relative to
    /// the tree file.
    pub file: String,
}

/// Blood properties.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BloodSpec {
    /// Density rho, kg/m^3.
    pub density_kg_m3: f64,
    /// Dynamic viscosity mu, Pa s.
    pub viscosity_pa_s: f64,
}

/// Axial velocity profile u(r) ~ 1 - (r/R)^gamma.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProfileSpec {
    /// Momentum-flux (Coriolis) coefficient alpha (4/3 for Poiseuille, 1 for a flat profile).
    pub alpha: f64,
    /// Profile exponent gamma; the friction coefficient is K_R = 2 (gamma + 2) pi mu / rho.
    pub gamma: f64,
}

/// The wall law (pressure-area relation) of the whole tree. Read through [`TubeLawTable`].
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", try_from = "TubeLawTable")]
pub enum TubeLawSpec {
    /// Reymond 2009 compliance law integrated in closed form; needs `pwv_m_s` on every vessel.
    Reymond {
        /// Pressure-independent compliance fraction `a`.
        a: f64,
        /// Peak compliance fraction `b`.
        b: f64,
        /// Pressure of maximal compliance P_m, Pa.
        p_m_pa: f64,
        /// Width of the compliance peak P_w, Pa.
        p_w_pa: f64,
        /// Reference pressure of radii and PWV, Pa.
        p_ref_pa: f64,
    },
    /// Linear elastic law of Boileau 2015 / openBF; needs `youngs_modulus_pa` and
    /// `wall_thickness_m` on every vessel.
    Elastic {
        /// External (reference) pressure, Pa.
        external_pressure_pa: f64,
    },
}

/// The `[tube_law]` table as written: the kind and every constant any kind takes. serde's
/// internally tagged enums buffer the table and lose the key of a bad value ("invalid type:
/// sequence, expected f64" pointing at `[tube_law]`); read as a plain table the parser names
/// the line, and [`TubeLawSpec`]'s conversion names a missing or misplaced key.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TubeLawTable {
    kind: String,
    a: Option<f64>,
    b: Option<f64>,
    p_m_pa: Option<f64>,
    p_w_pa: Option<f64>,
    p_ref_pa: Option<f64>,
    external_pressure_pa: Option<f64>,
}

impl TryFrom<TubeLawTable> for TubeLawSpec {
    type Error = String;

    fn try_from(t: TubeLawTable) -> Result<Self, String> {
        let kind = t.kind.as_str();
        let need = |key: &str, v: Option<f64>| v.ok_or_else(|| format!("tube_law kind '{kind}' needs {key}"));
        let refuse = |present: &[(&str, Option<f64>)]| match present.iter().find(|(_, v)| v.is_some()) {
            Some((key, _)) => Err(format!("tube_law: {key} is not a constant of kind '{kind}'")),
            None => Ok(()),
        };
        match kind {
            "reymond" => {
                refuse(&[("external_pressure_pa", t.external_pressure_pa)])?;
                Ok(Self::Reymond {
                    a: need("a", t.a)?,
                    b: need("b", t.b)?,
                    p_m_pa: need("p_m_pa", t.p_m_pa)?,
                    p_w_pa: need("p_w_pa", t.p_w_pa)?,
                    p_ref_pa: need("p_ref_pa", t.p_ref_pa)?,
                })
            }
            "elastic" => {
                refuse(&[
                    ("a", t.a),
                    ("b", t.b),
                    ("p_m_pa", t.p_m_pa),
                    ("p_w_pa", t.p_w_pa),
                    ("p_ref_pa", t.p_ref_pa),
                ])?;
                Ok(Self::Elastic {
                    external_pressure_pa: need("external_pressure_pa", t.external_pressure_pa)?,
                })
            }
            other => Err(format!(
                "tube_law kind '{other}' is unknown: use 'reymond' or 'elastic'"
            )),
        }
    }
}

/// One vessel (segment), x from 0 (proximal) to `length_m` (distal).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VesselSpec {
    /// Unique id (as in the source data).
    pub id: u32,
    /// Anatomical name.
    pub name: String,
    /// Length, m.
    pub length_m: f64,
    /// Lumen radius at x = 0 at the reference pressure, m.
    pub radius_proximal_m: f64,
    /// Lumen radius at x = L at the reference pressure, m (linear taper in radius).
    pub radius_distal_m: f64,
    /// Pulse wave velocity at the reference pressure, m/s (Reymond law).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pwv_m_s: Option<f64>,
    /// Young's modulus, Pa (elastic law).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub youngs_modulus_pa: Option<f64>,
    /// Wall thickness, m (elastic law).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_thickness_m: Option<f64>,
    /// Ids of the vessels fed by this one's distal end. A vessel listed by two parents joins
    /// both at one junction (anastomosis).
    #[serde(default)]
    pub daughters: Vec<u32>,
}

/// A three-element Windkessel (R1 in series with R2 || C) at a vessel's distal end.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WindkesselSpec {
    /// Vessel at whose distal end the outlet sits.
    pub vessel: u32,
    /// Optional label (the removed branch it stands for).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub name: String,
    /// Proximal resistance R1, Pa s/m^3.
    pub r1_pa_s_m3: f64,
    /// Distal resistance R2, Pa s/m^3 (R_T = R1 + R2).
    pub r2_pa_s_m3: f64,
    /// Compliance C_T, m^3/Pa.
    pub c_m3_pa: f64,
    /// For a lumped outlet of a truncated network: the id, in the full network, of the removed
    /// vessel whose subtree the outlet stands for. Patient scaling then scales the outlet as
    /// that subtree scales in the full network (vessels and terminals), not as one terminal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub removed_root: Option<u32>,
    /// For a lumped outlet: how its C follows the capacitor pressure (the removed arteries'
    /// walls stiffen as the tree's Reymond law does); absent, C is constant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffening: Option<StiffeningSpec>,
    /// For a lumped outlet: the removed subtree's pressure wave beyond the three elements
    /// (`crate::tree::WaveCorrection`); absent, none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wave: Option<WaveSpec>,
}

/// A lumped outlet's wave correction (`crate::tree::WaveCorrection`): P_w(t) = 2 Re sum_n
/// (re_pa[n-1] + i im_pa[n-1]) e^{i n 2 pi t / period_s}, scaled with the tree's inflow pulse
/// (RMS about the mean) over `fitted_pulse_m3_s`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WaveSpec {
    /// The cycle the harmonics belong to, s (the tree's inflow period).
    pub period_s: f64,
    /// The tree's inflow pulse (RMS about the mean) when the wave was fitted, m^3/s.
    pub fitted_pulse_m3_s: f64,
    /// Real parts of harmonics 1..N, Pa.
    pub re_pa: Vec<f64>,
    /// Imaginary parts of harmonics 1..N, Pa.
    pub im_pa: Vec<f64>,
}

/// A lumped outlet's pressure-dependent compliance (`crate::tree::Stiffening`):
/// C(P_c) = c_m3_pa [(1 - f) + f g'(P_c) / g'(P_r)] with g' the tree's Reymond law.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StiffeningSpec {
    /// f: the removed arteries' share of C at the reference pressure, in [0, 1].
    pub arterial_fraction: f64,
    /// P_r: the capacitor pressure at which C is `c_m3_pa`, Pa.
    pub reference_pressure_pa: f64,
}

/// A named point of the network, e.g. the cuff site.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SiteSpec {
    /// Name used on the command line and in reports.
    pub name: String,
    /// Vessel id.
    pub vessel: u32,
    /// Relative position xi = x / L in [0, 1].
    pub xi: f64,
}
