//! How much of a temperature agent's component use, energy and scores its reward pins down: on
//! the states the agent's own greedy episodes visit, the planner (`eval --policy
//! planner`, the reward planned from the observation) values every action, and the
//! actions within ε of its best are the ones the reward leaves to choose between. A
//! component's use then ranges, over the policies that always take such an action, from
//! the share of steps where every one of them has it on (`low`) to the share where one
//! of them has (`high`); energy per step, the control score and the preheating scores
//! likewise (docs/results/README.md, "What the reward leaves free").
//!
//!     cargo run --release -p runtime --example reward_freedom EPISODES EPSILONS ACTOR...
//!
//! EPSILONS is a comma-separated list (`0.05,0.5`); each ACTOR a trained network, M, under
//! the rules it was trained with (a run directory, for its `model.bin`, or a model file
//! in one, `RUN/best.bin`), `ensemble:M+M...` for networks of one env and its rules
//! acting as one (the greedy action of their mean Q-values; an M holding `+` cannot be
//! named there), `mean-weights:M+M...` for one network whose parameters are the mean of
//! theirs (snapshots of one run), or `planner:ENV` for the planner's
//! own episodes on ENV (`planner:ENV:START` started inside as the `inside_start` START
//! says, SPEC's uniform draw otherwise). For every scenario, EPISODES episodes (seed 0)
//! give one CSV line per ε and quantity: heater, cooler and window (share of steps on), energy (per step,
//! SPEC's 0.5 per heater and per cooler), `control` (share of steps that end within 0.5
//! of the target), `preheat` and `preheat_1deg` (share of the steps at countdown 1 that
//! end within 0.5 and 1.0 of the new target), `off_the_plan`, the share of steps whose
//! action the planner values more than ε below its best (`actor` only), and
//! `regret_countdown_…`, the mean of how far below its best the planner values the
//! action taken, over the steps at those countdowns, and `bonus_forfeited_at_countdown_1`,
//! the share of the steps at countdown 1 whose action the plan values more than 10 (half
//! V4.1's +20) below its best (these two the same at every ε).

use std::ops::RangeInclusive;
use std::path::PathBuf;

use actor::{Demonstrations, Planner, QFunction, demonstrate};
use envs::tempreg::{
    ACTIONS, Components, OBS_COUNTDOWN, OBS_INSIDE, OBS_NEXT_TARGET, OBS_OUTSIDE, OBS_TARGET,
    OBSERVATION_LEN, TARGET_BAND, next_inside,
};
use envs::{EnvId, EnvSpec, InsideStart, Reading};
use runtime::{GAMMA, RunDir, TrainConfig, load_snapshot, mean_weights};

/// What is counted of an action, on the steps it is counted on.
struct Quantity {
    name: &'static str,
    /// Whether a step is counted.
    counted: fn(&Step) -> bool,
    /// The measure of an action on a counted step.
    of: fn(&Step, usize) -> f64,
}

/// 1 where the action has `bit` on (`envs::tempreg`'s components: heater 4, cooler 2,
/// window 1).
fn on(action: usize, bit: usize) -> f64 {
    f64::from(u8::from(action & bit != 0))
}

/// 1 where a temperature is within `band` of where it is measured from.
fn within(distance: f64, band: f64) -> f64 {
    f64::from(u8::from(distance <= band))
}

/// The heater's, cooler's and window's use, SPEC's energy (0.5 per heater and per
/// cooler), then the test's temperature scores as one step decides them
/// (`envs::tempreg`'s episode counts): the control score's step within 0.5 of the target,
/// and on the step at countdown 1, whose end is the switch, the preheating scores'
/// landing within 0.5 and 1.0 of the new target.
const QUANTITIES: [Quantity; 7] = [
    Quantity { name: "heater", counted: |_| true, of: |_, action| on(action, 4) },
    Quantity { name: "cooler", counted: |_| true, of: |_, action| on(action, 2) },
    Quantity { name: "window", counted: |_| true, of: |_, action| on(action, 1) },
    Quantity { name: "energy", counted: |_| true, of: |_, action| 0.5 * (on(action, 4) + on(action, 2)) },
    Quantity {
        name: "control",
        counted: |_| true,
        of: |step, action| within(step.from_target[action], TARGET_BAND),
    },
    Quantity {
        name: "preheat",
        counted: |step| step.countdown == 1,
        of: |step, action| within(step.from_next_target[action], TARGET_BAND),
    },
    Quantity {
        name: "preheat_1deg",
        counted: |step| step.countdown == 1,
        of: |step, action| within(step.from_next_target[action], 2.0 * TARGET_BAND),
    },
];

/// Who acts: trained networks (one, or several as one), or the planner itself.
enum Acting {
    Model { together: Together, members: Vec<(PathBuf, TrainConfig)> },
    Planner(EnvId, InsideStart),
}

/// Trained networks acting as one: the greedy action of their mean Q-values (the first
/// of equals, as a single network's), so that where the seeds' errors differ they
/// average out and where they share one it stays. One member acts as that network.
#[derive(Clone)]
struct Ensemble(Vec<QFunction>);

impl Ensemble {
    /// The greedy action of each observation laid end to end in `observations`.
    fn greedy_rows(&mut self, observations: &[f32]) -> Vec<usize> {
        let mut sum: Vec<f32> = Vec::new();
        for member in &mut self.0 {
            let q = member.q_values_batch(observations);
            if sum.is_empty() {
                sum.extend_from_slice(q);
            } else {
                sum.iter_mut().zip(q).for_each(|(total, value)| *total += value);
            }
        }
        #[expect(clippy::cast_precision_loss, reason = "a handful of members")]
        let members = self.0.len() as f32;
        sum.chunks_exact(ACTIONS)
            .map(|q| kernels::argmax(&q.iter().map(|v| v / members).collect::<Vec<_>>()))
            .collect()
    }
}

impl actor::Policy for Ensemble {
    fn act(&mut self, observation: &[f32]) -> usize {
        self.greedy_rows(observation)[0]
    }
}

/// How the members of an ACTOR that names trained networks act together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Together {
    /// On the mean of their Q-values (`ensemble:`, or one network alone).
    MeanQ,
    /// As one network whose every parameter is the mean of theirs (`mean-weights:`):
    /// meaningful for snapshots of one run, which train from the same start.
    MeanWeights,
}

/// The members of an ACTOR that names trained networks (`ensemble:M+M...`,
/// `mean-weights:M+M...`, or one M), each the path of its model with its run's config;
/// they must play the same env under the same rules. An M is a run directory (its
/// `model.bin`) or a model file in one (`RUN/best.bin`).
fn members(name: &str) -> anyhow::Result<(Together, Vec<(PathBuf, TrainConfig)>)> {
    let (together, models) = if let Some(models) = name.strip_prefix("ensemble:") {
        (Together::MeanQ, models.split('+').collect())
    } else if let Some(models) = name.strip_prefix("mean-weights:") {
        (Together::MeanWeights, models.split('+').collect())
    } else {
        (Together::MeanQ, vec![name])
    };
    let members = models
        .into_iter()
        .map(|model| {
            let model = PathBuf::from(model);
            let (dir, model) = if model.is_file() {
                let dir = model.parent().map_or_else(|| PathBuf::from("."), PathBuf::from);
                (dir, model)
            } else {
                let file = model.join(RunDir::MODEL);
                (model, file)
            };
            let config = RunDir::open(&dir).config()?;
            Ok((model, config))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (_, first) = &members[0];
    for (model, config) in &members[1..] {
        anyhow::ensure!(
            (config.env, config.reading()) == (first.env, first.reading()),
            "{name}: {} does not play {} under the rules of {}",
            model.display(),
            first.env.name(),
            members[0].0.display()
        );
    }
    Ok((together, members))
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: reward_freedom EPISODES EPSILONS ACTOR...";
    let episodes: u64 = args.next().expect(usage).parse().expect("EPISODES: a whole number");
    let epsilons: Vec<f64> = args
        .next()
        .expect(usage)
        .split(',')
        .map(|e| e.parse().expect("EPSILONS: numbers separated by commas"))
        .collect();
    let actors: Vec<String> = args.collect();
    assert!(!actors.is_empty(), "{usage}");
    println!("actor,env,scenario,episodes,epsilon,quantity,agent,planner,low,high");
    for name in &actors {
        let acting = match name.strip_prefix("planner:") {
            Some(planner) => {
                let (env, start) = planner.split_once(':').unwrap_or((planner, InsideStart::Uniform.name()));
                let start = InsideStart::ALL
                    .into_iter()
                    .find(|s| s.name() == start)
                    .ok_or_else(|| anyhow::anyhow!("{name}: START is not an inside_start"))?;
                Acting::Planner(env.parse().map_err(anyhow::Error::msg)?, start)
            }
            None => {
                let (together, members) = members(name)?;
                Acting::Model { together, members }
            }
        };
        let id = match &acting {
            Acting::Model { members, .. } => members[0].1.env,
            Acting::Planner(env, _) => *env,
        };
        for scenario in id.scenario_names() {
            let (spec, steps) = match &acting {
                Acting::Model { together, members } => {
                    let spec = members[0].1.env_spec_on(id, scenario)?;
                    let snapshots = members
                        .iter()
                        .map(|(model, config)| load_snapshot(model, &config.network_layout(&spec)))
                        .collect::<Result<Vec<_>, _>>()?;
                    let networks = match together {
                        Together::MeanQ => snapshots
                            .iter()
                            .map(|snapshot| QFunction::new(snapshot).map_err(anyhow::Error::msg))
                            .collect::<Result<Vec<_>, _>>()?,
                        Together::MeanWeights => {
                            vec![QFunction::new(&mean_weights(&snapshots)?).map_err(anyhow::Error::msg)?]
                        }
                    };
                    let ensemble = Ensemble(networks);
                    let agent = || ensemble.clone();
                    let agent: &(dyn Fn() -> Ensemble + Sync) = &agent;
                    let planner = || Planner::for_spec(&spec, GAMMA).expect("a temperature env");
                    let (_, taught) = demonstrate(&spec, planner, Some(agent), episodes, 0, 2);
                    let chosen = ensemble.clone().greedy_rows(&taught.observations);
                    (spec, steps_of(&taught, &chosen))
                }
                Acting::Planner(_, inside_start) => {
                    let reading = Reading { inside_start: *inside_start, ..Reading::default() };
                    let spec = EnvSpec::new(id, scenario)?.with_reading(reading)?;
                    let planner = || Planner::for_spec(&spec, GAMMA).expect("a temperature env");
                    let no_pupil: Option<&(dyn Fn() -> Planner + Sync)> = None;
                    let (_, taught) = demonstrate(&spec, planner, no_pupil, episodes, 0, 2);
                    (spec, steps_of(&taught, &taught.actions))
                }
            };
            assert_eq!(steps.len() as u64, episodes * u64::from(spec.step_limit()), "whole episodes");
            for &epsilon in &epsilons {
                for line in freedom(&steps, epsilon) {
                    println!("{name},{},{scenario},{episodes},{epsilon},{line}", id.name());
                }
            }
        }
    }
    Ok(())
}

/// One step: the planner's value of every action, its choice (the cheapest of equals),
/// the action the actor took, the countdown it was taken at, and how far from the target
/// and from the next target each action leaves the inside temperature.
#[derive(Clone, Copy)]
struct Step {
    values: [f64; ACTIONS],
    planned: usize,
    taken: usize,
    countdown: u32,
    from_target: [f64; ACTIONS],
    from_next_target: [f64; ACTIONS],
}

/// The steps of `taught`, the planner's labels of the actor's episodes, with the actor's
/// actions `taken`.
fn steps_of(taught: &Demonstrations, taken: &[usize]) -> Vec<Step> {
    let observations = taught.observations.chunks_exact(OBSERVATION_LEN);
    taught
        .values
        .chunks_exact(ACTIONS)
        .zip(observations)
        .zip(taught.actions.iter().zip(taken))
        .map(|((v, observation), (&planned, &taken))| {
            // Observed unscaled: the network scales its inputs itself.
            let seen = |at: usize| f64::from(observation[at]);
            let after: [f64; ACTIONS] = std::array::from_fn(|a| {
                next_inside(seen(OBS_INSIDE), seen(OBS_OUTSIDE), Components::from_action(a))
            });
            Step {
                values: std::array::from_fn(|a| f64::from(v[a])),
                planned,
                taken,
                // The countdown is a whole number of steps.
                #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                countdown: observation[OBS_COUNTDOWN] as u32,
                from_target: after.map(|inside| (inside - seen(OBS_TARGET)).abs()),
                from_next_target: after.map(|inside| (inside - seen(OBS_NEXT_TARGET)).abs()),
            }
        })
        .collect()
}

/// Where in the switch interval an action's shortfall from the plan is counted: V4.1's
/// +20 falls due on the step at countdown 1, set up by the steps before it.
const REGRET_BY_COUNTDOWN: [(&str, RangeInclusive<u32>); 4] = [
    ("regret_countdown_1", 1..=1),
    ("regret_countdown_2_4", 2..=4),
    ("regret_countdown_5_8", 5..=8),
    ("regret_countdown_9_on", 9..=u32::MAX),
];

/// How far below its best the plan values the action taken.
fn regret(step: &Step) -> f64 {
    step.values.iter().copied().fold(f64::NEG_INFINITY, f64::max) - step.values[step.taken]
}

/// Half of V4.1's +20: a shortfall at countdown 1 beyond it forfeits the bonus.
const FORFEIT: f64 = 10.0;

/// The CSV tails (`quantity,agent,planner,low,high`) of `steps` at `epsilon`.
fn freedom(steps: &[Step], epsilon: f64) -> Vec<String> {
    let near = |step: &Step| -> Vec<usize> {
        let best = step.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (0..ACTIONS).filter(|&a| step.values[a] >= best - epsilon).collect()
    };
    let mut lines = Vec::new();
    for quantity in &QUANTITIES {
        let counted: Vec<&Step> = steps.iter().filter(|step| (quantity.counted)(step)).collect();
        if counted.is_empty() {
            continue;
        }
        let mut sum = [0.0; 4];
        for step in &counted {
            let of = |action| (quantity.of)(step, action);
            let (low, high) = near(step)
                .into_iter()
                .map(of)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            sum[0] += of(step.taken);
            sum[1] += of(step.planned);
            sum[2] += low;
            sum[3] += high;
        }
        let n = counted.len() as f64;
        lines.push(format!("{},{},{},{},{}", quantity.name, sum[0] / n, sum[1] / n, sum[2] / n, sum[3] / n));
    }
    let off_the_plan = steps.iter().filter(|step| !near(step).contains(&step.taken)).count();
    let n = steps.len() as f64;
    lines.push(format!("off_the_plan,{},,,", off_the_plan as f64 / n));
    for (name, countdowns) in REGRET_BY_COUNTDOWN {
        let regrets: Vec<f64> =
            steps.iter().filter(|step| countdowns.contains(&step.countdown)).map(regret).collect();
        if !regrets.is_empty() {
            lines.push(format!("{name},{},,,", regrets.iter().sum::<f64>() / regrets.len() as f64));
        }
    }
    // The step at countdown 1 is planned exactly (its outside is observed), so an action
    // valued half V4.1's +20 below the best there gave up a bonus the step could still earn.
    let last: Vec<&Step> = steps.iter().filter(|step| step.countdown == 1).collect();
    if !last.is_empty() {
        let forfeited = last.iter().filter(|step| regret(step) > FORFEIT).count();
        lines.push(format!("bonus_forfeited_at_countdown_1,{},,,", forfeited as f64 / last.len() as f64));
    }
    lines
}

#[cfg(test)]
mod tests {
    use protocol::WeightSnapshot;

    use super::*;

    /// A step at `countdown` whose every action leaves the inside temperature 2° from
    /// both targets, with the planner's `values`.
    fn step(values: [f64; ACTIONS], planned: usize, taken: usize, countdown: u32) -> Step {
        Step {
            values,
            planned,
            taken,
            countdown,
            from_target: [2.0; ACTIONS],
            from_next_target: [2.0; ACTIONS],
        }
    }

    /// The line of `quantity` in `lines`, if there is one.
    fn line<'a>(lines: &'a [String], quantity: &str) -> Option<&'a str> {
        lines.iter().map(String::as_str).find(|line| line.split(',').next() == Some(quantity))
    }

    /// A small temperature network with weights fixed by `seed`.
    fn network(seed: usize) -> QFunction {
        let layout = protocol::NetworkLayout::scaled(
            &envs::Family::TempReg.observation_ranges(),
            vec![4],
            ACTIONS,
            false,
        );
        let parameters = (0..layout.parameter_count())
            .map(|i| ((i * 7919 + seed * 104_729) % 1000) as f32 / 500.0 - 1.0)
            .collect();
        let snapshot = WeightSnapshot { version: 1, learner_updates: 0, env_steps: 0, layout, parameters };
        QFunction::new(&snapshot).unwrap()
    }

    /// One member acts as its network; two act on their mean Q-values, one step at a time
    /// as in a batch.
    #[test]
    fn an_ensemble_takes_the_greedy_action_of_its_mean_q_values() {
        let observations: Vec<f32> =
            (0..OBSERVATION_LEN * 50).map(|i| ((i * 37) % 61) as f32 - 20.0).collect();
        let (mut a, mut b) = (network(1), network(2));
        let mut alone = vec![0; 50];
        a.greedy_rows(&observations, &mut alone);
        assert_eq!(Ensemble(vec![a.clone()]).greedy_rows(&observations), alone);
        assert_eq!(Ensemble(vec![a.clone(), a.clone()]).greedy_rows(&observations), alone);
        let (qa, qb) = (a.q_values_batch(&observations).to_vec(), b.q_values_batch(&observations).to_vec());
        let mean: Vec<usize> = qa
            .chunks_exact(ACTIONS)
            .zip(qb.chunks_exact(ACTIONS))
            .map(|(x, y)| kernels::argmax(&x.iter().zip(y).map(|(x, y)| (x + y) / 2.0).collect::<Vec<_>>()))
            .collect();
        let mut pair = Ensemble(vec![a, b]);
        assert_eq!(pair.greedy_rows(&observations), mean);
        assert_ne!(mean, alone, "the second network moves some choices");
        let stepped: Vec<usize> =
            observations.chunks_exact(OBSERVATION_LEN).map(|o| actor::Policy::act(&mut pair, o)).collect();
        assert_eq!(stepped, mean);
    }

    /// A run's other model is named by its file, and `mean-weights:` makes one network of
    /// the mean of its members' parameters; a member of another env is refused.
    #[test]
    fn a_run_s_models_act_as_one_network_of_their_mean_weights() {
        let dir = tempfile::tempdir().unwrap();
        let run_at = dir.path().join("run");
        let config = TrainConfig::preset(runtime::Preset::TempregFinalRaw, EnvId::TempRegV41);
        let run = RunDir::create(&run_at, &config).unwrap();
        let spec = config.env_spec_on(config.env, "standard").unwrap();
        let layout = config.network_layout(&spec);
        let parameters = |seed: usize| -> Vec<f32> {
            (0..layout.parameter_count())
                .map(|i| ((i * 7919 + seed * 104_729) % 1000) as f32 / 5000.0 - 0.1)
                .collect()
        };
        let device = learner::Backend::Flex.device();
        for (name, seed) in [(RunDir::MODEL, 1), (RunDir::BEST, 2)] {
            let network = learner::QNetwork::from_parameters(&layout, &parameters(seed), &device);
            run.write_model(name, &network).unwrap();
        }
        let (model, best) = (run_at.display().to_string(), run_at.join(RunDir::BEST).display().to_string());
        let (together, named) = members(&format!("mean-weights:{model}+{best}")).unwrap();
        assert_eq!(together, Together::MeanWeights);
        let paths: Vec<PathBuf> = named.iter().map(|(path, _)| path.clone()).collect();
        assert_eq!(paths, [run_at.join(RunDir::MODEL), run_at.join(RunDir::BEST)]);
        let snapshots: Vec<WeightSnapshot> =
            paths.iter().map(|path| load_snapshot(path, &layout).unwrap()).collect();
        let mean: Vec<f32> = parameters(1).iter().zip(parameters(2)).map(|(a, b)| (a + b) / 2.0).collect();
        let expected = WeightSnapshot { parameters: mean, ..snapshots[0].clone() };
        let observations: Vec<f32> =
            (0..OBSERVATION_LEN * 20).map(|i| ((i * 37) % 61) as f32 - 20.0).collect();
        let mut averaged = QFunction::new(&mean_weights(&snapshots).unwrap()).unwrap();
        let mut direct = QFunction::new(&expected).unwrap();
        assert_eq!(averaged.q_values_batch(&observations), direct.q_values_batch(&observations));
        assert_eq!(members(&best).unwrap().0, Together::MeanQ, "one model acts as its network");
        let other_at = dir.path().join("other");
        RunDir::create(&other_at, &TrainConfig { env: EnvId::TempRegV40, ..config }).unwrap();
        let refused = members(&format!("ensemble:{model}+{}", other_at.display())).unwrap_err();
        assert!(refused.to_string().contains("does not play tempreg-v4.1"), "{refused}");
    }

    /// With every action valued alike the reward leaves each quantity free; with one
    /// action far ahead it pins each to that action's.
    #[test]
    fn a_tie_leaves_everything_free_and_a_clear_best_pins_it() {
        let mut tie = step([1.0; ACTIONS], 0, 0, 1);
        tie.from_target[3] = 0.2;
        tie.from_next_target[0] = 0.3;
        tie.from_next_target[1] = 0.8;
        let lines = freedom(&[tie], 0.1);
        assert_eq!(line(&lines, "heater"), Some("heater,0,0,0,1"));
        assert_eq!(line(&lines, "energy"), Some("energy,0,0,0,1"));
        assert_eq!(line(&lines, "control"), Some("control,0,0,0,1"), "only action 3 ends within 0.5");
        assert_eq!(line(&lines, "preheat"), Some("preheat,1,1,0,1"), "action 0 lands within 0.5");
        assert_eq!(line(&lines, "preheat_1deg"), Some("preheat_1deg,1,1,0,1"));
        let mut clear = step([0.0; ACTIONS], 5, 6, 3);
        clear.values[5] = 10.0;
        clear.from_target[5] = 0.5;
        let lines = freedom(&[clear], 0.1);
        assert_eq!(line(&lines, "heater"), Some("heater,1,1,1,1"), "action 5 has the heater on");
        assert_eq!(line(&lines, "cooler"), Some("cooler,1,0,0,0"), "the actor's 6 has the cooler on, 5 not");
        assert_eq!(line(&lines, "window"), Some("window,0,1,1,1"));
        assert_eq!(line(&lines, "energy"), Some("energy,1,0.5,0.5,0.5"));
        assert_eq!(line(&lines, "control"), Some("control,0,1,1,1"), "0.5 from the target is within");
        assert_eq!(line(&lines, "preheat"), None, "only the steps at countdown 1 end at a switch");
        assert_eq!(line(&lines, "off_the_plan"), Some("off_the_plan,1,,,"));
        let regrets = |lines: &[String]| -> Vec<String> {
            lines.iter().filter(|line| line.contains("countdown")).cloned().collect()
        };
        assert_eq!(regrets(&lines), ["regret_countdown_2_4,10,,,"], "only the countdowns taken are counted");
        let lines = freedom(&[step(clear.values, 5, 6, 24), step(clear.values, 5, 5, 9)], 0.1);
        assert_eq!(regrets(&lines), ["regret_countdown_9_on,5,,,"], "the mean over the steps counted");
        let mut forfeits = step(clear.values, 5, 6, 1);
        forfeits.values[5] = 12.0;
        let mut near = step(clear.values, 5, 6, 1);
        near.values[6] = 0.5;
        near.from_next_target[5] = 0.9;
        let lines = freedom(&[forfeits, near], 0.1);
        assert_eq!(
            regrets(&lines),
            ["regret_countdown_1,10.75,,,", "bonus_forfeited_at_countdown_1,0.5,,,"],
            "12 below the best forfeits the bonus, 9.5 not"
        );
        assert_eq!(line(&lines, "preheat"), Some("preheat,0,0,0,0"));
        assert_eq!(
            line(&lines, "preheat_1deg"),
            Some("preheat_1deg,0,0.5,0.5,0.5"),
            "the mean over the switches: the plan's 5 lands within 1° on the second"
        );
    }
}
