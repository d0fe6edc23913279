//! An experiment file (`launcher experiment FILE`, the files of `experiments/`): its
//! grid of configurations × seeds, its tests and references, read and checked as the
//! main job checks a config, each configuration resolved to the config its runs train.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::references::Reference;
use runtime::{TrainConfig, UsageError, merge};

/// Seeds per configuration unless the file says otherwise (docs/choices.md).
const DEFAULT_SEEDS: u64 = 5;
/// Greedy episodes of a generalisation test unless the file says otherwise (docs/choices.md).
const DEFAULT_TEST_EPISODES: u64 = 1000;

/// An experiment file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Definition {
    /// Names the output directory: lowercase letters, digits and dashes.
    pub name: String,
    /// What it reproduces, for reports.
    pub title: String,
    /// Every configuration runs with seeds 1 to `seeds`.
    #[serde(default = "default_seeds")]
    pub seeds: u64,
    /// Each run in one process, or as a learner and actor processes.
    #[serde(default)]
    pub mode: Mode,
    /// Config keys every configuration starts from, as in a `--config` file.
    #[serde(default)]
    pub base: toml::Table,
    /// Configurations: the base with some keys set.
    #[serde(default)]
    pub configs: Vec<ConfigDefinition>,
    /// One-at-a-time sweeps: a configuration for each value of a key.
    #[serde(default)]
    pub sweeps: Vec<Sweep>,
    /// Greedy tests of each configuration's representative agent.
    pub generalization: Option<Generalization>,
    /// Fixed policies tested on the same scenarios, beside the agents.
    #[serde(default)]
    pub references: Vec<Reference>,
}

fn default_seeds() -> u64 {
    DEFAULT_SEEDS
}

fn default_test_episodes() -> u64 {
    DEFAULT_TEST_EPISODES
}

/// How each run of an experiment trains.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// `--single-process`: one core per run, and a seed fixes the run.
    #[default]
    SingleProcess,
    /// A learner and `actors` actor processes per run.
    Distributed,
}

/// A configuration of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigDefinition {
    /// Names its directory and its row in the tables.
    pub label: String,
    /// Config keys set over the base (dotted keys for the learner's, e.g.
    /// `learner.algorithm = "dqn"`).
    #[serde(default)]
    pub set: toml::Table,
}

/// A key and the values it takes, one configuration each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// A config key, dotted for the learner's (`learner.batch_size`).
    pub key: String,
    /// Its values.
    pub values: Vec<toml::Value>,
}

/// The generalisation tests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Generalization {
    /// Scenarios of the configurations' env.
    pub scenarios: Vec<String>,
    /// Greedy episodes per test.
    #[serde(default = "default_test_episodes")]
    pub episodes: u64,
}

/// One configuration, resolved.
#[derive(Clone, Debug)]
pub struct Configuration {
    /// Its label.
    pub label: String,
    /// Its config, with the seed still to set.
    pub config: TrainConfig,
    /// The configuration whose directory holds its runs: its own label, or that of the
    /// first configuration with the same config (a sweep's value that is the base
    /// preset's), whose runs it shares, as a seed fixes a run.
    pub runs_in: String,
}

impl Configuration {
    /// Whether it shares another configuration's runs instead of making its own.
    pub fn shares_runs(&self) -> bool {
        self.runs_in != self.label
    }
}

impl Definition {
    /// Reads and checks an experiment file.
    ///
    /// # Errors
    /// A usage error naming the file and the problem.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| UsageError(format!("{}: cannot read it: {e}", path.display())))?;
        Self::parse(&text).map_err(|e| UsageError(format!("{}: {e}", path.display())).into())
    }

    /// Parses and checks the text of an experiment file, and every configuration of it.
    ///
    /// # Errors
    /// The problem, in words.
    pub fn parse(text: &str) -> Result<Self, String> {
        let definition: Self = toml::from_str(text).map_err(|e| e.to_string())?;
        let valid_name = !definition.name.is_empty()
            && definition.name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
        if !valid_name {
            return Err(format!("name '{}' must be lowercase letters, digits and dashes", definition.name));
        }
        if definition.seeds == 0 {
            return Err("seeds must be at least 1".to_owned());
        }
        definition.configurations()?;
        definition.references()?;
        Ok(definition)
    }

    /// The scenarios of the generalisation tests (none without them).
    fn scenarios(&self) -> &[String] {
        self.generalization.as_ref().map_or(&[], |g| &g.scenarios)
    }

    /// The references, each checked; they need the generalisation tests' scenarios.
    ///
    /// # Errors
    /// A reference that does not resolve ([`Reference::resolve`]), or references without
    /// scenarios to test them on.
    fn references(&self) -> Result<(), String> {
        if !self.references.is_empty() && self.generalization.is_none() {
            return Err("references are tested on the [generalization] scenarios, and there are none".into());
        }
        self.references.iter().try_for_each(|r| r.resolve(self.scenarios()).map(drop))
    }

    /// The configurations of the grid, each checked as the main job checks its config:
    /// the explicit ones, then one per sweep value, or the base alone if there are neither.
    ///
    /// # Errors
    /// A configuration that is not a valid config, a repeated or unusable label, a
    /// scenario its env does not have; each names the configuration.
    pub fn configurations(&self) -> Result<Vec<Configuration>, String> {
        let mut grid: Vec<(String, toml::Table)> =
            self.configs.iter().map(|c| (c.label.clone(), c.set.clone())).collect();
        for sweep in &self.sweeps {
            for value in &sweep.values {
                let shown = match value {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                let leaf = sweep.key.rsplit('.').next().unwrap_or(&sweep.key);
                grid.push((format!("{leaf}={shown}"), nested(&sweep.key, value.clone())));
            }
        }
        if grid.is_empty() {
            grid.push(("base".to_owned(), toml::Table::new()));
        }
        let mut configurations: Vec<Configuration> = Vec::new();
        for (label, set) in grid {
            let usable = !label.is_empty()
                && label.chars().all(|c| c.is_ascii_alphanumeric() || "-_.=+".contains(c))
                && !label.starts_with('.');
            if !usable {
                return Err(format!("label '{label}' must be letters, digits and - _ . = +"));
            }
            if configurations.iter().any(|c| c.label == label) {
                return Err(format!("label '{label}' names two configurations"));
            }
            let mut table = self.base.clone();
            merge(&mut table, set).map_err(|e| format!("configuration {label}: {e}"))?;
            let config = TrainConfig::from_table(table).map_err(|e| format!("configuration {label}: {e}"))?;
            let spec = config.validate().map_err(|e| format!("configuration {label}: {e}"))?;
            for scenario in self.scenarios() {
                envs::EnvSpec::new(spec.id, scenario).map_err(|e| format!("configuration {label}: {e}"))?;
            }
            let runs_in = configurations
                .iter()
                .find(|c| c.config == config)
                .map_or_else(|| label.clone(), |c| c.runs_in.clone());
            configurations.push(Configuration { label, config, runs_in });
        }
        Ok(configurations)
    }
}

/// `{a: {b: value}}` for the key `a.b`.
fn nested(key: &str, value: toml::Value) -> toml::Table {
    let mut parts = key.rsplit('.');
    let leaf = parts.next().unwrap_or(key);
    let mut table = toml::Table::from_iter([(leaf.to_owned(), value)]);
    for part in parts {
        table = toml::Table::from_iter([(part.to_owned(), toml::Value::Table(table))]);
    }
    table
}
