//! The in-silico validation study of a cohort (made by `hemopinn cohort generate`: truth from
//! the forward solver on the full patient-scaled `reymond96`): for every subject the inverse
//! PINN (with the refine-on-failed-check rule) and the classical baseline on the truncated
//! `reymond8` estimate CO and cSBP from the cuff reading; [`report`] compares both with the
//! truth. Subjects run in parallel; a finished subject's record (`subjects/ID.json`) is not
//! redone after an interruption.

use std::path::{Path, PathBuf};

use hemopinn_models::patient::Patient;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::check::{FitCheck, PhysicsCheck};
use crate::classical::Classical;
use crate::inversion::self_consistent::{SelfConsistency, Settled};
use crate::inversion::{Memory, Method, PinnAnswer, Plan, Refine, Rejected, Request, invert, invert_with};
use crate::network::{Backend, Precision};
use crate::optim::StopReason;
use crate::posterior::{Identifiability, Prior, Uncertainty};
use crate::problem::Init;
use crate::problem::{Clinical, Mode, RadialFit, Settings};
use crate::trainer::{Evaluator, Schedule, Unmonitored};
use hemopinn_export::write_json;

mod agreement;
pub mod consistency;
pub mod coverage;
mod markdown;
pub mod report;
pub mod widths;

pub use agreement::Agreement;

/// Which methods a study runs on every subject.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StudyMethods {
    /// The PINN and the classical baseline.
    #[default]
    Both,
    /// The classical baseline alone (forward solves; minutes for a cohort, e.g. a prior
    /// sensitivity study of the estimate both methods share).
    Classical,
}

impl std::str::FromStr for StudyMethods {
    type Err = TrainError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "both" => Ok(Self::Both),
            "classical" => Ok(Self::Classical),
            other => Err(hemopinn_inverse::InverseError::Unknown {
                what: "methods",
                value: other.into(),
                expected: "'both' (PINN and classical) or 'classical'",
            }
            .into()),
        }
    }
}

/// How every subject is inverted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StudyConfig {
    /// What is learned (validation or clinical).
    pub mode: Mode,
    /// The methods run (both in records that predate the choice).
    #[serde(default)]
    pub methods: StudyMethods,
    /// The PINN's schedule.
    pub schedule: Schedule,
    /// Interior collocation points per vessel of the PINN.
    pub interior_points: usize,
    /// Interior points of the second training of a PINN that fails its fit check; 0: never.
    pub refine_points: usize,
    /// Whether that second training starts from the first network (false: from the study's
    /// initial point again, as in records that predate the choice).
    #[serde(default)]
    pub refine_from_first: bool,
    /// Most optimiser iterations of the classical baseline.
    pub classical_iters: usize,
    /// Clinical mode's prior and the cuff's error (the default in records that predate it).
    #[serde(default)]
    pub prior: Prior,
    /// How each PINN starts (Xavier in records that predate the choice).
    #[serde(default)]
    pub init: Init,
    /// Clinical mode: whether a patient's radial waveform is used when its file has one
    /// (false, the default: cuff only). Records that predate the choice read true: their
    /// patients had no waveform, so they were cuff-only either way.
    #[serde(default = "yes")]
    pub use_radial: bool,
    /// The PINN's tensor precision (f64 in records that predate the choice, when f64 was the
    /// only precision a study ran in).
    #[serde(default = "f64_precision")]
    pub precision: Precision,
    /// Refit the tree at each answer and invert again until it settles
    /// (`crate::inversion::self_consistent`); None: the tree fitted at the prior is kept (as in
    /// records that predate the choice).
    #[serde(default)]
    pub self_consistent: Option<Settled>,
    /// Where the PINN's tensors live: flex (CPU) or wgpu (GPU; flex in records that predate
    /// the choice).
    #[serde(default)]
    pub backend: Backend,
}

fn yes() -> bool {
    true
}

fn f64_precision() -> Precision {
    Precision::F64
}

impl StudyConfig {
    /// The study of `hemopinn validate` in `mode` with its defaults: both methods, the
    /// pre-trained start, 4000 SSBroyden2 iterations with the settled stop, the default
    /// interior points, refinement at 1024 points per vessel from the first network, the
    /// mode's classical budget and
    /// the default prior.
    pub fn default_for(mode: Mode) -> Self {
        let init = Init::Pretrained;
        Self {
            mode,
            methods: StudyMethods::Both,
            schedule: Schedule::default_for(init),
            interior_points: Settings::default().interior_points,
            refine_points: Refine::DEFAULT.points,
            refine_from_first: Refine::DEFAULT.from_first,
            classical_iters: crate::classical::default_max_iters(mode),
            prior: Prior::default(),
            init,
            use_radial: false,
            precision: Settings::default().precision,
            self_consistent: Some(Settled::default()),
            backend: Backend::Flex,
        }
    }
}

/// One method's estimate for a subject.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Estimate {
    /// Cardiac output, L/min.
    pub co_l_min: f64,
    /// Central SBP, mmHg: the posterior's (the model's with the model-form term's part, when
    /// the estimate has intervals).
    pub csbp_mmhg: f64,
    /// Inflow multiplier.
    pub lambda_u: f64,
    /// Terminal resistance multiplier.
    pub lambda_rt: f64,
    /// Terminal compliance multiplier.
    pub lambda_ct: f64,
    /// Compute time, s.
    pub wall_s: f64,
    /// The PINN's fit check (none for the classical baseline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_check: Option<FitCheck>,
    /// Interior points per vessel of the PINN that gave this estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interior_points: Option<usize>,
    /// The PINN's physics check (none for the classical baseline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics_check: Option<PhysicsCheck>,
    /// The first PINN's checks when it was not trusted and the subject was trained again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejected: Option<Rejected>,
    /// 90% credible intervals of the estimate (`docs/posterior.md`); none in records that
    /// predate them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<Uncertainty>,
    /// Iterations of the PINN training that gave this estimate (none for the classical
    /// baseline and in records that predate it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// Why that training stopped (none for the classical baseline and in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<StopReason>,
    /// The fit of the measured radial beat (none without a waveform, and in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial: Option<RadialFit>,
    /// What the data identify at the estimate (none in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identifiability: Option<Identifiability>,
    /// The refits of the self-consistent tree and the full tree at the answer (none when
    /// the study kept the prior's tree, and in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_consistency: Option<SelfConsistency>,
}

impl Estimate {
    fn of(c: &Clinical, wall_s: f64) -> Self {
        Self {
            co_l_min: c.co_l_min,
            csbp_mmhg: c.central.sbp_mmhg,
            lambda_u: c.lambdas.u,
            lambda_rt: c.lambdas.rt,
            lambda_ct: c.lambdas.ct,
            wall_s,
            fit_check: None,
            physics_check: None,
            interior_points: None,
            rejected: None,
            uncertainty: None,
            iterations: None,
            stop_reason: None,
            radial: c.radial,
            identifiability: None,
            self_consistency: None,
        }
    }

    /// The estimate of a (possibly refined) PINN.
    pub fn of_pinn(r: &PinnAnswer) -> Self {
        Self {
            fit_check: Some(r.assessment.fit_check),
            physics_check: Some(r.assessment.physics_check.clone()),
            interior_points: Some(r.interior_points),
            rejected: r.rejected.clone(),
            uncertainty: Some(r.assessment.uncertainty.clone()),
            iterations: Some(r.fit.trained.records.len()),
            stop_reason: Some(r.fit.trained.reason),
            identifiability: Some(r.assessment.identifiability.clone()),
            csbp_mmhg: r.assessment.uncertainty.central_sbp_mmhg.estimate,
            ..Self::of(&r.assessment.clinical, r.wall_s)
        }
    }

    /// Whether the PINN estimate passed every check (false for an estimate without them).
    pub fn trusted(&self) -> bool {
        match (&self.fit_check, &self.physics_check) {
            (Some(f), Some(p)) => crate::check::trusted(f, p),
            _ => false,
        }
    }

    /// The estimate of the classical baseline.
    pub fn of_classical(c: &Classical) -> Self {
        Self {
            uncertainty: c.uncertainty.clone(),
            identifiability: c.identifiability.clone(),
            csbp_mmhg: c
                .uncertainty
                .as_ref()
                .map_or(c.clinical.central.sbp_mmhg, |u| u.central_sbp_mmhg.estimate),
            ..Self::of(&c.clinical, c.wall_s)
        }
    }
}

/// A finished subject.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SubjectResult {
    /// Subject id.
    pub id: String,
    /// Age, years.
    pub age_years: f64,
    /// Cuff SBP, mmHg.
    pub cuff_sbp_mmhg: f64,
    /// Cuff DBP, mmHg.
    pub cuff_dbp_mmhg: f64,
    /// True CO, L/min.
    pub true_co_l_min: f64,
    /// True central SBP, mmHg.
    pub true_csbp_mmhg: f64,
    /// The PINN's estimate (none in a classical-only study).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinn: Option<Estimate>,
    /// The classical baseline's estimate.
    pub classical: Estimate,
    /// Forward solves of the classical baseline.
    pub forward_solves: usize,
    /// Whether the classical optimiser met its tolerance within its budget (absent in
    /// records written before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub classical_converged: Option<bool>,
    /// The cohort's true terminal-resistance multiplier (clinical mode estimates it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub true_lambda_rt: Option<f64>,
    /// The cohort's true terminal-compliance multiplier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub true_lambda_ct: Option<f64>,
    /// How the subject was inverted (absent in records of versions before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<StudyConfig>,
    /// The PINN's design, weights and seed of the first fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<Settings>,
    /// The hemopinn version that made the record (absent in records of versions before it
    /// was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<String>,
    /// Read back from an earlier invocation's record rather than computed by this one.
    #[serde(skip)]
    pub reused: bool,
}

/// The patients of a cohort folder (`patients/*.toml`), sorted by file name.
pub fn load_cohort(cohort: &Path) -> Result<Vec<Patient>, TrainError> {
    let files = hemopinn_models::cohort::patient_files(cohort).map_err(|_| TrainError::Run {
        path: cohort.into(),
        reason: "no patients/ folder (a cohort folder holds its subjects in patients/*.toml)".into(),
    })?;
    if files.is_empty() {
        return Err(TrainError::Run {
            path: cohort.into(),
            reason: "patients/ holds no .toml files".into(),
        });
    }
    let patients: Vec<Patient> = files.iter().map(|f| Patient::load(f)).collect::<Result<_, _>>()?;
    // Records are keyed on the id: two files of one id would share (and overwrite) a record.
    let mut first: std::collections::HashMap<&str, &Path> = std::collections::HashMap::new();
    for (p, f) in patients.iter().zip(&files) {
        if let Some(other) = first.insert(&p.id, f) {
            return Err(TrainError::Run {
                path: f.clone(),
                reason: format!(
                    "patient id {:?} is also the id of {}; ids name the subjects' records and must be unique within a cohort",
                    p.id,
                    other.display()
                ),
            });
        }
    }
    Ok(patients)
}

/// The version written into every record.
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Inverts one subject with the study's methods, its PINN trainings' losses evaluated as
/// `evaluator` says.
pub fn subject(patient: &Patient, config: &StudyConfig, evaluator: &Evaluator) -> Result<SubjectResult, TrainError> {
    let missing = |reason: &str| TrainError::Subject {
        subject: patient.id.clone(),
        reason: reason.into(),
    };
    let known = patient
        .known
        .clone()
        .ok_or_else(|| missing("no [known] truth (a study compares each answer with its subject's truth)"))?;
    let (Some(true_co_l_min), Some(true_csbp_mmhg)) = (known.co_l_min, known.csbp_mmhg) else {
        return Err(missing("[known] needs co_l_min and csbp_mmhg"));
    };
    let mut patient = patient.clone();
    if !config.use_radial {
        patient.radial_waveform = None;
    }
    let request = Request {
        patient: patient.clone(),
        mode: config.mode,
        settings: settings_of(config),
        schedule: config.schedule,
    };
    let plan = |method| Plan {
        method,
        refine: Refine {
            points: config.refine_points,
            from_first: config.refine_from_first,
        },
        classical_iters: config.classical_iters,
        self_consistent: config.self_consistent,
    };
    let pinn = match config.methods {
        StudyMethods::Classical => None,
        StudyMethods::Both => {
            let outcome = invert_with(&request, &plan(Method::Pinn), &mut Memory(Unmonitored), evaluator)?;
            let answer = outcome.pinn().expect("the PINN's plan answers with a PINN");
            Some(Estimate {
                self_consistency: outcome.summary.self_consistency.clone(),
                ..Estimate::of_pinn(answer)
            })
        }
    };
    let in_subject = |e: TrainError| TrainError::Subject {
        subject: patient.id.clone(),
        reason: e.to_string(),
    };
    let outcome = invert(&request, &plan(Method::Classical), &mut Memory(Unmonitored)).map_err(in_subject)?;
    let consistency = outcome.summary.self_consistency.clone();
    let k = &outcome
        .classical()
        .expect("the classical plan answers classically")
        .result;
    Ok(SubjectResult {
        id: patient.id.clone(),
        age_years: patient.age_years,
        cuff_sbp_mmhg: patient.cuff_sbp_mmhg,
        cuff_dbp_mmhg: patient.cuff_dbp_mmhg,
        true_co_l_min,
        true_csbp_mmhg,
        pinn,
        classical: Estimate {
            self_consistency: consistency,
            ..Estimate::of_classical(k)
        },
        forward_solves: k.forward_solves,
        classical_converged: Some(k.converged),
        true_lambda_rt: known.lambda_rt,
        true_lambda_ct: known.lambda_ct,
        config: Some(*config),
        settings: Some(request.settings),
        version: Some(VERSION.into()),
        reused: false,
    })
}

/// The PINN settings of every subject of a study.
fn settings_of(config: &StudyConfig) -> Settings {
    Settings {
        interior_points: config.interior_points,
        prior: config.prior,
        init: config.init,
        precision: config.precision,
        backend: config.backend,
        ..Settings::default()
    }
}

/// The record path of a subject in `subjects_dir`.
fn record_path(subjects_dir: &Path, id: &str) -> PathBuf {
    subjects_dir.join(format!("{id}.json"))
}

/// The finished record of `patient` in `subjects_dir` (`ID.json`, marked reused), or none when
/// it has none (or an unreadable one, which is then redone). A record made with other settings
/// or another hemopinn version is an error: results of different settings are not mixed.
pub fn finished(
    patient: &Patient,
    config: &StudyConfig,
    subjects_dir: &Path,
) -> Result<Option<SubjectResult>, TrainError> {
    let path = record_path(subjects_dir, &patient.id);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let Ok(mut done) = serde_json::from_str::<SubjectResult>(&text) else {
        return Ok(None);
    };
    let other_version = done.version.as_deref().is_some_and(|v| v != VERSION);
    if done.config.as_ref() != Some(config) || done.settings != Some(settings_of(config)) || other_version {
        return Err(TrainError::Run {
            path,
            reason: "this subject's record was made with other study settings or another hemopinn version \
                     (or by an older version that did not record them); results of different settings are not mixed: \
                     write the study to another folder, or remove the old records"
                .into(),
        });
    }
    // Records from before the true multipliers were kept take them from the cohort.
    let known = patient.known.as_ref();
    done.true_lambda_rt = done.true_lambda_rt.or(known.and_then(|k| k.lambda_rt));
    done.true_lambda_ct = done.true_lambda_ct.or(known.and_then(|k| k.lambda_ct));
    done.reused = true;
    Ok(Some(done))
}

/// Writes a finished subject's record to `subjects_dir/ID.json` (atomically).
pub fn write_record(subjects_dir: &Path, record: &SubjectResult) -> Result<PathBuf, TrainError> {
    std::fs::create_dir_all(subjects_dir).map_err(|e| TrainError::io(subjects_dir, e))?;
    let path = record_path(subjects_dir, &record.id);
    write_json(&path, record)?;
    Ok(path)
}

/// Runs the study of `patients`, `jobs` subjects at a time, their PINN trainings' losses
/// evaluated as `evaluator` says (with a batcher: the trainings of the subjects in flight
/// evaluated as one batch), reading finished subjects from and writing new ones to
/// `subjects_dir/ID.json`; `on_subject` sees each subject as it finishes (a progress bar).
/// Results are in the patients' order.
pub fn run(
    patients: &[Patient],
    config: &StudyConfig,
    jobs: usize,
    evaluator: &Evaluator,
    subjects_dir: &Path,
    on_subject: &(dyn Fn(&SubjectResult) + Sync),
) -> Result<Vec<SubjectResult>, TrainError> {
    // Subjects run on `jobs` threads of their own; the work inside a subject (the loss halves,
    // the inverse-Hessian passes, the forward solves) goes to rayon's pool and so to whichever
    // cores the subjects leave free.
    let one = |p: &Patient| -> Result<SubjectResult, TrainError> {
        let r = match finished(p, config, subjects_dir)? {
            Some(done) => done,
            None => {
                let r = subject(p, config, evaluator)?;
                write_record(subjects_dir, &r)?;
                r
            }
        };
        on_subject(&r);
        Ok(r)
    };
    each(patients, jobs, one).into_iter().collect()
}

/// Inverts `patients` at once, one thread each, their PINN trainings' losses evaluated as one
/// batch, the work inside the subjects (the loss halves, the forward solves) on a pool of
/// `threads` threads (the Ray driver's task: records are the caller's to write). Each record
/// is the one [`subject`] makes alone, to the bit on the CPU backend (wall times aside);
/// results in the patients' order.
pub fn together(
    patients: &[Patient],
    config: &StudyConfig,
    threads: usize,
) -> Result<Vec<Result<SubjectResult, TrainError>>, TrainError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| TrainError::setting("threads", threads, format!("no thread pool of that size: {e}")))?;
    let evaluator = Evaluator::together();
    Ok(each(patients, patients.len(), |p| {
        pool.install(|| subject(p, config, &evaluator))
    }))
}

/// `one` of every patient, on `jobs` threads of their own taking the next patient as they
/// finish one; results in the patients' order.
fn each<T: Send>(patients: &[Patient], jobs: usize, one: impl Fn(&Patient) -> T + Sync) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<T>>> = patients.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, patients.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(p) = patients.get(i) else { break };
                    let r = one(p);
                    *slots[i].lock().expect("a subject thread does not panic") = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|s| {
            s.into_inner()
                .expect("a subject thread does not panic")
                .expect("every subject ran")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A study record written before the precision was recorded was made in f64 (the only
    /// precision studies ran in), so it is not mixed with a study at today's default, f32.
    #[test]
    fn a_config_recorded_without_its_precision_reads_f64() {
        let config = StudyConfig::default_for(Mode::Clinical);
        assert_eq!(config.precision, Precision::F32);
        assert_eq!(settings_of(&config).precision, Precision::F32);
        let mut json = serde_json::to_value(config).unwrap();
        json.as_object_mut().unwrap().remove("precision");
        let old: StudyConfig = serde_json::from_value(json).unwrap();
        assert_eq!(old.precision, Precision::F64);
        assert_ne!(old, config, "records of the two precisions are not mixed");
    }
}
