//! `launcher eval`: evaluate a fixed policy or a trained model and print the
//! dissertation's metrics as a table or one JSON object.

use std::path::PathBuf;

use actor::{Evaluation, FixedPolicy, QFunction, evaluate};
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use envs::{EnvSpec, InsideStart, MetricsReport, MountainCarReport, Reading, TempRegReport, V41Terms};
use serde::Serialize;

use crate::cli::{EvalArgs, Which};
use runtime::{RunDir, UsageError, env_spec};

/// What `eval --json` prints.
#[derive(Serialize)]
struct EvalJson<'a> {
    env: &'a str,
    scenario: &'a str,
    /// V4.1's terms, where an ablation leaves one out.
    #[serde(skip_serializing_if = "Option::is_none")]
    v41_terms: Option<&'static str>,
    /// The first inside temperature's rule, where it is not SPEC's.
    #[serde(skip_serializing_if = "Option::is_none")]
    inside_start: Option<&'static str>,
    policy: &'a str,
    /// The discount the planner planned with.
    #[serde(skip_serializing_if = "Option::is_none")]
    gamma: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    model: Option<String>,
    seed: u64,
    episodes: u64,
    mean_training_reward: Option<f64>,
    mean_training_reward_stderr: Option<f64>,
    #[serde(flatten)]
    metrics: MetricsReport,
}

/// What acts in the evaluated episodes.
pub enum Evaluated {
    /// A fixed policy; `gamma` is the discount it plans with, where it plans.
    Fixed {
        kind: FixedPolicy,
        gamma: f64,
    },
    Model {
        dir: PathBuf,
        q: Box<QFunction>,
    },
}

impl Evaluated {
    fn name(&self) -> &'static str {
        match self {
            Self::Fixed { kind, .. } => kind.name(),
            Self::Model { .. } => "greedy",
        }
    }

    /// The discount it plans with, for a policy that plans.
    fn planning_gamma(&self) -> Option<f64> {
        match self {
            Self::Fixed { kind, gamma } if kind.values_its_actions() => Some(*gamma),
            _ => None,
        }
    }
}

/// Runs `launcher eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let (spec, evaluated) = plan(args)?;
    let threads = args.threads.map_or_else(default_threads, |t| t as usize);
    let result = run_policy(&spec, &evaluated, args.episodes, args.seed, threads);
    if args.json {
        println!("{}", serde_json::to_string(&json(&spec, &evaluated, args.seed, &result))?);
    } else {
        print_table(&spec, &evaluated, args.seed, &result);
    }
    Ok(())
}

/// What `eval` evaluates, on which env: every check of its arguments, no episode yet.
///
/// # Errors
/// Usage errors.
pub fn plan(args: &EvalArgs) -> anyhow::Result<(EnvSpec, Evaluated)> {
    Ok(match (&args.model, args.policy) {
        (Some(dir), _) => {
            let run = RunDir::open(dir);
            let config = run.config().map_err(|e| UsageError(format!("--model {}: {e:#}", dir.display())))?;
            let id = args.env.unwrap_or(config.env);
            if id.family() != config.env.family() {
                return Err(UsageError(format!(
                    "--model {} was trained on {}, which is not a {} env",
                    dir.display(),
                    config.env,
                    id
                ))
                .into());
            }
            let spec = config.env_spec_on(id, &args.scenario)?;
            let layout = config.network_layout(&spec);
            let q = runtime::load_model(&dir.join(args.which.unwrap_or(Which::Final).file()), &layout)
                .map_err(|e| UsageError(format!("--model {}: {e:#}", dir.display())))?;
            (spec, Evaluated::Model { dir: dir.clone(), q: Box::new(q) })
        }
        (None, Some(kind)) => {
            let spec = env_spec(args.env.expect("clap requires --env without --model"), &args.scenario)?;
            let reading = Reading { v41_terms: args.v41_terms.unwrap_or_default(), ..Reading::default() };
            let spec = spec.with_reading(reading).map_err(|e| UsageError(format!("--v41-terms: {e}")))?;
            let reading = Reading { inside_start: args.inside_start.unwrap_or_default(), ..reading };
            let spec = spec.with_reading(reading).map_err(|e| UsageError(format!("--inside-start: {e}")))?;
            kind.on(&spec, runtime::GAMMA).map_err(|e| UsageError(format!("--{e}")))?;
            (spec, Evaluated::Fixed { kind, gamma: planning_gamma(kind, args.gamma)? })
        }
        (None, None) => unreachable!("clap requires --policy or --model"),
    })
}

/// The discount `kind` plans with: `--gamma`'s, checked, or SPEC's where it is left out.
///
/// # Errors
/// A usage error naming --gamma if `kind` does not plan or `gamma` lies outside [0, 1].
pub(crate) fn planning_gamma(kind: FixedPolicy, gamma: Option<f64>) -> Result<f64, UsageError> {
    match gamma {
        Some(gamma) => kind.check_gamma(gamma).map(|()| gamma).map_err(|e| UsageError(format!("--{e}"))),
        None => Ok(runtime::GAMMA),
    }
}

/// Every core the process may use.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

fn run_policy(spec: &EnvSpec, evaluated: &Evaluated, episodes: u64, seed: u64, threads: usize) -> Evaluation {
    match evaluated {
        Evaluated::Fixed { kind, gamma } => {
            let policy = kind.on(spec, *gamma).expect("checked by plan");
            evaluate(spec, || policy.clone(), episodes, seed, threads)
        }
        Evaluated::Model { q, .. } => evaluate(spec, || q.as_ref().clone(), episodes, seed, threads),
    }
}

fn json<'a>(spec: &'a EnvSpec, evaluated: &Evaluated, seed: u64, result: &Evaluation) -> EvalJson<'a> {
    EvalJson {
        env: spec.id.name(),
        scenario: spec.scenario.name(),
        v41_terms: ablation(spec),
        inside_start: started(spec),
        policy: evaluated.name(),
        gamma: evaluated.planning_gamma(),
        model: match evaluated {
            Evaluated::Model { dir, .. } => Some(dir.display().to_string()),
            Evaluated::Fixed { .. } => None,
        },
        seed,
        episodes: result.episodes,
        mean_training_reward: result.training_reward.mean(),
        mean_training_reward_stderr: result.training_reward.std_error(),
        metrics: result.metrics.report(),
    }
}

/// The name of V4.1's terms where `spec` leaves one out, none where it pays SPEC's.
fn ablation(spec: &EnvSpec) -> Option<&'static str> {
    (spec.reading.v41_terms != V41Terms::All).then(|| spec.reading.v41_terms.name())
}

/// The name of the first inside temperature's rule where `spec`'s is not SPEC's.
fn started(spec: &EnvSpec) -> Option<&'static str> {
    (spec.reading.inside_start != InsideStart::Uniform).then(|| spec.reading.inside_start.name())
}

fn print_table(spec: &EnvSpec, evaluated: &Evaluated, seed: u64, result: &Evaluation) {
    let source = match evaluated {
        Evaluated::Model { dir, .. } => format!("greedy model {}", dir.display()),
        Evaluated::Fixed { kind, .. } => match evaluated.planning_gamma() {
            Some(gamma) => format!("policy {} planning at γ {gamma}", kind.name()),
            None => format!("policy {}", kind.name()),
        },
    };
    let terms = ablation(spec).map(|name| format!(" (V4.1's terms: {name})")).unwrap_or_default();
    let start = started(spec).map(|name| format!(" (inside starting: {name})")).unwrap_or_default();
    println!("{spec}{terms}{start}, {source}, {} episodes, seed {seed}", result.episodes);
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
    table.add_row(vec!["control at the shown target".to_owned(), percent(r.control_score_shown_target)]);
    table.add_row(vec![
        "preheating score".to_owned(),
        percent_with_error(r.preheat_score, r.preheat_score_stderr),
    ]);
    table.add_row(vec!["preheating within 1°".to_owned(), percent(r.preheat_score_1deg)]);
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
