//! The vocabulary that actors and learners share at run time, and nothing else: the
//! messages they exchange and the layout of the weights they share.
//!
//! ```text
//! actor:   step envs ─▶ TransitionBatch ──transport──▶ learner: replay, updates
//! actor:   load weights ◀── WeightSnapshot ◀──transport── learner: every sync interval
//! ```
//!
//! [`LearnerStatus`] carries the learner's progress and each actor's credit (how many of
//! its transitions the learner has taken), [`ActorStats`] the actors' own counts, and
//! [`Control`] the launcher's heartbeat and stop. [`wire`] turns each into bytes behind
//! a versioned, checksummed header; [`services`] names the streams of one run.
//!
//! Design decision: messages are flat arrays of plain numbers (structure of arrays, one
//! `Vec` per field), so a batch is built without per-transition allocation, copied into
//! the replay memory with slice copies, and sent as raw arrays. The crate has no burn, no
//! env types and no transport: a weight snapshot is a [`NetworkLayout`] plus one `f32`
//! slice, readable by a plain-Rust forward pass.

use serde::{Deserialize, Serialize};

pub mod join;
pub mod services;
pub mod wire;

pub use services::{Channel, RunId};
pub use wire::{DecodeError, Kind, Message};

/// Transitions from one actor, in the order the actor made them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransitionBatch {
    /// The actor that made them.
    pub actor: u32,
    /// How many times the actor had been restarted when it made them (0 at first).
    pub incarnation: u32,
    /// Per-actor batch counter, starting at 0 for each incarnation.
    pub sequence: u64,
    /// Env steps this incarnation of the actor had made after the batch.
    pub actor_env_steps: u64,
    /// Version of the weights the actor acted with.
    pub weights_version: u64,
    /// Values per observation.
    pub observation_len: usize,
    /// Observations, `len() * observation_len` values, row-major.
    pub observations: Vec<f32>,
    /// Action taken in each observation.
    pub actions: Vec<u8>,
    /// Return of each transition: its `steps` rewards, discounted (the reward itself for
    /// a 1-step transition).
    pub rewards: Vec<f32>,
    /// Observation `steps` env steps after each action (before any reset), same layout
    /// as `observations`: the state the learner bootstraps from.
    pub next_observations: Vec<f32>,
    /// The transition ended its episode in a terminal state: no bootstrap.
    pub terminated: Vec<bool>,
    /// Env steps each transition spans, `k` in its target `R + γ^k V(s')`: n for an n-step
    /// transition, fewer at an episode's end, 1 for all with 1-step returns.
    pub steps: Vec<u8>,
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

    /// Appends one transition of `steps` env steps (1 for a plain transition).
    pub fn push(
        &mut self,
        observation: &[f32],
        action: u8,
        reward: f32,
        next_observation: &[f32],
        terminated: bool,
        steps: u8,
    ) {
        debug_assert_eq!(observation.len(), self.observation_len);
        debug_assert_eq!(next_observation.len(), self.observation_len);
        self.observations.extend_from_slice(observation);
        self.actions.push(action);
        self.rewards.push(reward);
        self.next_observations.extend_from_slice(next_observation);
        self.terminated.push(terminated);
        self.steps.push(steps);
    }

    /// Appends all transitions and finished episodes of `other`.
    pub fn append(&mut self, other: &TransitionBatch) {
        debug_assert_eq!(other.observation_len, self.observation_len);
        self.observations.extend_from_slice(&other.observations);
        self.actions.extend_from_slice(&other.actions);
        self.rewards.extend_from_slice(&other.rewards);
        self.next_observations.extend_from_slice(&other.next_observations);
        self.terminated.extend_from_slice(&other.terminated);
        self.steps.extend_from_slice(&other.steps);
        self.finished_episodes.extend_from_slice(&other.finished_episodes);
    }

    /// Empties the batch for reuse, keeping its buffers, and advances the sequence.
    pub fn clear(&mut self) {
        self.sequence += 1;
        self.observations.clear();
        self.actions.clear();
        self.rewards.clear();
        self.next_observations.clear();
        self.terminated.clear();
        self.steps.clear();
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
    /// One observation value read as indicators, instead of or beside its scaled value (a
    /// variant; `None` reads every value scaled).
    #[serde(default)]
    pub one_hot: Option<OneHot>,
}

/// A count among the observation values (the temperature task's countdown), read by the
/// network as `count` indicators, one per value 1..=`count`, in its place among the
/// inputs (after its scaled value, with `keep_value`). A value outside 1..=`count` is read as the nearest end: the network has no
/// input for a count it was not built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OneHot {
    /// Which observation value.
    pub input: usize,
    /// Indicators, for the values 1..=`count`.
    pub count: usize,
    /// Whether the value also stays an input, scaled, before its indicators.
    #[serde(default)]
    pub keep_value: bool,
}

/// How the network reads one of its first layer's inputs from an observation:
/// `v = (clamp(x[source], low, high) - offset) * scale`, then `max(0, 1 - |v|)` for an
/// indicator and `v` itself otherwise. One formula for scaled values (infinite bounds) and
/// indicators (level `offset`, bounds 1 and the count), so that every backend computes
/// the same numbers with the same elementwise operations; an indicator of an integer
/// count is exactly 0 or 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputColumn {
    /// The observation value it reads.
    pub source: usize,
    /// See the type.
    pub low: f32,
    /// See the type.
    pub high: f32,
    /// See the type.
    pub offset: f32,
    /// See the type.
    pub scale: f32,
    /// Whether it is an indicator.
    pub indicator: bool,
}

impl InputColumn {
    /// The column's value for an observation whose value at `source` is `x`.
    #[inline]
    pub fn read(&self, x: f32) -> f32 {
        let v = (x.clamp(self.low, self.high) - self.offset) * self.scale;
        if !self.indicator {
            return v;
        }
        // Not `max`, which turns NaN into 0: a NaN observation stays NaN, as in the
        // fused trainer's ReLU (learner/src/fused.rs).
        let hot = 1.0 - v.abs();
        if hot < 0.0 { 0.0 } else { hot }
    }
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
            one_hot: None,
        }
    }

    /// The width of the first layer's input: the observation values, with a one-hot
    /// value's indicators in its place (after it, where `keep_value`).
    pub fn encoded_inputs(&self) -> usize {
        self.one_hot
            .map_or(self.inputs, |one_hot| self.inputs - usize::from(!one_hot.keep_value) + one_hot.count)
    }

    /// How each of the first layer's inputs is read, in order.
    pub fn encoding(&self) -> Vec<InputColumn> {
        let mut columns = Vec::with_capacity(self.encoded_inputs());
        for source in 0..self.inputs {
            let scaled = InputColumn {
                source,
                low: f32::NEG_INFINITY,
                high: f32::INFINITY,
                offset: self.input_offset[source],
                scale: self.input_scale[source],
                indicator: false,
            };
            match self.one_hot {
                Some(one_hot) if one_hot.input == source => {
                    if one_hot.keep_value {
                        columns.push(scaled);
                    }
                    columns.extend((1..=one_hot.count).map(|level| InputColumn {
                        source,
                        low: 1.0,
                        high: one_hot.count as f32,
                        offset: level as f32,
                        scale: 1.0,
                        indicator: true,
                    }));
                }
                _ => columns.push(scaled),
            }
        }
        columns
    }

    /// `(inputs, outputs)` of each linear layer, in parameter order.
    pub fn linear_layers(&self) -> Vec<(usize, usize)> {
        let mut layers = vec![(self.encoded_inputs(), self.hidden[0])];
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

    /// Checks that the layout describes a network this project can build, within
    /// bounds that keep every size computation from overflowing (a layout read from
    /// the wire is not trusted).
    ///
    /// # Errors
    /// Names the first field out of range.
    pub fn check(&self) -> Result<(), String> {
        const MAX_WIDTH: usize = 1 << 16;
        const MAX_HIDDEN_LAYERS: usize = 16;
        let in_range = |what: &str, value: usize, max: usize| {
            if (1..=max).contains(&value) {
                Ok(())
            } else {
                Err(format!("{what} is {value}, not in 1..={max}"))
            }
        };
        in_range("inputs", self.inputs, MAX_WIDTH)?;
        in_range("actions", self.actions, usize::from(u8::MAX) + 1)?;
        in_range("the number of hidden layers", self.hidden.len(), MAX_HIDDEN_LAYERS)?;
        for &width in &self.hidden {
            in_range("a hidden width", width, MAX_WIDTH)?;
        }
        if self.input_offset.len() != self.inputs || self.input_scale.len() != self.inputs {
            return Err(format!(
                "the input scaling has {} offsets and {} scales for {} inputs",
                self.input_offset.len(),
                self.input_scale.len(),
                self.inputs
            ));
        }
        if let Some(OneHot { input, count, .. }) = self.one_hot {
            if input >= self.inputs {
                return Err(format!("the one-hot input is {input}, not one of the {} inputs", self.inputs));
            }
            in_range("the one-hot count", count, MAX_WIDTH)?;
        }
        Ok(())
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

/// What the learner tells the actors and the launcher, often: its progress, and how
/// many transitions of each actor it has taken, which is the actors' credit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnerStatus {
    /// Training episodes finished, over all actors.
    pub episodes: u64,
    /// Env steps received, over all actors; drives the linear epsilon schedule.
    pub env_steps: u64,
    /// Gradient steps made.
    pub updates: u64,
    /// Version of the newest weight snapshot published.
    pub weights_version: u64,
    /// Per actor slot: the incarnation last heard from and how many of its transitions
    /// the learner has taken into replay.
    pub consumed: Vec<ActorCredit>,
    /// Mean reward of the newest validation.
    pub last_validation: Option<f64>,
    /// Training is over: actors stop.
    pub finished: bool,
}

/// How many transitions of one actor incarnation the learner has taken.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActorCredit {
    /// The incarnation counted.
    pub incarnation: u32,
    /// Transitions of it taken into replay.
    pub transitions: u64,
}

/// What an actor reports about itself, about once a second.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActorStats {
    /// Actor slot.
    pub actor: u32,
    /// Restart count of the slot.
    pub incarnation: u32,
    /// Env steps of this incarnation.
    pub env_steps: u64,
    /// Episodes it finished.
    pub episodes: u64,
    /// Version of the weights it acts with.
    pub weights_version: u64,
    /// Seconds it spent waiting for credit.
    pub waiting_seconds: f64,
}

/// What the launcher tells every process.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Control {
    /// The launcher is alive; a process that hears none for a while exits.
    Heartbeat,
    /// Finish what is in hand and exit.
    Stop,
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
            one_hot: None,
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
    fn a_one_hot_input_takes_its_count_of_first_layer_inputs_in_its_place() {
        let layout = NetworkLayout {
            input_offset: (0..9).map(|k| k as f32).collect(),
            one_hot: Some(OneHot { input: 5, count: 24, keep_value: false }),
            ..layout(vec![128, 128], false)
        };
        assert_eq!(layout.encoded_inputs(), 32);
        assert_eq!(layout.linear_layers()[0], (32, 128));
        let columns = layout.encoding();
        let sources: Vec<usize> = columns.iter().map(|c| c.source).collect();
        assert_eq!(sources, [&[0, 1, 2, 3, 4][..], &[5; 24], &[6, 7, 8]].concat());
        // Scaled values as before; the countdown's indicator of its value exactly 1, the
        // others exactly 0; counts outside 1..=24 read as the nearest end.
        assert_eq!(columns[3].read(10.0), (10.0 - 3.0) * 1.0);
        for (countdown, hot) in [(1.0, 1), (7.0, 7), (24.0, 24), (144.0, 24), (0.0, 1)] {
            let read: Vec<f32> = columns[5..29].iter().map(|c| c.read(countdown)).collect();
            let expected: Vec<f32> = (1..=24).map(|level| if level == hot { 1.0 } else { 0.0 }).collect();
            assert_eq!(read, expected, "countdown {countdown}");
        }
        assert_eq!(layout.check(), Ok(()));
        let kept = NetworkLayout {
            one_hot: Some(OneHot { keep_value: true, ..layout.one_hot.unwrap() }),
            ..layout.clone()
        };
        assert_eq!((kept.encoded_inputs(), kept.linear_layers()[0]), (33, (33, 128)));
        let kept_columns = kept.encoding();
        assert_eq!((kept_columns[5].source, kept_columns[5].indicator), (5, false));
        assert_eq!(kept_columns[5].read(7.0), 7.0 - 5.0, "the countdown scaled, offset 5 and scale 1 here");
        assert_eq!(&kept_columns[6..], &columns[5..]);
        let outside = NetworkLayout {
            one_hot: Some(OneHot { input: 9, count: 24, keep_value: false }),
            ..layout.clone()
        };
        assert!(outside.check().unwrap_err().contains("one-hot input is 9"));
        let empty =
            NetworkLayout { one_hot: Some(OneHot { input: 5, count: 0, keep_value: false }), ..layout };
        assert!(empty.check().unwrap_err().contains("one-hot count"));
    }

    #[test]
    fn batches_are_reused_without_losing_their_actor() {
        let mut batch = TransitionBatch::new(3, 2);
        batch.push(&[1.0, 2.0], 1, -1.0, &[3.0, 4.0], false, 1);
        batch.push(&[3.0, 4.0], 2, -1.0, &[5.0, 6.0], true, 2);
        assert_eq!(batch.len(), 2);
        assert_eq!(batch.next_observations, [3.0, 4.0, 5.0, 6.0]);
        batch.clear();
        assert!(batch.is_empty());
        assert_eq!((batch.actor, batch.sequence, batch.observation_len), (3, 1, 2));
    }
}
