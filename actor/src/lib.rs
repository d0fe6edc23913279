//! Runs policies on environments: the [`Policy`] interface, the baseline policies, and
//! the evaluation loop that turns episodes into the dissertation's metrics.
//!
//! An actor owns env copies and something that picks actions; it never learns. Today
//! that is the evaluation of fixed policies ([`UniformRandom`], [`EnergyPump`]); trained
//! Q-networks plug in through the same [`Policy`] trait.
//!
//! ```
//! use actor::{EnergyPump, evaluate};
//! use envs::{EnvId, EnvSpec};
//!
//! let spec = EnvSpec::standard(EnvId::MountainCarV1);
//! let result = evaluate(&spec, || EnergyPump, 20, 1, 2);
//! assert_eq!(result.episodes, 20);
//! ```
//!
//! Design decision: every evaluation episode gets its own seed, derived from the run's
//! seed and the episode's index, for the env and the policy alike. Splitting the
//! episodes over any number of worker threads therefore gives the same episodes, and
//! evaluation parallelises without changing its result.

mod evaluate;
mod policy;
mod qfunction;
mod training;

pub use evaluate::{Evaluation, evaluate};
pub use policy::{EnergyPump, Policy, UniformRandom};
pub use qfunction::QFunction;
pub use training::{LinearSchedule, TrainingActor};
