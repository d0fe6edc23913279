//! Arbitrary values for every flag of the main job, `eval` and `rollout`, and for every
//! config key in a `--config` file: each is refused with an error, or taken, and nothing
//! panics, aborts, or leaves a run directory behind a refusal.

use std::path::{Path, PathBuf};
use std::sync::LazyLock;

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
    "best",
    "final",
    "averaged",
    "without-bonus",
];

/// The commands a case runs, by its number: the main job, `eval`, `rollout`.
const COMMANDS: [Option<&str>; 3] = [None, Some("eval"), Some("rollout")];

/// Run directories `--model` may be given, made by the test (a value `@NAME` stands for
/// `DIR/NAME`): a trained run with `model.bin` and `best.bin`, the same with `model.bin`
/// cut short, and an empty directory.
const MODEL_DIRS: &[&str] = &["@trained", "@broken", "@empty"];

/// TOML values for config keys, of every type and range, and a value of each variant key.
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
    "\"none\"",
    "\"terminal\"",
    "\"shows-1\"",
    "\"without-bonus\"",
    "\"training\"",
    "\"first-step\"",
    "[]",
    "[0]",
    "[65536, 65536]",
    "[1, -1]",
    "{}",
    "1979-05-27",
];

/// Every key a config file may hold, as dotted TOML keys: those of a saved config, read
/// off one (with the keys written only where set, set) so that a key added later is
/// fuzzed too, and the two it takes beside them (`learner.algorithm`, which names three
/// axes at once) or refuses (an unknown one).
static CONFIG_KEYS: LazyLock<Vec<String>> = LazyLock::new(|| {
    let config = runtime::TrainConfig {
        keep_validated: true,
        average_last: 1,
        ..runtime::TrainConfig::preset(runtime::Preset::TempregFinal, envs::EnvId::TempRegV41)
    };
    let saved = toml::Table::try_from(config).expect("a config serialises");
    let mut keys = Vec::new();
    for (key, value) in saved {
        match value {
            toml::Value::Table(table) => keys.extend(table.keys().map(|inner| format!("{key}.{inner}"))),
            _ => keys.push(key),
        }
    }
    keys.extend(["learner.algorithm".to_owned(), "learner.unknown".to_owned()]);
    keys
});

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

/// A case: the command (main job, eval, rollout), the model directory eval and rollout
/// play (an index into `MODEL_DIRS`, or none), its flags (an index into its flag list and a
/// value) and config lines (indices into the keys and the TOML values).
type Case = (u8, Option<usize>, Vec<(usize, String)>, Vec<(usize, usize)>);

fn case() -> impl Strategy<Value = Case> {
    let value = prop_oneof![
        4 => (0..FLAG_VALUES.len()).prop_map(|i| FLAG_VALUES[i].to_owned()),
        1 => any::<i64>().prop_map(|n| n.to_string()),
        1 => any::<f64>().prop_map(|x| x.to_string()),
        1 => "\\PC{0,6}",
        1 => (0..MODEL_DIRS.len()).prop_map(|i| MODEL_DIRS[i].to_owned()),
    ];
    (
        0u8..3,
        prop::option::weighted(0.3, 0..MODEL_DIRS.len()),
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
    model: Option<usize>,
    values: &[(usize, String)],
    lines: &[(usize, usize)],
) -> Outcome {
    let subcommand = COMMANDS[usize::from(command)];
    let known = flags(subcommand);
    let mut argv = vec!["launcher".to_owned()];
    argv.extend(subcommand.map(str::to_owned));
    let model = model.filter(|_| subcommand.is_some()).map(|i| MODEL_DIRS[i].to_owned());
    let values: Vec<(usize, String)> = model
        .map(|dir| {
            (known.iter().position(|flag| flag == "model").expect("eval and rollout take --model"), dir)
        })
        .into_iter()
        .chain(values.iter().cloned())
        .collect();
    for (flag, value) in &values {
        argv.push(format!("--{}", known[flag % known.len()]));
        argv.push(match value.strip_prefix('@') {
            Some(name) => dir.join(name).display().to_string(),
            None => value.clone(),
        });
    }
    // What eval and rollout require, where the case gives neither it nor a flag that
    // stands in for it (a model plays instead of a policy or of fixed actions).
    let required: &[(&str, &str, &[&str])] = match subcommand {
        Some("eval") => &[("env", "mountaincar-v1", &["model"]), ("policy", "random", &["model"])],
        Some("rollout") => &[("env", "tempreg-v4.1", &[]), ("actions", "0,1", &["model", "policy"])],
        _ => &[],
    };
    let gives = |flag: &str| values.iter().any(|(index, _)| known[index % known.len()] == flag);
    for (flag, value, instead) in required {
        if !gives(flag) && !instead.iter().any(|other| gives(other)) {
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

/// Makes `MODEL_DIRS` in `dir`: a tempreg-v4.1 run of two episodes with a validation
/// after each (so `best.bin` too), a copy whose `model.bin` is cut short, an empty one.
fn make_model_dirs(dir: &Path) -> PathBuf {
    let trained = dir.join("trained");
    let argv = format!(
        "launcher --env tempreg-v4.1 --episodes 2 --hidden 4 --batch-size 4 --validation-interval 1 \
         --validation-episodes 1 --single-process --quiet --run-dir {}",
        trained.display()
    );
    crate::train::run(&Cli::try_parse_from(argv.split_whitespace()).unwrap().run).unwrap();
    let broken = dir.join("broken");
    std::fs::create_dir(&broken).unwrap();
    for file in ["config.toml", "best.bin"] {
        std::fs::copy(trained.join(file), broken.join(file)).unwrap();
    }
    let model = std::fs::read(trained.join("model.bin")).unwrap();
    std::fs::write(broken.join("model.bin"), &model[..model.len() / 2]).unwrap();
    std::fs::create_dir(dir.join("empty")).unwrap();
    trained
}

#[test]
fn no_flag_or_config_value_panics_or_leaves_a_run_behind_a_refusal() {
    let dir = tempfile::tempdir().unwrap();
    let trained = make_model_dirs(dir.path());
    assert!(trained.join("best.bin").exists(), "the trained run has a best network");
    let number = std::cell::Cell::new(0);
    let outcomes = std::cell::RefCell::new(std::collections::BTreeMap::new());
    let played = std::cell::RefCell::new(std::collections::BTreeMap::new());
    let config =
        proptest::test_runner::Config { cases: 10_000, failure_persistence: None, ..Default::default() };
    proptest!(config, |((command, model, values, lines) in case())| {
        number.set(number.get() + 1);
        let outcome = check(dir.path(), number.get(), command, model, &values, &lines);
        *outcomes.borrow_mut().entry((command, outcome)).or_insert(0) += 1;
        if let Some(model) = model {
            *played.borrow_mut().entry((command, model, outcome)).or_insert(0) += 1;
            // The cut-short model.bin never loads: the broken run plays only its best.bin.
            if model == 1 && outcome == Outcome::Taken && command > 0 {
                let known = flags(COMMANDS[usize::from(command)]);
                let which = values.iter().find(|(i, _)| known[i % known.len()] == "which");
                assert!(matches!(which, Some((_, v)) if v == "best"), "the broken model played: {values:?}");
            }
        }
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
    // eval and rollout play the trained model under arbitrary other flags, and refuse
    // the broken and the empty directory with a usage error (which `check` asserts).
    let played = played.into_inner();
    eprintln!("by --model directory: {played:?}");
    for command in 1..3 {
        for (model, outcome) in [(0, Outcome::Taken), (1, Outcome::Refused), (2, Outcome::Refused)] {
            let count = played.get(&(command, model, outcome)).copied().unwrap_or(0);
            assert!(
                count >= 20,
                "command {command}: {count} cases of {} {outcome:?} ({played:?})",
                MODEL_DIRS[model]
            );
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
