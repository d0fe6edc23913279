//! `launcher export` writes files other tools read as the launcher's own network: numpy
//! over the safetensors file (as the README's snippet reads it) and onnxruntime over the
//! ONNX file give the Q-values of `launcher eval`'s network on 1,000 observations, to
//! 1e-5, and the same greedy actions; plain and duelling networks, and two that read the
//! temperature task's countdown one-hot (its scaled value kept or not).

use std::path::Path;
use std::process::Command;

use integration_tests::{launcher_binary, python_with};
use rand::RngExt;

fn launcher(args: &[&str]) {
    let output = Command::new(launcher_binary()).args(args).output().unwrap();
    assert!(output.status.success(), "{args:?}: {}", String::from_utf8_lossy(&output.stderr));
}

/// Trains a small run into `run` (`args` added to its flags), then writes what its
/// network says of 1,000 observations drawn over the env's ranges (counts whole, where the
/// network reads one one-hot) into `expected`.
fn train_and_ask(run: &Path, args: &[&str], expected: &Path) {
    let run_str = run.to_str().unwrap();
    let small = ["--single-process", "--quiet", "--hidden", "16,8", "--validation-episodes", "0"];
    launcher(&[&small[..], args, &["--run-dir", run_str]].concat());
    let config = runtime::RunDir::open(run).config().unwrap();
    let spec = runtime::env_spec(config.env, &config.scenario).unwrap();
    let layout = config.network_layout(&spec);
    let mut q = runtime::load_model(&run.join("model.bin"), &layout).unwrap();
    let mut rng = envs::rng_from_seed(7);
    let (mut observations, mut values, mut greedy) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..1000 {
        let observation: Vec<f32> = (0..layout.inputs)
            .map(|k| {
                let x = layout.input_offset[k] + rng.random_range(-1.2f32..1.2) / layout.input_scale[k];
                if layout.one_hot.is_some_and(|one_hot| one_hot.input == k) { x.round() } else { x }
            })
            .collect();
        let mut row = vec![0.0; layout.actions];
        q.q_values(&observation, &mut row);
        greedy.push(q.greedy(&observation));
        observations.push(observation);
        values.push(row);
    }
    let json = serde_json::json!({"observations": observations, "q_values": values, "greedy": greedy});
    std::fs::write(expected, json.to_string()).unwrap();
}

#[test]
fn exported_networks_give_the_launchers_q_values_in_numpy_and_onnxruntime() {
    let Some(python) = python_with(&["numpy", "safetensors", "onnxruntime"]) else { return };
    let dir = tempfile::tempdir().unwrap();
    let mountaincar = ["--env", "mountaincar-v1", "--episodes", "15"];
    let cases = [
        ("plain", [&mountaincar[..], &["--network", "plain"]].concat()),
        ("dueling", [&mountaincar[..], &["--network", "dueling"]].concat()),
        (
            "one-hot",
            vec!["--env", "tempreg-v4.1", "--episodes", "3", "--observation-scaling", "one-hot-countdown"],
        ),
        (
            "one-hot-and-value",
            vec![
                "--env",
                "tempreg-v4.1",
                "--episodes",
                "3",
                "--observation-scaling",
                "one-hot-and-countdown",
            ],
        ),
    ];
    for (network, args) in cases {
        let run = dir.path().join(network);
        let expected = dir.path().join(format!("{network}.json"));
        train_and_ask(&run, &args, &expected);
        let (safetensors, onnx) =
            (dir.path().join(format!("{network}.safetensors")), dir.path().join(format!("{network}.onnx")));
        for (format, out) in [("safetensors", &safetensors), ("onnx", &onnx)] {
            launcher(&["export", run.to_str().unwrap(), "--format", format, "--out", out.to_str().unwrap()]);
        }
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/python/check_export.py");
        let output =
            Command::new(&python).arg(script).args([&expected, &safetensors, &onnx]).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "{network}: {stderr}");
        eprintln!("{network}: {}", String::from_utf8_lossy(&output.stdout));
    }
}

#[test]
fn export_refuses_a_directory_without_a_finished_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("model.onnx");
    let output = Command::new(launcher_binary())
        .args(["export", dir.path().to_str().unwrap(), "--format", "onnx", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("config.toml"));
    assert!(!out.exists());
}
