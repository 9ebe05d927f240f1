//! Errors of the model crate. Every variant names the item that is wrong and how.

use std::path::PathBuf;

/// Anything that can go wrong while loading or validating a tree or an inflow waveform.
#[derive(Debug, thiserror::Error)]
pub enum TreeError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema (missing or unknown field, wrong type).
    #[error("tree file {origin}: {message}")]
    Parse {
        /// File name or built-in tree id.
        origin: String,
        /// The parser's message (it names the field and the line).
        message: String,
    },
    /// The file declares a schema version this build does not read.
    #[error("tree file {origin}: schema_version {found} is not supported (this build reads {supported})")]
    SchemaVersion {
        /// File name or built-in tree id.
        origin: String,
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// A numeric field of a vessel is out of its physical range.
    #[error("vessel {vessel}: {field} = {value} is invalid: {expected}")]
    VesselValue {
        /// Vessel id.
        vessel: u32,
        /// Field name as in the file.
        field: &'static str,
        /// The value found.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A numeric field outside vessels (blood, profile, tube law, Windkessel, site) is invalid.
    #[error("{item}: {field} = {value} is invalid: {expected}")]
    Value {
        /// Which table or item, e.g. `windkessel on vessel 8`.
        item: String,
        /// Field name as in the file.
        field: &'static str,
        /// The value found.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A wall parameter required by the tree's tube law is missing on a vessel.
    #[error("vessel {vessel}: field {field} is required by tube law '{law}'")]
    MissingWall {
        /// Vessel id.
        vessel: u32,
        /// Missing field.
        field: &'static str,
        /// Tube law of the tree.
        law: &'static str,
    },
    /// Two vessels share an id.
    #[error("vessel id {vessel} appears more than once")]
    DuplicateVessel {
        /// The repeated id.
        vessel: u32,
    },
    /// A vessel lists a daughter that does not exist.
    #[error("vessel {vessel} lists daughter {daughter}, which is not a vessel of this tree")]
    UnknownDaughter {
        /// Parent id.
        vessel: u32,
        /// The dangling daughter id.
        daughter: u32,
    },
    /// An item refers to a vessel that does not exist.
    #[error("{item} refers to vessel {vessel}, which is not a vessel of this tree")]
    UnknownVessel {
        /// The referring item.
        item: String,
        /// The missing id.
        vessel: u32,
    },
    /// The vessels form a directed cycle.
    #[error("vessel {vessel} is downstream of itself (directed cycle in the daughters lists)")]
    Cycle {
        /// A vessel on the cycle.
        vessel: u32,
    },
    /// A vessel has no parent but is not the inlet vessel.
    #[error(
        "vessel {vessel} has no parent (no vessel lists it in its `daughters`) and is not the inlet vessel {inlet} (`inlet_vessel`)"
    )]
    Orphan {
        /// The vessel.
        vessel: u32,
        /// The declared inlet.
        inlet: u32,
    },
    /// The inlet vessel has a parent.
    #[error("inlet vessel {vessel} is listed as the daughter of vessel {parent}")]
    InletHasParent {
        /// Inlet id.
        vessel: u32,
        /// Its parent.
        parent: u32,
    },
    /// A vessel without daughters has no Windkessel outlet.
    #[error("vessel {vessel} has no daughters and no [[windkessel]] outlet: its distal end would be closed")]
    OpenEnd {
        /// The vessel.
        vessel: u32,
    },
    /// The inflow waveform is malformed.
    #[error("inflow {origin}: {message}")]
    Inflow {
        /// File name.
        origin: String,
        /// What is wrong, with the row.
        message: String,
    },
    /// A named site is not in the tree.
    #[error("site '{name}' is not defined by tree {tree}; it defines: {known}")]
    UnknownSite {
        /// Requested site.
        name: String,
        /// Tree id.
        tree: String,
        /// Sites that exist.
        known: String,
    },
    /// The forward solve of a patient's full tree, to which its truncation's lumped outlets
    /// are fitted, failed.
    #[error(
        "the forward solve of {tree} that sets its truncation's lumped outlets failed: {source}; \
         check the patient's heart rate, cfPWV and cuff pressures, or run the full tree itself"
    )]
    OutletSolve {
        /// The scaled full tree's id.
        tree: String,
        /// Why the solve failed.
        #[source]
        source: Box<SolverError>,
    },
}

/// Failures of the forward solver.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// A state became NaN/inf or the area non-positive.
    #[error("non-finite or non-physical state in vessel {vessel} at t = {time_s:.5} s (cycle {cycle}): {what}")]
    NonFinite {
        /// Vessel id.
        vessel: u32,
        /// Simulation time.
        time_s: f64,
        /// Cycle number (1-based).
        cycle: usize,
        /// Description of the bad value.
        what: String,
    },
    /// The CFL condition was violated during the run.
    #[error(
        "CFL condition violated in vessel {vessel}: Courant number {courant:.3} > {limit} at t = {time_s:.5} s; \
         reduce the CFL target or refine the time step"
    )]
    Cfl {
        /// Vessel id.
        vessel: u32,
        /// Courant number reached.
        courant: f64,
        /// Allowed maximum.
        limit: f64,
        /// Simulation time.
        time_s: f64,
    },
    /// A junction Newton solve did not converge.
    #[error("junction at the distal end of vessel {vessel}: pressure solve did not converge at t = {time_s:.5} s")]
    Junction {
        /// A vessel meeting at the junction.
        vessel: u32,
        /// Simulation time.
        time_s: f64,
    },
    /// A solver setting is out of range.
    #[error("solver setting {field} = {value} is invalid: {expected}")]
    Config {
        /// Setting name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The periodic state was not reached within the cycle budget.
    #[error(
        "not periodic after {cycles} cycles: cycle-to-cycle RMS {rms_mmhg:.4} mmHg > tolerance {tol_mmhg} mmHg \
         (raise max_cycles or loosen the tolerance)"
    )]
    NotPeriodic {
        /// Cycles run.
        cycles: usize,
        /// Last RMS difference.
        rms_mmhg: f64,
        /// Tolerance.
        tol_mmhg: f64,
    },
    /// A lumped outlet's wave correction belongs to another period than the tree's inflow.
    #[error(
        "windkessel '{outlet}': its wave correction was fitted to a {wave_period_s} s cycle but the tree's inflow \
         has a {inflow_period_s} s cycle; rebuild the tree for this heart rate (or drop the outlet's `wave`)"
    )]
    WavePeriod {
        /// Outlet name.
        outlet: String,
        /// The wave's period, s.
        wave_period_s: f64,
        /// The inflow's period, s.
        inflow_period_s: f64,
    },
    /// The run was interrupted by the caller.
    #[error("interrupted after {cycles} cycles")]
    Interrupted {
        /// Cycles completed.
        cycles: usize,
    },
}
