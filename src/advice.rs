//! The command line's fix for a library error: the library names the item and the fact
//! ([`TrainError::RunState`], [`TrainError::PretrainedLayout`]); the fix in terms of this
//! program's options is added here.

use hemopinn_train::{RunState, TrainError};

/// The fix of `e` in the command line's terms, when it has one.
pub fn advice(e: &anyhow::Error) -> Option<String> {
    match e.chain().find_map(|c| c.downcast_ref::<TrainError>())? {
        TrainError::RunState { path, state } => {
            let path = path.display();
            Some(match state {
                RunState::Occupied { .. } => format!(
                    "continue it with `hemopinn invert --resume {path}`, write to another folder, or pass --force to replace it"
                ),
                RunState::Unfinished => format!("continue it with `hemopinn invert --resume {path}`"),
                RunState::Finished { .. } => "ask for more iterations with --iters".into(),
                RunState::FewerIterations { done, .. } => format!("ask for at least {done} with --iters"),
                RunState::MixedRuns { .. } => {
                    format!("finish the checkpoint's run with `hemopinn invert --resume {path}`")
                }
            })
        }
        TrainError::PretrainedLayout { .. } => Some(
            "regenerate it with `hemopinn pretrain` (README), or start from a random draw with --init xavier".into(),
        ),
        _ => None,
    }
}
