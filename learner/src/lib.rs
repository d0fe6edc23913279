//! The learning half: replay memories (uniform and prioritised), the burn Q-networks,
//! and the update step that trains them, with DQN, DDQN, Duelling and PER as named
//! combinations of its independent axes.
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
//! Design decision: every algorithm shares one update step, and what differs is a choice
//! on independent axes, each a small type in a file of its own: the [`TargetRule`]
//! (`target.rs`: Q-learning's max, or double Q-learning's online argmax rated by the
//! target network), the [`Loss`] (`loss.rs`), the [`Network`] shape (plain or duelling)
//! and the [`ReplayKind`] (uniform, or prioritised, which adds importance weights to the
//! loss and feeds TD errors back as priorities). [`Algorithm`] names the dissertation's
//! four combinations. The two lines that differ between DQN and DDQN stand side by side
//! in [`TargetRule::next_state_value`], which [`Learner::update`] calls; advantage
//! learning's correction (`target.rs`, beyond the dissertation) is one more term of the
//! target, on either rule, and reads the target network's Q of s as well as of s'.
//!
//! Beside it, [`Imitation`] fits the same networks, on the same trainers, to a teacher's
//! actions by supervised learning (`imitation.rs`): a diagnostic of what a network can
//! hold apart from what Q-learning finds.
//!
//! Design decision: the update computes targets, the loss and its slopes itself, from
//! plain Q-values; what computes those Q-values and steps down the slopes is a trainer
//! behind one small trait, chosen by [`Backend`]: the fused trainer (the learner's own
//! forward and backward passes, the fast default) or burn's autodiff on Flex or NdArray
//! (the reference the fused one is tested against).
//!
//! Design decision: the target network's Q-values of a stored transition are computed
//! once per target network and kept by replay slot (`target_cache.rs`), since that network
//! changes only at its hard copies; a trainer opts in only if a row's values do not depend
//! on the rows computed with it ([`Learner::update`] is then the same to the bit).

mod algorithm;
mod fused;
mod imitation;
mod learner;
mod loss;
mod network;
mod replay;
mod rows;
mod target;
mod target_cache;
mod trainer;

pub use algorithm::Algorithm;
pub use imitation::{EpochStats, Fit, Imitation};
pub use learner::{
    Backend, Discount, Learner, LearnerConfig, LearnerState, NumericalError, StateError, StepSize,
    UpdateStats,
};
pub use loss::Loss;
pub use network::{Network, QNetwork, initial_parameters};
pub use replay::{Prioritized, Replay, ReplayKind, SampledBatch, SumTree};
pub use target::TargetRule;
