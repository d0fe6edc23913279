//! The training configuration: the dissertation's presets (docs/choices.md), a TOML file
//! on top, an overlay of keys (the command line's flags) on top of that, and the checks
//! every value passes before any work starts.

use std::path::Path;

use actor::{Exploration, LinearSchedule, TimeLimit};
use envs::{
    BonusStep, Env, EnvId, EnvSpec, Family, InsideStart, Reading, RecordScope, RecordStart, V41Terms,
};
use learner::{Algorithm, Backend, LearnerConfig, Loss, Network, ReplayKind};
use protocol::{NetworkLayout, OneHot};
use serde::{Deserialize, Serialize};

use crate::UsageError;

/// The dissertation's hyper-parameter presets (docs/choices.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// MountainCar base parameters (algorithm comparison, sweeps).
    MountaincarBase,
    /// MountainCar final parameters (DDQN).
    MountaincarFinal,
    /// Temperature base parameters.
    TempregBase,
    /// Temperature final parameters (DDQN).
    TempregFinal,
    /// The temperature final parameters with the raw observations as the network's
    /// inputs, the reading that comes nearest the dissertation (docs/results, issue 19).
    TempregFinalRaw,
    /// The temperature final parameters with every episode started at its first target
    /// (`inside_start = "first-target"`), the reading under which the final agents hold
    /// the published band (docs/results, issue 19, gap 2).
    TempregFinalFirstTarget,
    /// The temperature final parameters with both: raw observations and every episode
    /// started at its first target, the reading that reproduces the most of the
    /// dissertation's temperature rows (docs/results, issue 19).
    TempregFinalRawFirstTarget,
}

impl Preset {
    /// Every preset, in the order the command line lists them.
    pub const ALL: [Self; 7] = [
        Self::MountaincarBase,
        Self::MountaincarFinal,
        Self::TempregBase,
        Self::TempregFinal,
        Self::TempregFinalRaw,
        Self::TempregFinalFirstTarget,
        Self::TempregFinalRawFirstTarget,
    ];

    /// The preset called `name` on the command line and in configs.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|preset| preset.name() == name)
    }

    /// The final preset of an env's family, the default.
    pub fn final_for(id: EnvId) -> Self {
        match id.family() {
            Family::MountainCar => Self::MountaincarFinal,
            Family::TempReg => Self::TempregFinal,
        }
    }

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::MountaincarBase => "mountaincar-base",
            Self::MountaincarFinal => "mountaincar-final",
            Self::TempregBase => "tempreg-base",
            Self::TempregFinal => "tempreg-final",
            Self::TempregFinalRaw => "tempreg-final-raw",
            Self::TempregFinalFirstTarget => "tempreg-final-first-target",
            Self::TempregFinalRawFirstTarget => "tempreg-final-raw-first-target",
        }
    }

    fn family(self) -> Family {
        match self {
            Self::MountaincarBase | Self::MountaincarFinal => Family::MountainCar,
            Self::TempregBase
            | Self::TempregFinal
            | Self::TempregFinalRaw
            | Self::TempregFinalFirstTarget
            | Self::TempregFinalRawFirstTarget => Family::TempReg,
        }
    }
}

/// Everything a training run needs; saved as `config.toml` in the run directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Env id (environment and reward structure).
    pub env: EnvId,
    /// Scenario trained on.
    pub scenario: String,
    /// Preset the values started from.
    pub preset: Preset,
    /// Seed of every random stream of the run.
    pub seed: u64,
    /// Training episodes (summed over all env copies).
    pub episodes: u64,
    /// Actor components on the learner's host.
    pub actors: u32,
    /// Actor slots for actors on other hosts, after the local ones; a run that listens
    /// (`--listen`) gives them to joining hosts.
    #[serde(default)]
    pub remote_actors: u32,
    /// Env copies each actor steps.
    pub envs_per_actor: usize,
    /// How actors explore.
    #[serde(default)]
    pub exploration: Exploration,
    /// Exploration rate at the start.
    pub eps_start: f64,
    /// Exploration rate after the decay.
    pub eps_min: f64,
    /// Env steps over which epsilon decays linearly.
    pub eps_decay_steps: u64,
    /// Rewards each transition sums before it bootstraps (n-step returns; 1: none).
    #[serde(default = "one_step")]
    pub n_step: usize,
    /// Gradient steps per env step once the memory holds a batch.
    pub replay_ratio: f64,
    /// Gradient steps between weight snapshots sent to the actors.
    pub sync_every: u64,
    /// Training episodes between validations.
    pub validation_interval: u64,
    /// Greedy episodes per validation (0: no validation).
    pub validation_episodes: u64,
    /// How the network scales its inputs (a variant; SPEC's ranges by default).
    #[serde(default)]
    pub observation_scaling: ObservationScaling,
    /// What transitions that reach a time limit bootstrap from (a variant).
    #[serde(default)]
    pub time_limit: TimeLimit,
    /// The step V4.1's +20 is paid on (a variant, tempreg-v4.1 only).
    #[serde(default)]
    pub bonus_step: BonusStep,
    /// Which of V4.1's terms are paid (an ablation, tempreg-v4.1 only).
    #[serde(default)]
    pub v41_terms: V41Terms,
    /// How long MCV2's records last (a variant, mountaincar-v2 only).
    #[serde(default)]
    pub mcv2_records: RecordScope,
    /// What MCV2's records start from (a variant, mountaincar-v2 only).
    #[serde(default)]
    pub mcv2_record_start: RecordStart,
    /// Where a temperature episode's inside temperature starts (a variant, tempreg only).
    #[serde(default)]
    pub inside_start: InsideStart,
    /// Whether every validated network is kept, as `validated-EPISODE.bin` beside
    /// `best.bin`, for ensembles and averages of a run's networks (off: a run keeps its
    /// last and its best). Written only where on, so a run's config.toml reads as before.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_validated: bool,
    /// How many of the last validated networks `averaged.bin` is the mean of, written at
    /// the end of training from their kept files (so it needs `keep_validated`): one
    /// network whose every parameter is theirs averaged (docs/results/README.md, "One
    /// network of a run's last validated weights"). 0, the default: none, and not written.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub average_last: u64,
    /// The learner's parameters.
    pub learner: LearnerConfig,
}

/// Whether a count is 0 (a field written only where set).
#[expect(clippy::trivially_copy_pass_by_ref, reason = "serde's skip_serializing_if passes a reference")]
fn is_zero(count: &u64) -> bool {
    *count == 0
}

/// The discount of every preset (SPEC: "γ = 0.99 everywhere").
pub const GAMMA: f64 = 0.99;

/// How the network scales each observation value before its first layer. SPEC fixes
/// ranges mapped onto [-1, 1]; the seed does not say whether its networks scaled at all.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObservationScaling {
    /// SPEC: each value's standard range onto [-1, 1].
    #[default]
    Spec,
    /// The raw values (temperatures in degrees, the countdown in steps).
    None,
    /// SPEC's scaling but the temperature task's countdown raw, in steps.
    RawCountdown,
    /// SPEC's scaling but the temperature task's countdown one-hot: an indicator for
    /// each of the standard switch interval's 24 values (a longer countdown reads as 24).
    OneHotCountdown,
    /// SPEC's scaling with the countdown's 24 indicators beside its scaled value.
    OneHotAndCountdown,
    /// SPEC's scaling with the countdown over the range the seed gives it, {1, …, 288}
    /// (section 4.2), not over the standard switch interval.
    SeedCountdownRange,
}

impl ObservationScaling {
    /// Every reading.
    pub const ALL: [Self; 6] = [
        Self::Spec,
        Self::None,
        Self::RawCountdown,
        Self::OneHotCountdown,
        Self::OneHotAndCountdown,
        Self::SeedCountdownRange,
    ];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::Spec => "spec",
            Self::None => "none",
            Self::RawCountdown => "raw-countdown",
            Self::OneHotCountdown => "one-hot-countdown",
            Self::OneHotAndCountdown => "one-hot-and-countdown",
            Self::SeedCountdownRange => "seed-countdown-range",
        }
    }

    /// Whether it reads the temperature task's countdown otherwise than SPEC.
    fn of_the_countdown(self) -> bool {
        !matches!(self, Self::Spec | Self::None)
    }

    /// The `(low, high)` range each value of `family`'s observations is mapped from onto
    /// [-1, 1]; (-1, 1) leaves a value as it is.
    fn ranges(self, family: Family) -> Vec<(f32, f32)> {
        let mut ranges = family.observation_ranges();
        match self {
            Self::Spec | Self::OneHotCountdown | Self::OneHotAndCountdown => {}
            Self::None => ranges.fill((-1.0, 1.0)),
            Self::RawCountdown => ranges[envs::tempreg::OBS_COUNTDOWN] = (-1.0, 1.0),
            Self::SeedCountdownRange => {
                ranges[envs::tempreg::OBS_COUNTDOWN] = (1.0, envs::tempreg::SEED_COUNTDOWN_MAX as f32);
            }
        }
        ranges
    }
}

impl TrainConfig {
    /// The preset's values for `env`.
    pub fn preset(preset: Preset, env: EnvId) -> Self {
        let mountaincar = preset.family() == Family::MountainCar;
        let (lr, eps_min, decay, memory, batch, target) = match preset {
            Preset::MountaincarBase => (5e-4, 0.01, 20_000, 20_000, 128, 1000),
            Preset::MountaincarFinal => (5e-4, 0.05, 50_000, 100_000, 512, 1000),
            Preset::TempregBase => (1e-4, 0.01, 57_600, 28_800, 128, 1440),
            Preset::TempregFinal
            | Preset::TempregFinalRaw
            | Preset::TempregFinalFirstTarget
            | Preset::TempregFinalRawFirstTarget => (2.5e-4, 0.001, 28_800, 57_600, 256, 14_400),
        };
        // The dissertation's final choice; the base presets are for every algorithm.
        let (rule, network, replay) = Algorithm::Ddqn.axes();
        let episodes = match (preset, env) {
            (Preset::MountaincarFinal, EnvId::MountainCarV2) => 1350,
            (
                Preset::TempregFinal
                | Preset::TempregFinalRaw
                | Preset::TempregFinalFirstTarget
                | Preset::TempregFinalRawFirstTarget,
                EnvId::TempRegV40,
            ) => 1000,
            _ => 1500,
        };
        Self {
            env,
            scenario: "standard".to_owned(),
            preset,
            seed: 0,
            episodes,
            actors: 1,
            remote_actors: 0,
            envs_per_actor: 1,
            exploration: Exploration::Linear,
            eps_start: 1.0,
            eps_min,
            eps_decay_steps: decay,
            n_step: 1,
            replay_ratio: 1.0,
            sync_every: 1,
            validation_interval: 50,
            validation_episodes: 100,
            observation_scaling: if matches!(
                preset,
                Preset::TempregFinalRaw | Preset::TempregFinalRawFirstTarget
            ) {
                ObservationScaling::None
            } else {
                ObservationScaling::Spec
            },
            time_limit: TimeLimit::Bootstrap,
            bonus_step: BonusStep::TakenAt1,
            v41_terms: V41Terms::All,
            mcv2_records: RecordScope::Episode,
            mcv2_record_start: RecordStart::Start,
            inside_start: if matches!(
                preset,
                Preset::TempregFinalFirstTarget | Preset::TempregFinalRawFirstTarget
            ) {
                InsideStart::FirstTarget
            } else {
                InsideStart::Uniform
            },
            keep_validated: false,
            average_last: 0,
            learner: LearnerConfig {
                target: rule,
                network,
                replay,
                loss: Loss::Mse,
                learning_rate: lr,
                learning_rate_decay_updates: 0,
                learning_rate_final: 0.0,
                gamma: GAMMA,
                gamma_rise_updates: 0,
                gamma_final: 0.0,
                batch_size: batch,
                memory_size: memory,
                target_update: target,
                target_tau: 1.0,
                per_tau: 0.7,
                per_beta: 0.5,
                hidden: if mountaincar { vec![256] } else { vec![128, 128] },
                backend: Backend::Fused,
                adam_epsilon: 1e-5,
                learning_starts: 0,
                advantage_learning: 0.0,
                update_threads: 1,
            },
        }
    }

    /// The config of a `file` (TOML, optional) and an `overlay` of keys, such as the
    /// command line's flags: the preset (the overlay's `preset`, the file's, or the
    /// final one of the env), the file's keys over it, the overlay's keys over both, then
    /// [`TrainConfig::validate_to_start`].
    ///
    /// # Errors
    /// A usage error naming the file or key and the problem.
    pub fn resolve(file: Option<&Path>, mut overlay: toml::Table) -> anyhow::Result<(Self, EnvSpec)> {
        let mut table = file.map(read_table).transpose()?.unwrap_or_default();
        for key in ["env", "preset"] {
            if let Some(value) = overlay.remove(key) {
                table.insert(key.to_owned(), value);
            }
        }
        let in_file = |problem: String| match file {
            Some(path) => UsageError(format!("--config {}: {problem}", path.display())),
            None => UsageError(problem),
        };
        let config = Self::from_table(table).map_err(in_file)?.overlay(overlay).map_err(UsageError)?;
        let spec = config.validate_to_start()?;
        Ok((config, spec))
    }

    /// The config a table of config keys describes: its `preset` (or the final one of
    /// its `env`, tempreg-v4.1 by default) with the table's keys over it. Not yet
    /// validated.
    ///
    /// # Errors
    /// A key that is unknown or of the wrong type, an unknown env or preset, in words.
    pub fn from_table(table: toml::Table) -> Result<Self, String> {
        let named = |key: &str| table.get(key).map(|v| v.as_str().map(str::to_owned));
        let env = match named("env") {
            Some(name) => {
                name.and_then(|n| n.parse::<EnvId>().ok()).ok_or_else(|| "env: not an env id".to_owned())?
            }
            None => EnvId::TempRegV41,
        };
        let preset = match named("preset") {
            Some(name) => name
                .and_then(|n| Preset::from_name(&n))
                .ok_or_else(|| "preset: not a preset name".to_owned())?,
            None => Preset::final_for(env),
        };
        let mut config = Self::preset(preset, env).overlay(table)?;
        config.env = env;
        config.preset = preset;
        Ok(config)
    }

    /// This config with the keys of `overlay` replacing its own.
    fn overlay(self, overlay: toml::Table) -> Result<Self, String> {
        let mut merged = toml::Table::try_from(&self).expect("a config serialises to TOML");
        merge(&mut merged, overlay)?;
        merged.try_into().map_err(|e: toml::de::Error| e.to_string())
    }

    /// The network shape for `spec`: the hidden layers and the env's fixed input
    /// scaling, mapping each standard range onto [-1, 1] (unless `observation_scaling`
    /// says otherwise).
    pub fn network_layout(&self, spec: &EnvSpec) -> NetworkLayout {
        let scaled = NetworkLayout::scaled(
            &self.observation_scaling.ranges(spec.id.family()),
            self.learner.hidden.clone(),
            spec.build(0).action_count(),
            self.learner.network == Network::Dueling,
        );
        let one_hot = |keep_value| OneHot {
            input: envs::tempreg::OBS_COUNTDOWN,
            count: envs::tempreg::STANDARD_SWITCH_INTERVAL,
            keep_value,
        };
        let one_hot = match self.observation_scaling {
            ObservationScaling::OneHotCountdown => Some(one_hot(false)),
            ObservationScaling::OneHotAndCountdown => Some(one_hot(true)),
            _ => None,
        };
        NetworkLayout { one_hot, ..scaled }
    }

    /// How the env reads the rules the dissertation leaves open.
    pub fn reading(&self) -> Reading {
        Reading {
            bonus_step: self.bonus_step,
            v41_terms: self.v41_terms,
            mcv2_records: self.mcv2_records,
            mcv2_record_start: self.mcv2_record_start,
            inside_start: self.inside_start,
        }
    }

    /// The env `id` on `scenario` as this run reads the open rules: the run's reading on
    /// its own env, SPEC's on another of its family (the run chose no rule of that env),
    /// so that a model is tested under the rules it was trained with.
    ///
    /// # Errors
    /// If `scenario` is not one of `id`'s.
    pub fn env_spec_on(&self, id: EnvId, scenario: &str) -> Result<EnvSpec, UsageError> {
        let spec = EnvSpec::new(id, scenario).map_err(|e| UsageError(e.to_string()))?;
        if id != self.env {
            return Ok(spec);
        }
        spec.with_reading(self.reading()).map_err(|e| UsageError(e.to_string()))
    }

    /// The linear ε schedule of the config's `eps_*` keys.
    pub fn epsilon_schedule(&self) -> LinearSchedule {
        LinearSchedule { start: self.eps_start, end: self.eps_min, steps: self.eps_decay_steps }
    }

    /// The exploration rate a run reports when the learner has `env_steps` (the mean
    /// over actors for Ape-X exploration).
    pub fn epsilon_at(&self, env_steps: u64) -> f64 {
        self.exploration.mean_epsilon(&self.epsilon_schedule(), self.slots(), env_steps)
    }

    /// Actor slots of the run: the local actors', then the remote ones'.
    pub fn slots(&self) -> u32 {
        self.actors.saturating_add(self.remote_actors)
    }

    /// Checks every value; the first problem found names its field and allowed range.
    ///
    /// # Errors
    /// A usage error.
    pub fn validate(&self) -> Result<EnvSpec, UsageError> {
        let spec = EnvSpec::new(self.env, &self.scenario)
            .and_then(|spec| spec.with_reading(self.reading()))
            .map_err(|e| UsageError(e.to_string()))?;
        if self.preset.family() != self.env.family() {
            return Err(UsageError(format!("preset {:?} does not fit {}", self.preset, self.env)));
        }
        if self.observation_scaling.of_the_countdown() && self.env.family() != Family::TempReg {
            return Err(UsageError(format!(
                "observation_scaling {} is for the temperature task's countdown; {} has none",
                self.observation_scaling.name(),
                self.env
            )));
        }
        let l = &self.learner;
        let bounded = |value: u64, max: u64| (1..=max).contains(&value);
        let checks: [(bool, &str, &str); 42] = [
            (bounded(self.episodes, MAX_EPISODES), "episodes", "in 1..=1000000000"),
            (u64::from(self.actors) <= MAX_ACTORS, "actors", "in 0..=1024"),
            (u64::from(self.remote_actors) <= MAX_ACTORS, "remote_actors", "in 0..=1024"),
            (self.slots() >= 1, "actors", "at least 1 when remote_actors is 0"),
            (bounded(self.envs_per_actor as u64, MAX_ENVS_PER_ACTOR), "envs_per_actor", "in 1..=1024"),
            ((0.0..=1.0).contains(&self.eps_start), "eps_start", "in [0, 1]"),
            ((0.0..=self.eps_start).contains(&self.eps_min), "eps_min", "in [0, eps_start]"),
            ((1..=255).contains(&self.n_step), "n_step", "in 1..=255"),
            ((0.0..=MAX_REPLAY_RATIO).contains(&self.replay_ratio), "replay_ratio", "in [0, 1000]"),
            (self.sync_every >= 1, "sync_every", "at least 1"),
            (self.validation_interval >= 1, "validation_interval", "at least 1"),
            (self.validation_episodes <= MAX_VALIDATION_EPISODES, "validation_episodes", "at most 1000000"),
            // Nothing would be kept, nor averaged, and the run would end without saying why.
            (
                !self.keep_validated || self.validation_episodes > 0,
                "keep_validated",
                "false when validation_episodes is 0",
            ),
            (self.average_last == 0 || self.keep_validated, "average_last", "0 without keep_validated"),
            (
                self.average_last <= self.episodes / self.validation_interval.max(1),
                "average_last",
                "at most the run's validations (episodes / validation_interval)",
            ),
            (l.learning_rate > 0.0 && l.learning_rate <= 1.0, "learning_rate", "in (0, 1]"),
            ((0.0..=1.0).contains(&l.learning_rate_final), "learning_rate_final", "in [0, 1]"),
            (
                l.learning_rate_decay_updates > 0 || l.learning_rate_final == 0.0,
                "learning_rate_final",
                "0 without learning_rate_decay_updates",
            ),
            (l.learning_rate_decay_updates <= MAX_STEPS, "learning_rate_decay_updates", "at most 2^53"),
            ((0.0..=1.0).contains(&l.gamma), "gamma", "in [0, 1]"),
            ((0.0..=1.0).contains(&l.gamma_final), "gamma_final", "in [0, 1]"),
            (l.gamma_rise_updates > 0 || l.gamma_final == 0.0, "gamma_final", "0 without gamma_rise_updates"),
            (l.gamma_rise_updates <= MAX_STEPS, "gamma_rise_updates", "at most 2^53"),
            // 1 − γ falls geometrically, from a positive start to a positive end.
            (l.gamma_rise_updates == 0 || l.gamma < 1.0, "gamma", "below 1 with gamma_rise_updates"),
            (l.gamma_rise_updates == 0 || l.gamma_final < 1.0, "gamma_final", "below 1"),
            (
                l.gamma_rise_updates == 0 || self.n_step == 1,
                "n_step",
                "1 with gamma_rise_updates (the actors add n-step returns up at a fixed γ)",
            ),
            (bounded(l.batch_size as u64, MAX_BATCH), "batch_size", "in 1..=65536"),
            (bounded(l.memory_size as u64, MAX_MEMORY), "memory_size", "in 1..=1073741824"),
            (l.batch_size <= l.memory_size, "batch_size", "at most memory_size"),
            (l.target_update >= 1, "target_update", "at least 1"),
            (l.target_tau > 0.0 && l.target_tau <= 1.0, "target_tau", "in (0, 1]"),
            ((0.0..=MAX_PER_TAU).contains(&l.per_tau), "per_tau", "in [0, 10]"),
            ((0.0..=1.0).contains(&l.per_beta), "per_beta", "in [0, 1]"),
            (!l.hidden.is_empty(), "hidden", "at least one layer"),
            (l.hidden.len() <= MAX_LAYERS, "hidden", "at most 16 layers"),
            (l.hidden.iter().all(|&h| bounded(h as u64, MAX_WIDTH)), "hidden", "widths in 1..=65536"),
            (self.eps_decay_steps <= MAX_STEPS, "eps_decay_steps", "at most 2^53"),
            (l.adam_epsilon > 0.0 && l.adam_epsilon <= 1.0, "adam_epsilon", "in (0, 1]"),
            (l.learning_starts <= l.memory_size, "learning_starts", "at most memory_size"),
            ((0.0..1.0).contains(&l.advantage_learning), "advantage_learning", "in [0, 1)"),
            ((1..=2).contains(&l.update_threads), "update_threads", "1 or 2"),
            (l.update_threads == 1 || l.backend == Backend::Fused, "update_threads", "1 with a burn backend"),
        ];
        for (ok, field, range) in checks {
            if !ok {
                return Err(UsageError(format!(
                    "{field} must be {range}; the config has {}",
                    self.value_of(field)
                )));
            }
        }
        Ok(spec)
    }

    /// [`TrainConfig::validate`], then the memory the run will hold checked against what
    /// this machine has free now. For whoever starts a run (a fresh one or a resume): a
    /// process of a run already started must not compare the run's needs with what the
    /// run itself already took.
    ///
    /// # Errors
    /// A usage error naming the first bad value, or both amounts.
    pub fn validate_to_start(&self) -> Result<EnvSpec, UsageError> {
        let spec = self.validate()?;
        let needed = self.memory_estimate(&spec);
        if let Some(available) = available_memory()
            && needed.total() > available
        {
            return Err(UsageError(format!(
                "the run needs about {} of memory ({}), this machine has {} available; lower \
                 memory_size, hidden, envs_per_actor or actors",
                gib(needed.total()),
                needed,
                gib(available)
            )));
        }
        Ok(spec)
    }

    /// What the run's processes will hold at their largest, estimated from above: the
    /// replay memory (kept and, while a checkpoint is written, copied three times over:
    /// the learner's state, its encoding and the sealed file), the learner's networks
    /// (online, target, Adam's two moments, gradients, and the backend's copies) with a
    /// batch's activations, and each actor's Q-function and env copies.
    pub fn memory_estimate(&self, spec: &EnvSpec) -> MemoryEstimate {
        let layout = self.network_layout(spec);
        let l = &self.learner;
        let inputs = layout.inputs as f64;
        let per_transition =
            8.0 * inputs + 17.0 + if l.replay == ReplayKind::Prioritized { 32.0 } else { 0.0 };
        let parameters =
            layout.linear_layers().iter().map(|&(i, o)| (i as f64 + 1.0) * o as f64).sum::<f64>();
        // The first layer reads the encoded inputs (a one-hot value's indicators), which
        // replay does not hold.
        let widest =
            layout.hidden.iter().copied().chain([layout.encoded_inputs(), layout.actions]).max().unwrap_or(1);
        let activations = l.batch_size as f64 * widest as f64 * (layout.hidden.len() + 2) as f64 * 4.0 * 8.0;
        let envs = f64::from(self.actors) * self.envs_per_actor as f64;
        MemoryEstimate {
            replay: 4.0 * per_transition * l.memory_size as f64,
            learner: 4.0 * 12.0 * parameters + activations,
            actors: f64::from(self.actors) * 4.0 * 3.0 * parameters
                + envs * ENV_COPY_BYTES * self.n_step as f64,
        }
    }

    fn value_of(&self, field: &str) -> String {
        let table = toml::Table::try_from(self).expect("a config serialises to TOML");
        table
            .get(field)
            .or_else(|| table.get("learner").and_then(|l| l.get(field)))
            .map_or_else(|| "?".to_owned(), ToString::to_string)
    }
}

// Upper bounds on sizes, checked before any work: far above any run the dissertation's
// tasks need, low enough that no count overflows and no allocation size is absurd; the
// memory estimate then refuses what this machine cannot hold (docs/choices.md).
const MAX_EPISODES: u64 = 1_000_000_000;
const MAX_ACTORS: u64 = 1024;
const MAX_ENVS_PER_ACTOR: u64 = 1024;
const MAX_REPLAY_RATIO: f64 = 1000.0;
const MAX_VALIDATION_EPISODES: u64 = 1_000_000;
const MAX_BATCH: u64 = 65_536;
const MAX_MEMORY: u64 = 1 << 30;
const MAX_PER_TAU: f64 = 10.0;
const MAX_LAYERS: usize = 16;
const MAX_WIDTH: u64 = 65_536;
/// Counts of env steps stay exact in an f64.
const MAX_STEPS: u64 = 1 << 53;
/// An env copy with its adder's buffer of one step, from above (an observation of a few
/// values, its RNG, the pending transition).
const ENV_COPY_BYTES: f64 = 1024.0;

/// Bytes a run will hold at its largest, by what holds them ([`TrainConfig::memory_estimate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// The replay memory with its copies while a checkpoint is written.
    pub replay: f64,
    /// The learner's networks, optimiser state and activations.
    pub learner: f64,
    /// Every actor's Q-function and env copies.
    pub actors: f64,
}

impl MemoryEstimate {
    /// Bytes in all.
    pub fn total(&self) -> f64 {
        self.replay + self.learner + self.actors
    }
}

impl std::fmt::Display for MemoryEstimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "replay memory {}, learner {}, actors {}",
            gib(self.replay),
            gib(self.learner),
            gib(self.actors)
        )
    }
}

fn gib(bytes: f64) -> String {
    format!("{:.2} GiB", bytes / f64::from(1u32 << 30))
}

/// The memory the kernel says new work can have without swapping (`MemAvailable` of
/// `/proc/meminfo`), or none where there is no such file.
fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|line| line.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// The n-step of configs written before n-step returns existed.
fn one_step() -> usize {
    1
}

fn read_table(path: &Path) -> anyhow::Result<toml::Table> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("--config {}: cannot read it: {e}", path.display())))?;
    Ok(toml::from_str(&text).map_err(|e| UsageError(format!("--config {}: {e}", path.display())))?)
}

/// Replaces the keys of `base` by those of `overlay`, a layer of config keys (a file, an
/// experiment's configuration, the flags), recursively. A `learner.algorithm` in the
/// layer stands for its axes ([`Algorithm::axes`]), so it replaces the axes of the layers
/// below; an axis the layer names beside it refines it (`algorithm = "dqn"` with
/// `network = "dueling"`).
///
/// # Errors
/// An algorithm name that is not one.
pub fn merge(base: &mut toml::Table, mut overlay: toml::Table) -> Result<(), String> {
    if let Some(toml::Value::Table(learner)) = overlay.get_mut("learner")
        && let Some(named) = learner.remove("algorithm")
    {
        let algorithm = named.as_str().and_then(Algorithm::from_name).ok_or_else(|| {
            let names: Vec<_> = Algorithm::ALL.map(Algorithm::name).into();
            format!("learner.algorithm: {named} is not one of {}", names.join(", "))
        })?;
        let (target, network, replay) = algorithm.axes();
        for (axis, name) in
            [("target", target.name()), ("network", network.name()), ("replay", replay.name())]
        {
            learner.entry(axis).or_insert_with(|| name.into());
        }
    }
    merge_tables(base, overlay);
    Ok(())
}

fn merge_tables(base: &mut toml::Table, overlay: toml::Table) {
    for (key, value) in overlay {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(over)) => merge_tables(inner, over),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use learner::TargetRule;

    use super::*;

    /// A MountainCar config for `actors` actors that trains on tiny batches, no validation.
    pub(crate) fn small_config(actors: u32) -> TrainConfig {
        let mut config = TrainConfig::preset(Preset::MountaincarBase, EnvId::MountainCarV1);
        config.actors = actors;
        config.validation_episodes = 0;
        config.learner.batch_size = 2;
        config.learner.memory_size = 100;
        config.learner.hidden = vec![4];
        config
    }

    fn write(text: &str) -> tempfile::NamedTempFile {
        let mut file = tempfile::NamedTempFile::new().unwrap();
        std::io::Write::write_all(&mut file, text.as_bytes()).unwrap();
        file
    }

    #[test]
    fn the_raw_input_preset_is_the_final_one_with_raw_observations() {
        for env in [EnvId::TempRegV40, EnvId::TempRegV41] {
            let raw = TrainConfig::preset(Preset::TempregFinalRaw, env);
            assert_eq!(raw.observation_scaling, ObservationScaling::None);
            let spec = TrainConfig::preset(Preset::TempregFinal, env);
            let as_final = TrainConfig {
                preset: Preset::TempregFinal,
                observation_scaling: ObservationScaling::Spec,
                ..raw
            };
            assert_eq!(as_final, spec);
        }
        assert_eq!(Preset::from_name("tempreg-final-raw"), Some(Preset::TempregFinalRaw));
    }

    /// Each first-target preset is the preset it starts from with every episode started at
    /// its first target.
    #[test]
    fn the_first_target_presets_are_theirs_with_episodes_started_at_the_target() {
        for (preset, from, name) in [
            (Preset::TempregFinalFirstTarget, Preset::TempregFinal, "tempreg-final-first-target"),
            (Preset::TempregFinalRawFirstTarget, Preset::TempregFinalRaw, "tempreg-final-raw-first-target"),
        ] {
            for env in [EnvId::TempRegV40, EnvId::TempRegV41, EnvId::TempRegV42] {
                let at_target = TrainConfig::preset(preset, env);
                assert_eq!(at_target.validate().unwrap().reading.inside_start, InsideStart::FirstTarget);
                let as_from = TrainConfig { preset: from, inside_start: InsideStart::Uniform, ..at_target };
                assert_eq!(as_from, TrainConfig::preset(from, env));
            }
            assert_eq!(Preset::from_name(name), Some(preset));
        }
    }

    #[test]
    fn observation_scaling_variants_set_the_networks_input_scaling() {
        let mut config = TrainConfig::preset(Preset::TempregBase, EnvId::TempRegV41);
        let spec = config.validate().unwrap();
        let scaled = config.network_layout(&spec);
        assert!((scaled.input_scale[envs::tempreg::OBS_COUNTDOWN] - 2.0 / 23.0).abs() < 1e-7);
        config.observation_scaling = ObservationScaling::None;
        let raw = config.network_layout(&spec);
        assert!(raw.input_offset.iter().all(|&o| o == 0.0) && raw.input_scale.iter().all(|&s| s == 1.0));
        config.observation_scaling = ObservationScaling::RawCountdown;
        let countdown = config.network_layout(&spec);
        for k in 0..scaled.inputs {
            let expected = if k == envs::tempreg::OBS_COUNTDOWN {
                (0.0, 1.0)
            } else {
                (scaled.input_offset[k], scaled.input_scale[k])
            };
            assert_eq!((countdown.input_offset[k], countdown.input_scale[k]), expected, "input {k}");
        }
        assert_eq!(countdown.one_hot, None);
        config.observation_scaling = ObservationScaling::SeedCountdownRange;
        let seed_range = config.network_layout(&spec);
        for k in 0..scaled.inputs {
            let (offset, scale) = (seed_range.input_offset[k], seed_range.input_scale[k]);
            if k == envs::tempreg::OBS_COUNTDOWN {
                // 1 and 288 onto -1 and 1: the standard countdown's 24 values within [-1, -0.84].
                assert!(
                    ((1.0 - offset) * scale + 1.0).abs() < 1e-6
                        && ((288.0 - offset) * scale - 1.0).abs() < 1e-6
                );
            } else {
                assert_eq!((offset, scale), (scaled.input_offset[k], scaled.input_scale[k]), "input {k}");
            }
        }
        assert_eq!(seed_range.one_hot, None);
        config.observation_scaling = ObservationScaling::OneHotCountdown;
        let one_hot = config.network_layout(&spec);
        let expected = OneHot { input: envs::tempreg::OBS_COUNTDOWN, count: 24, keep_value: false };
        assert_eq!(one_hot.one_hot, Some(expected));
        assert_eq!(one_hot.linear_layers()[0], (9 - 1 + 24, 128));
        assert_eq!((one_hot.input_offset, one_hot.input_scale), (scaled.input_offset, scaled.input_scale));
        config.observation_scaling = ObservationScaling::OneHotAndCountdown;
        let both = config.network_layout(&spec);
        assert_eq!(both.one_hot, Some(OneHot { keep_value: true, ..expected }));
        assert_eq!(both.linear_layers()[0], (9 + 24, 128));
        for scaling in [
            ObservationScaling::RawCountdown,
            ObservationScaling::OneHotCountdown,
            ObservationScaling::OneHotAndCountdown,
            ObservationScaling::SeedCountdownRange,
        ] {
            let mut mountaincar = TrainConfig::preset(Preset::MountaincarFinal, EnvId::MountainCarV1);
            mountaincar.observation_scaling = scaling;
            let err = mountaincar.validate().unwrap_err().to_string();
            assert!(err.contains(scaling.name()) && err.contains("mountaincar-v1"), "{err}");
        }
    }

    /// The env readings travel from a config file into the spec every process builds
    /// its envs from; one for another env's rule is refused by name.
    #[test]
    fn env_readings_reach_the_spec_and_fit_their_env() {
        let file = write(
            "env = \"tempreg-v4.1\"\nbonus_step = \"shows-1\"\ntime_limit = \"terminal\"\n\
             v41_terms = \"without-energy\"\n",
        );
        let (config, spec) = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap();
        assert_eq!((spec.reading.bonus_step, config.time_limit), (BonusStep::Shows1, TimeLimit::Terminal));
        assert_eq!(spec.reading.v41_terms, V41Terms::WithoutEnergy);
        let file = write(
            "env = \"mountaincar-v2\"\nmcv2_records = \"training\"\nmcv2_record_start = \"first-step\"\n",
        );
        let (_, spec) = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap();
        assert_eq!(
            (spec.reading.mcv2_records, spec.reading.mcv2_record_start),
            (RecordScope::Training, RecordStart::FirstStep)
        );
        let file = write("env = \"tempreg-v4.0\"\ninside_start = \"first-target\"\n");
        let (_, spec) = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap();
        assert_eq!(spec.reading.inside_start, InsideStart::FirstTarget);
        let file = write("env = \"mountaincar-v1\"\ninside_start = \"first-target\"\n");
        let err = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap_err().to_string();
        assert!(err.contains("inside_start") && err.contains("mountaincar-v1"), "{err}");
        let file = write("env = \"tempreg-v4.0\"\nbonus_step = \"shows-1\"\n");
        let err = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap_err().to_string();
        assert!(err.contains("bonus_step") && err.contains("tempreg-v4.1"), "{err}");
        let file = write("env = \"tempreg-v4.2\"\nv41_terms = \"without-bonus\"\n");
        let err = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap_err().to_string();
        assert!(err.contains("v41_terms") && err.contains("tempreg-v4.1"), "{err}");

        // A model is tested under its run's reading on its own env, SPEC's on another.
        let shows_1 = TrainConfig {
            bonus_step: BonusStep::Shows1,
            ..TrainConfig::preset(Preset::TempregFinal, EnvId::TempRegV41)
        };
        assert_eq!(
            shows_1.env_spec_on(EnvId::TempRegV41, "hot").unwrap().reading.bonus_step,
            BonusStep::Shows1
        );
        assert_eq!(shows_1.env_spec_on(EnvId::TempRegV40, "standard").unwrap().reading, Reading::default());
        assert!(shows_1.env_spec_on(EnvId::TempRegV41, "steep").unwrap_err().0.contains("steep"));
        for (config, message) in [
            ("adam_epsilon = 0.0", "adam_epsilon must be in (0, 1]"),
            (
                "learning_rate_final = 1e-5",
                "learning_rate_final must be 0 without learning_rate_decay_updates",
            ),
            (
                "learning_rate_final = -1e-5\nlearning_rate_decay_updates = 10",
                "learning_rate_final must be in [0, 1]",
            ),
            ("gamma_final = 0.99", "gamma_final must be 0 without gamma_rise_updates; the config has 0.99"),
            ("gamma_final = 1.5\ngamma_rise_updates = 10", "gamma_final must be in [0, 1]"),
            (
                "gamma = 1.0\ngamma_final = 0.99\ngamma_rise_updates = 10",
                "gamma must be below 1 with gamma_rise_updates",
            ),
            ("gamma_final = 1.0\ngamma_rise_updates = 10", "gamma_final must be below 1; the config has 1.0"),
            ("target_tau = 0.0", "target_tau must be in (0, 1]; the config has 0.0"),
            ("target_tau = 1.5", "target_tau must be in (0, 1]"),
            ("advantage_learning = 1.0", "advantage_learning must be in [0, 1); the config has 1.0"),
            ("advantage_learning = -0.1", "advantage_learning must be in [0, 1)"),
            ("learning_starts = 60000\nmemory_size = 57600", "learning_starts must be at most memory_size"),
            ("update_threads = 3", "update_threads must be 1 or 2; the config has 3"),
            ("update_threads = 2\nbackend = \"flex\"", "update_threads must be 1 with a burn backend"),
        ] {
            let file = write(&format!("[learner]\n{config}\n"));
            let err = TrainConfig::resolve(Some(file.path()), toml::Table::new()).unwrap_err().to_string();
            assert!(err.contains(message), "{err}");
        }
    }

    /// Flags parse a variant by its `name`, configs by serde: the two spellings agree.
    #[test]
    fn variant_names_are_their_config_values() {
        fn agree<T: Serialize + Copy>(all: &[T], name: fn(T) -> &'static str) {
            for &value in all {
                assert_eq!(toml::Value::try_from(value).unwrap().as_str(), Some(name(value)));
            }
        }
        agree(&ObservationScaling::ALL, ObservationScaling::name);
        agree(&TimeLimit::ALL, TimeLimit::name);
        agree(&BonusStep::ALL, BonusStep::name);
        agree(&V41Terms::ALL, V41Terms::name);
        agree(&RecordScope::ALL, RecordScope::name);
        agree(&RecordStart::ALL, RecordStart::name);
        agree(&InsideStart::ALL, InsideStart::name);
    }

    /// A run directory's config.toml from before the variant keys reads as SPEC's readings.
    #[test]
    fn a_config_without_the_variant_keys_reads_as_spec() {
        let config = TrainConfig::preset(Preset::TempregFinal, EnvId::TempRegV41);
        let mut table = toml::Table::try_from(&config).unwrap();
        for key in [
            "observation_scaling",
            "time_limit",
            "bonus_step",
            "v41_terms",
            "mcv2_records",
            "mcv2_record_start",
            "inside_start",
        ] {
            assert!(table.remove(key).is_some(), "{key}");
        }
        let learner = table.get_mut("learner").and_then(toml::Value::as_table_mut).unwrap();
        let added = [
            "learning_rate_decay_updates",
            "learning_rate_final",
            "gamma_rise_updates",
            "gamma_final",
            "target_tau",
            "adam_epsilon",
            "learning_starts",
            "advantage_learning",
            "update_threads",
        ];
        for key in added {
            assert!(learner.remove(key).is_some(), "{key}");
        }
        let old: TrainConfig = toml::from_str(&toml::to_string(&table).unwrap()).unwrap();
        assert_eq!(old, config);
        // Off, keeping the validated networks is not written; on, it is, and reads back.
        assert!(!toml::to_string(&config).unwrap().contains("keep_validated"));
        assert!(!toml::to_string(&config).unwrap().contains("average_last"));
        let kept = TrainConfig { keep_validated: true, average_last: 5, ..config };
        assert_eq!(toml::from_str::<TrainConfig>(&toml::to_string(&kept).unwrap()).unwrap(), kept);
    }

    #[test]
    fn presets_have_the_spec_values() {
        let mc = TrainConfig::preset(Preset::MountaincarFinal, EnvId::MountainCarV2);
        assert_eq!((mc.episodes, mc.eps_min, mc.eps_decay_steps), (1350, 0.05, 50_000));
        assert_eq!(
            (mc.learner.batch_size, mc.learner.memory_size, mc.learner.target_update),
            (512, 100_000, 1000)
        );
        let t = TrainConfig::preset(Preset::TempregFinal, EnvId::TempRegV40);
        assert_eq!(
            (t.episodes, t.learner.learning_rate, t.learner.hidden.clone()),
            (1000, 2.5e-4, vec![128, 128])
        );
        let b = TrainConfig::preset(Preset::TempregBase, EnvId::TempRegV41);
        assert_eq!(
            (b.learner.target_update, b.eps_decay_steps, b.learner.memory_size),
            (1440, 57_600, 28_800)
        );
        for preset in [Preset::MountaincarBase, Preset::MountaincarFinal] {
            TrainConfig::preset(preset, EnvId::MountainCarV1).validate().unwrap();
        }
        for preset in Preset::ALL {
            let parsed = Preset::from_name(preset.name()).unwrap();
            assert_eq!(parsed, preset, "{} is the name flags and files use", preset.name());
            let table: toml::Table = toml::from_str(&format!("preset = \"{}\"", preset.name())).unwrap();
            assert_eq!(table["preset"].clone().try_into::<Preset>().unwrap(), preset, "files say the same");
        }
    }

    fn overlay(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    fn resolve(file: &tempfile::NamedTempFile) -> anyhow::Result<(TrainConfig, EnvSpec)> {
        TrainConfig::resolve(Some(file.path()), toml::Table::new())
    }

    #[test]
    fn a_file_overrides_single_keys_and_flags_override_the_file() {
        let file = write(
            "env = \"mountaincar-v1\"\nepisodes = 7\n[learner]\nlearning_rate = 0.001\nalgorithm = \"per\"\n",
        );
        let (config, spec) =
            TrainConfig::resolve(Some(file.path()), overlay("learner.learning_rate = 0.002")).unwrap();
        assert_eq!(spec.id, EnvId::MountainCarV1);
        assert_eq!(config.preset, Preset::MountaincarFinal);
        assert_eq!((config.episodes, config.learner.learning_rate), (7, 0.002));
        assert_eq!(config.learner.algorithm(), Some(Algorithm::Per));
        assert_eq!(config.learner.batch_size, 512);
        let (config, _) =
            TrainConfig::resolve(None, overlay("learner.algorithm = \"dueling\"\nlearner.hidden = [64, 32]"))
                .unwrap();
        assert_eq!((config.env, config.learner.algorithm()), (EnvId::TempRegV41, Some(Algorithm::Dueling)));
        assert_eq!(config.learner.hidden, [64, 32]);
    }

    #[test]
    fn an_algorithm_stands_for_its_axes_in_its_layer() {
        let file = write("[learner]\nalgorithm = \"per\"\n");
        let (config, _) = resolve(&file).unwrap();
        assert_eq!(
            (config.learner.target, config.learner.replay),
            (TargetRule::Double, ReplayKind::Prioritized)
        );
        // A later layer's algorithm replaces all three axes of the layers below.
        let (config, _) =
            TrainConfig::resolve(Some(file.path()), overlay("learner.algorithm = \"dqn\"")).unwrap();
        assert_eq!(config.learner.algorithm(), Some(Algorithm::Dqn));
        // An axis beside the algorithm, in the same layer, refines it.
        let refined = overlay("learner.algorithm = \"dqn\"\nlearner.network = \"dueling\"");
        let (config, _) = TrainConfig::resolve(Some(file.path()), refined).unwrap();
        let axes = (config.learner.target, config.learner.network, config.learner.replay);
        assert_eq!(axes, (TargetRule::QLearning, Network::Dueling, ReplayKind::Uniform));
        assert_eq!(config.learner.algorithm_name(), "q-learning+dueling+uniform");
        // An axis of a lower layer stays when the upper one names none.
        let (config, _) =
            TrainConfig::resolve(Some(file.path()), overlay("learner.target = \"q-learning\"")).unwrap();
        assert_eq!(
            (config.learner.target, config.learner.replay),
            (TargetRule::QLearning, ReplayKind::Prioritized)
        );
        let err = TrainConfig::resolve(None, overlay("learner.algorithm = \"rainbow\"")).unwrap_err();
        assert!(err.to_string().contains("\"rainbow\" is not one of dqn, ddqn, dueling, per"), "{err}");
    }

    #[test]
    fn bad_files_are_usage_errors_that_name_the_key() {
        let unknown = write("[learner]\nlearning_rat = 0.001\n");
        let err = resolve(&unknown).unwrap_err();
        assert!(
            err.downcast_ref::<UsageError>().is_some() && err.to_string().contains("learning_rat"),
            "{err}"
        );
        let broken = write("episodes = = 3");
        assert!(resolve(&broken).is_err());
        let wrong_type = write("episodes = \"many\"");
        let err = resolve(&wrong_type).unwrap_err();
        assert!(err.to_string().contains("episodes"), "{err}");
        let err = TrainConfig::resolve(None, overlay("learner.batch_sise = 3")).unwrap_err();
        assert!(
            err.downcast_ref::<UsageError>().is_some() && err.to_string().contains("batch_sise"),
            "an overlay's unknown key is named too: {err}"
        );
    }

    #[test]
    fn sizes_have_upper_bounds_and_a_run_this_machine_cannot_hold_is_refused() {
        let base = TrainConfig::preset(Preset::TempregFinal, EnvId::TempRegV41);
        let refusal = |change: &dyn Fn(&mut TrainConfig)| {
            let mut c = base.clone();
            change(&mut c);
            c.validate_to_start().unwrap_err().0
        };
        assert!(
            refusal(&|c| c.learner.memory_size = 1 << 31).contains("memory_size must be in 1..=1073741824")
        );
        assert!(
            refusal(&|c| c.learner.hidden = vec![1 << 17]).contains("hidden must be widths in 1..=65536")
        );
        assert!(refusal(&|c| c.replay_ratio = 1e308).contains("replay_ratio must be in [0, 1000]"));
        assert!(refusal(&|c| c.envs_per_actor = 1 << 40).contains("envs_per_actor must be in 1..=1024"));
        assert!(refusal(&|c| c.learner.learning_rate = f64::NAN).contains("learning_rate"));
        // Within every bound, but terabytes of weights: refused naming both amounts.
        let huge = refusal(&|c| c.learner.hidden = vec![65_536; 16]);
        assert!(huge.starts_with("the run needs about ") && huge.contains(" available"), "{huge}");
        // Every preset fits in a small part of a laptop.
        for preset in Preset::ALL {
            let env =
                if preset.family() == Family::MountainCar { EnvId::MountainCarV1 } else { EnvId::TempRegV41 };
            let config = TrainConfig::preset(preset, env);
            let estimate = config.memory_estimate(&config.validate().unwrap());
            assert!(estimate.total() < 256e6, "{preset:?}: {estimate}");
        }
        let mut bigger = base.clone();
        bigger.learner.memory_size *= 2;
        let spec = base.validate().unwrap();
        assert!(bigger.memory_estimate(&spec).replay > 1.99 * base.memory_estimate(&spec).replay);
        assert!(available_memory().is_some(), "this project runs where /proc/meminfo says what is free");
    }

    #[test]
    fn invalid_values_name_their_field() {
        let base = TrainConfig::preset(Preset::MountaincarFinal, EnvId::MountainCarV1);
        let mut c = base.clone();
        c.learner.learning_rate = -1.0;
        assert!(c.validate().unwrap_err().0.contains("learning_rate must be in (0, 1]"));
        let mut c = base.clone();
        c.learner.memory_size = c.learner.batch_size - 1;
        assert!(c.validate().unwrap_err().0.contains("batch_size must be at most memory_size"));
        let mut c = base.clone();
        c.scenario = "hot".into();
        assert!(c.validate().unwrap_err().0.contains("unknown scenario"));
        // An average of kept networks needs them kept, and no more of them than validate.
        let mut c = base.clone();
        c.average_last = 2;
        assert!(c.validate().unwrap_err().0.contains("average_last must be 0 without keep_validated"));
        c.keep_validated = true;
        assert!(c.validate().is_ok());
        c.average_last = c.episodes / c.validation_interval + 1;
        assert!(c.validate().unwrap_err().0.contains("average_last must be at most the run's validations"));
        c.average_last = 2;
        c.validation_episodes = 0;
        assert!(
            c.validate()
                .unwrap_err()
                .0
                .contains("keep_validated must be false when validation_episodes is 0")
        );
        let mut c = base;
        c.preset = Preset::TempregFinal;
        assert!(c.validate().unwrap_err().0.contains("does not fit"));
    }
}
