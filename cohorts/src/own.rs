//! The virtual cohort's folder ([`generate`]): Latin hypercube draws, forward solves on the
//! patient-scaled `reymond96`, a patient file and radial recording per subject, `cohort.csv`
//! and a pair plot.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use hemopinn_export::write_atomic;
use hemopinn_models::Tree;
use hemopinn_models::cohort::{
    CSV_HEADER, Recording, Subject, cuff_errors, draw, radial_recording, simulate, solver_config,
};
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::waveform::RadialWaveform;
use hemopinn_plot::scatter_matrix_png;
use rayon::prelude::*;

use crate::{FolderError, MAX_SUBJECTS, Progress};

/// What a virtual cohort is drawn and measured with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnCohort {
    /// Number of subjects.
    pub n: usize,
    /// Seed of the draws, device errors and recordings.
    pub seed: u64,
    /// SD of the seeded cuff device error, mmHg (0: the simulated cuff site's reading).
    pub cuff_error_sd_mmhg: f64,
    /// How each subject's radial waveform is recorded.
    pub recording: Recording,
    /// Replace a cohort already in the folder (its files are removed first).
    pub force: bool,
}

/// What [`generate`] made.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// Subjects drawn.
    pub n: usize,
    /// Subjects simulated and written.
    pub simulated: usize,
    /// Seconds of the forward solves.
    pub wall_s: f64,
    /// Threads they ran on.
    pub threads: usize,
    /// The subjects that failed, with why (left out of the folder, listed in `cohort.csv`).
    pub failures: Vec<(String, String)>,
}

impl std::fmt::Display for Generated {
    /// The counts and time, then a line per failure.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} subjects simulated in {:.1} s ({} threads)",
            self.simulated, self.n, self.wall_s, self.threads
        )?;
        for (id, e) in &self.failures {
            write!(f, "\n  failed: {id}: {e}")?;
        }
        Ok(())
    }
}

/// Refuses an `out` that holds a cohort unless `force`, then removes that cohort's files.
fn clear_old_cohort(out: &Path, force: bool) -> Result<(), FolderError> {
    let patients = out.join("patients");
    let old: Vec<PathBuf> = match std::fs::read_dir(&patients) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml" || x == "csv"))
            .collect(),
        Err(_) => vec![],
    };
    let owned = [out.join("cohort.csv"), out.join("pairplot.png")];
    if old.is_empty() && !owned.iter().any(|f| f.exists()) {
        return Ok(());
    }
    if !force {
        return Err(FolderError::Occupied {
            path: out.into(),
            files: old.len(),
        });
    }
    for f in old.iter().chain(owned.iter().filter(|f| f.exists())) {
        std::fs::remove_file(f).map_err(|e| FolderError::io(f, e))?;
    }
    Ok(())
}

/// One simulated subject, its recording and its solve's seconds.
type Solved = (Subject, RadialWaveform, f64);

/// Draws, simulates and writes the virtual cohort `c` into `out`.
pub fn generate(out: &Path, c: &OwnCohort, progress: &dyn Progress) -> Result<Generated, FolderError> {
    if !(1..=MAX_SUBJECTS).contains(&c.n) {
        return Err(FolderError::Count {
            what: "subjects",
            value: c.n,
            min: 1,
            max: MAX_SUBJECTS,
        });
    }
    let errors = cuff_errors(c.n, c.seed, c.cuff_error_sd_mmhg)?;
    c.recording.validate()?;
    clear_old_cohort(out, c.force)?;
    let full = Tree::named_or_file(hemopinn_models::tree::builtin::REFERENCE_FULL)?;
    let draws = draw(c.n, c.seed);
    let cfg = solver_config(&full);
    let failures = Mutex::new(Vec::new());
    progress.begin(c.n, c.n);
    let start = Instant::now();
    let results: Vec<Option<Solved>> = draws
        .par_iter()
        .zip(errors.par_iter())
        .enumerate()
        .map(|(i, (d, &error))| {
            let t0 = Instant::now();
            let r = simulate(&full, d, &cfg, error)
                .map_err(|e| e.to_string())
                .and_then(|s| {
                    let w = radial_recording(&s.solution, &c.recording, c.seed, i)
                        .ok_or_else(|| "the full tree has no radial site".to_string())?;
                    w.validate(
                        &s.patient.id,
                        s.patient.period_s(),
                        (s.patient.cuff_sbp_mmhg, s.patient.cuff_dbp_mmhg),
                    )
                    .map_err(|e| e.to_string())?;
                    Ok((s, w))
                });
            progress.step();
            match r {
                Ok((s, w)) => Some((s, w, t0.elapsed().as_secs_f64())),
                Err(e) => {
                    progress.line(&format!("{}: failed, skipped: {e}", d.id));
                    failures
                        .lock()
                        .expect("no panics while holding the lock")
                        .push((d.id.clone(), e));
                    None
                }
            }
        })
        .collect();
    progress.end();
    let wall_s = start.elapsed().as_secs_f64();
    let dir = out.join("patients");
    let mut csv = format!("{CSV_HEADER}\n");
    let (mut age, mut pwv, mut co, mut csbp) = (vec![], vec![], vec![], vec![]);
    for (d, r) in draws.iter().zip(&results) {
        let Some((s, w, secs)) = r else {
            writeln!(csv, "{}", d.failed_csv_row()).expect("writing to a String");
            continue;
        };
        let p = &s.patient;
        let file = format!("{}_radial.csv", p.id);
        write_atomic(&dir.join(&file), w.to_csv().as_bytes())?;
        let with_file = Patient {
            radial_waveform: Some(RadialWaveform {
                file: Some(file),
                ..Default::default()
            }),
            ..p.clone()
        };
        write_atomic(&dir.join(format!("{}.toml", p.id)), with_file.to_toml().as_bytes())?;
        writeln!(csv, "{}", s.csv_row(*secs)).expect("writing to a String");
        age.push(p.age_years);
        pwv.push(p.cfpwv_m_s);
        co.push(s.metrics.co_l_min);
        csbp.push(s.metrics.central.sbp_mmhg);
    }
    write_atomic(&out.join("cohort.csv"), csv.as_bytes())?;
    if !age.is_empty() {
        scatter_matrix_png(
            &out.join("pairplot.png"),
            &format!(
                "virtual cohort (n = {}, seed {}, cuff error SD {} mmHg, radial noise SD {} mmHg)",
                age.len(),
                c.seed,
                c.cuff_error_sd_mmhg,
                c.recording.noise_sd_mmhg
            ),
            &[
                ("age [y]", &age),
                ("cfPWV [m/s]", &pwv),
                ("CO [L/min]", &co),
                ("cSBP [mmHg]", &csbp),
            ],
        )?;
    }
    Ok(Generated {
        n: c.n,
        simulated: age.len(),
        wall_s,
        threads: rayon::current_num_threads(),
        failures: failures.into_inner().expect("lock not poisoned"),
    })
}
