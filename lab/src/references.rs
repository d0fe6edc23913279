//! An experiment's reference policies: fixed policies (`eval --policy`) tested on the
//! experiment's scenarios beside its agents, with nothing to train. The temperature
//! task's thermostat is one: its control scores stand for the dissertation's "best
//! possible control" (section 4.5), which the report's fidelity table sets beside them.
//!
//! Their files, in the experiment's directory:
//!
//! ```text
//! references/POLICY/ENV/SCENARIO.json   `eval --json` of the policy on the scenario
//! references/POLICY/ENV/SCENARIO.log    its stderr
//! references.csv                        a row per policy, env and scenario
//! ```

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use actor::FixedPolicy;
use anyhow::Context;
use envs::{EnvId, EnvSpec};
use serde::{Deserialize, Serialize};

use crate::pool::Job;
use runtime::RunDir;

/// A fixed policy tested on an env's scenarios, as an experiment file names it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// The policy, as `eval --policy` names it.
    pub policy: String,
    /// The env it acts in.
    pub env: String,
}

impl Reference {
    /// Its policy and env, checked against `scenarios`.
    ///
    /// # Errors
    /// An unknown policy or env, a policy that cannot act in the env, or a scenario the
    /// env does not have; each names the reference.
    pub fn resolve(&self, scenarios: &[String]) -> Result<(FixedPolicy, EnvId), String> {
        let named = format!("reference {} on {}", self.policy, self.env);
        let policy = FixedPolicy::named(&self.policy).ok_or_else(|| {
            let known: Vec<&str> = FixedPolicy::ALL.iter().map(|p| p.name()).collect();
            format!("{named}: unknown policy '{}' (one of {})", self.policy, known.join(", "))
        })?;
        let env: EnvId = self.env.parse().map_err(|e| format!("{named}: {e}"))?;
        policy.check(env.family(), env).map_err(|e| format!("{named}: {e}"))?;
        for scenario in scenarios {
            EnvSpec::new(env, scenario).map_err(|e| format!("{named}: {e}"))?;
        }
        Ok((policy, env))
    }

    fn dir(&self, experiment: &Path) -> PathBuf {
        experiment.join("references").join(&self.policy).join(&self.env)
    }

    /// The tests of it still to run on `scenarios`, `episodes` each (a test done is
    /// never redone: a fixed policy's episodes depend on nothing but the code and seed).
    ///
    /// # Errors
    /// If its directory cannot be made.
    pub fn jobs(&self, experiment: &Path, scenarios: &[String], episodes: u64) -> anyhow::Result<Vec<Job>> {
        let dir = self.dir(experiment);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(scenarios
            .iter()
            .filter(|scenario| !dir.join(format!("{scenario}.json")).exists())
            .map(|scenario| {
                let args: Vec<OsString> = [
                    "eval",
                    "--policy",
                    &self.policy,
                    "--env",
                    &self.env,
                    "--scenario",
                    scenario,
                    "--episodes",
                    &episodes.to_string(),
                    "--threads",
                    "1",
                    "--json",
                ]
                .map(OsString::from)
                .to_vec();
                Job {
                    what: format!("reference {} on {} {scenario}", self.policy, self.env),
                    work: 0.0,
                    args,
                    log: dir.join(format!("{scenario}.log")),
                    stdout_to: Some(dir.join(format!("{scenario}.json"))),
                }
            })
            .collect())
    }
}

/// `references.csv` of `references` on `scenarios`: the columns `policy`, `env`,
/// `scenario`, then `keys` from each test's JSON (the tests that have not run are left
/// out); no file for an experiment without references.
///
/// # Errors
/// If a test's JSON is malformed or the file cannot be written.
pub fn write_csv(
    experiment: &Path,
    references: &[Reference],
    scenarios: &[String],
    keys: &[&str],
) -> anyhow::Result<()> {
    if references.is_empty() {
        return Ok(());
    }
    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["policy", "env", "scenario"];
    header.extend(keys);
    out.write_record(&header)?;
    for reference in references {
        for scenario in scenarios {
            let path = reference.dir(experiment).join(format!("{scenario}.json"));
            let Ok(text) = std::fs::read_to_string(&path) else { continue };
            let test: serde_json::Value =
                serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
            let mut record = vec![reference.policy.clone(), reference.env.clone(), scenario.clone()];
            record.extend(cells_of(&test, keys));
            out.write_record(&record)?;
        }
    }
    RunDir::open(experiment).write("references.csv", &out.into_inner().context("writing the references")?)
}

/// The values of `keys` in a test's JSON, as CSV cells, empty where it has none (the
/// experiment's tables and the references').
pub(crate) fn cells_of<'a>(
    test: &'a serde_json::Value,
    keys: &'a [&str],
) -> impl Iterator<Item = String> + 'a {
    keys.iter().map(|key| match &test[*key] {
        serde_json::Value::Null => String::new(),
        value => value.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(policy: &str, env: &str) -> Reference {
        Reference { policy: policy.into(), env: env.into() }
    }

    #[test]
    fn references_are_checked_naming_the_problem() {
        let scenarios = vec!["switch-12".to_owned()];
        assert!(reference("thermostat", "tempreg-v4.1").resolve(&scenarios).is_ok());
        let refusal = |policy: &str, env: &str| reference(policy, env).resolve(&scenarios).unwrap_err();
        assert!(
            refusal("thermostatt", "tempreg-v4.1").contains("unknown policy 'thermostatt' (one of random,")
        );
        assert!(refusal("thermostat", "tempreg-v5").contains("reference thermostat on tempreg-v5"));
        assert!(refusal("energy-pump", "tempreg-v4.1").contains("is a MountainCar policy"));
        assert!(refusal("random", "mountaincar-v1").contains("unknown scenario 'switch-12'"));
    }

    /// A test runs once per scenario: its JSON there, the job is not made again.
    #[test]
    fn each_scenarios_test_is_a_job_until_its_json_is_there() {
        let dir = tempfile::tempdir().unwrap();
        let scenarios = vec!["standard".to_owned(), "hot".to_owned()];
        let thermostat = reference("thermostat", "tempreg-v4.1");
        let jobs = thermostat.jobs(dir.path(), &scenarios, 20).unwrap();
        assert_eq!(jobs.len(), 2);
        let args: Vec<&str> = jobs[1].args.iter().map(|a| a.to_str().unwrap()).collect();
        assert_eq!(
            args,
            [
                "eval",
                "--policy",
                "thermostat",
                "--env",
                "tempreg-v4.1",
                "--scenario",
                "hot",
                "--episodes",
                "20",
                "--threads",
                "1",
                "--json"
            ]
        );
        let json = dir.path().join("references/thermostat/tempreg-v4.1/standard.json");
        assert_eq!(jobs[0].stdout_to.as_deref(), Some(json.as_path()));
        std::fs::write(&json, r#"{"control_score": 0.5, "episodes": 20}"#).unwrap();
        let left = thermostat.jobs(dir.path(), &scenarios, 20).unwrap();
        assert_eq!(left.len(), 1);
        assert_eq!(left[0].what, "reference thermostat on tempreg-v4.1 hot");

        write_csv(dir.path(), &[thermostat], &scenarios, &["episodes", "control_score", "preheat_score"])
            .unwrap();
        let csv = std::fs::read_to_string(dir.path().join("references.csv")).unwrap();
        assert_eq!(
            csv,
            "policy,env,scenario,episodes,control_score,preheat_score\nthermostat,tempreg-v4.1,standard,20,0.5,\n"
        );
    }
}
