//! The temperature analyses of `bench/` (docs/results, gaps 1 and 2) read a trained run's
//! greedy `launcher rollout` episodes: `tempreg_return_parts.py` splits each V4.1 return
//! into its bonus, energy and band parts and refuses a step whose reward is not their sum,
//! so a change to the reward or to rollout's lines fails here; `tempreg_energy.py`
//! measures the energy spent against the open window.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use integration_tests::{launcher_binary, python_with};

/// The repository's `bench/SCRIPT`.
fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../bench").join(name)
}

/// A small single-process run of `env` into `run`.
fn train(env: &str, run: &Path) {
    let output = Command::new(launcher_binary())
        .args(["--single-process", "--quiet", "--env", env, "--episodes", "2", "--hidden", "16,8"])
        .args(["--validation-episodes", "0", "--run-dir", run.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

fn run_script(python: &Path, name: &str, args: &[&str]) -> Output {
    let launcher = launcher_binary();
    Command::new(python)
        .arg(script(name))
        .args(["--launcher", launcher.to_str().unwrap()])
        .args(args)
        .output()
        .unwrap()
}

/// The CSV rows of a script's stdout, each a map from the header's names.
fn rows(output: &Output) -> Vec<std::collections::HashMap<String, String>> {
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    csv_rows(&String::from_utf8(output.stdout.clone()).unwrap())
}

/// The rows of a CSV text, each a map from the header's names.
fn csv_rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_owned).collect();
    lines.map(|line| header.iter().cloned().zip(line.split(',').map(str::to_owned)).collect()).collect()
}

/// The Python to run the scripts with, and a small V4.1 run (in a directory that lives as
/// long as the returned guard) for them to read.
fn python_and_a_v41_run() -> Option<(PathBuf, tempfile::TempDir, PathBuf)> {
    let python = python_with(&[])?;
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("v41");
    train("tempreg-v4.1", &run);
    Some((python, dir, run))
}

fn number(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row[key].parse().unwrap_or_else(|e| panic!("{key} = {:?}: {e}", row[key]))
}

#[test]
fn the_return_parts_add_up_and_the_published_agents_return_follows_its_figures() {
    let Some((python, dir, run)) = python_and_a_v41_run() else { return };
    let output = run_script(&python, "tempreg_return_parts.py", &["--episodes", "3", run.to_str().unwrap()]);
    let rows = rows(&output);
    let (ours, published): (Vec<_>, Vec<_>) =
        rows.iter().partition(|r| r["configuration"] != "published V4.1 agent");
    assert_eq!(ours.len(), 1, "{rows:?}");
    let r = ours[0];
    let sum = number(r, "bonus") + number(r, "energy") + number(r, "band");
    assert!((number(r, "return") - sum).abs() < 1e-3, "{r:?}");
    assert!((0.0..=1.0).contains(&number(r, "control_score")) && number(r, "band") <= 0.0, "{r:?}");
    // Three mean distances, three 1° shares; at each distance a higher share earns more.
    assert_eq!(published.len(), 9, "{rows:?}");
    let returns: Vec<f64> = published.iter().map(|r| number(r, "return")).collect();
    for by_distance in returns.chunks(3) {
        assert!(by_distance[0] < by_distance[1] && by_distance[1] < by_distance[2], "{returns:?}");
    }

    // A V4.0 run has no such parts, and says so.
    let v40 = dir.path().join("v40");
    train("tempreg-v4.0", &v40);
    let output = run_script(&python, "tempreg_return_parts.py", &["--episodes", "1", v40.to_str().unwrap()]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("the parts are V4.1's"));
}

#[test]
fn the_energy_against_the_window_is_a_part_of_the_energy() {
    let Some((python, _dir, run)) = python_and_a_v41_run() else { return };
    let output = run_script(
        &python,
        "tempreg_energy.py",
        &["--episodes", "2", "--scenarios", "standard,fast-small", run.to_str().unwrap()],
    );
    let rows = rows(&output);
    // One row per scenario, then the configuration's mean and standard deviation of each.
    assert_eq!(rows.len(), 2 + 2 * 2, "{rows:?}");
    for r in rows.iter().filter(|r| r["run"] == "v41") {
        let (energy, against) = (number(r, "energy_per_step"), number(r, "energy_against_window"));
        assert!((0.0..=1.0).contains(&energy) && (0.0..=energy).contains(&against), "{r:?}");
        let components = 0.5 * (number(r, "heater") + number(r, "cooler"));
        assert!((components - energy).abs() < 1e-3, "{r:?}");
    }
}

#[test]
fn the_validation_reach_counts_the_validations_that_score_the_published_pair() {
    let Some(python) = python_with(&[]) else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = |path: &str, env: &str, learning_rate: &str, rows: &[(u32, f64, f64)]| {
        let folder = dir.path().join(path);
        std::fs::create_dir_all(&folder).unwrap();
        let config = format!("env = \"{env}\"\n\n[learner]\nlearning_rate = {learning_rate}\n");
        std::fs::write(folder.join("config.toml"), config).unwrap();
        let mut csv = String::from("episode,mean_reward,control_score,preheat_score\n");
        for (episode, control, preheat) in rows {
            csv.push_str(&format!("{episode},-100.5,{control},{preheat}\n"));
        }
        std::fs::write(folder.join("validation.csv"), csv).unwrap();
    };
    // V4.1's pair is 58% / 52%, with a margin of 2 points.
    run("a/v41/seed-1", "tempreg-v4.1", "0.00025", &[(50, 0.59, 0.53), (100, 0.57, 0.51), (150, 0.60, 0.40)]);
    run("a/v41/seed-2", "tempreg-v4.1", "0.00025", &[(50, 0.55, 0.60)]);
    // The same run in another experiment, and a longer run that extends it, add only the
    // longer one's last validation.
    run("d/v41/seed-1", "tempreg-v4.1", "0.00025", &[(50, 0.59, 0.53), (100, 0.57, 0.51)]);
    run(
        "e/v41/seed-1",
        "tempreg-v4.1",
        "0.00025",
        &[(50, 0.59, 0.53), (100, 0.57, 0.51), (150, 0.60, 0.40), (200, 0.58, 0.52)],
    );
    // Another learning rate (the base preset's) is not read.
    run("b/v41/seed-1", "tempreg-v4.1", "0.0001", &[(50, 0.70, 0.70)]);
    run("c/v40/seed-1", "tempreg-v4.0", "0.00025", &[(50, 0.52, 0.67)]);
    let output =
        Command::new(&python).arg(script("tempreg_validation_reach.py")).arg(dir.path()).output().unwrap();
    let rows = rows(&output);
    let by_env = |env: &str| rows.iter().find(|r| r["env"] == env).unwrap_or_else(|| panic!("{rows:?}"));
    let v41 = by_env("tempreg-v4.1");
    assert_eq!(
        ["runs", "validations", "both_published", "both_within_margin"].map(|k| number(v41, k)),
        [2.0, 5.0, 2.0, 3.0],
        "{v41:?}"
    );
    assert!(v41["best_within_margin"].starts_with("e/v41/seed-1 at 50: 59.0% / 53.0%"), "{v41:?}");
    let v40 = by_env("tempreg-v4.0");
    assert_eq!(["both_published", "both_within_margin"].map(|k| number(v40, k)), [0.0, 1.0], "{v40:?}");
}

/// `band_by_countdown.py` counts each step of the standard scenario once, by the countdown
/// it was taken at, for the planner and for V4.1 and V4.2 runs alike (the same observations
/// and dynamics), averages a configuration's `seed-N` agents in its summary, and refuses a
/// MountainCar run by name.
#[test]
fn the_band_by_countdown_counts_every_step_once_and_averages_the_seeds() {
    let Some(python) = python_with(&[]) else { return };
    let dir = tempfile::tempdir().unwrap();
    let (first, second, v42) =
        (dir.path().join("v41/seed-1"), dir.path().join("v41/seed-2"), dir.path().join("v42"));
    train("tempreg-v4.1", &first);
    train("tempreg-v4.1", &second);
    train("tempreg-v4.2", &v42);
    let summary = dir.path().join("summary.csv");
    let agents = [first.to_str().unwrap(), second.to_str().unwrap(), v42.to_str().unwrap()];
    let mut args = vec!["--episodes", "1", "--summary", summary.to_str().unwrap(), "planner"];
    args.extend(agents);
    let counted = rows(&run_script(&python, "band_by_countdown.py", &args));
    for agent in ["planner"].iter().chain(&agents) {
        let of_agent: Vec<_> = counted.iter().filter(|r| r["agent"] == *agent).collect();
        // One standard episode: 288 steps, 12 intervals of 24 steps each.
        assert_eq!(of_agent.iter().map(|r| number(r, "steps")).sum::<f64>(), 288.0, "{agent}");
        let mut by_countdown = std::collections::BTreeMap::new();
        for r in &of_agent {
            *by_countdown.entry(number(r, "countdown") as u32).or_insert(0.0) += number(r, "steps");
        }
        assert_eq!(by_countdown, (1..=24).map(|c| (c, 12.0)).collect(), "{agent}");
        for r in &of_agent {
            for key in ["in_band", "near_miss"] {
                assert!((0.0..=1.0).contains(&number(r, key)), "{r:?}");
            }
            // Only a switch step scores the preheating.
            assert_eq!(r["preheated"].is_empty(), r["countdown"] != "1", "{r:?}");
        }
    }
    let text = std::fs::read_to_string(&summary).unwrap();
    let summarised = csv_rows(&text);
    let of = |agent: &Path| {
        let agent = agent.to_str().unwrap();
        summarised.iter().find(|r| r["agent"] == agent).unwrap_or_else(|| panic!("{agent}: {text}"))
    };
    let configuration = of(&dir.path().join("v41"));
    assert_eq!(configuration["agents"], "2", "{text}");
    let mean = 0.5 * (number(of(&first), "control") + number(of(&second), "control"));
    assert!((number(configuration, "control") - mean).abs() < 1e-3, "{text}");
    assert_eq!(summarised.len(), 5, "planner, three agents and one configuration: {text}");

    let mountain_car = dir.path().join("mcv1");
    train("mountaincar-v1", &mountain_car);
    let output =
        run_script(&python, "band_by_countdown.py", &["--episodes", "1", mountain_car.to_str().unwrap()]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("was trained on mountaincar-v1"), "{output:?}");
}
