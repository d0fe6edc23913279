//! How much of a temperature agent's component use and energy its reward pins down: on
//! the states the agent's own greedy episodes visit, the planner (`eval --policy
//! planner`, the reward planned from the observation) values every action, and the
//! actions within ε of its best are the ones the reward leaves to choose between. A
//! component's use then ranges, over the policies that always take such an action, from
//! the share of steps where every one of them has it on (`low`) to the share where one
//! of them has (`high`); energy per step likewise (docs/results/README.md, "What the
//! reward leaves free").
//!
//!     cargo run --release -p runtime --example reward_freedom EPISODES EPSILONS ACTOR...
//!
//! EPSILONS is a comma-separated list (`0.05,0.5`); each ACTOR a run directory (its
//! `model.bin`, under the rules it was trained with) or `planner:ENV` for the planner's
//! own episodes on ENV (`planner:ENV:START` started inside as the `inside_start` START
//! says, SPEC's uniform draw otherwise). For every scenario, EPISODES episodes (seed 0) give one CSV line
//! per ε and quantity: heater, cooler and window (share of steps on), energy (per step,
//! SPEC's 0.5 per heater and per cooler) and `off_the_plan`, the share of steps whose
//! action the planner values more than ε below its best (`actor` only).

use std::path::Path;

use actor::{Planner, QFunction, demonstrate};
use envs::tempreg::ACTIONS;
use envs::{EnvId, EnvSpec, InsideStart, Reading};
use runtime::{GAMMA, RunDir, load_model};

/// What is counted of an action: the heater's, cooler's and window's bits
/// (`envs::tempreg`'s components, 1 when on), then SPEC's energy, 0.5 per heater and per
/// cooler.
const QUANTITIES: [&str; 4] = ["heater", "cooler", "window", "energy"];

fn quantity(index: usize, action: usize) -> f64 {
    let on = |bit: usize| f64::from(u8::from(action & bit != 0));
    match QUANTITIES[index] {
        "heater" => on(4),
        "cooler" => on(2),
        "window" => on(1),
        _ => 0.5 * (on(4) + on(2)),
    }
}

/// Who acts: a trained network, or the planner itself.
enum Acting {
    Model { dir: String, env: EnvId },
    Planner(EnvId, InsideStart),
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: reward_freedom EPISODES EPSILONS ACTOR...";
    let episodes: u64 = args.next().expect(usage).parse().expect("EPISODES: a whole number");
    let epsilons: Vec<f64> = args
        .next()
        .expect(usage)
        .split(',')
        .map(|e| e.parse().expect("EPSILONS: numbers separated by commas"))
        .collect();
    let actors: Vec<String> = args.collect();
    assert!(!actors.is_empty(), "{usage}");
    println!("actor,env,scenario,episodes,epsilon,quantity,agent,planner,low,high");
    for name in &actors {
        let acting = match name.strip_prefix("planner:") {
            Some(planner) => {
                let (env, start) = planner.split_once(':').unwrap_or((planner, InsideStart::Uniform.name()));
                let start = InsideStart::ALL
                    .into_iter()
                    .find(|s| s.name() == start)
                    .ok_or_else(|| anyhow::anyhow!("{name}: START is not an inside_start"))?;
                Acting::Planner(env.parse().map_err(anyhow::Error::msg)?, start)
            }
            None => Acting::Model { dir: name.clone(), env: RunDir::open(Path::new(name)).config()?.env },
        };
        let id = match &acting {
            Acting::Model { env, .. } | Acting::Planner(env, _) => *env,
        };
        for scenario in id.scenario_names() {
            let (spec, steps) = match &acting {
                Acting::Model { dir, .. } => {
                    let config = RunDir::open(Path::new(dir)).config()?;
                    let spec = config.env_spec_on(id, scenario)?;
                    let model = Path::new(dir).join(RunDir::MODEL);
                    let layout = config.network_layout(&spec);
                    let agent = || load_model(&model, &layout).expect("the model loaded once loads again");
                    let agent: &(dyn Fn() -> QFunction + Sync) = &agent;
                    let planner = || Planner::for_spec(&spec, GAMMA).expect("a temperature env");
                    let (_, taught) = demonstrate(&spec, planner, Some(agent), episodes, 0, 2);
                    let mut replay = agent();
                    let mut chosen = vec![0; taught.len()];
                    replay.greedy_rows(&taught.observations, &mut chosen);
                    (spec, steps_of(&taught.values, &taught.actions, &chosen))
                }
                Acting::Planner(_, inside_start) => {
                    let reading = Reading { inside_start: *inside_start, ..Reading::default() };
                    let spec = EnvSpec::new(id, scenario)?.with_reading(reading)?;
                    let planner = || Planner::for_spec(&spec, GAMMA).expect("a temperature env");
                    let no_pupil: Option<&(dyn Fn() -> Planner + Sync)> = None;
                    let (_, taught) = demonstrate(&spec, planner, no_pupil, episodes, 0, 2);
                    (spec, steps_of(&taught.values, &taught.actions, &taught.actions))
                }
            };
            assert_eq!(steps.len() as u64, episodes * u64::from(spec.step_limit()), "whole episodes");
            for &epsilon in &epsilons {
                for line in freedom(&steps, epsilon) {
                    println!("{name},{},{scenario},{episodes},{epsilon},{line}", id.name());
                }
            }
        }
    }
    Ok(())
}

/// One step: the planner's value of every action, its choice (the cheapest of equals)
/// and the action the actor took.
struct Step {
    values: [f64; ACTIONS],
    planned: usize,
    taken: usize,
}

fn steps_of(values: &[f32], planned: &[usize], taken: &[usize]) -> Vec<Step> {
    values
        .chunks_exact(ACTIONS)
        .zip(planned.iter().zip(taken))
        .map(|(v, (&planned, &taken))| Step {
            values: std::array::from_fn(|a| f64::from(v[a])),
            planned,
            taken,
        })
        .collect()
}

/// The CSV tails (`quantity,agent,planner,low,high`) of `steps` at `epsilon`.
fn freedom(steps: &[Step], epsilon: f64) -> Vec<String> {
    let n = steps.len() as f64;
    let mut lines = Vec::new();
    let mut off_the_plan = 0.0;
    let mut sums = [[0.0; 4]; QUANTITIES.len()];
    for step in steps {
        let best = step.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let near: Vec<usize> = (0..ACTIONS).filter(|&a| step.values[a] >= best - epsilon).collect();
        off_the_plan += f64::from(u8::from(step.values[step.taken] < best - epsilon));
        for (index, sum) in sums.iter_mut().enumerate() {
            let of = |action| quantity(index, action);
            let (low, high) = near
                .iter()
                .map(|&a| of(a))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            sum[0] += of(step.taken);
            sum[1] += of(step.planned);
            sum[2] += low;
            sum[3] += high;
        }
    }
    for (name, sum) in QUANTITIES.iter().zip(&sums) {
        lines.push(format!("{name},{},{},{},{}", sum[0] / n, sum[1] / n, sum[2] / n, sum[3] / n));
    }
    lines.push(format!("off_the_plan,{},,,", off_the_plan / n));
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With every action valued alike the reward leaves each component free; with one
    /// action far ahead it pins each to that action's.
    #[test]
    fn a_tie_leaves_everything_free_and_a_clear_best_pins_it() {
        let tie = Step { values: [1.0; ACTIONS], planned: 0, taken: 0 };
        let mut clear = Step { values: [0.0; ACTIONS], planned: 5, taken: 6 };
        clear.values[5] = 10.0;
        let lines = freedom(&[tie], 0.1);
        assert_eq!(lines[0], "heater,0,0,0,1");
        assert_eq!(lines[3], "energy,0,0,0,1");
        let lines = freedom(&[clear], 0.1);
        assert_eq!(lines[0], "heater,1,1,1,1", "action 5 has the heater on");
        assert_eq!(lines[1], "cooler,1,0,0,0", "the actor's 6 has the cooler on, 5 not");
        assert_eq!(lines[2], "window,0,1,1,1");
        assert_eq!(lines[3], "energy,1,0.5,0.5,0.5");
        assert_eq!(lines[4], "off_the_plan,1,,,");
    }
}
