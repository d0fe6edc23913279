//! Env ids and scenario names as used on the command line, in configs and in logs, and
//! the enum that builds and steps whichever env they name.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::env::{Env, Step};
use crate::mountain_car::{MountainCar, MountainCarEpisode, MountainCarReward, MountainCarScenario};
use crate::reading::Reading;
use crate::tempreg::{TempReg, TempRegEpisode, TempRegParams, TempRegReward, TempRegScenario};

/// The five env ids: an environment together with its reward structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum EnvId {
    /// MountainCar with the MCV1 reward.
    #[serde(rename = "mountaincar-v1")]
    MountainCarV1,
    /// MountainCar with the MCV2 reward.
    #[serde(rename = "mountaincar-v2")]
    MountainCarV2,
    /// Temperature regulation with the V4.0 reward.
    #[serde(rename = "tempreg-v4.0")]
    TempRegV40,
    /// Temperature regulation with the V4.1 reward.
    #[serde(rename = "tempreg-v4.1")]
    TempRegV41,
    /// Temperature regulation with the V4.2 reward.
    #[serde(rename = "tempreg-v4.2")]
    TempRegV42,
}

impl EnvId {
    /// Every env id.
    pub const ALL: [Self; 5] =
        [Self::MountainCarV1, Self::MountainCarV2, Self::TempRegV40, Self::TempRegV41, Self::TempRegV42];

    /// The id as written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::MountainCarV1 => "mountaincar-v1",
            Self::MountainCarV2 => "mountaincar-v2",
            Self::TempRegV40 => "tempreg-v4.0",
            Self::TempRegV41 => "tempreg-v4.1",
            Self::TempRegV42 => "tempreg-v4.2",
        }
    }

    /// Which environment family the id belongs to.
    pub fn family(self) -> Family {
        match self {
            Self::MountainCarV1 | Self::MountainCarV2 => Family::MountainCar,
            Self::TempRegV40 | Self::TempRegV41 | Self::TempRegV42 => Family::TempReg,
        }
    }

    /// Names of the scenarios this env can run.
    pub fn scenario_names(self) -> Vec<&'static str> {
        match self.family() {
            Family::MountainCar => MountainCarScenario::ALL.iter().map(|s| s.name()).collect(),
            Family::TempReg => TempRegScenario::ALL.iter().map(|s| s.name()).collect(),
        }
    }
}

impl fmt::Display for EnvId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for EnvId {
    type Err = SpecError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|id| id.name() == s).ok_or_else(|| SpecError::UnknownEnv(s.to_owned()))
    }
}

/// The two environments of the dissertation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    /// Chapter 3.
    MountainCar,
    /// Chapter 4.
    TempReg,
}

impl Family {
    /// The standard range of each observation value. Networks derive their fixed input
    /// scaling from these and keep it in every scenario, so values outside the training
    /// range (a countdown of 144, a hot climate) reach the network as such.
    pub fn observation_ranges(self) -> Vec<(f32, f32)> {
        match self {
            // Position over the standard track, velocity over Gymnasium's speed limit.
            Self::MountainCar => vec![(-1.2, 0.6), (-0.07, 0.07)],
            Self::TempReg => {
                let temperature = (-11.0, 30.0);
                let outside = (-6.0, 25.0);
                // The countdown over the standard switch interval, so its last steps stay apart.
                let countdown = (1.0, crate::tempreg::STANDARD_SWITCH_INTERVAL as f32);
                let flag = (0.0, 1.0);
                vec![temperature, outside, outside, temperature, temperature, countdown, flag, flag, flag]
            }
        }
    }
}

/// A scenario of either family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// A MountainCar scenario.
    MountainCar(MountainCarScenario),
    /// A temperature-regulation scenario.
    TempReg(TempRegScenario),
}

impl Scenario {
    /// The scenario's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::MountainCar(s) => s.name(),
            Self::TempReg(s) => s.name(),
        }
    }
}

/// A bad env id or scenario name, with what would have been accepted.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    /// Not one of [`EnvId::ALL`].
    #[error(
        "unknown env '{0}'; expected one of: mountaincar-v1, mountaincar-v2, tempreg-v4.0, tempreg-v4.1, tempreg-v4.2"
    )]
    UnknownEnv(String),
    /// Not a scenario of that env.
    #[error("unknown scenario '{name}' for {env}; expected one of: {}", env.scenario_names().join(", "))]
    UnknownScenario {
        /// The env asked for.
        env: EnvId,
        /// The rejected name.
        name: String,
    },
    /// A reading of a rule the env does not have.
    #[error("{key} is a reading of {applies_to}'s reward, not of {env}'s; leave it at its default")]
    ReadingDoesNotApply {
        /// The env asked for.
        env: EnvId,
        /// The reading's config key.
        key: &'static str,
        /// The env whose rule it reads.
        applies_to: EnvId,
    },
    /// A reading of the temperature envs' start for another env.
    #[error("{key} reads how a temperature episode starts, not {env}'s; leave it at its default")]
    StartDoesNotApply {
        /// The env asked for.
        env: EnvId,
        /// The reading's config key.
        key: &'static str,
    },
}

/// An env id with a scenario: everything needed to build an env.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EnvSpec {
    /// Environment and reward structure.
    pub id: EnvId,
    /// Test scenario.
    pub scenario: Scenario,
    /// How the rules the dissertation leaves open are read (SPEC's unless chosen).
    pub reading: Reading,
}

impl EnvSpec {
    /// Looks up `scenario` among the scenarios of `id`.
    ///
    /// # Errors
    /// If the name is not a scenario of that env.
    pub fn new(id: EnvId, scenario: &str) -> Result<Self, SpecError> {
        let unknown = || SpecError::UnknownScenario { env: id, name: scenario.to_owned() };
        let scenario = match id.family() {
            Family::MountainCar => Scenario::MountainCar(
                *MountainCarScenario::ALL.iter().find(|s| s.name() == scenario).ok_or_else(unknown)?,
            ),
            Family::TempReg => Scenario::TempReg(
                *TempRegScenario::ALL.iter().find(|s| s.name() == scenario).ok_or_else(unknown)?,
            ),
        };
        Ok(Self { id, scenario, reading: Reading::default() })
    }

    /// The spec with its open rules read as `reading` says.
    ///
    /// # Errors
    /// If `reading` changes a rule this env does not have (V4.1's terms, MCV2's records).
    pub fn with_reading(self, reading: Reading) -> Result<Self, SpecError> {
        let defaults = Reading::default();
        let variants = [
            (reading.bonus_step != defaults.bonus_step, "bonus_step", EnvId::TempRegV41),
            (reading.v41_terms != defaults.v41_terms, "v41_terms", EnvId::TempRegV41),
            (reading.mcv2_records != defaults.mcv2_records, "mcv2_records", EnvId::MountainCarV2),
            (
                reading.mcv2_record_start != defaults.mcv2_record_start,
                "mcv2_record_start",
                EnvId::MountainCarV2,
            ),
        ];
        for (changed, key, applies_to) in variants {
            if changed && self.id != applies_to {
                return Err(SpecError::ReadingDoesNotApply { env: self.id, key, applies_to });
            }
        }
        if reading.inside_start != defaults.inside_start && self.id.family() != Family::TempReg {
            return Err(SpecError::StartDoesNotApply { env: self.id, key: "inside_start" });
        }
        Ok(Self { reading, ..self })
    }

    /// The most steps an episode of this scenario takes (its time limit).
    pub fn step_limit(&self) -> u32 {
        match self.scenario {
            Scenario::MountainCar(s) => s.params().max_steps,
            Scenario::TempReg(s) => s.params().episode_steps,
        }
    }

    /// The env on its standard scenario.
    pub fn standard(id: EnvId) -> Self {
        Self::new(id, "standard").expect("every env has a standard scenario")
    }

    /// Builds the env with its first episode drawn from `seed`.
    pub fn build(&self, seed: u64) -> AnyEnv {
        match (self.id, self.scenario) {
            (EnvId::MountainCarV1 | EnvId::MountainCarV2, Scenario::MountainCar(s)) => {
                let reward = if self.id == EnvId::MountainCarV1 {
                    MountainCarReward::V1
                } else {
                    MountainCarReward::V2
                };
                AnyEnv::MountainCar(MountainCar::with_reading(s.params(), reward, self.reading, seed))
            }
            (EnvId::TempRegV40 | EnvId::TempRegV41 | EnvId::TempRegV42, Scenario::TempReg(_)) => {
                let (params, reward) = self.tempreg().expect("a temperature id with a temperature scenario");
                AnyEnv::TempReg(TempReg::with_reading(params, reward, self.reading, seed))
            }
            _ => unreachable!("EnvSpec::new pairs every id with a scenario of its own family"),
        }
    }

    /// A temperature spec's scenario parameters and reward structure; `None` for MountainCar.
    pub fn tempreg(&self) -> Option<(TempRegParams, TempRegReward)> {
        let Scenario::TempReg(scenario) = self.scenario else { return None };
        let reward = match self.id {
            EnvId::TempRegV40 => TempRegReward::V40,
            EnvId::TempRegV41 => TempRegReward::V41,
            EnvId::TempRegV42 => TempRegReward::V42,
            EnvId::MountainCarV1 | EnvId::MountainCarV2 => return None,
        };
        Some((scenario.params(), reward))
    }
}

impl fmt::Display for EnvSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.id, self.scenario.name())
    }
}

/// Either environment, dispatched by a match instead of a virtual call so a batch of
/// them steps without indirection.
#[derive(Clone, Debug)]
pub enum AnyEnv {
    /// A MountainCar env.
    MountainCar(MountainCar),
    /// A temperature-regulation env.
    TempReg(TempReg),
}

/// What the episode so far did, for the metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EpisodeSummary {
    /// A MountainCar episode.
    MountainCar(MountainCarEpisode),
    /// A temperature-regulation episode.
    TempReg(TempRegEpisode),
}

impl EpisodeSummary {
    /// Steps the episode has taken.
    pub fn steps(&self) -> u32 {
        match self {
            Self::MountainCar(e) => e.steps,
            Self::TempReg(e) => e.steps,
        }
    }
}

impl AnyEnv {
    /// The current episode's summary.
    pub fn episode(&self) -> EpisodeSummary {
        match self {
            Self::MountainCar(e) => EpisodeSummary::MountainCar(e.episode()),
            Self::TempReg(e) => EpisodeSummary::TempReg(e.episode()),
        }
    }
}

macro_rules! dispatch {
    ($self:ident, $env:ident => $body:expr) => {
        match $self {
            AnyEnv::MountainCar($env) => $body,
            AnyEnv::TempReg($env) => $body,
        }
    };
}

impl Env for AnyEnv {
    fn observation_len(&self) -> usize {
        dispatch!(self, e => e.observation_len())
    }

    fn action_count(&self) -> usize {
        dispatch!(self, e => e.action_count())
    }

    fn reseed(&mut self, seed: u64) {
        dispatch!(self, e => e.reseed(seed))
    }

    fn reset(&mut self) {
        dispatch!(self, e => e.reset())
    }

    fn step(&mut self, action: usize) -> Step {
        dispatch!(self, e => e.step(action))
    }

    fn observe(&self, out: &mut [f32]) {
        dispatch!(self, e => e.observe(out))
    }

    fn observe_exact(&self, out: &mut [f64]) {
        dispatch!(self, e => e.observe_exact(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_through_their_names() {
        for id in EnvId::ALL {
            assert_eq!(id.name().parse::<EnvId>(), Ok(id));
            assert_eq!(id.to_string(), id.name());
        }
    }

    #[test]
    fn the_step_limit_is_the_scenarios() {
        assert_eq!(EnvSpec::standard(EnvId::MountainCarV1).step_limit(), 200);
        assert_eq!(EnvSpec::new(EnvId::MountainCarV2, "extended").unwrap().step_limit(), 400);
        assert_eq!(EnvSpec::standard(EnvId::TempRegV41).step_limit(), 288);
    }

    #[test]
    fn a_reading_of_another_envs_rule_is_refused_by_name() {
        let shows_1 = Reading { bonus_step: crate::BonusStep::Shows1, ..Reading::default() };
        let err = EnvSpec::standard(EnvId::TempRegV40).with_reading(shows_1).unwrap_err().to_string();
        assert!(
            err.contains("bonus_step") && err.contains("tempreg-v4.1") && err.contains("tempreg-v4.0"),
            "{err}"
        );
        assert_eq!(EnvSpec::standard(EnvId::TempRegV41).with_reading(shows_1).unwrap().reading, shows_1);
        let no_bonus = Reading { v41_terms: crate::V41Terms::WithoutBonus, ..Reading::default() };
        let err = EnvSpec::standard(EnvId::TempRegV42).with_reading(no_bonus).unwrap_err().to_string();
        assert!(err.contains("v41_terms") && err.contains("tempreg-v4.1"), "{err}");
        assert_eq!(EnvSpec::standard(EnvId::TempRegV41).with_reading(no_bonus).unwrap().reading, no_bonus);
        let training = Reading { mcv2_records: crate::RecordScope::Training, ..Reading::default() };
        let err = EnvSpec::standard(EnvId::MountainCarV1).with_reading(training).unwrap_err().to_string();
        assert!(err.contains("mcv2_records") && err.contains("mountaincar-v2"), "{err}");
        assert!(EnvSpec::standard(EnvId::MountainCarV2).with_reading(training).is_ok());
    }

    #[test]
    fn unknown_names_list_the_choices() {
        let err = "cartpole".parse::<EnvId>().unwrap_err().to_string();
        assert!(err.contains("'cartpole'") && err.contains("tempreg-v4.1"), "{err}");
        let err = EnvSpec::new(EnvId::TempRegV41, "steep").unwrap_err().to_string();
        assert!(err.contains("'steep'") && err.contains("switch-144"), "{err}");
        let err = EnvSpec::new(EnvId::MountainCarV2, "hot").unwrap_err().to_string();
        assert!(err.contains("mirrored"), "{err}");
    }

    #[test]
    fn every_scenario_of_every_env_builds() {
        for id in EnvId::ALL {
            for name in id.scenario_names() {
                let spec = EnvSpec::new(id, name).unwrap();
                let mut env = spec.build(1);
                assert_eq!(id.family().observation_ranges().len(), env.observation_len());
                let mut obs = vec![0.0; env.observation_len()];
                env.observe(&mut obs);
                let step = env.step(env.action_count() - 1);
                assert!(step.reward.is_finite(), "{spec}");
                assert_eq!(spec.to_string(), format!("{}/{name}", id.name()));
            }
        }
    }
}
