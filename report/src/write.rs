//! Writes the report of some experiments: `report.md`, `report.html` and `figures/`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::dissertation;
use crate::experiment::{Agent, Configuration, Experiment, Row};
use crate::figures::{self, Bars, Panel, Series};
use crate::format::{energy, with_spread};

/// What [`write`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The Markdown report.
    pub markdown: PathBuf,
    /// The same as HTML.
    pub html: PathBuf,
    /// Every figure file (PNG and SVG).
    pub figures: Vec<PathBuf>,
}

fn number(row: &Row, key: &str) -> Option<f64> {
    row.get(key).and_then(|v| v.parse().ok())
}

fn is_mountaincar(env: &str) -> bool {
    env.starts_with("mountaincar")
}

/// Writes the report of `experiments` into `out`.
///
/// # Errors
/// If a figure or file cannot be written.
pub fn write(experiments: &[Experiment], out: &Path) -> anyhow::Result<Written> {
    let figure_dir = out.join("figures");
    std::fs::create_dir_all(&figure_dir).with_context(|| format!("creating {}", figure_dir.display()))?;
    let mut md = String::from("# Reproduction report\n\n");
    md.push_str(
        "Each value is ours: the mean ± 1 standard deviation across seeds for training, the mean ± \
         standard error over the test episodes for the generalisation tests; the dissertation's \
         published value stands beside it where it gives one. Figures are SVG here and PNG beside \
         them; the CSV files they come from are in each experiment's directory.\n\n",
    );
    if let Some(fidelity) = crate::fidelity::section(experiments) {
        md.push_str(&fidelity);
    }
    let mut figures_written = Vec::new();
    for experiment in experiments {
        section(experiment, &figure_dir, &mut md, &mut figures_written)?;
    }
    if experiments.iter().any(|e| e.configurations.iter().any(|c| is_mountaincar(c.env()))) {
        let stem = figure_dir.join("mountaincar-terrain");
        figures::grid(
            &stem,
            "The MountainCar scenarios' tracks (Figure A.1)",
            "position",
            "height",
            &terrain(),
            4,
        )?;
        figures_written.extend(figures::files(&stem));
        md.push_str(concat!(
            "## The MountainCar tracks\n\n",
            "Height (the standard track's scale) over the position range of each scenario, ",
            "with the start range and the goal.\n\n",
            "![tracks](figures/mountaincar-terrain.svg)\n\n",
        ));
    }
    let markdown = out.join("report.md");
    std::fs::write(&markdown, &md).with_context(|| format!("writing {}", markdown.display()))?;
    let html = out.join("report.html");
    std::fs::write(&html, to_html(&md)).with_context(|| format!("writing {}", html.display()))?;
    Ok(Written { markdown, html, figures: figures_written })
}

fn section(
    experiment: &Experiment,
    figure_dir: &Path,
    md: &mut String,
    figures_written: &mut Vec<PathBuf>,
) -> anyhow::Result<()> {
    let name = &experiment.name;
    let seeds = experiment
        .configurations
        .iter()
        .filter_map(|c| c.summary.get("seeds")?.parse::<usize>().ok())
        .max()
        .unwrap_or(0);
    let _ = write!(
        md,
        "## {}\n\n`{name}` ({}): {}, {} each.\n\n",
        experiment.title,
        experiment.dir.display(),
        counted(experiment.configurations.len(), "configuration"),
        counted(seeds, "seed"),
    );
    // A figure per sweep key (labels `key=value`), one for the rest.
    let mut groups: Vec<(String, Vec<&Configuration>)> = Vec::new();
    for c in &experiment.configurations {
        let key = c.label.split_once('=').map_or("", |(k, _)| k).to_owned();
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, members)) => members.push(c),
            None => groups.push((key, vec![c])),
        }
    }
    for (key, members) in &groups {
        let stem_name =
            if key.is_empty() { format!("{name}-curves") } else { format!("{name}-curves-{key}") };
        let title =
            if key.is_empty() { experiment.title.clone() } else { format!("{}: {key}", experiment.title) };
        let series: Vec<Series> = members
            .iter()
            .map(|c| Series {
                label: c.label.clone(),
                points: c
                    .curve
                    .iter()
                    .filter_map(|p| {
                        Some((
                            number(p, "episode")?,
                            number(p, "mean_reward_mean")?,
                            number(p, "mean_reward_std"),
                        ))
                    })
                    .collect(),
            })
            .collect();
        let stem = figure_dir.join(&stem_name);
        figures::curves(&stem, &title, "validation return (mean of the greedy episodes)", &series)?;
        figures_written.extend(figures::files(&stem));
        let _ = writeln!(md, "![{title}](figures/{stem_name}.svg)\n");
    }
    training_table(experiment, md);
    if !experiment.first_goals.is_empty() {
        first_goal_table(experiment, md);
    }
    if !experiment.tests.is_empty() {
        tests_section(experiment, figure_dir, md, figures_written)?;
    }
    if !experiment.references.is_empty() {
        references_table(experiment, md);
    }
    Ok(())
}

/// The reference policies on each scenario (± standard error over their episodes), with
/// their return under the env's own reward.
fn references_table(experiment: &Experiment, md: &mut String) {
    let mountaincar = experiment.references.iter().all(|r| r.get("env").is_some_and(|e| is_mountaincar(e)));
    md.push_str("Reference policies (fixed, nothing trained), on the same scenarios (± standard error):\n\n");
    if mountaincar {
        md.push_str(
            "| policy | env | scenario | episodes | MCV1 score | success | return (env's reward) |\n\
             |---|---|---|---|---|---|---|\n",
        );
    } else {
        md.push_str(
            "| policy | env | scenario | episodes | control | preheating | preheating ±1° | heater | cooler | window | energy per step | return (env's reward) |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
    }
    for r in &experiment.references {
        let field = |k: &str| r.get(k).cloned().unwrap_or_default();
        let share = |k: &str| with_spread(number(r, k), number(r, &format!("{k}_stderr")), true);
        let _ = write!(
            md,
            "| {} | {} | {} | {} |",
            field("policy"),
            field("env"),
            field("scenario"),
            field("episodes")
        );
        if mountaincar {
            let score = with_spread(number(r, "mean_reward"), number(r, "mean_reward_stderr"), false);
            let _ = write!(md, " {score} | {} |", share("success_rate"));
        } else {
            for key in ["control_score", "preheat_score", "preheat_score_1deg", "heater", "cooler", "window"]
            {
                let _ = write!(md, " {} |", share(key));
            }
            let _ = write!(md, " {} |", energy(number(r, "energy_per_step"), None));
        }
        let training =
            with_spread(number(r, "mean_training_reward"), number(r, "mean_training_reward_stderr"), false);
        let _ = writeln!(md, " {training} |");
    }
    md.push('\n');
}

fn training_table(experiment: &Experiment, md: &mut String) {
    let mountaincar = experiment.configurations.iter().all(|c| is_mountaincar(c.env()));
    let sweeps = experiment.configurations.iter().any(|c| c.label.contains('='));
    let metrics: &[(&str, &str, bool)] = if mountaincar {
        &[
            ("mean_reward", "validation return", false),
            ("mcv1_score", "MCV1 score", false),
            ("success_rate", "success", true),
        ]
    } else {
        &[
            ("mean_reward", "validation return", false),
            ("control_score", "control", true),
            ("preheat_score", "preheating", true),
        ]
    };
    let _ = write!(
        md,
        "Training, at the last validation (mean ± std across seeds):\n\n| configuration | env | algorithm | seeds | episode |"
    );
    for (_, title, _) in metrics {
        let _ = write!(md, " {title} |");
    }
    md.push_str(" representative seed |");
    if sweeps {
        md.push_str(" dissertation's choice |");
    }
    md.push('\n');
    md.push_str(&"|---".repeat(5 + metrics.len() + 1 + usize::from(sweeps)));
    md.push_str("|\n");
    for c in &experiment.configurations {
        let s = &c.summary;
        let field = |k: &str| s.get(k).cloned().unwrap_or_default();
        let _ = write!(
            md,
            "| {} | {} | {} | {} | {} |",
            c.label,
            field("env"),
            field("algorithm"),
            field("seeds"),
            field("final_episode")
        );
        for (key, _, share) in metrics {
            let cell = with_spread(
                number(s, &format!("final_{key}_mean")),
                number(s, &format!("final_{key}_std")),
                *share,
            );
            let _ = write!(md, " {cell} |");
        }
        let _ = write!(md, " {} |", field("representative_seed"));
        if sweeps {
            let family = if is_mountaincar(c.env()) { "mountaincar" } else { "tempreg" };
            let _ = write!(md, " {} |", if dissertation::chosen(family, &c.label) { "✓" } else { "" });
        }
        md.push('\n');
    }
    md.push('\n');
}

/// Per configuration, when its seeds first reached the goal in training: how many did,
/// and the median, the quartiles and the range of their first-goal episodes.
fn first_goal_table(experiment: &Experiment, md: &mut String) {
    md.push_str(
        "First goal in training (the first training episode shorter than the step limit, counted from 1; \
         quartiles by the nearest rank, over the seeds that reached it):\n\n\
         | configuration | seeds | reached the goal | median episode | quartiles | earliest | latest |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for c in &experiment.configurations {
        let rows: Vec<_> =
            experiment.first_goals.iter().filter(|r| r.get("label") == Some(&c.label)).collect();
        let mut reached: Vec<u64> =
            rows.iter().filter_map(|r| r.get("first_goal_episode").and_then(|e| e.parse().ok())).collect();
        reached.sort_unstable();
        let rank = |q: f64| reached[((q * reached.len() as f64).ceil() as usize).clamp(1, reached.len()) - 1];
        let (median, quartiles, earliest, latest) = if reached.is_empty() {
            Default::default()
        } else {
            (
                rank(0.5).to_string(),
                format!("{}–{}", rank(0.25), rank(0.75)),
                reached[0].to_string(),
                reached[reached.len() - 1].to_string(),
            )
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {median} | {quartiles} | {earliest} | {latest} |",
            c.label,
            rows.len(),
            reached.len()
        );
    }
    md.push('\n');
}

fn tests_section(
    experiment: &Experiment,
    figure_dir: &Path,
    md: &mut String,
    figures_written: &mut Vec<PathBuf>,
) -> anyhow::Result<()> {
    let episodes = experiment.tests.first().and_then(|t| t.get("episodes")).cloned().unwrap_or_default();
    let _ = writeln!(
        md,
        "Generalisation: each configuration's representative agent, {episodes} greedy episodes per scenario (± standard error):\n"
    );
    let mountaincar = experiment.configurations.iter().all(|c| is_mountaincar(c.env()));
    if mountaincar {
        md.push_str(
            "| configuration | scenario | MCV1 score | success | dissertation |\n|---|---|---|---|---|\n",
        );
    } else {
        md.push_str(
            "| configuration | scenario | control | preheating | heater | cooler | window | energy per step | dissertation |\n\
             |---|---|---|---|---|---|---|---|---|\n",
        );
    }
    for t in &experiment.tests {
        let field = |k: &str| t.get(k).cloned().unwrap_or_default();
        let published = dissertation::published(&field("env"), &field("scenario")).unwrap_or_default();
        if mountaincar {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {published} |",
                field("label"),
                field("scenario"),
                with_spread(number(t, "mean_reward"), number(t, "mean_reward_stderr"), false),
                with_spread(number(t, "success_rate"), None, true),
            );
        } else {
            let share = |k: &str| with_spread(number(t, k), None, true);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {published} |",
                field("label"),
                field("scenario"),
                with_spread(number(t, "control_score"), number(t, "control_score_stderr"), true),
                with_spread(number(t, "preheat_score"), number(t, "preheat_score_stderr"), true),
                share("heater"),
                share("cooler"),
                share("window"),
                energy(number(t, "energy_per_step"), None),
            );
        }
    }
    md.push('\n');
    if !experiment.seed_tests.is_empty() {
        seed_tests_table(experiment, mountaincar, &episodes, md);
    }
    samples_section(experiment, figure_dir, md, figures_written)?;
    if mountaincar {
        for scenario in experiment.scenarios() {
            let bars: Vec<Bars> = experiment
                .configurations
                .iter()
                .filter_map(|c| {
                    let test = experiment.test_json(c, &scenario)?;
                    let buckets = test["buckets"].as_array()?;
                    let values = buckets
                        .iter()
                        .enumerate()
                        .map(|(k, b)| {
                            let low = b["start_low"].as_f64().unwrap_or(f64::NAN);
                            let high = b["start_high"].as_f64().unwrap_or(f64::NAN);
                            let mean = b["mean_reward"].as_f64().unwrap_or(f64::NAN);
                            let error = b["mean_reward_stderr"].as_f64().unwrap_or(0.0);
                            // The last bucket is closed (the start buckets of the dissertation's Figure 3.3).
                            let close = if k + 1 == buckets.len() { ']' } else { ')' };
                            (format!("[{low:.2}, {high:.2}{close}"), mean - error, mean, mean + error)
                        })
                        .collect();
                    Some(Bars { label: c.label.clone(), values })
                })
                .collect();
            if bars.is_empty() {
                continue;
            }
            let stem_name = format!("{}-buckets-{scenario}", experiment.name);
            let title = format!("{}: {scenario}, by start position", experiment.name);
            let stem = figure_dir.join(&stem_name);
            figures::bars(&stem, &title, "start position", "MCV1 score (minus the steps), ± s.e.", &bars)?;
            figures_written.extend(figures::files(&stem));
            let _ = writeln!(md, "![{title}](figures/{stem_name}.svg)\n");
        }
    }
    Ok(())
}

/// Every seed's final agent, the agent of its best validation and, where its runs
/// averaged, its averaged agent, on each scenario: each metric's mean ± standard
/// deviation across seeds. The control score at the target
/// the observation shows (docs/choices.md) gets a column where the CSV has it: older
/// experiments' files lack it.
fn seed_tests_table(experiment: &Experiment, mountaincar: bool, episodes: &str, md: &mut String) {
    let shown_target =
        experiment.seed_tests.iter().any(|t| t.contains_key("control_score_shown_target_mean"));
    let averaged = experiment
        .seed_tests
        .iter()
        .any(|t| t.get("agent").map(String::as_str) == Some(Agent::Averaged.name()));
    let agents = if averaged {
        "final (the network the run ended with), best (the network of its best validation) and \
         averaged (one network of the mean weights of its last validated networks, `average_last`)"
    } else {
        "final (the network the run ended with) and best (the network of its best validation)"
    };
    let _ = writeln!(
        md,
        "Every seed's agents, {agents}, {episodes} greedy episodes per scenario (mean ± std across seeds):\n"
    );
    if mountaincar {
        md.push_str(
            "| configuration | agent | scenario | seeds | MCV1 score | success | dissertation |\n|---|---|---|---|---|---|---|\n",
        );
    } else {
        let (extra, rule) = if shown_target { (" control at the shown target |", "---|") } else { ("", "") };
        let _ = writeln!(
            md,
            "| configuration | agent | scenario | seeds | control |{extra} preheating | preheating ±1° | heater | cooler | window | energy per step | dissertation |\n\
             |---|---|---|---|---|{rule}---|---|---|---|---|---|---|"
        );
    }
    for t in &experiment.seed_tests {
        let field = |k: &str| t.get(k).cloned().unwrap_or_default();
        let spread = |k: &str, share: bool| {
            with_spread(number(t, &format!("{k}_mean")), number(t, &format!("{k}_std")), share)
        };
        let published = dissertation::published(&field("env"), &field("scenario")).unwrap_or_default();
        let _ = write!(
            md,
            "| {} | {} | {} | {} |",
            field("label"),
            field("agent"),
            field("scenario"),
            field("seeds")
        );
        if mountaincar {
            let _ = writeln!(
                md,
                " {} | {} | {published} |",
                spread("mean_reward", false),
                spread("success_rate", true)
            );
        } else {
            let energy = energy(number(t, "energy_per_step_mean"), number(t, "energy_per_step_std"));
            let _ = write!(md, " {} |", spread("control_score", true));
            if shown_target {
                let _ = write!(md, " {} |", spread("control_score_shown_target", true));
            }
            let _ = writeln!(
                md,
                " {} | {} | {} | {} | {} | {energy} | {published} |",
                spread("preheat_score", true),
                spread("preheat_score_1deg", true),
                spread("heater", true),
                spread("cooler", true),
                spread("window", true),
            );
        }
    }
    md.push('\n');
}

/// Grids of each representative agent's sample episodes per scenario: the position over
/// time for MountainCar (Figure A.3), the inside, outside and target temperatures over
/// the day for the temperature task (Figures B.1 and B.3).
fn samples_section(
    experiment: &Experiment,
    figure_dir: &Path,
    md: &mut String,
    figures_written: &mut Vec<PathBuf>,
) -> anyhow::Result<()> {
    for c in &experiment.configurations {
        let mountaincar = is_mountaincar(c.env());
        for scenario in experiment.scenarios() {
            let Some(episodes) = experiment.sample_episodes(c, &scenario) else { continue };
            let panels: Vec<Panel> = episodes
                .iter()
                .enumerate()
                .map(|(k, steps)| {
                    let over_time = |index: usize, per_step: f64| -> Vec<(f64, f64)> {
                        steps.iter().enumerate().map(|(t, obs)| (t as f64 * per_step, obs[index])).collect()
                    };
                    let lines = if mountaincar {
                        vec![("position".to_owned(), over_time(0, 1.0))]
                    } else {
                        let hours = 5.0 / 60.0;
                        vec![
                            ("inside".to_owned(), over_time(0, hours)),
                            ("outside".to_owned(), over_time(1, hours)),
                            ("target".to_owned(), over_time(3, hours)),
                        ]
                    };
                    Panel { title: format!("episode {k} ({} steps)", steps.len() - 1), lines }
                })
                .collect();
            let stem_name = format!("{}-episodes-{}-{scenario}", experiment.name, c.label);
            let title =
                format!("{} (seed {}) on {scenario}", c.label, c.representative().unwrap_or_default());
            let stem = figure_dir.join(&stem_name);
            let (x, y) = if mountaincar { ("step", "position") } else { ("hour", "°C") };
            figures::grid(&stem, &title, x, y, &panels, 3)?;
            figures_written.extend(figures::files(&stem));
            let _ = writeln!(md, "![{title}](figures/{stem_name}.svg)\n");
        }
    }
    Ok(())
}

/// Each MountainCar scenario's track: the height whose slope the dynamics follow
/// (gravity · sin 3x, mirrored for the mirrored track), its start range and its goal.
fn terrain() -> Vec<Panel> {
    use envs::MountainCarScenario;
    use envs::mountain_car::Orientation;
    MountainCarScenario::ALL
        .iter()
        .map(|scenario| {
            let p = scenario.params();
            let scale = p.gravity / MountainCarScenario::Standard.params().gravity;
            let height = |x: f64| match p.orientation {
                Orientation::GoalRight => scale * (3.0 * x).sin(),
                Orientation::GoalLeft => scale * (3.0 * (1.0 - x)).sin(),
            };
            let along = |low: f64, high: f64| -> Vec<(f64, f64)> {
                (0..=200).map(|k| low + (high - low) * f64::from(k) / 200.0).map(|x| (x, height(x))).collect()
            };
            let goal = height(p.goal_position);
            Panel {
                title: scenario.name().to_owned(),
                lines: vec![
                    ("track".to_owned(), along(p.min_position, p.max_position)),
                    ("start range".to_owned(), along(p.start_low, p.start_high)),
                    ("goal".to_owned(), vec![(p.goal_position, goal), (p.goal_position, goal + 0.4)]),
                ],
            }
        })
        .collect()
}

fn to_html(markdown: &str) -> String {
    let parser = pulldown_cmark::Parser::new_ext(markdown, pulldown_cmark::Options::ENABLE_TABLES);
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, parser);
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Reproduction report</title>\n\
         <style>body{{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:.25em .6em}}\
         img{{max-width:100%}}</style></head>\n<body>\n{body}</body></html>\n"
    )
}

/// "1 seed", "5 seeds".
pub fn counted(count: usize, noun: &str) -> String {
    format!("{count} {noun}{}", if count == 1 { "" } else { "s" })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_agree_with_their_nouns() {
        assert_eq!(counted(1, "configuration"), "1 configuration");
        assert_eq!(counted(31, "configuration"), "31 configurations");
        assert_eq!(counted(0, "seed"), "0 seeds");
    }

    /// Eight seeds, two that never reached the goal: the median, quartiles and range of
    /// the six that did, by the nearest rank.
    #[test]
    fn first_goals_are_summarised_over_the_seeds_that_reached_it() {
        let row = |pairs: &[(&str, &str)]| -> Row {
            pairs.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect()
        };
        let first_goals = ["40", "", "310", "95", "", "120", "77", "500"]
            .iter()
            .enumerate()
            .map(|(k, e)| {
                row(&[("label", "spec"), ("seed", &(k + 1).to_string()), ("first_goal_episode", e)])
            })
            .collect();
        let configuration = Configuration { label: "spec".into(), summary: Row::new(), curve: Vec::new() };
        let experiment = Experiment {
            name: "x".into(),
            title: "x".into(),
            dir: PathBuf::new(),
            configurations: vec![configuration],
            tests: Vec::new(),
            seed_tests: Vec::new(),
            first_goals,
            references: Vec::new(),
        };
        let mut md = String::new();
        first_goal_table(&experiment, &mut md);
        // Reached: 40 77 95 120 310 500.
        assert!(md.contains("| spec | 8 | 6 | 95 | 77–310 | 40 | 500 |"), "{md}");
    }

    /// A reference's row shows its cells of `references.csv`, shares as percentages with
    /// their standard errors.
    #[test]
    fn references_show_their_csv_cells() {
        let reference: Row = [
            ("policy", "thermostat"),
            ("env", "tempreg-v4.1"),
            ("scenario", "switch-12"),
            ("episodes", "200"),
            ("control_score", "0.387"),
            ("control_score_stderr", "0.004"),
            ("preheat_score", "0.05"),
            ("preheat_score_1deg", "0.25"),
            ("heater", "0.3"),
            ("cooler", "0.31"),
            ("window", "0.1"),
            ("energy_per_step", "0.3"),
            ("mean_training_reward", "-650.25"),
            ("mean_training_reward_stderr", "3.5"),
        ]
        .iter()
        .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
        .collect();
        let experiment = Experiment {
            name: "x".into(),
            title: "x".into(),
            dir: PathBuf::new(),
            configurations: Vec::new(),
            tests: Vec::new(),
            seed_tests: Vec::new(),
            first_goals: Vec::new(),
            references: vec![reference],
        };
        let mut md = String::new();
        references_table(&experiment, &mut md);
        let row = "| thermostat | tempreg-v4.1 | switch-12 | 200 | 38.7% ± 0.4 | 5.0% | 25.0% | 30.0% | 31.0% | 10.0% | 0.300 | -650.2 ± 3.5 |";
        assert!(md.contains(row), "{md}");
    }

    /// The control score at the shown target gets its column where the seeds' CSV has it,
    /// and none in an older experiment's table.
    #[test]
    fn seed_tests_show_the_shown_target_column_where_the_csv_has_it() {
        let seed_test: Row = [
            ("label", "v4.1"),
            ("env", "tempreg-v4.1"),
            ("agent", "final"),
            ("scenario", "standard"),
            ("seeds", "5"),
            ("control_score_mean", "0.5"),
            ("control_score_std", "0.02"),
            ("control_score_shown_target_mean", "0.52"),
            ("control_score_shown_target_std", "0.03"),
            ("preheat_score_mean", "0.4"),
            ("preheat_score_std", "0.05"),
        ]
        .iter()
        .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
        .collect();
        let mut experiment = Experiment {
            name: "x".into(),
            title: "x".into(),
            dir: PathBuf::new(),
            configurations: Vec::new(),
            tests: Vec::new(),
            seed_tests: vec![seed_test],
            first_goals: Vec::new(),
            references: Vec::new(),
        };
        let mut md = String::new();
        seed_tests_table(&experiment, false, "1000", &mut md);
        assert!(md.contains("| control | control at the shown target | preheating |"), "{md}");
        assert!(
            md.contains("| v4.1 | final | standard | 5 | 50.0% ± 2.0 | 52.0% ± 3.0 | 40.0% ± 5.0 |"),
            "{md}"
        );
        let older = &mut experiment.seed_tests[0];
        older.remove("control_score_shown_target_mean");
        older.remove("control_score_shown_target_std");
        let mut md = String::new();
        seed_tests_table(&experiment, false, "1000", &mut md);
        assert!(
            md.contains("| control | preheating |") && md.contains("| 50.0% ± 2.0 | 40.0% ± 5.0 |"),
            "{md}"
        );
    }

    #[test]
    fn html_keeps_the_tables() {
        let html = to_html("| a | b |\n|---|---|\n| 1 | 2 |\n");
        assert!(html.contains("<table>") && html.contains("<td>2</td>"), "{html}");
    }
}
