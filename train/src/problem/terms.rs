//! The seven loss terms of a problem by name: their values (`Terms<f64>`), their weights
//! ([`super::Weights`]) and their tensors during assembly.

use serde::{Deserialize, Serialize};

/// One value per loss term. Serialised as an object keyed by the term names; an array of the
/// seven values in [`Terms::NAMES`] order (the layout of records written before the terms were
/// named) is read as well.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "Layout<T>")]
pub struct Terms<T> {
    /// Momentum residual at the interior points.
    pub momentum: T,
    /// Continuity residual at the interior points.
    pub continuity: T,
    /// Mass: junctions without lumped outlets (at every boundary time) and each vessel's
    /// cycle-mean balance (mean flow in = mean flow out).
    pub mass: T,
    /// Junction pressure continuity.
    pub pressure: T,
    /// Windkessel residuals of the outlets.
    pub windkessel: T,
    /// Inlet flow.
    pub inlet: T,
    /// Cuff SBP/DBP misfit.
    pub cuff: T,
}

/// The two layouts [`Terms`] is read from.
#[derive(Deserialize)]
#[serde(untagged)]
enum Layout<T> {
    Named {
        momentum: T,
        continuity: T,
        mass: T,
        pressure: T,
        windkessel: T,
        inlet: T,
        cuff: T,
    },
    Positional([T; 7]),
}

impl<T> From<Layout<T>> for Terms<T> {
    fn from(l: Layout<T>) -> Self {
        match l {
            Layout::Named {
                momentum,
                continuity,
                mass,
                pressure,
                windkessel,
                inlet,
                cuff,
            } => Self {
                momentum,
                continuity,
                mass,
                pressure,
                windkessel,
                inlet,
                cuff,
            },
            Layout::Positional(a) => Self::from_array(a),
        }
    }
}

impl<T> Terms<T> {
    /// The term names, in the order of [`Terms::into_array`] (and of `history.csv`).
    pub const NAMES: [&'static str; 7] = [
        "momentum",
        "continuity",
        "mass",
        "pressure",
        "windkessel",
        "inlet",
        "cuff",
    ];

    /// The same value for every term.
    pub fn splat(v: T) -> Self
    where
        T: Clone,
    {
        Self::from_array(std::array::from_fn(|_| v.clone()))
    }

    /// From the values in [`Terms::NAMES`] order.
    pub fn from_array(a: [T; 7]) -> Self {
        let [momentum, continuity, mass, pressure, windkessel, inlet, cuff] = a;
        Self {
            momentum,
            continuity,
            mass,
            pressure,
            windkessel,
            inlet,
            cuff,
        }
    }

    /// The values in [`Terms::NAMES`] order.
    pub fn into_array(self) -> [T; 7] {
        [
            self.momentum,
            self.continuity,
            self.mass,
            self.pressure,
            self.windkessel,
            self.inlet,
            self.cuff,
        ]
    }

    /// Each value mapped by `f`.
    pub fn map<U>(self, f: impl FnMut(T) -> U) -> Terms<U> {
        Terms::from_array(self.into_array().map(f))
    }

    /// (name, value) pairs in [`Terms::NAMES`] order.
    pub fn named(self) -> impl Iterator<Item = (&'static str, T)> {
        Self::NAMES.into_iter().zip(self.into_array())
    }
}

impl Terms<f64> {
    /// The PDE residual: momentum + continuity.
    pub fn pde(&self) -> f64 {
        self.momentum + self.continuity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_read_both_layouts_and_write_names() {
        let t = Terms::from_array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        let text = serde_json::to_string(&t).unwrap();
        assert!(text.starts_with(r#"{"momentum":1.0,"continuity":2.0"#), "{text}");
        assert_eq!(serde_json::from_str::<Terms<f64>>(&text).unwrap(), t);
        let legacy: Terms<f64> = serde_json::from_str("[1, 2, 3, 4, 5, 6, 7]").unwrap();
        assert_eq!(legacy, t);
        assert!(serde_json::from_str::<Terms<f64>>("[1, 2]").is_err());
        assert_eq!(t.pde(), 3.0);
        assert_eq!(t.named().nth(6), Some(("cuff", 7.0)));
    }
}
