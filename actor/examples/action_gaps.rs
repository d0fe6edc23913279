//! How far apart the planner's action values are on its own states: how precisely a
//! network fitted to values must fit them to choose as the planner does
//! (docs/results/README.md, "Can the network hold the planner's policy").
//!
//!     cargo run --release -p actor --example action_gaps [EPISODES] [GAMMA...] [START]
//!
//! For V4.1 and V4.0 on the standard scenario and each discount the planner plans with
//! (SPEC's 0.99 unless GAMMAs are given), the planner's episodes (seed 0), started inside
//! as START says (an `inside_start` name; SPEC's uniform draw unless given): the share of
//! steps whose best action beats the second best by less than each threshold, at the step
//! whose countdown shows 1 (where V4.1 pays its +20) and at the others, the median of those
//! gaps, and the spread of the best value across states.

use actor::{Planner, UniformRandom, demonstrate};
use envs::tempreg::{ACTIONS, OBS_COUNTDOWN, OBSERVATION_LEN};
use envs::{EnvId, EnvSpec, InsideStart, Reading};

fn main() {
    let episodes = std::env::args().nth(1).map_or(200, |n| n.parse().expect("EPISODES: a whole number"));
    let (starts, gammas): (Vec<String>, Vec<String>) =
        std::env::args().skip(2).partition(|arg| InsideStart::ALL.iter().any(|s| s.name() == arg));
    let inside_start = starts.last().map_or(InsideStart::Uniform, |name| {
        *InsideStart::ALL.iter().find(|s| s.name() == name).expect("partitioned by name")
    });
    let mut gammas: Vec<f64> = gammas
        .iter()
        .map(|g| g.parse().expect("GAMMA: a number in [0, 1], or START: an inside_start"))
        .collect();
    if gammas.is_empty() {
        gammas.push(0.99);
    }
    println!("inside temperature starting: {}", inside_start.name());
    for (id, gamma) in
        [EnvId::TempRegV41, EnvId::TempRegV40].into_iter().flat_map(|id| gammas.iter().map(move |&g| (id, g)))
    {
        let reading = Reading { inside_start, ..Reading::default() };
        let spec = EnvSpec::standard(id).with_reading(reading).expect("a temperature env takes either start");
        let planner = || Planner::for_spec(&spec, gamma).expect("a temperature env");
        let no_pupil: Option<&(dyn Fn() -> UniformRandom + Sync)> = None;
        let (_, taught) = demonstrate(&spec, planner, no_pupil, episodes, 0, 2);
        let (mut at_bonus, mut elsewhere, mut best) = (Vec::new(), Vec::new(), Vec::new());
        for (values, observation) in
            taught.values.chunks_exact(ACTIONS).zip(taught.observations.chunks_exact(OBSERVATION_LEN))
        {
            let mut sorted = values.to_vec();
            sorted.sort_by(|a, b| b.total_cmp(a));
            let gap = sorted[0] - sorted[1];
            if observation[OBS_COUNTDOWN] == 1.0 {
                at_bonus.push(gap)
            } else {
                elsewhere.push(gap)
            }
            best.push(f64::from(sorted[0]));
        }
        let below =
            |gaps: &[f32], t: f32| 100.0 * gaps.iter().filter(|&&g| g < t).count() as f64 / gaps.len() as f64;
        for threshold in [0.1, 0.5, 1.0, 5.0] {
            println!(
                "{} at γ {gamma}: gap below {threshold}: at countdown 1 {:.1}% of steps, elsewhere {:.1}%",
                id.name(),
                below(&at_bonus, threshold),
                below(&elsewhere, threshold)
            );
        }
        println!(
            "{} at γ {gamma}: median gap at countdown 1 {:.2}, elsewhere {:.2}",
            id.name(),
            median(&mut at_bonus),
            median(&mut elsewhere)
        );
        let mean = best.iter().sum::<f64>() / best.len() as f64;
        let spread = (best.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / best.len() as f64).sqrt();
        println!(
            "{} at γ {gamma}: best value across states: mean {mean:.2}, standard deviation {spread:.2}",
            id.name()
        );
    }
}

fn median(values: &mut [f32]) -> f32 {
    values.sort_by(f32::total_cmp);
    values[values.len() / 2]
}
