//! An experiment's reference policies: fixed policies (`eval --policy`) tested on the
//! experiment's scenarios beside its agents, with nothing to train. The temperature
//! task's thermostat is one: its control scores stand for the dissertation's "best
//! possible control" (section 4.5), which the report's fidelity table sets beside them.
//!
//! Their files, in the experiment's directory:
//!
//! ```text
//! references/NAME/ENV/SCENARIO.json   `eval --json` of the policy on the scenario
//! references/NAME/ENV/SCENARIO.log    its stderr
//! references.csv                      a row per reference, env and scenario
//! ```
//!
//! NAME is the policy's, with `-gamma-G` where the reference plans at another discount
//! than SPEC's, `-TERMS` where it is paid V4.1 without one of its terms and `-START` where
//! its episodes start inside at another rule than SPEC's.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use actor::FixedPolicy;
use anyhow::Context;
use envs::{EnvId, EnvSpec, InsideStart, Reading, V41Terms};
use serde::{Deserialize, Serialize};

use crate::pool::Job;
use runtime::RunDir;

/// A fixed policy tested on an env's scenarios, as an experiment file names it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// The policy, as `eval --policy` names it.
    pub policy: String,
    /// The env it acts in.
    pub env: String,
    /// The discount the planner plans with (`eval --gamma`) [default: SPEC's].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// V4.1's terms it is paid (`eval --v41-terms`) [default: all].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v41_terms: Option<V41Terms>,
    /// Where its episodes' inside temperature starts (`eval --inside-start`) [default: SPEC's].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inside_start: Option<InsideStart>,
}

impl Reference {
    /// Its policy and env, checked against `scenarios`.
    ///
    /// # Errors
    /// An unknown policy or env, a policy that cannot act in the env, a scenario the env
    /// does not have, or terms or a start the env does not take; each names the reference.
    pub fn resolve(&self, scenarios: &[String]) -> Result<(FixedPolicy, EnvId), String> {
        let named = format!("reference {} on {}", self.name(), self.env);
        let policy = FixedPolicy::named(&self.policy).ok_or_else(|| {
            let known: Vec<&str> = FixedPolicy::ALL.iter().map(|p| p.name()).collect();
            format!("{named}: unknown policy '{}' (one of {})", self.policy, known.join(", "))
        })?;
        let env: EnvId = self.env.parse().map_err(|e| format!("{named}: {e}"))?;
        policy.check(env.family(), env).map_err(|e| format!("{named}: {e}"))?;
        if let Some(gamma) = self.gamma {
            policy.check_gamma(gamma).map_err(|e| format!("{named}: {e}"))?;
        }
        let reading = Reading {
            v41_terms: self.v41_terms.unwrap_or_default(),
            inside_start: self.inside_start.unwrap_or_default(),
            ..Reading::default()
        };
        for scenario in scenarios {
            EnvSpec::new(env, scenario)
                .and_then(|spec| spec.with_reading(reading))
                .map_err(|e| format!("{named}: {e}"))?;
        }
        Ok((policy, env))
    }

    /// The policy's name, with the discount, the terms and the start where they are set.
    pub fn name(&self) -> String {
        let gamma = self.gamma.map(|g| format!("-gamma-{g}")).unwrap_or_default();
        let terms = self.v41_terms.map(|t| format!("-{}", t.name())).unwrap_or_default();
        let start = self.inside_start.map(|s| format!("-{}", s.name())).unwrap_or_default();
        format!("{}{gamma}{terms}{start}", self.policy)
    }

    fn dir(&self, experiment: &Path) -> PathBuf {
        experiment.join("references").join(self.name()).join(&self.env)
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
                let mut args: Vec<OsString> = [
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
                if let Some(gamma) = self.gamma {
                    args.extend(["--gamma".into(), gamma.to_string().into()]);
                }
                if let Some(terms) = self.v41_terms {
                    args.extend(["--v41-terms".into(), terms.name().into()]);
                }
                if let Some(start) = self.inside_start {
                    args.extend(["--inside-start".into(), start.name().into()]);
                }
                Job {
                    what: format!("reference {} on {} {scenario}", self.name(), self.env),
                    work: 0.0,
                    args,
                    log: dir.join(format!("{scenario}.log")),
                    stdout_to: Some(dir.join(format!("{scenario}.json"))),
                }
            })
            .collect())
    }
}

/// `references.csv` of `references` on `scenarios`: the columns `policy` (the
/// reference's [`Reference::name`]), `env`, `scenario`, then `keys` from each test's JSON
/// (the tests that have not run are left out); no file for an experiment without
/// references.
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
            let mut record = vec![reference.name(), reference.env.clone(), scenario.clone()];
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
        Reference { policy: policy.into(), env: env.into(), gamma: None, v41_terms: None, inside_start: None }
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
        let planner =
            |gamma, v41_terms| Reference { gamma, v41_terms, ..reference("planner", "tempreg-v4.1") };
        assert!(planner(Some(0.9), Some(V41Terms::WithoutBonus)).resolve(&scenarios).is_ok());
        let refused = |r: Reference| r.resolve(&scenarios).unwrap_err();
        assert!(
            refused(Reference { gamma: Some(0.9), ..reference("thermostat", "tempreg-v4.1") }).contains(
                "reference thermostat-gamma-0.9 on tempreg-v4.1: gamma applies to the planner only"
            )
        );
        assert!(refused(planner(Some(1.5), None)).contains("gamma must be in [0, 1]; got 1.5"));
        assert!(
            refused(Reference {
                v41_terms: Some(V41Terms::WithoutBonus),
                ..reference("planner", "tempreg-v4.0")
            })
            .contains("v41_terms")
        );
        let first_target = Reference {
            inside_start: Some(InsideStart::FirstTarget),
            ..reference("energy-pump", "mountaincar-v1")
        };
        let refusal = first_target.resolve(&["standard".to_owned()]).unwrap_err();
        assert!(
            refusal.starts_with("reference energy-pump-first-target on mountaincar-v1: ")
                && refusal.contains("inside_start"),
            "{refusal}"
        );
    }

    /// A planner at another discount, under V4.1 without a term and from another start is
    /// its own reference: its own directory and CSV name, and `eval` is told all three.
    #[test]
    fn a_reference_at_another_discount_terms_and_start_is_told_to_eval_and_named_apart() {
        let dir = tempfile::tempdir().unwrap();
        let scenarios = vec!["standard".to_owned()];
        let planner = Reference {
            gamma: Some(0.9),
            v41_terms: Some(V41Terms::WithoutBonus),
            inside_start: Some(InsideStart::FirstTarget),
            ..reference("planner", "tempreg-v4.1")
        };
        assert_eq!(planner.name(), "planner-gamma-0.9-without-bonus-first-target");
        assert!(planner.resolve(&scenarios).is_ok());
        let jobs = planner.jobs(dir.path(), &scenarios, 20).unwrap();
        let args: Vec<&str> = jobs[0].args.iter().map(|a| a.to_str().unwrap()).collect();
        assert_eq!(
            args[args.len() - 6..],
            ["--gamma", "0.9", "--v41-terms", "without-bonus", "--inside-start", "first-target"]
        );
        let json = dir
            .path()
            .join("references/planner-gamma-0.9-without-bonus-first-target/tempreg-v4.1/standard.json");
        assert_eq!(jobs[0].stdout_to.as_deref(), Some(json.as_path()));
        std::fs::write(&json, r#"{"control_score": 0.6}"#).unwrap();
        write_csv(
            dir.path(),
            &[planner, reference("planner", "tempreg-v4.1")],
            &scenarios,
            &["control_score"],
        )
        .unwrap();
        let csv = std::fs::read_to_string(dir.path().join("references.csv")).unwrap();
        assert_eq!(
            csv,
            "policy,env,scenario,control_score\nplanner-gamma-0.9-without-bonus-first-target,tempreg-v4.1,standard,0.6\n"
        );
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
