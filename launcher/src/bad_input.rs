//! Arbitrary values for every flag of the main job, `eval` and `rollout`, and for every
//! config key in a `--config` file: each is refused with an error, or taken, and nothing
//! panics, aborts, or leaves a run directory behind a refusal.

use std::path::Path;

use clap::{CommandFactory, Parser};
use proptest::prelude::*;

use crate::cli::{Cli, Command};

/// Values as a careless or hostile user types them: extremes of every type, numbers
/// that are not, lists, unicode, nothing.
const FLAG_VALUES: &[&str] = &[
    "0",
    "1",
    "2",
    "-1",
    "3",
    "255",
    "256",
    "65536",
    "1e12",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551615",
    "-9223372036854775808",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "0.5",
    "-0.0",
    "",
    " ",
    "1,2",
    "0,65536",
    "4,,4",
    "é✓",
    "\u{202e}x",
    "mountaincar-v1",
    "tempreg-v4.1",
    "standard",
    "steep",
    "per",
    "dueling",
    "../x",
    "/etc",
];

/// TOML values for config keys, of every type and range.
const TOML_VALUES: &[&str] = &[
    "0",
    "1",
    "-1",
    "9223372036854775807",
    "-9223372036854775808",
    "1e308",
    "nan",
    "inf",
    "-inf",
    "0.5",
    "true",
    "\"\"",
    "\"x\"",
    "\"é✓\"",
    "\"mountaincar-v2\"",
    "\"per\"",
    "[]",
    "[0]",
    "[65536, 65536]",
    "[1, -1]",
    "{}",
    "1979-05-27",
];

/// Every key a config file may hold, as dotted TOML keys.
const CONFIG_KEYS: &[&str] = &[
    "env",
    "scenario",
    "preset",
    "seed",
    "episodes",
    "actors",
    "envs_per_actor",
    "exploration",
    "eps_start",
    "eps_min",
    "eps_decay_steps",
    "n_step",
    "replay_ratio",
    "sync_every",
    "validation_interval",
    "validation_episodes",
    "learner.algorithm",
    "learner.target",
    "learner.network",
    "learner.replay",
    "learner.loss",
    "learner.learning_rate",
    "learner.gamma",
    "learner.batch_size",
    "learner.memory_size",
    "learner.target_update",
    "learner.per_tau",
    "learner.per_beta",
    "learner.hidden",
    "learner.backend",
    "learner.unknown",
];

/// The long flags of a subcommand (or of the main job), but those a case sets itself.
fn flags(subcommand: Option<&str>) -> Vec<String> {
    let mut command = Cli::command();
    let command = match subcommand {
        Some(name) => command.find_subcommand_mut(name).expect("a subcommand").clone(),
        None => command,
    };
    command
        .get_arguments()
        .filter_map(|arg| arg.get_long().map(str::to_owned))
        .filter(|long| !["run-dir", "config", "resume", "extend", "help", "version"].contains(&long.as_str()))
        .collect()
}

/// A case: the command (main job, eval, rollout), its flags (an index into its flag list
/// and a value) and config lines (indices into the keys and the TOML values).
type Case = (u8, Vec<(usize, String)>, Vec<(usize, usize)>);

fn case() -> impl Strategy<Value = Case> {
    let value = prop_oneof![
        4 => (0..FLAG_VALUES.len()).prop_map(|i| FLAG_VALUES[i].to_owned()),
        1 => any::<i64>().prop_map(|n| n.to_string()),
        1 => any::<f64>().prop_map(|x| x.to_string()),
        1 => "\\PC{0,6}",
    ];
    (
        0u8..3,
        prop::collection::vec((any::<usize>(), value), 0..6),
        prop::collection::vec((0..CONFIG_KEYS.len(), 0..TOML_VALUES.len()), 0..4),
    )
}

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    RefusedByTheParser,
    Refused,
    Taken,
}

/// Runs one case in `dir`; a panic fails the property test.
fn check(
    dir: &Path,
    number: u64,
    command: u8,
    values: &[(usize, String)],
    lines: &[(usize, usize)],
) -> Outcome {
    let subcommand = [None, Some("eval"), Some("rollout")][usize::from(command)];
    let known = flags(subcommand);
    let mut argv = vec!["launcher".to_owned()];
    argv.extend(subcommand.map(str::to_owned));
    for (flag, value) in values {
        argv.push(format!("--{}", known[flag % known.len()]));
        argv.push(value.clone());
    }
    // What eval and rollout require, where the case does not give it itself.
    let required: &[(&str, &str)] = match subcommand {
        Some("eval") => &[("env", "mountaincar-v1"), ("policy", "random")],
        Some("rollout") => &[("env", "tempreg-v4.1"), ("actions", "0,1")],
        _ => &[],
    };
    for (flag, value) in required {
        let given = values.iter().any(|(index, _)| known[index % known.len()] == *flag);
        let replaced =
            *flag == "policy" && values.iter().any(|(index, _)| known[index % known.len()] == "model");
        if !given && !replaced {
            argv.extend([format!("--{flag}"), (*value).to_owned()]);
        }
    }
    let run_dir = dir.join(format!("run-{number}"));
    if subcommand.is_none() {
        argv.extend(["--run-dir".to_owned(), run_dir.display().to_string(), "--quiet".to_owned()]);
        if !lines.is_empty() {
            let file = dir.join(format!("config-{number}.toml"));
            let text: String = lines
                .iter()
                .map(|&(key, value)| format!("{} = {}\n", CONFIG_KEYS[key], TOML_VALUES[value]))
                .collect();
            std::fs::write(&file, text).unwrap();
            argv.extend(["--config".to_owned(), file.display().to_string()]);
        }
    }
    // A refusal by the parser is a clean refusal too (clap prints it and exits 2).
    let Ok(cli) = Cli::try_parse_from(&argv) else { return Outcome::RefusedByTheParser };
    let result = match cli.command {
        None => {
            let prepared = crate::train::prepare(&cli.run);
            match &prepared {
                Ok(_) => {
                    assert!(run_dir.join("config.toml").exists(), "{argv:?} took the run without writing it");
                    std::fs::remove_dir_all(&run_dir).unwrap();
                }
                Err(err) => {
                    assert!(
                        !run_dir.exists(),
                        "{argv:?} was refused ({err:#}) but left {}",
                        run_dir.display()
                    );
                }
            }
            prepared.map(drop)
        }
        Some(Command::Eval(args)) => crate::eval::plan(&args).map(drop),
        Some(Command::Rollout(args)) => crate::rollout::write(&args, &mut std::io::sink()),
        Some(other) => panic!("{argv:?} parsed as {}", other.name()),
    };
    match result {
        Ok(()) => Outcome::Taken,
        Err(err) => {
            // Exit code 2: bad input, as the README's exit-code contract says.
            assert!(
                err.downcast_ref::<runtime::UsageError>().is_some(),
                "{argv:?}: {err:#} is not a usage error"
            );
            Outcome::Refused
        }
    }
}

#[test]
fn no_flag_or_config_value_panics_or_leaves_a_run_behind_a_refusal() {
    let dir = tempfile::tempdir().unwrap();
    let number = std::cell::Cell::new(0);
    let outcomes = std::cell::RefCell::new(std::collections::BTreeMap::new());
    let config =
        proptest::test_runner::Config { cases: 10_000, failure_persistence: None, ..Default::default() };
    proptest!(config, |((command, values, lines) in case())| {
        number.set(number.get() + 1);
        let outcome = check(dir.path(), number.get(), command, &values, &lines);
        *outcomes.borrow_mut().entry((command, outcome)).or_insert(0) += 1;
    });
    // The cases reach every command's own checks, and each is both refused and taken.
    let outcomes = outcomes.into_inner();
    eprintln!("{outcomes:?}");
    for command in 0..3 {
        for outcome in [Outcome::Refused, Outcome::Taken] {
            let count = outcomes.get(&(command, outcome)).copied().unwrap_or(0);
            assert!(count >= 50, "command {command}: {count} cases {outcome:?} ({outcomes:?})");
        }
    }
}

#[test]
fn the_values_the_issue_found_are_refused_before_any_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    for flags in [
        "--batch-size 18446744073709551615",
        "--seed 18446744073709551615 --gamma 2",
        "--memory-size 9223372036854775808",
        "--memory-size 9223372036854775807",
        "--envs-per-actor 9223372036854775807",
        "--hidden 9223372036854775807",
        "--memory-size 1000000000000",
        "--envs-per-actor 10000000000",
        "--hidden 1000000000000",
        "--replay-ratio 1e308",
    ] {
        let run_dir = dir.path().join("run");
        let argv = format!("launcher --run-dir {} {flags}", run_dir.display());
        let cli = Cli::try_parse_from(argv.split_whitespace()).unwrap();
        let err = crate::train::prepare(&cli.run).err().unwrap_or_else(|| panic!("{flags} was taken"));
        assert!(err.downcast_ref::<runtime::UsageError>().is_some(), "{flags}: {err:#} is not a usage error");
        assert!(!run_dir.exists(), "{flags}");
    }
}
