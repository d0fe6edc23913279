//! A training run's scalars open in TensorBoard: its own reader (the `tensorboard`
//! package from PyPI) finds every tag the run promises, with the steps and values of
//! `scalars.csv`.

use std::collections::BTreeMap;
use std::process::Command;

use integration_tests::{launcher_binary, python_with};

/// The tags every run logs (besides one `validation/NAME` per column of validation.csv).
const TAGS: [&str; 11] = [
    "losses/td_loss",
    "losses/q_values",
    "charts/episodic_return",
    "charts/episodic_length",
    "charts/epsilon",
    "charts/learning_rate",
    "charts/gamma",
    "charts/SPS",
    "charts/updates_per_second",
    "actors/0/weights_lag",
    "actors/0/waiting_seconds",
];

#[test]
fn tensorboard_reads_every_tag_and_value_of_a_run() {
    let Some(python) = python_with(&["tensorboard"]) else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let status = Command::new(launcher_binary())
        .args(["--single-process", "--quiet", "--env", "mountaincar-v1", "--episodes", "40"])
        .args(["--validation-interval", "20", "--validation-episodes", "2", "--run-dir"])
        .arg(&run)
        .status()
        .unwrap();
    assert!(status.success());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/python/read_tensorboard.py");
    let output = Command::new(&python).arg(script).arg(run.join("tb")).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let read: BTreeMap<String, Vec<(i64, f32)>> = serde_json::from_slice(&output.stdout).unwrap();

    let mut from_csv: BTreeMap<String, Vec<(i64, f32)>> = BTreeMap::new();
    for row in csv::Reader::from_path(run.join("scalars.csv")).unwrap().records() {
        let row = row.unwrap();
        from_csv
            .entry(row[2].to_owned())
            .or_default()
            .push((row[1].parse().unwrap(), row[3].parse().unwrap()));
    }
    // Every column of validation.csv that holds a number (MountainCar has no control score).
    let mut validations = csv::Reader::from_path(run.join("validation.csv")).unwrap();
    let names: Vec<String> = validations.headers().unwrap().iter().map(str::to_owned).collect();
    let rows: Vec<csv::StringRecord> = validations.records().map(Result::unwrap).collect();
    let columns = names
        .iter()
        .enumerate()
        .filter(|&(k, _)| rows.iter().any(|row| !row[k].is_empty()))
        .map(|(_, name)| format!("validation/{name}"));
    for tag in TAGS.iter().map(|t| (*t).to_owned()).chain(columns) {
        assert!(
            read.get(&tag).is_some_and(|points| !points.is_empty()),
            "TensorBoard has no {tag}: {:?}",
            read.keys()
        );
    }
    assert_eq!(read, from_csv, "the event file and scalars.csv say the same");
}
