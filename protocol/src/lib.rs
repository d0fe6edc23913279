//! The vocabulary that actors and learners share at run time, and nothing else: the
//! messages they exchange and the layout of the weights they share.
//!
//! ```text
//! actor:   step envs ─▶ TransitionBatch ──transport──▶ learner: replay, updates
//! actor:   load weights ◀── WeightSnapshot ◀──transport── learner: every sync interval
//! ```
//!
//! Design decision: messages are flat arrays of plain numbers (structure of arrays, one
//! `Vec` per field), so a batch is built without per-transition allocation, copied into
//! the replay memory with slice copies, and kept as plain arrays for the distributed
//! mode's encoding (not built yet). The crate has no burn and no env types: a weight snapshot
//! is a [`NetworkLayout`] plus one `f32` slice, readable by a plain-Rust forward pass.

use serde::{Deserialize, Serialize};

/// Transitions from one actor, in the order the actor made them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransitionBatch {
    /// The actor that made them.
    pub actor: u32,
    /// Per-actor batch counter, starting at 0.
    pub sequence: u64,
    /// Values per observation.
    pub observation_len: usize,
    /// Observations, `len() * observation_len` values, row-major.
    pub observations: Vec<f32>,
    /// Action taken in each observation.
    pub actions: Vec<u8>,
    /// Reward of each transition.
    pub rewards: Vec<f32>,
    /// Observation after each action (before any reset), same layout as `observations`.
    pub next_observations: Vec<f32>,
    /// The transition ended its episode in a terminal state: no bootstrap.
    pub terminated: Vec<bool>,
    /// Episodes that ended in this batch, with their return under the training reward.
    pub finished_episodes: Vec<FinishedEpisode>,
}

/// An episode an actor finished.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FinishedEpisode {
    /// Steps the episode took.
    pub steps: u32,
    /// Its undiscounted return under the training reward.
    pub total_reward: f64,
}

impl TransitionBatch {
    /// An empty batch for observations of `observation_len` values.
    pub fn new(actor: u32, observation_len: usize) -> Self {
        Self { actor, observation_len, ..Self::default() }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True without transitions.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Appends one transition.
    pub fn push(
        &mut self,
        observation: &[f32],
        action: u8,
        reward: f32,
        next_observation: &[f32],
        terminated: bool,
    ) {
        debug_assert_eq!(observation.len(), self.observation_len);
        debug_assert_eq!(next_observation.len(), self.observation_len);
        self.observations.extend_from_slice(observation);
        self.actions.push(action);
        self.rewards.push(reward);
        self.next_observations.extend_from_slice(next_observation);
        self.terminated.push(terminated);
    }

    /// Empties the batch for reuse, keeping its buffers, and advances the sequence.
    pub fn clear(&mut self) {
        self.sequence += 1;
        self.observations.clear();
        self.actions.clear();
        self.rewards.clear();
        self.next_observations.clear();
        self.terminated.clear();
        self.finished_episodes.clear();
    }
}

/// The shape of a Q-network, which fixes how a flat weight vector is read.
///
/// Parameters are laid out layer by layer, each as its weight matrix (`inputs × outputs`,
/// row-major: the weights from input 0 first) followed by its bias. A plain network is
/// `inputs → hidden[0] → … → actions`. A duelling network shares the first hidden layer;
/// then a value stream (`hidden[1..] → 1`) and an advantage stream (`hidden[1..] →
/// actions`) follow, in that order, and Q = V + A − mean(A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkLayout {
    /// Observation values the network reads.
    pub inputs: usize,
    /// Hidden layer widths (ReLU after each); at least one.
    pub hidden: Vec<usize>,
    /// Number of actions (Q-values out).
    pub actions: usize,
    /// Value and advantage streams after the first hidden layer.
    pub dueling: bool,
    /// Fixed input scaling, part of the network: it reads `(x - offset) * scale`.
    pub input_offset: Vec<f32>,
    /// See `input_offset`.
    pub input_scale: Vec<f32>,
}

impl NetworkLayout {
    /// A layout whose fixed input scaling maps each observation value's `(low, high)`
    /// range onto [-1, 1].
    pub fn scaled(ranges: &[(f32, f32)], hidden: Vec<usize>, actions: usize, dueling: bool) -> Self {
        Self {
            inputs: ranges.len(),
            hidden,
            actions,
            dueling,
            input_offset: ranges.iter().map(|(low, high)| (low + high) / 2.0).collect(),
            input_scale: ranges.iter().map(|(low, high)| 2.0 / (high - low)).collect(),
        }
    }

    /// `(inputs, outputs)` of each linear layer, in parameter order.
    pub fn linear_layers(&self) -> Vec<(usize, usize)> {
        let mut layers = vec![(self.inputs, self.hidden[0])];
        let chain = |out: usize, layers: &mut Vec<(usize, usize)>| {
            let mut width = self.hidden[0];
            for &h in &self.hidden[1..] {
                layers.push((width, h));
                width = h;
            }
            layers.push((width, out));
        };
        if self.dueling {
            chain(1, &mut layers);
            chain(self.actions, &mut layers);
        } else {
            chain(self.actions, &mut layers);
        }
        layers
    }

    /// Total number of `f32` parameters.
    pub fn parameter_count(&self) -> usize {
        self.linear_layers().iter().map(|(i, o)| i * o + o).sum()
    }
}

/// The learner's weights at one moment, broadcast to actors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WeightSnapshot {
    /// Increases by one with every snapshot the learner publishes.
    pub version: u64,
    /// Gradient updates the learner had made when it took the snapshot.
    pub learner_updates: u64,
    /// Env steps the learner had received, which drives the actors' epsilon schedule.
    pub env_steps: u64,
    /// How to read `parameters`.
    pub layout: NetworkLayout,
    /// All parameters, laid out as [`NetworkLayout`] describes.
    pub parameters: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(hidden: Vec<usize>, dueling: bool) -> NetworkLayout {
        NetworkLayout {
            inputs: 9,
            hidden,
            actions: 8,
            dueling,
            input_offset: vec![0.0; 9],
            input_scale: vec![1.0; 9],
        }
    }

    #[test]
    fn layers_of_plain_and_duelling_networks() {
        assert_eq!(layout(vec![128, 128], false).linear_layers(), [(9, 128), (128, 128), (128, 8)]);
        assert_eq!(
            layout(vec![128, 128], true).linear_layers(),
            [(9, 128), (128, 128), (128, 1), (128, 128), (128, 8)]
        );
        assert_eq!(layout(vec![256], true).linear_layers(), [(9, 256), (256, 1), (256, 8)]);
        assert_eq!(layout(vec![256], false).parameter_count(), 9 * 256 + 256 + 256 * 8 + 8);
    }

    #[test]
    fn batches_are_reused_without_losing_their_actor() {
        let mut batch = TransitionBatch::new(3, 2);
        batch.push(&[1.0, 2.0], 1, -1.0, &[3.0, 4.0], false);
        batch.push(&[3.0, 4.0], 2, -1.0, &[5.0, 6.0], true);
        assert_eq!(batch.len(), 2);
        assert_eq!(batch.next_observations, [3.0, 4.0, 5.0, 6.0]);
        batch.clear();
        assert!(batch.is_empty());
        assert_eq!((batch.actor, batch.sequence, batch.observation_len), (3, 1, 2));
    }
}
