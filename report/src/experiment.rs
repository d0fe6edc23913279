//! An experiment directory as `launcher experiment` leaves it, read back from its files:
//! `summary.json` (name, title), `summary.csv`, each configuration's `curve.csv`,
//! `generalization.csv`, `generalization-seeds.csv`, `first-goal.csv`, `references.csv` and
//! the tests' JSON.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;

/// A CSV row, column name to text as written.
pub type Row = BTreeMap<String, String>;

/// One configuration of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Configuration {
    /// Its label.
    pub label: String,
    /// Its row of `summary.csv`.
    pub summary: Row,
    /// Its `curve.csv`.
    pub curve: Vec<Row>,
}

impl Configuration {
    /// The env id it trained on.
    pub fn env(&self) -> &str {
        self.summary.get("env").map_or("", String::as_str)
    }

    /// Its representative seed, if any seed finished.
    pub fn representative(&self) -> Option<u64> {
        self.summary.get("representative_seed").and_then(|s| s.parse().ok())
    }
}

/// Which of each seed's networks a test reads (`launcher experiment` tests each, the
/// report reads their files): the seed does not say whether the dissertation tested the
/// network its training ended with or its best one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Agent {
    /// The network the run ended with (`model.bin`), or the representative seed's alone
    /// where not every seed was tested.
    Final,
    /// The network of each seed's best validation (`best.bin`).
    Best,
    /// One network of the mean weights of each seed's last validated networks
    /// (`averaged.bin`, `average_last`): not the dissertation's, an agent of ours that
    /// changes one thing.
    Averaged,
}

impl Agent {
    /// Every agent a test row may read, the final one first.
    pub const ALL: [Self; 3] = [Self::Final, Self::Best, Self::Averaged];

    /// The agents a table's test rows are read from beside each seed's final one.
    pub(crate) const OTHERS: [Self; 2] = [Self::Best, Self::Averaged];

    /// As `generalization-seeds.csv`'s `agent` column and `eval --which` write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Final => "final",
            Self::Best => "best",
            Self::Averaged => "averaged",
        }
    }

    /// The extension of its test files of `kind` (`json`, `log`: `seed-N-SCENARIO.best.json`):
    /// the final agent's as before best agents were tested, so earlier experiment
    /// directories keep their tests.
    pub fn extension(self, kind: &str) -> String {
        match self {
            Self::Final => kind.to_owned(),
            Self::Best => format!("best.{kind}"),
            Self::Averaged => format!("averaged.{kind}"),
        }
    }

    /// The other reading of a table whose tests read these networks, as its cells name it.
    pub(crate) fn reading_name(self) -> &'static str {
        match self {
            Self::Final => "each seed's final agent",
            Self::Best => "each seed's best agent",
            Self::Averaged => "each seed's averaged agent",
        }
    }

    /// The networks, as the section's text says what they are.
    pub(crate) fn described(self) -> &'static str {
        match self {
            Self::Final => "network its training ended with (`model.bin`)",
            Self::Best => {
                "network of its best validation (`best.bin`; the seed does not say which network the \
                 dissertation tested)"
            }
            Self::Averaged => {
                "network of the mean weights of its last validated networks (`averaged.bin`, \
                 `average_last`; ours, not the dissertation's: it changes one thing)"
            }
        }
    }
}

/// An experiment's results.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Its name (its directory's).
    pub name: String,
    /// What it reproduces.
    pub title: String,
    /// Its directory.
    pub dir: PathBuf,
    /// Its configurations, in the file's order.
    pub configurations: Vec<Configuration>,
    /// The rows of `generalization.csv` (none without tests).
    pub tests: Vec<Row>,
    /// The rows of `generalization-seeds.csv`: every seed's final, best and averaged
    /// agents across seeds (none without tests, or from before every seed was tested).
    pub seed_tests: Vec<Row>,
    /// The rows of `first-goal.csv`: each MountainCar seed's first training episode
    /// that reached the goal (none for the temperature task).
    pub first_goals: Vec<Row>,
    /// The rows of `references.csv`: fixed policies on the same scenarios (none
    /// without references).
    pub references: Vec<Row>,
}

impl Experiment {
    /// Reads an experiment directory.
    ///
    /// # Errors
    /// If a file is missing or malformed; the error names it.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let summary: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        let text_of = |key: &str| summary[key].as_str().map(str::to_owned);
        let name = text_of("name").with_context(|| format!("{} has no name", path.display()))?;
        let configurations = read_csv(&dir.join("summary.csv"))?
            .into_iter()
            .map(|summary| {
                let label = summary.get("label").cloned().unwrap_or_default();
                let curve = read_csv(&dir.join(&label).join("curve.csv"))?;
                Ok(Configuration { label, summary, curve })
            })
            .collect::<anyhow::Result<_>>()?;
        let optional = |file: &str| {
            let path = dir.join(file);
            if path.exists() { read_csv(&path) } else { Ok(Vec::new()) }
        };
        let tests = optional("generalization.csv")?;
        let seed_tests = optional("generalization-seeds.csv")?;
        let first_goals = optional("first-goal.csv")?;
        let references = optional("references.csv")?;
        Ok(Self {
            title: text_of("title").unwrap_or_else(|| name.clone()),
            name,
            dir: dir.to_owned(),
            configurations,
            tests,
            seed_tests,
            first_goals,
            references,
        })
    }

    /// The JSON of the test of `configuration` on `scenario` (its representative seed's).
    pub fn test_json(&self, configuration: &Configuration, scenario: &str) -> Option<serde_json::Value> {
        let seed = configuration.representative()?;
        let path = self
            .dir
            .join(&configuration.label)
            .join("generalization")
            .join(format!("seed-{seed}-{scenario}.json"));
        serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
    }

    /// Each seed's test of the configuration `label` on `scenario`, of its `agent`
    /// network, as `launcher eval --json` wrote it (`LABEL/generalization/seed-N-SCENARIO.json`,
    /// `.best.json`, `.averaged.json`), in seed order: every seed's where every seed was
    /// tested, else the representative's alone.
    pub fn seed_test_jsons(&self, label: &str, scenario: &str, agent: Agent) -> Vec<serde_json::Value> {
        let wanted = format!("{scenario}.{}", agent.extension("json"));
        let dir = self.dir.join(label).join("generalization");
        let Ok(entries) = std::fs::read_dir(&dir) else { return Vec::new() };
        let mut tests: Vec<(u64, serde_json::Value)> = entries
            .filter_map(|entry| {
                let name = entry.ok()?.file_name().into_string().ok()?;
                let (seed, rest) = name.strip_prefix("seed-")?.split_once('-')?;
                if rest != wanted {
                    return None;
                }
                let text = std::fs::read_to_string(dir.join(&name)).ok()?;
                Some((seed.parse().ok()?, serde_json::from_str(&text).ok()?))
            })
            .collect();
        tests.sort_by_key(|(seed, _)| *seed);
        tests.into_iter().map(|(_, test)| test).collect()
    }

    /// The sample episodes of `configuration`'s representative agent on `scenario`:
    /// per episode, the exact observations of its steps (the first's before, then each
    /// after), as `launcher rollout --model` printed them.
    pub fn sample_episodes(
        &self,
        configuration: &Configuration,
        scenario: &str,
    ) -> Option<Vec<Vec<Vec<f64>>>> {
        let seed = configuration.representative()?;
        let path = self
            .dir
            .join(&configuration.label)
            .join("generalization")
            .join(format!("seed-{seed}-{scenario}.episodes.jsonl"));
        let text = std::fs::read_to_string(path).ok()?;
        let mut episodes: Vec<Vec<Vec<f64>>> = Vec::new();
        for line in text.lines() {
            let step: serde_json::Value = serde_json::from_str(line).ok()?;
            let values = |key: &str| -> Option<Vec<f64>> {
                step[key].as_array()?.iter().map(serde_json::Value::as_f64).collect()
            };
            let episode = usize::try_from(step["episode"].as_u64()?).ok()?;
            if episode == episodes.len() {
                episodes.push(vec![values("obs")?]);
            }
            episodes.get_mut(episode)?.push(values("next_obs")?);
        }
        Some(episodes)
    }

    /// The scenarios tested, in the order of the first configuration's tests.
    pub fn scenarios(&self) -> Vec<String> {
        let mut scenarios: Vec<String> = Vec::new();
        for row in &self.tests {
            if let Some(s) = row.get("scenario").filter(|s| !scenarios.contains(s)) {
                scenarios.push(s.clone());
            }
        }
        scenarios
    }
}

/// The experiment directories under `path`: itself if it is one, else those in it.
///
/// # Errors
/// If `path` cannot be read or holds no experiment.
pub fn find(path: &Path) -> anyhow::Result<Vec<PathBuf>> {
    if path.join("summary.json").exists() {
        return Ok(vec![path.to_owned()]);
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(path)
        .with_context(|| format!("reading {}", path.display()))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.join("summary.json").exists())
        .collect();
    found.sort();
    anyhow::ensure!(!found.is_empty(), "{} is no experiment directory and holds none", path.display());
    Ok(found)
}

/// A CSV file's rows.
///
/// # Errors
/// If it cannot be read or parsed; the error names it.
pub fn read_csv(path: &Path) -> anyhow::Result<Vec<Row>> {
    let mut reader = csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    reader.deserialize().collect::<Result<_, _>>().with_context(|| format!("parsing {}", path.display()))
}
