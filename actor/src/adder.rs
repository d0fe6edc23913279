//! The adder: the one path from an actor's env steps to the transitions it sends, as
//! Acme's adders are the one path from an actor to replay. It makes n-step transitions
//! (1-step ones when n is 1) per env copy, right at episode ends.
//!
//! A transition that starts at step t of an episode spans k = min(n, T − t) steps, where
//! T is the episode's length: it holds the observation and action of step t, the return
//! `Σ_{i<k} γ^i r_{t+i}`, the observation after step t + k − 1 and k, so the learner's
//! target is `R + γ^k · V(s_{t+k})`. An episode that terminated does not bootstrap (every
//! transition that reaches its end is marked terminated); one that was truncated
//! bootstraps from its last observation. Steps of an episode that never ends (the actor
//! stops or is restarted) are never sent: a restarted actor starts new episodes.

use std::collections::VecDeque;

use protocol::TransitionBatch;

/// The steps of one env copy that do not yet make a whole transition.
#[derive(Clone, Debug, Default)]
struct Pending {
    /// Observations, oldest first, end to end.
    observations: VecDeque<f32>,
    actions: VecDeque<u8>,
    rewards: VecDeque<f64>,
}

/// Turns the env steps of an actor's env copies into n-step transitions.
#[derive(Clone, Debug)]
pub struct Adder {
    n: usize,
    /// γ^i for i in 0..n, the weights of a window's rewards.
    powers: Vec<f64>,
    observation_len: usize,
    pending: Vec<Pending>,
    /// The first observation of the transition being made.
    start: Vec<f32>,
}

/// How an env step ended, for the adder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepEnd {
    /// The episode goes on.
    Running,
    /// The episode ended in a terminal state: no bootstrap.
    Terminated,
    /// The episode was cut short (a time limit): bootstrap from the last observation.
    Truncated,
}

impl Adder {
    /// An adder of `n`-step transitions discounted by `gamma`, for `copies` env copies
    /// with observations of `observation_len` values.
    ///
    /// # Panics
    /// If `n` is 0 or above 255 (a transition's step count is a byte on the wire).
    pub fn new(copies: usize, observation_len: usize, n: usize, gamma: f64) -> Self {
        assert!((1..=usize::from(u8::MAX)).contains(&n), "n-step returns need 1 <= n <= 255, not {n}");
        let powers = (0..n).map(|i| gamma.powi(i32::try_from(i).expect("n <= 255"))).collect();
        let start = Vec::with_capacity(observation_len);
        Self { n, powers, observation_len, pending: vec![Pending::default(); copies], start }
    }

    /// Takes env copy `copy`'s step from `observation` by `action`, with `reward`, to
    /// `next_observation` (before any reset), and appends to `batch` the transitions it
    /// completes: none while fewer than n steps wait, one once n do, all that wait when the
    /// episode ends.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        copy: usize,
        observation: &[f32],
        action: u8,
        reward: f64,
        next_observation: &[f32],
        end: StepEnd,
        batch: &mut TransitionBatch,
    ) {
        if self.n == 1 {
            // The common case needs no queue: the step is its own transition.
            let terminated = end == StepEnd::Terminated;
            batch.push(observation, action, reward as f32, next_observation, terminated, 1);
            return;
        }
        let pending = &mut self.pending[copy];
        pending.observations.extend(observation);
        pending.actions.push_back(action);
        pending.rewards.push_back(reward);
        let waiting = pending.actions.len();
        let emit = match end {
            StepEnd::Running if waiting < self.n => 0,
            StepEnd::Running => 1,
            StepEnd::Terminated | StepEnd::Truncated => waiting,
        };
        let len = self.observation_len;
        for _ in 0..emit {
            let steps = pending.actions.len();
            let discounted: f64 = pending.rewards.iter().zip(&self.powers).map(|(r, p)| r * p).sum();
            self.start.clear();
            self.start.extend(pending.observations.drain(..len));
            let action = pending.actions.pop_front().expect("a step waits");
            pending.rewards.pop_front();
            let terminated = end == StepEnd::Terminated;
            let steps = u8::try_from(steps).expect("at most n <= 255 steps wait");
            batch.push(&self.start, action, discounted as f32, next_observation, terminated, steps);
        }
    }

    /// Steps of `copy` waiting to make a transition.
    pub fn waiting(&self, copy: usize) -> usize {
        self.pending[copy].actions.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds one env copy an episode of `rewards` whose observations are the step index,
    /// ending as `end` says; returns the batch.
    fn episode(n: usize, gamma: f64, rewards: &[f64], end: StepEnd) -> TransitionBatch {
        let mut adder = Adder::new(1, 1, n, gamma);
        let mut batch = TransitionBatch::new(0, 1);
        for (t, &reward) in rewards.iter().enumerate() {
            let last = t + 1 == rewards.len();
            let this_end = if last { end } else { StepEnd::Running };
            adder.add(0, &[t as f32], t as u8, reward, &[(t + 1) as f32], this_end, &mut batch);
        }
        batch
    }

    #[test]
    fn a_terminated_episode_gives_exact_returns_and_no_bootstrap_at_its_end() {
        let batch = episode(3, 0.5, &[1.0, 2.0, 4.0, 8.0, 16.0], StepEnd::Terminated);
        // One transition per step, starting at each step in order.
        assert_eq!(batch.observations, [0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(batch.actions, [0, 1, 2, 3, 4]);
        // t=0: 1 + 0.5·2 + 0.25·4 = 3, then 2 + 2 + 2 = 6, 4 + 4 + 4 = 12; at the end
        // 8 + 0.5·16 = 16 and 16.
        assert_eq!(batch.rewards, [3.0, 6.0, 12.0, 16.0, 16.0]);
        assert_eq!(batch.steps, [3, 3, 3, 2, 1]);
        // Full windows look n steps ahead; the last ones reach the terminal state.
        assert_eq!(batch.next_observations, [3.0, 4.0, 5.0, 5.0, 5.0]);
        assert_eq!(batch.terminated, [false, false, true, true, true]);
    }

    #[test]
    fn a_truncated_episode_bootstraps_from_its_last_observation() {
        let batch = episode(3, 0.5, &[1.0, 2.0, 4.0, 8.0], StepEnd::Truncated);
        assert_eq!(batch.rewards, [3.0, 6.0, 8.0, 8.0]);
        assert_eq!(batch.steps, [3, 3, 2, 1]);
        assert_eq!(batch.next_observations, [3.0, 4.0, 4.0, 4.0]);
        assert_eq!(batch.terminated, [false; 4]);
    }

    #[test]
    fn an_episode_shorter_than_n_is_sent_whole_at_its_end() {
        let batch = episode(5, 0.5, &[2.0, 2.0], StepEnd::Terminated);
        assert_eq!(batch.rewards, [3.0, 2.0]);
        assert_eq!(batch.steps, [2, 1]);
        assert_eq!(batch.next_observations, [2.0, 2.0]);
        assert_eq!(batch.terminated, [true, true]);
        // Nothing is sent before the end.
        let mut adder = Adder::new(1, 1, 5, 0.5);
        let mut batch = TransitionBatch::new(0, 1);
        for t in 0..4 {
            adder.add(0, &[t as f32], 0, 1.0, &[t as f32 + 1.0], StepEnd::Running, &mut batch);
        }
        assert!(batch.is_empty());
        assert_eq!(adder.waiting(0), 4);
    }

    #[test]
    fn one_step_transitions_are_the_steps_themselves() {
        let batch = episode(1, 0.9, &[1.5, -2.0, 0.25], StepEnd::Terminated);
        assert_eq!(batch.rewards, [1.5, -2.0, 0.25]);
        assert_eq!(batch.steps, [1, 1, 1]);
        assert_eq!(batch.next_observations, [1.0, 2.0, 3.0]);
        assert_eq!(batch.terminated, [false, false, true]);
    }

    #[test]
    fn env_copies_keep_their_own_windows() {
        let mut adder = Adder::new(2, 1, 2, 1.0);
        let mut batch = TransitionBatch::new(0, 1);
        // Copy 0 steps at 0, 1, 2; copy 1 at 10, 11 and ends; interleaved.
        adder.add(0, &[0.0], 0, 1.0, &[1.0], StepEnd::Running, &mut batch);
        adder.add(1, &[10.0], 1, 10.0, &[11.0], StepEnd::Running, &mut batch);
        adder.add(0, &[1.0], 0, 2.0, &[2.0], StepEnd::Running, &mut batch);
        adder.add(1, &[11.0], 1, 20.0, &[12.0], StepEnd::Terminated, &mut batch);
        assert_eq!(batch.observations, [0.0, 10.0, 11.0]);
        assert_eq!(batch.rewards, [3.0, 30.0, 20.0]);
        assert_eq!(batch.next_observations, [2.0, 12.0, 12.0]);
        assert_eq!(batch.terminated, [false, true, true]);
        assert_eq!((adder.waiting(0), adder.waiting(1)), (1, 0));
    }
}
