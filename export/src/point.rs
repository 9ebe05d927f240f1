//! The one check of a point a frozen model is evaluated at (the plain-Rust reference and the
//! candle runtime both ask it): the vessel exists, x lies in [0, L], t is finite.

use crate::model::VesselTable;

/// Why a point cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PointError {
    /// A vessel index the model does not have.
    #[error("vessel index {index} out of range (the model has {vessels} vessels)")]
    VesselIndex {
        /// The index asked for.
        index: usize,
        /// Vessels of the model.
        vessels: usize,
    },
    /// A position outside its vessel.
    #[error("x = {x_m} m outside [0, {length_m}] m of vessel {vessel} ({vessel_name})")]
    Position {
        /// The position asked for, m.
        x_m: f64,
        /// The vessel's length, m.
        length_m: f64,
        /// Vessel id.
        vessel: u32,
        /// Vessel name.
        vessel_name: String,
    },
    /// A time that is not finite.
    #[error("t = {t_s} s is not finite")]
    Time {
        /// The time asked for, s.
        t_s: f64,
    },
}

/// A vessel as a point is checked against (the runtime's vessels are these).
#[derive(Debug, Clone, PartialEq)]
pub struct Vessel {
    /// Id in the tree file.
    pub id: u32,
    /// Anatomical name.
    pub name: String,
    /// Length, m.
    pub length_m: f64,
}

/// What the point check reads of a vessel.
pub trait Span {
    /// Id in the tree file.
    fn id(&self) -> u32;
    /// Anatomical name.
    fn name(&self) -> &str;
    /// Length, m.
    fn length_m(&self) -> f64;
}

/// Both vessel types carry the three fields under the same names.
macro_rules! span {
    ($($t:ty),*) => {$(
        impl Span for $t {
            fn id(&self) -> u32 {
                self.id
            }
            fn name(&self) -> &str {
                &self.name
            }
            fn length_m(&self) -> f64 {
                self.length_m
            }
        }
    )*};
}

span!(Vessel, VesselTable);

/// The vessel `index` of `vessels`, or why it is not there.
pub fn vessel_at<V: Span>(vessels: &[V], index: usize) -> Result<&V, PointError> {
    vessels.get(index).ok_or(PointError::VesselIndex {
        index,
        vessels: vessels.len(),
    })
}

/// Checks the point (vessel `index`, `x_m`, `t_s`) and returns its vessel.
pub fn check_point<V: Span>(vessels: &[V], index: usize, x_m: f64, t_s: f64) -> Result<&V, PointError> {
    let v = vessel_at(vessels, index)?;
    if !(x_m.is_finite() && (0.0..=v.length_m()).contains(&x_m)) {
        return Err(PointError::Position {
            x_m,
            length_m: v.length_m(),
            vessel: v.id(),
            vessel_name: v.name().to_string(),
        });
    }
    if !t_s.is_finite() {
        return Err(PointError::Time { t_s });
    }
    Ok(v)
}
