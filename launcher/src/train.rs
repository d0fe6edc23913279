//! The main job: resolve the config from the flags, create (or reopen) the run
//! directory, and train in one thread or under the supervisor of processes.

use std::path::{Path, PathBuf};

use envs::EnvSpec;
use runtime::{RunDir, Start, TrainConfig, UsageError};

use crate::cli::RunArgs;
use crate::progress::Progress;

/// Remote actor slots of a run that listens, unless `--remote-actors` says otherwise.
const DEFAULT_REMOTE_ACTORS: i64 = 4;

/// A run ready to train: its config, checked, and its directory, locked.
pub struct Prepared {
    config: TrainConfig,
    spec: EnvSpec,
    run: RunDir,
    start: Start,
}

/// Resolves the config and creates (or reopens) the run directory. Nothing is written
/// before every check passed: a refused `--resume` leaves its run as it was, a refused
/// new run leaves no directory.
///
/// # Errors
/// Usage errors.
pub fn prepare(args: &RunArgs) -> anyhow::Result<Prepared> {
    if let Some(endpoint) = &args.listen {
        runtime::check_endpoint(endpoint, args.listen_beyond_loopback)?;
    }
    if let Some(from) = &args.extend {
        return extend(args, from);
    }
    Ok(match &args.resume {
        Some(path) => {
            let usage = |e: String| UsageError(format!("--resume {}: {e}", path.display()));
            let (run, mut config) = RunDir::resume(path).map_err(|e| usage(format!("{e:#}")))?;
            if let Some(episodes) = args.episodes {
                config.episodes = episodes;
            }
            let spec = config.validate_to_start().map_err(|e| usage(e.to_string()))?;
            runtime::check_listening(&config, args.listen.as_deref()).map_err(|e| usage(e.to_string()))?;
            if args.episodes.is_some() {
                run.write_config(&config)?;
            }
            Prepared { config, spec, run, start: Start::Resume }
        }
        None => {
            let mut overlay = args.overlay()?;
            if args.listen.is_some() && args.remote_actors.is_none() {
                overlay.insert("remote_actors".into(), DEFAULT_REMOTE_ACTORS.into());
            }
            let (config, spec) = TrainConfig::resolve(args.config.as_deref(), overlay)?;
            runtime::check_listening(&config, args.listen.as_deref())?;
            let path = args.run_dir.clone().unwrap_or_else(|| runtime::default_run_dir(&config));
            let run = RunDir::create(&path, &config)?;
            Prepared { config, spec, run, start: Start::Fresh }
        }
    })
}

/// `--extend FROM`: the finished run's config with the new budget, checked, then its copy
/// in a new directory to resume; nothing is written before every check passed.
fn extend(args: &RunArgs, from: &Path) -> anyhow::Result<Prepared> {
    let usage = |e: String| UsageError(format!("--extend {}: {e}", from.display()));
    let episodes = args.episodes.expect("clap requires --episodes with --extend");
    let mut config = RunDir::finished(from).map_err(|e| usage(format!("{e:#}")))?;
    if episodes <= config.episodes {
        return Err(usage(format!(
            "--episodes {episodes} is not more than the {} the run trained; give a larger budget",
            config.episodes
        ))
        .into());
    }
    config.episodes = episodes;
    let spec = config.validate_to_start().map_err(|e| usage(e.to_string()))?;
    runtime::check_listening(&config, args.listen.as_deref()).map_err(|e| usage(e.to_string()))?;
    let into = args.run_dir.clone().unwrap_or_else(|| extended_dir(from, episodes));
    let run = RunDir::extend(from, &into, &config)?;
    Ok(Prepared { config, spec, run, start: Start::Resume })
}

/// Where `--extend FROM --episodes N` trains without `--run-dir`: FROM-to-N beside it.
fn extended_dir(from: &Path, episodes: u64) -> PathBuf {
    let name = from.file_name().map_or_else(|| "run".into(), |name| name.to_string_lossy().into_owned());
    from.with_file_name(format!("{name}-to-{episodes}"))
}

/// Runs the main job: prepare it, train, report.
///
/// # Errors
/// Usage errors before any work; training and file errors after.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let Prepared { config, spec, run, start } = prepare(args)?;
    let mode = match (&args.listen, args.single_process) {
        (_, true) => "in this process".to_owned(),
        (None, false) => format!("with {} actor processes", config.actors),
        (Some(endpoint), false) => format!(
            "with {} actor processes and {} remote actor slots on {endpoint} (ticket: {})",
            config.actors,
            config.remote_actors,
            run.path().join(runtime::TICKET).display()
        ),
    };
    let verb = match (start, &args.extend) {
        (Start::Resume, Some(_)) => "extending",
        (Start::Resume, None) => "resuming",
        (Start::Fresh, _) => "training",
    };
    eprintln!(
        "{verb} {spec} with {} {mode} ({} episodes, seed {}), writing {}",
        config.learner.algorithm_name(),
        config.episodes,
        config.seed,
        run.path().display()
    );
    let mut progress = Progress::new(&config, !args.quiet);
    let summary = if args.single_process {
        let threads = args.validation_threads.map(|t| t as usize);
        runtime::train(&spec, &config, &run, start, threads, &mut progress)?
    } else {
        runtime::supervise(&config, &run, start, args.listen.as_deref(), &mut progress)?
    };
    if let Some(last) = &summary.last_validation {
        eprintln!("last validation (episode {}): mean reward {:.2}", last.episode, last.mean_reward);
    }
    eprintln!(
        "trained: {} episodes, {} env steps, {} updates in {:.1} s",
        summary.episodes, summary.env_steps, summary.updates, summary.wall_seconds
    );
    println!("{}", run.path().display());
    Ok(())
}
