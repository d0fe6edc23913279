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

/// A random policy never reaches MountainCar's goal in 200 steps; within 500 episodes of
/// DDQN on MCV2 the greedy policy must, for at least two of seeds 1–3, reach it in at
/// least 90% of validation episodes at some validation point, within 170 steps on
/// average. Three seeds, not one: at one commit (5e0eee8) seed 1's run differed between
/// two machines, passing by episode 300 on the AVX-512 Zen 4 of 2026-12-21 and only by
/// episode 400 on the AVX2 Zen 3 of 2026-12-22 (seeds 1–10 there: every one by 400).
#[test]
fn ddqn_learns_mountaincar_v2() {
    let dir = tempfile::tempdir().unwrap();
    let learned: Vec<(u64, f64, f64)> = (1..=3)
        .map(|seed| {
            let run = dir.path().join(format!("learn-{seed}"));
            train(&run, &seed.to_string(), &["--episodes", "500", "--validation-interval", "25"]);
            assert_eq!(log_without_time(&run).len(), 20);
            let mut reader = csv::Reader::from_path(run.join("validation.csv")).unwrap();
            let headers = reader.headers().unwrap().clone();
            let column = |name: &str| headers.iter().position(|h| h == name).unwrap();
            let (success, score) = (column("success_rate"), column("mcv1_score"));
            let (best_success, best_score) = reader
                .records()
                .map(|r| {
                    let r = r.unwrap();
                    (r[success].parse::<f64>().unwrap(), r[score].parse::<f64>().unwrap())
                })
                .fold((0.0f64, -200.0f64), |(s, m), (rs, rm)| (s.max(rs), m.max(rm)));
            (seed, best_success, best_score)
        })
        .collect();
    let passed = learned.iter().filter(|(_, success, score)| *success >= 0.9 && *score >= -170.0).count();
    assert!(passed >= 2, "(seed, best success, best score): {learned:?}");
}

/// Where the golden validation logs live: recorded with the binary of commit 84cfaf7,
/// before the redesign of issue 17, so a behaviour-preserving change shows it preserved
/// behaviour; recorded again when an evaluation came to add its episodes in their order
/// rather than merge its threads' sums (the values moved by at most 4e-16, relatively:
/// the last bit).
fn golden(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(name)
}

/// A seeded single-process run logs, bit for bit, what the same seed logged when the
/// golden file was recorded (on x86-64 with AVX-512: where the SIMD width differs, sums
/// run in another order and the floats differ in their last bits). A short temperature
/// run, whose scores move with every change of the weights.
#[test]
fn seeded_runs_of_every_algorithm_log_their_golden_validation_rows() {
    let dir = tempfile::tempdir().unwrap();
    for algo in ["dqn", "ddqn", "dueling", "per"] {
        let run = dir.path().join(algo);
        let args = [
            "--single-process",
            "--env",
            "tempreg-v4.1",
            "--seed",
            "3",
            "--preset",
            "tempreg-base",
            "--hidden",
            "32,32",
            "--batch-size",
            "64",
            "--memory-size",
            "20000",
            "--target-update",
            "500",
            "--eps-decay-steps",
            "5000",
            "--episodes",
            "20",
            "--validation-interval",
            "5",
            "--validation-episodes",
            "8",
            "--quiet",
            "--algo",
            algo,
            "--run-dir",
        ];
        let output = Command::new(env!("CARGO_BIN_EXE_launcher")).args(args).arg(&run).output().unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        let text: String = log_without_time(&run).iter().map(|row| row.join(",") + "\n").collect();
        let path = golden(&format!("validation-{algo}.csv"));
        let expected = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, expected, "{algo}: the validation rows differ from {}", path.display());
    }
}

/// 3-step returns in one process: the run completes, its config says so, and the learner
/// took every transition (a misfit would be refused and counted).
#[test]
fn an_n_step_run_trains_in_one_process() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("n-step");
    train(&run, "2", &["--episodes", "20", "--validation-interval", "10", "--n-step", "3"]);
    assert_eq!(log_without_time(&run).len(), 2);
    assert!(std::fs::read_to_string(run.join("config.toml")).unwrap().contains("n_step = 3"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["refused_batches"], 0);
    assert!(summary["actors"][0]["transitions"].as_u64().unwrap() > 0, "{summary}");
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
