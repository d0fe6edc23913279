//! `launcher reproduce --quick`: the whole pipeline of the dissertation at a tiny budget.
//! Every table and figure of the report exists and is not empty, and every number of
//! its tables is the one in the CSV file it comes from.

use std::path::Path;
use std::process::Command;

use integration_tests::launcher_binary;

/// The report's table line that starts with these cells.
fn line<'a>(report: &'a str, cells: &[&str]) -> &'a str {
    let start = format!("| {} |", cells.join(" | "));
    report.lines().find(|l| l.starts_with(&start)).unwrap_or_else(|| panic!("no line starts with {start}"))
}

fn number(row: &report::Row, key: &str) -> Option<f64> {
    row.get(key).and_then(|v| v.parse().ok())
}

#[test]
fn the_quick_reproduction_writes_every_table_and_figure_from_its_csv_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let output = Command::new(launcher_binary())
        .args(["reproduce", "--quick", "--quiet", "--out"])
        .arg(out)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("the launcher runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    // One tally of training runs across all the experiments: its first line counts the
    // runs of every experiment, each of which says how many it has to do and how many it
    // copies from an earlier one (known only when it starts, so they leave the count then).
    let counted = |what: &str| -> usize {
        stderr
            .lines()
            .filter_map(|l| l.split_once(" runs (")?.1.split_once(')'))
            .flat_map(|(counts, _)| counts.split(", "))
            .filter_map(|count| count.strip_suffix(what)?.parse::<usize>().ok())
            .sum()
    };
    let (to_do, copied) = (counted(" to do"), counted(" copied from other experiments"));
    assert!(to_do > 20 && copied > 0, "{stderr}");
    assert!(stderr.contains(&format!("runs: 1 done, {} left, about ", to_do + copied - 1)), "{stderr}");
    assert!(stderr.contains(&format!("runs: {to_do} done, 0 left")), "{stderr}");
    let markdown = out.join("report/report.md");
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), markdown.to_str().unwrap());
    let report = std::fs::read_to_string(&markdown).unwrap();

    // The fidelity table: its count line counts its rows, and every row has a verdict.
    let fidelity =
        report.split("## Fidelity").nth(1).expect("a fidelity section").split("\n## ").next().unwrap();
    let (fidelity, best_agents) =
        fidelity.split_once("### With each seed's best agent").expect("a section of the best agents");
    // The final experiments average each run's last validated networks too.
    let (best_agents, averaged_agents) = best_agents
        .split_once("### With each seed's averaged agent")
        .expect("a section of the averaged agents, after the best agents'");
    let numbers = |line: &str| -> Vec<usize> {
        line.split(|c: char| !c.is_ascii_digit()).filter_map(|n| n.parse().ok()).collect()
    };
    // The rows of a section's table of published rows, not those of the table of readings
    // by agent (the quick experiments are SPEC's reading alone).
    fn table_rows(section: &str) -> Vec<&str> {
        section
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| published"))
            .filter(|l| !l.starts_with("| reading |") && !l.starts_with("| SPEC's reading |"))
            .collect()
    }
    let by_agent: Vec<usize> =
        numbers(fidelity.lines().find(|l| l.starts_with("| SPEC's reading |")).expect("readings by agent"));
    let counts =
        numbers(fidelity.lines().find_map(|l| l.strip_prefix("Fidelity: ")).expect("the count line"));
    let rows = table_rows(fidelity);
    assert_eq!(counts.len(), 4, "{fidelity}");
    assert_eq!((counts[0] + counts[1] + counts[2], counts[3]), (rows.len(), rows.len()), "{fidelity}");
    assert!(rows.len() > 40, "the quick tests measure every test row: {fidelity}");
    assert_eq!(by_agent[..4], counts[..], "the final agents' cell is the count line: {fidelity}");
    // The best and the averaged agents' counts cover the same rows; the rows each lists
    // are those whose verdict changed, as many as it says.
    for (column, agent, section) in [(1, "best", best_agents), (2, "averaged", averaged_agents)] {
        let prefix = format!("Fidelity with each seed's {agent} agent: ");
        let counts = numbers(section.lines().find_map(|l| l.strip_prefix(prefix.as_str())).unwrap());
        assert_eq!(counts[..3].iter().sum::<usize>(), rows.len(), "{section}");
        assert_eq!(by_agent[4 * column..4 * column + 4], counts[..], "{agent}'s cell: {fidelity}");
        let changed = section.split_once(" test rows measured, ").unwrap().1;
        let changed: usize = changed.split_once(' ').unwrap().0.parse().unwrap();
        assert_eq!(table_rows(section).len(), changed, "{section}");
    }
    // Every row has a verdict, and a row not reproduced says how it stands.
    let listed = table_rows(best_agents).into_iter().chain(table_rows(averaged_agents));
    for row in rows.iter().copied().chain(listed) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells.len(), 11, "{row}");
        let (verdict, standing) = (cells[8], cells[9]);
        assert!(["reproduced", "better", "worse", "differs"].contains(&verdict), "{row}");
        assert_eq!(standing.is_empty(), ["reproduced", "better"].contains(&verdict), "{row}");
    }
    let standing = numbers(
        fidelity
            .lines()
            .find_map(|l| l.strip_prefix("Of the ")?.contains(" rows not reproduced, ").then_some(l))
            .expect("how the rows not reproduced stand"),
    );
    assert_eq!(standing[0], counts[2], "{fidelity}");
    assert_eq!(standing[1..4].iter().sum::<usize>(), counts[2], "{fidelity}");
    // The best possible control, from the thermostat among final-tempreg's references.
    assert_eq!(rows.iter().filter(|r| r.contains("| final-tempreg/thermostat | reference, ")).count(), 3);
    let html = std::fs::read_to_string(out.join("report/report.html")).unwrap();
    assert!(html.contains("<table>"));

    // Every figure the report shows is there, as PNG and SVG.
    let figures: Vec<&str> =
        report.lines().filter_map(|l| l.strip_prefix("![")?.split_once("](")?.1.strip_suffix(')')).collect();
    assert!(
        figures.len() >= 6 + 7 + 7,
        "curves of each experiment and sweep, MountainCar buckets: {figures:?}"
    );
    for figure in &figures {
        for file in [figure.to_string(), figure.replace(".svg", ".png")] {
            let size = std::fs::metadata(out.join("report").join(&file)).map_or(0, |m| m.len());
            assert!(size > 1000, "{file} is missing or nearly empty");
        }
        assert!(html.contains(&format!("src=\"{figure}\"")), "{figure} is not in the HTML");
    }

    let experiments = report::find(out).unwrap();
    assert_eq!(experiments.len(), 6);
    for dir in &experiments {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.ends_with("-quick"), "{name}");
        let summary = report::read_csv(&dir.join("summary.csv")).unwrap();
        assert!(!summary.is_empty(), "{name}");
        for row in &summary {
            let label = &row["label"];
            let mountaincar = row["env"].starts_with("mountaincar");
            let text =
                line(&report, &[label, &row["env"], &row["algorithm"], &row["seeds"], &row["final_episode"]]);
            let spread = |key: &str, share| {
                report::with_spread(
                    number(row, &format!("final_{key}_mean")),
                    number(row, &format!("final_{key}_std")),
                    share,
                )
            };
            let expected = if mountaincar {
                [spread("mean_reward", false), spread("mcv1_score", false), spread("success_rate", true)]
            } else {
                [spread("mean_reward", false), spread("control_score", true), spread("preheat_score", true)]
            };
            for cell in expected {
                assert!(
                    !cell.is_empty() && text.contains(&format!("| {cell} |")),
                    "{name} {label}: {cell} not in {text}"
                );
            }
            assert!(Path::new(&dir.join(label).join("curve.csv")).exists());
        }
        let references_path = dir.join("references.csv");
        if name == "final-tempreg-quick" {
            let references = report::read_csv(&references_path).unwrap();
            assert_eq!(
                references.len(),
                9 * 6,
                "nine references (two thermostats and the planner on three rewards) on six scenarios"
            );
            for reference in references {
                let cells =
                    [&reference["policy"], &reference["env"], &reference["scenario"], &reference["episodes"]];
                let text = line(&report, &cells.map(String::as_str));
                let control = report::with_spread(
                    number(&reference, "control_score"),
                    number(&reference, "control_score_stderr"),
                    true,
                );
                assert!(text.contains(&format!("| {control} |")), "{name}: {control} not in {text}");
            }
        } else {
            assert!(!references_path.exists(), "{name} has no references");
        }
        let tests_path = dir.join("generalization.csv");
        if !tests_path.exists() {
            continue;
        }
        for test in report::read_csv(&tests_path).unwrap() {
            let text = line(&report, &[&test["label"], &test["scenario"]]);
            let cell = if test["env"].starts_with("mountaincar") {
                report::with_spread(number(&test, "mean_reward"), number(&test, "mean_reward_stderr"), false)
            } else {
                report::with_spread(
                    number(&test, "control_score"),
                    number(&test, "control_score_stderr"),
                    true,
                )
            };
            assert!(text.contains(&format!("| {cell} |")), "{name}: {cell} not in {text}");
        }
    }
}

/// Ctrl-C stops the whole reproduction, not only the experiment it lands in: the next
/// experiment never starts, and the exit says how to go on.
#[test]
fn an_interrupted_reproduction_starts_no_further_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let mut launcher =
        integration_tests::Running::start(&["reproduce", "--quick", "--quiet", "--jobs", "1", "--out", out]);
    let limit = std::time::Duration::from_secs(240);
    launcher.wait_for(limit, |line| line.starts_with("started ").then_some(()));
    launcher.interrupt();
    let (status, log) = launcher.finish(limit);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("interrupted; the same command goes on"), "{log}");
    let experiments: Vec<&str> = log.lines().filter(|l| l.starts_with("experiment ")).collect();
    assert_eq!(experiments.len(), 1, "{log}");
    assert!(experiments[0].starts_with("experiment algorithms-mountaincar-quick: "), "{log}");
}
