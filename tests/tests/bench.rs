//! `launcher bench --quick` and `--scaling --quick`: every stage runs, the JSON holds what
//! the table shows, the scaling figures are drawn, and bad output paths are refused before
//! any run. Timings are never checked here; the benchmark's numbers live in docs/perf/README.md.

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

use integration_tests::launcher_binary;
use serde_json::Value;

/// Runs `launcher bench ARGS --json JSON`, which must succeed: its table and its JSON.
fn bench(args: &[&OsStr], json: &Path) -> (String, Value) {
    let output = Command::new(launcher_binary())
        .arg("bench")
        .args(args)
        .arg("--json")
        .arg(json)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("the launcher runs");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(output.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&output.stderr));
    let report = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    (stdout, report)
}

/// Runs `launcher bench ARGS`, which must be refused as a usage error before any run
/// starts: what it printed.
fn refused(args: &[&OsStr]) -> String {
    let output = Command::new(launcher_binary()).arg("bench").args(args).output().expect("the launcher runs");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(!stderr.contains("bench: "), "a run started: {stderr}");
    stderr
}

#[test]
fn the_quick_bench_runs_every_stage_and_writes_its_json() {
    let dir = tempfile::tempdir().unwrap();
    let (stdout, report) = bench(&["--quick".as_ref()], &dir.path().join("bench.json"));
    assert_eq!(report["quick"], true);
    assert!(report["machine"]["cores"].as_u64().unwrap() >= 1);
    assert!(!report["revision"].as_str().unwrap().is_empty());
    let stages = report["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 7);
    for stage in stages {
        let name = stage["name"].as_str().unwrap();
        assert!(stdout.contains(name), "the table lacks {name}");
        let runs = stage["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 1, "{name}");
        let run = &runs[0];
        let (steps, wall) = (run["env_steps"].as_f64().unwrap(), run["wall_seconds"].as_f64().unwrap());
        assert!(steps > 0.0 && wall > 0.0, "{name}: {run}");
        // One run: its rate is the median and the whole range.
        let rate = &stage["env_steps_per_second"];
        assert_eq!(rate["median"].as_f64().unwrap(), steps / wall, "{name}");
        assert_eq!(rate["min"], rate["median"]);
        assert_eq!(rate["max"], rate["median"]);
        // Only the replay-ratio-1 stages are set against the 300k-env-step target.
        match stage["seconds_per_300k_env_steps"]["median"].as_f64() {
            Some(per_target) => {
                assert!(name.contains("replay ratio 1"), "{name}");
                assert!((per_target - wall * 300_000.0 / steps).abs() < 1e-9 * per_target, "{name}");
            }
            None => assert!(name.contains("replay ratio 0"), "{name}"),
        }
    }
    // Replay ratio 1 stages make updates; replay ratio 0 ones let the actors run free.
    assert!(stages[0]["runs"][0]["updates"].as_u64().unwrap() > 0);
    assert!(stdout.contains("revision"));
    // The learner's CPU share is its process's CPU seconds over its wall seconds.
    for stage in stages {
        let run = &stage["runs"][0];
        let cpu = run["process_cpu_seconds"].as_f64().expect("Linux keeps schedstat");
        let share = stage["learner_cpu_share"]["median"].as_f64().unwrap();
        assert_eq!(share, cpu / run["wall_seconds"].as_f64().unwrap(), "{stage}");
        assert!(cpu > 0.0, "{stage}");
    }
    // The learner's time besides its updates, per update: its wall time less the
    // seconds its gradient steps took, which its summary.json counts.
    for stage in stages {
        let run = &stage["runs"][0];
        let (wall, updates) = (run["wall_seconds"].as_f64().unwrap(), run["updates"].as_f64().unwrap());
        let in_updates = run["update_seconds"].as_f64().unwrap();
        assert!((0.0..=wall).contains(&in_updates), "{stage}");
        let besides = &stage["besides_updates_us"]["median"];
        if updates > 0.0 {
            assert!(in_updates > 0.0, "{stage}");
            assert_eq!(besides.as_f64().unwrap(), (wall - in_updates) / updates * 1e6, "{stage}");
        } else {
            assert!(besides.is_null(), "{stage}");
        }
    }
    assert!(stdout.contains("learner µs per update besides it"), "{stdout}");
    // Each distributed replay-ratio-1 stage over the single process, run for run, printed.
    let single = &stages[0];
    let rate = |stage: &Value| stage["env_steps_per_second"]["median"].as_f64().unwrap();
    let against = report["distributed_over_single"].as_array().unwrap();
    assert_eq!(against.iter().map(|a| a["actors"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 2, 4]);
    for (a, stage) in against.iter().zip(&stages[1..4]) {
        assert!(stage["name"].as_str().unwrap().contains(&format!("{} actor", a["actors"])), "{stage}");
        assert_eq!(a["ratio"]["median"].as_f64().unwrap(), rate(stage) / rate(single));
        let line = format!("distributed over single process, replay ratio 1, {} actor", a["actors"]);
        assert!(stdout.contains(&line), "{stdout}");
    }
    // The single process on two update threads over one, run for run, printed.
    let two_threads = &stages[4];
    assert!(
        two_threads["command"].as_str().unwrap().contains("--single-process --update-threads 2"),
        "{two_threads}"
    );
    let ratio = report["two_update_threads_over_one"]["median"].as_f64().unwrap();
    assert_eq!(ratio, rate(two_threads) / rate(single));
    assert!(stdout.contains("single process on 2 update threads over 1, replay ratio 1: "), "{stdout}");
}

#[test]
fn a_json_path_that_cannot_be_written_is_refused_before_any_run() {
    let stderr = refused(&["--quick", "--json", "/nonexistent-dir/bench.json"].map(OsStr::new));
    assert!(stderr.contains("--json /nonexistent-dir/bench.json: cannot write there"), "{stderr}");
}

#[test]
fn the_quick_scaling_grid_runs_every_cell_and_draws_its_figure() {
    let dir = tempfile::tempdir().unwrap();
    let figures = dir.path().join("figures");
    let args = ["--scaling".as_ref(), "--quick".as_ref(), "--figures".as_ref(), figures.as_os_str()];
    let (_, report) = bench(&args, &dir.path().join("scaling.json"));
    assert_eq!(report["scaling"], true);
    let names: Vec<&str> =
        report["stages"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    let mut expected = Vec::new();
    for actors in ["1 actor", "2 actors", "4 actors"] {
        for envs in ["1 env", "8 envs", "64 envs"] {
            expected.push(format!("replay ratio 0, {actors} × {envs}"));
        }
    }
    assert_eq!(names, expected);
    for (k, stage) in report["stages"].as_array().unwrap().iter().enumerate() {
        let (actors, envs) = ([1, 2, 4][k / 3], [1, 8, 64][k % 3]);
        assert_eq!(stage["grid"]["actors"], actors);
        assert_eq!(stage["grid"]["envs_per_actor"], envs);
        let command = stage["command"].as_str().unwrap();
        assert!(
            command.contains(&format!("--actors {actors} --replay-ratio 0 --envs-per-actor {envs} ")),
            "{command}"
        );
        assert!(stage["env_steps_per_second"]["median"].as_f64().unwrap() > 0.0, "{stage}");
    }
    for name in [
        "scaling-actors-envs.png",
        "scaling-actors-envs.svg",
        "scaling-actors-envs-updates.png",
        "scaling-actors-envs-updates.svg",
    ] {
        let figure = figures.join(name);
        let size = std::fs::metadata(&figure).map_or(0, |m| m.len());
        assert!(size > 1000, "{} has {size} bytes", figure.display());
    }
    let svg = std::fs::read_to_string(figures.join("scaling-actors-envs.svg")).unwrap();
    assert!(svg.contains("envs per actor") && svg.contains("4 actors"));
    let svg = std::fs::read_to_string(figures.join("scaling-actors-envs-updates.svg")).unwrap();
    assert!(svg.contains("updates/s"));
}

#[test]
fn figures_without_the_scaling_grid_are_refused() {
    let stderr = refused(&["--quick", "--figures", "somewhere"].map(OsStr::new));
    assert!(stderr.contains("--scaling"), "{stderr}");
}

#[test]
fn a_figures_directory_that_cannot_be_written_is_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let stderr = refused(&["--scaling".as_ref(), "--quick".as_ref(), "--figures".as_ref(), file.as_os_str()]);
    assert!(stderr.contains(&format!("--figures {}: cannot make it", file.display())), "{stderr}");
}
