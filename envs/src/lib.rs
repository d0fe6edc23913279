//! The environments of the dissertation, their reward structures, test scenarios and
//! evaluation metrics; nothing here knows about learning.
//!
//! Two environment families implement [`Env`]:
//! - [`MountainCar`]: Gymnasium's `MountainCar-v0` in `f64`, with the MCV1 and MCV2
//!   rewards and the scenarios of section 3.4 (force, steep, mirrored, extended);
//! - [`TempReg`]: temperature regulation version 4, with the V4.0, V4.1 and V4.2
//!   rewards and the scenarios of section 4.5.
//!
//! An [`EnvId`] (`mountaincar-v1`, `tempreg-v4.1`, ...) names a family with its reward;
//! with a scenario name it makes an [`EnvSpec`], which builds an [`AnyEnv`]:
//!
//! ```
//! use envs::{Env, EnvId, EnvSpec};
//!
//! let spec = EnvSpec::new(EnvId::MountainCarV1, "steep").unwrap();
//! let mut env = spec.build(7);
//! let mut obs = [0.0f32; 2];
//! loop {
//!     env.observe(&mut obs);
//!     let push = if obs[1] >= 0.0 { 2 } else { 0 };
//!     if env.step(push).done() {
//!         break;
//!     }
//! }
//! ```
//!
//! Design decision: scenarios are data. Each is a parameter set ([`MountainCarParams`],
//! [`TempRegParams`]) run by the same stepping code, so a new scenario is a new value,
//! not a new type, and configs can describe one field by field. Each env also keeps a
//! summary of its current episode ([`EpisodeSummary`]) from which [`Metrics`] computes
//! the dissertation's scores; the scores never depend on the reward the agent was paid.

mod env;
mod metrics;
pub mod mountain_car;
mod reading;
mod seeding;
mod spec;
pub mod tempreg;

pub use env::{Env, Step};
pub use metrics::{
    BucketReport, MeanStat, Metrics, MetricsReport, MountainCarMetrics, MountainCarReport, START_BUCKETS,
    TempRegMetrics, TempRegReport,
};
pub use mountain_car::{
    MountainCar, MountainCarEpisode, MountainCarParams, MountainCarReward, MountainCarScenario,
};
pub use reading::{BonusStep, InsideStart, Reading, RecordScope, RecordStart, V41Terms};
pub use seeding::{EnvRng, derive_seed, rng_from_seed};
pub use spec::{AnyEnv, EnvId, EnvSpec, EpisodeSummary, Family, Scenario, SpecError};
pub use tempreg::{TempReg, TempRegEpisode, TempRegParams, TempRegReward, TempRegScenario};
