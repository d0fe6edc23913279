//! The imitation job: a network of a run's config taught a fixed policy's actions by
//! supervised learning, in rounds of fresh episodes (DAgger's after the first: the
//! network acts, the teacher labels), saved as a run directory that `eval --model`
//! reads like a trained one.

use std::path::Path;

use actor::{Demonstrations, FixedPolicy, QFunction, demonstrate};
use envs::{MetricsReport, derive_seed};
use learner::{Fit, Imitation};
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::{RunDir, UsageError};

/// What to imitate and for how long.
#[derive(Clone, Debug)]
pub struct ImitationOrders {
    /// The network, its optimiser, batch size, env, scenario and seed.
    pub config: TrainConfig,
    /// The policy imitated.
    pub teacher: FixedPolicy,
    /// The discount the teacher plans with, where it plans, and the first actor with it
    /// (SPEC's is [`crate::GAMMA`]; `eval --gamma` checks one for the planner).
    pub teacher_gamma: f64,
    /// The policy that acts in the first round's episodes, the teacher labelling them;
    /// `None`: the teacher itself (behaviour cloning's data).
    pub first_actor: Option<FixedPolicy>,
    /// Fitted to its actions or to its values of them.
    pub fit: Fit,
    /// Episodes of demonstrations each round adds.
    pub episodes: u64,
    /// Rounds: the first acted by the first actor, each later one by the network so far.
    pub rounds: u32,
    /// Passes over the demonstrations held after each round's episodes.
    pub epochs: u32,
    /// Demonstrations held: the latest this many, as a replay memory of that size holds
    /// the latest transitions; `None` holds them all (DAgger's aggregate).
    pub window: Option<usize>,
    /// Threads the episodes run on.
    pub threads: usize,
}

/// A line of `imitation.csv`: one epoch, with the round's episodes beside it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImitationRow {
    /// From 1.
    pub round: u32,
    /// Who acted in the round's episodes: the first actor's name, or `network`.
    pub acted_by: String,
    /// The mean return of the round's episodes under the env's own reward.
    pub acted_return: Option<f64>,
    /// Their control score (temperature only).
    pub acted_control: Option<f64>,
    /// Demonstrations held after the round's episodes (at most the window).
    pub demonstrations: usize,
    /// From 1 within the round.
    pub epoch: u32,
    /// See [`learner::EpochStats::loss`].
    pub loss: f64,
    /// See [`learner::EpochStats::agreement`].
    pub agreement: f64,
    /// The discount the teacher plans with; `None` for a teacher that follows a rule.
    pub teacher_gamma: Option<f64>,
}

impl RunDir {
    /// Name of the imitation job's log.
    pub const IMITATION: &'static str = "imitation.csv";
}

/// Runs the imitation into the new run directory `dir`, telling `on_epoch` each row as
/// it is written; `model.bin` is written after every round, so a failure keeps the
/// rounds before it.
///
/// # Errors
/// A usage error for a teacher that cannot act on the config's env, a bad config or an
/// unusable directory; an error if a write fails or the fit diverges.
pub fn imitate(
    dir: &Path,
    orders: &ImitationOrders,
    on_epoch: &mut dyn FnMut(&ImitationRow),
) -> anyhow::Result<()> {
    let config = &orders.config;
    let spec = config.validate_to_start()?;
    let teacher =
        orders.teacher.on(&spec, orders.teacher_gamma).map_err(|e| UsageError(format!("--teacher: {e}")))?;
    let first_actor = orders
        .first_actor
        .map(|policy| policy.on(&spec, orders.teacher_gamma))
        .transpose()
        .map_err(|e| UsageError(format!("--first-acted-by: {e}")))?;
    let first_acted_by = orders.first_actor.unwrap_or(orders.teacher).name();
    if orders.fit.needs_values() && !orders.teacher.values_its_actions() {
        let (fit, teacher) = (orders.fit.name(), orders.teacher.name());
        return Err(
            UsageError(format!("--fit {fit}: {teacher} follows a rule and has no action values")).into()
        );
    }
    for (flag, value) in [
        ("--episodes", orders.episodes),
        ("--rounds", orders.rounds.into()),
        ("--epochs", orders.epochs.into()),
    ] {
        if value == 0 {
            return Err(UsageError(format!("{flag} must be at least 1")).into());
        }
    }
    if orders.window == Some(0) {
        return Err(UsageError("--window must be at least 1".to_owned()).into());
    }
    let run = RunDir::create(dir, config)?;
    let mut log = run.new_log(RunDir::IMITATION)?;
    let layout = config.network_layout(&spec);
    let mut imitation = Imitation::new(&config.learner, &layout, orders.fit, config.seed);
    let mut demonstrations = Demonstrations::default();
    for round in 1..=orders.rounds {
        let seed = derive_seed(config.seed, u64::from(round));
        let make_teacher = || teacher.clone();
        let (acted, taught) = match (round, &first_actor) {
            (1, None) => {
                let no_pupil: Option<&(dyn Fn() -> QFunction + Sync)> = None;
                demonstrate(&spec, make_teacher, no_pupil, orders.episodes, seed, orders.threads)
            }
            (1, Some(first)) => demonstrate(
                &spec,
                make_teacher,
                Some(&|| first.clone()),
                orders.episodes,
                seed,
                orders.threads,
            ),
            _ => {
                let pupil = QFunction::new(&imitation.snapshot()).map_err(anyhow::Error::msg)?;
                demonstrate(
                    &spec,
                    make_teacher,
                    Some(&|| pupil.clone()),
                    orders.episodes,
                    seed,
                    orders.threads,
                )
            }
        };
        demonstrations.extend(taught);
        if let Some(window) = orders.window {
            demonstrations.keep_latest(window);
        }
        let control = match acted.metrics.report() {
            MetricsReport::TempReg(report) => report.control_score,
            MetricsReport::MountainCar(_) => None,
        };
        // A planner records its values whatever the fit; an action fit is given none.
        let values: &[f32] = if orders.fit.needs_values() { &demonstrations.values } else { &[] };
        for epoch in 1..=orders.epochs {
            let stats = imitation.epoch(&demonstrations.observations, &demonstrations.actions, values)?;
            let row = ImitationRow {
                round,
                acted_by: if round == 1 { first_acted_by.to_owned() } else { "network".to_owned() },
                acted_return: acted.training_reward.mean(),
                acted_control: control,
                demonstrations: demonstrations.len(),
                epoch,
                loss: stats.loss,
                agreement: stats.agreement,
                teacher_gamma: orders.teacher.values_its_actions().then_some(orders.teacher_gamma),
            };
            log.serialize(&row)?;
            log.flush()?;
            on_epoch(&row);
        }
        run.write_model(RunDir::MODEL, &imitation.model())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{GAMMA, Preset};
    use envs::EnvId;

    fn orders(teacher: FixedPolicy, fit: Fit, rounds: u32) -> ImitationOrders {
        let config = TrainConfig::preset(Preset::TempregFinal, EnvId::TempRegV41);
        let (first_actor, window) = (None, None);
        ImitationOrders {
            config,
            teacher,
            teacher_gamma: GAMMA,
            first_actor,
            fit,
            episodes: 1,
            rounds,
            epochs: 1,
            window,
            threads: 1,
        }
    }

    /// The planner's actions are fitted though it records its values too: the default
    /// `launcher imitate`.
    #[test]
    fn the_planners_actions_are_imitated() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let mut rows = Vec::new();
        imitate(&run, &orders(FixedPolicy::Planner, Fit::Actions, 2), &mut |row| rows.push(row.clone()))
            .unwrap();
        let acted: Vec<(u32, &str, Option<f64>)> =
            rows.iter().map(|r| (r.round, r.acted_by.as_str(), r.teacher_gamma)).collect();
        assert_eq!(acted, [(1, "planner", Some(GAMMA)), (2, "network", Some(GAMMA))]);
        assert!(run.join(RunDir::MODEL).is_file());
    }

    /// A teacher that cannot act on the env, a value fit of a teacher without values and
    /// a zero count are refused as usage errors before the directory exists.
    #[test]
    fn bad_orders_are_refused_before_the_directory_is_made() {
        let dir = tempfile::tempdir().unwrap();
        for (orders, expected) in [
            (
                orders(FixedPolicy::EnergyPump, Fit::Actions, 1),
                "--teacher: policy energy-pump is a MountainCar policy",
            ),
            (orders(FixedPolicy::Thermostat, Fit::Values, 1), "--fit values: thermostat follows a rule"),
            (orders(FixedPolicy::Random, Fit::Advantages, 1), "--fit advantages: random follows a rule"),
            (orders(FixedPolicy::Thermostat, Fit::OneValue, 1), "--fit one-value: thermostat follows a rule"),
            (orders(FixedPolicy::Planner, Fit::Values, 0), "--rounds must be at least 1"),
            (
                ImitationOrders { window: Some(0), ..orders(FixedPolicy::Planner, Fit::Values, 1) },
                "--window must be at least 1",
            ),
            (
                ImitationOrders {
                    first_actor: Some(FixedPolicy::EnergyPump),
                    ..orders(FixedPolicy::Planner, Fit::Values, 1)
                },
                "--first-acted-by: policy energy-pump is a MountainCar policy",
            ),
        ] {
            let run = dir.path().join("run");
            let err = imitate(&run, &orders, &mut |_| panic!("no epoch runs")).unwrap_err();
            assert!(err.downcast_ref::<UsageError>().is_some(), "{err:#}");
            assert!(err.to_string().contains(expected), "{err:#}");
            assert!(!run.exists());
        }
    }
}
