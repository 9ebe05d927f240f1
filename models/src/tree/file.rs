//! The tree in its file form: loading a tree file or a built-in tree, parsing TOML, and
//! writing a tree back as a spec.

use std::path::Path;

use super::spec::{self, SCHEMA_VERSION, SiteSpec, TreeSpec, TubeLawSpec, VesselSpec, WindkesselSpec};
use super::{LawKind, Tree, Wall, builtin};
use crate::TreeError;
use crate::inflow::Inflow;

impl Tree {
    /// Loads a tree file; its inflow file is resolved relative to the tree file's folder.
    pub fn load(path: &Path) -> Result<Self, TreeError> {
        let read = |p: &Path| {
            std::fs::read_to_string(p).map_err(|source| TreeError::Io {
                path: p.to_path_buf(),
                source,
            })
        };
        let text = read(path)?;
        let origin = path.display().to_string();
        let spec = parse_spec(&origin, &text)?;
        let inflow_path = path.parent().unwrap_or(Path::new(".")).join(&spec.inflow.file);
        let inflow = Inflow::from_csv(&inflow_path.display().to_string(), &read(&inflow_path)?)?;
        Self::from_spec(spec, inflow)
    }

    /// A built-in tree by id (`reymond96`, `boileau_cca`, ...) or, failing that, a file path.
    pub fn named_or_file(name: &str) -> Result<Self, TreeError> {
        match builtin::builtin(name) {
            Some(t) => t,
            None => Self::load(Path::new(name)),
        }
    }

    /// The tree back in its file form (for writing derived trees).
    pub fn to_spec(&self) -> TreeSpec {
        let tube_law = match self.law {
            LawKind::Reymond(c) => TubeLawSpec::Reymond {
                a: c.a,
                b: c.b,
                p_m_pa: c.p_m_pa,
                p_w_pa: c.p_w_pa,
                p_ref_pa: c.p_ref_pa,
            },
            LawKind::Elastic { external_pressure_pa } => TubeLawSpec::Elastic { external_pressure_pa },
        };
        let vessels = self
            .vessels
            .iter()
            .map(|v| {
                let (pwv, e, h) = match v.wall {
                    Wall::Reymond { pwv_m_s } => (Some(pwv_m_s), None, None),
                    Wall::Elastic {
                        youngs_modulus_pa,
                        wall_thickness_m,
                    } => (None, Some(youngs_modulus_pa), Some(wall_thickness_m)),
                };
                VesselSpec {
                    id: v.id,
                    name: v.name.clone(),
                    length_m: v.length_m,
                    radius_proximal_m: v.radius_proximal_m,
                    radius_distal_m: v.radius_distal_m,
                    pwv_m_s: pwv,
                    youngs_modulus_pa: e,
                    wall_thickness_m: h,
                    daughters: v.daughters.iter().map(|&d| self.vessels[d].id).collect(),
                }
            })
            .collect();
        TreeSpec {
            schema_version: SCHEMA_VERSION,
            id: self.id.clone(),
            description: self.description.clone(),
            source: self.source.clone(),
            inlet_vessel: self.vessels[self.inlet_vessel].id,
            venous_pressure_pa: self.venous_pressure_pa,
            inflow: spec::InflowSpec {
                file: self.inflow_file.clone(),
            },
            blood: spec::BloodSpec {
                density_kg_m3: self.blood.density_kg_m3,
                viscosity_pa_s: self.blood.viscosity_pa_s,
            },
            profile: spec::ProfileSpec {
                alpha: self.profile.alpha,
                gamma: self.profile.gamma,
            },
            tube_law,
            sites: self
                .sites
                .iter()
                .map(|s| SiteSpec {
                    name: s.name.clone(),
                    vessel: self.vessels[s.vessel].id,
                    xi: s.xi,
                })
                .collect(),
            vessels,
            windkessels: self
                .windkessels
                .iter()
                .map(|w| WindkesselSpec {
                    vessel: self.vessels[w.vessel].id,
                    name: w.name.clone(),
                    r1_pa_s_m3: w.r1_pa_s_m3,
                    r2_pa_s_m3: w.r2_pa_s_m3,
                    c_m3_pa: w.c_m3_pa,
                    removed_root: w.removed_root,
                    stiffening: w.stiffening.map(|s| spec::StiffeningSpec {
                        arterial_fraction: s.arterial_fraction,
                        reference_pressure_pa: s.reference_pressure_pa,
                    }),
                    wave: w.wave.as_ref().map(|c| spec::WaveSpec {
                        period_s: c.period_s,
                        fitted_pulse_m3_s: c.fitted_pulse_m3_s,
                        re_pa: c.harmonics.iter().map(|h| h.re).collect(),
                        im_pa: c.harmonics.iter().map(|h| h.im).collect(),
                    }),
                })
                .collect(),
        }
    }
}

/// Parses tree TOML text into its spec, with errors that name the origin and the field.
pub fn parse_spec(origin: &str, text: &str) -> Result<TreeSpec, TreeError> {
    toml::from_str(text).map_err(|e| TreeError::Parse {
        origin: origin.to_string(),
        message: e.to_string(),
    })
}
