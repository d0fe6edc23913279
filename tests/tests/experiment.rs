//! `launcher experiment` end to end on a tiny grid: every number of its tables is the
//! one its runs logged, aggregated as docs/choices.md says, and a second run of the same command
//! redoes nothing, and finishes what was left unfinished.

use std::path::Path;
use std::process::{Command, Output};

use integration_tests::launcher_binary;

const DEFINITION: &str = r#"
name = "tiny"
title = "A tiny grid"
seeds = 3
base = { env = "mountaincar-v1", preset = "mountaincar-base", episodes = 6, validation_interval = 3, validation_episodes = 2, learner = { hidden = [8], memory_size = 500, batch_size = 16 } }

[[configs]]
label = "ddqn"

[[configs]]
label = "dqn"
set = { learner = { algorithm = "dqn" }, keep_validated = true, average_last = 2 }

[generalization]
scenarios = ["standard", "steep"]
episodes = 5
"#;

fn experiment(file: &Path, out: &Path) -> Output {
    Command::new(launcher_binary())
        .args(["experiment", "--quiet", "--jobs", "2", "--out"])
        .arg(out)
        .arg(file)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("the launcher runs")
}

/// Rows of a CSV file as maps from column to text.
fn table(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_owned).collect();
    lines.map(|line| header.iter().cloned().zip(line.split(',').map(str::to_owned)).collect()).collect()
}

fn number(text: &str) -> f64 {
    text.parse().unwrap_or_else(|_| panic!("'{text}' is not a number"))
}

fn mean_and_sample_std(values: &[f64]) -> (f64, f64) {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64;
    (mean, variance.sqrt())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn an_experiment_reports_what_its_runs_logged_and_a_rerun_only_finishes_what_is_left() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tiny.toml");
    std::fs::write(&file, DEFINITION).unwrap();
    let out = dir.path().join("out");
    let output = experiment(&file, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("2 configurations × 3 seeds = 6 runs (6 to do)"), "{stderr}");
    assert!(
        stderr.contains("runs: 1 done, 5 left, about ") && stderr.contains("runs: 6 done, 0 left"),
        "{stderr}"
    );
    let root = out.join("tiny");
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), root.to_str().unwrap());

    let summary = table(&root.join("summary.csv"));
    let tests = table(&root.join("generalization.csv"));
    assert_eq!(summary.len(), 2);
    assert_eq!(tests.len(), 4, "two configurations on two scenarios");
    for (row, label) in summary.iter().zip(["ddqn", "dqn"]) {
        assert_eq!((row["label"].as_str(), row["seeds"].as_str()), (label, "3"));
        // The curve is the mean and sample deviation of the seeds' logs, point by point.
        let logs: Vec<_> =
            (1..=3).map(|s| table(&root.join(label).join(format!("seed-{s}/validation.csv")))).collect();
        let curve = table(&root.join(label).join("curve.csv"));
        assert_eq!(curve.len(), 2, "validations at episodes 3 and 6");
        for (k, point) in curve.iter().enumerate() {
            for metric in ["mean_reward", "mcv1_score", "success_rate"] {
                let values: Vec<f64> = logs.iter().map(|log| number(&log[k][metric])).collect();
                let (mean, std) = mean_and_sample_std(&values);
                assert!(close(number(&point[&format!("{metric}_mean")]), mean), "{label} {metric} {k}");
                assert!(close(number(&point[&format!("{metric}_std")]), std), "{label} {metric} {k}");
            }
        }
        let last = curve.last().unwrap();
        assert_eq!(row["final_episode"], last["episode"]);
        assert_eq!(row["final_mean_reward_mean"], last["mean_reward_mean"]);
        assert_eq!(row["final_success_rate_std"], last["success_rate_std"]);
        // The representative seed is the one nearest the mean curve.
        let distance = |log: &Vec<std::collections::HashMap<String, String>>| -> f64 {
            curve
                .iter()
                .zip(log)
                .map(|(p, r)| (number(&r["mean_reward"]) - number(&p["mean_reward_mean"])).powi(2))
                .sum()
        };
        let nearest =
            (1..=3).min_by(|&a, &b| distance(&logs[a - 1]).total_cmp(&distance(&logs[b - 1]))).unwrap();
        assert_eq!(row["representative_seed"], nearest.to_string(), "{label}");
        // Its tests are those of `eval --json` on its model.
        for test in tests.iter().filter(|t| t["label"] == label) {
            assert_eq!(test["seed"], row["representative_seed"]);
            let json = root
                .join(label)
                .join(format!("generalization/seed-{}-{}.json", test["seed"], test["scenario"]));
            let json: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
            assert_eq!(number(&test["mean_reward"]), json["mean_reward"].as_f64().unwrap());
            assert_eq!(test["episodes"], "5");
        }
    }

    // Every seed's final and best agents are tested, and its averaged one where the run
    // wrote it (dqn's), and the spread across seeds is the mean and sample deviation of
    // those tests.
    let across = table(&root.join("generalization-seeds.csv"));
    assert_eq!(across.len(), 2 * 2 * 2 + 2, "two configurations, two agents, two scenarios, dqn's averaged");
    assert!(across.iter().filter(|row| row["agent"] == "averaged").all(|row| row["label"] == "dqn"));
    for row in &across {
        let extension = match row["agent"].as_str() {
            "final" => "json".to_owned(),
            agent => format!("{agent}.json"),
        };
        let tests: Vec<serde_json::Value> = (1..=3)
            .map(|seed| {
                let path = root
                    .join(&row["label"])
                    .join(format!("generalization/seed-{seed}-{}.{extension}", row["scenario"]));
                serde_json::from_str(
                    &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
                )
                .unwrap()
            })
            .collect();
        assert_eq!(row["seeds"], "3");
        for metric in ["mean_reward", "success_rate"] {
            let values: Vec<f64> = tests.iter().map(|t| t[metric].as_f64().unwrap()).collect();
            let (mean, std) = mean_and_sample_std(&values);
            let case = format!("{} {} {} {metric}", row["label"], row["agent"], row["scenario"]);
            assert!(close(number(&row[&format!("{metric}_mean")]), mean), "{case}");
            assert!(close(number(&row[&format!("{metric}_std")]), std), "{case}");
        }
    }
    // Each seed's first goal is the first training episode its scalars log shows shorter
    // than MountainCar's 200 steps.
    let goals = table(&root.join("first-goal.csv"));
    assert_eq!(goals.len(), 6);
    let mut reached = std::collections::HashMap::new();
    for goal in &goals {
        let scalars = table(&root.join(&goal["label"]).join(format!("seed-{}/scalars.csv", goal["seed"])));
        let first = scalars
            .iter()
            .filter(|r| r["tag"] == "charts/episodic_length")
            .position(|r| number(&r["value"]) < 200.0)
            .map_or_else(String::new, |k| (k + 1).to_string());
        assert_eq!(goal["first_goal_episode"], first, "{goal:?}");
        *reached.entry(goal["label"].clone()).or_insert(0) += usize::from(!first.is_empty());
    }
    let output =
        Command::new(launcher_binary()).arg("report").arg(&root).output().expect("the launcher runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report = std::fs::read_to_string(root.join("report/report.md")).unwrap();
    let first = &across[0];
    let row = format!("| {} | {} | {} | 3 |", first["label"], first["agent"], first["scenario"]);
    assert!(report.contains("Every seed's agents") && report.contains(&row), "{row} in\n{report}");
    assert!(report.contains("and averaged (one network of the mean weights"), "{report}");
    for (label, reached) in &reached {
        let row = format!("| {label} | 3 | {reached} |");
        assert!(report.contains(&row), "{row} in\n{report}");
    }

    // Again: nothing to do. Then with one run cut short after its checkpoint: only it runs,
    // from the checkpoint, its log has each validation once, and its averaged network is
    // written again from the validated networks it kept: the one before the checkpoint,
    // and the one its resumed episodes trained (from new seed streams, so another).
    let output = experiment(&file, &out);
    assert!(String::from_utf8_lossy(&output.stderr).contains("(0 to do)"));
    let cut = root.join("dqn/seed-2");
    for file in ["model.bin", "summary.json", "averaged.bin"] {
        std::fs::remove_file(cut.join(file)).unwrap();
    }
    let output = experiment(&file, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("(1 to do)") && stderr.contains("started dqn seed 2"), "{stderr}");
    assert!(std::fs::read_to_string(root.join("dqn/seed-2.log")).unwrap().contains("resuming"));
    let episodes: Vec<String> =
        table(&cut.join("validation.csv")).iter().map(|r| r["episode"].clone()).collect();
    assert_eq!(episodes, ["3", "6"]);
    let config = runtime::RunDir::open(&cut).config().unwrap();
    let layout = config.network_layout(&config.validate().unwrap());
    let load = |name: &str| runtime::load_snapshot(&cut.join(name), &layout).unwrap();
    let kept = [3, 6].map(|episode| load(&runtime::RunDir::validated(episode)));
    assert_eq!(
        load(runtime::RunDir::AVERAGED).parameters,
        runtime::mean_weights(&kept).unwrap().parameters,
        "the resumed run's averaged.bin is the mean of its kept networks"
    );

    // A second runner on the same directory is refused while the first holds it, and so
    // is a definition whose tests changed.
    let lock = std::fs::File::open(root.join(".lock")).unwrap();
    lock.lock().unwrap();
    let output = experiment(&file, &out);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("another `launcher experiment` is running"));
    drop(lock);
    std::fs::write(&file, DEFINITION.replace("episodes = 5", "episodes = 6")).unwrap();
    let output = experiment(&file, &out);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("another mode or other tests"));

    // A grid with a bad value is refused before any work.
    std::fs::write(&file, format!("{DEFINITION}\n[[sweeps]]\nkey = \"learner.gamma\"\nvalues = [1.5]\n"))
        .unwrap();
    let other = dir.path().join("other");
    let output = experiment(&file, &other);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&output.stderr).contains("configuration gamma=1.5: gamma must be in [0, 1]")
    );
    assert!(!other.exists());
}

/// A sweep's value that is the base's is one config with the base configuration: it makes
/// no runs of its own and reports the curve and summary of the runs it shares.
#[test]
fn a_configuration_with_an_earlier_ones_config_shares_its_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("shared.toml");
    let definition = r#"
name = "shared"
title = "Shared runs"
seeds = 2
base = { env = "mountaincar-v1", preset = "mountaincar-base", episodes = 6, validation_interval = 3, validation_episodes = 2, learner = { hidden = [8], memory_size = 500, batch_size = 16 } }

[[configs]]
label = "base"

[[sweeps]]
key = "learner.batch_size"
values = [16, 8]

[generalization]
scenarios = ["steep"]
episodes = 5
"#;
    std::fs::write(&file, definition).unwrap();
    let out = dir.path().join("out");
    let output = experiment(&file, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(
        stderr.contains("3 configurations × 2 seeds, 1 configuration with the config of an earlier one and its runs = 4 runs (4 to do)"),
        "{stderr}"
    );
    let experiment_dir = out.join("shared");
    let shared = experiment_dir.join("batch_size=16");
    assert!(!shared.join("seed-1").exists() && !shared.join("seed-1.toml").exists(), "it made no runs");
    let curve = |label: &str| std::fs::read_to_string(experiment_dir.join(label).join("curve.csv")).unwrap();
    assert_eq!(curve("batch_size=16"), curve("base"));
    assert_ne!(curve("batch_size=8"), curve("base"));
    let rows = table(&experiment_dir.join("summary.csv"));
    let row = |label: &str| without_label(&rows, label);
    assert_eq!(row("batch_size=16"), row("base"));
    // Its tests are the shared agent's, copied, not run again.
    let seed = row("base")["representative_seed"].clone();
    let test = |label: &str, file: &str| {
        std::fs::read_to_string(
            experiment_dir.join(label).join("generalization").join(format!("seed-{seed}-steep{file}")),
        )
        .unwrap_or_else(|e| panic!("{label} {file}: {e}"))
    };
    for file in [".json", ".episodes.jsonl"] {
        assert_eq!(test("batch_size=16", file), test("base", file));
    }
    let log = |label: &str| {
        experiment_dir.join(label).join("generalization").join(format!("seed-{seed}-steep.log"))
    };
    assert!(log("base").exists() && !log("batch_size=16").exists(), "the test ran for base only");
    let tests = table(&experiment_dir.join("generalization.csv"));
    assert_eq!(without_label(&tests, "batch_size=16"), without_label(&tests, "base"));

    // Another experiment in the same --out with the base config copies its runs; its
    // other configuration trains.
    let other = dir.path().join("other.toml");
    let definition = definition
        .replace("name = \"shared\"", "name = \"other\"")
        .replace("values = [16, 8]", "values = [4]");
    std::fs::write(&other, definition).unwrap();
    let output = experiment(&other, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("= 4 runs (2 to do, 2 copied from other experiments)"), "{stderr}");
    assert!(stderr.contains("runs: 2 done, 0 left"), "{stderr}");
    let from = experiment_dir.join("base").join("seed-1");
    assert!(stderr.contains(&format!("base seed 1: copied from {}", from.display())), "{stderr}");
    let copy = out.join("other").join("base");
    assert_eq!(curve("base"), std::fs::read_to_string(copy.join("curve.csv")).unwrap());
    for file in ["model.bin", "validation.csv"] {
        assert_eq!(
            std::fs::read(from.join(file)).unwrap(),
            std::fs::read(copy.join("seed-1").join(file)).unwrap()
        );
    }
}

/// The row of `rows` labelled `label`, without its label.
fn without_label(
    rows: &[std::collections::HashMap<String, String>],
    label: &str,
) -> std::collections::HashMap<String, String> {
    let mut row = rows.iter().find(|r| r["label"] == label).unwrap_or_else(|| panic!("{label}")).clone();
    row.remove("label");
    row
}

/// Every child of an experiment runs its launcher's code: a copy of the launcher runs
/// the tiny grid one run at a time, and as soon as it has started, another file is moved
/// onto the copy's path (as a rebuild does). The runs it starts later and its tests still
/// run, from the binary it runs itself; started from the path, they would run the
/// stand-in, which fails.
#[test]
fn an_experiment_whose_launcher_file_is_replaced_runs_to_the_end() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let (file, out) = (dir.path().join("tiny.toml"), dir.path().join("out"));
    std::fs::write(&file, DEFINITION).unwrap();
    let copy = dir.path().join("launcher");
    std::fs::copy(launcher_binary(), &copy).unwrap();
    let stand_in = dir.path().join("stand-in");
    std::fs::write(&stand_in, "#!/bin/sh\necho 'the stand-in ran' >&2\nexit 3\n").unwrap();
    std::fs::set_permissions(&stand_in, std::fs::Permissions::from_mode(0o755)).unwrap();
    let child = Command::new(&copy)
        .args(["experiment", "--quiet", "--jobs", "1", "--out"])
        .arg(&out)
        .arg(&file)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the copy of the launcher starts");
    std::fs::rename(&stand_in, &copy).unwrap();
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("runs: 6 done, 0 left"), "{stderr}");
    assert_eq!(table(&out.join("tiny").join("generalization.csv")).len(), 4, "{stderr}");
}
