//! `launcher`: the one command of the project. It turns flags into work: the main job
//! trains an agent (a learner and actor processes under a supervisor, or everything in
//! one thread with `--single-process`), `eval` evaluates fixed policies and trained
//! models, `imitate` teaches a network a fixed policy, `rollout` prints exact trajectories, `join` runs actors for a learner on
//! another host; the hidden `learner-process` and
//! `actor-process` subcommands are the distributed run's processes; `experiment`,
//! `report` and `reproduce` run the dissertation's comparisons, `bench` times the system.
//!
//! Design decision: bad input is a usage error with exit code 2, printed the way clap
//! prints its own, and it is caught before any work starts; failures while working exit
//! with 1.

#[cfg(test)]
mod bad_input;
mod cli;
mod eval;
mod export;
mod imitate;
mod join;
mod progress;
mod rollout;
mod train;

use std::process::ExitCode;

/// The learner allocates and frees the same large tensors at every update; glibc's
/// malloc returns them to the kernel each time (measured: the page faults tripled the
/// update's wall time), mimalloc keeps them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::{CommandFactory, Parser, error::ErrorKind};
use cli::{Cli, Command};
use runtime::UsageError;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let subcommand = cli.command.as_ref().map(Command::name);
    let result = match cli.command {
        Some(Command::Rollout(args)) => rollout::run(&args),
        Some(Command::Eval(args)) => eval::run(&args),
        Some(Command::Imitate(args)) => imitate::run(&args).map(print_path),
        Some(Command::Experiment(args)) => {
            lab::experiment::run(&args.file, &args.options.lab()).map(print_path)
        }
        Some(Command::Report(args)) => lab::report(&args.dir, args.out.as_deref()).map(print_path),
        Some(Command::Reproduce(args)) => lab::reproduce(&args.options.lab()).map(print_path),
        Some(Command::Bench(args)) => lab::bench::run(&args.lab()),
        Some(Command::Export(args)) => export::run(&args).map(print_path),
        Some(Command::Join(args)) => join::run(&args),
        Some(Command::Relay(args)) => join::relay(&args),
        Some(Command::LearnerProcess(args)) => {
            runtime::learner_process(&args.process.orders(), args.resume, args.listen.as_deref())
        }
        Some(Command::ActorProcess(args)) => {
            runtime::actor_process(&args.process.orders(), args.slot, args.incarnation)
        }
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

/// What a subcommand made, for the next command in a pipeline.
fn print_path(path: std::path::PathBuf) {
    println!("{}", path.display());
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
