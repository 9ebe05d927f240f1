//! The checks of a frozen model: shapes, finiteness and physical ranges. Every writer runs them
//! before writing and the reader after reading, so a file that loads is a model that evaluates.
//! Errors name the item by its tensor name in `model.safetensors`.

use crate::ExportError;
use crate::model::FrozenModel;

/// `Err(NonFinite)` when a value of `values` is NaN or Inf.
fn finite(name: impl Into<String>, values: &[f64]) -> Result<(), ExportError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ExportError::NonFinite { name: name.into() })
    }
}

/// `Err(NotPositive)` unless `value` is finite and > 0.
fn positive(name: &str, value: f64) -> Result<(), ExportError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ExportError::NotPositive {
            name: name.into(),
            value,
        })
    }
}

/// `Err(Size)` unless `found == expected`.
fn size(name: impl Into<String>, expected: usize, found: usize) -> Result<(), ExportError> {
    if found == expected {
        Ok(())
    } else {
        Err(ExportError::Size {
            name: name.into(),
            expected,
            found,
        })
    }
}

/// Accepted cardiac period, s: heart rates 30-220 bpm (the patient file's range).
const PERIOD_S: (f64, f64) = (60.0 / 220.0, 2.0);
/// Accepted blood density, kg/m^3.
const DENSITY_KG_M3: (f64, f64) = (500.0, 2000.0);
/// Accepted vessel length, m (upper bound; the lower is > 0).
const MAX_LENGTH_M: f64 = 5.0;
/// Accepted vessel radius, m (upper bound; the lower is > 0).
const MAX_RADIUS_M: f64 = 0.05;
/// Accepted pulse wave velocity, m/s.
const PWV_M_S: (f64, f64) = (0.5, 100.0);

/// `Err(OutOfRange)` unless `value` lies in `[min, max]`.
fn within(name: &str, value: f64, (min, max): (f64, f64)) -> Result<(), ExportError> {
    if value >= min && value <= max {
        Ok(())
    } else {
        Err(ExportError::OutOfRange {
            name: name.into(),
            value,
            min,
            max,
        })
    }
}

impl FrozenModel {
    /// Checks shapes, finiteness and physical ranges.
    pub fn validate(&self) -> Result<(), ExportError> {
        let nv = self.vessels.len();
        if nv == 0 {
            return Err(ExportError::Empty { what: "vessels" });
        }
        size("net.embedding", nv, self.embedding.len())?;
        self.validate_layers()?;
        for (site, &(vessel, xi)) in &self.sites {
            if vessel >= nv || !(0.0..=1.0).contains(&xi) {
                return Err(ExportError::Site {
                    site: site.clone(),
                    vessel,
                    xi,
                    vessels: nv,
                });
            }
        }
        finite("net.embedding", &self.embedding)?;
        self.validate_vessels()?;
        within("time.period_s", self.period_s, PERIOD_S)?;
        finite("scale.pressure_pa", &[self.p_offset_pa])?;
        positive("scale.pressure_pa[1]", self.p_scale_pa)?;
        within("blood.density_kg_m3", self.density_kg_m3, DENSITY_KG_M3)?;
        let law = self.law;
        finite("law.reymond", &[law.a, law.b, law.p_m_pa, law.p_ref_pa])?;
        positive("law.reymond[3]", law.p_w_pa)?;
        let l = self.lambdas;
        for (i, value) in [l.u, l.rt, l.ct].into_iter().enumerate() {
            positive(&format!("lambda[{i}]"), value)?;
        }
        Ok(())
    }

    /// The layer chain: 2 M + 2 inputs, each layer taking the previous one's outputs, 2 outputs
    /// at the end, weights and biases of the declared sizes and finite.
    fn validate_layers(&self) -> Result<(), ExportError> {
        let Some(last) = self.layers.last() else {
            return Err(ExportError::Empty { what: "layers" });
        };
        let mut width = self.inputs();
        for (i, l) in self.layers.iter().enumerate() {
            if l.inputs != width {
                return Err(ExportError::LayerInputs {
                    layer: i,
                    expected: width,
                    found: l.inputs,
                });
            }
            let (w, b) = (format!("net.{i}.weight"), format!("net.{i}.bias"));
            size(&w, l.inputs * l.outputs, l.weight.len())?;
            size(&b, l.outputs, l.bias.len())?;
            finite(w, &l.weight)?;
            finite(b, &l.bias)?;
            width = l.outputs;
        }
        if last.outputs != 2 {
            return Err(ExportError::Outputs { found: last.outputs });
        }
        Ok(())
    }

    /// Per-vessel tables: unique ids; lengths, radii and PWV within their physical ranges,
    /// velocity scalings finite.
    fn validate_vessels(&self) -> Result<(), ExportError> {
        let mut seen = std::collections::HashSet::new();
        for v in &self.vessels {
            if !seen.insert(v.id) {
                return Err(ExportError::DuplicateVesselId { id: v.id });
            }
            let any = (f64::NEG_INFINITY, f64::INFINITY);
            let entries = [
                (
                    "vessel.length_m",
                    v.length_m,
                    (f64::MIN_POSITIVE, MAX_LENGTH_M),
                    "in (0, 5] m",
                ),
                (
                    "vessel.radius_proximal_m",
                    v.radius_proximal_m,
                    (f64::MIN_POSITIVE, MAX_RADIUS_M),
                    "in (0, 0.05] m",
                ),
                (
                    "vessel.radius_distal_m",
                    v.radius_distal_m,
                    (f64::MIN_POSITIVE, MAX_RADIUS_M),
                    "in (0, 0.05] m",
                ),
                ("vessel.pwv_m_s", v.pwv_m_s, PWV_M_S, "in [0.5, 100] m/s"),
                ("vessel.u_offset_m_s", v.u_offset_m_s, any, "finite"),
                ("vessel.u_scale_m_s", v.u_scale_m_s, any, "finite"),
            ];
            for (field, value, (min, max), expected) in entries {
                if !(value.is_finite() && value >= min && value <= max) {
                    return Err(ExportError::VesselValue {
                        vessel: v.id,
                        vessel_name: v.name.clone(),
                        field,
                        value,
                        expected,
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::ExportError;
    use crate::fixture::reference_model;

    #[test]
    fn the_reference_model_is_valid() {
        reference_model().validate().unwrap();
    }

    #[test]
    fn errors_name_the_item() {
        let check = |f: &dyn Fn(&mut crate::FrozenModel), want: &str| {
            let mut m = reference_model();
            f(&mut m);
            let e = m.validate().unwrap_err().to_string();
            assert!(e.contains(want), "{e:?} does not contain {want:?}");
        };
        check(&|m| m.embedding.push(0.0), "'net.embedding' has 4 values, expected 3");
        check(
            &|m| m.layers[1].inputs = 5,
            "layer 1 ('net.1.weight') takes 5 inputs, expected 6",
        );
        check(
            &|m| m.layers[2].bias.truncate(1),
            "'net.2.bias' has 1 values, expected 2",
        );
        check(&|m| m.layers[0].bias[0] = f64::NAN, "'net.0.bias' contains NaN");
        check(
            &|m| m.vessels[1].pwv_m_s = 0.0,
            "vessel 2 (vessel 1): vessel.pwv_m_s = 0",
        );
        check(&|m| m.lambdas.rt = -1.0, "'lambda[1]' = -1");
        check(
            &|m| m.period_s = 2.5,
            "'time.period_s' = 2.5 is outside the plausible range",
        );
        check(&|m| m.vessels[2].id = 1, "vessel id 1 appears twice");
        check(&|m| m.vessels[0].radius_distal_m = 0.2, "vessel.radius_distal_m = 0.2");
        check(&|m| m.law.b = f64::INFINITY, "'law.reymond' contains NaN or Inf");
        check(
            &|m| m.sites.extend([("radial".into(), (3, 0.5))]),
            "site 'radial': vessel 3",
        );
        let mut m = reference_model();
        m.layers.clear();
        assert!(matches!(m.validate(), Err(ExportError::Empty { what: "layers" })));
    }
}
