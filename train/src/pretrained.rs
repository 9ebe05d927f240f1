//! The warm start (`docs/pinn.md` "Warm start"): a network trained once on a reference patient,
//! shipped in the repository (`train/pretrained/reymond8.json`, made by `hemopinn pretrain`),
//! from which a new patient's training starts instead of a Xavier draw.
//!
//! The network's inputs (xi = x / L, the cycle's phase, the vessel's embedding) and outputs
//! (velocity over each vessel's prior scale, pressure over the cuff's PP / 2 about its MAP) are
//! normalised per patient, so a field learned for one patient is close, in these units, to
//! another's; the multipliers start at the prior as they do from Xavier.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::problem::{FORMULATION, Init, Mode, Problem, Settings};
use crate::trainer::Schedule;

/// Version of the pre-trained file's layout.
pub const PRETRAINED_VERSION: u32 = 1;

/// Where the shipped pre-trained network lies in the repository.
pub const PRETRAINED_PATH: &str = "train/pretrained/reymond8.json";

/// The shipped network, embedded at build time.
const EMBEDDED: &str = include_str!("../pretrained/reymond8.json");

/// How the pre-trained network was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The command that regenerates the file.
    pub command: String,
    /// The reference patient's id.
    pub patient: String,
    /// The mode it was trained in.
    pub mode: Mode,
    /// Its collocation design and weights.
    pub settings: Settings,
    /// Its schedule.
    pub schedule: Schedule,
    /// Its loss at the parameters kept.
    pub loss: f64,
    /// Whether its answer passed every check (fit and physics).
    pub trusted: bool,
    /// hemopinn version that made it.
    pub version: String,
}

/// A pre-trained network: the network's and the outlet flows' parameters (the multipliers are
/// not kept: every run starts them at the prior).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pretrained {
    /// Layout version ([`PRETRAINED_VERSION`]).
    pub schema_version: u32,
    /// The loss formulation it was trained with ([`FORMULATION`]).
    pub formulation: u32,
    /// Id of the tree it was trained on.
    pub tree: String,
    /// Harmonics of the split outlets' Fourier flows.
    pub outlet_harmonics: usize,
    /// The network's parameters.
    pub network: Vec<f64>,
    /// The outlet flow coefficients.
    pub outlets: Vec<f64>,
    /// How it was made.
    pub provenance: Provenance,
}

impl Pretrained {
    /// The parameters of a network trained on `problem`, with how they were made.
    pub fn of(problem: &Problem, x: &[f64], provenance: Provenance) -> Result<Self, TrainError> {
        if x.len() != problem.parameters() {
            return Err(TrainError::Parameters {
                item: "the pre-trained network".into(),
                expected: problem.parameters(),
                found: x.len(),
            });
        }
        let physics = problem.physics_range();
        Ok(Self {
            schema_version: PRETRAINED_VERSION,
            formulation: problem.settings.formulation,
            tree: template_id(&problem.tree.id).into(),
            outlet_harmonics: problem.settings.outlet_harmonics,
            network: x[..physics.start].to_vec(),
            outlets: x[physics.end..].to_vec(),
            provenance,
        })
    }

    /// The network shipped with this build (`train/pretrained/reymond8.json`).
    pub fn embedded() -> Result<Self, TrainError> {
        Self::parse(EMBEDDED, Path::new(PRETRAINED_PATH))
    }

    /// Reads a pre-trained file.
    pub fn load(path: &Path) -> Result<Self, TrainError> {
        let text = std::fs::read_to_string(path).map_err(|source| TrainError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    fn parse(text: &str, path: &Path) -> Result<Self, TrainError> {
        let p: Self = serde_json::from_str(text).map_err(|e| TrainError::Format {
            path: PathBuf::from(path),
            what: "pre-trained network",
            message: e.to_string(),
        })?;
        if p.schema_version != PRETRAINED_VERSION {
            return Err(TrainError::Version {
                path: PathBuf::from(path),
                what: "pre-trained network",
                found: p.schema_version,
                expected: PRETRAINED_VERSION,
            });
        }
        Ok(p)
    }

    /// The starting point of `problem` from this network: its network and outlet flows, the
    /// multipliers at the prior. Refused, naming what differs, when the problem's layout differs
    /// (another tree, formulation or outlet harmonics).
    pub fn initial_for(&self, problem: &Problem) -> Result<Vec<f64>, TrainError> {
        let refuse = |what: &'static str, found: String, wanted: String| {
            Err(TrainError::PretrainedLayout {
                file: PRETRAINED_PATH,
                what,
                found,
                wanted,
            })
        };
        if self.formulation != FORMULATION {
            return refuse("formulation", self.formulation.to_string(), FORMULATION.to_string());
        }
        let tree = template_id(&problem.tree.id);
        if template_id(&self.tree) != tree {
            return refuse("tree", self.tree.clone(), tree.into());
        }
        if self.outlet_harmonics != problem.settings.outlet_harmonics {
            return refuse(
                "outlet harmonics",
                self.outlet_harmonics.to_string(),
                problem.settings.outlet_harmonics.to_string(),
            );
        }
        let physics = problem.physics_range();
        let outlets = problem.parameters() - physics.end;
        if self.network.len() != physics.start || self.outlets.len() != outlets {
            return refuse(
                "parameters",
                format!("{} + {}", self.network.len(), self.outlets.len()),
                format!("{} + {outlets}", physics.start),
            );
        }
        // The multipliers' thetas of a fresh start (the prior), the rest from this network.
        let mut x = problem.initial();
        x[..physics.start].copy_from_slice(&self.network);
        x[physics.end..].copy_from_slice(&self.outlets);
        Ok(x)
    }
}

/// The command that regenerates the shipped file (from the repository's root): the reference
/// network is trained at the reference precision, f64.
pub const PRETRAIN_COMMAND: &str = "hemopinn invert --mode validation --init xavier --precision f64 --out runs/pretrain && hemopinn pretrain --from-run runs/pretrain";

/// The template tree of a patient-scaled tree's id (`reymond8@default` -> `reymond8`): the
/// layout of the parameters depends on the template, not on the patient.
fn template_id(id: &str) -> &str {
    id.split('@').next().unwrap_or(id)
}

/// The starting point of a fresh run of `problem` (its settings' [`Init`]).
pub fn initial_point(problem: &Problem) -> Result<Vec<f64>, TrainError> {
    match problem.settings.init {
        Init::Xavier => Ok(problem.initial()),
        Init::Pretrained => Pretrained::embedded()?.initial_for(problem),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Settings;
    use hemopinn_models::patient::Patient;

    fn problem(patient: &Patient, mode: Mode, settings: Settings) -> Problem {
        Problem::for_patient(patient, mode, settings).unwrap().0
    }

    fn provenance() -> Provenance {
        Provenance {
            command: "test".into(),
            patient: "default".into(),
            mode: Mode::Validation,
            settings: Settings::default(),
            schedule: Schedule::default(),
            loss: 0.0,
            trusted: true,
            version: "0".into(),
        }
    }

    #[test]
    fn a_network_moves_between_modes_with_the_multipliers_at_the_prior() {
        let settings = Settings {
            interior_points: 16,
            boundary_times: 8,
            cuff_times: 8,
            ..Settings::default()
        };
        let patient = Patient::default_patient();
        let validation = problem(&patient, Mode::Validation, settings);
        let mut x = validation.initial();
        for (i, v) in x.iter_mut().enumerate() {
            *v += 1e-3 * (i % 7) as f64;
        }
        let p = Pretrained::of(&validation, &x, provenance()).unwrap();
        let clinical = problem(&patient, Mode::Clinical, settings);
        let y = p.initial_for(&clinical).unwrap();
        let (rv, rc) = (validation.physics_range(), clinical.physics_range());
        assert_eq!(y.len(), clinical.parameters());
        assert_eq!(y[..rc.start], x[..rv.start]);
        assert_eq!(y[rc.end..], x[rv.end..]);
        assert_eq!(clinical.lambdas(&y), clinical.lambdas(&clinical.initial()));
        // Another layout is refused by name, with the fix.
        let other = problem(
            &patient,
            Mode::Clinical,
            Settings {
                outlet_harmonics: 4,
                ..settings
            },
        );
        let e = p.initial_for(&other).unwrap_err().to_string();
        assert!(e.contains("outlet harmonics 16") && e.contains("needs 4"), "{e}");
        let old = Pretrained {
            formulation: FORMULATION + 1,
            ..p.clone()
        };
        let e = old.initial_for(&clinical).unwrap_err();
        assert!(
            matches!(
                &e,
                TrainError::PretrainedLayout {
                    what: "formulation",
                    ..
                }
            ),
            "{e}"
        );
        let e = Pretrained::parse("{\"schema_version\": 1}", Path::new("x.json")).unwrap_err();
        assert!(
            e.to_string().contains("x.json is not a hemopinn pre-trained network"),
            "{e}"
        );
    }

    #[test]
    fn the_shipped_network_starts_every_patient_far_below_a_random_draw() {
        let shipped = Pretrained::embedded().unwrap();
        assert!(shipped.provenance.trusted && shipped.provenance.mode == Mode::Validation);
        // The reference patient and three others of different age, heart rate and stiffness:
        // the shipped field's loss at the prior multipliers is a small fraction of Xavier's.
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/patients");
        for name in ["default", "elderly_hypertensive", "young_low_hr", "high_hr"] {
            let patient = Patient::load(Path::new(&format!("{dir}/{name}.toml"))).unwrap();
            for mode in [Mode::Validation, Mode::Clinical] {
                let p = problem(&patient, mode, Settings::default());
                let warm = p.evaluate(&shipped.initial_for(&p).unwrap()).loss;
                let cold = p.evaluate(&p.initial()).loss;
                assert!(warm < 0.05 * cold, "{name} {mode:?}: {warm:e} vs {cold:e}");
            }
        }
    }
}
