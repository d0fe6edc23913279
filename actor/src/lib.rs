//! Runs policies on environments: the [`Policy`] interface, the baseline policies, the
//! evaluation loop that turns episodes into the dissertation's metrics, and the
//! epsilon-greedy [`TrainingActor`] that feeds the learner, with its [`Exploration`] rule
//! and the [`Adder`] that turns its env steps into (n-step) transitions; and
//! [`demonstrate`], a teacher's actions on episodes for a network to imitate.
//!
//! An actor owns env copies and something that picks actions; it never learns. Fixed
//! policies ([`UniformRandom`], [`EnergyPump`], [`Thermostat`], [`Planner`]) and trained networks ([`QFunction`], the
//! learner's weights evaluated in plain Rust from a `protocol::WeightSnapshot`) plug in
//! through the same [`Policy`] trait, so validation and evaluation share one loop.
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
//! Design decisions: the actor reads weights as flat `f32` slices with its own forward
//! pass instead of a tensor library, so a greedy action on MountainCar's network costs
//! 0.73 µs (`cargo bench -p actor`) and actors never link burn. Every evaluation
//! episode gets its own seed, derived from the run's seed and the episode's index, for
//! the env and the policy alike; splitting the episodes over any number of worker
//! threads therefore gives the same episodes, and evaluation parallelises without
//! changing its result.

mod adder;
mod demonstration;
mod evaluate;
mod exploration;
mod planner;
mod policy;
mod qfunction;
mod training;

pub use adder::{Adder, StepEnd};
pub use demonstration::{Demonstrations, demonstrate};
pub use evaluate::{Evaluation, evaluate};
pub use exploration::{Exploration, LinearSchedule, apex_epsilon};
pub use planner::Planner;
pub use policy::{EnergyPump, Fixed, FixedPolicy, Policy, Thermostat, UniformRandom};
pub use qfunction::QFunction;
pub use training::{NStep, TimeLimit, TrainingActor};
