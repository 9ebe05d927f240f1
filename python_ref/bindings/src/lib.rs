//! Python bindings of hemopinn (pyo3, abi3 for CPython >= 3.10), module `hemopinn`:
//!
//! - `Model`: an exported `model.safetensors` evaluated by the candle runtime, fields as
//!   numpy arrays, waveforms at named sites and the clinical summary;
//! - `invert`: the Rust inverse of a patient given as a dict or a TOML file, by the PINN
//!   (Rprop + SSBroyden2) or the classical baseline (repeated forward solves), returning the
//!   run summary as a dict;
//! - `simulate`: the forward 1-D solver on a patient's tree, waveforms as numpy arrays;
//! - `cohort`: the virtual cohort's subjects as patient dicts (truth under "known");
//! - `parity_case`: the problem of a patient at its initial (or a perturbed) point with the
//!   Rust loss, terms and gradient, for the PyTorch reference (`hemopinn_ref`).
//!
//! - `study_*`: a validation study one subject at a time, for the cluster driver
//!   `hemopinn.study` (Ray).
//!
//! The package around it (`python/hemopinn/`) re-exports this module; type hints and
//! docstrings for Python are in `python/hemopinn/_native.pyi`.

mod forward;
mod study;

use std::path::PathBuf;

use hemopinn_models::patient::Patient;
use hemopinn_runtime::{Model as RuntimeModel, Precision as RuntimePrecision};
use hemopinn_train::TrainError;
use hemopinn_train::inversion::self_consistent::Settled;
use hemopinn_train::inversion::{Memory, Method, Plan, Refine, Request, invert as invert_request};
use hemopinn_train::network::Precision;
use hemopinn_train::problem::{Init, Mode, Settings};
use hemopinn_train::trainer::{DEFAULT_REDRAW_EVERY, Monitor, Record, Schedule};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A training error as a Python ValueError, with the fix in this module's terms where the
/// library names one ([`TrainError::PretrainedLayout`]).
fn train_error(e: TrainError) -> PyErr {
    match e {
        TrainError::PretrainedLayout { .. } => value_error(format!("{e}; start from a random draw with init='xavier'")),
        e => value_error(e),
    }
}

/// A JSON value as the equivalent Python object (via the json module).
fn to_python<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

/// A Python object (a dict of a JSON file's fields) as `T`, via the json module; `what` names
/// it in the error.
fn from_python<T: serde::de::DeserializeOwned>(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<T> {
    let text: String = py.import("json")?.call_method1("dumps", (obj,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| value_error(format!("{what}: {e}")))
}

/// A patient from None (the default patient), a path to a TOML file or a dict of its fields
/// (`schema_version` may be left out).
fn patient_from(py: Python<'_>, patient: Option<&Bound<'_, PyAny>>) -> PyResult<Patient> {
    let Some(obj) = patient else {
        return Ok(Patient::default_patient());
    };
    if let Ok(dict) = obj.cast::<PyDict>() {
        let text: String = py.import("json")?.call_method1("dumps", (dict,))?.extract()?;
        let mut value: serde_json::Value = serde_json::from_str(&text).map_err(value_error)?;
        if let Some(map) = value.as_object_mut() {
            map.entry("schema_version").or_insert(serde_json::json!(1));
        }
        let p: Patient = serde_json::from_value(value).map_err(|e| value_error(format!("patient: {e}")))?;
        p.validate().map_err(value_error)?;
        return Ok(p);
    }
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        let path: PathBuf = obj.extract()?;
        return Patient::load(&path).map_err(value_error);
    }
    Err(value_error(
        "patient: expected None (the default patient), a path to a TOML file or a dict",
    ))
}

fn parse_mode(mode: &str) -> PyResult<Mode> {
    mode.parse::<Mode>().map_err(value_error)
}

fn parse_precision(precision: &str) -> PyResult<Precision> {
    precision.parse::<Precision>().map_err(value_error)
}

/// An exported per-patient model evaluated by the candle runtime.
#[pyclass(frozen, module = "hemopinn")]
struct Model {
    inner: RuntimeModel,
}

#[pymethods]
impl Model {
    /// Loads `model.safetensors`; `precision` is "f64" (reference) or "f32".
    #[new]
    #[pyo3(signature = (path, precision = "f64"))]
    fn new(path: PathBuf, precision: &str) -> PyResult<Self> {
        let precision = match parse_precision(precision)? {
            Precision::F64 => RuntimePrecision::F64,
            Precision::F32 => RuntimePrecision::F32,
        };
        let inner = RuntimeModel::load(&path, precision).map_err(value_error)?;
        Ok(Self { inner })
    }

    /// u (m/s), P (Pa), A (m^2), Q (m^3/s) at vessel indices, positions x (m), times t (s).
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        vessel: PyReadonlyArray1<'py, i64>,
        x: PyReadonlyArray1<'py, f64>,
        t: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let vessel = vessel
            .as_slice()?
            .iter()
            .map(|&v| usize::try_from(v).map_err(|_| value_error(format!("vessel index {v}: must be >= 0"))))
            .collect::<PyResult<Vec<usize>>>()?;
        let (x, t) = (x.as_slice()?.to_vec(), t.as_slice()?.to_vec());
        let fields = py
            .detach(|| self.inner.evaluate(&vessel, &x, &t))
            .map_err(value_error)?;
        fields_dict(py, fields)
    }

    /// Fields over one cycle at a named site ("aortic_root", "cuff", "radial", ...), with the
    /// times under "t".
    #[pyo3(signature = (site, samples = 512))]
    fn waveform<'py>(&self, py: Python<'py>, site: &str, samples: usize) -> PyResult<Bound<'py, PyDict>> {
        let &(vessel, xi) = self.inner.sites().get(site).ok_or_else(|| {
            let known: Vec<&String> = self.inner.sites().keys().collect();
            value_error(format!("unknown site '{site}': the model has {known:?}"))
        })?;
        if samples < 2 {
            return Err(value_error(format!("samples = {samples}: must be at least 2")));
        }
        let fields = hemopinn_runtime::clinical::waveform(&self.inner, vessel, xi, samples).map_err(value_error)?;
        let d = fields_dict(py, fields)?;
        let times = hemopinn_runtime::clinical::cycle_times(&self.inner, samples);
        d.set_item("t", PyArray1::from_vec(py, times))?;
        Ok(d)
    }

    /// CO, SV, HR and central / cuff SBP, DBP, MAP, PP from the fields, with the model card
    /// (`card`: the run's estimates, 90% intervals and checks; None before schema 1.2).
    #[pyo3(signature = (samples = 512))]
    fn summary<'py>(&self, py: Python<'py>, samples: usize) -> PyResult<Bound<'py, PyAny>> {
        let s = hemopinn_runtime::clinical::summary(&self.inner, samples).map_err(value_error)?;
        to_python(py, &s)
    }

    /// Index of a vessel given by its name or tree id.
    fn vessel_index(&self, key: &str) -> PyResult<usize> {
        self.inner.vessel_index(key).map_err(value_error)
    }

    /// Named sites: name -> (vessel index, xi).
    #[getter]
    fn sites(&self) -> std::collections::BTreeMap<String, (usize, f64)> {
        self.inner.sites().clone()
    }

    /// Learned (lambda_u, lambda_RT, lambda_CT).
    #[getter]
    fn lambdas(&self) -> (f64, f64, f64) {
        let [u, rt, ct] = self.inner.lambdas();
        (u, rt, ct)
    }

    /// Cardiac period, s.
    #[getter]
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    /// Vessel names in network order.
    #[getter]
    fn vessel_names(&self) -> Vec<String> {
        self.inner.vessels().iter().map(|v| v.name.clone()).collect()
    }
}

fn fields_dict(py: Python<'_>, f: hemopinn_runtime::model::Fields) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("u", PyArray1::from_vec(py, f.u))?;
    d.set_item("P", PyArray1::from_vec(py, f.p))?;
    d.set_item("A", PyArray1::from_vec(py, f.a))?;
    d.set_item("Q", PyArray1::from_vec(py, f.q))?;
    Ok(d)
}

/// Stops the run when Python has a pending signal (Ctrl-C) and keeps the error to raise.
struct Interruptible {
    interrupted: Option<PyErr>,
}

impl Monitor for Interruptible {
    fn iteration(&mut self, _: &Record, _: &[f64]) -> bool {
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => true,
            Err(e) => {
                self.interrupted = Some(e);
                false
            }
        }
    }
}

/// Runs the inverse of a patient and returns its summary (the same as `summary.json` of
/// `hemopinn invert`: patient, tree, mode, scaling, clinical outputs, wall time, and under
/// "pinn" the loss terms, stop reason, iterations, settings and the fit check) as a dict.
/// Without `mode`: clinical, or validation for a patient whose `known` gives lambda_rt and
/// lambda_ct (as `hemopinn invert` chooses). `method` "pinn" (default) or "classical" (the
/// baseline by repeated forward solves of the same tree; the PINN's settings are then unused).
/// `precision` "f32" (default, as `hemopinn invert`) or "f64" (the reference) for the
/// network and the loss. `refine_points`: interior points per vessel of a second training when
/// the first network fails its checks (0: never); `tree_at_prior`: the classical method keeps
/// the tree fitted at the prior instead of refitting it at each answer. The same pipeline as
/// `hemopinn invert` with the same options gives the same summary.
#[pyfunction]
#[pyo3(signature = (patient = None, mode = None, iters = 4000, rprop = None, seed = 1, interior_points = 256, precision = "f32", init = "pretrained", all_iters = false, method = "pinn", refine_points = Refine::DEFAULT.points, tree_at_prior = false))]
#[allow(clippy::too_many_arguments)]
fn invert<'py>(
    py: Python<'py>,
    patient: Option<&Bound<'py, PyAny>>,
    mode: Option<&str>,
    iters: usize,
    rprop: Option<usize>,
    seed: u64,
    interior_points: usize,
    precision: &str,
    init: &str,
    all_iters: bool,
    method: &str,
    refine_points: usize,
    tree_at_prior: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let init: Init = init.parse().map_err(value_error)?;
    let method: Method = method.parse().map_err(value_error)?;
    let patient = patient_from(py, patient)?;
    // Without a mode: clinical for a real patient, validation when the Windkessels are known.
    let mode = mode.map_or(Ok(Mode::default_for(&patient)), parse_mode)?;
    let request = Request {
        patient,
        mode,
        settings: Settings {
            seed,
            interior_points,
            precision: parse_precision(precision)?,
            init,
            ..Settings::default()
        },
        schedule: Schedule::asked(init, rprop, Some(iters), DEFAULT_REDRAW_EVERY, all_iters),
    };
    let plan = match method {
        Method::Pinn => Plan {
            refine: Refine {
                points: refine_points,
                ..Refine::DEFAULT
            },
            ..Plan::pinn(mode)
        },
        Method::Classical => Plan {
            self_consistent: (!tree_at_prior).then(Settled::default),
            ..Plan::classical(mode)
        },
    };
    let mut sink = Memory(Interruptible { interrupted: None });
    // Without the GIL while it runs; the monitor takes it to check for Ctrl-C.
    let outcome = py.detach(|| invert_request(&request, &plan, &mut sink));
    if let Some(e) = sink.0.interrupted {
        return Err(if e.is_instance_of::<PyKeyboardInterrupt>(py) {
            e
        } else {
            PyKeyboardInterrupt::new_err(e.to_string())
        });
    }
    let outcome = outcome.map_err(train_error)?;
    to_python(py, &serde_json::to_value(&outcome.summary).map_err(value_error)?)
}

/// Writes the parity case of a patient (problem, parameters, and the Rust fields, loss terms,
/// loss and gradient) to `path` for the PyTorch reference.
#[pyfunction]
#[pyo3(signature = (path, patient = None, mode = "validation", seed = 1, precision = "f64", perturb = 0.0))]
fn parity_case(
    py: Python<'_>,
    path: PathBuf,
    patient: Option<&Bound<'_, PyAny>>,
    mode: &str,
    seed: u64,
    precision: &str,
    perturb: f64,
) -> PyResult<()> {
    let patient = patient_from(py, patient)?;
    let settings = Settings {
        seed,
        precision: parse_precision(precision)?,
        ..Settings::default()
    };
    let (_, bytes) = hemopinn_train::problem::parity::case_for(&patient, parse_mode(mode)?, settings, perturb)
        .map_err(value_error)?;
    hemopinn_export::write_atomic(&path, &bytes).map_err(value_error)
}

/// The native module of the `hemopinn` package (`hemopinn._native`; the package re-exports
/// it).
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(invert, m)?)?;
    m.add_function(wrap_pyfunction!(parity_case, m)?)?;
    m.add_function(wrap_pyfunction!(forward::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(forward::cohort, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_config, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_patients, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_finished, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_subject, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_together, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_write_record, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_report, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
