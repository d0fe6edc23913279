//! The temperature task's planning reference: what a policy that sees what the agent
//! sees and knows the env's law and reward can earn, to set the agents' and the
//! dissertation's scores against (docs/results, "Reference controllers").

use envs::tempreg::{
    Components, OBS_COUNTDOWN, OBS_INSIDE, OBS_NEXT_OUTSIDE, OBS_NEXT_TARGET, OBS_OUTSIDE, OBS_TARGET,
    RewardInputs, TempRegParams, TempRegReward, next_inside,
};
use envs::{EnvSpec, Reading};

use crate::policy::{Policy, cheapest_first};

/// The value tables' spacing in degrees: a tenth of the heater's step.
const GRID_STEP: f64 = 0.05;
/// Degrees the tables reach beyond the inside temperature and the two targets.
const GRID_MARGIN: f64 = 2.0;
/// Steps planned past the next switch, where the target after it is not known yet.
const AFTER_SWITCH: u32 = 8;
/// The most steps planned before a switch; a switch further off is beyond the plan.
const BEFORE_SWITCH: u32 = 24;
/// Steps a plan is acted on before the planner plans again with fresh readings.
const REPLAN_EVERY: u32 = 4;
/// Steps the outside temperature's last change is carried forward; it is held after.
const TREND_STEPS: u32 = 12;
/// The countdown the plan gives steps after the next switch: no +20 falls due there
/// (the target it would be judged against is not drawn yet).
const NO_BONUS_COUNTDOWN: u32 = 3;

/// A receding-horizon planner for the temperature task: every few steps, and after each
/// switch, it solves by dynamic programming over a grid of inside temperatures the reward
/// the env pays (`reward`, read as `reading` says) from then to a few steps past
/// the next switch, discounted by the agents' γ; at each step it takes the action that is
/// best by that plan's values from the state the observation shows. It
/// predicts the inside temperature exactly (`envs::tempreg::next_inside`) and the outside
/// from the observation's two readings (their change carried forward a few steps); after
/// the switch it takes the target it cannot see yet to be the new one. An upper reference
/// for what a policy of the observation earns, not an exact optimum: the plan ends before
/// the episode does, the grid interpolates, the outside is extrapolated.
#[derive(Clone, Debug)]
pub struct Planner {
    reward: TempRegReward,
    reading: Reading,
    switch_interval: u32,
    episode_steps: u32,
    gamma: f64,
    /// Steps taken this episode.
    step: u32,
    plan: Option<Plan>,
    /// What the last action chose between: each action's reward and discounted plan value.
    values: [f64; envs::tempreg::ACTIONS],
}

/// The values of one plan: `values[j]` over the grid is the best discounted reward from
/// the `j`-th step of the plan on.
#[derive(Clone, Debug)]
struct Plan {
    made_at: u32,
    low: f64,
    steps: Vec<PlannedStep>,
    values: Vec<Vec<f64>>,
}

/// What the plan takes a step's reward to depend on besides the inside temperature.
#[derive(Clone, Copy, Debug)]
struct PlannedStep {
    outside: f64,
    target: f64,
    next_target: f64,
    countdown: u32,
}

impl Planner {
    /// A planner for the env `spec` names, with the agents' discount `gamma`; `None` for a
    /// MountainCar spec.
    pub fn for_spec(spec: &EnvSpec, gamma: f64) -> Option<Self> {
        let (params, reward) = spec.tempreg()?;
        Some(Self::new(&params, reward, spec.reading, gamma))
    }

    /// A planner for a scenario of `params` under `reward`, read as `reading` says.
    pub fn new(params: &TempRegParams, reward: TempRegReward, reading: Reading, gamma: f64) -> Self {
        Self {
            reward,
            reading,
            switch_interval: params.switch_interval,
            episode_steps: params.episode_steps,
            gamma,
            step: 0,
            plan: None,
            values: [0.0; envs::tempreg::ACTIONS],
        }
    }

    /// The reward of `action` from `inside` at `step`, and the inside temperature after it.
    fn outcome(&self, inside: f64, step: &PlannedStep, action: usize) -> (f64, f64) {
        let components = Components::from_action(action);
        let after = next_inside(inside, step.outside, components);
        let inputs = RewardInputs {
            inside_before: inside,
            inside_after: after,
            outside: step.outside,
            target: step.target,
            next_target: step.next_target,
            countdown: step.countdown,
            components,
        };
        (self.reward.reward_as_read(&inputs, self.reading), after)
    }

    /// Plans from the state `observation` shows.
    fn plan(&self, observation: &[f32]) -> Plan {
        let value = |k: usize| f64::from(observation[k]);
        let (inside, target, next) = (value(OBS_INSIDE), value(OBS_TARGET), value(OBS_NEXT_TARGET));
        let (outside, trend) = (value(OBS_OUTSIDE), value(OBS_NEXT_OUTSIDE) - value(OBS_OUTSIDE));
        // The observation shows the countdown as a whole number of steps.
        #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let countdown = value(OBS_COUNTDOWN).round() as u32;
        let horizon = (countdown + AFTER_SWITCH)
            .min(BEFORE_SWITCH + AFTER_SWITCH)
            .min(self.episode_steps.saturating_sub(self.step))
            .max(1);
        let steps: Vec<PlannedStep> = (0..horizon)
            .map(|j| {
                let outside = outside + trend * f64::from(j.min(TREND_STEPS));
                if j < countdown {
                    PlannedStep { outside, target, next_target: next, countdown: countdown - j }
                } else {
                    let after = j - countdown;
                    let countdown = self.switch_interval.saturating_sub(after).max(NO_BONUS_COUNTDOWN);
                    PlannedStep { outside, target: next, next_target: next, countdown }
                }
            })
            .collect();
        let low = inside.min(target).min(next) - GRID_MARGIN;
        let high = inside.max(target).max(next) + GRID_MARGIN;
        #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let points = ((high - low) / GRID_STEP).ceil() as usize + 1;
        let mut values = vec![vec![0.0; points]; steps.len() + 1];
        for j in (0..steps.len()).rev() {
            let (now, later) = values.split_at_mut(j + 1);
            for (i, v) in now[j].iter_mut().enumerate() {
                let inside = low + GRID_STEP * i as f64;
                *v = (0..envs::tempreg::ACTIONS)
                    .map(|a| {
                        let (reward, after) = self.outcome(inside, &steps[j], a);
                        reward + self.gamma * interpolate(&later[0], low, after)
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
            }
        }
        Plan { made_at: self.step, low, steps, values }
    }
}

/// `values` over the grid from `low` at `inside`, linearly between its points and held
/// at its ends.
fn interpolate(values: &[f64], low: f64, inside: f64) -> f64 {
    let x = ((inside - low) / GRID_STEP).clamp(0.0, (values.len() - 1) as f64);
    #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let i = (x.floor() as usize).min(values.len().saturating_sub(2));
    let w = x - i as f64;
    match values.get(i + 1) {
        Some(&upper) => values[i] * (1.0 - w) + upper * w,
        None => values[i],
    }
}

impl Policy for Planner {
    fn begin_episode(&mut self, _seed: u64) {
        self.step = 0;
        self.plan = None;
    }

    fn act(&mut self, observation: &[f32]) -> usize {
        let inside = f64::from(observation[OBS_INSIDE]);
        let switched = f64::from(observation[OBS_COUNTDOWN]) == f64::from(self.switch_interval);
        let usable = self.plan.as_ref().is_some_and(|plan| {
            let j = self.step - plan.made_at;
            let on_grid =
                inside >= plan.low && inside <= plan.low + GRID_STEP * (plan.values[0].len() - 1) as f64;
            j < REPLAN_EVERY && (j as usize) < plan.steps.len() && on_grid && !(switched && j > 0)
        });
        if !usable {
            self.plan = Some(self.plan(observation));
        }
        let plan = self.plan.as_ref().expect("planned above");
        let j = (self.step - plan.made_at) as usize;
        // This step's reward from the observation itself; the plan's values for what follows.
        let now = PlannedStep { outside: f64::from(observation[OBS_OUTSIDE]), ..plan.steps[j] };
        for action in 0..envs::tempreg::ACTIONS {
            let (reward, after) = self.outcome(inside, &now, action);
            self.values[action] = reward + self.gamma * interpolate(&plan.values[j + 1], plan.low, after);
        }
        self.step += 1;
        // Ties go to the cheapest action.
        cheapest_first()
            .into_iter()
            .fold(
                (f64::NEG_INFINITY, 0),
                |best, a| if self.values[a] > best.0 { (self.values[a], a) } else { best },
            )
            .1
    }

    fn action_values(&self) -> Option<&[f64]> {
        Some(&self.values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Between grid points the value is linear; beyond the grid it is held, so a plan
    /// never reads a value it has not computed.
    #[test]
    fn values_interpolate_between_grid_points_and_hold_at_the_ends() {
        let values = [1.0, 3.0, -1.0];
        assert_eq!(interpolate(&values, 10.0, 10.0), 1.0);
        assert!((interpolate(&values, 10.0, 10.0 + GRID_STEP / 4.0) - 1.5).abs() < 1e-9);
        assert!((interpolate(&values, 10.0, 10.0 + 1.5 * GRID_STEP) - 1.0).abs() < 1e-9);
        assert_eq!(interpolate(&values, 10.0, 9.0), 1.0);
        assert_eq!(interpolate(&values, 10.0, 20.0), -1.0);
        assert_eq!(interpolate(&[4.0], 10.0, 12.0), 4.0);
    }
}
