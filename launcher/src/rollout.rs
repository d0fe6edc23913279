//! `launcher rollout`: one episode from an explicit start, one JSON line per step, so the
//! dynamics can be checked against any other implementation; or the greedy episodes of a
//! trained model, with its Q-values of each observation, or a fixed policy's episodes, for
//! the report's sample-episode figures and for reading, step by step, what a network
//! learned and what the reference controllers do.

use std::io::{BufWriter, ErrorKind, Write};

use actor::Policy;
use anyhow::Context;
use envs::{AnyEnv, Env};
use serde::Serialize;

use crate::cli::{RolloutArgs, Which};
use runtime::{RunDir, UsageError, env_spec};

#[derive(Serialize)]
struct Line<'a> {
    /// Only in rollouts of a model or a policy, which may hold several episodes.
    #[serde(skip_serializing_if = "Option::is_none")]
    episode: Option<u64>,
    t: usize,
    obs: &'a [f64],
    /// Only where the actor chooses by values: a model's Q-value of every action on `obs`
    /// as the network read the observation, the planner's discounted reward of each.
    #[serde(skip_serializing_if = "Option::is_none")]
    q: Option<Values<'a>>,
    action: usize,
    reward: f64,
    next_obs: &'a [f64],
    terminated: bool,
    truncated: bool,
}

/// The values an actor chose an action by, in the precision it holds them.
#[derive(Serialize)]
#[serde(untagged)]
enum Values<'a> {
    Network(&'a [f32]),
    Planner(&'a [f64]),
}

/// What the chooser of [`write_episode`] fills in besides the action.
#[derive(Default)]
struct Chosen {
    network: Vec<f32>,
    planner: Vec<f64>,
}

impl Chosen {
    fn values(&self) -> Option<Values<'_>> {
        match (self.network.is_empty(), self.planner.is_empty()) {
            (false, _) => Some(Values::Network(&self.network)),
            (true, false) => Some(Values::Planner(&self.planner)),
            (true, true) => None,
        }
    }
}

/// Runs the rollout onto stdout; a reader that went away early is no error.
pub fn run(args: &RolloutArgs) -> anyhow::Result<()> {
    let mut out = BufWriter::new(std::io::stdout().lock());
    let written = write(args, &mut out).and_then(|()| out.flush().context("writing the rollout to stdout"));
    match written {
        Err(e) if e.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == ErrorKind::BrokenPipe) => {
            Ok(())
        }
        result => result,
    }
}

/// Writes the rollout's lines to `out`. Stops early, with a note on stderr, if the
/// episode ends before the actions do.
///
/// # Errors
/// Usage errors before the first line; write errors.
pub fn write(args: &RolloutArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let model = match &args.model {
        Some(dir) => Some((
            dir,
            RunDir::open(dir)
                .config()
                .map_err(|e| UsageError(format!("--model {}: {e:#}", dir.display())))?,
        )),
        None => None,
    };
    // A model plays under the rules it was trained with.
    let spec = match &model {
        Some((_, config)) if config.env.family() == args.env.env.family() => {
            config.env_spec_on(args.env.env, &args.env.scenario)?
        }
        _ => env_spec(args.env.env, &args.env.scenario)?,
    };
    let mut env = spec.build(args.seed);
    match (&mut env, args.start) {
        (AnyEnv::MountainCar(car), Some((position, velocity))) => car
            .reset_to(position, velocity)
            .map_err(|e| UsageError(format!("--start {position},{velocity}: {e}")))?,
        (AnyEnv::TempReg(_), Some(_)) => {
            return Err(UsageError(format!(
                "--start applies to mountaincar envs; {}'s start comes from --seed",
                spec.id
            ))
            .into());
        }
        (_, None) => {}
    }
    if let Some((dir, config)) = model {
        if config.env.family() != spec.id.family() {
            return Err(UsageError(format!(
                "--model {} was trained on {}, not a {} env",
                dir.display(),
                config.env,
                spec.id
            ))
            .into());
        }
        let mut q = runtime::load_model(
            &dir.join(args.which.unwrap_or(Which::Final).file()),
            &config.network_layout(&spec),
        )
        .map_err(|e| UsageError(format!("--model {}: {e:#}", dir.display())))?;
        return write_episodes(args, out, &mut env, |_, _, observation, chosen| {
            let values = &mut chosen.network;
            values.resize(q.actions(), 0.0);
            q.q_values(observation, values);
            // The greedy action, as `QFunction::greedy` takes it, off the values printed.
            Some(kernels::argmax(values))
        });
    }
    if let Some(kind) = args.policy {
        let gamma = crate::eval::planning_gamma(kind, args.gamma)?;
        let mut policy = kind.on(&spec, gamma).map_err(|e| UsageError(format!("--{e}")))?;
        return write_episodes(args, out, &mut env, |episode, t, observation, chosen| {
            if t == 0 {
                policy.begin_episode(args.seed.wrapping_add(episode));
            }
            let action = policy.act(observation);
            chosen.planner.clear();
            chosen.planner.extend(policy.action_values().into_iter().flatten());
            Some(action)
        });
    }
    let actions = env.action_count();
    if let Some((index, &bad)) = args.actions.iter().enumerate().find(|&(_, &a)| a >= actions) {
        return Err(UsageError(format!(
            "--actions: action {bad} (entry {index}) is out of range for {}: valid actions are 0..={}",
            spec.id,
            actions - 1
        ))
        .into());
    }
    let taken = write_episode(out, &mut env, None, |t, _, _| args.actions.get(t).copied())
        .and_then(|taken| out.flush().map(|()| taken))
        .context("writing the rollout")?;
    if taken < args.actions.len() {
        eprintln!(
            "note: the episode ended at t={}; the {} remaining actions were not taken",
            taken - 1,
            args.actions.len() - taken
        );
    }
    Ok(())
}

/// The `--episodes` episodes of an actor that plays until each ends, episode k seeded by
/// `--seed` + k (the first from `--start` where one is given), with the actions `choose`
/// gives for (episode, step, observation).
fn write_episodes(
    args: &RolloutArgs,
    out: &mut dyn Write,
    env: &mut AnyEnv,
    mut choose: impl FnMut(u64, usize, &[f32], &mut Chosen) -> Option<usize>,
) -> anyhow::Result<()> {
    let started = args.start.is_some();
    for episode in 0..args.episodes {
        if episode > 0 || !started {
            env.reseed(args.seed.wrapping_add(episode));
            env.reset();
        }
        write_episode(out, env, Some(episode), |t, observation, chosen| {
            choose(episode, t, observation, chosen)
        })
        .context("writing the rollout")?;
    }
    Ok(())
}

/// Steps `env` with the actions `choose` gives for (step, observation) until it gives
/// none or the episode ends, one line per step, with the values `choose` writes to its
/// third argument if it writes any; returns the steps taken.
fn write_episode(
    out: &mut dyn Write,
    env: &mut AnyEnv,
    episode: Option<u64>,
    mut choose: impl FnMut(usize, &[f32], &mut Chosen) -> Option<usize>,
) -> std::io::Result<usize> {
    let mut chosen = Chosen::default();
    let mut observation = vec![0.0f32; env.observation_len()];
    let mut obs = vec![0.0; env.observation_len()];
    let mut next_obs = obs.clone();
    env.observe_exact(&mut obs);
    for t in 0.. {
        env.observe(&mut observation);
        let Some(action) = choose(t, &observation, &mut chosen) else { return Ok(t) };
        let step = env.step(action);
        env.observe_exact(&mut next_obs);
        let line = Line {
            episode,
            t,
            obs: &obs,
            q: chosen.values(),
            action,
            reward: step.reward,
            next_obs: &next_obs,
            terminated: step.terminated,
            truncated: step.truncated,
        };
        serde_json::to_writer(&mut *out, &line)?;
        out.write_all(b"\n")?;
        if step.done() {
            return Ok(t + 1);
        }
        std::mem::swap(&mut obs, &mut next_obs);
    }
    unreachable!("the loop returns")
}
