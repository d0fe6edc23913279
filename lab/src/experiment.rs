//! An experiment (`launcher experiment FILE`): a grid of configurations × seeds, each a training run of
//! its own (this binary as a child process, single-process or distributed), as many at
//! once as there are cores; then each configuration's validation curve across seeds
//! (mean ± 1 standard deviation), its representative seed, and greedy tests of the
//! representative agents on the scenarios the file names.
//!
//! Resumable: a finished run or test is never redone, an interrupted run goes on from
//! its checkpoint (one that stopped before its first checkpoint starts again), so the
//! same command after a crash, a reboot or Ctrl-C picks up where it stopped.
//!
//! The output directory of an experiment `NAME`:
//!
//! ```text
//! NAME/experiment.toml                       the definition as run
//! NAME/LABEL/seed-S/                         a run directory; seed-S.toml its config, seed-S.log its stderr
//! NAME/LABEL/curve.csv                       the validation curve across seeds
//! NAME/LABEL/generalization/seed-R-SCENARIO.json   `eval --json` of the representative agent
//! NAME/LABEL/generalization/seed-R-SCENARIO.episodes.jsonl   six of its greedy episodes (`rollout`)
//! NAME/summary.csv, NAME/summary.json        per configuration: seeds, representative, final values
//! NAME/generalization.csv                    per configuration and scenario: the test's metrics
//! NAME/references.csv, NAME/references/      fixed policies on the same scenarios (`references`)
//! ```

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::aggregate::{self, Aggregate};
pub use crate::definition::{ConfigDefinition, Configuration, Definition, Generalization, Mode, Sweep};
use crate::finished::{FinishedRuns, RunState, copy_run, run_state};
use crate::pool::{Interrupted, Job, Tally, run_jobs};
use crate::references::{self, cells_of};
use report::Agent;
use runtime::{RunDir, TrainConfig, UsageError, private_file};

/// How experiments run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExperimentOptions {
    /// Directory that holds each experiment's directory.
    pub out: PathBuf,
    /// Runs at once (default: the number of cores).
    pub jobs: Option<usize>,
    /// Seeds per configuration, overriding the file's.
    pub seeds: Option<u64>,
    /// The same pipeline at a tiny budget (10 episodes, an eighth of the network width,
    /// at most 2 seeds and 20 test episodes), into NAME-quick.
    pub quick: bool,
    /// No progress bar.
    pub quiet: bool,
}
/// Sample episodes of each representative agent on each scenario, for the report's grids.
const SAMPLE_EPISODES: u64 = 6;
/// The tiny budget of `--quick`: the same pipeline, an eighth of the network width,
/// 10 episodes with a validation of 3 episodes every 5, and an averaged network (where
/// asked for) of as many of those validations as there are.
fn quick(config: &mut TrainConfig) {
    config.episodes = 10;
    config.validation_interval = 5;
    config.validation_episodes = 3;
    config.average_last = config.average_last.min(config.episodes / config.validation_interval);
    config.learner.hidden.iter_mut().for_each(|width| *width = (*width / 8).max(4));
}

/// What a run of an experiment needs.
enum Needed {
    /// Nothing: it finished here.
    Nothing,
    /// Nothing more: it finished in another experiment, and was copied from there.
    Copied(PathBuf),
    /// Training (or the rest of it).
    Training(Job),
}

/// What the run of `configuration` with `seed` needs; one that finished in another
/// experiment (`finished`) is copied here.
fn training_job(
    experiment: &Path,
    configuration: &Configuration,
    seed: u64,
    mode: Mode,
    validation_threads: usize,
    finished: &FinishedRuns,
) -> anyhow::Result<Needed> {
    let dir = experiment.join(&configuration.label);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let run = dir.join(format!("seed-{seed}"));
    let config_path = dir.join(format!("seed-{seed}.toml"));
    let config = TrainConfig { seed, ..configuration.config.clone() };
    let text = toml::to_string_pretty(&config).context("serialising a config")?;
    // Compared as configs, not as text: one written before a key existed reads the same.
    let earlier = std::fs::read_to_string(&config_path).ok().map(|text| {
        toml::from_str(&text).map_err(|e: toml::de::Error| e.to_string()).and_then(TrainConfig::from_table)
    });
    match earlier {
        Some(earlier) if earlier.as_ref() != Ok(&config) => Err(UsageError(format!(
            "{} differs from what the experiment file now says; the runs there are of another \
             definition: choose another --out, or remove {}",
            config_path.display(),
            dir.display()
        )))?,
        Some(_) => {}
        None => RunDir::open(&dir).write(&format!("seed-{seed}.toml"), text.as_bytes())?,
    }
    let mut args: Vec<OsString> = match run_state(&run) {
        RunState::Finished => return Ok(Needed::Nothing),
        RunState::Checkpointed => vec!["--resume".into(), run.clone().into()],
        state => {
            if state == RunState::Unfinished {
                // Nothing in it is worth keeping: no checkpoint was written.
                std::fs::remove_dir_all(&run).with_context(|| format!("removing {}", run.display()))?;
            }
            if let Some(twin) = finished.of(&config) {
                copy_run(twin, &run)?;
                return Ok(Needed::Copied(twin.to_owned()));
            }
            vec!["--config".into(), config_path.into(), "--run-dir".into(), run.clone().into()]
        }
    };
    args.push("--quiet".into());
    if mode == Mode::SingleProcess {
        // Runs side by side share the cores at validation points too.
        args.extend([
            "--single-process".into(),
            "--validation-threads".into(),
            validation_threads.to_string().into(),
        ]);
    }
    Ok(Needed::Training(Job {
        what: format!("{} seed {seed}", configuration.label),
        work: training_work(&configuration.config)?,
        args,
        log: dir.join(format!("seed-{seed}.log")),
        stdout_to: None,
    }))
}

/// One configuration's result, a row of `summary.csv`.
#[derive(Clone, Debug, Serialize)]
struct ConfigurationSummary {
    label: String,
    /// Where its runs are: see [`Configuration::runs_in`].
    #[serde(skip)]
    runs_in: String,
    env: String,
    algorithm: String,
    aggregate: Aggregate,
}

impl ConfigurationSummary {
    /// See [`Configuration::shares_runs`].
    fn shares_runs(&self) -> bool {
        self.runs_in != self.label
    }
}

/// The dissertation's experiments, the files of `experiments/`, built into the binary
/// so `launcher reproduce` runs from anywhere.
const DISSERTATION: [(&str, &str); 6] = [
    ("algorithms-mountaincar.toml", include_str!("../../experiments/algorithms-mountaincar.toml")),
    ("sweeps-mountaincar.toml", include_str!("../../experiments/sweeps-mountaincar.toml")),
    ("final-mountaincar.toml", include_str!("../../experiments/final-mountaincar.toml")),
    ("algorithms-tempreg.toml", include_str!("../../experiments/algorithms-tempreg.toml")),
    ("sweeps-tempreg.toml", include_str!("../../experiments/sweeps-tempreg.toml")),
    ("final-tempreg.toml", include_str!("../../experiments/final-tempreg.toml")),
];

/// Runs the experiment `file` defines; returns its directory.
///
/// # Errors
/// Usage errors before any work; failed runs after all the others ran.
pub fn run(file: &Path, options: &ExperimentOptions) -> anyhow::Result<PathBuf> {
    let definition = Definition::read(file)?;
    let mut tally = Tally::default();
    plan(&definition, options, &mut tally)?;
    run_definition(definition, options, &mut tally)
}

/// Runs every experiment of the dissertation, then writes their report; returns the
/// report's Markdown file.
///
/// # Errors
/// Usage errors before any work; the experiments that failed, after the report of the rest.
pub fn reproduce(options: &ExperimentOptions) -> anyhow::Result<PathBuf> {
    let definitions = DISSERTATION
        .iter()
        .map(|(file, text)| Definition::parse(text).map_err(|e| anyhow::anyhow!("experiments/{file}: {e}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let started = Instant::now();
    let mut tally = Tally::default();
    for definition in &definitions {
        plan(definition, options, &mut tally)?;
    }
    let mut failed = Vec::new();
    let mut done = Vec::new();
    let mut interrupted = None;
    for definition in definitions {
        let name = definition.name.clone();
        match run_definition(definition, options, &mut tally) {
            Ok(dir) => done.push(dir),
            // The signal is heard once: the next experiment would not hear it.
            Err(e) if e.is::<Interrupted>() => {
                interrupted = Some(e);
                break;
            }
            Err(e) => {
                eprintln!("experiment {name} failed: {e:#}");
                failed.push(name);
            }
        }
    }
    let experiments =
        done.iter().map(|dir| report::Experiment::read(dir)).collect::<anyhow::Result<Vec<_>>>()?;
    let written = report::write(&experiments, &options.out.join("report"))?;
    eprintln!("reproduced {} experiments in {:.0} s", experiments.len(), started.elapsed().as_secs_f64());
    if let Some(interrupted) = interrupted {
        return Err(interrupted);
    }
    if !failed.is_empty() {
        bail!("experiments that failed: {}; the same command goes on with them", failed.join(", "));
    }
    Ok(written.markdown)
}

/// Writes the report of the experiments in `dir` (one, or a directory of them) into
/// `out` (default: `dir/report`); returns the report's Markdown file.
///
/// # Errors
/// If the directory holds no experiment, or a file cannot be read or written.
pub fn report(dir: &Path, out: Option<&Path>) -> anyhow::Result<PathBuf> {
    let dirs = report::find(dir).map_err(|e| UsageError(format!("{e:#}")))?;
    let experiments =
        dirs.iter().map(|dir| report::Experiment::read(dir)).collect::<anyhow::Result<Vec<_>>>()?;
    let out = out.map_or_else(|| dir.join("report"), Path::to_path_buf);
    let written = report::write(&experiments, &out)?;
    eprintln!(
        "{}, {}",
        report::counted(experiments.len(), "experiment"),
        report::counted(written.figures.len(), "figure file")
    );
    Ok(written.markdown)
}

/// The definition as `args` adjust it (`--seeds`, `--quick`), its directory's name and
/// its configurations.
fn adjusted(
    mut definition: Definition,
    args: &ExperimentOptions,
) -> anyhow::Result<(Definition, String, Vec<Configuration>)> {
    if let Some(seeds) = args.seeds {
        definition.seeds = seeds;
    }
    let name = if args.quick { format!("{}-quick", definition.name) } else { definition.name.clone() };
    if args.quick {
        definition.seeds = definition.seeds.min(2);
        if let Some(g) = &mut definition.generalization {
            g.episodes = g.episodes.min(20);
        }
    }
    let mut configurations = definition.configurations().map_err(UsageError)?;
    if args.quick {
        configurations.iter_mut().for_each(|c| quick(&mut c.config));
    }
    Ok((definition, name, configurations))
}

/// Counts into `tally` the training runs of `definition` that have not finished, each
/// with its estimated cost ([`training_work`]); touches no file.
///
/// # Errors
/// A usage error for a definition that does not expand into configurations.
fn plan(definition: &Definition, args: &ExperimentOptions, tally: &mut Tally) -> anyhow::Result<()> {
    let (definition, name, configurations) = adjusted(definition.clone(), args)?;
    for configuration in configurations.iter().filter(|c| !c.shares_runs()) {
        for seed in 1..=definition.seeds {
            let run = args.out.join(&name).join(&configuration.label).join(format!("seed-{seed}"));
            if run_state(&run) != RunState::Finished {
                tally.plan(training_work(&configuration.config)?);
            }
        }
    }
    Ok(())
}

/// A training run's cost, estimated from above as the multiply-adds of its updates and
/// of its actors' forward passes: env steps (every episode at its time limit) × the
/// network's parameters × (5 passes of a batch per update × the replay ratio + 1).
fn training_work(config: &TrainConfig) -> anyhow::Result<f64> {
    let spec = config.validate()?;
    let steps = config.episodes as f64 * f64::from(spec.step_limit());
    let parameters = config.network_layout(&spec).parameter_count() as f64;
    Ok(steps * parameters * (5.0 * config.replay_ratio * config.learner.batch_size as f64 + 1.0))
}

/// Runs one experiment, counting its training runs into `tally` as they end; returns its
/// directory.
///
/// # Errors
/// Usage errors before any work; failed runs after all the others ran.
fn run_definition(
    definition: Definition,
    args: &ExperimentOptions,
    tally: &mut Tally,
) -> anyhow::Result<PathBuf> {
    let (definition, name, configurations) = adjusted(definition, args)?;
    let experiment = args.out.join(&name);
    std::fs::create_dir_all(&experiment).map_err(|e| {
        UsageError(format!("--out {}: cannot create {}: {e}", args.out.display(), experiment.display()))
    })?;
    // Held until this invocation ends: two runners on one directory would train the same
    // runs twice over each other's files.
    let lock =
        private_file().open(experiment.join(".lock")).context("creating the experiment's lock file")?;
    if lock.try_lock().is_err() {
        Err(UsageError(format!("another `launcher experiment` is running in {}", experiment.display())))?;
    }
    if let Ok(text) = std::fs::read_to_string(experiment.join("experiment.toml")) {
        let earlier: Definition =
            toml::from_str(&text).context("reading the experiment's earlier definition")?;
        if (earlier.mode, &earlier.generalization) != (definition.mode, &definition.generalization) {
            Err(UsageError(format!(
                "{} was made by a definition with another mode or other tests; choose another --out, \
                 or remove it",
                experiment.display()
            )))?;
        }
    }
    let dir = RunDir::open(&experiment);
    dir.write(
        "experiment.toml",
        toml::to_string_pretty(&definition).context("serialising the definition")?.as_bytes(),
    )?;
    let parallel = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let seeds: Vec<u64> = (1..=definition.seeds).collect();
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let validation_threads = (cores / parallel).max(1);
    runtime::signals::termination_requested();

    let finished = match definition.mode {
        Mode::SingleProcess => FinishedRuns::under(&args.out, &experiment),
        Mode::Distributed => FinishedRuns::default(),
    };
    let mut jobs = Vec::new();
    let mut copied = 0;
    for configuration in configurations.iter().filter(|c| !c.shares_runs()) {
        for &seed in &seeds {
            match training_job(
                &experiment,
                configuration,
                seed,
                definition.mode,
                validation_threads,
                &finished,
            )? {
                Needed::Nothing => {}
                Needed::Copied(from) => {
                    eprintln!(
                        "{} seed {seed}: copied from {} (the same config and seed)",
                        configuration.label,
                        from.display()
                    );
                    tally.unplan(training_work(&configuration.config)?);
                    copied += 1;
                }
                Needed::Training(job) => jobs.push(job),
            }
        }
    }
    let sharing = configurations.iter().filter(|c| c.shares_runs()).count();
    let runs = (configurations.len() - sharing) * seeds.len();
    let shared = match sharing {
        0 => String::new(),
        n => format!(
            ", {} with the config of an earlier one and its runs",
            report::counted(n, "configuration")
        ),
    };
    let copied = match copied {
        0 => String::new(),
        n => format!(", {n} copied from other experiments"),
    };
    eprintln!(
        "experiment {name}: {} × {}{shared} = {runs} runs ({} to do{copied}), {parallel} at a time, in {}",
        report::counted(configurations.len(), "configuration"),
        report::counted(seeds.len(), "seed"),
        jobs.len(),
        experiment.display()
    );
    let bar = progress_bar(jobs.len(), args.quiet);
    let mut failures = run_jobs(jobs, parallel, &bar, tally)?;
    bar.finish_and_clear();

    let mut summaries = Vec::new();
    for configuration in &configurations {
        let runs_dir = experiment.join(&configuration.runs_in);
        let finished: Vec<(u64, Vec<_>)> = seeds
            .iter()
            .filter(|&&seed| run_state(&runs_dir.join(format!("seed-{seed}"))) == RunState::Finished)
            .map(|&seed| {
                Ok((
                    seed,
                    aggregate::read_validations(
                        &runs_dir.join(format!("seed-{seed}")).join(RunDir::VALIDATION),
                    )?,
                ))
            })
            .collect::<anyhow::Result<_>>()?;
        let result = aggregate::aggregate(&finished);
        let dir = experiment.join(&configuration.label);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        RunDir::open(&dir).write("curve.csv", &aggregate::curve_csv(&result)?)?;
        summaries.push(ConfigurationSummary {
            label: configuration.label.clone(),
            runs_in: configuration.runs_in.clone(),
            env: configuration.config.env.name().to_owned(),
            algorithm: configuration.config.learner.algorithm_name(),
            aggregate: result,
        });
    }

    write_first_goals(&experiment, &configurations, &summaries)?;
    if let Some(generalization) = &definition.generalization {
        let mut tests = Vec::new();
        // Every finished seed's final and best agents are tested; the representative's
        // final agent also plays the sample episodes. A configuration that shares
        // another's runs shares its agents too, and gets copies of their tests once
        // they have run.
        for summary in summaries.iter().filter(|s| !s.shares_runs()) {
            let dir = experiment.join(&summary.label).join("generalization");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            for &seed in &summary.aggregate.seeds {
                let run = experiment.join(&summary.runs_in).join(format!("seed-{seed}"));
                for scenario in &generalization.scenarios {
                    if summary.aggregate.representative == Some(seed) {
                        let samples = dir.join(test_file(seed, scenario, "episodes.jsonl"));
                        if !up_to_date(&samples, &run.join(RunDir::MODEL)) {
                            let args: Vec<OsString> = vec![
                                "rollout".into(),
                                "--env".into(),
                                summary.env.clone().into(),
                                "--scenario".into(),
                                scenario.into(),
                                "--model".into(),
                                run.clone().into(),
                                "--episodes".into(),
                                SAMPLE_EPISODES.to_string().into(),
                            ];
                            tests.push(Job {
                                what: format!("{} seed {seed}: sample episodes on {scenario}", summary.label),
                                work: 0.0,
                                args,
                                log: dir.join(test_file(seed, scenario, "episodes.log")),
                                stdout_to: Some(samples),
                            });
                        }
                    }
                    for which in Agent::ALL {
                        let model = run.join(model_file(which));
                        let out = dir.join(test_file(seed, scenario, &which.extension("json")));
                        if !model.exists() || up_to_date(&out, &model) {
                            continue;
                        }
                        let args: Vec<OsString> = vec![
                            "eval".into(),
                            "--model".into(),
                            run.clone().into(),
                            "--which".into(),
                            which.name().into(),
                            "--scenario".into(),
                            scenario.into(),
                            "--episodes".into(),
                            generalization.episodes.to_string().into(),
                            "--threads".into(),
                            "1".into(),
                            "--json".into(),
                        ];
                        tests.push(Job {
                            what: format!(
                                "{} seed {seed}'s {} agent on {scenario}",
                                summary.label,
                                which.name()
                            ),
                            work: 0.0,
                            args,
                            log: dir.join(test_file(seed, scenario, &which.extension("log"))),
                            stdout_to: Some(out),
                        });
                    }
                }
            }
        }
        for reference in &definition.references {
            tests.extend(reference.jobs(&experiment, &generalization.scenarios, generalization.episodes)?);
        }
        let bar = progress_bar(tests.len(), args.quiet);
        failures.extend(run_jobs(tests, parallel, &bar, tally)?);
        bar.finish_and_clear();
        for summary in summaries.iter().filter(|s| s.shares_runs()) {
            let from = experiment.join(&summary.runs_in).join("generalization");
            let to = experiment.join(&summary.label).join("generalization");
            std::fs::create_dir_all(&to).with_context(|| format!("creating {}", to.display()))?;
            for &seed in &summary.aggregate.seeds {
                for scenario in &generalization.scenarios {
                    let mut files: Vec<String> = Agent::ALL
                        .iter()
                        .map(|which| test_file(seed, scenario, &which.extension("json")))
                        .collect();
                    files.push(test_file(seed, scenario, "episodes.jsonl"));
                    for file in files {
                        let source = from.join(&file);
                        if source.exists() {
                            std::fs::copy(&source, to.join(&file)).with_context(|| {
                                format!("copying {} into {}", source.display(), to.display())
                            })?;
                        }
                    }
                }
            }
        }
        write_generalization(&experiment, &summaries, generalization)?;
        references::write_csv(&experiment, &definition.references, &generalization.scenarios, &TEST_KEYS)?;
    }
    write_summary(&experiment, &definition, &summaries)?;
    if !failures.is_empty() {
        let failures: Vec<String> = failures.iter().map(ToString::to_string).collect();
        bail!("{} of the experiment's jobs failed: {}", failures.len(), failures.join("; "));
    }
    Ok(experiment)
}

fn progress_bar(jobs: usize, quiet: bool) -> ProgressBar {
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(jobs as u64) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} jobs")
            .expect("the template is valid")
            .progress_chars("=> "),
    );
    bar
}

/// `summary.json` (everything) and `summary.csv` (per configuration: seeds, the
/// representative, and each metric's mean and standard deviation at the last point).
fn write_summary(
    experiment: &Path,
    definition: &Definition,
    summaries: &[ConfigurationSummary],
) -> anyhow::Result<()> {
    let dir = RunDir::open(experiment);
    let json = serde_json::json!({
        "name": definition.name,
        "title": definition.title,
        "configurations": summaries,
    });
    dir.write("summary.json", serde_json::to_string_pretty(&json)?.as_bytes())?;
    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> =
        ["label", "env", "algorithm", "seeds", "representative_seed", "final_episode"]
            .map(str::to_owned)
            .to_vec();
    header.extend(
        aggregate::METRICS.iter().flat_map(|m| [format!("final_{m}_mean"), format!("final_{m}_std")]),
    );
    out.write_record(&header)?;
    for summary in summaries {
        let last = summary.aggregate.curve.last();
        let mut record = vec![
            summary.label.clone(),
            summary.env.clone(),
            summary.algorithm.clone(),
            summary.aggregate.seeds.len().to_string(),
            summary.aggregate.representative.map_or_else(String::new, |s| s.to_string()),
            last.map_or_else(String::new, |p| p.episode.to_string()),
        ];
        for name in aggregate::METRICS {
            record.extend(aggregate::cells(last.and_then(|p| aggregate::spread_of(p, name))));
        }
        out.write_record(&record)?;
    }
    dir.write("summary.csv", &out.into_inner().context("writing the summary")?)
}

/// The keys of an `eval --json` object that `generalization.csv` keeps, in its column order.
const TEST_KEYS: [&str; 16] = [
    "episodes",
    "mean_training_reward",
    "mean_reward",
    "mean_reward_stderr",
    "success_rate",
    "control_score",
    "control_score_stderr",
    "preheat_score",
    "preheat_score_stderr",
    "heater",
    "cooler",
    "window",
    "energy_per_step",
    "mean_training_reward_stderr",
    "preheat_score_1deg",
    "control_score_shown_target",
];

/// The metrics of the tests that `generalization-seeds.csv` spreads across seeds.
const SEED_TEST_KEYS: [&str; 10] = [
    "mean_reward",
    "success_rate",
    "control_score",
    "control_score_shown_target",
    "preheat_score",
    "preheat_score_1deg",
    "heater",
    "cooler",
    "window",
    "energy_per_step",
];

/// The name of a seed's test file on `scenario`, e.g. `seed-3-steep.json`; `kind` is the
/// extension (`json`, `best.json`, `log`, `episodes.jsonl`, ...).
fn test_file(seed: u64, scenario: &str, kind: &str) -> String {
    format!("seed-{seed}-{scenario}.{kind}")
}

/// `first-goal.csv` for the MountainCar configurations: per finished seed, the training
/// episode that first reached the goal ([`aggregate::first_goal_episode`]; empty if
/// none did) and the episodes trained.
fn write_first_goals(
    experiment: &Path,
    configurations: &[Configuration],
    summaries: &[ConfigurationSummary],
) -> anyhow::Result<()> {
    let mut out = csv::Writer::from_writer(Vec::new());
    out.write_record(["label", "env", "seed", "episodes", "first_goal_episode"])?;
    let mut rows = 0;
    for (configuration, summary) in configurations.iter().zip(summaries) {
        let spec = configuration.config.validate()?;
        if spec.id.family() != envs::Family::MountainCar {
            continue;
        }
        for &seed in &summary.aggregate.seeds {
            let run = experiment.join(&configuration.runs_in).join(format!("seed-{seed}"));
            let first = aggregate::first_goal_episode(&run.join(scalars::CSV), spec.step_limit())?;
            out.write_record([
                summary.label.clone(),
                summary.env.clone(),
                seed.to_string(),
                configuration.config.episodes.to_string(),
                first.map_or_else(String::new, |e| e.to_string()),
            ])?;
            rows += 1;
        }
    }
    if rows == 0 {
        return Ok(());
    }
    RunDir::open(experiment).write("first-goal.csv", &out.into_inner().context("writing the first goals")?)
}

/// The file in the run directory of the `agent` a test reads.
fn model_file(agent: Agent) -> &'static str {
    match agent {
        Agent::Final => RunDir::MODEL,
        Agent::Best => RunDir::BEST,
        Agent::Averaged => RunDir::AVERAGED,
    }
}

/// True when `output` exists and was written after `input` last changed (a run
/// retrained since its test has a newer model, and is tested again).
fn up_to_date(output: &Path, input: &Path) -> bool {
    let modified = |path: &Path| std::fs::metadata(path).and_then(|m| m.modified()).ok();
    matches!((modified(output), modified(input)), (Some(out), Some(input)) if out >= input)
}

/// `generalization.csv`: a row per configuration and scenario from its representative
/// agent's tests (the dissertation's protocol); `generalization-seeds.csv`: a row per
/// configuration, agent (final or best) and scenario with each metric's mean and
/// sample deviation across the seeds' tests.
fn write_generalization(
    experiment: &Path,
    summaries: &[ConfigurationSummary],
    generalization: &Generalization,
) -> anyhow::Result<()> {
    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["label".to_owned(), "env".to_owned(), "seed".to_owned(), "scenario".to_owned()];
    header.extend(TEST_KEYS.map(str::to_owned));
    out.write_record(&header)?;
    for summary in summaries {
        let Some(seed) = summary.aggregate.representative else { continue };
        for scenario in &generalization.scenarios {
            let path = experiment
                .join(&summary.label)
                .join("generalization")
                .join(test_file(seed, scenario, "json"));
            let Ok(text) = std::fs::read_to_string(&path) else { continue };
            let test: serde_json::Value =
                serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
            let mut record =
                vec![summary.label.clone(), summary.env.clone(), seed.to_string(), scenario.clone()];
            record.extend(cells_of(&test, &TEST_KEYS));
            out.write_record(&record)?;
        }
    }
    RunDir::open(experiment).write("generalization.csv", &out.into_inner().context("writing the tests")?)?;

    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = ["label", "env", "agent", "scenario", "seeds"].map(str::to_owned).to_vec();
    header.extend(SEED_TEST_KEYS.iter().flat_map(|key| [format!("{key}_mean"), format!("{key}_std")]));
    out.write_record(&header)?;
    for summary in summaries {
        for which in Agent::ALL {
            for scenario in &generalization.scenarios {
                let mut tests = Vec::new();
                for &seed in &summary.aggregate.seeds {
                    let path = experiment.join(&summary.label).join("generalization").join(test_file(
                        seed,
                        scenario,
                        &which.extension("json"),
                    ));
                    let Ok(text) = std::fs::read_to_string(&path) else { continue };
                    let test: serde_json::Value =
                        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
                    tests.push(test);
                }
                if tests.is_empty() {
                    continue;
                }
                let mut record = vec![
                    summary.label.clone(),
                    summary.env.clone(),
                    which.name().to_owned(),
                    scenario.clone(),
                    tests.len().to_string(),
                ];
                for key in SEED_TEST_KEYS {
                    let values: Vec<f64> = tests.iter().filter_map(|t| t[key].as_f64()).collect();
                    let spread = aggregate::Spread::of(&values);
                    record.push(spread.map_or_else(String::new, |s| s.mean.to_string()));
                    record.push(spread.and_then(|s| s.std).map_or_else(String::new, |s| s.to_string()));
                }
                out.write_record(&record)?;
            }
        }
    }
    RunDir::open(experiment)
        .write("generalization-seeds.csv", &out.into_inner().context("writing the tests across seeds")?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn definition(text: &str) -> Definition {
        toml::from_str(text).unwrap()
    }

    /// Every experiment file of the repository (the dissertation's and the issue's),
    /// whose names the report's tables and fidelity rows look for, parses and checks.
    #[test]
    fn every_experiment_file_of_the_repository_checks() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let definition = Definition::read(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            assert_eq!(Some(definition.name.as_str()), path.file_stem().and_then(|s| s.to_str()));
            names.push(definition.name);
        }
        for (file, _) in DISSERTATION {
            assert!(names.iter().any(|name| format!("{name}.toml") == file), "{file}");
        }
    }

    #[test]
    fn configs_and_sweeps_expand_into_checked_configurations() {
        let d = definition(
            r#"
            name = "x"
            title = "t"
            base = { env = "mountaincar-v1", preset = "mountaincar-base" }
            [[configs]]
            label = "dqn"
            set = { learner = { algorithm = "dqn" } }
            [[sweeps]]
            key = "learner.learning_rate"
            values = [0.001, 0.0001]
            [[sweeps]]
            key = "learner.loss"
            values = ["huber"]
            "#,
        );
        let grid = d.configurations().unwrap();
        let labels: Vec<&str> = grid.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["dqn", "learning_rate=0.001", "learning_rate=0.0001", "loss=huber"]);
        assert_eq!(grid[0].config.learner.algorithm(), Some(learner::Algorithm::Dqn));
        assert_eq!(grid[1].config.learner.learning_rate, 0.001);
        assert_eq!(grid[1].config.learner.batch_size, 128, "the base preset's value");
        assert_eq!(grid[3].config.learner.loss, learner::Loss::Huber);
        assert_eq!(d.seeds, 5);
    }

    /// The base preset's value in every sweep is one config: its first configuration
    /// makes the runs, the others share them.
    #[test]
    fn configurations_with_one_config_share_the_first_ones_runs() {
        let d = definition(
            r#"
            name = "x"
            title = "t"
            base = { env = "mountaincar-v1", preset = "mountaincar-base" }
            [[sweeps]]
            key = "learner.loss"
            values = ["huber", "mse"]
            [[sweeps]]
            key = "learner.batch_size"
            values = [64, 128]
            [[sweeps]]
            key = "learner.learning_rate"
            values = [0.0005]
            "#,
        );
        let grid = d.configurations().unwrap();
        let runs_in: Vec<(&str, &str)> =
            grid.iter().map(|c| (c.label.as_str(), c.runs_in.as_str())).collect();
        assert_eq!(
            runs_in,
            [
                ("loss=huber", "loss=huber"),
                ("loss=mse", "loss=mse"),
                ("batch_size=64", "batch_size=64"),
                ("batch_size=128", "loss=mse"),
                ("learning_rate=0.0005", "loss=mse"),
            ]
        );
        assert_eq!(grid.iter().filter(|c| c.shares_runs()).count(), 2);
    }

    #[test]
    fn bad_grids_are_refused_naming_the_configuration() {
        let refusal = |extra: &str| {
            let text = format!("name = \"x\"\ntitle = \"t\"\nbase = {{ env = \"mountaincar-v1\" }}\n{extra}");
            definition(&text).configurations().unwrap_err()
        };
        assert!(
            refusal("[[sweeps]]\nkey = \"learner.gamma\"\nvalues = [2.0]")
                .contains("configuration gamma=2.0: gamma must be in [0, 1]")
        );
        assert!(
            refusal("[[configs]]\nlabel = \"a\"\n[[configs]]\nlabel = \"a\"")
                .contains("names two configurations")
        );
        assert!(refusal("[[configs]]\nlabel = \"a/b\"").contains("must be letters"));
        assert!(
            refusal("[[configs]]\nlabel = \"a\"\nset = { learner = { algo = \"dqn\" } }").contains("algo")
        );
        assert!(refusal("[generalization]\nscenarios = [\"hot\"]").contains("unknown scenario 'hot'"));
    }

    /// References are checked with the rest of the file: they need scenarios, and each
    /// must resolve on them.
    #[test]
    fn references_are_checked_with_the_file() {
        let parse = |extra: &str| {
            Definition::parse(&format!(
                "name = \"x\"\ntitle = \"t\"\nbase = {{ env = \"tempreg-v4.1\" }}\n{extra}"
            ))
        };
        let reference = "[[references]]\npolicy = \"thermostat\"\nenv = \"tempreg-v4.0\"\n";
        let tests = "[generalization]\nscenarios = [\"hot\"]\n";
        assert!(
            parse(reference).unwrap_err().contains("references are tested on the [generalization] scenarios")
        );
        let definition = parse(&format!("{reference}{tests}")).unwrap();
        assert_eq!(definition.references[0].policy, "thermostat");
        let pump = reference.replace("thermostat", "energy-pump");
        assert!(parse(&format!("{pump}{tests}")).unwrap_err().contains("is a MountainCar policy"));
        let started = format!("{reference}inside_start = \"first-target\"\n{tests}");
        assert_eq!(parse(&started).unwrap().references[0].inside_start, Some(envs::InsideStart::FirstTarget));
        let misspelt = started.replace("first-target", "first_target");
        assert!(parse(&misspelt).unwrap_err().contains("first_target"));
    }

    #[test]
    fn run_states_follow_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        assert_eq!(run_state(&run), RunState::Absent);
        std::fs::create_dir(&run).unwrap();
        assert_eq!(run_state(&run), RunState::Unfinished);
        std::fs::write(run.join(RunDir::CHECKPOINT), "").unwrap();
        assert_eq!(run_state(&run), RunState::Checkpointed);
        std::fs::write(run.join(RunDir::MODEL), "").unwrap();
        std::fs::write(run.join(RunDir::SUMMARY), "").unwrap();
        assert_eq!(run_state(&run), RunState::Finished);
    }
}
