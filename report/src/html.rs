//! The report pages, `report.html`: one self-contained file (figures inline as PNG data, no
//! script, no external resource) that a browser opens from disk. A run's page
//! ([`run_page`]): the inputs, the estimate with its 90% intervals, every check with its figure
//! and limit, the verdict, the summary in words and the figures. A study's page
//! ([`study_page`]): its report and its figures.

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;
use hemopinn_export::card::{Card, Estimate};
use hemopinn_train::inversion::Summary;
use hemopinn_train::study::report::Report;

use crate::ReportError;

/// The page's style: readable on a screen and on paper.
const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;text-align:left}\
th{background:#eee}.pass{color:#060}.fail{color:#b00;font-weight:bold}img{max-width:100%;border:1px solid #ddd}\
pre{background:#f6f6f6;padding:1em;white-space:pre-wrap;font-size:13px}";

/// `text` with the characters HTML gives a meaning escaped (written here: four replacements,
/// no library needed for them).
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The PNG at `path` as an inline image with its caption.
fn figure(path: &Path, caption: &str) -> Result<String, ReportError> {
    let bytes = std::fs::read(path).map_err(|source| ReportError::Read {
        path: path.into(),
        source,
    })?;
    let data = base64::engine::general_purpose::STANDARD.encode(bytes);
    Ok(format!(
        "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{data}\"><figcaption>{0}</figcaption></figure>\n",
        escape(caption)
    ))
}

/// A page around `body`.
fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{0}</title><style>{STYLE}</style></head>\n<body><h1>{0}</h1>\n{body}</body></html>\n",
        escape(title)
    )
}

/// A row of the estimate table.
fn estimate_row(name: &str, unit: &str, e: &Estimate, digits: usize) -> String {
    let interval = match (e.learned, e.interval_90) {
        (true, Some([lo, hi])) => format!("{lo:.digits$} - {hi:.digits$}"),
        (true, None) => "not computed".into(),
        (false, _) => "known, not estimated".into(),
    };
    format!(
        "<tr><td>{name}</td><td>{:.digits$} {unit}</td><td>{interval}</td></tr>\n",
        e.value
    )
}

/// The card's estimate and checks as tables.
fn card_tables(card: &Card) -> String {
    let mut s = String::from(
        "<h2>Estimate</h2>\n<table><tr><th>quantity</th><th>answer</th><th>90% credible interval</th></tr>\n",
    );
    s.push_str(&estimate_row("cardiac output", "L/min", &card.cardiac_output_l_min, 2));
    s.push_str(&estimate_row("central SBP", "mmHg", &card.central_sbp_mmhg, 1));
    s.push_str(&estimate_row("lambda_u (inflow)", "", &card.lambda_u, 3));
    s.push_str(&estimate_row("lambda_RT (resistance)", "", &card.lambda_rt, 3));
    s.push_str(&estimate_row("lambda_CT (compliance)", "", &card.lambda_ct, 3));
    s.push_str("</table>\n<h2>Checks</h2>\n<table><tr><th>check</th><th>result</th><th>figure</th><th>limit</th><th>what</th></tr>\n");
    for k in &card.checks {
        let (class, said) = if k.passed {
            ("pass", "passed")
        } else {
            ("fail", "FAILED")
        };
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td class=\"{class}\">{said}</td><td>{:.4} {}</td><td>{:.4} {}</td><td>{}</td></tr>",
            escape(&k.name),
            k.figure,
            escape(&k.unit),
            k.limit,
            escape(&k.unit),
            escape(&k.detail)
        );
    }
    let c = &card.cuff;
    let _ = writeln!(
        s,
        "</table>\n<p>Cuff: the model's {:.1}/{:.1} mmHg against the reading {:.1}/{:.1} (misfit {:.2} mmHg, limit {:.1}).</p>",
        c.model_mmhg[0], c.model_mmhg[1], c.reading_mmhg[0], c.reading_mmhg[1], c.misfit_mmhg, c.limit_mmhg
    );
    let (class, verdict) = if card.trusted {
        ("pass", "trusted: every check passed")
    } else {
        ("fail", "NOT TRUSTED: a check failed; do not use this answer")
    };
    let _ = writeln!(s, "<p class=\"{class}\">Verdict: {verdict}.</p>");
    s
}

/// The report page of the run whose summary is `summary` and whose figures are in `dir`
/// (`waveforms.png` and `convergence.png` of a PINN run; a classical run has none).
pub fn run_page(summary: &Summary, dir: &Path) -> Result<String, ReportError> {
    let p = &summary.patient;
    let mut body = String::new();
    let _ = writeln!(
        body,
        "<p>{} inverse, {} mode, tree {}, hemopinn {}.</p>",
        summary.method.name(),
        summary.mode.name(),
        escape(&summary.tree),
        escape(summary.version.as_deref().unwrap_or("(version not recorded)"))
    );
    let _ = writeln!(
        body,
        "<h2>Inputs</h2>\n<table><tr><th>age</th><th>sex</th><th>height</th><th>heart rate</th><th>cfPWV</th><th>cuff</th></tr>\
         <tr><td>{:.0} y</td><td>{:?}</td><td>{:.2} m</td><td>{:.0} bpm</td><td>{:.2} m/s</td><td>{:.0}/{:.0} mmHg</td></tr></table>",
        p.age_years, p.sex, p.height_m, p.heart_rate_bpm, p.cfpwv_m_s, p.cuff_sbp_mmhg, p.cuff_dbp_mmhg
    );
    match summary.card() {
        Some(card) => body.push_str(&card_tables(&card)),
        None => {
            let k = &summary.clinical;
            let _ = writeln!(
                body,
                "<h2>Estimate</h2>\n<p>CO {:.2} L/min, central SBP {:.1} mmHg (the classical inverse has no network to check; its intervals are below).</p>",
                k.co_l_min, k.central.sbp_mmhg
            );
        }
    }
    if let Some(w) = summary.cuff_misfit_warning() {
        let _ = writeln!(body, "<p class=\"fail\">WARNING: {}</p>", escape(&w));
    }
    body.push_str("<h2>In words</h2>\n<pre>");
    for line in summary.describe() {
        let _ = writeln!(body, "{}", escape(&line));
    }
    body.push_str("</pre>\n");
    for (file, caption) in [
        (
            "waveforms.png",
            "Pressure and velocity at the aortic root, the cuff and the wrist: the PINN (solid), the forward solver at its parameters (dashed), the cuff reading (dots), the central SBP's 90% interval (band)",
        ),
        ("convergence.png", "The loss terms and CO over the iterations"),
    ] {
        let path = dir.join(file);
        if path.exists() {
            body.push_str(&figure(&path, caption)?);
        }
    }
    Ok(page(&format!("hemopinn: patient {}", p.id), &body))
}

/// The report page of a study whose report is `report` and whose figures are in `dir`.
pub fn study_page(report: &Report, dir: &Path) -> Result<String, ReportError> {
    let mut body = format!("<pre>{}</pre>\n", escape(&report.markdown()));
    for (file, caption) in [
        ("correlation.png", "Each method's estimate against the truth"),
        (
            "bland_altman.png",
            "The difference from the truth against the mean, with its bias and 1.96 SD limits",
        ),
    ] {
        let path = dir.join(file);
        if path.exists() {
            body.push_str(&figure(&path, caption)?);
        }
    }
    Ok(page(
        &format!("hemopinn: validation study of {} subjects", report.subjects),
        &body,
    ))
}
