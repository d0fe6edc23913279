//! The distributed mode end to end: the launcher with a learner and two actor
//! processes over shared memory, on a short budget.

use std::path::Path;
use std::time::Duration;

use integration_tests::{Running, alive, number_after};
use protocol::RunId;
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);

/// A small, fast MountainCar run of `episodes` episodes with two actors.
fn args<'a>(run: &'a str, episodes: &'a str) -> Vec<&'a str> {
    vec![
        "--actors",
        "2",
        "--env",
        "mountaincar-v1",
        "--episodes",
        episodes,
        "--seed",
        "5",
        "--hidden",
        "16",
        "--batch-size",
        "32",
        "--memory-size",
        "5000",
        "--validation-interval",
        "10",
        "--validation-episodes",
        "5",
        "--quiet",
        "--run-dir",
        run,
    ]
}

fn run_id(log: &str) -> RunId {
    let line = log.lines().find_map(|l| l.strip_prefix("run ")).expect("the launcher names its run");
    RunId::new(line.split(':').next().unwrap()).unwrap()
}

fn pids(log: &str) -> Vec<u32> {
    log.lines().filter_map(|l| number_after(l, "(pid ")).collect()
}

fn summary(run: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn two_actors_feed_one_learner_and_everything_is_cleaned_up() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let (status, log) = Running::start(&args(run.to_str().unwrap(), "20")).finish(LIMIT);
    assert!(status.success(), "{log}");

    let summary = summary(&run);
    for actor in summary["actors"].as_array().unwrap() {
        assert!(actor["transitions"].as_u64().unwrap() > 0, "{summary}");
        assert!(actor["newest_weights_version"].as_u64().unwrap() > 0, "{summary}");
        assert_eq!(actor["sequence_gaps"], 0, "{summary}");
    }
    assert!(summary["episodes"].as_u64().unwrap() >= 20);
    assert_eq!(summary["refused_batches"], 0);
    for file in ["config.toml", "validation.csv", "checkpoint.bin", "model.bin", "summary.json"] {
        assert!(run.join(file).metadata().unwrap().len() > 0, "{file} is empty");
    }
    let validations = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    assert_eq!(
        validations.lines().count(),
        3,
        "a header and validations at episodes 10 and 20:\n{validations}"
    );

    let run_id = run_id(&log);
    assert_eq!(transport::shm::run_files(&run_id), Vec::<std::path::PathBuf>::new());
    let pids = pids(&log);
    assert_eq!(pids.len(), 3, "{log}");
    assert!(pids.iter().all(|&pid| !alive(pid)), "{log}");
}

#[test]
fn a_killed_actor_is_restarted_and_the_run_completes() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "150"));
    let victim = launcher.wait_for(LIMIT, |line| {
        line.starts_with("actor 1 started").then(|| number_after(line, "(pid ")).flatten()
    });
    // Mid-run: once the learner has logged a validation.
    launcher.wait_for(LIMIT, |_| run.join("validation.csv").metadata().ok().filter(|m| m.len() > 200));
    let killed = std::process::Command::new("kill").args(["-9", &victim.to_string()]).status().unwrap();
    assert!(killed.success());
    let (status, log) = launcher.finish(LIMIT);
    assert!(status.success(), "{log}");
    assert!(log.contains("actor 1 ended with signal 9; restarted it as incarnation 1"), "{log}");
    let summary = summary(&run);
    assert_eq!(summary["actors"][1]["incarnations"], 2, "{summary}");
    assert!(summary["episodes"].as_u64().unwrap() >= 150);
    assert_eq!(transport::shm::run_files(&run_id(&log)), Vec::<std::path::PathBuf>::new());
}

#[test]
fn a_dead_launcher_takes_its_processes_with_it_and_the_next_launch_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "100000"));
    let run_id = launcher
        .wait_for(LIMIT, |line| line.strip_prefix("run ").map(|l| l.split(':').next().unwrap().to_owned()));
    let pids: Vec<u32> = ["actor 0 started", "actor 1 started", "learner started"]
        .iter()
        .map(|marker| {
            launcher.wait_for(LIMIT, |line| {
                line.starts_with(marker).then(|| number_after(line, "(pid ")).flatten()
            })
        })
        .collect();
    launcher.kill();
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while pids.iter().any(|&pid| alive(pid)) {
        assert!(std::time::Instant::now() < deadline, "processes outlived the launcher: {pids:?}");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(run.join("checkpoint.bin").exists(), "the learner saves its weights when the launcher is gone");

    let run_id = RunId::new(&run_id).unwrap();
    let next = dir.path().join("next");
    let (status, log) = Running::start(&args(next.to_str().unwrap(), "2")).finish(LIMIT);
    assert!(status.success(), "{log}");
    assert_eq!(transport::shm::run_files(&run_id), Vec::<std::path::PathBuf>::new(), "{log}");
}
