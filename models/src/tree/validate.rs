//! Validation of a parsed spec into a [`Tree`]: every value checked, ids resolved to
//! indices, then the topology built.

use super::spec::{SCHEMA_VERSION, StiffeningSpec, TreeSpec, TubeLawSpec, WaveSpec};
use super::{Blood, LawKind, Profile, Site, Stiffening, Tree, Vessel, Wall, WaveCorrection, Windkessel};
use crate::TreeError;
use crate::inflow::Inflow;
use crate::linear::C64;

fn positive(vessel: u32, field: &'static str, value: f64) -> Result<(), TreeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(TreeError::VesselValue {
            vessel,
            field,
            value,
            expected: "must be a positive finite number",
        })
    }
}

fn positive_item(item: &str, field: &'static str, value: f64) -> Result<(), TreeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(TreeError::Value {
            item: item.to_string(),
            field,
            value,
            expected: "must be a positive finite number",
        })
    }
}

/// A wave correction from its spec: finite harmonics, as many imaginary as real parts, a
/// positive fitted inflow and the tree's own period.
fn wave(item: &str, c: &WaveSpec, period_s: f64) -> Result<WaveCorrection, TreeError> {
    let value = |field, value, expected| TreeError::Value {
        item: item.to_string(),
        field,
        value,
        expected,
    };
    if !(c.fitted_pulse_m3_s.is_finite() && c.fitted_pulse_m3_s > 0.0) {
        return Err(value(
            "wave.fitted_pulse_m3_s",
            c.fitted_pulse_m3_s,
            "must be a positive flow pulse (RMS about the mean) in m^3/s",
        ));
    }
    if c.re_pa.len() != c.im_pa.len() {
        return Err(value(
            "wave.im_pa",
            c.im_pa.len() as f64,
            "must have as many entries as wave.re_pa (one per harmonic)",
        ));
    }
    if let Some(bad) = c.re_pa.iter().chain(&c.im_pa).find(|x| !x.is_finite()) {
        return Err(value("wave.re_pa", *bad, "every harmonic must be finite, in Pa"));
    }
    let wave = WaveCorrection {
        period_s: c.period_s,
        harmonics: c
            .re_pa
            .iter()
            .zip(&c.im_pa)
            .map(|(&re, &im)| C64::new(re, im))
            .collect(),
        fitted_pulse_m3_s: c.fitted_pulse_m3_s,
    };
    if !wave.belongs_to(period_s) {
        return Err(value(
            "wave.period_s",
            c.period_s,
            "must be the tree's inflow period (the wave was fitted to another heart rate: rebuild the tree)",
        ));
    }
    Ok(wave)
}

/// A Windkessel's stiffening, checked: f in [0, 1], a finite reference pressure, and a tree
/// whose tube law gives the walls' g'.
fn stiffening(item: &str, st: StiffeningSpec, law: LawKind) -> Result<Stiffening, TreeError> {
    let value = |field, value, expected| TreeError::Value {
        item: item.to_string(),
        field,
        value,
        expected,
    };
    if !(0.0..=1.0).contains(&st.arterial_fraction) {
        return Err(value(
            "stiffening.arterial_fraction",
            st.arterial_fraction,
            "must lie in [0, 1] (the removed arteries' share of C)",
        ));
    }
    if !st.reference_pressure_pa.is_finite() {
        return Err(value(
            "stiffening.reference_pressure_pa",
            st.reference_pressure_pa,
            "must be a finite pressure in Pa",
        ));
    }
    match law {
        LawKind::Reymond(law) => Ok(Stiffening {
            arterial_fraction: st.arterial_fraction,
            reference_pressure_pa: st.reference_pressure_pa,
            law,
        }),
        LawKind::Elastic { .. } => Err(value(
            "stiffening",
            st.arterial_fraction,
            "needs a tree with the Reymond tube law; remove it for an elastic tree",
        )),
    }
}

impl Tree {
    /// Validates a parsed spec and builds the junction topology.
    pub fn from_spec(spec: TreeSpec, inflow: Inflow) -> Result<Self, TreeError> {
        if spec.schema_version != SCHEMA_VERSION {
            return Err(TreeError::SchemaVersion {
                origin: spec.id.clone(),
                found: spec.schema_version,
                supported: SCHEMA_VERSION,
            });
        }
        positive_item("[blood]", "density_kg_m3", spec.blood.density_kg_m3)?;
        positive_item("[blood]", "viscosity_pa_s", spec.blood.viscosity_pa_s)?;
        positive_item("[profile]", "alpha", spec.profile.alpha)?;
        if !(spec.profile.gamma.is_finite() && spec.profile.gamma > -2.0) {
            return Err(TreeError::Value {
                item: "[profile]".into(),
                field: "gamma",
                value: spec.profile.gamma,
                expected: "must be finite and > -2",
            });
        }
        if !spec.venous_pressure_pa.is_finite() {
            return Err(TreeError::Value {
                item: "tree".into(),
                field: "venous_pressure_pa",
                value: spec.venous_pressure_pa,
                expected: "must be finite",
            });
        }
        let law = match spec.tube_law {
            TubeLawSpec::Reymond {
                a,
                b,
                p_m_pa,
                p_w_pa,
                p_ref_pa,
            } => {
                positive_item("[tube_law]", "a", a)?;
                if !(b.is_finite() && b >= 0.0) {
                    return Err(TreeError::Value {
                        item: "[tube_law]".into(),
                        field: "b",
                        value: b,
                        expected: "must be finite and >= 0",
                    });
                }
                positive_item("[tube_law]", "p_w_pa", p_w_pa)?;
                for (f, v) in [("p_m_pa", p_m_pa), ("p_ref_pa", p_ref_pa)] {
                    if !v.is_finite() {
                        return Err(TreeError::Value {
                            item: "[tube_law]".into(),
                            field: f,
                            value: v,
                            expected: "must be finite",
                        });
                    }
                }
                LawKind::Reymond(crate::tube_law::ReymondConstants {
                    a,
                    b,
                    p_m_pa,
                    p_w_pa,
                    p_ref_pa,
                })
            }
            TubeLawSpec::Elastic { external_pressure_pa } => LawKind::Elastic { external_pressure_pa },
        };
        let mut index = std::collections::HashMap::new();
        for (i, v) in spec.vessels.iter().enumerate() {
            if index.insert(v.id, i).is_some() {
                return Err(TreeError::DuplicateVessel { vessel: v.id });
            }
        }
        let mut vessels = Vec::with_capacity(spec.vessels.len());
        for v in &spec.vessels {
            positive(v.id, "length_m", v.length_m)?;
            positive(v.id, "radius_proximal_m", v.radius_proximal_m)?;
            positive(v.id, "radius_distal_m", v.radius_distal_m)?;
            let wall = match law {
                LawKind::Reymond(_) => {
                    let pwv = v.pwv_m_s.ok_or(TreeError::MissingWall {
                        vessel: v.id,
                        field: "pwv_m_s",
                        law: "reymond",
                    })?;
                    positive(v.id, "pwv_m_s", pwv)?;
                    Wall::Reymond { pwv_m_s: pwv }
                }
                LawKind::Elastic { .. } => {
                    let e = v.youngs_modulus_pa.ok_or(TreeError::MissingWall {
                        vessel: v.id,
                        field: "youngs_modulus_pa",
                        law: "elastic",
                    })?;
                    let h = v.wall_thickness_m.ok_or(TreeError::MissingWall {
                        vessel: v.id,
                        field: "wall_thickness_m",
                        law: "elastic",
                    })?;
                    positive(v.id, "youngs_modulus_pa", e)?;
                    positive(v.id, "wall_thickness_m", h)?;
                    Wall::Elastic {
                        youngs_modulus_pa: e,
                        wall_thickness_m: h,
                    }
                }
            };
            let mut daughters = Vec::with_capacity(v.daughters.len());
            for d in &v.daughters {
                let di = *index.get(d).ok_or(TreeError::UnknownDaughter {
                    vessel: v.id,
                    daughter: *d,
                })?;
                if di == index[&v.id] {
                    return Err(TreeError::Cycle { vessel: v.id });
                }
                if !daughters.contains(&di) {
                    daughters.push(di);
                }
            }
            vessels.push(Vessel {
                id: v.id,
                name: v.name.clone(),
                length_m: v.length_m,
                radius_proximal_m: v.radius_proximal_m,
                radius_distal_m: v.radius_distal_m,
                wall,
                daughters,
            });
        }
        let inlet_vessel = *index.get(&spec.inlet_vessel).ok_or(TreeError::UnknownVessel {
            item: "inlet_vessel".into(),
            vessel: spec.inlet_vessel,
        })?;
        let mut windkessels = Vec::with_capacity(spec.windkessels.len());
        for w in &spec.windkessels {
            let item = format!("windkessel on vessel {}", w.vessel);
            let vi = *index.get(&w.vessel).ok_or(TreeError::UnknownVessel {
                item: item.clone(),
                vessel: w.vessel,
            })?;
            positive_item(&item, "r1_pa_s_m3", w.r1_pa_s_m3)?;
            positive_item(&item, "r2_pa_s_m3", w.r2_pa_s_m3)?;
            positive_item(&item, "c_m3_pa", w.c_m3_pa)?;
            let stiffening = w.stiffening.map(|st| stiffening(&item, st, law)).transpose()?;
            let wave = w.wave.as_ref().map(|c| wave(&item, c, inflow.period_s())).transpose()?;
            windkessels.push(Windkessel {
                vessel: vi,
                name: w.name.clone(),
                r1_pa_s_m3: w.r1_pa_s_m3,
                r2_pa_s_m3: w.r2_pa_s_m3,
                c_m3_pa: w.c_m3_pa,
                removed_root: w.removed_root,
                stiffening,
                wave,
            });
        }
        let mut sites = Vec::with_capacity(spec.sites.len());
        for s in &spec.sites {
            let item = format!("site '{}'", s.name);
            let vi = *index.get(&s.vessel).ok_or(TreeError::UnknownVessel {
                item: item.clone(),
                vessel: s.vessel,
            })?;
            if !(0.0..=1.0).contains(&s.xi) {
                return Err(TreeError::Value {
                    item,
                    field: "xi",
                    value: s.xi,
                    expected: "must lie in [0, 1]",
                });
            }
            sites.push(Site {
                name: s.name.clone(),
                vessel: vi,
                xi: s.xi,
            });
        }
        let mut tree = Tree {
            id: spec.id.clone(),
            description: spec.description.clone(),
            source: spec.source.clone(),
            blood: Blood {
                density_kg_m3: spec.blood.density_kg_m3,
                viscosity_pa_s: spec.blood.viscosity_pa_s,
            },
            profile: Profile {
                alpha: spec.profile.alpha,
                gamma: spec.profile.gamma,
            },
            law,
            venous_pressure_pa: spec.venous_pressure_pa,
            vessels,
            windkessels,
            sites,
            inflow,
            inlet_vessel,
            inflow_file: spec.inflow.file.clone(),
            nodes: Vec::new(),
            proximal_node: Vec::new(),
            distal_node: Vec::new(),
            order: Vec::new(),
        };
        tree.build_topology()?;
        Ok(tree)
    }
}
