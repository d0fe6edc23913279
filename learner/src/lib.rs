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
//! [`bootstrap_target`], which [`Learner::update`] calls.

mod learner;
mod network;
mod replay;

pub use learner::{
    Algorithm, Backend, Learner, LearnerConfig, LearnerState, Loss, NumericalError, StateError, UpdateStats,
    bootstrap_target, elementwise_loss,
};
pub use network::QNetwork;
pub use replay::{Prioritized, Replay, SampledBatch, SumTree};
