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
        positive("time.period_s", self.period_s)?;
        finite("scale.pressure_pa", &[self.p_offset_pa])?;
        positive("scale.pressure_pa[1]", self.p_scale_pa)?;
        positive("blood.density_kg_m3", self.density_kg_m3)?;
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

    /// Per-vessel tables: lengths, radii and PWV finite and positive, velocity scalings finite.
    fn validate_vessels(&self) -> Result<(), ExportError> {
        for v in &self.vessels {
            let entries = [
                ("vessel.length_m", v.length_m, true),
                ("vessel.radius_proximal_m", v.radius_proximal_m, true),
                ("vessel.radius_distal_m", v.radius_distal_m, true),
                ("vessel.pwv_m_s", v.pwv_m_s, true),
                ("vessel.u_offset_m_s", v.u_offset_m_s, false),
                ("vessel.u_scale_m_s", v.u_scale_m_s, false),
            ];
            for (field, value, must_be_positive) in entries {
                if !value.is_finite() || (must_be_positive && value <= 0.0) {
                    return Err(ExportError::VesselValue {
                        vessel: v.id,
                        vessel_name: v.name.clone(),
                        field,
                        value,
                        expected: if must_be_positive { "finite and > 0" } else { "finite" },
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
