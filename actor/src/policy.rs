//! What picks actions, and the baseline policies.

use envs::{Env, EnvRng, EnvSpec, Family, rng_from_seed};

use crate::Planner;
use rand::RngExt;

/// The fixed policies a user names (`eval --policy`, an experiment's references), each
/// one of the policies below.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FixedPolicy {
    /// [`UniformRandom`].
    Random,
    /// [`EnergyPump`], MountainCar only.
    EnergyPump,
    /// [`Thermostat`] holding the current target, temperature only.
    Thermostat,
    /// [`Thermostat`] that also preheats, temperature only.
    PreheatThermostat,
    /// [`crate::Planner`], temperature only.
    Planner,
}

impl FixedPolicy {
    /// Every fixed policy.
    pub const ALL: [Self; 5] =
        [Self::Random, Self::EnergyPump, Self::Thermostat, Self::PreheatThermostat, Self::Planner];

    /// Its name, as users write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::EnergyPump => "energy-pump",
            Self::Thermostat => "thermostat",
            Self::PreheatThermostat => "preheat-thermostat",
            Self::Planner => "planner",
        }
    }

    /// The policy called `name`, if there is one.
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether it chooses by values that [`Policy::action_values`] hands out.
    pub fn values_its_actions(self) -> bool {
        matches!(self, Self::Planner)
    }

    /// Checks that it can act in envs of `family`.
    ///
    /// # Errors
    /// Why it cannot, in words naming it and `env`.
    pub fn check(self, family: Family, env: impl std::fmt::Display) -> Result<(), String> {
        match (self, family) {
            (Self::EnergyPump, Family::TempReg) => {
                Err(format!("policy energy-pump is a MountainCar policy; {env} has no velocity to follow"))
            }
            (Self::Thermostat | Self::PreheatThermostat | Self::Planner, Family::MountainCar) => Err(
                format!("policy {} is a temperature policy; {env} has no temperature to hold", self.name()),
            ),
            _ => Ok(()),
        }
    }
}

impl FixedPolicy {
    /// Checks that it can plan at the discount `gamma` (`eval --gamma`, a reference's).
    ///
    /// # Errors
    /// In words naming gamma, if it does not plan or `gamma` lies outside [0, 1].
    pub fn check_gamma(self, gamma: f64) -> Result<(), String> {
        if !self.values_its_actions() {
            Err(format!("gamma applies to the planner only; policy {} does not plan", self.name()))
        } else if !(0.0..=1.0).contains(&gamma) {
            Err(format!("gamma must be in [0, 1]; got {gamma}"))
        } else {
            Ok(())
        }
    }

    /// The policy itself, to act on `spec`'s env, with the agents' discount `gamma` (the
    /// planner's).
    ///
    /// # Errors
    /// [`FixedPolicy::check`]'s, if it cannot act there.
    pub fn on(self, spec: &EnvSpec, gamma: f64) -> Result<Fixed, String> {
        self.check(spec.id.family(), spec.id)?;
        Ok(match self {
            Self::Random => Fixed::Random(UniformRandom::new(spec.build(0).action_count())),
            Self::EnergyPump => Fixed::EnergyPump(EnergyPump),
            Self::Thermostat => Fixed::Thermostat(Thermostat { preheat: false }),
            Self::PreheatThermostat => Fixed::Thermostat(Thermostat { preheat: true }),
            Self::Planner => {
                Fixed::Planner(Box::new(Planner::for_spec(spec, gamma).expect("checked: a temperature env")))
            }
        })
    }
}

/// A [`FixedPolicy`] ready to act ([`FixedPolicy::on`]).
#[derive(Clone, Debug)]
pub enum Fixed {
    /// See [`UniformRandom`].
    Random(UniformRandom),
    /// See [`EnergyPump`].
    EnergyPump(EnergyPump),
    /// See [`Thermostat`].
    Thermostat(Thermostat),
    /// See [`Planner`].
    Planner(Box<Planner>),
}

impl Policy for Fixed {
    fn begin_episode(&mut self, seed: u64) {
        match self {
            Self::Random(policy) => policy.begin_episode(seed),
            Self::EnergyPump(policy) => policy.begin_episode(seed),
            Self::Thermostat(policy) => policy.begin_episode(seed),
            Self::Planner(policy) => policy.begin_episode(seed),
        }
    }

    fn act(&mut self, observation: &[f32]) -> usize {
        match self {
            Self::Random(policy) => policy.act(observation),
            Self::EnergyPump(policy) => policy.act(observation),
            Self::Thermostat(policy) => policy.act(observation),
            Self::Planner(policy) => policy.act(observation),
        }
    }

    fn action_values(&self) -> Option<&[f64]> {
        match self {
            Self::Planner(policy) => policy.action_values(),
            Self::Random(_) | Self::EnergyPump(_) | Self::Thermostat(_) => None,
        }
    }
}

/// Picks an action from an observation.
pub trait Policy {
    /// Called before each episode with a seed of its own, so a stochastic policy's
    /// choices depend on the episode, not on what ran before it.
    fn begin_episode(&mut self, seed: u64) {
        let _ = seed;
    }

    /// The action for `observation`, in `0..action_count` of the env.
    fn act(&mut self, observation: &[f32]) -> usize;

    /// The value the last [`Policy::act`] gave each action, for a policy that chooses by
    /// values (the planner's discounted rewards); `None` for one that follows a rule.
    fn action_values(&self) -> Option<&[f64]> {
        None
    }
}

/// Uniformly random actions: the floor any learned policy must beat.
#[derive(Clone, Debug)]
pub struct UniformRandom {
    actions: usize,
    rng: EnvRng,
}

impl UniformRandom {
    /// A random policy over `actions` actions.
    pub fn new(actions: usize) -> Self {
        Self { actions, rng: rng_from_seed(0) }
    }
}

impl Policy for UniformRandom {
    fn begin_episode(&mut self, seed: u64) {
        self.rng = rng_from_seed(seed);
    }

    fn act(&mut self, _observation: &[f32]) -> usize {
        self.rng.random_range(0..self.actions)
    }
}

/// MountainCar's hand-written baseline: push in the direction of the velocity (right
/// when standing still), which pumps energy into the swing until the car escapes.
#[derive(Clone, Copy, Debug, Default)]
pub struct EnergyPump;

impl Policy for EnergyPump {
    fn act(&mut self, observation: &[f32]) -> usize {
        if observation[1] >= 0.0 { 2 } else { 0 }
    }
}

/// The temperature task's reference controller: it predicts the next inside temperature
/// of each action exactly (the env's own law, `envs::tempreg`: Newton's cooling, three
/// times faster with the window open, ±`POWER` from heater and cooler) and takes the
/// cheapest action (fewest of heater and cooler on, then window shut) that lands within
/// half the target band of its aim, or else the one that lands nearest. Its aim is the
/// current target; with `preheat`, the next target once the countdown leaves just the
/// steps that reaching the next band takes. What these earn under each reward structure
/// tells what the dissertation's scores can be worth (docs/results).
#[derive(Clone, Copy, Debug, Default)]
pub struct Thermostat {
    /// Move toward the next target before the switch.
    pub preheat: bool,
}

impl Policy for Thermostat {
    fn act(&mut self, observation: &[f32]) -> usize {
        use envs::tempreg::{
            Components, OBS_COUNTDOWN, OBS_INSIDE, OBS_NEXT_TARGET, OBS_OUTSIDE, OBS_TARGET, POWER,
            TARGET_BAND, next_inside,
        };
        let value = |k: usize| f64::from(observation[k]);
        let (inside, outside, target, next) =
            (value(OBS_INSIDE), value(OBS_OUTSIDE), value(OBS_TARGET), value(OBS_NEXT_TARGET));
        // Steps the heater or cooler takes to bring the inside into the next band's inner half.
        let needed = (((next - inside).abs() - TARGET_BAND / 2.0).max(0.0) / POWER).ceil();
        let aim = if self.preheat && value(OBS_COUNTDOWN) <= needed { next } else { target };
        let miss =
            |action: usize| (next_inside(inside, outside, Components::from_action(action)) - aim).abs();
        let actions = cheapest_first();
        actions.iter().copied().find(|&a| miss(a) <= TARGET_BAND / 2.0).unwrap_or_else(|| {
            actions.iter().copied().min_by(|&a, &b| miss(a).total_cmp(&miss(b))).expect("8 actions")
        })
    }
}

/// The temperature task's actions, cheapest first: fewest of heater and cooler on, then
/// the window shut (the order the reference policies break ties in).
pub(crate) fn cheapest_first() -> [usize; envs::tempreg::ACTIONS] {
    let mut actions: [usize; envs::tempreg::ACTIONS] = std::array::from_fn(|a| a);
    actions.sort_by_key(|&a| (u8::from(a & 4 != 0) + u8::from(a & 2 != 0), a & 1));
    actions
}
