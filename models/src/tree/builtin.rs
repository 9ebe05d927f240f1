//! Trees shipped inside the binary, so that the product runs without any data folder.
//! Sources and conversion: `models/trees/README.md`.

use super::{Tree, parse_spec};
use crate::TreeError;
use crate::inflow::Inflow;

/// The full reference network (Reymond 2009, 96 vessels): the truth of the virtual cohort.
pub const REFERENCE_FULL: &str = "reymond96";

/// The paper's 8-artery truncation of [`REFERENCE_FULL`] with lumped outlets: the tree both
/// inverse methods fit.
pub const REFERENCE_TRUNCATED: &str = "reymond8";

struct Builtin {
    id: &'static str,
    toml: &'static str,
    inflow_file: &'static str,
    inflow_csv: &'static str,
}

macro_rules! builtin {
    ($id:literal, $inflow:literal) => {
        Builtin {
            id: $id,
            toml: include_str!(concat!("../../trees/", $id, ".toml")),
            inflow_file: concat!("inflow/", $inflow, ".csv"),
            inflow_csv: include_str!(concat!("../../trees/inflow/", $inflow, ".csv")),
        }
    };
}

const BUILTINS: &[Builtin] = &[
    builtin!("reymond96", "reymond2009"),
    builtin!("reymond8", "reymond2009"),
    builtin!("boileau_cca", "boileau_cca"),
    builtin!("boileau_uta", "boileau_uta"),
    builtin!("boileau_ibif", "boileau_ibif"),
    builtin!("adan56", "adan56"),
];

/// Ids of the built-in trees.
pub fn builtin_ids() -> Vec<&'static str> {
    BUILTINS.iter().map(|b| b.id).collect()
}

/// A built-in tree by id, or None if there is no such built-in.
pub fn builtin(id: &str) -> Option<Result<Tree, TreeError>> {
    let b = BUILTINS.iter().find(|b| b.id == id)?;
    Some((|| {
        let spec = parse_spec(b.id, b.toml)?;
        if spec.inflow.file != b.inflow_file {
            return Err(TreeError::Parse {
                origin: b.id.into(),
                message: format!(
                    "built-in expects inflow file {}, tree names {}",
                    b.inflow_file, spec.inflow.file
                ),
            });
        }
        let inflow = Inflow::from_csv(b.inflow_file, b.inflow_csv)?;
        Tree::from_spec(spec, inflow)
    })())
}

/// The raw TOML text of a built-in tree (for tests that check regeneration).
pub fn builtin_toml(id: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|b| b.id == id).map(|b| b.toml)
}
