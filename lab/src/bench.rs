//! The bench (`launcher bench`): the system stages, each a whole training run of this binary
//! (single-process or distributed) timed from its own `summary.json`, repeated, with the
//! median and range, the machine and the revision, as a table and JSON. The micro stages
//! (env step, update, greedy action, transport) are criterion benches of their crates.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail};
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};

use report::figures::Bars;

use runtime::UsageError;

use crate::pool::{Job, Tally, run_jobs};

/// What to bench and where the results go.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BenchOptions {
    /// Tiny budgets (a few seconds in all): checks that every stage runs, measures nothing.
    pub quick: bool,
    /// Runs per stage (default: 3, or 1 with `quick`).
    pub repeats: Option<u64>,
    /// Also write the results as JSON to this file.
    pub json: Option<PathBuf>,
    /// Instead of the system stages, replay ratio 0 over a grid of actor counts × envs per
    /// actor.
    pub scaling: bool,
    /// With `scaling`, also draw env steps/s and updates/s over the grid in this directory.
    pub figures: Option<PathBuf>,
}

/// The env steps the end-to-end target is stated for (PyTorch peer: 785 s here).
const TARGET_ENV_STEPS: f64 = 300_000.0;

/// One system stage: a MountainCar training command and what its runs are judged by.
struct Stage {
    name: String,
    /// Flags after `launcher`, besides the env and the episodes.
    flags: Vec<String>,
    /// Episodes at the full and at the quick budget.
    episodes: [u32; 2],
    target: Option<&'static str>,
    grid: Option<Cell>,
    /// Its place among the replay-ratio-1 runs set against the single process, which are
    /// also the ones whose time is set against the end-to-end target's 300k env steps.
    against_single: Option<Against>,
}

/// A replay-ratio-1 stage of the distributed-versus-single-process comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Against {
    /// The single process, the reference.
    Reference,
    /// The distributed mode with this many actors.
    Actors(usize),
    /// The single process with `--update-threads 2`.
    TwoUpdateThreads,
}

/// Where a stage of the scaling grid sits in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
struct Cell {
    actors: usize,
    envs_per_actor: usize,
}

impl Stage {
    fn new(name: impl Into<String>, flags: &[&str], episodes: [u32; 2]) -> Self {
        let flags = flags.iter().map(|&f| f.to_owned()).collect();
        Self { name: name.into(), flags, episodes, target: None, grid: None, against_single: None }
    }

    fn target(self, target: &'static str) -> Self {
        Self { target: Some(target), ..self }
    }

    fn args(&self, quick: bool) -> Vec<String> {
        let episodes = self.episodes[usize::from(quick)].to_string();
        let common = ["--env", "mountaincar-v1", "--episodes", &episodes].map(str::to_owned);
        [self.flags.as_slice(), &common].concat()
    }
}

/// The end-to-end stages.
fn system_stages() -> Vec<Stage> {
    let free = "≥ 1 M env steps/s";
    let timed = |stage: Stage, against| Stage { against_single: Some(against), ..stage };
    let single =
        Stage::new("MCV1 final preset, single process, replay ratio 1", &["--single-process"], [1500, 10])
            .target("≤ 157 s per 300k env steps (1/5 of PyTorch's 785 s)");
    let mut stages = vec![timed(single, Against::Reference)];
    for actors in DISTRIBUTED_ACTORS {
        let (name, count) =
            (format!("MCV1 final preset, {}, replay ratio 1", counted(actors, "actor")), actors.to_string());
        let stage = Stage::new(name, &["--actors", &count], [1500, 10]).target("as the single process");
        stages.push(timed(stage, Against::Actors(actors)));
    }
    let two_threads = Stage::new(
        "MCV1 final preset, single process on 2 update threads, replay ratio 1",
        &["--single-process", "--update-threads", "2"],
        [1500, 10],
    )
    .target("faster than on 1 where a core is idle");
    stages.push(timed(two_threads, Against::TwoUpdateThreads));
    stages.extend([
        Stage::new(
            "replay ratio 0, 1 actor × 64 envs",
            &["--actors", "1", "--replay-ratio", "0", "--envs-per-actor", "64"],
            [100_000, 200],
        )
        .target(free),
        Stage::new(
            "replay ratio 0, 2 actors × 64 envs",
            &["--actors", "2", "--replay-ratio", "0", "--envs-per-actor", "64"],
            [100_000, 200],
        )
        .target(free),
    ]);
    stages
}

/// Actor counts of the distributed stages set against the single process.
const DISTRIBUTED_ACTORS: [usize; 3] = [1, 2, 4];

/// Actors and envs per actor of the scaling grid.
const SCALING_ACTORS: [usize; 3] = [1, 2, 4];
const SCALING_ENVS: [usize; 3] = [1, 8, 64];

/// Replay ratio 0 over the grid of actors × envs per actor.
fn scaling_stages() -> Vec<Stage> {
    let mut stages = Vec::new();
    for actors in SCALING_ACTORS {
        for envs in SCALING_ENVS {
            let (a, e) = (actors.to_string(), envs.to_string());
            let flags = ["--actors", &a, "--replay-ratio", "0", "--envs-per-actor", &e];
            // ≈ 20 M env steps: runs of several seconds, so start-up weighs little.
            let episodes = [100_000, 200];
            let name = format!("replay ratio 0, {} × {}", counted(actors, "actor"), counted(envs, "env"));
            let grid = Some(Cell { actors, envs_per_actor: envs });
            stages.push(Stage { grid, ..Stage::new(name, &flags, episodes) });
        }
    }
    stages
}

/// What one run's `summary.json` says.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Run {
    env_steps: u64,
    updates: u64,
    wall_seconds: f64,
    /// The learner's process (the whole run in a single process).
    process_cpu_seconds: Option<f64>,
    /// The learner's seconds in gradient steps.
    update_seconds: f64,
}

impl Run {
    /// The learner's microseconds per update outside its gradient steps (none without
    /// updates): what the run's messaging, waiting and, in a single process, the actors
    /// cost it. Unlike the rates, nearly free of the machine's drift, which moves the
    /// updates' time.
    fn besides_updates_us(&self) -> Option<f64> {
        (self.updates > 0).then(|| (self.wall_seconds - self.update_seconds) / self.updates as f64 * 1e6)
    }
}

/// Median and range of one quantity over a stage's runs.
#[derive(Clone, Copy, Debug, Serialize)]
struct Spread {
    median: f64,
    min: f64,
    max: f64,
}

impl Spread {
    fn of(mut values: Vec<f64>) -> Self {
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let median = if n % 2 == 1 { values[n / 2] } else { (values[n / 2 - 1] + values[n / 2]) / 2.0 };
        Self { median, min: values[0], max: values[n - 1] }
    }
}

#[derive(Debug, Serialize)]
struct StageResult {
    name: String,
    command: String,
    target: Option<&'static str>,
    /// Its place in the scaling grid.
    grid: Option<Cell>,
    runs: Vec<Run>,
    env_steps_per_second: Spread,
    updates_per_second: Spread,
    /// For the stages set against the end-to-end target.
    seconds_per_300k_env_steps: Option<Spread>,
    /// The learner process's CPU seconds over its wall seconds: 1 when it had a core to
    /// itself the whole run (in a single process: the whole run's).
    learner_cpu_share: Option<Spread>,
    /// [`Run::besides_updates_us`], for stages that make updates.
    besides_updates_us: Option<Spread>,
}

/// The distributed mode's env steps/s over the single process's, run for run: the
/// ratio of the runs of one round, which ran minutes apart, then their median and range.
#[derive(Debug, Serialize)]
struct AgainstSingle {
    actors: usize,
    ratio: Spread,
}

#[derive(Debug, Serialize)]
struct Machine {
    cores: usize,
    cpu: String,
}

#[derive(Debug, Serialize)]
struct Report {
    revision: String,
    machine: Machine,
    quick: bool,
    /// The scaling grid rather than the system stages.
    scaling: bool,
    repeats: u64,
    stages: Vec<StageResult>,
    /// At replay ratio 1, per actor count.
    distributed_over_single: Vec<AgainstSingle>,
    /// The single process on two update threads over one, at replay ratio 1, run for run.
    two_update_threads_over_one: Option<Spread>,
}

/// Runs every stage `repeats` times, prints the table and writes the JSON.
///
/// # Errors
/// A usage error for a JSON path that cannot be written (found before any run); a
/// failed run, naming its stage and what it printed.
pub fn run(args: &BenchOptions) -> anyhow::Result<()> {
    let repeats = args.repeats.unwrap_or(if args.quick { 1 } else { 3 });
    if let Some(path) = &args.json {
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        check_writable("--json", path, dir)?;
    }
    if let Some(dir) = &args.figures {
        std::fs::create_dir_all(dir)
            .map_err(|e| UsageError(format!("--figures {}: cannot make it: {e}", dir.display())))?;
        check_writable("--figures", dir, dir)?;
    }
    let scratch =
        tempfile::Builder::new().prefix("launcher-bench-").tempdir().context("making a scratch directory")?;
    let plan = if args.scaling { scaling_stages() } else { system_stages() };
    // Ctrl-C is then caught by the job pool, which stops the run under way.
    runtime::signals::termination_requested();
    // Round by round, every stage once per round: runs set against each other ran
    // minutes apart, not a stage's worth of runs apart (this machine drifts by 20–30%).
    let mut runs: Vec<Vec<Run>> = plan.iter().map(|_| Vec::new()).collect();
    for repeat in 0..repeats {
        for k in round_order(plan.len(), repeat) {
            let stage = &plan[k];
            let what = format!("bench: {} (run {} of {repeats})", stage.name, repeat + 1);
            let dir = scratch.path().join(format!("stage-{k}-run-{repeat}"));
            let run = train(what, &stage.args(args.quick), &dir)
                .with_context(|| format!("stage {:?}", stage.name))?;
            runs[k].push(run);
        }
    }
    let distributed_over_single = against_single(&plan, &runs);
    let two_update_threads_over_one = over_single(&plan, &runs, Against::TwoUpdateThreads);
    let mut stages = Vec::new();
    for (stage, runs) in plan.into_iter().zip(runs) {
        let flags = stage.args(args.quick);
        let rate = |count: fn(&Run) -> u64| {
            Spread::of(runs.iter().map(|r| count(r) as f64 / r.wall_seconds).collect())
        };
        let shares: Option<Vec<f64>> =
            runs.iter().map(|r| r.process_cpu_seconds.map(|cpu| cpu / r.wall_seconds)).collect();
        stages.push(StageResult {
            name: stage.name.clone(),
            command: format!("launcher {} --validation-episodes 0", flags.join(" ")),
            target: stage.target,
            grid: stage.grid,
            env_steps_per_second: rate(|r| r.env_steps),
            updates_per_second: rate(|r| r.updates),
            seconds_per_300k_env_steps: stage.against_single.is_some().then(|| {
                Spread::of(
                    runs.iter().map(|r| r.wall_seconds * TARGET_ENV_STEPS / r.env_steps as f64).collect(),
                )
            }),
            learner_cpu_share: shares.map(Spread::of),
            besides_updates_us: runs
                .iter()
                .map(Run::besides_updates_us)
                .collect::<Option<_>>()
                .map(Spread::of),
            runs,
        });
    }
    let report = Report {
        revision: revision(),
        machine: machine(),
        quick: args.quick,
        scaling: args.scaling,
        repeats,
        stages,
        distributed_over_single,
        two_update_threads_over_one,
    };
    print_table(&report);
    // The results first: a figure that cannot be drawn must not lose them.
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&report).context("serialising the results")?;
        std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = &args.figures {
        let files = scaling_figures(&report, dir)?;
        println!("figures: {}", files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", "));
    }
    Ok(())
}

/// The stages' order in round `round`: the plan's, and every other round the reverse, so
/// that a drift of the machine within a round does not always favour the same stage (a
/// bench of 455b081 ran the single process first in every round, and its updates came out
/// 7–25% faster than the distributed runs' though the mode does not change them;
/// docs/perf/README.md, "The learner's time besides its updates").
fn round_order(stages: usize, round: u64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..stages).collect();
    if round % 2 == 1 {
        order.reverse();
    }
    order
}

/// Each distributed stage's env steps/s over the single process's of the same round.
fn against_single(plan: &[Stage], runs: &[Vec<Run>]) -> Vec<AgainstSingle> {
    plan.iter()
        .filter_map(|stage| match stage.against_single {
            Some(Against::Actors(actors)) => {
                over_single(plan, runs, Against::Actors(actors)).map(|ratio| AgainstSingle { actors, ratio })
            }
            _ => None,
        })
        .collect()
}

/// The env steps/s of the stage that is `which` over the single process's of the same
/// round, if the plan has both.
fn over_single(plan: &[Stage], runs: &[Vec<Run>], which: Against) -> Option<Spread> {
    let rate = |run: &Run| run.env_steps as f64 / run.wall_seconds;
    let position = |against| plan.iter().position(|s| s.against_single == Some(against));
    let (stage, reference) = (position(which)?, position(Against::Reference)?);
    let rounds = runs[stage].iter().zip(&runs[reference]);
    Some(Spread::of(rounds.map(|(run, single)| rate(run) / rate(single)).collect()))
}

/// A file made and removed in `dir`: it takes files, found before any run, and an earlier
/// result there stays whole until this run has a new one.
fn check_writable(flag: &str, path: &Path, dir: &Path) -> Result<(), UsageError> {
    tempfile::NamedTempFile::new_in(dir)
        .map(drop)
        .map_err(|e| UsageError(format!("{flag} {}: cannot write there: {e}", path.display())))
}

/// One training run with validation off, read back from its `summary.json`.
fn train(what: String, flags: &[String], dir: &Path) -> anyhow::Result<Run> {
    let mut args: Vec<OsString> = flags.iter().map(OsString::from).collect();
    args.extend(["--validation-episodes", "0", "--quiet", "--run-dir"].map(OsString::from));
    args.push(dir.into());
    let log = dir.with_extension("log");
    let job = Job { what, work: 0.0, args, log: log.clone(), stdout_to: None };
    if let Some(failure) = run_jobs(vec![job], 1, &ProgressBar::hidden(), &mut Tally::default())?.pop() {
        let stderr = std::fs::read_to_string(&log).unwrap_or_default();
        bail!("the run failed ({}): {}", failure.status, stderr.trim());
    }
    let summary =
        std::fs::read_to_string(dir.join("summary.json")).context("reading the run's summary.json")?;
    let run: Run = serde_json::from_str(&summary).context("reading the run's summary.json")?;
    std::fs::remove_dir_all(dir).with_context(|| format!("removing {}", dir.display()))?;
    Ok(run)
}

/// The revision of the checkout this binary was built from, as `git describe` gives it
/// now, or why there is none.
fn revision() -> String {
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"));
    let git = Command::new("git").arg("-C").arg(checkout).args(["describe", "--always", "--dirty"]).output();
    match git {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).trim().to_owned(),
        _ => "unknown (not run in a git checkout)".to_owned(),
    }
}

fn machine() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            let line = info.lines().find(|l| l.starts_with("model name"))?;
            Some(line.split_once(':')?.1.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".to_owned());
    Machine { cores: std::thread::available_parallelism().map_or(1, usize::from), cpu }
}

fn print_table(report: &Report) {
    let Machine { cores, cpu } = &report.machine;
    let budget = if report.quick { "quick budget" } else { "full budget" };
    let plan = if report.scaling { "the scaling grid" } else { "the system stages" };
    println!(
        "revision {}, {cores} cores ({cpu}), {plan}, {budget}, runs per stage: {}",
        report.revision, report.repeats
    );
    let mut table = Table::new();
    table.load_style(UTF8_FULL_CONDENSED);
    table.set_header([
        "stage",
        "env steps/s",
        "updates/s",
        "s per 300k env steps",
        "learner CPU share",
        "learner µs per update besides it",
        "target",
    ]);
    let cell = |s: Spread, digits: usize| {
        let unit = |v: f64| if v >= 1e5 { format!("{:.2} M", v / 1e6) } else { format!("{v:.digits$}") };
        format!("{} ({}–{})", unit(s.median), unit(s.min), unit(s.max))
    };
    for stage in &report.stages {
        table.add_row(vec![
            stage.name.to_owned(),
            cell(stage.env_steps_per_second, 0),
            cell(stage.updates_per_second, 0),
            stage.seconds_per_300k_env_steps.map_or_else(|| "–".to_owned(), |s| cell(s, 1)),
            stage.learner_cpu_share.map_or_else(|| "–".to_owned(), share),
            stage.besides_updates_us.map_or_else(|| "–".to_owned(), |s| cell(s, 1)),
            stage.target.unwrap_or("–").to_owned(),
        ]);
    }
    println!("{table}");
    println!("median (range) over the runs; each run's time is its learner's wall time from summary.json");
    for against in &report.distributed_over_single {
        println!(
            "distributed over single process, replay ratio 1, {}: {} (env steps/s, run for run)",
            counted(against.actors, "actor"),
            share(against.ratio)
        );
    }
    if let Some(ratio) = report.two_update_threads_over_one {
        println!(
            "single process on 2 update threads over 1, replay ratio 1: {} (env steps/s, run for run)",
            share(ratio)
        );
    }
}

/// A ratio's median and range, two decimals.
fn share(s: Spread) -> String {
    format!("{:.2} ({:.2}–{:.2})", s.median, s.min, s.max)
}

/// "1 actor", "4 actors".
fn counted(n: usize, thing: &str) -> String {
    format!("{n} {thing}{}", if n == 1 { "" } else { "s" })
}

/// The scaling grid drawn twice, as `DIR/scaling-actors-envs.{png,svg}` (env steps/s)
/// and `DIR/scaling-actors-envs-updates.{png,svg}`: one series per actor count over envs
/// per actor.
fn scaling_figures(report: &Report, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let series = |rate: &dyn Fn(&StageResult) -> Spread| -> anyhow::Result<Vec<Bars>> {
        SCALING_ACTORS
            .iter()
            .map(|&actors| {
                let values = SCALING_ENVS.iter().map(|&envs_per_actor| {
                    let cell = Cell { actors, envs_per_actor };
                    let stage = report.stages.iter().find(|s| s.grid == Some(cell));
                    let s = rate(stage.with_context(|| format!("no result for {cell:?}"))?);
                    Ok((envs_per_actor.to_string(), s.min, s.median, s.max))
                });
                Ok(Bars { label: counted(actors, "actor"), values: values.collect::<anyhow::Result<_>>()? })
            })
            .collect()
    };
    let machine = format!("{} ({})", report.machine.cpu, report.revision);
    let in_millions = |stage: &StageResult| {
        let s = stage.env_steps_per_second;
        Spread { median: s.median / 1e6, min: s.min / 1e6, max: s.max / 1e6 }
    };
    let (steps, updates) = (dir.join("scaling-actors-envs"), dir.join("scaling-actors-envs-updates"));
    report::figures::bars(
        &steps,
        &format!("MountainCar env steps at replay ratio 0, {machine}"),
        "envs per actor",
        "M env steps/s (median, range)",
        &series(&in_millions)?,
    )?;
    report::figures::bars(
        &updates,
        &format!("The learner's updates meanwhile, {machine}"),
        "envs per actor",
        "updates/s (median, range)",
        &series(&|stage| stage.updates_per_second)?,
    )?;
    Ok([steps, updates].iter().flat_map(|stem| report::figures::files(stem)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_other_round_runs_the_stages_backwards() {
        assert_eq!(round_order(3, 0), [0, 1, 2]);
        assert_eq!(round_order(3, 1), [2, 1, 0]);
        assert_eq!(round_order(3, 2), [0, 1, 2]);
        assert_eq!(round_order(0, 1), Vec::<usize>::new());
    }

    #[test]
    fn spreads_of_odd_and_even_counts() {
        let s = Spread::of(vec![3.0, 1.0, 2.0]);
        assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
        let s = Spread::of(vec![4.0, 1.0, 2.0, 3.0]);
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 4.0));
    }
}
