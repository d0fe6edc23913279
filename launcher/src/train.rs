//! The main job: resolve the config, create the run directory, and train, either in
//! one thread (`--single-process`: the actor and learner components take turns in a
//! fixed order over in-process links, so a seed fixes the whole run) or as processes
//! under the [`supervisor`].

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use actor::QFunction;
use anyhow::{Context, bail};
use envs::{Env, EnvSpec};
use learner::{Backend, QNetwork};
use protocol::{Message, NetworkLayout, WeightSnapshot};
use transport::local::LocalHub;
use transport::{Link, Role};

use crate::UsageError;
use crate::actor_loop::ActorLoop;
use crate::cli::RunArgs;
use crate::config::TrainConfig;
use crate::learner_loop::{LearnerLoop, RunSummary, Start, ValidationMode};
use crate::progress::Progress;
use crate::run_dir::{RunDir, read_sealed};
use crate::supervisor;

/// How often the single-process loop looks for SIGINT and SIGTERM.
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// The network shape for `spec`: the config's hidden layers and the env's fixed input
/// scaling, mapping each standard range onto [-1, 1].
pub fn network_layout(spec: &EnvSpec, config: &TrainConfig) -> NetworkLayout {
    NetworkLayout::scaled(
        &spec.id.family().observation_ranges(),
        config.learner.hidden.clone(),
        spec.build(0).action_count(),
        config.learner.algorithm.dueling(),
    )
}

/// Trains as `config` says in this thread (a new run, or on from `run`'s checkpoint),
/// writing the log, checkpoints and final model into `run`.
///
/// # Errors
/// If training hits a numerical fault or a file cannot be written; the last checkpoint
/// stays in place.
pub fn train(
    spec: &EnvSpec,
    config: &TrainConfig,
    run: &RunDir,
    start: Start,
    validation_threads: Option<usize>,
    show_progress: bool,
) -> anyhow::Result<RunSummary> {
    let hub = LocalHub::new(config.actors);
    let (mut learner_link, mut watch) = (hub.link(Role::Learner), hub.link(Role::Supervisor));
    let mut learner = LearnerLoop::new(spec, config, run, ValidationMode::Inline, start)?;
    if let Some(threads) = validation_threads {
        learner = learner.with_validation_threads(threads);
    }
    let initial = learner.snapshot();
    let mut actors = (0..config.actors)
        .map(|slot| Ok((ActorLoop::new(spec, config, slot, 0, &initial)?, hub.link(Role::Actor(slot)))))
        .collect::<anyhow::Result<Vec<_>>>()?;
    learner.announce(&mut learner_link)?;
    let mut progress = Progress::new(config, show_progress);
    transport::shm::termination_requested();
    let mut last_check = Instant::now();
    while !learner.done() {
        if last_check.elapsed() >= SIGNAL_CHECK_INTERVAL {
            last_check = Instant::now();
            if transport::shm::termination_requested() {
                let hint = learner.checkpoint()?;
                progress.finish();
                bail!("interrupted at episode {}; {hint}", learner.episodes());
            }
        }
        for (actor, link) in &mut actors {
            actor.drain(link)?;
            if actor.may_step() {
                actor.step();
            }
            actor.flush(link)?;
            actor.report(link)?;
        }
        learner.pump(&mut learner_link).map_err(|e| learner.stopped(&e))?;
        while let Some(message) = watch.receive()? {
            if let Message::Status(status) = message {
                progress.update(&status);
            }
        }
    }
    let summary = learner.finish(&mut learner_link)?;
    progress.finish();
    Ok(summary)
}

/// The Q-function of a saved model, for evaluation.
///
/// # Errors
/// If the file is missing or does not hold a network of `layout`.
pub fn load_model(path: &Path, layout: &NetworkLayout) -> anyhow::Result<QFunction> {
    let bytes = read_sealed(path)?;
    let network = QNetwork::from_bytes(layout, bytes, &Backend::Flex.device())
        .with_context(|| format!("{} is not a model of this run's network", path.display()))?;
    let snapshot = WeightSnapshot {
        version: 0,
        learner_updates: 0,
        env_steps: 0,
        layout: layout.clone(),
        parameters: network.parameters(),
    };
    QFunction::new(&snapshot).map_err(anyhow::Error::msg)
}

/// Where a run's files go by default: `runs/ENV-TIMESTAMP`.
pub fn default_run_dir(config: &TrainConfig) -> PathBuf {
    let stamp = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string().replace(':', "");
    PathBuf::from("runs").join(format!("{}-{stamp}", config.env))
}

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
            let (config, spec) = TrainConfig::from_args(args)?;
            let path = args.run_dir.clone().unwrap_or_else(|| default_run_dir(&config));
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
        config.learner.algorithm.name(),
        config.episodes,
        config.seed,
        run.path().display()
    );
    let summary = if args.single_process {
        train(&spec, &config, &run, start, args.validation_threads.map(|t| t as usize), !args.quiet)?
    } else {
        supervisor::supervise(&config, &run, start, !args.quiet)?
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
