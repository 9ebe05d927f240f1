//! Interrupted runs: SIGTERM checkpoints and exits non-zero, a resumed run keeps its saved
//! schedule and finishes one stopped before its summary, and a run killed at random points
//! resumes to the uninterrupted answer with no half-written file on the way.

mod common;

use std::io::Read as _;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{QUICK, command, hemopinn, read_json, stderr, stdout, tmp};

/// Waits until `dir/checkpoint.json` records at least `iteration` iterations.
fn wait_for_checkpoint(dir: &Path, iteration: u64) {
    let start = Instant::now();
    loop {
        let done = std::fs::read_to_string(dir.join("checkpoint.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|c| c["iteration"].as_u64());
        if done.is_some_and(|d| d >= iteration) {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no checkpoint in {}",
            dir.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn sigterm_checkpoints_the_run_and_exits_non_zero() {
    let out = tmp("sigterm");
    let dir = out.to_str().unwrap();
    let mut child = command(&[
        "invert",
        "--mode",
        "validation",
        "--rprop",
        "2",
        "--iters",
        "100000",
        "--interior-points",
        "8",
        "--checkpoint-every",
        "1",
        "--out",
        dir,
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    wait_for_checkpoint(&out, 3);
    // SAFETY: signalling our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let status = child.wait().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted after") && err.contains("--resume"), "{err}");
    assert!(!out.join("summary.json").exists());
    let c = read_json(&out.join("checkpoint.json"));
    let done = c["iteration"].as_u64().unwrap();
    assert!(done >= 3 && c["records"].as_array().unwrap().len() as u64 == done);
    // Resumed with a budget just above what is done, it finishes.
    let iters = (done - 2 + 1).to_string();
    let o = hemopinn(&["invert", "--resume", dir, "--iters", &iters]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&out.join("summary.json"))["pinn"]["iterations"], done + 1);
}

#[test]
fn resume_keeps_the_saved_schedule_and_finishes_a_run_stopped_before_its_summary() {
    let out = tmp("resume-schedule");
    let dir = out.to_str().unwrap();
    let mut args = vec!["invert", "--out", dir];
    args.extend(QUICK);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let finished = read_json(&out.join("summary.json"));
    assert_eq!(finished["pinn"]["iterations"], 6);
    // A run stopped after 3 of its 6 iterations (the checkpoint of that moment).
    let mut c = read_json(&out.join("checkpoint.json"));
    c["iteration"] = 3.into();
    c["records"].as_array_mut().unwrap().truncate(3);
    std::fs::write(out.join("checkpoint.json"), c.to_string()).unwrap();
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("3 of 6 iterations done (2 Rprop + 4 SSBroyden2, its own schedule)"),
        "{}",
        stdout(&o)
    );
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["pinn"]["iterations"], 6);
    assert_eq!(s["pinn"]["schedule"]["ssbroyden"], 4);
    // Wall time: this invocation's, and all invocations' (the first one's three iterations
    // included).
    let (this, total) = (
        s["wall_time_s"].as_f64().unwrap(),
        s["total_wall_time_s"].as_f64().unwrap(),
    );
    let first = c["records"][2]["wall_s"].as_f64().unwrap();
    assert!(
        total >= this + first - 1e-9 && first > 0.0,
        "{this} + {first} vs {total}"
    );
    // A kill between the last checkpoint and the summary: the run is finished, not trained on.
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("finishing it"), "{}", stdout(&o));
    let again = read_json(&out.join("summary.json"));
    assert_eq!(again["pinn"]["iterations"], 6);
    assert_eq!(again["clinical"]["co_l_min"], s["clinical"]["co_l_min"]);
    let o = hemopinn(&["export", "--run", dir, "--out", out.join("exported").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Finished with its summary: nothing to do unless more is asked for; never fewer than done.
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(!o.status.success() && stderr(&o).contains("has finished") && stderr(&o).contains("--iters"));
    let o = hemopinn(&["invert", "--resume", dir, "--iters", "1"]);
    assert!(
        !o.status.success() && stderr(&o).contains("fewer than the 4"),
        "{}",
        stderr(&o)
    );
}

/// The folder's files: every one complete (a JSON file parses, the checkpoint's records match
/// its iteration count), and no temporary left once a run has finished.
fn assert_no_half_written_file(dir: &Path, finished: bool) {
    for e in std::fs::read_dir(dir).unwrap().filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            assert!(!finished, "temporary {name} left after the run finished");
            continue;
        }
        if name.ends_with(".json") {
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap())
                .unwrap_or_else(|err| panic!("{name} is not complete JSON: {err}"));
            if name == "checkpoint.json" {
                assert_eq!(
                    v["records"].as_array().unwrap().len() as u64,
                    v["iteration"].as_u64().unwrap()
                );
            }
        }
    }
}

#[test]
fn a_refined_run_resumes_as_the_denser_design_s_run_and_keeps_the_first_network_s_checks() {
    let out = tmp("resume-refined");
    let dir = out.to_str().unwrap();
    let mut args = vec!["invert", "--init", "xavier", "--out", dir];
    // QUICK without its "--refine-points 0": six iterations from a Xavier draw on 8 points fail
    // their checks.
    args.extend(&QUICK[..8]);
    args.extend(["--refine-points", "16"]);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("failed its checks: training again"),
        "{}",
        stdout(&o)
    );
    let s = read_json(&out.join("summary.json"));
    let c = read_json(&out.join("checkpoint.json"));
    assert_eq!(s["pinn"]["settings"]["interior_points"], 16);
    assert_eq!(c["settings"]["interior_points"], 16);
    assert_eq!(s["pinn"]["rejected"], c["refinement"]["rejected"]);
    assert!(s["pinn"]["rejected"]["physics_check"].is_object());
    // The history is the answer's training: six iterations.
    assert_eq!(s["pinn"]["iterations"], 6);
    assert_eq!(
        std::fs::read_to_string(out.join("history.csv"))
            .unwrap()
            .lines()
            .count(),
        7
    );
    // More iterations: the denser design's run goes on, and is not refined again.
    let o = hemopinn(&["invert", "--resume", dir, "--iters", "6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stdout(&o).contains("training again"), "{}", stdout(&o));
    let again = read_json(&out.join("summary.json"));
    assert_eq!(again["pinn"]["iterations"], 8);
    assert_eq!(again["pinn"]["settings"]["interior_points"], 16);
    assert_eq!(again["pinn"]["rejected"], s["pinn"]["rejected"]);
    // The wall time counts the first network's seconds too.
    assert!(again["total_wall_time_s"].as_f64().unwrap() > s["total_wall_time_s"].as_f64().unwrap());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_run_killed_at_random_points_resumes_to_the_uninterrupted_answer() {
    // Validation mode, whose resume difference RESUME_CO_TOLERANCE documents; from the
    // pre-trained network (no Rprop) with a redraw, and so a projection of lambda_u, every 10
    // iterations, so that the kills fall inside segments whose fields the next projection reads.
    let schedule = [
        "--mode",
        "validation",
        "--iters",
        "40",
        "--redraw-every",
        "10",
        "--all-iters",
        "--interior-points",
        "8",
        "--refine-points",
        "0",
        "--checkpoint-every",
        "1",
    ];
    let reference = tmp("kill-reference");
    let mut args = vec!["invert", "--out", reference.to_str().unwrap()];
    args.extend(schedule);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = read_json(&reference.join("summary.json"));
    // Kill points from a fixed seed (an LCG): after 1 to 8 iterations of each invocation.
    let mut state: u64 = 22;
    let mut next_kill = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        1 + (state >> 33) % 8
    };
    let out = tmp("kill");
    let dir = out.to_str().unwrap();
    let mut kills = 0;
    for attempt in 0..3 {
        let args = if attempt == 0 {
            let mut a = vec!["invert", "--out", dir];
            a.extend(schedule);
            a
        } else {
            vec!["invert", "--resume", dir, "--checkpoint-every", "1"]
        };
        let before = std::fs::read_to_string(out.join("checkpoint.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .map_or(0, |c| c["iteration"].as_u64().unwrap());
        let mut child = command(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        wait_for_checkpoint(&out, before + next_kill());
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        assert_no_half_written_file(&out, false);
    }
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_no_half_written_file(&out, true);
    let got = read_json(&out.join("summary.json"));
    assert_eq!(kills, 3);
    assert_eq!(got["pinn"]["iterations"], want["pinn"]["iterations"]);
    assert_eq!(got["pinn"]["settings"], want["pinn"]["settings"]);
    // Each resume restarts the optimisers' state (docs/optimisers.md), so the iterates differ
    // from the uninterrupted run's; the answer agrees to the documented resume difference.
    let (a, b) = (
        got["clinical"]["co_l_min"].as_f64().unwrap(),
        want["clinical"]["co_l_min"].as_f64().unwrap(),
    );
    eprintln!(
        "CO {a} after three kills, {b} uninterrupted: {:.3}%",
        100.0 * (a / b - 1.0)
    );
    assert!(
        (a - b).abs() <= RESUME_CO_TOLERANCE * b,
        "CO {a} after kills, {b} uninterrupted"
    );
}

/// Largest accepted relative CO difference between a run killed and resumed three times and
/// the same run uninterrupted, on the 40-iteration schedule above (docs/optimisers.md;
/// measured: 0.18%; 0.027% on an earlier 44-iteration schedule from a Xavier draw, whose one
/// projection came before the first kill).
const RESUME_CO_TOLERANCE: f64 = 0.02;
