//! What `hemopinn eval` prints of a frozen model: fields at points as CSV or JSON
//! ([`table`]) and the clinical summary with the model card as text ([`card_text`]).

use std::fmt::Write as _;

use crate::{Fields, Model};

/// The points and fields as CSV or JSON, vessels by their ids.
pub fn table(model: &Model, points: &[(usize, f64, f64)], f: &Fields, json: bool) -> String {
    let id = |v: usize| model.vessels()[v].id;
    if json {
        return serde_json::to_string_pretty(&serde_json::json!({
            "vessel_id": points.iter().map(|p| id(p.0)).collect::<Vec<_>>(),
            "x_m": points.iter().map(|p| p.1).collect::<Vec<_>>(),
            "t_s": points.iter().map(|p| p.2).collect::<Vec<_>>(),
            "u_m_s": f.u, "p_pa": f.p, "a_m2": f.a, "q_m3_s": f.q,
        }))
        .expect("numbers and strings serialise");
    }
    let mut s = String::from("vessel_id,x_m,t_s,u_m_s,p_pa,a_m2,q_m3_s\n");
    for (i, &(v, x, t)) in points.iter().enumerate() {
        writeln!(s, "{},{x},{t},{},{},{},{}", id(v), f.u[i], f.p[i], f.a[i], f.q[i]).expect("writing to a String");
    }
    s
}

/// The summary for people: what this device computes from the frozen network
/// ([`crate::clinical::summary`]), then the training run's card.
pub fn card_text(model: &Model, summary: &serde_json::Value) -> String {
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let (c, q) = (&summary["central"], &summary["cuff"]);
    let mut s = format!(
        "model              {} (tree {})\n\
         evaluated here     CO {:.2} L/min (root-flow integral), central {:.1}/{:.1} mmHg, cuff {:.1}/{:.1} mmHg, HR {:.0} bpm\n",
        model.metadata().get("patient_id").map_or("?", String::as_str),
        model.metadata().get("tree_id").map_or("?", String::as_str),
        f(&summary["co_root_flow_l_min"]),
        f(&c["sbp_mmhg"]),
        f(&c["dbp_mmhg"]),
        f(&q["sbp_mmhg"]),
        f(&q["dbp_mmhg"]),
        f(&summary["hr_bpm"]),
    );
    match model.card() {
        Some(card) => s.push_str(&card.text()),
        None => s.push_str(
            "this model carries no card (exported before schema 1.2, or not by a training run): \
             re-export its run with `hemopinn export --run DIR --out DIR` to see its intervals and checks\n",
        ),
    }
    s
}
