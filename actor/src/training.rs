//! The training actor: env copies stepped together with an epsilon-greedy policy over
//! the latest weights, producing transition batches for the learner.

use envs::{AnyEnv, Env, EnvRng, EnvSpec, derive_seed, rng_from_seed};
use protocol::{FinishedEpisode, TransitionBatch, WeightSnapshot};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::adder::{Adder, StepEnd};
use crate::qfunction::QFunction;

/// The returns an actor's transitions carry: `n`-step, discounted by `gamma`, and
/// whether an episode cut short by its time limit bootstraps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NStep {
    /// Rewards summed per transition (1: plain transitions).
    pub n: usize,
    /// The discount factor γ.
    pub gamma: f64,
    /// What a transition that reaches a time limit bootstraps from.
    pub time_limit: TimeLimit,
}

/// What the transitions that reach an episode's time limit bootstrap from. SPEC says
/// "truncated ones do"; many DQN codes of the dissertation's time (and Gym's `done`
/// before its `truncated` flag) ended the return there instead.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeLimit {
    /// SPEC: the value of the last observation, as for any other step.
    #[default]
    Bootstrap,
    /// Nothing: the time limit is treated as a terminal state.
    Terminal,
}

impl TimeLimit {
    /// Every reading.
    pub const ALL: [Self; 2] = [Self::Bootstrap, Self::Terminal];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::Bootstrap => "bootstrap",
            Self::Terminal => "terminal",
        }
    }
}

/// Steps `envs` copies of one env with epsilon-greedy actions.
pub struct TrainingActor {
    envs: Vec<AnyEnv>,
    observations: Vec<f32>,
    next_observation: Vec<f32>,
    returns: Vec<f64>,
    /// This step's action of each env.
    actions: Vec<usize>,
    /// The envs that act greedily this step, their observations end to end, their actions.
    greedy_envs: Vec<usize>,
    greedy_observations: Vec<f32>,
    greedy_actions: Vec<usize>,
    q: QFunction,
    adder: Adder,
    time_limit: TimeLimit,
    weights_version: u64,
    rng: EnvRng,
    env_steps: u64,
}

impl TrainingActor {
    /// Actor `id` with `copies` envs of `spec`, acting with `weights` and sending
    /// `returns`-step transitions; every random stream derives from `seed` and `id`.
    ///
    /// # Errors
    /// If the weights do not fit the env.
    pub fn new(
        spec: &EnvSpec,
        id: u32,
        copies: usize,
        seed: u64,
        weights: &WeightSnapshot,
        returns: NStep,
    ) -> Result<Self, String> {
        let actor_seed = derive_seed(seed, u64::from(id));
        let envs: Vec<AnyEnv> = (0..copies as u64).map(|k| spec.build(derive_seed(actor_seed, k))).collect();
        let observation_len = envs[0].observation_len();
        if weights.layout.inputs != observation_len || weights.layout.actions != envs[0].action_count() {
            return Err(format!(
                "weights for {} inputs and {} actions do not fit {spec} ({observation_len} and {})",
                weights.layout.inputs,
                weights.layout.actions,
                envs[0].action_count()
            ));
        }
        let mut observations = vec![0.0; copies * observation_len];
        for (env, row) in envs.iter().zip(observations.chunks_mut(observation_len)) {
            env.observe(row);
        }
        Ok(Self {
            returns: vec![0.0; copies],
            actions: vec![0; copies],
            greedy_envs: Vec::with_capacity(copies),
            greedy_observations: Vec::with_capacity(copies * observation_len),
            greedy_actions: Vec::with_capacity(copies),
            next_observation: vec![0.0; observation_len],
            q: QFunction::new(weights)?,
            adder: Adder::new(copies, observation_len, returns.n, returns.gamma),
            time_limit: returns.time_limit,
            weights_version: weights.version,
            rng: rng_from_seed(derive_seed(actor_seed, u64::MAX)),
            env_steps: 0,
            envs,
            observations,
        })
    }

    /// Switches to newer weights.
    ///
    /// # Errors
    /// If the snapshot's parameters do not match its layout.
    pub fn load(&mut self, weights: &WeightSnapshot) -> Result<(), String> {
        self.q = QFunction::new(weights)?;
        self.weights_version = weights.version;
        Ok(())
    }

    /// Version of the weights it acts with.
    pub fn weights_version(&self) -> u64 {
        self.weights_version
    }

    /// Env steps made so far, over all copies.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Number of env copies, which is the transitions one [`TrainingActor::step`] makes.
    pub fn copies(&self) -> usize {
        self.envs.len()
    }

    /// Values per observation.
    pub fn observation_len(&self) -> usize {
        self.next_observation.len()
    }

    /// Steps every env once with exploration rate `epsilon`, appending the transitions
    /// to `batch` (an env that finished is reset, and its episode reported in the batch).
    pub fn step(&mut self, epsilon: f64, batch: &mut TransitionBatch) {
        let n = self.next_observation.len();
        self.env_steps += self.envs.len() as u64;
        // Every env's exploration draw comes first, in env order, so the random stream is
        // the same however the greedy actions are computed; those are computed together,
        // one matrix product per layer for all the envs that act greedily.
        self.greedy_envs.clear();
        self.greedy_observations.clear();
        for (k, action) in self.actions.iter_mut().enumerate() {
            if self.rng.random_bool(epsilon) {
                *action = self.rng.random_range(0..self.q.actions());
            } else {
                self.greedy_envs.push(k);
                self.greedy_observations.extend_from_slice(&self.observations[k * n..(k + 1) * n]);
            }
        }
        self.greedy_actions.resize(self.greedy_envs.len(), 0);
        self.q.greedy_rows(&self.greedy_observations, &mut self.greedy_actions);
        for (&k, &action) in self.greedy_envs.iter().zip(&self.greedy_actions) {
            self.actions[k] = action;
        }
        for (k, env) in self.envs.iter_mut().enumerate() {
            let observation = &mut self.observations[k * n..(k + 1) * n];
            let action = self.actions[k];
            let step = env.step(action);
            env.observe(&mut self.next_observation);
            let end = match (step.terminated, step.truncated, self.time_limit) {
                (true, _, _) | (false, true, TimeLimit::Terminal) => StepEnd::Terminated,
                (false, true, TimeLimit::Bootstrap) => StepEnd::Truncated,
                (false, false, _) => StepEnd::Running,
            };
            let action = u8::try_from(action).expect("envs have fewer than 256 actions");
            self.adder.add(k, observation, action, step.reward, &self.next_observation, end, batch);
            self.returns[k] += step.reward;
            if step.done() {
                let steps = env.episode().steps();
                batch.finished_episodes.push(FinishedEpisode { steps, total_reward: self.returns[k] });
                self.returns[k] = 0.0;
                env.reset();
                env.observe(observation);
            } else {
                observation.copy_from_slice(&self.next_observation);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fixed weights of the temperature network.
    fn tempreg_weights() -> WeightSnapshot {
        let layout = protocol::NetworkLayout::scaled(
            &envs::Family::TempReg.observation_ranges(),
            vec![128, 128],
            8,
            false,
        );
        let parameters =
            (0..layout.parameter_count()).map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5).collect();
        WeightSnapshot { version: 3, learner_updates: 0, env_steps: 0, layout, parameters }
    }

    /// A temperature episode ends at its time limit: the transitions that reach it
    /// bootstrap under SPEC's reading and are terminal under the other, and nothing else
    /// changes.
    #[test]
    fn the_time_limit_bootstraps_or_ends_the_return_as_configured() {
        let spec = EnvSpec::standard(envs::EnvId::TempRegV41);
        let batches = TimeLimit::ALL.map(|time_limit| {
            let returns = NStep { n: 3, gamma: 0.99, time_limit };
            let mut actor = TrainingActor::new(&spec, 0, 2, 7, &tempreg_weights(), returns).unwrap();
            let mut batch = TransitionBatch::new(0, actor.observation_len());
            for _ in 0..300 {
                actor.step(0.3, &mut batch);
            }
            batch
        });
        let [bootstrap, terminal] = &batches;
        assert_eq!(bootstrap.finished_episodes.len(), 2);
        assert!(bootstrap.terminated.iter().all(|&t| !t));
        // Each env copy's last three transitions reach the limit (3-step returns).
        assert_eq!(terminal.terminated.iter().filter(|&&t| t).count(), 2 * 3);
        assert_eq!(
            (&terminal.observations, &terminal.rewards),
            (&bootstrap.observations, &bootstrap.rewards)
        );
    }

    /// 64 env copies act in one batched call; each greedy env must take the action the
    /// Q-function gives its observation alone, and exploration must leave the rest random.
    #[test]
    fn batched_greedy_actions_are_each_observations_own() {
        let spec = EnvSpec::new(envs::EnvId::TempRegV41, "standard").unwrap();
        let weights = tempreg_weights();
        let returns = NStep { n: 1, gamma: 0.99, time_limit: TimeLimit::Bootstrap };
        let mut actor = TrainingActor::new(&spec, 0, 64, 7, &weights, returns).unwrap();
        let mut alone = QFunction::new(&weights).unwrap();
        for (epsilon, greedy_share) in [(0.0, 1.0), (0.5, 0.5)] {
            let mut batch = TransitionBatch::new(0, actor.observation_len());
            for _ in 0..20 {
                actor.step(epsilon, &mut batch);
            }
            let n = actor.observation_len();
            let matching = batch
                .observations
                .chunks_exact(n)
                .zip(&batch.actions)
                .filter(|&(observation, &action)| alone.greedy(observation) == usize::from(action))
                .count();
            let share = matching as f64 / batch.len() as f64;
            // Random actions match the greedy one an eighth of the time.
            let expected = greedy_share + (1.0 - greedy_share) / 8.0;
            assert!(
                (share - expected).abs() < 0.05,
                "ε {epsilon}: {share:.3} of actions greedy, expected {expected:.3}"
            );
        }
    }
}
