//! The single-process driver: the actor and learner components take turns in a fixed
//! order over in-process links, so a seed fixes the whole run.

use std::time::{Duration, Instant};

use anyhow::bail;
use envs::EnvSpec;
use protocol::Message;
use transport::local::LocalHub;
use transport::{Link, Role};

use crate::actor_loop::ActorLoop;
use crate::config::TrainConfig;
use crate::learner_loop::{LearnerLoop, RunSummary, Start, ValidationMode};
use crate::observer::Observer;
use crate::run_dir::RunDir;
use crate::signals;

/// How often the single-process loop looks for SIGINT and SIGTERM.
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(50);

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
    observer: &mut dyn Observer,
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
    signals::termination_requested();
    let mut last_check = Instant::now();
    while !learner.done() {
        if last_check.elapsed() >= SIGNAL_CHECK_INTERVAL {
            last_check = Instant::now();
            if signals::termination_requested() {
                let hint = learner.checkpoint()?;
                observer.finish();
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
                observer.status(&status);
            }
        }
    }
    let summary = learner.finish(&mut learner_link)?;
    observer.finish();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Preset;
    use crate::run_dir::load_model;

    struct Unwatched;

    impl Observer for Unwatched {
        fn status(&mut self, _: &protocol::LearnerStatus) {}
        fn note(&mut self, _: &str) {}
        fn finish(&mut self) {}
    }

    /// A small V4.1 run of 16 episodes validated every 2, which keeps every validated
    /// network if `keep_validated` and averages the last `average_last`; its directory
    /// (alive while the first is) and rows.
    fn trained(
        keep_validated: bool,
        average_last: u64,
    ) -> (tempfile::TempDir, RunDir, TrainConfig, EnvSpec, Vec<crate::ValidationRow>) {
        let mut config = TrainConfig::preset(Preset::TempregBase, envs::EnvId::TempRegV41);
        (config.episodes, config.validation_interval, config.validation_episodes) = (16, 2, 3);
        (config.learner.hidden, config.learner.batch_size, config.learner.memory_size) = (vec![8], 16, 2000);
        (config.seed, config.keep_validated, config.average_last) = (2, keep_validated, average_last);
        let spec = config.validate().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::create(&dir.path().join("run"), &config).unwrap();
        train(&spec, &config, &run, Start::Fresh, Some(1), &mut Unwatched).unwrap();
        let mut log = csv::Reader::from_path(run.path().join(RunDir::VALIDATION)).unwrap();
        let rows: Vec<crate::ValidationRow> = log.deserialize().collect::<Result<_, _>>().unwrap();
        (dir, run, config, spec, rows)
    }

    /// The return the model file `name` of `run` earns under the validation's own seed
    /// and episodes.
    fn replayed(run: &RunDir, name: &str, config: &TrainConfig, spec: &EnvSpec) -> Option<f64> {
        let q = load_model(&run.path().join(name), &config.network_layout(spec)).unwrap();
        let seed = envs::derive_seed(config.seed, crate::learner_loop::VALIDATION_STREAM);
        actor::evaluate(spec, || q.clone(), config.validation_episodes, seed, 1).training_reward.mean()
    }

    /// `best.bin` is the network of the best validation, bit for bit what was validated:
    /// played under the validation's own seed and episodes it earns that row's return,
    /// though later validations were worse. No other validated network is kept.
    #[test]
    fn best_bin_holds_the_network_of_the_best_validation() {
        let (_dir, run, config, spec, rows) = trained(false, 0);
        let best = rows.iter().map(|r| r.mean_reward).fold(f64::NEG_INFINITY, f64::max);
        assert!(rows.last().unwrap().mean_reward < best, "the last validation must be worse here: {rows:?}");
        assert_eq!(replayed(&run, RunDir::BEST, &config, &spec), Some(best));
        assert_ne!(
            replayed(&run, RunDir::MODEL, &config, &spec),
            Some(best),
            "model.bin is the final network"
        );
        assert!(rows.iter().all(|row| !run.path().join(RunDir::validated(row.episode)).exists()));
        assert!(!run.path().join(RunDir::AVERAGED).exists());
    }

    /// With `keep_validated`, each validation's network is kept as `validated-EPISODE.bin`,
    /// bit for bit the one its row validated, and the run trains as without it.
    #[test]
    fn kept_validated_networks_are_those_their_rows_validated() {
        let (_dir, run, config, spec, rows) = trained(true, 0);
        let (_unkept, _, _, _, without) = trained(false, 0);
        let returns = |rows: &[crate::ValidationRow]| rows.iter().map(|r| r.mean_reward).collect::<Vec<_>>();
        assert_eq!(returns(&rows), returns(&without), "keeping networks changes no validation");
        assert_eq!(rows.len(), 8);
        for row in &rows {
            assert_eq!(
                replayed(&run, &RunDir::validated(row.episode), &config, &spec),
                Some(row.mean_reward)
            );
        }
    }

    /// With `average_last`, `averaged.bin` is one network whose every parameter is the
    /// mean of the last validated networks', as their kept files hold them.
    #[test]
    fn averaged_bin_is_the_mean_of_the_last_validated_networks() {
        let (_dir, run, config, spec, rows) = trained(true, 3);
        let layout = config.network_layout(&spec);
        let load = |name: &str| crate::load_snapshot(&run.path().join(name), &layout).unwrap();
        let last: Vec<_> =
            rows[rows.len() - 3..].iter().map(|row| load(&RunDir::validated(row.episode))).collect();
        let averaged = load(RunDir::AVERAGED);
        assert_eq!(averaged.parameters, crate::mean_weights(&last).unwrap().parameters);
        assert_ne!(averaged.parameters, load(RunDir::MODEL).parameters, "an average, not the last network");
    }
}
