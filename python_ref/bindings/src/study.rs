//! Validation studies from Python, one subject at a time (the pieces of `hemopinn validate`
//! that a cluster driver such as `hemopinn.study` on Ray needs): the study's settings, the
//! cohort's patients, a finished record, one subject's inversion, writing a record, and the
//! report. Records and settings cross as dicts with the fields of the JSON files.

use std::path::PathBuf;

use hemopinn_models::patient::Patient;
use hemopinn_train::posterior::{Prior, PriorField};
use hemopinn_train::problem::Init;
use hemopinn_train::problem::Mode;
use hemopinn_train::study::report::Report;
use hemopinn_train::study::{self, StudyConfig, StudyMethods, SubjectResult};
use hemopinn_train::trainer::{Evaluator, Schedule};
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::{from_python, patient_from, to_python, value_error};

/// A serialisable value as a Python object.
fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, &serde_json::to_value(v).map_err(value_error)?)
}

/// The settings of a study, as `hemopinn validate` makes them from the same options (its
/// defaults where an argument is None; `radial = true` is `--radial` (the cuff alone by default), `radial_sd` is
/// `--radial-sd`, `model_pulse_sd` is `--model-pulse-sd` (the model-form term's SD; 0: none),
/// `model_amplification_sd` is `--model-amplification-sd` (the central pulse's; 0: none),
/// `tree_at_prior = true` is `--tree-at-prior`). Returns the settings as a dict, the form the other
/// study functions take and every record keeps under "config".
#[pyfunction]
#[pyo3(signature = (mode = "validation", iters = 4000, rprop = None, methods = "both", init = "pretrained", all_iters = false, interior_points = None, refine_points = 1024, classical_iters = None, radial = false, radial_sd = None, model_pulse_sd = None, model_amplification_sd = None, tree_at_prior = false))]
#[allow(clippy::too_many_arguments)]
pub fn study_config<'py>(
    py: Python<'py>,
    mode: &str,
    iters: usize,
    rprop: Option<usize>,
    methods: &str,
    init: &str,
    all_iters: bool,
    interior_points: Option<usize>,
    refine_points: usize,
    classical_iters: Option<usize>,
    radial: bool,
    radial_sd: Option<f64>,
    model_pulse_sd: Option<f64>,
    model_amplification_sd: Option<f64>,
    tree_at_prior: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mode: Mode = mode.parse().map_err(value_error)?;
    if mode == Mode::Forward {
        return Err(value_error(
            "mode 'forward': a study inverts; use 'validation' or 'clinical'",
        ));
    }
    let init: Init = init.parse().map_err(value_error)?;
    let methods: StudyMethods = methods.parse().map_err(value_error)?;
    let check = |name: &str, v: usize, lo: usize| {
        if v < lo {
            Err(value_error(format!("{name} = {v}: must be at least {lo}")))
        } else {
            Ok(v)
        }
    };
    let defaults = StudyConfig::default_for(mode);
    let prior = Prior {
        radial_sd_mmhg: radial_sd.unwrap_or(defaults.prior.radial_sd_mmhg),
        pulse_log_sd: model_pulse_sd.unwrap_or(defaults.prior.pulse_log_sd),
        amplification_log_sd: model_amplification_sd.unwrap_or(defaults.prior.amplification_log_sd),
        ..defaults.prior
    };
    if let Some((field, v, rule)) = prior.first_invalid() {
        // Only the three SDs this function takes can be out of range; the rest are defaults.
        let keyword = match field {
            PriorField::RadialSd => "radial_sd",
            PriorField::PulseLogSd => "model_pulse_sd",
            PriorField::AmplificationLogSd => "model_amplification_sd",
            other => other.name(),
        };
        return Err(value_error(format!("{keyword} = {v}: {rule}")));
    }
    let config = StudyConfig {
        methods,
        schedule: Schedule::asked(
            init,
            rprop,
            Some(check("iters", iters, 1)?),
            defaults.schedule.redraw_every,
            all_iters,
        ),
        interior_points: check(
            "interior_points",
            interior_points.unwrap_or(defaults.interior_points),
            8,
        )?,
        refine_points,
        classical_iters: check(
            "classical_iters",
            classical_iters.unwrap_or(defaults.classical_iters),
            1,
        )?,
        init,
        prior,
        use_radial: radial,
        self_consistent: if tree_at_prior { None } else { defaults.self_consistent },
        ..defaults
    };
    to_py(py, &config)
}

/// The patients of a cohort folder (`patients/*.toml`, sorted by file name) as patient dicts.
#[pyfunction]
pub fn study_patients<'py>(py: Python<'py>, cohort: PathBuf) -> PyResult<Bound<'py, PyList>> {
    let patients = study::load_cohort(&cohort).map_err(value_error)?;
    let list = PyList::empty(py);
    for p in &patients {
        list.append(to_py(py, p)?)?;
    }
    Ok(list)
}

/// The finished record of `patient` in `subjects_dir` (None when it has none); ValueError when
/// the record was made with other settings or another hemopinn version.
#[pyfunction]
pub fn study_finished<'py>(
    py: Python<'py>,
    patient: &Bound<'py, PyAny>,
    config: &Bound<'py, PyAny>,
    subjects_dir: PathBuf,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let patient = patient_from(py, Some(patient))?;
    let config: StudyConfig = from_python(py, config, "study config")?;
    match study::finished(&patient, &config, &subjects_dir).map_err(value_error)? {
        Some(r) => Ok(Some(to_py(py, &r)?)),
        None => Ok(None),
    }
}

/// Inverts one subject with the study's methods on `threads` threads of its own (1: the
/// cluster's one core per task) and returns its record, the same as `hemopinn validate`'s
/// `subjects/ID.json` for the same settings (wall times aside). Holds no GIL while it runs; it
/// does not watch for Ctrl-C (a cluster stops a task by ending its worker).
#[pyfunction]
#[pyo3(signature = (patient, config, threads = 1))]
pub fn study_subject<'py>(
    py: Python<'py>,
    patient: &Bound<'py, PyAny>,
    config: &Bound<'py, PyAny>,
    threads: usize,
) -> PyResult<Bound<'py, PyAny>> {
    if threads == 0 {
        return Err(value_error("threads = 0: a subject needs at least one thread"));
    }
    let patient = patient_from(py, Some(patient))?;
    let config: StudyConfig = from_python(py, config, "study config")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(value_error)?;
    let record = py
        .detach(|| pool.install(|| study::subject(&patient, &config, &Evaluator::Alone)))
        .map_err(value_error)?;
    to_py(py, &record)
}

/// Inverts `patients` at once with the study's methods, one thread each, their PINN
/// trainings' losses evaluated as one batch (`hemopinn validate --batch`), on `threads`
/// threads of compute (a Ray task's cores), and returns their records in order: each the same
/// as `study_subject`'s for its patient (wall times aside), or for a subject that failed
/// `{"id": ID, "error": MESSAGE}`.
#[pyfunction]
#[pyo3(signature = (patients, config, threads = 1))]
pub fn study_together<'py>(
    py: Python<'py>,
    patients: &Bound<'py, PyList>,
    config: &Bound<'py, PyAny>,
    threads: usize,
) -> PyResult<Bound<'py, PyList>> {
    if threads == 0 {
        return Err(value_error("threads = 0: a batch needs at least one thread"));
    }
    let patients: Vec<Patient> = patients
        .iter()
        .map(|p| patient_from(py, Some(&p)))
        .collect::<PyResult<_>>()?;
    if patients.is_empty() {
        return Err(value_error("patients is empty: a batch needs at least one patient"));
    }
    let config: StudyConfig = from_python(py, config, "study config")?;
    let records = py
        .detach(|| study::together(&patients, &config, threads))
        .map_err(value_error)?;
    let out = PyList::empty(py);
    for (p, r) in patients.iter().zip(&records) {
        match r {
            Ok(record) => out.append(to_py(py, record)?)?,
            Err(e) => out.append(to_py(py, &serde_json::json!({"id": p.id, "error": e.to_string()}))?)?,
        }
    }
    Ok(out)
}

/// Writes a record (a dict as `study_subject` returns it) to `subjects_dir/ID.json`
/// atomically and returns the path.
#[pyfunction]
pub fn study_write_record(py: Python<'_>, subjects_dir: PathBuf, record: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    let record: SubjectResult = from_python(py, record, "study record")?;
    study::write_record(&subjects_dir, &record).map_err(value_error)
}

/// Writes the study's report into `out` (`validation.json`, `VALIDATION.md`,
/// `correlation.png`, `bland_altman.png`, as `hemopinn validate` does) from its records in
/// the cohort's order; `reused` names the subjects read from an earlier invocation's records,
/// `workers` the subjects run at once and `wall_s` this invocation's wall time. Returns the
/// report (validation.json) as a dict.
#[pyfunction]
#[pyo3(signature = (records, config, out, workers, wall_s, reused = Vec::new()))]
pub fn study_report<'py>(
    py: Python<'py>,
    records: Vec<Bound<'py, PyAny>>,
    config: &Bound<'py, PyAny>,
    out: PathBuf,
    workers: usize,
    wall_s: f64,
    reused: Vec<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let config: StudyConfig = from_python(py, config, "study config")?;
    if records.is_empty() {
        return Err(value_error("records: a report needs at least one subject"));
    }
    let mut results = Vec::with_capacity(records.len());
    for r in &records {
        let mut r: SubjectResult = from_python(py, r, "study record")?;
        if r.config.as_ref() != Some(&config) {
            return Err(value_error(format!(
                "record {}: made with other study settings than `config`; results of different settings are not mixed",
                r.id
            )));
        }
        r.reused = reused.contains(&r.id);
        results.push(r);
    }
    let report = Report::new(results, &config, workers, wall_s);
    report.write(&out).map_err(value_error)?;
    hemopinn_report::study_figures(&report.per_subject, &out).map_err(value_error)?;
    hemopinn_report::write_study_page(&report, &out).map_err(value_error)?;
    to_py(py, &report)
}
