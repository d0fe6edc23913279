//! `launcher`: the one command of the project. It turns flags into work: the main job
//! trains an agent (a learner and actor processes under a supervisor, or everything in
//! one thread with `--single-process`), `eval` evaluates fixed policies and trained
//! models, `rollout` prints exact trajectories; the hidden `learner-process` and
//! `actor-process` subcommands are the distributed run's processes; `experiment`,
//! `report` and `reproduce` run the dissertation's comparisons, `bench` times the system.
//!
//! Design decision: bad input is a usage error with exit code 2, printed the way clap
//! prints its own, and it is caught before any work starts; failures while working exit
//! with 1.

mod actor_loop;
mod aggregate;
mod bench;
mod cli;
mod config;
mod eval;
mod experiment;
mod learner_loop;
mod processes;
mod progress;
mod rollout;
mod run_dir;
mod supervisor;
mod train;

use std::process::ExitCode;

/// The learner allocates and frees the same large tensors at every update; glibc's
/// malloc returns them to the kernel each time (measured: the page faults tripled the
/// update's wall time), mimalloc keeps them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::{CommandFactory, Parser, error::ErrorKind};
use cli::{Cli, Command};

/// Input the user must fix; reported like clap's own errors, with exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let subcommand = cli.command.as_ref().map(Command::name);
    let result = match cli.command {
        Some(Command::Rollout(args)) => rollout::run(&args),
        Some(Command::Eval(args)) => eval::run(&args),
        Some(Command::Experiment(args)) => experiment::run(&args),
        Some(Command::Report(args)) => experiment::report(&args),
        Some(Command::Reproduce(args)) => experiment::reproduce(&args),
        Some(Command::Bench(args)) => bench::run(&args),
        Some(Command::LearnerProcess(args)) => processes::learner(&args),
        Some(Command::ActorProcess(args)) => processes::actor(&args),
        None => train::run(&cli.run),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => match err.downcast_ref::<UsageError>() {
            Some(usage) => usage_error(subcommand, &usage.0),
            None => {
                eprintln!("error: {err:#}");
                ExitCode::FAILURE
            }
        },
    }
}

/// Prints `message` with the usage of the subcommand it concerns and exits with code 2.
fn usage_error(subcommand: Option<&str>, message: &str) -> ! {
    let mut command = Cli::command();
    command.build();
    let command = match subcommand.and_then(|name| command.find_subcommand_mut(name)) {
        Some(sub) => sub.clone(),
        None => command,
    };
    command.clone().error(ErrorKind::InvalidValue, message).exit()
}

/// Resolves an env id and scenario name into a spec, or a usage error naming the choices.
pub fn env_spec(id: envs::EnvId, scenario: &str) -> anyhow::Result<envs::EnvSpec> {
    envs::EnvSpec::new(id, scenario).map_err(|e| UsageError(e.to_string()).into())
}
