"""hemopinn._native: evaluate exported per-patient hemodynamic models and run the inverse PINN.

Native module built from Rust (pyo3, abi3). Fields are SI: u (m/s), P (Pa), A (m^2),
Q (m^3/s); clinical figures in mmHg, ml, L/min.
"""

from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

PatientLike = dict[str, Any] | str | PathLike[str] | None
"""None (the embedded default patient), a path to a patient TOML file, or a dict with the
file's fields: id, age_years, sex ("male"/"female"), height_m, heart_rate_bpm, cfpwv_m_s,
cuff_sbp_mmhg, cuff_dbp_mmhg, and optionally known = {...}."""

class Model:
    """An exported ``model.safetensors`` evaluated by the candle runtime."""

    def __init__(self, path: str | PathLike[str], precision: str = "f64") -> None:
        """Loads and checks the file; ``precision`` is "f64" (reference) or "f32".

        Raises ValueError naming the problem for a missing, truncated or foreign file."""
    def evaluate(
        self,
        vessel: npt.NDArray[np.int64],
        x: npt.NDArray[np.float64],
        t: npt.NDArray[np.float64],
    ) -> dict[str, npt.NDArray[np.float64]]:
        """u, P, A, Q at 0-based vessel indices, positions x in [0, L] (m) and times t (s).

        Raises ValueError for a vessel out of range or x outside its vessel."""
    def waveform(self, site: str, samples: int = 512) -> dict[str, npt.NDArray[np.float64]]:
        """u, P, A, Q and t over one cycle at a named site (e.g. "aortic_root", "cuff")."""
    def summary(self, samples: int = 512) -> dict[str, Any]:
        """co_root_flow_l_min, sv_root_flow_ml (the integral of the aortic-root flow; summary.json's
        co_l_min is lambda_u x the prior SV), hr_bpm, and central / cuff {sbp,dbp,map,pp}_mmhg
        from the fields, and card: the training run's model card (estimates with their 90%
        intervals, the cuff fit, every check and the verdict; export/SCHEMA.md), None for a model
        exported before schema 1.2. At least 100 samples (ValueError otherwise)."""
    def vessel_index(self, key: str) -> int:
        """Network index of a vessel given by its name or tree id."""
    @property
    def sites(self) -> dict[str, tuple[int, float]]:
        """Named sites: name -> (vessel index, xi = x / L)."""
    @property
    def lambdas(self) -> tuple[float, float, float]:
        """Learned (lambda_u, lambda_RT, lambda_CT)."""
    @property
    def period_s(self) -> float:
        """Cardiac period, s."""
    @property
    def vessel_names(self) -> list[str]:
        """Vessel names in network order."""

def invert(
    patient: PatientLike = None,
    mode: str | None = None,
    iters: int = 4000,
    rprop: int | None = None,
    seed: int = 1,
    interior_points: int = 256,
    precision: str = "f32",
    init: str = "pretrained",
    all_iters: bool = False,
    method: str = "pinn",
    refine_points: int = 1024,
    tree_at_prior: bool = False,
) -> dict[str, Any]:
    """Inverse PINN of a patient on the patient-scaled reymond8 tree (from the shipped
    pre-trained network, ``init="pretrained"``, or a Xavier draw, ``init="xavier"``, with an
    Rprop warm-up of ``rprop`` iterations: 0 and 100 by default; then SSBroyden2 until the
    answer settles, or all ``iters`` with ``all_iters=True``). ``precision``: "f32" (default)
    or "f64" (the reference) for the network and the loss; the optimiser is f64 either way. ``mode``: "validation"
    (Windkessels fixed, CO learned), "clinical" (CO, lambda_RT, lambda_CT learned; the default
    unless the patient's ``known`` gives lambda_rt and lambda_ct) or "forward". Returns the summary, as in ``summary.json`` of ``hemopinn invert``:
    patient, tree, mode, method, scaling, clinical (co_l_min, sv_ml, central and cuff pressures,
    lambdas, totals), wall_time_s, and pinn (loss: the seven terms by name and the total,
    stop_reason, iterations, evaluations, settings, schedule, parameters, fit_check, physics_check (mass conservation, forward re-solve), trusted). Ctrl-C
    stops the run and raises KeyboardInterrupt. ``method="classical"``: the classical baseline
    instead (the same estimate by repeated forward solves of the same tree; the summary's
    "classical" holds its solves and convergence, the PINN's settings are unused; it refits the
    tree at each answer until it settles, under "self_consistency", unless ``tree_at_prior``).
    A PINN whose first network fails its checks is trained again with ``refine_points``
    interior points per vessel from the first network (0: never; the first one's checks are
    under "pinn"/"rejected"). The same pipeline as ``hemopinn invert``: the same options give
    the same summary."""

def simulate(patient: PatientLike = None, tree: str = "reymond8") -> dict[str, Any]:
    """Forward 1-D solve of the patient's tree over its periodic cycle: ``tree`` "reymond8"
    (the PINN's domain) or "reymond96" (the full tree), scaled to the patient with the
    multipliers and stroke volume its ``known`` gives (the population prior otherwise).
    Returns "tree", "t" (s, the last cycle's sample times), "probes" (a list of dicts: vessel,
    label ("inlet", "mid", "outlet" or a site name), xi, P_mmhg, Q_ml_s, A_m2 as arrays over
    "t") and "metrics" (co_l_min, sv_ml, hr_bpm, central and cuff pressures,
    pp_amplification)."""

def cohort(n: int, seed: int = 1, cuff_error_sd: float = 5.0) -> list[dict[str, Any]]:
    """The virtual cohort of ``hemopinn cohort generate --n N --seed S``: each subject drawn,
    forward-solved on its patient-scaled reymond96 (a few seconds each), its cuff reading with
    an optional seeded N(0, sd^2) device error (mmHg, at most 16). Returns patient dicts (the
    truth under "known") that ``invert`` takes; subjects whose reading is not a valid patient
    are left out, as the CLI leaves them out."""

def parity_case(
    path: str | PathLike[str],
    patient: PatientLike = None,
    mode: str = "validation",
    seed: int = 1,
    precision: str = "f64",
    perturb: float = 0.0,
) -> None:
    """Writes the patient's problem at its initial point (each parameter moved by ``perturb``
    times a seeded uniform draw in [-1, 1)) with the Rust fields, loss terms, loss and
    gradient, as a safetensors file that ``hemopinn_ref.case.load`` reads."""

def study_config(
    mode: str = "validation",
    iters: int = 4000,
    rprop: int | None = None,
    methods: str = "both",
    init: str = "pretrained",
    all_iters: bool = False,
    interior_points: int | None = None,
    refine_points: int = 1024,
    classical_iters: int | None = None,
    radial: bool = False,
    radial_sd: float | None = None,
    model_pulse_sd: float | None = None,
    model_amplification_sd: float | None = None,
    tree_at_prior: bool = False,
) -> dict[str, Any]:
    """The settings of a validation study, as ``hemopinn validate`` makes them from the same
    options (its defaults where an argument is None; the default prior). ``methods`` "both"
    (PINN and classical) or "classical"; ``refine_points`` 0 never retrains an untrusted
    PINN. In clinical mode the patients' radial waveforms are data unless ``radial`` is False
    (``--no-radial``); ``radial_sd`` is the beat's SD in mmHg (``--radial-sd``, default 2).
    ``model_pulse_sd`` and ``model_amplification_sd`` are the model-form terms' SDs
    (``--model-pulse-sd``, ``--model-amplification-sd``; 0 removes a term).
    Each answer's tree is refitted at the answer until it settles unless ``tree_at_prior``
    (``--tree-at-prior``). Returned as the dict every record keeps under "config"."""

def study_patients(cohort: str | PathLike[str]) -> list[dict[str, Any]]:
    """The patients of a cohort folder (``patients/*.toml``, sorted by file name) as patient
    dicts. ValueError for a missing folder or two files of one id."""

def study_finished(
    patient: PatientLike, config: dict[str, Any], subjects_dir: str | PathLike[str]
) -> dict[str, Any] | None:
    """The finished record ``subjects_dir/ID.json`` of the patient, or None. ValueError when it
    was made with other settings or another hemopinn version (results are not mixed)."""

def study_subject(patient: PatientLike, config: dict[str, Any], threads: int = 1) -> dict[str, Any]:
    """Inverts one subject with the study's methods on ``threads`` threads of its own and
    returns its record (``hemopinn validate``'s ``subjects/ID.json`` for the same settings,
    wall times aside). Releases the GIL; does not watch for Ctrl-C."""

def study_together(patients: list[PatientLike], config: dict[str, Any], threads: int = 1) -> list[dict[str, Any]]:
    """Inverts the patients at once, one thread each, their PINN trainings' losses evaluated as
    one batch, on ``threads`` threads of compute; returns their records in order (each the
    same as ``study_subject``'s, wall times aside), ``{"id": ID, "error": MESSAGE}`` for a
    subject that failed. Releases the GIL; does not watch for Ctrl-C."""

def study_write_record(subjects_dir: str | PathLike[str], record: dict[str, Any]) -> str:
    """Writes a record to ``subjects_dir/ID.json`` atomically; returns the path."""

def study_report(
    records: list[dict[str, Any]],
    config: dict[str, Any],
    out: str | PathLike[str],
    workers: int,
    wall_s: float,
    reused: list[str] = ...,
) -> dict[str, Any]:
    """Writes validation.json, VALIDATION.md, correlation.png and bland_altman.png into
    ``out`` from the records (in the cohort's order; ``reused``: ids read from an earlier
    invocation), as ``hemopinn validate`` does; returns the report."""
