//! # hemopinn-report
//!
//! What people look at (PNG figures drawn by hemopinn-plot, and self-contained HTML pages): a
//! PINN run's convergence and waveforms ([`convergence_png`], [`waveforms_png`]), a validation
//! study's agreement with the truth ([`study_figures`]), a forward solve's pressure and flow and
//! an input impedance ([`pressure_flow_png`], [`impedance_png`]), and the report page of a run
//! or a study, `report.html` ([`write_run_page`], [`write_study_page`]). The training crate
//! computes; this crate shows what it computed. Errors: [`ReportError`].

use std::path::Path;

use hemopinn_train::inversion::Summary;
use hemopinn_train::study::report::Report;

mod error;
mod forward;
mod html;
mod run;
mod study;

pub use error::ReportError;
pub use forward::{impedance_png, pressure_flow_png};
pub use html::{run_page, study_page};
pub use run::{convergence_png, waveforms_png};
pub use study::study_figures;

/// Writes `dir/report.html`, the page of the run whose summary is `summary` (its figures,
/// already in `dir`, inline).
pub fn write_run_page(summary: &Summary, dir: &Path) -> Result<(), ReportError> {
    let page = run_page(summary, dir)?;
    Ok(hemopinn_export::write_atomic(
        &dir.join("report.html"),
        page.as_bytes(),
    )?)
}

/// Writes `dir/report.html`, the page of the study whose report is `report` (its figures,
/// already in `dir`, inline).
pub fn write_study_page(report: &Report, dir: &Path) -> Result<(), ReportError> {
    let page = study_page(report, dir)?;
    Ok(hemopinn_export::write_atomic(
        &dir.join("report.html"),
        page.as_bytes(),
    )?)
}
