//! Helpers of the command-line tests: run the binary, make a cohort, a fresh temporary folder.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `hemopinn` with `args` to completion.
pub fn hemopinn(args: &[&str]) -> std::process::Output {
    command(args).output().expect("binary runs")
}

/// The `hemopinn` command with `args`, not yet started.
pub fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hemopinn"));
    c.args(args);
    c
}

/// Makes a cohort of `n` subjects in `dir` with `hemopinn cohort generate`.
pub fn generate_cohort(dir: &Path, n: u32, seed: u64) {
    let (n, seed) = (n.to_string(), seed.to_string());
    let o = hemopinn(&[
        "cohort",
        "generate",
        "--n",
        &n,
        "--seed",
        &seed,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A fresh (removed) folder under the temporary directory, unique to this process and `name`.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hemopinn-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A short PINN schedule on the smallest design (8 interior points per vessel), in
/// validation mode (no posterior solves at its end), not trained again when its checks fail
/// (they do: six iterations are no solution).
pub const QUICK: [&str; 10] = [
    "--mode",
    "validation",
    "--rprop",
    "2",
    "--iters",
    "4",
    "--interior-points",
    "8",
    "--refine-points",
    "0",
];

/// The process's standard error as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The process's standard output as text.
pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
