//! The repository speaks of the product only: no text file names a period of its development
//! by the word below (a version, a date or a commit says when). onnxruntime's inference and
//! options types and pytest's fixture scope of that name are other things; the word and those
//! names are built from pieces, so that this file holds none of them.

use std::path::{Path, PathBuf};

/// The word looked for.
const WORD: &str = concat!("ses", "sion");

/// Uses of the word that name something else.
const ALLOWED: [&str; 3] = [
    concat!("Inference", "Ses", "sion"),
    concat!("Ses", "sion", "Options"),
    concat!("scope=\"", "ses", "sion", "\""),
];

/// The repository's tracked files (`git ls-files`), or, without git, every file under the
/// root but build outputs and hidden folders.
fn files(root: &Path) -> Vec<PathBuf> {
    let listed = std::process::Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output()
        .ok()
        .filter(|o| o.status.success());
    match listed {
        Some(o) => o
            .stdout
            .split(|&b| b == 0)
            .filter(|p| !p.is_empty())
            .map(|p| root.join(String::from_utf8_lossy(p).as_ref()))
            .collect(),
        None => {
            let mut out = vec![];
            let mut todo = vec![root.to_path_buf()];
            while let Some(dir) = todo.pop() {
                for e in std::fs::read_dir(&dir).unwrap().filter_map(Result::ok) {
                    let (path, name) = (e.path(), e.file_name().to_string_lossy().into_owned());
                    if name.starts_with('.') || name == "target" {
                        continue;
                    }
                    if path.is_dir() {
                        todo.push(path);
                    } else {
                        out.push(path);
                    }
                }
            }
            out
        }
    }
}

#[test]
fn no_text_file_names_a_development_period_by_the_word() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = vec![];
    let files = files(root);
    assert!(
        files.len() > 100,
        "only {} files found under {}",
        files.len(),
        root.display()
    );
    for path in files {
        // Binary files (figures, models) are not text.
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        for (k, line) in text.lines().enumerate() {
            let mut rest = line.to_string();
            for a in ALLOWED {
                rest = rest.replace(a, "");
            }
            if rest.to_lowercase().contains(WORD) {
                found.push(format!("{}:{}: {}", path.display(), k + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "{} lines name a {WORD} (name a version, a date or a commit instead):\n{}",
        found.len(),
        found.iter().take(20).cloned().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn the_version_names_the_commit_it_was_built_from() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hemopinn"))
        .arg("--version")
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stdout);
    let expected = format!("hemopinn {} (commit ", env!("CARGO_PKG_VERSION"));
    let commit = said.trim().strip_prefix(&expected).and_then(|r| r.strip_suffix(')'));
    assert!(
        commit.is_some_and(|c| c == "unknown" || (c.len() >= 7 && c.chars().all(|x| x.is_ascii_hexdigit()))),
        "{said}"
    );
}
