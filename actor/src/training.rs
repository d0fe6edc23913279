//! The training actor: env copies stepped together with an epsilon-greedy policy over
//! the latest weights, producing transition batches for the learner.

use envs::{AnyEnv, Env, EnvRng, EnvSpec, derive_seed, rng_from_seed};
use protocol::{FinishedEpisode, TransitionBatch, WeightSnapshot};
use rand::RngExt;

use crate::qfunction::QFunction;

/// Linear decay from `start` to `end` over `steps` steps, constant afterwards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSchedule {
    /// Value at step 0.
    pub start: f64,
    /// Value from step `steps` on.
    pub end: f64,
    /// Length of the decay.
    pub steps: u64,
}

impl LinearSchedule {
    /// The value at `step`.
    pub fn value(&self, step: u64) -> f64 {
        if step >= self.steps {
            return self.end;
        }
        self.start + (self.end - self.start) * step as f64 / self.steps as f64
    }
}

/// Steps `envs` copies of one env with epsilon-greedy actions.
pub struct TrainingActor {
    envs: Vec<AnyEnv>,
    observations: Vec<f32>,
    next_observation: Vec<f32>,
    returns: Vec<f64>,
    q: QFunction,
    weights_version: u64,
    rng: EnvRng,
    env_steps: u64,
}

impl TrainingActor {
    /// Actor `id` with `copies` envs of `spec`, acting with `weights`; every random
    /// stream derives from `seed` and `id`.
    ///
    /// # Errors
    /// If the weights do not fit the env.
    pub fn new(
        spec: &EnvSpec,
        id: u32,
        copies: usize,
        seed: u64,
        weights: &WeightSnapshot,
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
            next_observation: vec![0.0; observation_len],
            q: QFunction::new(weights)?,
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
        for (k, env) in self.envs.iter_mut().enumerate() {
            let observation = &mut self.observations[k * n..(k + 1) * n];
            let action = if self.rng.random_bool(epsilon) {
                self.rng.random_range(0..self.q.actions())
            } else {
                self.q.greedy(observation)
            };
            let step = env.step(action);
            env.observe(&mut self.next_observation);
            batch.push(
                observation,
                action as u8,
                step.reward as f32,
                &self.next_observation,
                step.terminated,
            );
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

    #[test]
    fn linear_schedule_decays_then_stays() {
        let s = LinearSchedule { start: 1.0, end: 0.05, steps: 100 };
        assert_eq!(s.value(0), 1.0);
        assert!((s.value(50) - 0.525).abs() < 1e-12);
        assert_eq!(s.value(100), 0.05);
        assert_eq!(s.value(10_000), 0.05);
    }
}
