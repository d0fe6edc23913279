//! `launcher rollout`: one episode from an explicit start, one JSON line per step, so the
//! dynamics can be checked against any other implementation.

use std::io::{BufWriter, ErrorKind, Write};

use anyhow::Context;
use envs::{AnyEnv, Env};
use serde::Serialize;

use crate::cli::RolloutArgs;
use crate::{UsageError, env_spec};

#[derive(Serialize)]
struct Line<'a> {
    t: usize,
    obs: &'a [f64],
    action: usize,
    reward: f64,
    next_obs: &'a [f64],
    terminated: bool,
    truncated: bool,
}

/// Runs the rollout. Stops early, with a note on stderr, if the episode ends before the
/// actions do.
pub fn run(args: &RolloutArgs) -> anyhow::Result<()> {
    let spec = env_spec(args.env.env, &args.env.scenario)?;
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
    let actions = env.action_count();
    if let Some((index, &bad)) = args.actions.iter().enumerate().find(|&(_, &a)| a >= actions) {
        return Err(UsageError(format!(
            "--actions: action {bad} (entry {index}) is out of range for {}: valid actions are 0..={}",
            spec.id,
            actions - 1
        ))
        .into());
    }
    match write_steps(&mut env, &args.actions) {
        Err(e) if e.kind() == ErrorKind::BrokenPipe => Ok(()),
        result => result.context("writing the rollout to stdout"),
    }
}

fn write_steps(env: &mut AnyEnv, actions: &[usize]) -> std::io::Result<()> {
    let mut out = BufWriter::new(std::io::stdout().lock());
    let mut obs = vec![0.0; env.observation_len()];
    let mut next_obs = obs.clone();
    env.observe_exact(&mut obs);
    for (t, &action) in actions.iter().enumerate() {
        let step = env.step(action);
        env.observe_exact(&mut next_obs);
        let line = Line {
            t,
            obs: &obs,
            action,
            reward: step.reward,
            next_obs: &next_obs,
            terminated: step.terminated,
            truncated: step.truncated,
        };
        serde_json::to_writer(&mut out, &line)?;
        out.write_all(b"\n")?;
        if step.done() && t + 1 < actions.len() {
            out.flush()?;
            eprintln!(
                "note: the episode ended at t={t}; the {} remaining actions were not taken",
                actions.len() - t - 1
            );
            break;
        }
        std::mem::swap(&mut obs, &mut next_obs);
    }
    out.flush()
}
