//! `launcher eval` and, until training lands, the main job: evaluate a fixed policy and
//! print the dissertation's metrics as a table or one JSON object.

use actor::{EnergyPump, Evaluation, UniformRandom, evaluate};
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use envs::{Env, EnvSpec, Family, MetricsReport, MountainCarReport, TempRegReport};
use serde::Serialize;

use crate::cli::{EvalArgs, PolicyKind, RunArgs};
use crate::{UsageError, env_spec};

/// What `eval --json` prints.
#[derive(Serialize)]
struct EvalJson<'a> {
    env: &'a str,
    scenario: &'a str,
    policy: &'a str,
    seed: u64,
    episodes: u64,
    mean_training_reward: Option<f64>,
    mean_training_reward_stderr: Option<f64>,
    #[serde(flatten)]
    metrics: MetricsReport,
}

/// Runs `launcher eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let spec = env_spec(args.env.env, &args.env.scenario)?;
    if args.policy == PolicyKind::EnergyPump && spec.id.family() != Family::MountainCar {
        return Err(UsageError(format!(
            "--policy energy-pump is a MountainCar policy; {} has no velocity to follow",
            spec.id
        ))
        .into());
    }
    let threads = args.threads.map_or_else(default_threads, |t| t as usize);
    let result = run_policy(&spec, args.policy, args.episodes, args.seed, threads);
    if args.json {
        println!("{}", serde_json::to_string(&json(&spec, args.policy, args.seed, &result))?);
    } else {
        print_table(&spec, args.policy, args.seed, &result);
    }
    Ok(())
}

/// Runs the main job. Training is not built yet, so it says so and evaluates a random
/// policy with one worker per actor.
pub fn run_main_job(args: &RunArgs) -> anyhow::Result<()> {
    let spec = env_spec(args.env, &args.scenario)?;
    eprintln!(
        "note: training is not implemented yet; evaluating a uniformly random policy on {spec} \
         ({} episodes over {} actor threads)",
        args.episodes, args.actors
    );
    let result = run_policy(&spec, PolicyKind::Random, args.episodes, args.seed, args.actors as usize);
    print_table(&spec, PolicyKind::Random, args.seed, &result);
    Ok(())
}

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

fn run_policy(spec: &EnvSpec, policy: PolicyKind, episodes: u64, seed: u64, threads: usize) -> Evaluation {
    match policy {
        PolicyKind::Random => {
            let actions = spec.build(seed).action_count();
            evaluate(spec, || UniformRandom::new(actions), episodes, seed, threads)
        }
        PolicyKind::EnergyPump => evaluate(spec, || EnergyPump, episodes, seed, threads),
    }
}

fn json<'a>(spec: &'a EnvSpec, policy: PolicyKind, seed: u64, result: &Evaluation) -> EvalJson<'a> {
    EvalJson {
        env: spec.id.name(),
        scenario: spec.scenario.name(),
        policy: policy.name(),
        seed,
        episodes: result.episodes,
        mean_training_reward: result.training_reward.mean(),
        mean_training_reward_stderr: result.training_reward.std_error(),
        metrics: result.metrics.report(),
    }
}

fn print_table(spec: &EnvSpec, policy: PolicyKind, seed: u64, result: &Evaluation) {
    println!("{spec}, policy {}, {} episodes, seed {seed}", policy.name(), result.episodes);
    let mut table = Table::new();
    table.load_style(UTF8_FULL_CONDENSED);
    match result.metrics.report() {
        MetricsReport::MountainCar(report) => mountain_car_rows(&mut table, &report),
        MetricsReport::TempReg(report) => tempreg_rows(&mut table, &report),
    }
    println!("{table}");
    println!(
        "mean return under {}'s own reward: {}",
        spec.id,
        with_error(result.training_reward.mean(), result.training_reward.std_error(), 2)
    );
}

fn mountain_car_rows(table: &mut Table, r: &MountainCarReport) {
    table.set_header(["start position", "episodes", "mean reward (MCV1)", "success"]);
    let episodes: u64 = r.buckets.iter().map(|b| b.episodes).sum();
    table.add_row(vec![
        "all".to_owned(),
        episodes.to_string(),
        with_error(r.mean_reward, r.mean_reward_stderr, 1),
        percent(r.success_rate),
    ]);
    for (k, b) in r.buckets.iter().enumerate() {
        let close = if k + 1 == r.buckets.len() { ']' } else { ')' };
        table.add_row(vec![
            format!("[{:.3}, {:.3}{close}", b.start_low, b.start_high),
            b.episodes.to_string(),
            with_error(b.mean_reward, b.mean_reward_stderr, 1),
            percent(b.success_rate),
        ]);
    }
}

fn tempreg_rows(table: &mut Table, r: &TempRegReport) {
    table.set_header(["metric", "value"]);
    let percent_with_error = |mean: Option<f64>, se: Option<f64>| match (mean, se) {
        (Some(m), Some(s)) => format!("{:.1}% ± {:.1}", 100.0 * m, 100.0 * s),
        (mean, _) => percent(mean),
    };
    table.add_row(vec![
        "control score".to_owned(),
        percent_with_error(r.control_score, r.control_score_stderr),
    ]);
    table.add_row(vec![
        "preheating score".to_owned(),
        percent_with_error(r.preheat_score, r.preheat_score_stderr),
    ]);
    table.add_row(vec!["heater on".to_owned(), percent(r.heater)]);
    table.add_row(vec!["cooler on".to_owned(), percent(r.cooler)]);
    table.add_row(vec!["window open".to_owned(), percent(r.window)]);
    table.add_row(vec![
        "energy per step".to_owned(),
        r.energy_per_step.map_or("–".to_owned(), |e| format!("{e:.3}")),
    ]);
}

fn percent(share: Option<f64>) -> String {
    share.map_or("–".to_owned(), |s| format!("{:.1}%", 100.0 * s))
}

fn with_error(mean: Option<f64>, std_error: Option<f64>, decimals: usize) -> String {
    match (mean, std_error) {
        (Some(m), Some(s)) => format!("{m:.decimals$} ± {s:.decimals$}"),
        (Some(m), None) => format!("{m:.decimals$}"),
        (None, _) => "–".to_owned(),
    }
}
