//! Training end to end through the command line: it learns, and a seed fixes the run.

use std::path::Path;
use std::process::Command;

fn train(run: &Path, seed: &str, extra: &[&str]) {
    let mut args = vec![
        "--single-process",
        "--env",
        "mountaincar-v2",
        "--seed",
        seed,
        "--memory-size",
        "50000",
        "--hidden",
        "64",
        "--lr",
        "0.001",
        "--batch-size",
        "64",
        "--target-update",
        "200",
        "--eps-decay-steps",
        "20000",
        "--eps-min",
        "0.05",
        "--validation-episodes",
        "50",
        "--quiet",
        "--run-dir",
        run.to_str().unwrap(),
    ];
    args.extend(extra);
    let output = Command::new(env!("CARGO_BIN_EXE_launcher")).args(&args).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

/// Columns of `validation.csv` except the wall time, which no seed fixes.
fn log_without_time(run: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(run.join("validation.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    let keep: Vec<usize> = (0..headers.len()).filter(|&i| &headers[i] != "wall_seconds").collect();
    reader.records().map(|r| keep.iter().map(|&i| r.as_ref().unwrap()[i].to_owned()).collect()).collect()
}

/// A random policy never reaches MountainCar's goal in 200 steps; after 300 episodes of
/// DDQN on MCV2 the greedy policy must, in at least 90% of validation episodes at some
/// validation point, within 170 steps on average.
#[test]
fn ddqn_learns_mountaincar_v2() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("learn");
    train(&run, "1", &["--episodes", "300", "--validation-interval", "25"]);
    let rows = log_without_time(&run);
    let mut reader = csv::Reader::from_path(run.join("validation.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    let column = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let (success, score) = (column("success_rate"), column("mcv1_score"));
    let best = reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            (r[success].parse::<f64>().unwrap(), r[score].parse::<f64>().unwrap())
        })
        .fold((0.0f64, -200.0f64), |(s, m), (rs, rm)| (s.max(rs), m.max(rm)));
    assert_eq!(rows.len(), 12);
    assert!(best.0 >= 0.9 && best.1 >= -170.0, "best success {} and score {}", best.0, best.1);
}

#[test]
fn a_seed_fixes_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<_> = ["a", "b"].iter().map(|name| dir.path().join(name)).collect();
    for run in &runs {
        train(run, "7", &["--episodes", "20", "--validation-interval", "10", "--algo", "per"]);
    }
    assert_eq!(log_without_time(&runs[0]), log_without_time(&runs[1]));
    assert_eq!(log_without_time(&runs[0]).len(), 2);
    // Burn records carry random parameter ids, so the models are compared by what they do.
    let model = |run: &Path| {
        let output = Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["eval", "--model", run.to_str().unwrap(), "--episodes", "20", "--json"])
            .output()
            .unwrap();
        let mut result: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        result.as_object_mut().unwrap().remove("model");
        result
    };
    assert_eq!(model(&runs[0]), model(&runs[1]));
    let other = dir.path().join("c");
    train(&other, "8", &["--episodes", "20", "--validation-interval", "10", "--algo", "per"]);
    assert_ne!(log_without_time(&runs[0]), log_without_time(&other));
}
