//! The learning half: replay memories (uniform and prioritised), the burn Q-networks,
//! and the DQN, DDQN, Duelling and PER algorithms that train them.
//!
//! A [`Learner`] receives [`protocol::TransitionBatch`]es, makes gradient steps with
//! [`Learner::update`], and hands out [`protocol::WeightSnapshot`]s for the actors:
//!
//! ```text
//! learner.observe(&batch);             // into the replay memory
//! if learner.ready() { learner.update()?; }
//! actors.load(learner.snapshot(v));    // flat f32 weights, read without burn
//! ```
//!
//! Design decision: the four algorithms share one update step. What differs is a
//! property of [`Algorithm`]: how the bootstrap target is formed (DQN: the target
//! network's max; DDQN and the two built on it: the online network's argmax, rated by
//! the target network), whether the network duels, and whether replay is prioritised
//! (which adds importance weights to the loss and feeds TD errors back as priorities).
//! The two lines that differ between DQN and DDQN stand side by side in
//! [`next_state_value`], which [`Learner::update`] calls.
//!
//! Design decision: the update computes targets, the loss and its slopes itself, from
//! plain Q-values; what computes those Q-values and steps down the slopes is a trainer
//! behind one small trait, chosen by [`Backend`]: the fused trainer (the learner's own
//! forward and backward passes, the fast default) or burn's autodiff on Flex or NdArray
//! (the reference the fused one is tested against).

mod fused;
mod learner;
mod network;
mod replay;
mod trainer;

pub use learner::{
    Algorithm, Backend, Learner, LearnerConfig, LearnerState, Loss, NumericalError, StateError, UpdateStats,
    loss_and_slope, next_state_value,
};
pub use network::{QNetwork, initial_parameters};
pub use replay::{Prioritized, Replay, SampledBatch, SumTree};
