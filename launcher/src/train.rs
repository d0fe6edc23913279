//! Single-process training: the actor and learner components in one thread, passing
//! `protocol` messages through in-process channels, in a fixed order, so a seed fixes
//! the whole run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use actor::{Evaluation, LinearSchedule, QFunction, TrainingActor, evaluate};
use anyhow::Context;
use crossbeam_channel::{Receiver, Sender, unbounded};
use envs::{Env, EnvSpec, MetricsReport, derive_seed};
use indicatif::{ProgressBar, ProgressStyle};
use learner::{Backend, Learner, QNetwork};
use protocol::{NetworkLayout, TransitionBatch, WeightSnapshot};
use serde::Serialize;

use crate::cli::RunArgs;
use crate::config::TrainConfig;
use crate::run_dir::RunDir;

/// Seed streams of the run's components, apart from the actors' (0, 1, ...).
const LEARNER_STREAM: u64 = 1 << 62;
const VALIDATION_STREAM: u64 = 1 << 61;

/// One line of `validation.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ValidationRow {
    /// Training episodes finished when the validation ran.
    pub episode: u64,
    /// Env steps the learner had received.
    pub env_steps: u64,
    /// Gradient steps made.
    pub updates: u64,
    /// Exploration rate at that point.
    pub epsilon: f64,
    /// Seconds since the start of training.
    pub wall_seconds: f64,
    /// Mean greedy return under the training reward.
    pub mean_reward: f64,
    /// Its standard error.
    pub mean_reward_stderr: Option<f64>,
    /// MountainCar: mean MCV1 score (minus the steps).
    pub mcv1_score: Option<f64>,
    /// MountainCar: share of episodes that reached the goal.
    pub success_rate: Option<f64>,
    /// Temperature: control score.
    pub control_score: Option<f64>,
    /// Temperature: preheating score.
    pub preheat_score: Option<f64>,
}

/// What a finished run reports.
#[derive(Debug)]
pub struct TrainOutcome {
    /// Every validation point, in order.
    pub validations: Vec<ValidationRow>,
    /// Env steps made.
    pub env_steps: u64,
    /// Gradient steps made.
    pub updates: u64,
}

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

/// Trains as `config` says, writing the log, checkpoints and final model into `run`.
///
/// # Errors
/// If training hits a numerical fault or a file cannot be written; the last checkpoint
/// stays in place.
pub fn train(
    spec: &EnvSpec,
    config: &TrainConfig,
    run: &RunDir,
    show_progress: bool,
) -> anyhow::Result<TrainOutcome> {
    let started = Instant::now();
    let layout = network_layout(spec, config);
    let mut learner = Learner::new(config.learner.clone(), &layout, derive_seed(config.seed, LEARNER_STREAM));
    let mut version = 0;
    let initial = learner.snapshot(version);

    // The in-process transport: one channel into the learner, one out to each actor.
    let (to_learner, from_actors): (Sender<TransitionBatch>, Receiver<TransitionBatch>) = unbounded();
    let weight_channels: Vec<(Sender<WeightSnapshot>, Receiver<WeightSnapshot>)> =
        (0..config.actors).map(|_| unbounded()).collect();
    let mut actors = (0..config.actors)
        .map(|id| TrainingActor::new(spec, id, config.envs_per_actor, config.seed, &initial))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)?;

    let schedule =
        LinearSchedule { start: config.eps_start, end: config.eps_min, steps: config.eps_decay_steps };
    let progress = progress_bar(config.episodes, show_progress);
    let mut log = run.validation_log()?;
    let mut validations = Vec::new();
    let mut episodes = 0u64;
    let mut owed_updates = 0.0f64;
    let mut next_validation = config.validation_interval;
    let mut last_validation = "–".to_owned();
    let (mut last_report, mut steps_at_report, mut updates_at_report) = (Instant::now(), 0u64, 0u64);

    while episodes < config.episodes {
        let epsilon = schedule.value(learner.env_steps());
        for (actor, (_, weights)) in actors.iter_mut().zip(&weight_channels) {
            if let Some(latest) = weights.try_iter().last() {
                actor.load(&latest).map_err(anyhow::Error::msg)?;
            }
            to_learner.send(actor.step(epsilon).clone()).context("the learner's channel closed")?;
        }
        for batch in from_actors.try_iter() {
            learner.observe(&batch);
            episodes += batch.finished_episodes.len() as u64;
            owed_updates += config.replay_ratio * batch.len() as f64;
        }
        if !learner.ready() {
            owed_updates = 0.0;
        }
        while owed_updates >= 1.0 {
            learner.set_progress(episodes as f64 / config.episodes as f64);
            learner.update()?;
            owed_updates -= 1.0;
            if learner.updates().is_multiple_of(config.sync_every) {
                version += 1;
                let snapshot = learner.snapshot(version);
                for (sender, _) in &weight_channels {
                    sender.send(snapshot.clone()).context("an actor's channel closed")?;
                }
            }
        }
        if config.validation_episodes > 0 && episodes >= next_validation {
            next_validation += config.validation_interval;
            let row = validate(spec, config, &learner, epsilon, episodes, started);
            last_validation = format!("{:.1}", row.mean_reward);
            log.serialize(&row)?;
            log.flush()?;
            validations.push(row);
            run.write_model("checkpoint.bin", learner.online())?;
        }
        progress.set_position(episodes.min(config.episodes));
        if last_report.elapsed().as_secs_f64() >= 0.5 {
            let seconds = last_report.elapsed().as_secs_f64();
            progress.set_message(format!(
                "{:.0} steps/s, {:.0} updates/s, ε {epsilon:.3}, last validation {last_validation}",
                (learner.env_steps() - steps_at_report) as f64 / seconds,
                (learner.updates() - updates_at_report) as f64 / seconds,
            ));
            (last_report, steps_at_report, updates_at_report) =
                (Instant::now(), learner.env_steps(), learner.updates());
        }
    }
    progress.finish();
    run.write_model("model.bin", learner.online())?;
    Ok(TrainOutcome { validations, env_steps: learner.env_steps(), updates: learner.updates() })
}

fn progress_bar(episodes: u64, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(episodes);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] episode {pos}/{len} {msg}")
            .expect("the template is valid")
            .progress_chars("=> "),
    );
    bar
}

/// Greedy episodes with the current weights, no updates; the same episodes every time.
fn validate(
    spec: &EnvSpec,
    config: &TrainConfig,
    learner: &Learner,
    epsilon: f64,
    episode: u64,
    started: Instant,
) -> ValidationRow {
    let snapshot = learner.snapshot(0);
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let seed = derive_seed(config.seed, VALIDATION_STREAM);
    let result = evaluate(
        spec,
        || QFunction::new(&snapshot).expect("the learner's own snapshot fits its layout"),
        config.validation_episodes,
        seed,
        threads,
    );
    row(&result, episode, learner, epsilon, started.elapsed().as_secs_f64())
}

fn row(
    result: &Evaluation,
    episode: u64,
    learner: &Learner,
    epsilon: f64,
    wall_seconds: f64,
) -> ValidationRow {
    let mut row = ValidationRow {
        episode,
        env_steps: learner.env_steps(),
        updates: learner.updates(),
        epsilon,
        wall_seconds,
        mean_reward: result.training_reward.mean().unwrap_or(f64::NAN),
        mean_reward_stderr: result.training_reward.std_error(),
        mcv1_score: None,
        success_rate: None,
        control_score: None,
        preheat_score: None,
    };
    match result.metrics.report() {
        MetricsReport::MountainCar(r) => (row.mcv1_score, row.success_rate) = (r.mean_reward, r.success_rate),
        MetricsReport::TempReg(r) => {
            (row.control_score, row.preheat_score) = (r.control_score, r.preheat_score)
        }
    }
    row
}

/// The Q-function of a saved model, for evaluation.
///
/// # Errors
/// If the file is missing or does not hold a network of `layout`.
pub fn load_model(path: &Path, layout: &NetworkLayout) -> anyhow::Result<QFunction> {
    let bytes = std::fs::read(path).with_context(|| format!("reading the model {}", path.display()))?;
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
    let (config, spec) = TrainConfig::from_args(args)?;
    if !args.single_process {
        eprintln!(
            "note: the distributed mode over shared memory is not built yet; running the same \
             actors and learner in this process (as --single-process)"
        );
    }
    let path = args.run_dir.clone().unwrap_or_else(|| default_run_dir(&config));
    let run = RunDir::create(&path, &config)?;
    eprintln!(
        "training {spec} with {} ({} episodes, seed {}), writing {}",
        config.learner.algorithm.name(),
        config.episodes,
        config.seed,
        run.path().display()
    );
    let outcome = train(&spec, &config, &run, !args.quiet)?;
    if let Some(last) = outcome.validations.last() {
        eprintln!(
            "last validation (episode {}): mean reward {:.2}; {} env steps, {} updates",
            last.episode, last.mean_reward, outcome.env_steps, outcome.updates
        );
    }
    println!("{}", run.path().display());
    Ok(())
}
