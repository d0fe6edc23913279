//! The command line as a user meets it: output formats, and errors with exit code 2.

use std::path::Path;
use std::process::{Command, Output};

use envs::{Env, EnvId, EnvSpec, MountainCar, MountainCarReward, MountainCarScenario};
use serde_json::Value;

fn launcher(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_launcher")).args(args).output().expect("launcher runs")
}

fn stdout_lines(output: &Output) -> Vec<Value> {
    assert!(output.status.success(), "stderr: {}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn mountaincar_rollout_prints_exact_states() {
    for start in [["--start", "-0.5,0"], ["--start=-0.5,0", "--scenario=standard"]] {
        let mut args = vec!["rollout", "--env", "mountaincar-v2"];
        args.extend(start);
        args.extend(["--actions", "2,0,1,2"]);
        let output = launcher(&args);
        let lines = stdout_lines(&output);
        assert_eq!(lines.len(), 4);
        let first_line = String::from_utf8_lossy(&output.stdout).lines().next().unwrap().to_owned();
        let keys = [
            "\"t\":",
            "\"obs\":",
            "\"action\":",
            "\"reward\":",
            "\"next_obs\":",
            "\"terminated\":",
            "\"truncated\":",
        ];
        let positions: Vec<usize> = keys.iter().map(|k| first_line.find(k).expect(k)).collect();
        assert!(positions.is_sorted() && positions[0] == 1, "key order of {first_line}");
        let mut env = MountainCar::new(MountainCarScenario::Standard.params(), MountainCarReward::V2, 0);
        env.reset_to(-0.5, 0.0).unwrap();
        for (t, (line, action)) in lines.iter().zip([2, 0, 1, 2]).enumerate() {
            assert_eq!(line.as_object().unwrap().len(), keys.len());
            let (x, v) = env.state();
            assert_eq!(numbers(&line["obs"]), [x, v]);
            let step = env.step(action);
            let (x, v) = env.state();
            assert_eq!(line["t"], t);
            assert_eq!(line["action"], action);
            assert_eq!(numbers(&line["next_obs"]), [x, v], "full f64 precision");
            assert_eq!(line["reward"].as_f64().unwrap(), step.reward);
            assert_eq!(line["terminated"], false);
            assert_eq!(line["truncated"], false);
        }
    }
}

#[test]
fn rollout_stops_when_the_episode_ends() {
    let output =
        launcher(&["rollout", "--env", "mountaincar-v1", "--start", "0.49,0.02", "--actions", "2,2,2"]);
    let lines = stdout_lines(&output);
    assert_eq!(lines.len(), 1);
    assert_eq!(lines[0]["terminated"], true);
    assert!(String::from_utf8_lossy(&output.stderr).contains("2 remaining actions were not taken"));
}

#[test]
fn tempreg_rollout_comes_from_the_seed() {
    let args = ["rollout", "--env", "tempreg-v4.1", "--seed", "3", "--actions", "4,5,0"];
    let first = stdout_lines(&launcher(&args));
    assert_eq!(first, stdout_lines(&launcher(&args)), "same seed, same rollout");
    let env = EnvSpec::standard(EnvId::TempRegV41).build(3);
    let mut obs = [0.0; 9];
    env.observe_exact(&mut obs);
    assert_eq!(numbers(&first[0]["obs"]), obs);
    assert_eq!(numbers(&first[0]["obs"])[5], 24.0);
    let after = numbers(&first[1]["next_obs"]);
    assert_eq!(after[5], 22.0, "countdown");
    assert_eq!(after[6..], [1.0, 0.0, 1.0], "flags are the bits of action 5");
    assert!(first[0].get("q").is_none(), "actions given, no network's values");
    let other =
        stdout_lines(&launcher(&["rollout", "--env", "tempreg-v4.1", "--seed", "4", "--actions", "0"]));
    assert_ne!(other[0]["obs"], first[0]["obs"]);
}

/// A fixed policy's episodes, step by step: the planner's lines carry its value of every
/// action, the action the first of the best; a rule-following policy's carry none; the
/// same seed gives the same lines, episode k the env `--seed` + k draws.
#[test]
fn tempreg_rollout_of_a_fixed_policy() {
    let args = ["rollout", "--env", "tempreg-v4.1", "--policy", "planner", "--episodes", "2", "--seed", "5"];
    let steps = stdout_lines(&launcher(&args));
    assert_eq!(steps, stdout_lines(&launcher(&args)), "same seed, same rollout");
    assert_eq!(steps.len(), 2 * 288);
    assert_eq!((steps[0]["episode"].as_u64(), steps[288]["episode"].as_u64()), (Some(0), Some(1)));
    let (mut env, mut obs) = (EnvSpec::standard(EnvId::TempRegV41).build(0), [0.0; 9]);
    env.reseed(6);
    env.reset();
    env.observe_exact(&mut obs);
    assert_eq!(numbers(&steps[288]["obs"]), obs, "episode 1 is seed 6's");
    for step in &steps {
        let q = numbers(&step["q"]);
        assert_eq!(q.len(), 8, "{step}");
        let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(q.iter().position(|&v| v == best), step["action"].as_u64().map(|a| a as usize), "{step}");
    }
    // Told SPEC's discount it plans as by default; told another, it values the actions otherwise.
    let one = ["rollout", "--env", "tempreg-v4.1", "--policy", "planner", "--seed", "5"];
    assert_eq!(stdout_lines(&launcher(&[&one[..], &["--gamma", "0.99"]].concat())), steps[..288]);
    let myopic = stdout_lines(&launcher(&[&one[..], &["--gamma", "0"]].concat()));
    assert_ne!(numbers(&myopic[0]["q"]), numbers(&steps[0]["q"]));
    let thermostat = stdout_lines(&launcher(&["rollout", "--env", "tempreg-v4.0", "--policy", "thermostat"]));
    assert_eq!(thermostat.len(), 288);
    assert!(thermostat.iter().all(|step| step.get("q").is_none()), "a rule has no values");
}

#[test]
fn eval_json_has_the_mountaincar_keys() {
    let args = ["eval", "--env", "mountaincar-v1", "--policy", "energy-pump", "--episodes", "200", "--json"];
    let lines = stdout_lines(&launcher(&args));
    assert_eq!(lines.len(), 1);
    let r = &lines[0];
    assert_eq!(r["episodes"], 200);
    assert_eq!(r["success_rate"], 1.0);
    let mean = r["mean_reward"].as_f64().unwrap();
    assert!((-200.0..-80.0).contains(&mean), "{mean}");
    assert_eq!(r["buckets"].as_array().unwrap().len(), 4);
    let in_buckets: u64 =
        r["buckets"].as_array().unwrap().iter().map(|b| b["episodes"].as_u64().unwrap()).sum();
    assert_eq!(in_buckets, 200);
}

#[test]
fn eval_json_has_the_temperature_keys_as_fractions() {
    let args = ["eval", "--env", "tempreg-v4.0", "--scenario", "fast-small", "--policy", "random"];
    let lines = stdout_lines(&launcher(&[&args[..], &["--episodes", "20", "--json"]].concat()));
    let r = &lines[0];
    assert_eq!(r["episodes"], 20);
    assert_eq!(r["scenario"], "fast-small");
    let keys = [
        "control_score",
        "control_score_shown_target",
        "preheat_score",
        "preheat_score_1deg",
        "heater",
        "cooler",
        "window",
        "energy_per_step",
    ];
    for key in keys {
        let share = r[key].as_f64().unwrap_or_else(|| panic!("{key} missing"));
        assert!((0.0..=1.0).contains(&share), "{key} = {share}");
    }
    // A random policy switches each component on about half the time.
    assert!((r["heater"].as_f64().unwrap() - 0.5).abs() < 0.05);
}

/// A fixed policy is evaluated under V4.1 with one of its terms left out: the JSON names
/// the ablation, a policy that does not follow the reward scores the same and earns less
/// (without the +20) or the same less its energy term (without the energy term).
#[test]
fn eval_of_a_fixed_policy_under_v41_without_a_term() {
    let eval = |terms: &[&str]| {
        let args = ["eval", "--env", "tempreg-v4.1", "--policy", "preheat-thermostat", "--episodes", "20"];
        stdout_lines(&launcher(&[&args[..], terms, &["--json"]].concat())).remove(0)
    };
    let all = eval(&[]);
    assert!(all.get("v41_terms").is_none(), "{all}");
    let (no_energy, no_bonus) =
        (eval(&["--v41-terms", "without-energy"]), eval(&["--v41-terms", "without-bonus"]));
    assert_eq!(
        (&no_energy["v41_terms"], &no_bonus["v41_terms"]),
        (&"without-energy".into(), &"without-bonus".into())
    );
    let score = |r: &serde_json::Value, key: &str| r[key].as_f64().unwrap();
    for key in ["control_score", "preheat_score_1deg", "heater", "cooler", "window"] {
        assert_eq!(score(&all, key), score(&no_energy, key), "{key}");
        assert_eq!(score(&all, key), score(&no_bonus, key), "{key}");
    }
    // The energy term of a step is 0.5 for the window less 0.5 per heater and cooler, which
    // is the energy per step; a standard episode has 288 steps.
    let energy = 288.0 * (0.5 * score(&all, "window") - score(&all, "energy_per_step"));
    let returns = |r: &serde_json::Value| score(r, "mean_training_reward");
    assert!((returns(&all) - returns(&no_energy) - energy).abs() < 1e-6, "{all} {no_energy}");
    // The preheating thermostat meets most switches within 1°: the +20 is a large part of its return.
    assert!(returns(&no_bonus) < returns(&all) - 100.0, "{all} {no_bonus}");
}

/// A fixed policy plays episodes that start at their first target when told: the JSON
/// names the rule, and a thermostat, outside the band in SPEC's start's first steps,
/// holds it more of the episode.
#[test]
fn eval_of_a_fixed_policy_from_the_first_target() {
    let eval = |extra: &[&str]| {
        let args = ["eval", "--env", "tempreg-v4.1", "--policy", "thermostat", "--episodes", "20", "--json"];
        stdout_lines(&launcher(&[&args[..], extra].concat())).remove(0)
    };
    let (spec, at_target) = (eval(&[]), eval(&["--inside-start", "first-target"]));
    assert!(spec.get("inside_start").is_none(), "{spec}");
    assert_eq!(at_target["inside_start"], "first-target", "{at_target}");
    let control = |r: &serde_json::Value| r["control_score"].as_f64().unwrap();
    assert!(control(&at_target) > control(&spec), "{at_target} {spec}");
}

/// The planner plans at SPEC's discount unless told another, and says which it planned
/// at; a myopic one (γ 0) does not look ahead to the +20 and meets fewer switches.
#[test]
fn eval_of_the_planner_at_another_discount() {
    let eval = |extra: &[&str]| {
        let args = ["eval", "--env", "tempreg-v4.1", "--policy", "planner", "--episodes", "5", "--json"];
        stdout_lines(&launcher(&[&args[..], extra].concat())).remove(0)
    };
    let (spec, told_spec, myopic) = (eval(&[]), eval(&["--gamma", "0.99"]), eval(&["--gamma", "0"]));
    assert_eq!(spec["gamma"], 0.99, "{spec}");
    assert_eq!(spec, told_spec);
    assert_eq!(myopic["gamma"], 0.0, "{myopic}");
    let met = |r: &serde_json::Value| r["preheat_score_1deg"].as_f64().unwrap();
    assert!(met(&myopic) < met(&spec), "{myopic} {spec}");
    let thermostat = ["eval", "--env", "tempreg-v4.1", "--policy", "thermostat", "--episodes", "2", "--json"];
    assert!(stdout_lines(&launcher(&thermostat)).remove(0).get("gamma").is_none());
}

#[test]
fn eval_table_and_the_main_job() {
    let output = launcher(&[
        "eval",
        "--env",
        "mountaincar-v2",
        "--scenario",
        "steep",
        "--policy",
        "random",
        "--episodes",
        "10",
    ]);
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(output.status.success());
    assert!(text.contains("mountaincar-v2/steep") && text.contains("mean reward (MCV1)"), "{text}");
}

#[test]
fn the_main_job_trains_and_writes_a_complete_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_arg = run.to_str().unwrap();
    let output = launcher(&[
        "--actors",
        "2",
        "--env",
        "tempreg-v4.1",
        "--episodes",
        "4",
        "--batch-size",
        "32",
        "--memory-size",
        "2000",
        "--validation-interval",
        "2",
        "--validation-episodes",
        "3",
        "--run-dir",
        run_arg,
        "--quiet",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("with 2 actor processes"), "{stderr}");
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), run_arg);
    for file in ["config.toml", "validation.csv", "checkpoint.bin", "model.bin", "summary.json"] {
        assert!(run.join(file).metadata().is_ok_and(|m| m.len() > 0), "{file} missing or empty");
    }
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("actors = 2") && config.contains("batch_size = 32"), "{config}");
    let log = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines.len(), 3, "header and two validation points: {log}");
    assert!(lines[0].starts_with("episode,env_steps,updates,epsilon"));
    assert!(lines[1].starts_with("2,") && lines[2].starts_with("4,"), "{log}");

    // The trained model evaluates greedily, on any scenario of its env.
    let output = launcher(&["eval", "--model", run_arg, "--scenario", "hot", "--episodes", "5", "--json"]);
    let r = &stdout_lines(&output)[0];
    assert_eq!(
        (r["env"].as_str(), r["scenario"].as_str(), r["policy"].as_str()),
        (Some("tempreg-v4.1"), Some("hot"), Some("greedy"))
    );
    assert!(r["control_score"].as_f64().is_some() && r["episodes"] == 5);

    // Its greedy episodes, step by step: a day of 288 steps each, ending truncated, each
    // step with the network's Q-values, the action taken the first of the best.
    let output =
        launcher(&["rollout", "--env", "tempreg-v4.1", "--model", run_arg, "--episodes", "2", "--seed", "4"]);
    let steps = stdout_lines(&output);
    assert_eq!(steps.len(), 2 * 288);
    assert_eq!((steps[0]["episode"].as_u64(), steps[288]["episode"].as_u64()), (Some(0), Some(1)));
    assert!(steps[287]["truncated"] == true && steps[575]["t"] == 287);
    for step in &steps {
        let q = numbers(&step["q"]);
        assert_eq!(q.len(), 8, "{step}");
        let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(q.iter().position(|&v| v == best), step["action"].as_u64().map(|a| a as usize), "{step}");
    }

    // A second run into the same directory is refused before it starts, and so is
    // resuming a finished run.
    let output = launcher(&["--env", "tempreg-v4.1", "--episodes", "1", "--run-dir", run_arg, "--quiet"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("it holds a run already"));
    let output = launcher(&["--resume", run_arg]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("the run finished"));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--extend"), "names the way on");
}

/// A decaying step size and a rising discount go from the flags into the run's config
/// and the learner: the scalars log Adam's rate falling and γ rising along their
/// schedules (every 1,000 updates).
#[test]
fn a_decaying_learning_rate_and_a_rising_discount_are_logged_as_they_go() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let output = launcher(&[
        "--single-process",
        "--env",
        "tempreg-v4.1",
        "--episodes",
        "8",
        "--batch-size",
        "32",
        "--memory-size",
        "4000",
        "--validation-episodes",
        "0",
        "--lr",
        "0.01",
        "--lr-decay-updates",
        "2000",
        "--lr-final",
        "0.002",
        "--gamma",
        "0.9",
        "--gamma-rise-updates",
        "2000",
        "--gamma-final",
        "0.99",
        "--run-dir",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        config.contains("learning_rate_decay_updates = 2000")
            && config.contains("learning_rate_final = 0.002")
            && config.contains("gamma_rise_updates = 2000")
            && config.contains("gamma_final = 0.99"),
        "{config}"
    );
    let scalars = std::fs::read_to_string(run.join("scalars.csv")).unwrap();
    let logged = |tag: &str| -> Vec<f64> {
        scalars
            .lines()
            .filter_map(|line| match line.split(',').collect::<Vec<_>>()[..] {
                [_, _, logged, value] if logged == tag => Some(value.parse().unwrap()),
                _ => None,
            })
            .collect()
    };
    // 8 days of 288 steps make 2,304 transitions and, from the 32nd, 2,272 updates: the
    // rate is logged after 1,000 (halfway down) and 2,000 (at the end of the decay).
    let rates = logged("charts/learning_rate");
    assert!(rates.len() >= 2, "{scalars}");
    assert!((rates[0] - 0.006).abs() < 1e-9, "{rates:?}");
    assert!(rates[1..].iter().all(|&rate| rate == 0.002), "{rates:?}");
    // Halfway, the horizon is the geometric mean of 10 and 100 steps.
    let gammas = logged("charts/gamma");
    assert_eq!(gammas.len(), rates.len(), "{scalars}");
    // The scalars hold f32s.
    assert!((gammas[0] - (1.0 - 1.0 / 1000f64.sqrt())).abs() < 1e-6, "{gammas:?}");
    assert!(gammas[1..].iter().all(|&gamma| gamma == 0.99), "{gammas:?}");
}

/// Every file of the run directory `run`, by name, with its bytes.
fn files_of(run: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    walk(run)
        .into_iter()
        .map(|path| (path.strip_prefix(run).unwrap().display().to_string(), std::fs::read(&path).unwrap()))
        .collect()
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .flat_map(|path| if path.is_dir() { walk(&path) } else { vec![path] })
        .collect()
}

/// `--extend` trains a finished run on in a new directory that starts as its copy: the
/// finished run's files stay byte for byte, the new run's validation log begins with its
/// rows, and bad requests are refused before anything is written.
#[test]
fn extend_trains_a_finished_run_on_in_a_new_directory() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_arg = run.to_str().unwrap();
    let train = [
        "--single-process",
        "--env",
        "tempreg-v4.1",
        "--episodes",
        "2",
        "--batch-size",
        "32",
        "--memory-size",
        "2000",
        "--validation-interval",
        "1",
        "--validation-episodes",
        "2",
        "--quiet",
    ];
    let mut args = train.to_vec();
    args.extend(["--run-dir", run_arg]);
    assert!(launcher(&args).status.success());
    let finished = files_of(&run);

    let output = launcher(&["--extend", run_arg, "--episodes", "4", "--single-process", "--quiet"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("extending"), "{stderr}");
    let longer = dir.path().join("run-to-4");
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), longer.to_str().unwrap());
    assert_eq!(files_of(&run), finished, "the finished run is only read");
    let summary: Value =
        serde_json::from_slice(&std::fs::read(longer.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 4);
    // The last checkpoint was saved before its validation, which the new run does again:
    // the same figures, another wall time (the fifth column).
    let measured = |text: &str| -> Vec<String> {
        let without_time =
            |line: &str| line.split(',').enumerate().filter(|&(i, _)| i != 4).map(|(_, f)| f).collect();
        text.lines().map(without_time).collect()
    };
    let log = std::fs::read_to_string(longer.join("validation.csv")).unwrap();
    let earlier = measured(std::str::from_utf8(&finished["validation.csv"]).unwrap());
    assert_eq!(measured(&log)[..earlier.len()], earlier, "{log}");
    assert_eq!(log.lines().count(), 5, "header and four validation points: {log}");
    assert!(std::fs::read_to_string(longer.join("config.toml")).unwrap().contains("episodes = 4"));
    let longer_files = files_of(&longer);
    assert!(
        longer_files.keys().any(|name| name.starts_with("tb/events.out.tfevents.")),
        "{:?}",
        longer_files.keys()
    );
    for file in ["model.bin", "best.bin", "checkpoint.bin", "scalars.csv"] {
        assert!(longer_files.contains_key(file), "{file} missing");
    }

    // Refused, with nothing written: no larger budget, a directory that holds a run, a
    // run that has not finished, a directory that holds none, a training flag, --resume
    // beside it, no budget at all; and --resume, which keeps its run's directory, with
    // --run-dir.
    let not_finished = dir.path().join("not-finished");
    std::fs::create_dir(&not_finished).unwrap();
    std::fs::write(not_finished.join("config.toml"), &finished["config.toml"]).unwrap();
    let longer_arg = longer.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--extend", run_arg, "--episodes", "2"], "not more than the 2"),
        (&["--extend", run_arg, "--episodes", "6", "--run-dir", longer_arg], "holds a run already"),
        (&["--extend", not_finished.to_str().unwrap(), "--episodes", "6"], "--resume"),
        (&["--extend", dir.path().to_str().unwrap(), "--episodes", "6"], "it holds no run"),
        (&["--extend", run_arg, "--episodes", "6", "--seed", "3"], "--seed"),
        (&["--extend", run_arg, "--episodes", "6", "--resume", run_arg], "--resume"),
        (&["--resume", run_arg, "--run-dir", longer_arg], "--run-dir"),
        (&["--extend", run_arg], "--episodes"),
    ];
    for (args, expected) in cases {
        let output = launcher(args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: expected '{expected}' in {stderr}");
    }
    assert!(!dir.path().join("run-to-6").exists(), "a refusal made a directory");
    assert_eq!(files_of(&longer), longer_files);
    assert_eq!(files_of(&run), finished);
}

/// Every bad value of the main job fails before any work, with exit code 2, a message
/// naming the field and what it may be, and no run directory left behind.
#[test]
fn bad_training_input_fails_before_a_run_directory_exists() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_owned()
    };
    let malformed = file("malformed.toml", "learning_rate = = 1\n");
    let unknown_key = file("unknown.toml", "learning_rat = 0.001\n");
    let wrong_type = file("type.toml", "[learner]\nbatch_size = \"big\"\n");
    let bad_value = file("value.toml", "[learner]\ngamma = 1.5\n");
    let under_a_file = format!("{}/run", file("plain-file", ""));
    let unfinished = dir.path().join("unfinished");
    std::fs::create_dir(&unfinished).unwrap();
    std::fs::write(unfinished.join("config.toml"), "").unwrap();
    let unfinished = unfinished.to_str().unwrap().to_owned();
    // A run that never validated has no checkpoint; without its summary it looks unfinished.
    let no_checkpoint = dir.path().join("no-checkpoint");
    let no_checkpoint = no_checkpoint.to_str().unwrap().to_owned();
    let quick =
        ["--env", "mountaincar-v1", "--episodes", "1", "--validation-episodes", "0", "--single-process"];
    assert!(launcher(&[&quick[..], &["--quiet", "--run-dir", &no_checkpoint]].concat()).status.success());
    std::fs::remove_file(Path::new(&no_checkpoint).join("summary.json")).unwrap();

    // A directory of other things, and a symbolic link to it: never written into.
    let not_empty = dir.path().join("not-empty");
    std::fs::create_dir(&not_empty).unwrap();
    std::fs::write(not_empty.join("notes.txt"), "mine").unwrap();
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&not_empty, &link).unwrap();
    let (not_empty, link) = (not_empty.to_str().unwrap().to_owned(), link.to_str().unwrap().to_owned());

    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--env", "cartpole"], "cartpole"),
        (vec!["--env", "mountaincar-v1", "--scenario", "hot"], "unknown scenario 'hot'"),
        (vec!["--algo", "sarsa"], "[possible values: dqn, ddqn, dueling, per]"),
        (vec!["--loss", "l1"], "[possible values: mse, huber]"),
        (vec!["--actors", "0"], "actors must be at least 1 when remote_actors is 0"),
        (vec!["--remote-actors", "2"], "only a listening learner fills: give --listen"),
        (vec!["--listen", "tcp/127.0.0.1:7447", "--remote-actors", "0"], "--listen needs remote actor slots"),
        (vec!["--listen", "tcp/10.1.2.3:7447"], "--listen-beyond-loopback"),
        (vec!["--listen", "tls/127.0.0.1:7447"], "quic/ is encrypted"),
        (vec!["--listen", "quic/0.0.0.0:7447", "--listen-beyond-loopback"], "names the address"),
        (vec!["--episodes", "0"], "0 is not in 1.."),
        (vec!["--lr", "-1"], "learning_rate must be in (0, 1]; the config has -1"),
        (vec!["--lr", "inf"], "learning_rate must be in (0, 1]"),
        (vec!["--gamma", "1.5"], "gamma must be in [0, 1]"),
        (vec!["--gamma-final", "0.99"], "gamma_final must be 0 without gamma_rise_updates"),
        (
            vec!["--gamma-rise-updates", "9", "--gamma-final", "0.99", "--n-step", "3"],
            "n_step must be 1 with gamma_rise_updates",
        ),
        (vec!["--batch-size", "0"], "batch_size must be in 1..=65536"),
        (vec!["--batch-size", "600", "--memory-size", "500"], "batch_size must be at most memory_size"),
        (vec!["--memory-size", "0"], "memory_size must be in 1..=1073741824"),
        (vec!["--target-update", "0"], "target_update must be at least 1"),
        (vec!["--eps-min", "2"], "eps_min must be in [0, eps_start]"),
        (vec!["--per-tau", "-1"], "per_tau must be in [0, 10]"),
        (vec!["--per-beta", "2"], "per_beta must be in [0, 1]"),
        (vec!["--hidden", "0"], "hidden must be widths in 1..=65536"),
        (vec!["--hidden", "65536,65536,65536"], "the run needs about "),
        (vec!["--replay-ratio", "-1"], "replay_ratio must be in [0, 1000]"),
        (vec!["--sync-every", "0"], "sync_every must be at least 1"),
        (vec!["--envs-per-actor", "0"], "envs_per_actor must be in 1..=1024"),
        (vec!["--validation-interval", "0"], "validation_interval must be at least 1"),
        (vec!["--env", "mountaincar-v1", "--preset", "tempreg-final"], "does not fit"),
        (
            vec!["--env", "mountaincar-v1", "--inside-start", "first-target"],
            "inside_start reads how a temperature episode starts, not mountaincar-v1's",
        ),
        (vec!["--config", "/nonexistent/config.toml"], "cannot read it"),
        (vec!["--config", &malformed], "malformed.toml"),
        (vec!["--config", &unknown_key], "learning_rat"),
        (vec!["--config", &wrong_type], "batch_size"),
        (vec!["--config", &bad_value], "gamma must be in [0, 1]; the config has 1.5"),
        (vec!["--run-dir", &under_a_file], "cannot create it"),
        (vec!["--run-dir", &not_empty], "it is not empty (1 entries, such as notes.txt) and holds no run"),
        (vec!["--run-dir", &link], "it is a symbolic link"),
        (vec!["--resume", "/nonexistent/run"], "--resume /nonexistent/run: it holds no run (no config.toml)"),
        (vec!["--resume", &not_empty], "it holds no run (no config.toml)"),
        (vec!["--resume", &unfinished], "missing field"),
        (vec!["--resume", &no_checkpoint], "the run has no checkpoint.bin yet"),
        (
            vec!["--resume", &unfinished, "--lr", "0.1"],
            "'--resume <RUN_DIR>' cannot be used with '--lr <LR>'",
        ),
    ];
    for (k, (args, expected)) in cases.iter().enumerate() {
        let run = dir.path().join(format!("run-{k}"));
        let mut args = args.clone();
        if !args.contains(&"--run-dir") && !args.contains(&"--resume") {
            args.extend(["--run-dir", run.to_str().unwrap()]);
        }
        let output = launcher(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: expected '{expected}' in {stderr}");
        assert!(!run.exists(), "{args:?} created its run directory");
    }
    let entries = std::fs::read_dir(&not_empty).unwrap().map(|e| e.unwrap().file_name()).collect::<Vec<_>>();
    assert_eq!(entries, ["notes.txt"], "nothing was written into a directory that is not a run");
}

#[test]
fn bad_input_is_a_usage_error_with_exit_code_2() {
    let cases: &[(&[&str], &str)] = &[
        (&["rollout", "--env", "cartpole", "--actions", "1"], "cartpole"),
        (
            &["rollout", "--env", "mountaincar-v1", "--scenario", "hot", "--actions", "1"],
            "unknown scenario 'hot'",
        ),
        (&["rollout", "--env", "mountaincar-v1", "--start", "-0.5", "--actions", "1"], "POSITION,VELOCITY"),
        (&["rollout", "--env", "mountaincar-v1", "--start", "x,0", "--actions", "1"], "POSITION,VELOCITY"),
        (&["rollout", "--env", "mountaincar-v1", "--start", "-2,0", "--actions", "1"], "off the track"),
        (&["rollout", "--env", "mountaincar-v1", "--start", "-0.5,0.1", "--actions", "1"], "velocity"),
        (&["rollout", "--env", "mountaincar-v1", "--actions", "0,3"], "action 3 (entry 1) is out of range"),
        (&["rollout", "--env", "tempreg-v4.2", "--actions", "8"], "valid actions are 0..=7"),
        (&["rollout", "--env", "tempreg-v4.2", "--actions", "-1"], "-1"),
        (
            &["rollout", "--env", "tempreg-v4.2", "--start", "1,0", "--actions", "1"],
            "--start applies to mountaincar",
        ),
        (&["rollout", "--env", "tempreg-v4.2"], "--actions"),
        (&["rollout", "--env", "mountaincar-v1", "--policy", "planner"], "planner is a temperature policy"),
        (&["rollout", "--env", "tempreg-v4.1", "--policy", "planner", "--actions", "1"], "--actions"),
        (&["rollout", "--env", "tempreg-v4.1", "--policy", "planner", "--model", "r"], "--model"),
        (&["rollout", "--env", "tempreg-v4.1", "--episodes", "2", "--actions", "1"], "--episodes"),
        (
            &["rollout", "--env", "tempreg-v4.1", "--policy", "thermostat", "--gamma", "0.9"],
            "--gamma applies to the planner only",
        ),
        (&["rollout", "--env", "tempreg-v4.1", "--actions", "1", "--gamma", "0.9"], "--gamma"),
        (&["eval", "--env", "tempreg-v4.1", "--policy", "energy-pump"], "MountainCar policy"),
        (&["eval", "--env", "mountaincar-v2", "--policy", "planner"], "planner is a temperature policy"),
        (&["eval", "--env", "tempreg-v4.1", "--policy", "greedy"], "greedy"),
        (&["eval", "--env", "tempreg-v4.1", "--policy", "random", "--episodes", "0"], "--episodes"),
        (&["eval", "--model", "/nonexistent/run"], "/nonexistent/run"),
        (&["eval", "--env", "tempreg-v4.1"], "--policy"),
        (
            &["eval", "--env", "tempreg-v4.0", "--policy", "planner", "--v41-terms", "without-bonus"],
            "v41_terms",
        ),
        (&["eval", "--model", "r", "--v41-terms", "without-bonus"], "--v41-terms"),
        (
            &["eval", "--env", "mountaincar-v2", "--policy", "energy-pump", "--inside-start", "first-target"],
            "--inside-start: inside_start reads how a temperature episode starts",
        ),
        (&["eval", "--model", "r", "--inside-start", "first-target"], "--inside-start"),
        (
            &["eval", "--env", "tempreg-v4.1", "--policy", "thermostat", "--gamma", "0.9"],
            "--gamma applies to the planner only; policy thermostat does not plan",
        ),
        (
            &["eval", "--env", "tempreg-v4.1", "--policy", "planner", "--gamma", "1.5"],
            "--gamma must be in [0, 1]",
        ),
        (&["eval", "--model", "r", "--gamma", "0.9"], "--gamma"),
        (&["imitate", "--rounds", "0"], "--rounds"),
        (&["imitate", "--window", "0"], "--window"),
        (&["imitate", "--env", "mountaincar-v1", "--teacher", "planner"], "planner is a temperature policy"),
        (
            &["imitate", "--teacher", "thermostat", "--fit", "values"],
            "thermostat follows a rule and has no action values",
        ),
        (&["imitate", "--fit", "q-values"], "q-values"),
        (&["imitate", "--teacher", "thermostat", "--gamma", "0.9"], "--gamma applies to the planner only"),
        (&["imitate", "--gamma", "1.5"], "--gamma must be in [0, 1]"),
        (&["--bogus"], "--bogus"),
    ];
    for (args, expected) in cases {
        let output = launcher(args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: expected '{expected}' in {stderr}");
        assert!(output.stdout.is_empty(), "{args:?} printed before failing");
    }
}

/// `imitate` logs every epoch of every round, the first acted by the teacher and the
/// second by the network, and leaves a run directory `eval --model` reads; the value
/// fit lowers its loss; a window holds the latest demonstrations only, and the first
/// round may be acted by another policy; a teacher that cannot act on the env is
/// refused before any directory is made.
#[test]
fn imitate_writes_a_network_that_eval_reads() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("imitated");
    let args = ["imitate", "--teacher", "preheat-thermostat", "--env", "tempreg-v4.1", "--episodes", "4"];
    let more = ["--rounds", "2", "--epochs", "3", "--threads", "1", "--run-dir", run.to_str().unwrap()];
    let output = launcher(&[&args[..], &more[..]].concat());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(String::from_utf8(output.stdout).unwrap().trim(), run.to_str().unwrap());
    let log = std::fs::read_to_string(run.join("imitation.csv")).unwrap();
    let rows: Vec<Vec<&str>> = log.lines().skip(1).map(|line| line.split(',').collect()).collect();
    let rounds: Vec<(&str, &str, &str)> = rows.iter().map(|r| (r[0], r[1], r[5])).collect();
    assert_eq!(
        rounds,
        [
            ("1", "preheat-thermostat", "1"),
            ("1", "preheat-thermostat", "2"),
            ("1", "preheat-thermostat", "3"),
            ("2", "network", "1"),
            ("2", "network", "2"),
            ("2", "network", "3"),
        ],
        "{log}"
    );
    // The passes over one round's demonstrations fit them better.
    let loss = |row: &[&str]| row[6].parse::<f64>().unwrap();
    assert!(loss(&rows[2]) < loss(&rows[0]), "{log}");
    // Four episodes of 288 steps each round, all kept.
    assert_eq!(rows[0][4], "1152");
    assert_eq!(rows[5][4], "2304");
    let evaluated =
        stdout_lines(&launcher(&["eval", "--model", run.to_str().unwrap(), "--episodes", "3", "--json"]));
    assert_eq!(evaluated[0]["policy"], "greedy");
    assert_eq!(evaluated[0]["episodes"], 3);

    // Fitted to the planner's values, the outputs come nearer them pass by pass.
    let valued = dir.path().join("valued");
    let args = ["imitate", "--fit", "values", "--episodes", "2", "--epochs", "3", "--threads", "1"];
    let output = launcher(&[&args[..], &["--run-dir", valued.to_str().unwrap()][..]].concat());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let log = std::fs::read_to_string(valued.join("imitation.csv")).unwrap();
    let rows: Vec<Vec<&str>> = log.lines().skip(1).map(|line| line.split(',').collect()).collect();
    assert_eq!(rows.iter().map(|r| r[1]).collect::<Vec<_>>(), ["planner"; 3], "{log}");
    assert!(loss(&rows[2]) < loss(&rows[0]), "{log}");
    assert!(rows.iter().all(|r| r[8] == "0.99"), "the teacher's discount is logged: {log}");
    // Planning at a shorter horizon, the teacher's values lie nearer zero, so the same
    // network starts nearer them.
    let short = dir.path().join("short-horizon");
    let output =
        launcher(&[&args[..], &["--gamma", "0.9", "--run-dir", short.to_str().unwrap()][..]].concat());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let short_log = std::fs::read_to_string(short.join("imitation.csv")).unwrap();
    let short_rows: Vec<Vec<&str>> =
        short_log.lines().skip(1).map(|line| line.split(',').collect()).collect();
    assert!(short_rows.iter().all(|r| r[8] == "0.9"), "{short_log}");
    assert!(loss(&short_rows[0]) < loss(&rows[0]), "{short_log} against {log}");

    // A window holds only the latest demonstrations: one episode's of each round; the
    // first round is acted by the policy named.
    let windowed = dir.path().join("windowed");
    let args = ["imitate", "--fit", "one-value", "--episodes", "1", "--rounds", "2", "--epochs", "1"];
    let more = ["--window", "288", "--first-acted-by", "random", "--threads", "1", "--run-dir"];
    let output = launcher(&[&args[..], &more[..], &[windowed.to_str().unwrap()][..]].concat());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let log = std::fs::read_to_string(windowed.join("imitation.csv")).unwrap();
    let rows: Vec<Vec<&str>> = log.lines().skip(1).map(|line| line.split(',').collect()).collect();
    assert_eq!(
        rows.iter().map(|r| (r[1], r[4])).collect::<Vec<_>>(),
        [("random", "288"), ("network", "288")]
    );

    let refused = dir.path().join("refused");
    let output = launcher(&["imitate", "--teacher", "energy-pump", "--run-dir", refused.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--teacher: policy energy-pump is a MountainCar policy"), "{stderr}");
    assert!(!refused.exists(), "a refused imitation made its directory");
}

/// A run with a checkpoint that has not finished (its summary and model removed).
fn checkpointed_run(path: &Path) {
    let path = path.to_str().unwrap();
    let quick = ["--env", "mountaincar-v1", "--episodes", "4", "--validation-interval", "2"];
    let args =
        [&quick[..], &["--validation-episodes", "1", "--single-process", "--quiet", "--run-dir", path]];
    assert!(launcher(&args.concat()).status.success());
    std::fs::remove_file(Path::new(path).join("summary.json")).unwrap();
    std::fs::remove_file(Path::new(path).join("model.bin")).unwrap();
}

#[test]
fn a_resume_of_another_config_is_refused_naming_it_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    checkpointed_run(&run);
    let config = run.join("config.toml");
    let edited = std::fs::read_to_string(&config).unwrap().replace("seed = 0", "seed = 5");
    std::fs::write(&config, &edited).unwrap();
    let before: Vec<_> = ["config.toml", "checkpoint.bin", "validation.csv"]
        .map(|name| std::fs::read(run.join(name)).unwrap())
        .into();
    let output = launcher(&["--resume", run.to_str().unwrap(), "--episodes", "9", "--quiet"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("was made with another config than config.toml: seed: 0 there, 5 now"),
        "{stderr}"
    );
    let after: Vec<_> = ["config.toml", "checkpoint.bin", "validation.csv"]
        .map(|name| std::fs::read(run.join(name)).unwrap())
        .into();
    assert!(before == after, "a refused --resume wrote into its run");
}

/// A process holding a file's lock until dropped: `flock --no-fork`, which becomes the
/// `sleep` that holds it, so killing it releases the lock.
struct HeldLock(std::process::Child);

impl HeldLock {
    fn new(path: &Path) -> Self {
        use std::io::BufRead;
        let mut child = Command::new("flock")
            .args(["--nonblock", "--no-fork", path.to_str().unwrap(), "-c", "echo locked && exec sleep 600"])
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("flock (util-linux) runs");
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        assert_eq!(line.trim(), "locked", "flock could not take {}", path.display());
        Self(child)
    }
}

impl Drop for HeldLock {
    fn drop(&mut self) {
        drop(self.0.kill());
        drop(self.0.wait());
    }
}

#[test]
fn one_launcher_at_a_time_trains_in_a_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    checkpointed_run(&run);
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    // Child processes hold the locks a launcher would hold while it trains (a lock this
    // process held would, for a moment after its release, still be held by the children
    // other tests fork meanwhile, until they exec).
    let held = [&run, &empty].map(|path| HeldLock::new(&path.join(".lock")));
    let config_before = std::fs::read(run.join("config.toml")).unwrap();
    for args in [
        vec!["--resume", run.to_str().unwrap(), "--episodes", "9", "--quiet"],
        vec!["--run-dir", empty.to_str().unwrap(), "--env", "mountaincar-v1", "--quiet"],
    ] {
        let output = launcher(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("another launcher is using this run"), "{args:?}: {stderr}");
    }
    assert_eq!(std::fs::read(run.join("config.toml")).unwrap(), config_before);
    assert!(!empty.join("config.toml").exists());
    drop(held);
    let output =
        launcher(&["--resume", run.to_str().unwrap(), "--episodes", "6", "--single-process", "--quiet"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

#[test]
fn sigterm_ends_a_single_process_run_with_a_checkpoint_to_resume() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args = ["--single-process", "--quiet", "--env", "mountaincar-v1", "--episodes", "100000"];
    let mut child = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(args)
        .args(["--validation-interval", "2", "--validation-episodes", "1", "--run-dir"])
        .arg(&run)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !run.join("checkpoint.bin").exists() {
        assert!(std::time::Instant::now() < limit, "no checkpoint within the limit");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > limit {
            child.kill().unwrap();
            panic!("SIGTERM did not end the run");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("interrupted at episode") && stderr.contains("launcher --resume"), "{stderr}");
}

#[test]
fn a_process_the_launcher_did_not_start_is_refused_before_it_joins() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    checkpointed_run(&run);
    let validation_before = std::fs::read(run.join("validation.csv")).unwrap();
    let run_id = format!("p{}-9", std::process::id());
    let common = ["--run-dir", run.to_str().unwrap(), "--run-id", &run_id, "--launcher-pid", "1"];
    let learner = [&["learner-process"][..], &common[..]].concat();
    let actor = [&["actor-process", "--slot", "0"][..], &common[..]].concat();
    let launch = run.join(".launch");
    for (token, launch_file, expected) in [
        (None, None, "no RLSHAPE_RUN_TOKEN given"),
        (Some("00ff"), None, "is not being launched"),
        (Some("00ff"), Some(format!("{run_id} 1234\n")), "RLSHAPE_RUN_TOKEN is not this launch's"),
        (Some("00ff"), Some("p1-0 00ff\n".to_owned()), "is not the one launched"),
        (Some("00ff"), Some(format!("{run_id} 00ff\n")), "the launcher (pid 1) is not this process's parent"),
    ] {
        match &launch_file {
            Some(text) => std::fs::write(&launch, text).unwrap(),
            None => drop(std::fs::remove_file(&launch)),
        }
        for args in [&learner, &actor] {
            let mut command = Command::new(env!("CARGO_BIN_EXE_launcher"));
            command.args(args).env_remove("RLSHAPE_RUN_TOKEN");
            if let Some(token) = token {
                command.env("RLSHAPE_RUN_TOKEN", token);
            }
            let output = command.output().unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(stderr.contains(expected), "{args:?}: expected '{expected}' in {stderr}");
        }
    }
    assert_eq!(std::fs::read(run.join("validation.csv")).unwrap(), validation_before);
    assert_eq!(
        transport::shm::run_files(&protocol::RunId::new(&run_id).unwrap()),
        Vec::<std::path::PathBuf>::new()
    );
}

#[test]
fn without_a_terminal_progress_is_one_plain_line_per_validation_interval() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args =
        ["--single-process", "--env", "mountaincar-v1", "--episodes", "60", "--validation-interval", "20"];
    let output =
        launcher(&[&args[..], &["--validation-episodes", "2", "--run-dir", run.to_str().unwrap()]].concat());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|line| line.starts_with("episode ")).collect();
    assert_eq!(lines.len(), 3, "{stderr}");
    for (line, episode) in lines.iter().zip(["20/60", "40/60", "60/60"]) {
        assert!(line.starts_with(&format!("episode {episode}: ")), "{line}");
        assert!(
            line.contains(" steps/s, ") && line.contains(" updates/s, ε ") && line.contains(", ETA "),
            "{line}"
        );
    }
    assert!(lines[2].contains("last validation -"), "the newest validation's mean reward: {}", lines[2]);
}

#[test]
fn a_runs_averaged_network_is_written_where_asked_and_evaluated_with_which_averaged() {
    let dir = tempfile::tempdir().unwrap();
    let train =
        ["--single-process", "--quiet", "--env", "mountaincar-v1", "--episodes", "4", "--hidden", "8"];
    let validation = ["--validation-interval", "1", "--validation-episodes", "1"];
    let trained = |name: &str, flags: &[&str]| {
        let run = dir.path().join(name);
        let out =
            launcher(&[&train[..], &validation[..], flags, &["--run-dir", run.to_str().unwrap()]].concat());
        (run, out)
    };
    let (averaged, out) = trained("averaged", &["--keep-validated", "--average-last", "3"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(averaged.join("averaged.bin").exists() && averaged.join("validated-4.bin").exists());
    let eval = |run: &std::path::Path| {
        launcher(&[
            "eval",
            "--model",
            run.to_str().unwrap(),
            "--which",
            "averaged",
            "--episodes",
            "1",
            "--json",
        ])
    };
    assert_eq!(stdout_lines(&eval(&averaged))[0]["policy"], "greedy");
    let (plain, out) = trained("plain", &[]);
    assert!(out.status.success() && !plain.join("averaged.bin").exists());
    let refused = eval(&plain);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("averaged.bin"));
    let (_, unkept) = trained("unkept", &["--average-last", "3"]);
    assert_eq!(unkept.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&unkept.stderr).contains("average_last must be 0 without keep_validated")
    );
}

#[test]
fn the_best_network_is_evaluated_played_and_exported_with_which_best() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_str = run.to_str().unwrap();
    let train = ["--single-process", "--quiet", "--env", "mountaincar-v1", "--episodes", "4"];
    let validation = ["--validation-interval", "2", "--validation-episodes", "1", "--hidden", "8"];
    assert!(launcher(&[&train[..], &validation[..], &["--run-dir", run_str]].concat()).status.success());
    assert!(run.join("best.bin").exists() && run.join("model.bin").exists());
    let eval = stdout_lines(&launcher(&[
        "eval",
        "--model",
        run_str,
        "--which",
        "best",
        "--episodes",
        "2",
        "--json",
    ]));
    assert_eq!(eval[0]["policy"], "greedy");
    let rollout = stdout_lines(&launcher(&[
        "rollout",
        "--env",
        "mountaincar-v1",
        "--model",
        run_str,
        "--which",
        "best",
    ]));
    assert!(!rollout.is_empty());
    let out = dir.path().join("best.onnx");
    let exported =
        launcher(&["export", run_str, "--which", "best", "--format", "onnx", "--out", out.to_str().unwrap()]);
    assert!(exported.status.success() && out.exists());
    let without_model =
        launcher(&["eval", "--env", "mountaincar-v1", "--policy", "random", "--which", "best"]);
    assert_eq!(without_model.status.code(), Some(2));
}
