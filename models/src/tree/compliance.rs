//! The compliance of a subtree ([`Tree::subtree_compliance`]): what a lumped outlet that
//! stands for it must store, split into the arteries' walls and the terminal beds.

use super::Tree;
use crate::tube_law::TubeLaw;

/// Midpoints per vessel of the volume-compliance quadrature.
const QUADRATURE_POINTS: usize = 16;

/// A subtree's compliance at one pressure, m^3/Pa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubtreeCompliance {
    /// The vessels' volume compliance, integral of dA/dP along each vessel.
    pub arterial: f64,
    /// The C of the Windkessels on its vessels (a stiffening one's at the same pressure).
    pub peripheral: f64,
}

impl SubtreeCompliance {
    /// Arterial plus peripheral.
    pub fn total(&self) -> f64 {
        self.arterial + self.peripheral
    }

    /// The arteries' share of the total (the f of a [`super::Stiffening`]); NaN for a subtree
    /// without compliance, which a validated tree cannot have (its C and PWV are positive).
    pub fn arterial_fraction(&self) -> f64 {
        self.arterial / self.total()
    }
}

impl Tree {
    /// The compliance of the subtree from vessel index `root` with every vessel at pressure
    /// `p_pa` (midpoint rule along its length). A vessel reached twice (anastomosis) counts
    /// once.
    pub fn subtree_compliance(&self, root: usize, p_pa: f64) -> SubtreeCompliance {
        let mut seen = vec![false; self.vessels.len()];
        let mut stack = vec![root];
        let mut out = SubtreeCompliance {
            arterial: 0.0,
            peripheral: 0.0,
        };
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            let v = &self.vessels[i];
            let dx = v.length_m / QUADRATURE_POINTS as f64;
            out.arterial += (0..QUADRATURE_POINTS)
                .map(|k| self.section(i, (k as f64 + 0.5) * dx).compliance(p_pa) * dx)
                .sum::<f64>();
            out.peripheral += self
                .windkessels
                .iter()
                .filter(|w| w.vessel == i)
                .map(|w| w.compliance_at(p_pa))
                .sum::<f64>();
            stack.extend(&v.daughters);
        }
        out
    }
}
