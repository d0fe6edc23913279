//! The fidelity table: every published number of [`dissertation`] beside ours, read
//! from the experiments' CSV files, with a verdict: reproduced (within our spread across
//! seeds or the reading's margin), better or worse (docs/choices.md, Fidelity). Under
//! SPEC's reading, and under each other reading of the open points whose experiments
//! the report holds ([`READINGS_OF_OPEN_POINTS`]: the same experiments under a suffixed
//! name, e.g. `final-tempreg-raw`). Each row that is not reproduced says how it stands:
//! reproduced under another of those readings, or in an experiment that changes one
//! thing, or a cause measured apart, or open ([`crate::causes`]).

use std::fmt::Write as _;

use crate::causes::{CAUSES, Explanation};
use crate::dissertation::{self, At, Better, Choice, Reading};
use crate::experiment::{Agent, Experiment, Row};
use crate::format::{energy, with_spread};

/// Ours for one reading: a mean, its spread (the standard deviation across seeds, or a
/// single agent's standard error over its test episodes) and what the spread is of.
#[derive(Clone, Debug, PartialEq)]
pub struct Ours {
    /// The mean.
    pub mean: f64,
    /// The spread, where there is one.
    pub spread: Option<f64>,
    /// "5 seeds", or "seed 3 (± s.e.)" for a representative agent's test alone.
    pub of: String,
}

/// How a published number compares with ours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the larger of our spread and the reading's margin.
    Reproduced,
    /// Outside it, the better way.
    Better,
    /// Outside it, the worse way (or, for a description of behaviour, different).
    Worse,
}

impl Verdict {
    fn name(self, better: Better) -> &'static str {
        match (self, better) {
            (Self::Reproduced, _) => "reproduced",
            (Self::Better, _) => "better",
            (Self::Worse, Better::Neither) => "differs",
            (Self::Worse, _) => "worse",
        }
    }
}

/// The verdict on `reading` given `ours`.
pub fn verdict(reading: &Reading, ours: &Ours) -> Verdict {
    let difference = ours.mean - reading.value;
    if difference.abs() <= ours.spread.unwrap_or(0.0).max(reading.margin) + 1e-12 {
        return Verdict::Reproduced;
    }
    match reading.better {
        Better::Higher if difference > 0.0 => Verdict::Better,
        Better::Lower if difference < 0.0 => Verdict::Better,
        _ => Verdict::Worse,
    }
}

/// A reading of the dissertation's open points other than SPEC's whose experiments a
/// report may hold: they are named as SPEC's with `suffix` (docs/results' `final-*-raw`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpenPointReading {
    /// What the experiments' names end with.
    pub suffix: &'static str,
    /// What the reading is, for the report.
    pub name: &'static str,
    /// The same, in a few words, for a table cell.
    pub short: &'static str,
    /// What its experiments' reference controllers' names end with (`lab::Reference`'s
    /// name), where the reading changes what a fixed policy does and they are tested
    /// under it; empty where it does not, and its experiments test none.
    pub references: &'static str,
}

/// The other readings the fidelity section counts when their experiments are there.
pub const READINGS_OF_OPEN_POINTS: &[OpenPointReading] = &[
    OpenPointReading {
        suffix: "-raw",
        name: "raw observations (`observation_scaling = \"none\"`)",
        short: "raw observations",
        references: "",
    },
    OpenPointReading {
        suffix: "-first-target",
        name: "episodes started at their first target (`inside_start = \"first-target\"`)",
        short: "episodes started at their first target",
        references: "-first-target",
    },
    OpenPointReading {
        suffix: "-raw-first-target",
        name: "raw observations and episodes started at their first target",
        short: "raw observations and episodes started at their first target",
        references: "-first-target",
    },
];

/// The name a reference controller `policy` has in the experiments of the reading `suffix`.
fn reference_name(policy: &str, suffix: &str) -> String {
    let tail = READINGS_OF_OPEN_POINTS.iter().find(|r| r.suffix == suffix).map_or("", |r| r.references);
    format!("{policy}{tail}")
}

/// The experiment `name` with `suffix`, or its `--quick` twin, among `experiments`.
fn named<'a>(experiments: &'a [Experiment], name: &str, suffix: &str) -> Option<&'a Experiment> {
    let name = format!("{name}{suffix}");
    let quick = format!("{name}-quick");
    experiments.iter().find(|e| e.name == name || e.name == quick)
}

/// The row of `experiment`'s `generalization-seeds.csv` for its configuration `label`'s
/// `agent` networks on `scenario`, where every seed's were tested.
fn seed_tests<'a>(experiment: &'a Experiment, label: &str, scenario: &str, agent: Agent) -> Option<&'a Row> {
    experiment.seed_tests.iter().find(|r| {
        [("label", label), ("scenario", scenario), ("agent", agent.name())]
            .iter()
            .all(|(key, value)| r.get(*key).map(String::as_str) == Some(*value))
    })
}

/// Ours for `reading`, from the experiment it names with `suffix` ("" for SPEC's
/// reading; or that experiment's `--quick` twin) among `experiments`, its tests those of
/// `agent`; `None` where they do not have it.
pub fn ours(experiments: &[Experiment], reading: &Reading, suffix: &str, agent: Agent) -> Option<Ours> {
    let experiment = named(experiments, reading.experiment, suffix)?;
    let number = |row: &Row, key: &str| row.get(key).and_then(|v| v.parse::<f64>().ok());
    let metric = reading.metric;
    match reading.at {
        At::Test(scenario) => {
            let matches = |row: &Row| {
                row.get("label").map(String::as_str) == Some(reading.label)
                    && row.get("scenario").map(String::as_str) == Some(scenario)
            };
            if let Some(row) = seed_tests(experiment, reading.label, scenario, agent) {
                return Some(Ours {
                    mean: number(row, &format!("{metric}_mean"))?,
                    spread: number(row, &format!("{metric}_std")),
                    of: format!("{} seeds", row.get("seeds")?),
                });
            }
            // The representative's test is of its final network alone.
            if agent != Agent::Final {
                return None;
            }
            let row = experiment.tests.iter().find(|r| matches(r))?;
            Some(Ours {
                mean: number(row, metric)?,
                spread: number(row, &format!("{metric}_stderr")),
                of: format!("seed {} (± s.e.)", row.get("seed")?),
            })
        }
        At::Reference(scenario) => {
            let policy = reference_name(reading.label, suffix);
            let row = experiment.references.iter().find(|r| {
                [("policy", policy.as_str()), ("env", reading.env), ("scenario", scenario)]
                    .iter()
                    .all(|(key, value)| r.get(*key).map(String::as_str) == Some(*value))
            })?;
            Some(Ours {
                mean: number(row, metric)?,
                spread: number(row, &format!("{metric}_stderr")),
                of: format!("{} episodes (± s.e.)", row.get("episodes")?),
            })
        }
        At::Episode(_) | At::Peak | At::End => {
            let configuration = experiment.configurations.iter().find(|c| c.label == reading.label)?;
            let mean_of = |row: &Row| number(row, &format!("{metric}_mean"));
            let curve = &configuration.curve;
            let row = match reading.at {
                At::Episode(episode) => {
                    curve.iter().find(|r| number(r, "episode") == Some(f64::from(episode)))?
                }
                At::Peak => curve.iter().filter(|r| mean_of(r).is_some()).max_by(|a, b| {
                    mean_of(a)
                        .unwrap_or(f64::NEG_INFINITY)
                        .total_cmp(&mean_of(b).unwrap_or(f64::NEG_INFINITY))
                })?,
                _ => curve.last()?,
            };
            Some(Ours {
                mean: mean_of(row)?,
                spread: number(row, &format!("{metric}_std")),
                of: format!("{} seeds", row.get("seeds")?),
            })
        }
    }
}

/// Our side of a [`Choice`]: the sweep's configurations of its key at their last
/// validation (mean and standard deviation of the validation return across seeds).
#[derive(Clone, Debug, PartialEq)]
pub struct Swept {
    /// The value with the highest mean, and its mean and spread.
    pub best: (String, f64, f64),
    /// The published choice's mean and spread.
    pub chosen: (f64, f64),
    /// Seeds per configuration.
    pub seeds: String,
}

impl Swept {
    /// Reproduced when the published choice is within the best value's spread of it
    /// (the sweep cannot tell them apart), else it differs.
    pub fn verdict(&self) -> Verdict {
        let (_, best, spread) = &self.best;
        if best - self.chosen.0 <= spread + 1e-12 { Verdict::Reproduced } else { Verdict::Worse }
    }
}

/// Ours for `choice` among `experiments` (under the reading of `suffix`); `None` where
/// they do not have its sweep.
pub fn swept(experiments: &[Experiment], choice: &Choice, suffix: &str) -> Option<Swept> {
    let experiment = named(experiments, choice.experiment, suffix)?;
    let prefix = format!("{}=", choice.key);
    let number = |row: &crate::experiment::Row, key: &str| row.get(key).and_then(|v| v.parse::<f64>().ok());
    let values: Vec<(String, f64, f64, String)> = experiment
        .configurations
        .iter()
        .filter_map(|c| {
            let value = c.label.strip_prefix(&prefix)?;
            let row = &c.summary;
            Some((
                value.to_owned(),
                number(row, "final_mean_reward_mean")?,
                number(row, "final_mean_reward_std").unwrap_or(0.0),
                row.get("seeds")?.clone(),
            ))
        })
        .collect();
    let (_, chosen, chosen_spread, seeds) = values.iter().find(|(value, ..)| value == choice.value)?;
    let (best, mean, spread, _) = values.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    Some(Swept {
        best: (best.clone(), *mean, *spread),
        chosen: (*chosen, *chosen_spread),
        seeds: seeds.clone(),
    })
}

/// Every published reading: the tests', the best possible control, the figures'.
pub fn readings() -> impl Iterator<Item = &'static Reading> {
    dissertation::READINGS
        .iter()
        .chain(dissertation::REFERENCE_READINGS.iter())
        .chain(dissertation::FIGURE_READINGS.iter())
}

/// A published reading measured: ours for it and the verdict.
type MeasuredRow = (&'static Reading, Ours, Verdict);

/// The readings `experiments` measure under the open points' reading of `suffix`, with
/// the tests of `agent`, each with ours and the verdict.
fn measured(experiments: &[Experiment], suffix: &str, agent: Agent) -> Vec<MeasuredRow> {
    readings()
        .filter_map(|r| {
            let ours = ours(experiments, r, suffix, agent)?;
            let verdict = verdict(r, &ours);
            Some((r, ours, verdict))
        })
        .collect()
}

/// The choices `experiments` measure under the reading of `suffix`, with ours.
fn measured_choices(experiments: &[Experiment], suffix: &str) -> Vec<(&'static Choice, Swept)> {
    dissertation::CHOICES.iter().filter_map(|c| Some((c, swept(experiments, c, suffix)?))).collect()
}

/// `Fidelity…: R reproduced, B better, W worse of T published rows`.
fn count_line(label: &str, verdicts: &[Verdict]) -> String {
    let [reproduced, better, worse] = tally(verdicts);
    format!(
        "{label}: {reproduced} reproduced, {better} better, {worse} worse of {} published rows",
        verdicts.len()
    )
}

/// How many of `verdicts` are reproduced, better and worse.
fn tally(verdicts: &[Verdict]) -> [usize; 3] {
    [Verdict::Reproduced, Verdict::Better, Verdict::Worse]
        .map(|v| verdicts.iter().filter(|verdict| **verdict == v).count())
}

/// The counts of each reading of the open points the report measures with each agent
/// tested, a row per reading and a column per agent, so the nearest combination to the
/// dissertation's numbers shows at a glance; `None` where there is one cell only.
fn readings_by_agent(experiments: &[Experiment]) -> Option<String> {
    let readings = std::iter::once(("", "SPEC's reading"))
        .chain(READINGS_OF_OPEN_POINTS.iter().map(|r| (r.suffix, r.short)));
    let mut rows = Vec::new();
    for (suffix, name) in readings {
        let choices = measured_choices(experiments, suffix);
        let cells = Agent::ALL.map(|agent| {
            let measured = measured(experiments, suffix, agent);
            let tested = agent == Agent::Final || measured.iter().any(|(r, ..)| matches!(r.at, At::Test(_)));
            let verdicts = verdicts(&measured, &choices);
            (tested && !verdicts.is_empty()).then(|| {
                let [reproduced, better, worse] = tally(&verdicts);
                format!("{reproduced} / {better} / {worse} of {}", verdicts.len())
            })
        });
        if cells[0].is_some() {
            rows.push((name, cells));
        }
    }
    let filled = rows.iter().flat_map(|(_, cells)| cells).filter(|cell| cell.is_some()).count();
    if filled < 2 {
        return None;
    }
    let mut md = String::from(
        "Every reading with every agent tested, reproduced / better / worse of the rows measured (an \
         agent's column reads its tests, and the reading's other rows as its first column does):\n\n\
         | reading |",
    );
    for agent in Agent::ALL {
        let _ = write!(md, " {} agent |", agent.name());
    }
    let _ = writeln!(md, "\n|---|{}", "---|".repeat(Agent::ALL.len()));
    for (name, cells) in rows {
        let cells = cells.map(|cell| cell.unwrap_or_else(|| "not tested".into()));
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    Some(md)
}

/// The verdicts of `measured` and `choices`, in the table's order.
fn verdicts(measured: &[(&Reading, Ours, Verdict)], choices: &[(&Choice, Swept)]) -> Vec<Verdict> {
    measured.iter().map(|(_, _, v)| *v).chain(choices.iter().map(|(_, swept)| swept.verdict())).collect()
}

/// The rows of one table, measured under another reading or with other agents: a row
/// of the table is set beside the same reading there.
struct Elsewhere<'a> {
    /// What differs there, for a table cell.
    name: &'a str,
    rows: &'a [MeasuredRow],
    /// The parameter choices swept there.
    choices: &'a [(&'static Choice, Swept)],
}

/// How a row that is not reproduced stands, the better-settled first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Standing {
    /// Reproduced or better under another reading of the table, or in an experiment that
    /// changes one thing.
    Elsewhere,
    /// A cause measured apart.
    Measured,
    /// Neither.
    Open,
}

/// `value` (with `spread`) as the table shows the reading's metric.
fn shown(reading: &Reading, value: f64, spread: Option<f64>) -> String {
    match reading.metric {
        "energy_per_step" => energy(Some(value), spread),
        "mean_reward" => with_spread(Some(value), spread, false),
        _ => with_spread(Some(value), spread, true),
    }
}

/// How many of the single agents a test row's mean is taken over reproduce `reading` or
/// do better, each read with the reading's margin alone (the dissertation's figure is of one
/// agent): `(reaching, agents)` where every seed's agent was tested, from the experiment
/// `reading` names with `suffix`, its `agent` networks.
fn single_agents(
    experiments: &[Experiment],
    reading: &Reading,
    suffix: &str,
    agent: Agent,
) -> Option<(usize, usize)> {
    let At::Test(scenario) = reading.at else { return None };
    let experiment = named(experiments, reading.experiment, suffix)?;
    let seeds: usize = seed_tests(experiment, reading.label, scenario, agent)?.get("seeds")?.parse().ok()?;
    let tests = experiment.seed_test_jsons(reading.label, scenario, agent);
    let values: Vec<f64> = tests.iter().filter_map(|test| test[reading.metric].as_f64()).collect();
    if values.len() != seeds {
        return None;
    }
    let single = |mean| Ours { mean, spread: None, of: String::new() };
    let reaching = values.iter().filter(|&&v| verdict(reading, &single(v)) != Verdict::Worse).count();
    Some((reaching, seeds))
}

/// How much lower another reading's control or preheating on a temperature test's scenario
/// may be than the row's own agents' (or the published figure, where that is lower still)
/// before a figure it reproduces there no longer settles the row: the dissertation's ±2%
/// on its shares. An agent that preheats less uses less energy, and one that leaves the band
/// earlier preheats more; neither reproduces the published agent by doing less of the task.
const TRADED_TASK: f64 = 0.02;

/// The published figure of `metric` where `reading` is read (its experiment, configuration
/// and scenario), if the dissertation gives one.
fn published(reading: &Reading, metric: &str) -> Option<f64> {
    readings().find(|r| read_beside(r, reading, metric)).map(|r| r.value)
}

/// Whether `r` reads `metric` where `reading` is read (its experiment, configuration and
/// scenario or curve point).
fn read_beside(r: &Reading, reading: &Reading, metric: &str) -> bool {
    (r.experiment, r.label, r.at, r.metric) == (reading.experiment, reading.label, reading.at, metric)
}

/// The scores of the task a temperature test row's metric is a side of, other than the
/// metric itself: control and preheating (for a preheating row, control alone); none for
/// MountainCar's rows and the curves.
fn task_metrics(reading: &Reading) -> &'static [&'static str] {
    if !reading.env.starts_with("tempreg") || !matches!(reading.at, At::Test(_)) {
        return &[];
    }
    match reading.metric {
        "control_score" => &["preheat_score"],
        "preheat_score" | "preheat_score_1deg" => &["control_score"],
        _ => &["control_score", "preheat_score"],
    }
}

/// The last column of a row of `reading` that is not reproduced, in the table of the
/// reading `suffix` whose tests read `agent`, and how the row stands: the same reading
/// `elsewhere`, then each entry of [`CAUSES`] that speaks to it (a variant's tests read
/// the same `agent`, so a best agent's row is set beside best agents).
fn explain(
    reading: &'static Reading,
    suffix: &str,
    agent: Agent,
    elsewhere: &[Elsewhere<'_>],
    experiments: &[Experiment],
) -> (String, Standing) {
    let (mut parts, mut standing) = (Vec::new(), Standing::Open);
    // The published figure is one agent's: how many of the agents a mean is taken over reach it.
    let singles = |reading: &Reading, suffix: &str| {
        single_agents(experiments, reading, suffix, agent).map(|(reaching, agents)| {
            let how = if reading.better == Better::Neither { "" } else { " or better" };
            format!("single agents reproducing it{how}: {reaching} of {agents}")
        })
    };
    parts.extend(singles(reading, suffix));
    // The row's own agents' task scores, against which another reading's are weighed.
    let own = |metric: &'static str| ours(experiments, &Reading { metric, ..*reading }, suffix, agent);
    let mut beside = |verdict: Verdict,
                      ours: &Ours,
                      what: String,
                      task: &dyn Fn(&'static str) -> Option<f64>,
                      counted: bool| {
        let figure =
            format!("{} {what}: {}", verdict.name(reading.better), shown(reading, ours.mean, ours.spread));
        if verdict == Verdict::Worse {
            return figure;
        }
        if !counted {
            return format!("{figure} (an ablation, paid another reward: not counted)");
        }
        let traded = task_metrics(reading).iter().find_map(|&metric| {
            let (there, here) = (task(metric)?, own(metric)?.mean);
            // Where the row's agents score below the published figure, no lower than they do.
            let floor = published(reading, metric).map_or(here, |published| here.min(published));
            (there < floor - TRADED_TASK).then_some((metric, there, here))
        });
        match traded {
            Some((metric, there, here)) => format!(
                "{figure} (at {} {} there against {}: not counted)",
                metric.trim_end_matches("_score"),
                with_spread(Some(there), None, true),
                with_spread(Some(here), None, true)
            ),
            None => {
                standing = Standing::Elsewhere;
                figure
            }
        }
    };
    for other in elsewhere {
        if let Some((_, ours, verdict)) = other.rows.iter().find(|(r, ..)| std::ptr::eq(*r, reading)) {
            let task = |metric: &'static str| {
                other
                    .rows
                    .iter()
                    .find(|(r, ..)| read_beside(r, reading, metric))
                    .map(|(_, ours, _)| ours.mean)
            };
            parts.push(beside(*verdict, ours, format!("with {}", other.name), &task, true));
        }
    }
    let mut measured = false;
    for cause in CAUSES.iter().filter(|c| c.speaks_to(reading, suffix)) {
        let (experiment, label, metric, change, counted) = match cause.explanation {
            Explanation::Variant { experiment, label, metric, change } => {
                (experiment, label, metric, change, true)
            }
            Explanation::Ablation { experiment, label, change } => {
                (experiment, Some(label), None, change, false)
            }
            Explanation::Reference { experiment, policy, what } => {
                let At::Test(scenario) = reading.at else { continue };
                let reference =
                    Reading { experiment, label: policy, at: At::Reference(scenario), ..*reading };
                if let Some(scored) = ours(experiments, &reference, "", Agent::Final) {
                    let score = shown(reading, scored.mean, scored.spread);
                    parts.push(format!("{what} ({experiment} reference {policy}): {score}"));
                }
                continue;
            }
            Explanation::Measured(text) => {
                measured = true;
                parts.push(format!("measured: {text}"));
                continue;
            }
            Explanation::Open(text) => {
                parts.push(format!("open: {text}"));
                continue;
            }
        };
        let variant = Reading {
            experiment,
            label: label.unwrap_or(reading.label),
            metric: metric.unwrap_or(reading.metric),
            ..*reading
        };
        if let Some(ours) = ours(experiments, &variant, "", agent) {
            let what = format!("with {change} ({experiment}/{})", variant.label);
            let task = |metric: &'static str| {
                let reading = Reading { metric, ..variant };
                self::ours(experiments, &reading, "", agent).map(|ours| ours.mean)
            };
            let part = beside(verdict(&variant, &ours), &ours, what, &task, counted);
            parts.push(match singles(&variant, "") {
                Some(singles) => format!("{part} ({singles})"),
                None => part,
            });
        }
    }
    if measured {
        standing = standing.min(Standing::Measured);
    }
    if parts.is_empty() {
        parts.push("none measured yet".to_owned());
    }
    (parts.join("; "), standing)
}

/// A sweep's best value and the published choice, each with its mean and spread.
fn swept_figures(choice: &Choice, swept: &Swept) -> String {
    let (best, mean, spread) = &swept.best;
    format!(
        "best {best} ({}); {}: {}",
        with_spread(Some(*mean), Some(*spread), false),
        choice.value,
        with_spread(Some(swept.chosen.0), Some(swept.chosen.1), false)
    )
}

/// The last column of a parameter choice that is not reproduced, and how it stands: the
/// same sweep `elsewhere`, a choice reproduced there settling it as a test row is settled.
fn explain_choice(choice: &'static Choice, elsewhere: &[Elsewhere<'_>]) -> (String, Standing) {
    let mut standing = Standing::Open;
    let parts: Vec<String> = elsewhere
        .iter()
        .filter_map(|other| {
            let (_, swept) = other.choices.iter().find(|(c, _)| std::ptr::eq(*c, choice))?;
            let verdict = swept.verdict();
            if verdict != Verdict::Worse {
                standing = Standing::Elsewhere;
            }
            Some(format!(
                "{} with {}: {}",
                verdict.name(Better::Neither),
                other.name,
                swept_figures(choice, swept)
            ))
        })
        .collect();
    let why = if parts.is_empty() { "none measured yet".to_owned() } else { parts.join("; ") };
    (why, standing)
}

/// The table of `measured` (its tests read `agent`) and `choices`, its config column
/// naming the experiments with `suffix`, each reading not reproduced set beside
/// `elsewhere` and [`CAUSES`] ([`explain`]) and each parameter choice not reproduced
/// open; with how those rows stand.
fn table(
    measured: &[MeasuredRow],
    choices: &[(&'static Choice, Swept)],
    suffix: &str,
    agent: Agent,
    elsewhere: &[Elsewhere<'_>],
    experiments: &[Experiment],
) -> (String, Vec<Standing>) {
    let mut md = String::from(
        "| published | where | config | at | dissertation | ours | of | verdict | not reproduced: elsewhere, cause |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut standings = Vec::new();
    for (reading, ours, verdict) in measured {
        let at = match reading.at {
            At::Test(scenario) => format!("test, {scenario}"),
            At::Episode(episode) => format!("curve, episode {episode}"),
            At::Peak => "curve, peak".to_owned(),
            At::End => "curve, end".to_owned(),
            At::Reference(scenario) => format!("reference, {scenario}"),
        };
        let why = if *verdict == Verdict::Worse {
            let (why, standing) = explain(reading, suffix, agent, elsewhere, experiments);
            standings.push(standing);
            why
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {} {} | {} | {}{suffix}/{} | {at} | {} | {} | {} | {} | {why} |",
            reading.env,
            reading.metric,
            reading.source,
            reading.experiment,
            reading.label,
            shown(reading, reading.value, None),
            shown(reading, ours.mean, ours.spread),
            ours.of,
            verdict.name(reading.better)
        );
    }
    for (choice, swept) in choices {
        let why = if swept.verdict() == Verdict::Worse {
            let (why, standing) = explain_choice(choice, elsewhere);
            standings.push(standing);
            why
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {} {} chosen | {} | {}{suffix}/{}=… | choice, last validation | {} | {} | {} seeds | {} | {why} |",
            choice.env,
            choice.key,
            choice.source,
            choice.experiment,
            choice.key,
            choice.value,
            swept_figures(choice, swept),
            swept.seeds,
            swept.verdict().name(Better::Neither)
        );
    }
    md.push('\n');
    (md, standings)
}

/// How the rows not reproduced stand, in one sentence that names the other readings of
/// the table (`elsewhere`).
fn standing_line(standings: &[Standing], elsewhere: &[Elsewhere<'_>]) -> String {
    let count = |s: Standing| standings.iter().filter(|standing| **standing == s).count();
    let names: Vec<&str> = elsewhere.iter().map(|other| other.name).collect();
    let names = if names.is_empty() { String::new() } else { format!(" ({})", names.join(", ")) };
    format!(
        "Of the {} rows not reproduced, {} are reproduced or better under another reading here{names} or \
         in an experiment that changes one thing, {} have a cause measured apart and {} stay open (the \
         last column).\n",
        standings.len(),
        count(Standing::Elsewhere),
        count(Standing::Measured),
        count(Standing::Open)
    )
}

/// The test rows of each seed's `agent` under the reading of `suffix`.
fn agent_tests(experiments: &[Experiment], suffix: &str, agent: Agent) -> Vec<MeasuredRow> {
    measured(experiments, suffix, agent).into_iter().filter(|(r, ..)| matches!(r.at, At::Test(_))).collect()
}

/// The test rows of each of [`Agent::OTHERS`] under the reading of `suffix`, none where
/// that agent was not tested.
fn other_agents_tests(experiments: &[Experiment], suffix: &str) -> Vec<(Agent, Vec<MeasuredRow>)> {
    Agent::OTHERS
        .iter()
        .map(|&agent| (agent, agent_tests(experiments, suffix, agent)))
        .filter(|(_, rows)| !rows.is_empty())
        .collect()
}

/// A table's other agents' test rows (from [`other_agents_tests`]) as other readings of it.
fn other_agents_of<'a>(tests: &'a [(Agent, Vec<MeasuredRow>)]) -> impl Iterator<Item = Elsewhere<'a>> {
    tests.iter().map(|(agent, rows)| Elsewhere { name: agent.reading_name(), rows, choices: &[] })
}

/// The fidelity section of a report of `experiments`: its count line and a row per
/// reading they measure under SPEC's reading, then the same for each other reading of
/// the open points they hold, with the rows both measure compared; `None` if they
/// measure none.
pub fn section(experiments: &[Experiment]) -> Option<String> {
    let spec = measured(experiments, "", Agent::Final);
    let spec_choices = measured_choices(experiments, "");
    let others: Vec<_> = READINGS_OF_OPEN_POINTS
        .iter()
        .map(|other| {
            let measured = measured(experiments, other.suffix, Agent::Final);
            (other, measured, measured_choices(experiments, other.suffix))
        })
        .filter(|(_, measured, choices)| !measured.is_empty() || !choices.is_empty())
        .collect();
    if spec.is_empty() && spec_choices.is_empty() && others.is_empty() {
        return None;
    }
    let spec_agents = other_agents_tests(experiments, "");
    let mut elsewhere: Vec<Elsewhere<'_>> =
        others.iter().map(|(other, rows, choices)| Elsewhere { name: other.short, rows, choices }).collect();
    elsewhere.extend(other_agents_of(&spec_agents));
    let (spec_table, standings) = table(&spec, &spec_choices, "", Agent::Final, &elsewhere, experiments);
    let published = readings().count() + dissertation::CHOICES.len();
    let mut md = String::from("## Fidelity\n\n");
    let spec_measures = !spec.is_empty() || !spec_choices.is_empty();
    if spec_measures {
        let _ = writeln!(md, "{}", count_line("Fidelity", &verdicts(&spec, &spec_choices)));
    } else {
        // An experiment of another reading alone (`final-tempreg-raw`'s own report).
        md.push_str(
            "None of SPEC's reading's published rows is measured by the experiments of this report.\n",
        );
    }
    let unmeasured = published - spec.len() - spec_choices.len();
    let _ = writeln!(
        md,
        "\n(Of the dissertation's {} numbers, {unmeasured} are not measured by the experiments of this \
         report. \"Worse\" counts the component use and the parameter choices that differ; a row is \
         reproduced within the larger of our spread and its margin: the printed number's rounding, the \
         dissertation's ±2% on its temperature shares, 10 for a figure read in words, or 5 points for \
         a best possible control score it estimates in words; a parameter choice is reproduced when its sweep's last validation puts it within the best value's spread \
         of the best.)\n",
        published
    );
    if !spec_choices.is_empty() {
        let exact = spec_choices.iter().filter(|(choice, swept)| swept.best.0 == choice.value).count();
        let _ = writeln!(
            md,
            "Of the {} parameter choices measured, {exact} are also the value with the highest mean in our \
             sweep.\n",
            spec_choices.len()
        );
    }
    if let Some(by_agent) = readings_by_agent(experiments) {
        md.push_str(&by_agent);
        md.push('\n');
    }
    if spec_measures {
        md.push_str(&standing_line(&standings, &elsewhere));
        md.push('\n');
        md.push_str(&spec_table);
    }
    for (other, measured, choices) in &others {
        let _ = writeln!(md, "### With {}\n", other.name);
        let line = count_line(&format!("Fidelity with {}", other.name), &verdicts(measured, choices));
        let _ = writeln!(md, "{line}\n");
        let agents = other_agents_tests(experiments, other.suffix);
        let mut elsewhere = vec![Elsewhere { name: "SPEC's reading", rows: &spec, choices: &spec_choices }];
        elsewhere.extend(other_agents_of(&agents));
        let (other_table, standings) =
            table(measured, choices, other.suffix, Agent::Final, &elsewhere, experiments);
        let good = |v: &Verdict| *v != Verdict::Worse;
        let both: Vec<(bool, bool)> = measured
            .iter()
            .filter_map(|(reading, _, verdict)| {
                let (_, _, under_spec) = spec.iter().find(|(r, _, _)| std::ptr::eq(*r, *reading))?;
                Some((good(under_spec), good(verdict)))
            })
            .collect();
        if !both.is_empty() {
            let _ = writeln!(
                md,
                "Of the {} rows measured under both readings, SPEC's reproduces or betters {}, this one \
                 {}; the experiments are those above, named with `{}`.\n",
                both.len(),
                both.iter().filter(|(spec, _)| *spec).count(),
                both.iter().filter(|(_, other)| *other).count(),
                other.suffix
            );
        }
        md.push_str(&standing_line(&standings, &elsewhere));
        md.push('\n');
        md.push_str(&other_table);
    }
    for agent in Agent::OTHERS {
        other_agents(&mut md, experiments, agent, &spec, &spec_choices);
    }
    Some(md)
}

/// The count under SPEC's reading with each seed's `agent` tested instead of its final
/// one, and the test rows where the verdict changes; nothing where no such agent was
/// tested.
fn other_agents(
    md: &mut String,
    experiments: &[Experiment],
    agent: Agent,
    spec: &[MeasuredRow],
    choices: &[(&Choice, Swept)],
) {
    let rows = measured(experiments, "", agent);
    let tests =
        |measured: &[MeasuredRow]| measured.iter().filter(|(r, ..)| matches!(r.at, At::Test(_))).count();
    if tests(&rows) == 0 {
        return;
    }
    let name = agent.reading_name();
    let _ = writeln!(md, "### With {name}\n");
    let _ = writeln!(md, "{}\n", count_line(&format!("Fidelity with {name}"), &verdicts(&rows, choices)));
    let changed: Vec<_> = rows
        .iter()
        .filter(|(reading, _, verdict)| {
            spec.iter().any(|(r, _, under_final)| std::ptr::eq(*r, *reading) && under_final != verdict)
        })
        .cloned()
        .collect();
    let _ = writeln!(
        md,
        "The same rows, each test read from every seed's {} instead of the one its training ended \
         with: {} test rows measured, {} with another verdict, listed here; a test row of an \
         experiment that did not test these agents is not counted.\n",
        agent.described(),
        tests(&rows),
        changed.len()
    );
    md.push_str(&table(&changed, &[], "", agent, &[], experiments).0);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(value: f64, margin: f64, better: Better) -> Reading {
        Reading { value, margin, better, ..dissertation::READINGS[0] }
    }

    fn ours(mean: f64, spread: Option<f64>) -> Ours {
        Ours { mean, spread, of: "5 seeds".into() }
    }

    #[test]
    fn verdicts_take_the_larger_of_the_spread_and_the_margin() {
        let score = reading(-123.0, 0.5, Better::Higher);
        assert_eq!(verdict(&score, &ours(-125.0, Some(3.0))), Verdict::Reproduced);
        assert_eq!(verdict(&score, &ours(-123.4, None)), Verdict::Reproduced);
        assert_eq!(verdict(&score, &ours(-130.0, Some(3.0))), Verdict::Worse);
        assert_eq!(verdict(&score, &ours(-110.0, Some(3.0))), Verdict::Better);
        let energy = reading(0.34, 0.005, Better::Lower);
        assert_eq!(verdict(&energy, &ours(0.30, Some(0.01))), Verdict::Better);
        let window = reading(0.65, 0.02, Better::Neither);
        assert_eq!(verdict(&window, &ours(0.80, Some(0.01))), Verdict::Worse);
        assert_eq!(Verdict::Worse.name(Better::Neither), "differs");
    }

    /// Asserts that `text` holds each of `lines`, naming the first it lacks.
    fn assert_contains(text: &str, lines: &[&str]) {
        for line in lines {
            assert!(text.contains(line), "{line}\nnot in\n{text}");
        }
    }

    fn row(pairs: &[(&str, &str)]) -> Row {
        pairs.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect()
    }

    /// The fast-small test row of `label`'s final agents: five seeds, with these means.
    fn fast_small_seed_test(label: &str, energy: &str, control: &str, preheat: &str) -> Row {
        row(&[
            ("label", label),
            ("agent", "final"),
            ("scenario", "fast-small"),
            ("seeds", "5"),
            ("energy_per_step_mean", energy),
            ("energy_per_step_std", "0.04"),
            ("control_score_mean", control),
            ("control_score_std", "0.05"),
            ("preheat_score_mean", preheat),
            ("preheat_score_std", "0.05"),
        ])
    }

    /// The published test row of the final V4.1 agent on `scenario` for `metric`.
    fn final_v41_test(scenario: &str, metric: &str) -> &'static Reading {
        readings()
            .find(|r| {
                r.experiment == "final-tempreg"
                    && r.label == "v4.1"
                    && matches!(r.at, At::Test(at) if at == scenario)
                    && r.metric == metric
            })
            .unwrap()
    }

    /// An experiment of `name` whose configurations each have a one-point curve:
    /// (label, episode, mean validation return, its standard deviation across 5 seeds).
    fn curves_only(name: &str, points: &[(&str, &str, &str, &str)]) -> Experiment {
        let configurations = points
            .iter()
            .map(|&(label, episode, mean, std)| crate::Configuration {
                label: label.into(),
                summary: Row::new(),
                curve: vec![row(&[
                    ("episode", episode),
                    ("seeds", "5"),
                    ("mean_reward_mean", mean),
                    ("mean_reward_std", std),
                ])],
            })
            .collect();
        Experiment {
            name: name.into(),
            title: String::new(),
            dir: Default::default(),
            configurations,
            tests: Vec::new(),
            seed_tests: Vec::new(),
            first_goals: Vec::new(),
            references: Vec::new(),
        }
    }

    /// A row not reproduced is read again from the experiment an entry of [`CAUSES`]
    /// names, where it is there; a cause measured apart is quoted; with neither, the row
    /// says nothing was measured.
    #[test]
    fn a_row_not_reproduced_says_how_it_stands() {
        let peak = readings()
            .find(|r| r.experiment == "final-mountaincar" && r.label == "mcv1" && r.at == At::Peak)
            .unwrap();
        let variants =
            curves_only("variants-mcv1-final", &[("time-limit-terminal", "1450", "-108.7", "4.1")]);
        let (why, standing) = explain(peak, "", Agent::Final, &[], std::slice::from_ref(&variants));
        assert_eq!(
            why,
            "reproduced with a terminal time limit (variants-mcv1-final/time-limit-terminal): -108.7 ± 4.1"
        );
        assert_eq!(standing, Standing::Elsewhere);
        assert_eq!(
            explain(peak, "", Agent::Final, &[], &[]),
            ("none measured yet".to_owned(), Standing::Open)
        );
        let force = readings()
            .find(|r| r.label == "mcv1" && r.at == At::Test("force-0.05") && r.metric == "success_rate")
            .unwrap();
        let (why, standing) = explain(force, "-raw", Agent::Final, &[], &[variants]);
        assert!(why.starts_with("measured: every raw network pushes left at the velocity cap"), "{why}");
        assert_eq!(standing, Standing::Measured);
        let (why, standing) = explain(force, "", Agent::Final, &[], &[]);
        assert_eq!((why.as_str(), standing), ("none measured yet", Standing::Open));
    }

    /// An entry without a configuration of its own reads each row from the configuration
    /// of the row's name: Figure 4.1's four curves from the same four at the final preset.
    #[test]
    fn a_variant_of_the_whole_grid_reads_the_rows_own_configuration() {
        let final_preset = curves_only(
            "algorithms-tempreg-final-raw",
            &[("ddqn", "1500", "-116.0", "10.2"), ("dueling", "1500", "-109.8", "10.7")],
        );
        let dueling =
            readings().find(|r| r.experiment == "algorithms-tempreg" && r.label == "dueling").unwrap();
        let (why, standing) =
            explain(dueling, "-raw", Agent::Final, &[], std::slice::from_ref(&final_preset));
        assert!(
            why.starts_with(
                "reproduced with the final preset's parameters (algorithms-tempreg-final-raw/dueling): -109.8 ± 10.7; open: "
            ),
            "{why}"
        );
        assert_eq!(standing, Standing::Elsewhere);
        let (why, standing) = explain(dueling, "", Agent::Final, &[], &[final_preset]);
        assert!(why.starts_with("open: gap 1"), "SPEC's table changes two things there: {why}");
        assert_eq!(standing, Standing::Open);
    }

    /// An entry that reads the row in another metric column reads that column of the same
    /// agents' tests, and of the agents the row reads (final or best).
    #[test]
    fn a_variant_of_the_metric_reads_its_column_of_the_same_agents() {
        let seed_test = |agent: &str, control: &str, shown: &str| {
            row(&[
                ("label", "v4.1"),
                ("agent", agent),
                ("scenario", "standard"),
                ("seeds", "5"),
                ("control_score_mean", control),
                ("control_score_std", "0.009"),
                ("control_score_shown_target_mean", shown),
                ("control_score_shown_target_std", "0.01"),
            ])
        };
        let shown = Experiment {
            seed_tests: vec![seed_test("final", "0.545", "0.566"), seed_test("best", "0.55", "0.62")],
            ..curves_only("shown-target-tempreg-final-raw", &[])
        };
        let control = final_v41_test("standard", "control_score");
        let experiments = std::slice::from_ref(&shown);
        let (why, standing) = explain(control, "-raw", Agent::Final, &[], experiments);
        assert!(
            why.starts_with(
                "reproduced with control counted at the target the next observation shows \
                 (shown-target-tempreg-final-raw/v4.1): 56.6% ± 1.0; "
            ),
            "{why}"
        );
        assert_eq!(standing, Standing::Elsewhere);
        let (why, _) = explain(control, "-raw", Agent::Best, &[], experiments);
        assert!(
            why.contains("better with control counted at the target the next observation shows"),
            "{why}"
        );
        let (why, _) = explain(control, "", Agent::Final, &[], experiments);
        assert!(!why.contains("shown-target"), "SPEC's table reads its own experiment: {why}");
    }

    /// A figure another reading reproduces settles a temperature test row only where its
    /// agents do not do less of the task there: control and preheating no more than 2 points
    /// below the row's own agents' (or the published figure's, where that is lower).
    #[test]
    fn a_figure_reproduced_by_doing_less_of_the_task_does_not_settle_the_row() {
        let own = Experiment {
            seed_tests: vec![fast_small_seed_test("v4.1", "0.364", "0.462", "0.627")],
            ..curves_only("final-tempreg", &[])
        };
        let variant = |control: &str| Experiment {
            seed_tests: vec![fast_small_seed_test("v4.1", "0.205", control, "0.65")],
            ..curves_only("countdown-range-tempreg-final", &[])
        };
        let energy = final_v41_test("fast-small", "energy_per_step");
        let (why, standing) = explain(energy, "", Agent::Final, &[], &[own.clone(), variant("0.388")]);
        assert!(why.contains(": 0.205 ± 0.040 (at control 38.8% there against 46.2%: not counted)"), "{why}");
        // Not settled elsewhere: the row keeps its cause measured apart (what V4.1 asks there).
        assert_eq!(standing, Standing::Measured);
        // Within 2 points of the row's own control, it counts.
        let (why, standing) = explain(energy, "", Agent::Final, &[], &[own, variant("0.445")]);
        assert!(why.contains("reproduced with the countdown scaled over the seed's range"), "{why}");
        assert!(!why.contains("not counted"), "{why}");
        assert_eq!(standing, Standing::Elsewhere);
    }

    /// An ablation's agents were paid another reward than the row's: a figure of theirs that
    /// reproduces the row is shown beside it and never settles it.
    #[test]
    fn an_ablation_reproducing_a_row_does_not_settle_it() {
        let seed_test = |label, energy| fast_small_seed_test(label, energy, "0.462", "0.627");
        let own =
            Experiment { seed_tests: vec![seed_test("v4.1", "0.364")], ..curves_only("final-tempreg", &[]) };
        let ablation = Experiment {
            seed_tests: vec![seed_test("v4.1-without-bonus", "0.205")],
            ..curves_only("terms-tempreg-final", &[])
        };
        let energy = final_v41_test("fast-small", "energy_per_step");
        let (why, standing) = explain(energy, "", Agent::Final, &[], &[own, ablation]);
        assert!(
            why.contains(
                "reproduced with V4.1 without its +20 (terms-tempreg-final/v4.1-without-bonus): 0.205 ± 0.040 \
                 (an ablation, paid another reward: not counted)"
            ),
            "{why}"
        );
        assert_eq!(standing, Standing::Measured, "not settled elsewhere: its cause measured apart stands");
    }

    /// A temperature test row not reproduced shows what the planning reference scores on its
    /// env and scenario, read from `final-tempreg`'s references, and its standing stays
    /// what the agents' readings make it.
    #[test]
    fn a_test_row_shows_the_planners_score_without_counting_it() {
        let reference = |policy: &str, env: &str, scenario: &str, control: &str| {
            row(&[
                ("policy", policy),
                ("env", env),
                ("scenario", scenario),
                ("episodes", "1000"),
                ("control_score", control),
                ("control_score_stderr", "0.002"),
            ])
        };
        let references = Experiment {
            references: vec![
                reference("thermostat", "tempreg-v4.1", "standard", "0.661"),
                reference("planner", "tempreg-v4.1", "hot", "0.30"),
                reference("planner", "tempreg-v4.1", "standard", "0.656"),
                reference("planner", "tempreg-v4.0", "standard", "0.528"),
            ],
            ..curves_only("final-tempreg", &[])
        };
        // The hot climate's row: the other scenarios' have a cause measured apart as well.
        let control = final_v41_test("hot", "control_score");
        for suffix in ["", "-raw"] {
            let (why, standing) =
                explain(control, suffix, Agent::Final, &[], std::slice::from_ref(&references));
            assert!(
                why.starts_with("the reward planned from the observation (final-tempreg reference planner): 30.0% ± 0.2; open: gap 2"),
                "{why}"
            );
            assert_eq!(standing, Standing::Open);
        }
        let (why, _) = explain(control, "", Agent::Final, &[], &[]);
        assert!(!why.contains("planned"), "no references, no planner: {why}");
    }

    /// A best possible control row is the thermostat's, and under a reading that changes
    /// what a fixed policy does, the thermostat's tested under it (its references' names
    /// end as the reading says); a reading that does not test them again has none.
    #[test]
    fn a_best_possible_control_row_reads_the_readings_own_thermostat() {
        let best = &dissertation::REFERENCE_READINGS[0];
        let references = |name: &str, policies: &[(&str, &str)]| Experiment {
            references: policies
                .iter()
                .map(|&(policy, control)| {
                    row(&[
                        ("policy", policy),
                        ("env", best.env),
                        ("scenario", "switch-12"),
                        ("episodes", "1000"),
                        ("control_score", control),
                    ])
                })
                .collect(),
            ..curves_only(name, &[])
        };
        let both = [("thermostat", "0.391"), ("thermostat-first-target", "0.404")];
        let experiments = [
            references("final-tempreg", &both),
            references("final-tempreg-first-target", &both),
            references("final-tempreg-raw", &both[1..]),
        ];
        let control = |suffix| super::ours(&experiments, best, suffix, Agent::Final).map(|ours| ours.mean);
        assert_eq!(control(""), Some(0.391));
        assert_eq!(control("-first-target"), Some(0.404));
        assert_eq!(control("-raw"), None);
    }

    /// A test row not reproduced counts the single agents it is the mean of that reach the
    /// published figure, from each seed's test file of the row's networks, where every
    /// seed's is there; so does a variant's part.
    #[test]
    fn a_test_row_counts_its_single_agents_that_reach_the_figure() {
        let dir = tempfile::tempdir().unwrap();
        // Published: 0.21 with a margin of 0.005; lower is better.
        let experiment = |name: &str, label: &str, files: &[(&str, f64)], seeds: &str| {
            let tests = dir.path().join(name).join(label).join("generalization");
            std::fs::create_dir_all(&tests).unwrap();
            for (file, energy) in files {
                let json = serde_json::json!({ "energy_per_step": energy, "control_score": 0.5 });
                std::fs::write(tests.join(file), json.to_string()).unwrap();
            }
            let seed_test = |agent: &str| {
                row(&[
                    ("label", label),
                    ("agent", agent),
                    ("scenario", "fast-small"),
                    ("seeds", seeds),
                    ("energy_per_step_mean", "0.231"),
                    ("energy_per_step_std", "0.06"),
                ])
            };
            Experiment {
                dir: dir.path().join(name),
                seed_tests: vec![seed_test("final"), seed_test("best"), seed_test("averaged")],
                ..curves_only(name, &[])
            }
        };
        let tempreg = experiment(
            "final-tempreg",
            "v4.1",
            &[
                ("seed-1-fast-small.json", 0.213),
                ("seed-2-fast-small.json", 0.30),
                ("seed-10-fast-small.json", 0.18),
                ("seed-1-fast-small.best.json", 0.40),
                ("seed-1-fast-small.averaged.json", 0.20),
                ("seed-2-fast-small.averaged.json", 0.21),
                ("seed-3-fast-small.averaged.json", 0.25),
                ("seed-1-small-changes.json", 0.10),
            ],
            "3",
        );
        // The ten seeds' experiment, an entry of CAUSES beside the same rows.
        let seeds = experiment("seeds-tempreg-final", "spec", &[("seed-1-fast-small.json", 0.20)], "1");
        let energy = final_v41_test("fast-small", "energy_per_step");
        let experiments = [tempreg, seeds];
        let experiments = &experiments[..];
        let (why, _) = explain(energy, "", Agent::Final, &[], experiments);
        assert!(why.starts_with("single agents reproducing it or better: 2 of 3; "), "{why}");
        assert!(
            why.contains(
                "(seeds-tempreg-final/spec): 0.231 ± 0.060 (single agents reproducing it or better: 1 of 1)"
            ),
            "{why}"
        );
        // One best network's test alone is not every seed's: no count.
        let (why, _) = explain(energy, "", Agent::Best, &[], experiments);
        assert!(!why.contains("single agents"), "{why}");
        // The averaged networks' own files, every seed's.
        let (why, _) = explain(energy, "", Agent::Averaged, &[], experiments);
        assert!(why.starts_with("single agents reproducing it or better: 2 of 3; "), "{why}");
        let heater = readings()
            .find(|r| r.experiment == "final-tempreg" && r.label == "v4.1" && r.metric == "heater")
            .unwrap();
        let (why, _) = explain(heater, "", Agent::Final, &[], experiments);
        assert!(!why.contains("single agents"), "no seed row for this scenario and metric: {why}");
    }

    /// The table of every reading with every agent says which agents were not tested, and
    /// is left out where it would hold one count only.
    #[test]
    fn the_table_of_readings_by_agent_shows_the_agents_not_tested() {
        let steep = |agent: &str, mean: &str| {
            row(&[
                ("label", "mcv1"),
                ("agent", agent),
                ("scenario", "steep"),
                ("seeds", "5"),
                ("mean_reward_mean", mean),
                ("mean_reward_std", "2"),
            ])
        };
        let mut final_only = curves_only("final-mountaincar", &[]);
        final_only.seed_tests = vec![steep("final", "-150")];
        assert_eq!(readings_by_agent(std::slice::from_ref(&final_only)), None);
        let mut with_best = final_only.clone();
        with_best.seed_tests.push(steep("best", "-140"));
        let md = readings_by_agent(&[with_best]).unwrap();
        assert!(md.contains("| SPEC's reading | 0 / 0 / 1 of 1 | 1 / 0 / 0 of 1 | not tested |\n"), "{md}");
        assert!(!md.contains("raw observations"), "a reading nothing measures has no row: {md}");
    }

    /// An experiment with every seed's tests, one with the representative's only and a
    /// curve: each number of the section is the CSV cell it reads, and the count line
    /// counts the rows.
    #[test]
    fn the_section_reads_each_number_from_its_csv_cell() {
        let configuration = |label: &str, curve: Vec<Row>| crate::Configuration {
            label: label.into(),
            summary: Row::new(),
            curve,
        };
        let mountaincar = Experiment {
            name: "final-mountaincar".into(),
            title: String::new(),
            dir: Default::default(),
            configurations: vec![
                configuration("mcv1", Vec::new()),
                configuration(
                    "mcv2",
                    vec![
                        row(&[
                            ("episode", "50"),
                            ("seeds", "5"),
                            ("mean_reward_mean", "-170"),
                            ("mean_reward_std", "12"),
                        ]),
                        row(&[
                            ("episode", "100"),
                            ("seeds", "5"),
                            ("mean_reward_mean", "-140"),
                            ("mean_reward_std", "9"),
                        ]),
                    ],
                ),
            ],
            tests: vec![row(&[
                ("label", "mcv1"),
                ("seed", "3"),
                ("scenario", "standard"),
                ("mean_reward", "-122.5"),
                ("mean_reward_stderr", "0.7"),
                ("success_rate", "0.918"),
            ])],
            seed_tests: vec![
                row(&[
                    ("label", "mcv1"),
                    ("agent", "final"),
                    ("scenario", "steep"),
                    ("seeds", "5"),
                    ("mean_reward_mean", "-150.3"),
                    ("mean_reward_std", "4"),
                    ("success_rate_mean", "0.9"),
                    ("success_rate_std", "0.06"),
                ]),
                // The best agents: the score now within reach, the success the same verdict.
                row(&[
                    ("label", "mcv1"),
                    ("agent", "best"),
                    ("scenario", "steep"),
                    ("seeds", "5"),
                    ("mean_reward_mean", "-142"),
                    ("mean_reward_std", "4"),
                    ("success_rate_mean", "0.92"),
                    ("success_rate_std", "0.06"),
                ]),
                // The averaged agents: the score better than the paper's.
                row(&[
                    ("label", "mcv1"),
                    ("agent", "averaged"),
                    ("scenario", "steep"),
                    ("seeds", "5"),
                    ("mean_reward_mean", "-136"),
                    ("mean_reward_std", "1"),
                    ("success_rate_mean", "0.93"),
                    ("success_rate_std", "0.03"),
                ]),
            ],
            first_goals: Vec::new(),
            references: Vec::new(),
        };
        // The same experiment under raw observations, its steep score further from the
        // paper's, its best agents' near it.
        let mut raw = mountaincar.clone();
        raw.name = "final-mountaincar-raw".into();
        raw.seed_tests[0].insert("mean_reward_mean".into(), "-152".into());
        raw.seed_tests[1].insert("mean_reward_mean".into(), "-141".into());
        raw.seed_tests[2].insert("mean_reward_mean".into(), "-137".into());
        // A sweep: the published learning rate within the best one's spread, the
        // published batch size outside it.
        let swept = |label: &str, mean: &str, std: &str| crate::Configuration {
            label: label.into(),
            summary: row(&[("seeds", "5"), ("final_mean_reward_mean", mean), ("final_mean_reward_std", std)]),
            curve: Vec::new(),
        };
        let sweeps = Experiment {
            name: "sweeps-mountaincar".into(),
            configurations: vec![
                swept("learning_rate=0.001", "-120", "10"),
                swept("learning_rate=0.0005", "-126", "9"),
                swept("batch_size=512", "-140", "5"),
                swept("batch_size=256", "-120", "5"),
            ],
            tests: Vec::new(),
            seed_tests: Vec::new(),
            ..mountaincar.clone()
        };
        // The same sweeps with raw observations: now the batch size is within the best
        // one's spread and the learning rate outside it.
        let raw_sweeps = Experiment {
            name: "sweeps-mountaincar-raw".into(),
            configurations: vec![
                swept("learning_rate=0.001", "-118", "3"),
                swept("learning_rate=0.0005", "-126", "4"),
                swept("batch_size=512", "-121", "5"),
                swept("batch_size=256", "-120", "5"),
            ],
            ..sweeps.clone()
        };
        // The thermostat's control: within the estimate's margin on switch-12, not on switch-144.
        let reference = |scenario: &str, control: &str| {
            row(&[
                ("policy", "thermostat"),
                ("env", "tempreg-v4.1"),
                ("scenario", scenario),
                ("episodes", "200"),
                ("control_score", control),
                ("control_score_stderr", "0.004"),
            ])
        };
        let tempreg = Experiment {
            name: "final-tempreg".into(),
            configurations: Vec::new(),
            tests: Vec::new(),
            seed_tests: Vec::new(),
            references: vec![reference("switch-12", "0.387"), reference("switch-144", "0.88")],
            ..mountaincar.clone()
        };
        // Another reading's experiment alone: its table, and no count of SPEC's reading.
        let alone = section(std::slice::from_ref(&raw)).unwrap();
        assert!(alone.contains("None of SPEC's reading's published rows is measured"), "{alone}");
        assert!(!alone.contains("Fidelity: ") && !alone.contains("measured under both"), "{alone}");
        assert!(alone.contains("Fidelity with raw observations"), "{alone}");
        let md = section(&[mountaincar, raw, sweeps, raw_sweeps, tempreg]).unwrap();
        // mcv1 standard (score, success) from the representative's test; mcv1 steep (score,
        // success) from every seed's; the thermostat on two scenarios; mcv2's curve at 50
        // and 100 and its peak.
        assert!(md.contains("Fidelity: 4 reproduced, 1 better, 5 worse of 10 published rows"), "{md}");
        assert!(
            md.contains("Of the 2 parameter choices measured, 0 are also the value with the highest mean"),
            "{md}"
        );
        assert_contains(
            &md,
            &[
                "| mountaincar-v1 mean_reward | section 3.4 | final-mountaincar/mcv1 | test, standard | -123.0 | -122.5 ± 0.7 | seed 3 (± s.e.) | reproduced |",
                "| mountaincar-v1 success_rate | section 3.4 | final-mountaincar/mcv1 | test, standard | 100.0% | 91.8% | seed 3 (± s.e.) | worse |",
                "| mountaincar-v1 mean_reward | section 3.4 | final-mountaincar/mcv1 | test, steep | -139.0 | -150.3 ± 4.0 | 5 seeds | worse |",
                "| mountaincar-v1 success_rate | section 3.4 | final-mountaincar/mcv1 | test, steep | 95.5% | 90.0% ± 6.0 | 5 seeds | reproduced |",
                "| mountaincar-v2 mean_reward | section 3.3, Figure 3.2 | final-mountaincar/mcv2 | curve, episode 50 | -150.0 | -170.0 ± 12.0 | 5 seeds | worse |",
                "| mountaincar-v2 mean_reward | section 3.3, Figure 3.2 | final-mountaincar/mcv2 | curve, episode 100 | -190.0 | -140.0 ± 9.0 | 5 seeds | better |",
                "| tempreg-v4.1 control_score | section 4.5 | final-tempreg/thermostat | reference, switch-12 | 35.0% | 38.7% ± 0.4 | 200 episodes (± s.e.) | reproduced |",
                "| tempreg-v4.1 control_score | section 4.5 | final-tempreg/thermostat | reference, switch-144 | 95.0% | 88.0% ± 0.4 | 200 episodes (± s.e.) | differs |",
                "| mountaincar-v1 learning_rate chosen | section 3.3, Table 3.1 | sweeps-mountaincar/learning_rate=… | choice, last validation | 0.0005 | best 0.001 (-120.0 ± 10.0); 0.0005: -126.0 ± 9.0 | 5 seeds | reproduced |",
                "| mountaincar-v1 batch_size chosen | section 3.3, Table 3.1 | sweeps-mountaincar/batch_size=… | choice, last validation | 512 | best 256 (-120.0 ± 5.0); 512: -140.0 ± 5.0 | 5 seeds | differs |",
            ],
        );
        // Each row not reproduced says how it stands: the steep score is reproduced by the
        // best agents, the batch size under raw observations; nothing else measured speaks
        // to the rest.
        assert_contains(
            &md,
            &[
                "| mountaincar-v1 mean_reward | section 3.4 | final-mountaincar/mcv1 | test, steep | -139.0 | -150.3 ± 4.0 | 5 seeds | worse | worse with raw observations: -152.0 ± 4.0; reproduced with each seed's best agent: -142.0 ± 4.0; better with each seed's averaged agent: -136.0 ± 1.0 |",
                "| mountaincar-v1 success_rate | section 3.4 | final-mountaincar/mcv1 | test, standard | 100.0% | 91.8% | seed 3 (± s.e.) | worse | worse with raw observations: 91.8% |",
                "| 5 seeds | reproduced |  |",
                "| 95.0% | 88.0% ± 0.4 | 200 episodes (± s.e.) | differs | none measured yet |",
                "| 5 seeds | differs | reproduced with raw observations: best 256 (-120.0 ± 5.0); 512: -121.0 ± 5.0 |",
                "Of the 5 rows not reproduced, 2 are reproduced or better under another reading here (raw observations, each seed's best agent, each seed's averaged agent) or in an experiment that changes one thing, 0 have a cause measured apart and 3 stay open (the last column).",
            ],
        );
        // Every reading with every agent, in one table: raw observations' best and averaged
        // agents count its own tests.
        assert_contains(
            &md,
            &[
                "| reading | final agent | best agent | averaged agent |",
                "| SPEC's reading | 4 / 1 / 5 of 10 | 4 / 1 / 3 of 8 | 3 / 2 / 3 of 8 |",
                "| raw observations | 3 / 1 / 4 of 8 | 3 / 1 / 2 of 6 | 2 / 2 / 2 of 6 |",
            ],
        );
        let (md, averaged) = md.split_once("### With each seed's averaged agent").unwrap();
        assert_contains(
            averaged,
            &[
                "Fidelity with each seed's averaged agent: 3 reproduced, 2 better, 3 worse of 8 published rows",
                "network of the mean weights of its last validated networks (`averaged.bin`",
                "2 test rows measured, 1 with another verdict",
                "| mountaincar-v1 mean_reward | section 3.4 | final-mountaincar/mcv1 | test, steep | -139.0 | -136.0 ± 1.0 | 5 seeds | better |",
            ],
        );
        let (md, best) = md.split_once("### With each seed's best agent").unwrap();
        // Under the best agents the representative-only rows (mcv1 standard) are not
        // measured: the two steep rows, the curves and the references are.
        assert_contains(
            best,
            &[
                "Fidelity with each seed's best agent: 4 reproduced, 1 better, 3 worse of 8 published rows",
                "2 test rows measured, 1 with another verdict",
                "| mountaincar-v1 mean_reward | section 3.4 | final-mountaincar/mcv1 | test, steep | -139.0 | -142.0 ± 4.0 | 5 seeds | reproduced |",
            ],
        );
        assert!(!best.contains("| test, standard |"), "{best}");
        let (spec, raw) = md.split_once("### With raw observations").unwrap();
        assert!(!spec.contains("final-mountaincar-raw/"), "{spec}");
        assert_contains(
            raw,
            &[
                "Fidelity with raw observations (`observation_scaling = \"none\"`): 3 reproduced, 1 better, 4 worse of 8 published rows",
                "Of the 6 rows measured under both readings, SPEC's reproduces or betters 3, this one 3;",
                // This table's own best agents are another reading of it, as SPEC's are of SPEC's.
                "| mountaincar-v1 mean_reward | section 3.4 | final-mountaincar-raw/mcv1 | test, steep | -139.0 | -152.0 ± 4.0 | 5 seeds | worse | worse with SPEC's reading: -150.3 ± 4.0; reproduced with each seed's best agent: -141.0 ± 4.0; better with each seed's averaged agent: -137.0 ± 1.0 |",
                // A parameter choice is set beside the same sweep under SPEC's reading.
                "| mountaincar-v1 learning_rate chosen | section 3.3, Table 3.1 | sweeps-mountaincar-raw/learning_rate=… | choice, last validation | 0.0005 | best 0.001 (-118.0 ± 3.0); 0.0005: -126.0 ± 4.0 | 5 seeds | differs | reproduced with SPEC's reading: best 0.001 (-120.0 ± 10.0); 0.0005: -126.0 ± 9.0 |",
                "Of the 4 rows not reproduced, 2 are reproduced or better under another reading here (SPEC's reading, each seed's best agent, each seed's averaged agent) or in an experiment that changes one thing, 0 have a cause measured apart and 2 stay open (the last column).",
            ],
        );
        assert!(section(&[]).is_none());
    }
}
