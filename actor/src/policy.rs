//! What picks actions, and the baseline policies.

use envs::{EnvRng, rng_from_seed};
use rand::RngExt;

/// Picks an action from an observation.
pub trait Policy {
    /// Called before each episode with a seed of its own, so a stochastic policy's
    /// choices depend on the episode, not on what ran before it.
    fn begin_episode(&mut self, seed: u64) {
        let _ = seed;
    }

    /// The action for `observation`, in `0..action_count` of the env.
    fn act(&mut self, observation: &[f32]) -> usize;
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
