//! Where our scaled tree loses compliance against PWDB (issue 51, item 3): for PWDB subjects,
//! the arterial (wall) and peripheral (Windkessel) compliance of PWDB's own network and of our
//! patient-scaled `reymond96` for the same subject (age, HR, SV, foot-to-foot cfPWV, cuff
//! reading, the prior Windkessels), each at the subject's MAP; also the total peripheral
//! resistance, the aortic-root characteristic impedance and the length-weighted mean PWV.
//!
//! `cargo run --release -p hemopinn-models --example compliance_split [-- external.csv]`

use hemopinn_models::Tree;
use hemopinn_models::clinic::foot_to_foot_cfpwv;
use hemopinn_models::cohort::solver_config;
use hemopinn_models::external::table::ExternalTable;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::scaling::patient_tree;
use hemopinn_models::patient::{Known, PATIENT_SCHEMA_VERSION, Patient, Sex};
use hemopinn_models::pwdb::{default_data_dir, network::subject_tree};
use hemopinn_models::solver::Solver;
use hemopinn_models::tube_law::TubeLaw;

const MMHG: f64 = 133.322;

fn split(t: &Tree, p: f64) -> (f64, f64, f64, f64, f64) {
    let c = t.subtree_compliance(t.inlet_vessel, p);
    let rt = 1.0 / t.windkessels.iter().map(|w| 1.0 / w.total_resistance()).sum::<f64>();
    let s = t.section(t.inlet_vessel, 0.0);
    let z0 = t.blood.density_kg_m3 * s.wave_speed(p) / s.area(p);
    let (mut l, mut tt) = (0.0, 0.0);
    for (i, v) in t.vessels.iter().enumerate() {
        let c = t.section(i, 0.5 * v.length_m).wave_speed(p);
        l += v.length_m;
        tt += v.length_m / c;
    }
    (
        c.arterial * 1e6 * MMHG,
        c.peripheral * 1e6 * MMHG,
        rt / MMHG * 1e-6,
        z0 / MMHG * 1e-6,
        l / tt,
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let external = std::env::args()
        .nth(1)
        .map_or_else(|| root.join("docs/validation/external/cohort/external.csv"), Into::into);
    let table = ExternalTable::read(&external)?;
    let col = |name: &str| table.column(name);
    let (n_c, age_c, hr_c, sv_c, pwv_c, bs_c, bd_c) = (
        col("number")?,
        col("age_years")?,
        col("hr_bpm")?,
        col("sv_ml")?,
        col("cfpwv_m_s")?,
        col("cuff_sbp_true_mmhg")?,
        col("cuff_dbp_true_mmhg")?,
    );
    let full = Tree::named_or_file("reymond96")?;
    let dir = default_data_dir();
    println!(
        "| subject | age | PWDB: C_art / C_per ml/mmHg, R_T mmHg s/ml, Z0, mean PWV | ours: same | cfPWV given / ours foot-to-foot | cuff PP theirs / ours |\n|---|---|---|---|---|---|"
    );
    let mut seen = std::collections::HashMap::<i64, usize>::new();
    for r in table.solved()? {
        let v = |c| r.value(c);
        let age = v(age_c);
        let count = seen.entry(age as i64).or_default();
        *count += 1;
        if *count > 2 {
            continue;
        }
        let number: u32 = r.text(n_c).parse()?;
        let (_, theirs) = subject_tree(&dir, number)?;
        let (sbp, dbp) = (v(bs_c), v(bd_c));
        let p = Patient {
            schema_version: PATIENT_SCHEMA_VERSION,
            id: format!("pwdb_{number}"),
            age_years: age,
            sex: Sex::Male,
            height_m: 1.70,
            weight_kg: None,
            heart_rate_bpm: v(hr_c),
            cfpwv_m_s: v(pwv_c),
            cuff_sbp_mmhg: sbp,
            cuff_dbp_mmhg: dbp,
            radial_waveform: None,
            known: None::<Known>,
        };
        let (mine, _) = patient_tree(&full, &full, &p, 1.0, 1.0, Some(v(sv_c)))?;
        let map = (dbp + (sbp - dbp) / 3.0) * MMHG;
        let sol = Solver::new(&mine, &solver_config(&full))?.run_periodic(&mut |_| true)?;
        let ftf = foot_to_foot_cfpwv(&mine, &sol)?.map_or(f64::NAN, |t| t.cfpwv_m_s);
        let pp = ClinicalMetrics::of(&mine, &sol).cuff.map_or(f64::NAN, |c| c.pp_mmhg);
        let f = |x: (f64, f64, f64, f64, f64)| format!("{:.3} / {:.3}, {:.3}, {:.3}, {:.2}", x.0, x.1, x.2, x.3, x.4);
        println!(
            "| {number} | {age:.0} | {} | {} | {:.2} / {ftf:.2} | {:.1} / {pp:.1} |",
            f(split(&theirs, map)),
            f(split(&mine, map)),
            v(pwv_c),
            sbp - dbp
        );
    }
    Ok(())
}
