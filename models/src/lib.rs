//! # hemopinn-models
//!
//! The 1-D arterial network model of hemopinn: trees as data ([`tree`]), tube laws
//! ([`tube_law`]), the inflow waveform ([`inflow`]), the steady mean-flow solution ([`steady`]),
//! the linear transmission-line model ([`linear`]), the nonlinear forward solver ([`solver`])
//! and clinical metrics ([`metrics`]). SI units throughout; see [`units`] for the edges.
//!
//! ```
//! use hemopinn_models::{Tree, solver::{Solver, SolverConfig}};
//! let tree = Tree::named_or_file("boileau_cca").unwrap();
//! let solution = Solver::new(&tree, &SolverConfig::default()).unwrap().run_periodic(&mut |_| true).unwrap();
//! assert!(solution.rms_mmhg < 0.1);
//! ```

pub mod adan56;
pub mod clinic;
pub mod cohort;
pub mod columns;
pub mod error;
pub mod external;
pub mod inflow;
pub mod linear;
pub mod metrics;
pub mod outlet_correction;
pub mod outlet_fit;
pub mod patient;
pub mod pwdb;
pub mod solver;
pub mod steady;
pub mod tree;
pub mod truncate;
pub mod truncation_check;
pub mod tube_law;
pub mod units;

pub use error::{SolverError, TreeError};
pub use inflow::Inflow;
pub use tree::Tree;
