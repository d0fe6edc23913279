//! The main job: resolve the config from the flags, create (or reopen) the run
//! directory, and train in one thread or under the supervisor of processes.

use runtime::{RunDir, Start, TrainConfig, UsageError};

use crate::cli::RunArgs;
use crate::progress::Progress;

/// Runs the main job: resolve the config, create the run directory, train, report.
///
/// # Errors
/// Usage errors before any work; training and file errors after.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let (config, spec, run, start) = match &args.resume {
        Some(path) => {
            let run = RunDir::open(path);
            let usage = |e: String| UsageError(format!("--resume {}: {e}", path.display()));
            let mut config = run.resumable().map_err(|e| usage(format!("{e:#}")))?;
            let spec = config.validate().map_err(|e| usage(e.to_string()))?;
            if let Some(episodes) = args.episodes {
                config.episodes = episodes;
                run.write_config(&config)?;
            }
            (config, spec, run, Start::Resume)
        }
        None => {
            let (config, spec) = TrainConfig::resolve(args.config.as_deref(), args.overlay()?)?;
            let path = args.run_dir.clone().unwrap_or_else(|| runtime::default_run_dir(&config));
            let run = RunDir::create(&path, &config)?;
            (config, spec, run, Start::Fresh)
        }
    };
    let mode = if args.single_process {
        "in this process".to_owned()
    } else {
        format!("with {} actor processes", config.actors)
    };
    let verb = if start == Start::Resume { "resuming" } else { "training" };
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
        runtime::supervise(&config, &run, start, &mut progress)?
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
