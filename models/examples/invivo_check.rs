//! Is our scaled tree too stiff? (issue 51, item 3.) Pulse pressure by age of the patient-
//! scaled `reymond96` against in-vivo references and against PWDB:
//! - McEniery et al. 2005 (`models/data/population/mceniery2005_table1_men.csv`): brachial
//!   (cuff) and aortic pulse pressure of healthy normotensive men by decade;
//! - our tree for that decade's typical man (height 1.75 m, HR 70 bpm, the decade's median
//!   cfPWV for normal blood pressure, Mattace-Raso 2010, McEniery's brachial SBP/DBP as the
//!   reading) at the prior SV (Poppe 2015) and the prior Windkessels;
//! - PWDB's subjects of that age as our forward solver solves them on their own network
//!   (`docs/validation/external/cohort/external.csv`), and our tree for the same subjects
//!   (their age, HR, SV, foot-to-foot cfPWV and cuff reading, the prior Windkessels): the
//!   like-for-like comparison of the two families, `PER_AGE` subjects a decade.
//!
//! Total arterial compliance is estimated as SV / central PP (Chemla et al. 1998, AJP
//! 274:H500: within 5% of the area method).
//!
//! `cargo run --release -p hemopinn-models --example invivo_check [-- external.csv]`

use hemopinn_models::Tree;
use hemopinn_models::cohort::solver_config;
use hemopinn_models::external::table::{ExternalTable, Row};
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::population::{cfpwv_reference, poppe_sv_ml};
use hemopinn_models::patient::scaling::patient_tree;
use hemopinn_models::patient::{Known, PATIENT_SCHEMA_VERSION, Patient, Sex};
use hemopinn_models::solver::Solver;

/// PWDB subjects of each age solved on our tree.
const PER_AGE: usize = 6;

/// Our full tree for `p` at `sv_ml`, solved: (SV, cuff PP, central PP).
fn ours(full: &Tree, p: &Patient, sv_ml: f64) -> Result<(f64, f64, f64), Box<dyn std::error::Error>> {
    let (tree, _) = patient_tree(full, full, p, 1.0, 1.0, Some(sv_ml))?;
    let s = Solver::new(&tree, &solver_config(full))?.run_periodic(&mut |_| true)?;
    let m = ClinicalMetrics::of(&tree, &s);
    Ok((m.sv_ml, m.cuff.ok_or("no cuff site")?.pp_mmhg, m.central.pp_mmhg))
}

fn patient(age: f64, hr: f64, cfpwv: f64, height: f64, (sbp, dbp): (f64, f64)) -> Patient {
    Patient {
        schema_version: PATIENT_SCHEMA_VERSION,
        id: format!("age_{age:.0}"),
        age_years: age,
        sex: Sex::Male,
        height_m: height,
        weight_kg: None,
        heart_rate_bpm: hr,
        cfpwv_m_s: cfpwv,
        cuff_sbp_mmhg: sbp,
        cuff_dbp_mmhg: dbp,
        radial_waveform: None,
        known: None::<Known>,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let external = std::env::args()
        .nth(1)
        .map_or_else(|| root.join("docs/validation/external/cohort/external.csv"), Into::into);
    let mceniery = std::fs::read_to_string(root.join("models/data/population/mceniery2005_table1_men.csv"))?;
    let table = ExternalTable::read(&external)?;
    let col = |name: &str| table.column(name);
    let (age_c, hr_c, sv_c, pwv_c) = (col("age_years")?, col("hr_bpm")?, col("sv_ml")?, col("cfpwv_m_s")?);
    let (cs_c, cd_c, bs_c, bd_c) = (
        col("csbp_mmhg")?,
        col("cdbp_mmhg")?,
        col("cuff_sbp_true_mmhg")?,
        col("cuff_dbp_true_mmhg")?,
    );
    let solved = table.solved()?;
    let full = Tree::named_or_file("reymond96")?;
    println!(
        "| age | McEniery brachial / aortic PP | ours, typical man at prior SV: SV, cuff / central PP, SV/cPP | PWDB (n): SV, cuff / central PP, SV/cPP | PWDB's first {PER_AGE}: theirs cuff / central PP | ours for them |\n|---|---|---|---|---|---|"
    );
    for line in mceniery.lines().skip(2).take(6) {
        let f: Vec<f64> = line.split(',').skip(1).map(|v| v.parse().unwrap_or(f64::NAN)).collect();
        let (age, bsbp, bdbp, bpp, app) = (f[0], f[2], f[4], f[8], f[12]);
        let (med, _, _) = cfpwv_reference(age);
        let typical = patient(age, 70.0, med, 1.75, (bsbp, bdbp));
        let (sv, cuff_pp, central_pp) = ours(&full, &typical, poppe_sv_ml(age))?;
        let subjects: Vec<Row> = solved.iter().copied().filter(|r| r.value(age_c) == age).collect();
        let v = |r: &Row, c| r.value(c);
        let mean = |f: &dyn Fn(&Row) -> f64| subjects.iter().map(f).sum::<f64>() / subjects.len() as f64;
        let (p_sv, p_cuff, p_central) = (
            mean(&|r| v(r, sv_c)),
            mean(&|r| v(r, bs_c) - v(r, bd_c)),
            mean(&|r| v(r, cs_c) - v(r, cd_c)),
        );
        let (mut theirs, mut mine) = ((0.0, 0.0), (0.0, 0.0));
        let first = &subjects[..PER_AGE.min(subjects.len())];
        for r in first {
            let p = patient(age, v(r, hr_c), v(r, pwv_c), 1.70, (v(r, bs_c), v(r, bd_c)));
            let (_, c, a) = ours(&full, &p, v(r, sv_c))?;
            theirs.0 += (v(r, bs_c) - v(r, bd_c)) / first.len() as f64;
            theirs.1 += (v(r, cs_c) - v(r, cd_c)) / first.len() as f64;
            mine.0 += c / first.len() as f64;
            mine.1 += a / first.len() as f64;
        }
        println!(
            "| {age:.0} | {bpp:.0} / {app:.0} | {sv:.1} ml, {cuff_pp:.1} / {central_pp:.1}, {:.2} | ({}) {p_sv:.1} ml, {p_cuff:.1} / {p_central:.1}, {:.2} | {:.1} / {:.1} | {:.1} / {:.1} ({:.2}x / {:.2}x) |",
            sv / central_pp,
            subjects.len(),
            p_sv / p_central,
            theirs.0,
            theirs.1,
            mine.0,
            mine.1,
            mine.0 / theirs.0,
            mine.1 / theirs.1
        );
    }
    Ok(())
}
