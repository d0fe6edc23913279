//! Across seeds: the validation curve of a configuration as the mean and the sample
//! standard deviation at each validation point, and its representative seed, the one
//! whose curve of mean rewards has the smallest mean squared distance to the mean curve
//! (the rule for the model kept for testing, docs/choices.md).

use std::path::Path;

use anyhow::Context;
use serde::Serialize;

use runtime::ValidationRow;

/// The metrics of a validation row, as named in `validation.csv`.
pub const METRICS: [&str; 5] =
    ["mean_reward", "mcv1_score", "success_rate", "control_score", "preheat_score"];

/// The metric `name` of `row`, when the row's env has it.
pub fn metric(row: &ValidationRow, name: &str) -> Option<f64> {
    match name {
        "mean_reward" => Some(row.mean_reward).filter(|r| r.is_finite()),
        "mcv1_score" => row.mcv1_score,
        "success_rate" => row.success_rate,
        "control_score" => row.control_score,
        "preheat_score" => row.preheat_score,
        _ => None,
    }
}

/// The mean of some values and their sample standard deviation (none for one value).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator).
    pub std: Option<f64>,
    /// How many values.
    pub n: usize,
}

impl Spread {
    /// The spread of `values`, none when there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let std =
            (n > 1).then(|| (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        Some(Self { mean, std, n })
    }
}

/// One validation point across seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Training episodes at the point, averaged over seeds (the same for all in one
    /// process; in the distributed mode a validation may start a few episodes late).
    pub episode: f64,
    /// The spread of each metric the env has, in the order of [`METRICS`].
    pub metrics: Vec<(&'static str, Spread)>,
}

/// A configuration's seeds taken together.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Aggregate {
    /// The seeds, in the order given.
    pub seeds: Vec<u64>,
    /// The curve over the validation points every seed reached.
    pub curve: Vec<CurvePoint>,
    /// The seed whose mean-reward curve is closest to the mean curve.
    pub representative: Option<u64>,
}

/// Aggregates the validation logs of `runs` (seed, rows).
pub fn aggregate(runs: &[(u64, Vec<ValidationRow>)]) -> Aggregate {
    let points = runs.iter().map(|(_, rows)| rows.len()).min().unwrap_or(0);
    let curve = (0..points)
        .map(|k| {
            let episodes: Vec<f64> = runs.iter().map(|(_, rows)| rows[k].episode as f64).collect();
            let metrics = METRICS
                .iter()
                .filter_map(|&name| {
                    let values: Vec<f64> =
                        runs.iter().filter_map(|(_, rows)| metric(&rows[k], name)).collect();
                    Some((name, Spread::of(&values)?))
                })
                .collect();
            CurvePoint { episode: Spread::of(&episodes).map_or(0.0, |s| s.mean), metrics }
        })
        .collect::<Vec<_>>();
    let mean_curve: Vec<Option<f64>> =
        curve.iter().map(|p| spread_of(p, "mean_reward").map(|s| s.mean)).collect();
    let distance = |rows: &[ValidationRow]| {
        let squares: Vec<f64> = mean_curve
            .iter()
            .zip(rows)
            .filter_map(|(mean, row)| Some((metric(row, "mean_reward")? - (*mean)?).powi(2)))
            .collect();
        Spread::of(&squares).map_or(f64::INFINITY, |s| s.mean)
    };
    let representative = runs
        .iter()
        .map(|(seed, rows)| (*seed, distance(rows)))
        .filter(|(_, d)| d.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(seed, _)| seed);
    Aggregate { seeds: runs.iter().map(|(seed, _)| *seed).collect(), curve, representative }
}

/// The spread of metric `name` at `point`.
pub fn spread_of(point: &CurvePoint, name: &str) -> Option<Spread> {
    point.metrics.iter().find(|(m, _)| *m == name).map(|(_, s)| *s)
}

/// A spread as two CSV cells, mean and standard deviation, empty where unknown.
pub fn cells(spread: Option<Spread>) -> [String; 2] {
    [
        spread.map_or_else(String::new, |s| s.mean.to_string()),
        spread.and_then(|s| s.std).map_or_else(String::new, |s| s.to_string()),
    ]
}

/// Reads a run's `validation.csv`.
///
/// # Errors
/// If it is missing or malformed.
pub fn read_validations(path: &Path) -> anyhow::Result<Vec<ValidationRow>> {
    let mut log = csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    log.deserialize().collect::<Result<_, _>>().with_context(|| format!("parsing {}", path.display()))
}

/// The training episode (counted from 1, in the order the learner received them) in
/// which a MountainCar run first reached the goal: the first episode shorter than the
/// `step_limit` in the run's `scalars.csv` (one that reaches the goal on the limit step
/// itself counts as not reaching it); `None` if none did.
///
/// # Errors
/// If the file is missing or malformed.
pub fn first_goal_episode(scalars: &Path, step_limit: u32) -> anyhow::Result<Option<u64>> {
    let mut log =
        csv::Reader::from_path(scalars).with_context(|| format!("reading {}", scalars.display()))?;
    let mut episode = 0;
    for row in log.records() {
        let row = row.with_context(|| format!("parsing {}", scalars.display()))?;
        if row.get(2) != Some("charts/episodic_length") {
            continue;
        }
        episode += 1;
        let length: f64 = row
            .get(3)
            .and_then(|v| v.parse().ok())
            .with_context(|| format!("{}: an episode length that is no number", scalars.display()))?;
        if length < f64::from(step_limit) {
            return Ok(Some(episode));
        }
    }
    Ok(None)
}

/// The curve as CSV: `episode`, `seeds`, then `METRIC_mean` and `METRIC_std` for each
/// metric the env has (an empty std where a point has one seed).
pub fn curve_csv(aggregate: &Aggregate) -> anyhow::Result<Vec<u8>> {
    let names: Vec<&str> =
        aggregate.curve.first().map_or_else(Vec::new, |p| p.metrics.iter().map(|(m, _)| *m).collect());
    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["episode".to_owned(), "seeds".to_owned()];
    header.extend(names.iter().flat_map(|m| [format!("{m}_mean"), format!("{m}_std")]));
    out.write_record(&header)?;
    for point in &aggregate.curve {
        let mut record = vec![point.episode.to_string(), aggregate.seeds.len().to_string()];
        for name in &names {
            record.extend(cells(spread_of(point, name)));
        }
        out.write_record(&record)?;
    }
    out.into_inner().context("writing the curve")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(episode: u64, reward: f64, success: f64) -> ValidationRow {
        ValidationRow {
            episode,
            env_steps: 0,
            updates: 0,
            epsilon: 0.0,
            wall_seconds: 0.0,
            mean_reward: reward,
            mean_reward_stderr: None,
            mcv1_score: Some(reward),
            success_rate: Some(success),
            control_score: None,
            preheat_score: None,
        }
    }

    #[test]
    fn the_first_goal_is_the_first_episode_under_the_step_limit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scalars.csv");
        let log = |lengths: &[u32]| {
            let mut text = String::from("wall_time,step,tag,value\n");
            for (k, length) in lengths.iter().enumerate() {
                text.push_str(&format!(
                    "1.0,{k},charts/episodic_return,-{length}\n1.0,{k},charts/episodic_length,{length}\n"
                ));
            }
            std::fs::write(&path, text).unwrap();
        };
        log(&[200, 200, 157, 200, 120]);
        assert_eq!(first_goal_episode(&path, 200).unwrap(), Some(3));
        log(&[200, 200]);
        assert_eq!(first_goal_episode(&path, 200).unwrap(), None);
        std::fs::write(&path, "wall_time,step,tag,value\n1.0,0,charts/episodic_length,long\n").unwrap();
        assert!(first_goal_episode(&path, 200).unwrap_err().to_string().contains("no number"));
    }

    #[test]
    fn spreads_are_the_mean_and_the_sample_deviation() {
        let s = Spread::of(&[1.0, 2.0, 3.0, 6.0]).unwrap();
        assert_eq!((s.mean, s.n), (3.0, 4));
        assert!((s.std.unwrap() - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(Spread::of(&[5.0]).unwrap().std, None);
        assert_eq!(Spread::of(&[]), None);
    }

    #[test]
    fn curves_cover_the_points_every_seed_reached_and_the_representative_is_nearest_the_mean() {
        let runs = vec![
            (1, vec![row(50, -200.0, 0.0), row(100, -150.0, 0.5), row(150, -120.0, 1.0)]),
            (2, vec![row(50, -180.0, 0.0), row(100, -140.0, 1.0)]),
            (3, vec![row(50, -100.0, 1.0), row(100, -100.0, 1.0)]),
        ];
        let result = aggregate(&runs);
        assert_eq!(result.curve.len(), 2);
        let first = &result.curve[0];
        assert_eq!(first.episode, 50.0);
        let reward = spread_of(first, "mean_reward").unwrap();
        assert!((reward.mean - (-160.0)).abs() < 1e-12 && reward.n == 3);
        assert!(spread_of(first, "control_score").is_none(), "MountainCar rows have no control score");
        // Mean curve (-160, -130): seed 1 is 40² and 20² away, seed 2 20² and 10², seed 3 60² and 30².
        assert_eq!(result.representative, Some(2));

        let text = String::from_utf8(curve_csv(&result).unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "episode,seeds,mean_reward_mean,mean_reward_std,mcv1_score_mean,mcv1_score_std,success_rate_mean,success_rate_std"
        );
        assert!(lines[1].starts_with("50,3,-160,"), "{text}");
        assert_eq!(lines.len(), 3);
    }
}
