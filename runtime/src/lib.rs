//! `runtime`: runs a training job from a [`TrainConfig`] over any `transport::Link` and
//! keeps its run directory. It holds the config model (presets, a TOML overlay, the
//! checks every value passes), the [`RunDir`] with its checkpoints and typed output rows,
//! the actor and learner loops, and the two drivers of those loops: [`train`] in one
//! thread and [`supervise`] over processes. Beside training, [`imitate`] teaches a
//! config's network a fixed policy into a run directory of its own.
//!
//! ```text
//! config ──▶ RunDir::create ──▶ train (LocalHub, one thread)      ─┐
//!                           └─▶ supervise (learner + actor processes ├─▶ validation.csv,
//!                                over shared memory, restarts)     ─┘   summary.json, model.bin
//! ```
//!
//! Design decision: no command-line parser and no terminal code live here. A driver
//! tells an [`Observer`] what happens (the launcher's progress bar is one), and bad
//! input comes back as a [`UsageError`] for the caller to print, so the same runtime
//! serves the launcher, the experiment lab and tests alike. The single-process and
//! distributed modes drive the very same learner and actor loops; only the
//! link and the driver differ.

mod actor_loop;
mod config;
mod cpu;
mod imitation;
mod joiner;
mod learner_loop;
mod observer;
mod own_executable;
mod processes;
mod relay;
mod remote;
mod run_dir;
pub mod signals;
mod single_process;
mod supervisor;

pub use config::{GAMMA, MemoryEstimate, ObservationScaling, Preset, TrainConfig, merge};
pub use imitation::{ImitationOrders, ImitationRow, imitate};
pub use joiner::{JoinOrders, RemoteActorEnd, join};
pub use learner_loop::{ActorStatsSummary, ActorSummary, RunSummary, Start, ValidationRow};
pub use observer::Observer;
pub use own_executable::own_executable;
pub use processes::{
    ACTOR_PROCESS, HEARTBEAT_TIMEOUT, LEARNER_PROCESS, ProcessArgs, actor_process, learner_process,
};
pub use relay::{RelayOrders, relay};
pub use remote::{TICKET, Ticket, check_endpoint, check_listening, host_name};
pub use run_dir::{RunDir, default_run_dir, load_model, load_snapshot, mean_weights, private_file};
pub use single_process::train;
pub use supervisor::supervise;

/// Input the user must fix. The runtime finds it before any work starts; a command-line
/// front end prints it as its parser prints its own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Resolves an env id and scenario name into a spec, or a usage error naming the choices.
///
/// # Errors
/// A usage error if the scenario is not one of the env's.
pub fn env_spec(id: envs::EnvId, scenario: &str) -> anyhow::Result<envs::EnvSpec> {
    envs::EnvSpec::new(id, scenario).map_err(|e| UsageError(e.to_string()).into())
}
