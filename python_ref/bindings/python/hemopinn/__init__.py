"""hemopinn: evaluate exported per-patient hemodynamic models and run the inverse PINN.

The functions and the ``Model`` class come from the Rust extension ``hemopinn._native``
(pyo3, abi3; type hints and docstrings in ``_native.pyi``). Fields are SI: u (m/s), P (Pa),
A (m^2), Q (m^3/s); clinical figures in mmHg, ml, L/min. ``hemopinn.study`` runs validation
studies on a Ray cluster (``pip install 'hemopinn[ray]'``).
"""

from ._native import (
    Model,
    __version__,
    cohort,
    invert,
    parity_case,
    simulate,
    study_config,
    study_finished,
    study_patients,
    study_report,
    study_subject,
    study_together,
    study_write_record,
)

__all__ = [
    "Model",
    "__version__",
    "cohort",
    "invert",
    "parity_case",
    "simulate",
    "study_config",
    "study_finished",
    "study_patients",
    "study_report",
    "study_subject",
    "study_together",
    "study_write_record",
]
