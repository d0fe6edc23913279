//! Temperature regulation, version 4 (chapter 4): one room, a heater, a cooler and a
//! window, seasonal outside temperatures, switching targets, the reward structures
//! V4.0, V4.1 and V4.2, and the generalisation scenarios of section 4.5.

use std::f64::consts::PI;
use std::sync::LazyLock;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::env::{Env, Step};
use crate::reading::{InsideStart, Reading};
use crate::seeding::{EnvRng, rng_from_seed};

/// Number of actions: every (heater, cooler, window) combination.
pub const ACTIONS: usize = 8;
/// Observation length; the `OBS_*` constants name each position.
pub const OBSERVATION_LEN: usize = 9;
/// Inside temperature.
pub const OBS_INSIDE: usize = 0;
/// Outside temperature now.
pub const OBS_OUTSIDE: usize = 1;
/// Outside temperature at the next step.
pub const OBS_NEXT_OUTSIDE: usize = 2;
/// Current target.
pub const OBS_TARGET: usize = 3;
/// Next target.
pub const OBS_NEXT_TARGET: usize = 4;
/// Steps until the target switches, `switch_interval..=1`.
pub const OBS_COUNTDOWN: usize = 5;
/// The standard scenario's switch interval, the countdown's range in training.
pub const STANDARD_SWITCH_INTERVAL: usize = 24;
/// The countdown's largest value as the seed's state space lists it ("{1, 2, …, 288}",
/// section 4.2): an episode's length, not a switch interval of its scenarios.
pub const SEED_COUNTDOWN_MAX: usize = 288;
/// Heater on (0/1), the heater bit of the last action.
pub const OBS_HEATER: usize = 6;
/// Cooler on (0/1).
pub const OBS_COOLER: usize = 7;
/// Window open (0/1).
pub const OBS_WINDOW: usize = 8;

/// Heat exchange coefficient of Newton's law of cooling per 5-minute step.
pub const COOLING: f64 = -0.0175;
/// The open window multiplies the exchange coefficient by this.
pub const WINDOW_FACTOR: f64 = 3.0;
/// Degrees the heater adds (and the cooler removes) per step.
pub const POWER: f64 = 0.5;
/// Half-width of the band around a target that counts as "in target".
pub const TARGET_BAND: f64 = 0.5;

/// Points of the outside-temperature curve: x evenly spaced over [3.5, 3.5 + 4π].
const CURVE_POINTS: usize = 600;
const CURVE_START: f64 = 3.5;

/// sin(x) on `numpy.linspace(3.5, 3.5 + 4π, 600)`, with numpy's sequence of operations
/// (x_i = i * step + start, the last point exactly the stop).
static CURVE_SINE: LazyLock<[f64; CURVE_POINTS]> = LazyLock::new(|| {
    let stop = CURVE_START + 4.0 * PI;
    let step = (stop - CURVE_START) / (CURVE_POINTS - 1) as f64;
    std::array::from_fn(|i| {
        let x = if i == CURVE_POINTS - 1 { stop } else { i as f64 * step + CURVE_START };
        x.sin()
    })
});

/// One outside climate: a season of Table 4.1, or the `hot` scenario's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Climate {
    /// Name shown in logs.
    pub name: String,
    /// Mean outside temperature.
    pub mean: f64,
    /// Amplitude of the daily sine.
    pub fluctuation: f64,
    /// Lower bound of the per-episode noise shift.
    pub noise_low: f64,
    /// Upper bound of the per-episode noise shift.
    pub noise_high: f64,
    /// Lowest target (and first inside temperature).
    pub target_min: f64,
    /// Highest target (and first inside temperature).
    pub target_max: f64,
}

impl Climate {
    fn new(name: &str, mean: f64, fluctuation: f64, noise: (f64, f64), targets: (f64, f64)) -> Self {
        Self {
            name: name.to_owned(),
            mean,
            fluctuation,
            noise_low: noise.0,
            noise_high: noise.1,
            target_min: targets.0,
            target_max: targets.1,
        }
    }

    /// The four seasons of Table 4.1.
    pub fn seasons() -> Vec<Self> {
        vec![
            Self::new("winter", 4.0, 5.0, (-5.0, 0.0), (-11.0, 14.0)),
            Self::new("spring", 8.0, 10.0, (-3.0, 3.0), (-4.0, 20.0)),
            Self::new("summer", 15.0, 5.0, (0.0, 5.0), (5.0, 30.0)),
            Self::new("autumn", 10.0, 10.0, (-3.0, 3.0), (-2.0, 22.0)),
        ]
    }
}

/// Every number that defines a temperature-regulation scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TempRegParams {
    /// Climates drawn uniformly at each reset.
    pub climates: Vec<Climate>,
    /// Steps between target switches; the countdown starts here.
    pub switch_interval: u32,
    /// Smallest change of the target at a switch.
    pub change_low: f64,
    /// Largest change of the target at a switch.
    pub change_high: f64,
    /// Fixed first inside temperature; `None` draws it like the first target.
    pub inside_start: Option<f64>,
    /// Steps per episode (288 five-minute steps: one day).
    pub episode_steps: u32,
}

/// The named scenarios of section 4.5.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TempRegScenario {
    /// Four seasons, switches every 24 steps, changes of [4, 6].
    Standard,
    /// Switches every 12 steps.
    Switch12,
    /// Switches every 144 steps.
    Switch144,
    /// One hot climate: mean 50, targets [40, 60], inside starting at 50.
    Hot,
    /// Target changes of [0, 4].
    SmallChanges,
    /// Target changes of [0, 2] every 8 steps.
    FastSmall,
}

impl TempRegScenario {
    /// Every scenario, in the order of the dissertation.
    pub const ALL: [Self; 6] =
        [Self::Standard, Self::Switch12, Self::Switch144, Self::Hot, Self::SmallChanges, Self::FastSmall];

    /// The name used on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Standard => "standard",
            Self::Switch12 => "switch-12",
            Self::Switch144 => "switch-144",
            Self::Hot => "hot",
            Self::SmallChanges => "small-changes",
            Self::FastSmall => "fast-small",
        }
    }

    /// The scenario's parameters.
    pub fn params(self) -> TempRegParams {
        let standard = TempRegParams {
            climates: Climate::seasons(),
            switch_interval: STANDARD_SWITCH_INTERVAL as u32,
            change_low: 4.0,
            change_high: 6.0,
            inside_start: None,
            episode_steps: 288,
        };
        match self {
            Self::Standard => standard,
            Self::Switch12 => TempRegParams { switch_interval: 12, ..standard },
            Self::Switch144 => TempRegParams { switch_interval: 144, ..standard },
            Self::Hot => TempRegParams {
                climates: vec![Climate::new("hot", 50.0, 5.0, (-3.0, 3.0), (40.0, 60.0))],
                inside_start: Some(50.0),
                ..standard
            },
            Self::SmallChanges => TempRegParams { change_low: 0.0, change_high: 4.0, ..standard },
            Self::FastSmall => {
                TempRegParams { change_low: 0.0, change_high: 2.0, switch_interval: 8, ..standard }
            }
        }
    }
}

/// The state one reward is computed from. Targets and countdown are the values as they
/// stood when the action was taken, before any switch the step causes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardInputs {
    /// Inside temperature before the step.
    pub inside_before: f64,
    /// Inside temperature after the step.
    pub inside_after: f64,
    /// Outside temperature when the action was taken.
    pub outside: f64,
    /// Target when the action was taken.
    pub target: f64,
    /// Next target when the action was taken.
    pub next_target: f64,
    /// Countdown when the action was taken.
    pub countdown: u32,
    /// The action's components.
    pub components: Components,
}

/// The inside temperature one step after `inside` with `outside` out there and
/// `components` set (section 4.2's equations 4.1 and 4.2: Newton's cooling, `WINDOW_FACTOR`
/// times faster with the window open, ±`POWER` from heater and cooler).
pub fn next_inside(inside: f64, outside: f64, components: Components) -> f64 {
    let k = if components.window { WINDOW_FACTOR * COOLING } else { COOLING };
    inside + k * (inside - outside) + POWER * f64::from(components.heater)
        - POWER * f64::from(components.cooler)
}

/// The three switches an action sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Components {
    /// Heater on.
    pub heater: bool,
    /// Cooler on.
    pub cooler: bool,
    /// Window open.
    pub window: bool,
}

impl Components {
    /// Decodes an action index `heater * 4 + cooler * 2 + window`.
    pub fn from_action(action: usize) -> Self {
        Self { heater: action & 4 != 0, cooler: action & 2 != 0, window: action & 1 != 0 }
    }
}

/// The reward structures of section 4.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TempRegReward {
    /// Guided: in-band bonus, a preheating band in the last 8 steps, window hints.
    V40,
    /// Less guided: energy term and a +20 for being near the next target at countdown 1.
    V41,
    /// V4.1 without the +20 and without the energy term.
    V42,
}

impl TempRegReward {
    /// The reward of one step, under SPEC's reading.
    pub fn reward(self, s: &RewardInputs) -> f64 {
        self.reward_as_read(s, Reading::default())
    }

    /// The reward of one step, V4.1's terms and the step its +20 is paid on as `reading`
    /// says.
    pub fn reward_as_read(self, s: &RewardInputs, reading: Reading) -> f64 {
        let d = (s.inside_after - s.target).abs();
        let dn = (s.inside_after - s.next_target).abs();
        let hold = if d <= TARGET_BAND { 0.0 } else { -d };
        let Components { heater, cooler, window } = s.components;
        match self {
            Self::V40 => {
                let mut r = if s.countdown > 8 {
                    if d <= TARGET_BAND { 0.5 } else { -d }
                } else if dn <= 1.5 {
                    0.0
                } else {
                    -dn
                };
                if window {
                    let t = s.inside_before;
                    let below = t < s.target || t < s.next_target;
                    let above = t > s.target || t > s.next_target;
                    if (s.outside > t && below) || (s.outside < t && above) {
                        r += 0.25;
                    }
                }
                if heater && cooler {
                    r -= 1.0;
                }
                if (heater || cooler) && window {
                    r -= 0.25;
                }
                r
            }
            Self::V41 => {
                let terms = reading.v41_terms;
                let energy = if terms.energy() {
                    -0.5 * f64::from(heater) - 0.5 * f64::from(cooler) + 0.5 * f64::from(window)
                } else {
                    0.0
                };
                let paid = terms.bonus() && s.countdown == reading.bonus_step.countdown() && dn <= 1.0;
                energy + if paid { 20.0 } else { hold }
            }
            Self::V42 => hold,
        }
    }
}

/// The current and next target and the countdown between switches.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetSchedule {
    /// Target in force now.
    pub target: f64,
    /// Target after the next switch.
    pub next_target: f64,
    /// Steps until the switch: `switch_interval` right after one, 1 on the last step before.
    pub countdown: u32,
    /// Probability that the next change goes down, in tenths (0..=10), so the bias never
    /// drifts by rounding.
    pub down_tenths: u8,
    switch_interval: u32,
    change_low: f64,
    change_high: f64,
    target_min: f64,
    target_max: f64,
}

impl TargetSchedule {
    /// A fresh schedule at `target`: direction bias 0.5, countdown at its maximum, and a
    /// next target drawn from `rng`.
    pub fn new(target: f64, params: &TempRegParams, climate: &Climate, rng: &mut EnvRng) -> Self {
        let mut schedule = Self {
            target,
            next_target: target,
            countdown: params.switch_interval,
            down_tenths: 5,
            switch_interval: params.switch_interval,
            change_low: params.change_low,
            change_high: params.change_high,
            target_min: climate.target_min,
            target_max: climate.target_max,
        };
        schedule.next_target = schedule.draw_from(target, rng);
        schedule
    }

    /// Draws the target after `from`: the direction first (down with the current bias),
    /// then the size; the bias moves 0.1 against the drawn direction even if clipping to
    /// the climate's bounds leaves the target where it was.
    fn draw_from(&mut self, from: f64, rng: &mut EnvRng) -> f64 {
        let down = rng.random_bool(f64::from(self.down_tenths) / 10.0);
        let change = rng.random_range(self.change_low..=self.change_high);
        self.down_tenths =
            if down { self.down_tenths.saturating_sub(1) } else { (self.down_tenths + 1).min(10) };
        let next = if down { from - change } else { from + change };
        next.clamp(self.target_min, self.target_max)
    }

    /// Counts one step down; on the step with countdown 1, switches to the next target,
    /// draws a new one and restarts the countdown. Returns whether it switched.
    pub fn advance(&mut self, rng: &mut EnvRng) -> bool {
        if self.countdown > 1 {
            self.countdown -= 1;
            return false;
        }
        self.target = self.next_target;
        self.next_target = self.draw_from(self.target, rng);
        self.countdown = self.switch_interval;
        true
    }
}

/// What an episode did, for the evaluation metrics (never the training reward).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TempRegEpisode {
    /// Steps taken.
    pub steps: u32,
    /// Steps whose new inside temperature was within 0.5 of the target in force.
    pub in_target_steps: u32,
    /// Steps whose new inside temperature was within 0.5 of the target the next
    /// observation shows: the same as `in_target_steps` but on a switch step, where it is
    /// the new target (another reading of the control score, docs/choices.md).
    pub in_shown_target_steps: u32,
    /// Target switches.
    pub switches: u32,
    /// Switches after which the inside temperature was within 0.5 of the new target.
    pub preheated_switches: u32,
    /// Switches after which it was within 1.0 of the new target (the dissertation's
    /// sample episodes count switches "within 1°").
    pub preheated_switches_1deg: u32,
    /// Steps with the heater on.
    pub heater_steps: u32,
    /// Steps with the cooler on.
    pub cooler_steps: u32,
    /// Steps with the window open.
    pub window_steps: u32,
}

/// A temperature-regulation environment: one scenario, one reward structure.
#[derive(Clone, Debug)]
pub struct TempReg {
    params: TempRegParams,
    reward: TempRegReward,
    reading: Reading,
    rng: EnvRng,
    climate: usize,
    noise: f64,
    offset: usize,
    inside: f64,
    schedule: TargetSchedule,
    components: Components,
    episode: TempRegEpisode,
}

impl TempReg {
    /// Builds the env and starts a first episode drawn from `seed`.
    ///
    /// # Panics
    /// If the parameters are inconsistent (see [`TempRegParams::validate`]).
    pub fn new(params: TempRegParams, reward: TempRegReward, seed: u64) -> Self {
        Self::with_reading(params, reward, Reading::default(), seed)
    }

    /// [`TempReg::new`] with V4.1's terms and its +20's step as `reading` says.
    ///
    /// # Panics
    /// If the parameters are inconsistent (see [`TempRegParams::validate`]).
    pub fn with_reading(params: TempRegParams, reward: TempRegReward, reading: Reading, seed: u64) -> Self {
        if let Err(problem) = params.validate() {
            panic!("invalid temperature-regulation parameters: {problem}");
        }
        let mut rng = rng_from_seed(seed);
        let schedule = TargetSchedule::new(0.0, &params, &params.climates[0], &mut rng);
        let mut env = Self {
            params,
            reward,
            reading,
            rng,
            climate: 0,
            noise: 0.0,
            offset: 0,
            inside: 0.0,
            schedule,
            components: Components::from_action(0),
            episode: TempRegEpisode::default(),
        };
        env.reset();
        env
    }

    /// The climate of the current episode.
    pub fn climate(&self) -> &Climate {
        &self.params.climates[self.climate]
    }

    /// Inside temperature.
    pub fn inside(&self) -> f64 {
        self.inside
    }

    /// Outside temperature at step `t` of the episode (`0..=episode_steps + 1`).
    pub fn outside_at(&self, t: usize) -> f64 {
        let c = self.climate();
        c.fluctuation * CURVE_SINE[self.offset + t] + c.mean + self.noise
    }

    /// Targets and countdown.
    pub fn schedule(&self) -> &TargetSchedule {
        &self.schedule
    }

    /// The current episode so far.
    pub fn episode(&self) -> TempRegEpisode {
        self.episode
    }

    fn values(&self) -> [f64; OBSERVATION_LEN] {
        let t = self.episode.steps as usize;
        let c = self.components;
        [
            self.inside,
            self.outside_at(t),
            self.outside_at(t + 1),
            self.schedule.target,
            self.schedule.next_target,
            f64::from(self.schedule.countdown),
            f64::from(c.heater),
            f64::from(c.cooler),
            f64::from(c.window),
        ]
    }
}

impl TempRegParams {
    /// Checks what the dynamics rely on.
    ///
    /// # Errors
    /// Names the first field that is out of range.
    pub fn validate(&self) -> Result<(), String> {
        if self.climates.is_empty() {
            return Err("climates: at least one climate is needed".into());
        }
        if self.switch_interval == 0 {
            return Err("switch_interval: must be at least 1".into());
        }
        if !(0.0 <= self.change_low && self.change_low <= self.change_high) {
            return Err(format!(
                "change range [{}, {}]: needs 0 <= low <= high",
                self.change_low, self.change_high
            ));
        }
        let longest = CURVE_POINTS as u32 - 2;
        if !(1..=longest).contains(&self.episode_steps) {
            return Err(format!("episode_steps: {} is not in 1..={longest}", self.episode_steps));
        }
        for c in &self.climates {
            if !(c.noise_low <= c.noise_high && c.target_min <= c.target_max) {
                return Err(format!("climate {}: a range has its bounds reversed", c.name));
            }
        }
        Ok(())
    }
}

impl Env for TempReg {
    fn observation_len(&self) -> usize {
        OBSERVATION_LEN
    }

    fn action_count(&self) -> usize {
        ACTIONS
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = rng_from_seed(seed);
    }

    /// Draws, in this order: the climate, its noise shift, the curve offset, the first
    /// target, the first inside temperature (unless fixed; drawn, and then set to the
    /// target, under the `first-target` reading), then the next target.
    fn reset(&mut self) {
        let rng = &mut self.rng;
        self.climate = rng.random_range(0..self.params.climates.len());
        let climate = &self.params.climates[self.climate];
        self.noise = rng.random_range(climate.noise_low..=climate.noise_high);
        let last_offset = CURVE_POINTS - self.params.episode_steps as usize - 2;
        self.offset = rng.random_range(0..=last_offset);
        let target = rng.random_range(climate.target_min..=climate.target_max);
        self.inside = match self.params.inside_start {
            Some(inside) => inside,
            None => {
                let drawn = rng.random_range(climate.target_min..=climate.target_max);
                match self.reading.inside_start {
                    InsideStart::Uniform => drawn,
                    InsideStart::FirstTarget => target,
                }
            }
        };
        self.schedule = TargetSchedule::new(target, &self.params, climate, rng);
        self.components = Components::from_action(0);
        self.episode = TempRegEpisode::default();
    }

    fn step(&mut self, action: usize) -> Step {
        assert!(action < ACTIONS, "temperature action {action} is not in 0..{ACTIONS}");
        let components = Components::from_action(action);
        let outside = self.outside_at(self.episode.steps as usize);
        let before = self.inside;
        self.inside = next_inside(before, outside, components);
        let inputs = RewardInputs {
            inside_before: before,
            inside_after: self.inside,
            outside,
            target: self.schedule.target,
            next_target: self.schedule.next_target,
            countdown: self.schedule.countdown,
            components,
        };
        let reward = self.reward.reward_as_read(&inputs, self.reading);

        let e = &mut self.episode;
        e.steps += 1;
        e.in_target_steps += u32::from((self.inside - inputs.target).abs() <= TARGET_BAND);
        e.heater_steps += u32::from(components.heater);
        e.cooler_steps += u32::from(components.cooler);
        e.window_steps += u32::from(components.window);
        if self.schedule.advance(&mut self.rng) {
            e.switches += 1;
            let miss = (self.inside - self.schedule.target).abs();
            e.preheated_switches += u32::from(miss <= TARGET_BAND);
            e.preheated_switches_1deg += u32::from(miss <= 2.0 * TARGET_BAND);
        }
        e.in_shown_target_steps += u32::from((self.inside - self.schedule.target).abs() <= TARGET_BAND);
        self.components = components;
        let truncated = e.steps >= self.params.episode_steps;
        Step { reward, terminated: false, truncated }
    }

    fn observe(&self, out: &mut [f32]) {
        for (o, v) in out.iter_mut().zip(self.values()) {
            *o = v as f32;
        }
    }

    fn observe_exact(&self, out: &mut [f64]) {
        out[..OBSERVATION_LEN].copy_from_slice(&self.values());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reading::{BonusStep, V41Terms};

    fn inputs(inside_before: f64, inside_after: f64, countdown: u32, action: usize) -> RewardInputs {
        RewardInputs {
            inside_before,
            inside_after,
            outside: 10.0,
            target: 20.0,
            next_target: 15.0,
            countdown,
            components: Components::from_action(action),
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn actions_decode_to_bits() {
        assert_eq!(Components::from_action(0), Components { heater: false, cooler: false, window: false });
        assert_eq!(Components::from_action(5), Components { heater: true, cooler: false, window: true });
        assert_eq!(Components::from_action(6), Components { heater: true, cooler: true, window: false });
        assert_eq!(Components::from_action(3), Components { heater: false, cooler: true, window: true });
    }

    #[test]
    fn v40_holding_part() {
        let r = TempRegReward::V40;
        assert_eq!(r.reward(&inputs(20.0, 20.4, 9, 0)), 0.5);
        assert_eq!(r.reward(&inputs(20.0, 19.5, 24, 0)), 0.5);
        assert!(close(r.reward(&inputs(20.0, 21.0, 9, 0)), -1.0));
    }

    #[test]
    fn v40_preheating_part_uses_the_next_target() {
        let r = TempRegReward::V40;
        // Countdown 8 and below: judged against the next target (15) with a 1.5 band.
        assert_eq!(r.reward(&inputs(20.0, 16.5, 8, 0)), 0.0);
        assert!(close(r.reward(&inputs(20.0, 20.0, 8, 0)), -5.0));
        assert!(close(r.reward(&inputs(20.0, 13.0, 1, 0)), -2.0));
    }

    #[test]
    fn v40_window_hints() {
        let r = TempRegReward::V40;
        // Outside (10) cooler than inside (22) and inside above a target: open window +0.25.
        assert!(close(r.reward(&inputs(22.0, 20.0, 24, 1)), 0.75));
        // Outside cooler but inside below both targets: no hint (plain in-band 0.5).
        let cold = RewardInputs {
            inside_before: 12.0,
            inside_after: 20.0,
            outside: 10.0,
            ..inputs(0.0, 0.0, 24, 1)
        };
        assert_eq!(r.reward(&cold), 0.5);
        // Outside warmer than inside, inside below a target: +0.25.
        let warm = RewardInputs { outside: 30.0, ..cold };
        assert!(close(r.reward(&warm), 0.75));
        // Outside warmer, inside above both targets: no hint.
        let hot = RewardInputs { inside_before: 25.0, outside: 30.0, ..cold };
        assert_eq!(r.reward(&hot), 0.5);
    }

    #[test]
    fn v40_component_penalties() {
        let r = TempRegReward::V40;
        // Heater and cooler together: -1.
        assert!(close(r.reward(&inputs(20.0, 20.0, 24, 6)), -0.5));
        // Heater with window open: -0.25, plus the window hint (outside cooler, inside above 15).
        assert!(close(r.reward(&inputs(20.0, 20.0, 24, 5)), 0.5 + 0.25 - 0.25));
        // All three: -1 and one -0.25.
        assert!(close(r.reward(&inputs(20.0, 20.0, 24, 7)), 0.5 + 0.25 - 1.0 - 0.25));
    }

    #[test]
    fn v41_terms() {
        let r = TempRegReward::V41;
        assert_eq!(r.reward(&inputs(20.0, 20.2, 5, 0)), 0.0);
        assert!(close(r.reward(&inputs(20.0, 22.0, 5, 0)), -2.0));
        // Energy: -0.5 per heater and cooler, +0.5 for the window.
        assert!(close(r.reward(&inputs(20.0, 20.0, 5, 4)), -0.5));
        assert!(close(r.reward(&inputs(20.0, 20.0, 5, 6)), -1.0));
        assert!(close(r.reward(&inputs(20.0, 20.0, 5, 1)), 0.5));
        // Countdown 1 within 1 of the next target (15): +20 instead of the holding term.
        assert_eq!(r.reward(&inputs(20.0, 16.0, 1, 0)), 20.0);
        assert!(close(r.reward(&inputs(20.0, 16.0, 1, 5)), 20.0));
        // Countdown 1 but too far: the holding term against the current target.
        assert!(close(r.reward(&inputs(20.0, 16.5, 1, 0)), -3.5));
        // Within 1 of the next target but not at countdown 1: holding term.
        assert!(close(r.reward(&inputs(20.0, 16.0, 2, 0)), -4.0));
    }

    #[test]
    fn v41_bonus_on_the_step_whose_observation_shows_1() {
        let r = TempRegReward::V41;
        let paying_on = |bonus_step| Reading { bonus_step, ..Reading::default() };
        assert_eq!(r.reward_as_read(&inputs(20.0, 16.0, 2, 0), paying_on(BonusStep::Shows1)), 20.0);
        assert!(close(r.reward_as_read(&inputs(20.0, 16.0, 1, 0), paying_on(BonusStep::Shows1)), -4.0));
        assert_eq!(r.reward_as_read(&inputs(20.0, 16.0, 1, 0), paying_on(BonusStep::TakenAt1)), 20.0);
    }

    /// Each ablation leaves out its term and keeps the other: without the energy term the
    /// components cost nothing, without the bonus countdown 1 pays the band penalty.
    #[test]
    fn v41_without_a_term_pays_the_other() {
        let r = TempRegReward::V41;
        let with = |v41_terms| Reading { v41_terms, ..Reading::default() };
        let (no_energy, no_bonus) = (with(V41Terms::WithoutEnergy), with(V41Terms::WithoutBonus));
        // Heater and window on, in the band: the energy term alone.
        assert_eq!(r.reward_as_read(&inputs(20.0, 20.0, 5, 5), no_energy), 0.0);
        assert!(close(r.reward_as_read(&inputs(20.0, 20.0, 5, 5), no_bonus), 0.0));
        assert!(close(r.reward_as_read(&inputs(20.0, 20.0, 5, 6), no_bonus), -1.0));
        // Countdown 1, within 1 of the next target (15), cooler on.
        assert_eq!(r.reward_as_read(&inputs(20.0, 16.0, 1, 2), no_energy), 20.0);
        assert!(close(r.reward_as_read(&inputs(20.0, 16.0, 1, 2), no_bonus), -4.5));
        // Out of the band elsewhere: the band penalty under both.
        assert!(close(r.reward_as_read(&inputs(20.0, 22.0, 5, 0), no_energy), -2.0));
        assert!(close(r.reward_as_read(&inputs(20.0, 22.0, 5, 1), no_bonus), -1.5));
        // The other rewards have no such terms and pay as SPEC reads them.
        for reading in [no_energy, no_bonus] {
            for reward in [TempRegReward::V40, TempRegReward::V42] {
                let s = inputs(20.0, 16.0, 1, 5);
                assert_eq!(reward.reward_as_read(&s, reading), reward.reward(&s));
            }
        }
    }

    /// In the env, each reading pays its +20 only where the observation says: before
    /// the step (SPEC) or after it (the `shows-1` reading) the countdown shows 1.
    #[test]
    fn v41_env_pays_the_bonus_where_its_reading_says() {
        for bonus_step in BonusStep::ALL {
            let reading = Reading { bonus_step, ..Reading::default() };
            let mut env =
                TempReg::with_reading(TempRegScenario::Standard.params(), TempRegReward::V41, reading, 3);
            let mut obs = [0.0f32; OBSERVATION_LEN];
            let mut paid = 0;
            for episode in 0..20 {
                env.reset();
                for t in 0..288 {
                    env.observe(&mut obs);
                    let before = obs[OBS_COUNTDOWN];
                    // Heat, cool or hold by turns, so some steps land within 1° of the next target.
                    let step = env.step([0, 4, 2][(t / 7 + episode) % 3]);
                    env.observe(&mut obs);
                    if step.reward >= 19.0 {
                        paid += 1;
                        let shown =
                            if bonus_step == BonusStep::TakenAt1 { before } else { obs[OBS_COUNTDOWN] };
                        assert_eq!(
                            shown, 1.0,
                            "{bonus_step:?} paid at countdown {before} -> {}",
                            obs[OBS_COUNTDOWN]
                        );
                    }
                }
            }
            assert!(paid > 0, "{bonus_step:?}: no bonus in 20 episodes");
        }
    }

    #[test]
    fn v42_is_only_the_holding_term() {
        let r = TempRegReward::V42;
        assert_eq!(r.reward(&inputs(20.0, 16.0, 1, 7)), -4.0);
        assert_eq!(r.reward(&inputs(20.0, 20.5, 1, 7)), 0.0);
    }

    fn schedule(params: &TempRegParams, rng: &mut EnvRng) -> TargetSchedule {
        let wide = Climate { target_min: -1e9, target_max: 1e9, ..Climate::seasons()[0].clone() };
        TargetSchedule::new(0.0, params, &wide, rng)
    }

    #[test]
    fn countdown_runs_from_the_interval_to_one_then_switches() {
        let params = TempRegScenario::Standard.params();
        let mut rng = rng_from_seed(3);
        let mut s = schedule(&params, &mut rng);
        assert_eq!(s.countdown, 24);
        let first_next = s.next_target;
        for expected in (1..24).rev() {
            assert!(!s.advance(&mut rng));
            assert_eq!(s.countdown, expected);
        }
        assert!(s.advance(&mut rng));
        assert_eq!((s.countdown, s.target), (24, first_next));
        let change = (s.next_target - s.target).abs();
        assert!((4.0..=6.0).contains(&change), "{change}");
    }

    #[test]
    fn direction_bias_moves_against_the_last_change() {
        let params = TempRegScenario::Standard.params();
        let mut rng = rng_from_seed(5);
        let mut s = schedule(&params, &mut rng);
        for _ in 0..200 {
            let bias_before = s.down_tenths;
            let before = s.next_target;
            for _ in 0..24 {
                s.advance(&mut rng);
            }
            let went_down = s.next_target < before;
            let expected = if went_down { bias_before.saturating_sub(1) } else { (bias_before + 1).min(10) };
            assert_eq!(s.down_tenths, expected);
        }
    }

    /// With the bias at 0.6 after an increase, about 60% of the next changes go down.
    #[test]
    fn direction_bias_sets_the_probability() {
        let params = TempRegScenario::Standard.params();
        let mut rng = rng_from_seed(9);
        let mut downs = 0;
        let trials = 20_000;
        for _ in 0..trials {
            let mut s = schedule(&params, &mut rng);
            s.down_tenths = 6;
            let from = s.target;
            if s.draw_from(from, &mut rng) < from {
                downs += 1;
            }
        }
        let share = f64::from(downs) / f64::from(trials);
        assert!((share - 0.6).abs() < 0.015, "{share}");
    }

    #[test]
    fn clipped_draws_still_move_the_bias() {
        let params = TempRegScenario::Standard.params();
        let climate = Climate::seasons()[0].clone();
        let mut rng = rng_from_seed(1);
        let mut s = TargetSchedule::new(climate.target_max, &params, &climate, &mut rng);
        for _ in 0..50 {
            // Bias 0: always up, which the climate's maximum clips away.
            s.down_tenths = 0;
            assert_eq!(s.draw_from(climate.target_max, &mut rng), climate.target_max);
            assert_eq!(s.down_tenths, 1);
        }
    }

    #[test]
    fn standard_episode_has_288_steps_and_12_switches() {
        let mut env = TempReg::new(TempRegScenario::Standard.params(), TempRegReward::V41, 4);
        let mut steps = 0;
        loop {
            let step = env.step(steps % ACTIONS);
            steps += 1;
            assert!(!step.terminated);
            if step.truncated {
                break;
            }
        }
        assert_eq!(steps, 288);
        assert_eq!(env.episode().switches, 12);
        assert_eq!(env.schedule().countdown, 24);
    }

    #[test]
    fn switch_intervals_of_the_scenarios() {
        for (scenario, switches) in [
            (TempRegScenario::Switch12, 24),
            (TempRegScenario::Switch144, 2),
            (TempRegScenario::FastSmall, 36),
        ] {
            let mut env = TempReg::new(scenario.params(), TempRegReward::V40, 2);
            while !env.step(0).truncated {}
            assert_eq!(env.episode().switches, switches, "{}", scenario.name());
        }
    }

    #[test]
    fn dynamics_follow_newtons_law() {
        let mut env = TempReg::new(TempRegScenario::Standard.params(), TempRegReward::V42, 8);
        let mut obs = [0.0; OBSERVATION_LEN];
        for action in [0, 1, 4, 2, 5, 3, 6, 7] {
            env.observe_exact(&mut obs);
            let (inside, outside) = (obs[OBS_INSIDE], obs[OBS_OUTSIDE]);
            env.step(action);
            let c = Components::from_action(action);
            let k = if c.window { 3.0 * COOLING } else { COOLING };
            let expected =
                inside + k * (inside - outside) + 0.5 * f64::from(c.heater) - 0.5 * f64::from(c.cooler);
            env.observe_exact(&mut obs);
            assert_eq!(obs[OBS_INSIDE], expected);
            assert_eq!(
                [obs[OBS_HEATER], obs[OBS_COOLER], obs[OBS_WINDOW]],
                [f64::from(c.heater), f64::from(c.cooler), f64::from(c.window)]
            );
        }
    }

    #[test]
    fn the_observation_shows_the_next_outside_temperature() {
        let mut env = TempReg::new(TempRegScenario::Standard.params(), TempRegReward::V41, 12);
        let mut obs = [0.0; OBSERVATION_LEN];
        let mut previous_next = None;
        for _ in 0..288 {
            env.observe_exact(&mut obs);
            if let Some(next) = previous_next {
                assert_eq!(obs[OBS_OUTSIDE], next);
            }
            previous_next = Some(obs[OBS_NEXT_OUTSIDE]);
            env.step(0);
        }
    }

    #[test]
    fn seasons_set_the_outside_curve_and_target_bounds() {
        let seasons = Climate::seasons();
        let mut env = TempReg::new(TempRegScenario::Standard.params(), TempRegReward::V41, 21);
        let mut seen = [0u32; 4];
        let episodes = 4000;
        for _ in 0..episodes {
            env.reset();
            let c = env.climate().clone();
            let index = seasons.iter().position(|s| *s == c).unwrap();
            seen[index] += 1;
            let lo = c.mean - c.fluctuation + c.noise_low;
            let hi = c.mean + c.fluctuation + c.noise_high;
            for t in 0..290 {
                let out = env.outside_at(t);
                assert!(out >= lo - 1e-9 && out <= hi + 1e-9, "{} {out}", c.name);
            }
            for _ in 0..288 {
                let s = env.schedule();
                assert!(s.target >= c.target_min && s.target <= c.target_max);
                assert!(s.next_target >= c.target_min && s.next_target <= c.target_max);
                env.step(1);
            }
        }
        for count in seen {
            assert!((f64::from(count) / f64::from(episodes) - 0.25).abs() < 0.03, "{seen:?}");
        }
    }

    #[test]
    fn the_curve_spans_two_days_of_sine() {
        assert_eq!(CURVE_SINE[0], 3.5f64.sin());
        assert_eq!(CURVE_SINE[CURVE_POINTS - 1], (3.5 + 4.0 * PI).sin());
        let min = CURVE_SINE.iter().copied().fold(f64::INFINITY, f64::min);
        let max = CURVE_SINE.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(min < -0.9999 && max > 0.9999);
    }

    #[test]
    fn a_seed_fixes_the_whole_episode() {
        let run = |seed| {
            let mut env = TempReg::new(TempRegScenario::Standard.params(), TempRegReward::V40, seed);
            let mut trace = Vec::new();
            let mut obs = [0.0; OBSERVATION_LEN];
            for t in 0..2 * 288 {
                env.observe_exact(&mut obs);
                trace.extend(obs);
                if env.step(t % ACTIONS).truncated {
                    env.reset();
                }
            }
            trace
        };
        assert_eq!(run(31), run(31));
        assert_ne!(run(31), run(32));
    }

    #[test]
    fn hot_scenario_starts_inside_at_50() {
        let mut env = TempReg::new(TempRegScenario::Hot.params(), TempRegReward::V40, 2);
        for _ in 0..20 {
            env.reset();
            assert_eq!(env.inside(), 50.0);
            assert!((40.0..=60.0).contains(&env.schedule().target));
            assert!((42.0 - 1e-9..=58.0 + 1e-9).contains(&env.outside_at(0)));
        }
    }

    /// Under the `first-target` reading an episode starts at its first target, and every
    /// other draw is SPEC's: the same seed gives the same climate, curve and targets; the
    /// hot climate keeps its fixed start.
    #[test]
    fn the_first_target_reading_starts_inside_at_the_target() {
        let at_target = Reading { inside_start: InsideStart::FirstTarget, ..Reading::default() };
        let standard = TempRegScenario::Standard.params();
        let mut spec = TempReg::new(standard.clone(), TempRegReward::V41, 8);
        let mut read = TempReg::with_reading(standard, TempRegReward::V41, at_target, 8);
        let mut apart = 0;
        for _ in 0..50 {
            spec.reset();
            read.reset();
            assert_eq!(read.inside(), read.schedule().target);
            assert_eq!(read.schedule(), spec.schedule());
            assert_eq!(read.outside_at(0), spec.outside_at(0));
            apart += usize::from((spec.inside() - spec.schedule().target).abs() > 0.5);
        }
        assert!(apart > 40, "SPEC's start is mostly outside the band: {apart} of 50");
        let mut hot = TempReg::with_reading(TempRegScenario::Hot.params(), TempRegReward::V41, at_target, 8);
        hot.reset();
        assert_eq!(hot.inside(), 50.0);
    }

    #[test]
    fn small_change_scenarios_draw_small_changes() {
        for (scenario, high) in [(TempRegScenario::SmallChanges, 4.0), (TempRegScenario::FastSmall, 2.0)] {
            let params = scenario.params();
            let mut rng = rng_from_seed(4);
            let mut s = schedule(&params, &mut rng);
            for _ in 0..500 {
                let change = (s.next_target - s.target).abs();
                assert!(change <= high, "{} {change}", scenario.name());
                while !s.advance(&mut rng) {}
            }
        }
    }

    #[test]
    fn invalid_params_are_named() {
        let mut p = TempRegScenario::Standard.params();
        p.switch_interval = 0;
        assert!(p.validate().unwrap_err().contains("switch_interval"));
        let mut p = TempRegScenario::Standard.params();
        p.change_low = 5.0;
        p.change_high = 1.0;
        assert!(p.validate().unwrap_err().contains("change range"));
    }
}
