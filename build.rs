//! Puts the commit the command line is built from into `HEMOPINN_COMMIT`, which
//! `hemopinn --version` prints after the version (`git rev-parse --short=7 HEAD`; "unknown"
//! outside a git checkout, e.g. a source archive).

use std::process::Command;

/// `git ARGS` in the package's folder, trimmed, when git answers.
fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "--short=7", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=HEMOPINN_COMMIT={commit}");
    // Built again when HEAD moves: HEAD itself, the branch it names, and the packed refs.
    let mut watched = vec![git(&["rev-parse", "--git-path", "HEAD"])];
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watched.push(git(&["rev-parse", "--git-path", &branch]));
    }
    watched.push(git(&["rev-parse", "--git-path", "packed-refs"]));
    for path in watched.into_iter().flatten() {
        if std::path::Path::new(&path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    if commit == "unknown" {
        println!("cargo:rerun-if-changed=build.rs");
    }
}
