//! MountainCar (chapter 3): Gymnasium's `MountainCar-v0` dynamics, the MCV1 and MCV2
//! reward structures, and the test scenarios of section 3.4 as parameter sets.

use std::f64::consts::PI;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::env::{Env, Step};
use crate::reading::{Reading, RecordScope, RecordStart};
use crate::seeding::{EnvRng, rng_from_seed};

/// Gymnasium's speed limit, the same in every scenario.
pub const MAX_SPEED: f64 = 0.07;
/// Number of actions: 0 push left, 1 no push, 2 push right.
pub const ACTIONS: usize = 3;
/// Observation: position and velocity.
pub const OBSERVATION_LEN: usize = 2;

/// Which way the terrain faces. Scenarios are data, so the mirrored track is a value of
/// this field rather than a different environment type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Orientation {
    /// Goal on the right, wall on the left: Gymnasium's track.
    GoalRight,
    /// The track mirrored about the goal (x' = 1 - x): goal on the left, wall on the right.
    GoalLeft,
}

/// Every number that defines a MountainCar scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MountainCarParams {
    /// Acceleration added per push.
    pub force: f64,
    /// Strength of the slope term `cos(3x) * gravity`.
    pub gravity: f64,
    /// Lowest position; the wall when the goal is on the right.
    pub min_position: f64,
    /// Highest position; the wall when the goal is on the left.
    pub max_position: f64,
    /// Goal: reached at `x >= goal` moving right, or `x <= goal` moving left when mirrored.
    pub goal_position: f64,
    /// Lower bound of the uniform start position.
    pub start_low: f64,
    /// Upper bound of the uniform start position.
    pub start_high: f64,
    /// Steps after which the episode is truncated.
    pub max_steps: u32,
    /// Which way the track faces.
    pub orientation: Orientation,
}

/// The named scenarios of section 3.4.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MountainCarScenario {
    /// Gymnasium's `MountainCar-v0`.
    Standard,
    /// Force 0.01.
    Force001,
    /// Force 0.05.
    Force005,
    /// Force 0.1.
    Force01,
    /// Gravity 1.5x (0.00375), 300 steps.
    Steep,
    /// Track mirrored about the goal.
    Mirrored,
    /// Track extended by one valley (2π/3) to the left, 400 steps.
    Extended,
}

impl MountainCarScenario {
    /// Every scenario, in the order of the dissertation.
    pub const ALL: [Self; 7] = [
        Self::Standard,
        Self::Force001,
        Self::Force005,
        Self::Force01,
        Self::Steep,
        Self::Mirrored,
        Self::Extended,
    ];

    /// The name used on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Standard => "standard",
            Self::Force001 => "force-0.01",
            Self::Force005 => "force-0.05",
            Self::Force01 => "force-0.1",
            Self::Steep => "steep",
            Self::Mirrored => "mirrored",
            Self::Extended => "extended",
        }
    }

    /// The scenario's parameters.
    pub fn params(self) -> MountainCarParams {
        let standard = MountainCarParams {
            force: 0.001,
            gravity: 0.0025,
            min_position: -1.2,
            max_position: 0.6,
            goal_position: 0.5,
            start_low: -0.6,
            start_high: -0.4,
            max_steps: 200,
            orientation: Orientation::GoalRight,
        };
        let valley = 2.0 * PI / 3.0;
        match self {
            Self::Standard => standard,
            Self::Force001 => MountainCarParams { force: 0.01, ..standard },
            Self::Force005 => MountainCarParams { force: 0.05, ..standard },
            Self::Force01 => MountainCarParams { force: 0.1, ..standard },
            Self::Steep => MountainCarParams { gravity: 0.00375, max_steps: 300, ..standard },
            Self::Mirrored => MountainCarParams {
                min_position: 0.4,
                max_position: 2.2,
                goal_position: 0.5,
                start_low: 1.4,
                start_high: 1.6,
                orientation: Orientation::GoalLeft,
                ..standard
            },
            Self::Extended => MountainCarParams {
                min_position: -1.2 - valley,
                start_low: -0.6 - valley,
                start_high: -0.4 - valley,
                max_steps: 400,
                ..standard
            },
        }
    }
}

/// The reward structures of section 3.1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MountainCarReward {
    /// -1 every step.
    V1,
    /// MCV1 plus +0.1 for a new best speed and +0.1 for a new furthest point towards the goal.
    V2,
}

/// MCV2's per-episode records and the bonus they pay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mcv2Records {
    /// Highest |velocity| seen this episode (starts at 0).
    pub best_speed: f64,
    /// Furthest progress towards the goal seen this episode (starts at the start).
    pub furthest: f64,
}

impl Mcv2Records {
    /// Bonus for a new best speed and one for a new furthest point.
    pub const BONUS: f64 = 0.1;

    /// Records at the start of an episode whose progress coordinate is `start_progress`.
    pub fn new(start_progress: f64) -> Self {
        Self { best_speed: 0.0, furthest: start_progress }
    }

    /// Records no step can beat before it sets them: the [`RecordStart::FirstStep`] reading.
    fn unset() -> Self {
        Self { best_speed: f64::INFINITY, furthest: f64::INFINITY }
    }

    /// True until a step has set them, under the [`RecordStart::FirstStep`] reading.
    fn is_unset(&self) -> bool {
        self.best_speed == f64::INFINITY
    }

    /// Bonus for reaching `velocity` and `progress` (position measured towards the
    /// goal); each record is compared before it is updated.
    pub fn bonus(&mut self, velocity: f64, progress: f64) -> f64 {
        let speed = velocity.abs();
        if self.is_unset() {
            (self.best_speed, self.furthest) = (speed, progress);
            return 0.0;
        }
        let mut bonus = 0.0;
        if speed > self.best_speed {
            bonus += Self::BONUS;
        }
        if progress > self.furthest {
            bonus += Self::BONUS;
        }
        self.best_speed = self.best_speed.max(speed);
        self.furthest = self.furthest.max(progress);
        bonus
    }
}

/// What an episode did, for the evaluation metrics (never the training reward).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MountainCarEpisode {
    /// Position the episode started from.
    pub start_position: f64,
    /// Steps taken; the MCV1 score of the episode is minus this.
    pub steps: u32,
    /// The goal was reached (terminated) within the step limit.
    pub reached_goal: bool,
}

/// A MountainCar environment: one scenario, one reward structure, one random stream.
#[derive(Clone, Debug)]
pub struct MountainCar {
    params: MountainCarParams,
    reward: MountainCarReward,
    rng: EnvRng,
    position: f64,
    velocity: f64,
    episode: MountainCarEpisode,
    records: Mcv2Records,
    reading: Reading,
}

impl MountainCar {
    /// Builds the env and starts a first episode drawn from `seed`.
    pub fn new(params: MountainCarParams, reward: MountainCarReward, seed: u64) -> Self {
        Self::with_reading(params, reward, Reading::default(), seed)
    }

    /// [`MountainCar::new`] with MCV2's records read as `reading` says.
    pub fn with_reading(
        params: MountainCarParams,
        reward: MountainCarReward,
        reading: Reading,
        seed: u64,
    ) -> Self {
        let mut env = Self {
            params,
            reward,
            rng: rng_from_seed(seed),
            position: 0.0,
            velocity: 0.0,
            episode: MountainCarEpisode { start_position: 0.0, steps: 0, reached_goal: false },
            records: Mcv2Records::new(0.0),
            reading,
        };
        env.reset();
        // Records that last the whole training start from the first episode's start.
        env.records = env.fresh_records();
        env
    }

    /// The scenario's parameters.
    pub fn params(&self) -> &MountainCarParams {
        &self.params
    }

    /// The exact state (position, velocity).
    pub fn state(&self) -> (f64, f64) {
        (self.position, self.velocity)
    }

    /// The current episode so far.
    pub fn episode(&self) -> MountainCarEpisode {
        self.episode
    }

    /// Starts an episode from an explicit state instead of a random one.
    ///
    /// # Errors
    /// If the position is off the track or the speed exceeds [`MAX_SPEED`].
    pub fn reset_to(&mut self, position: f64, velocity: f64) -> Result<(), String> {
        let p = &self.params;
        if !(p.min_position..=p.max_position).contains(&position) {
            return Err(format!(
                "start position {position} is off the track [{}, {}]",
                p.min_position, p.max_position
            ));
        }
        if !(-MAX_SPEED..=MAX_SPEED).contains(&velocity) {
            return Err(format!("start velocity {velocity} is outside [-{MAX_SPEED}, {MAX_SPEED}]"));
        }
        self.start_episode(position, velocity);
        Ok(())
    }

    fn start_episode(&mut self, position: f64, velocity: f64) {
        self.position = position;
        self.velocity = velocity;
        self.episode = MountainCarEpisode { start_position: position, steps: 0, reached_goal: false };
        if self.reading.mcv2_records == RecordScope::Episode {
            self.records = self.fresh_records();
        }
    }

    /// The records of a new episode (or, with [`RecordScope::Training`], of the env).
    fn fresh_records(&self) -> Mcv2Records {
        match self.reading.mcv2_record_start {
            RecordStart::Start => Mcv2Records::new(self.progress()),
            RecordStart::FirstStep => Mcv2Records::unset(),
        }
    }

    /// Position measured in the direction of the goal.
    fn progress(&self) -> f64 {
        match self.params.orientation {
            Orientation::GoalRight => self.position,
            Orientation::GoalLeft => -self.position,
        }
    }
}

impl Env for MountainCar {
    fn observation_len(&self) -> usize {
        OBSERVATION_LEN
    }

    fn action_count(&self) -> usize {
        ACTIONS
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = rng_from_seed(seed);
    }

    fn reset(&mut self) {
        let position = self.rng.random_range(self.params.start_low..=self.params.start_high);
        self.start_episode(position, 0.0);
    }

    fn step(&mut self, action: usize) -> Step {
        assert!(action < ACTIONS, "MountainCar action {action} is not in 0..{ACTIONS}");
        let p = &self.params;
        // Gymnasium's order of operations, so trajectories agree bit for bit.
        let push = (action as f64 - 1.0) * p.force;
        let terminated = match p.orientation {
            Orientation::GoalRight => {
                self.velocity += push - (3.0 * self.position).cos() * p.gravity;
                self.velocity = self.velocity.clamp(-MAX_SPEED, MAX_SPEED);
                self.position += self.velocity;
                self.position = self.position.clamp(p.min_position, p.max_position);
                if self.position == p.min_position && self.velocity < 0.0 {
                    self.velocity = 0.0;
                }
                self.position >= p.goal_position && self.velocity >= 0.0
            }
            Orientation::GoalLeft => {
                self.velocity += push + (3.0 * (1.0 - self.position)).cos() * p.gravity;
                self.velocity = self.velocity.clamp(-MAX_SPEED, MAX_SPEED);
                self.position += self.velocity;
                self.position = self.position.clamp(p.min_position, p.max_position);
                if self.position == p.max_position && self.velocity > 0.0 {
                    self.velocity = 0.0;
                }
                self.position <= p.goal_position && self.velocity <= 0.0
            }
        };
        self.episode.steps += 1;
        self.episode.reached_goal = terminated;
        // Gymnasium's TimeLimit marks the limit step truncated even when it also terminates.
        let truncated = self.episode.steps >= p.max_steps;
        let reward = match self.reward {
            MountainCarReward::V1 => -1.0,
            MountainCarReward::V2 => -1.0 + self.records.bonus(self.velocity, self.progress()),
        };
        Step { reward, terminated, truncated }
    }

    fn observe(&self, out: &mut [f32]) {
        out[0] = self.position as f32;
        out[1] = self.velocity as f32;
    }

    fn observe_exact(&self, out: &mut [f64]) {
        out[0] = self.position;
        out[1] = self.velocity;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standard(reward: MountainCarReward) -> MountainCar {
        MountainCar::new(MountainCarScenario::Standard.params(), reward, 0)
    }

    #[test]
    fn one_step_matches_the_formula() {
        let mut env = standard(MountainCarReward::V1);
        env.reset_to(-0.5, 0.0).unwrap();
        let step = env.step(2);
        let v = 0.001 - (3.0f64 * -0.5).cos() * 0.0025;
        assert_eq!(env.state(), (-0.5 + v, v));
        assert_eq!(step, Step { reward: -1.0, terminated: false, truncated: false });
    }

    #[test]
    fn the_wall_stops_the_car() {
        let mut env = standard(MountainCarReward::V1);
        env.reset_to(-1.19, -0.05).unwrap();
        env.step(0);
        assert_eq!(env.state(), (-1.2, 0.0));
        // Moving away from the wall keeps the velocity.
        env.step(2);
        assert!(env.state().1 > 0.0);
    }

    #[test]
    fn speed_is_clipped() {
        let mut env = standard(MountainCarReward::V1);
        env.reset_to(-0.5, 0.07).unwrap();
        env.step(2);
        assert_eq!(env.state().1, MAX_SPEED);
        env.reset_to(-0.5, -0.07).unwrap();
        env.step(0);
        assert_eq!(env.state().1, -MAX_SPEED);
    }

    #[test]
    fn goal_terminates_only_when_moving_forward() {
        let mut env = standard(MountainCarReward::V1);
        env.reset_to(0.49, 0.02).unwrap();
        let step = env.step(2);
        assert!(step.terminated && !step.truncated);
        assert!(env.episode().reached_goal);
        // Past the goal but rolling back: the position clip at 0.6 does not end it.
        env.reset_to(0.6, -0.0).unwrap();
        let step = env.step(0);
        assert!(!step.terminated, "moving left at {:?}", env.state());
    }

    #[test]
    fn truncation_after_the_step_limit() {
        let mut env = standard(MountainCarReward::V1);
        env.reset_to(-0.5, 0.0).unwrap();
        for t in 1..=200 {
            let step = env.step(1);
            assert!(!step.terminated);
            assert_eq!(step.truncated, t == 200, "step {t}");
        }
        assert_eq!(env.episode().steps, 200);
        assert!(!env.episode().reached_goal);
    }

    #[test]
    fn steep_has_stronger_gravity_and_300_steps() {
        let p = MountainCarScenario::Steep.params();
        assert_eq!((p.gravity, p.max_steps), (0.00375, 300));
        let mut env = MountainCar::new(p, MountainCarReward::V1, 0);
        env.reset_to(-0.2, 0.0).unwrap();
        env.step(1);
        assert_eq!(env.state().1, -(3.0f64 * -0.2).cos() * 0.00375);
    }

    #[test]
    fn force_scenarios_change_only_the_push() {
        for (scenario, force) in [
            (MountainCarScenario::Force001, 0.01f64),
            (MountainCarScenario::Force005, 0.05),
            (MountainCarScenario::Force01, 0.1),
        ] {
            let p = scenario.params();
            let base = MountainCarScenario::Standard.params();
            assert_eq!(MountainCarParams { force: base.force, ..p.clone() }, base);
            let mut env = MountainCar::new(p, MountainCarReward::V1, 0);
            env.reset_to(std::f64::consts::FRAC_PI_6, 0.0).unwrap();
            env.step(2);
            // cos(3 * pi/6) is ~0, so the push alone moves the car, up to the speed limit.
            assert!((env.state().1 - force.min(MAX_SPEED)).abs() < 1e-12, "{}", scenario.name());
        }
    }

    /// The mirrored track is the standard one seen in a mirror: with mirrored actions, the
    /// position is 1 - x and the velocity -v at every step.
    #[test]
    fn mirrored_track_mirrors_the_standard_trajectory() {
        let mut standard = standard(MountainCarReward::V1);
        let mut mirrored = MountainCar::new(MountainCarScenario::Mirrored.params(), MountainCarReward::V1, 0);
        standard.reset_to(-0.52, 0.0).unwrap();
        mirrored.reset_to(1.52, 0.0).unwrap();
        let mut reached = false;
        for t in 0..200 {
            let (x, v) = standard.state();
            let action = if v >= 0.0 { 2 } else { 0 };
            let a = standard.step(action);
            let b = mirrored.step(2 - action);
            let (xm, vm) = mirrored.state();
            let (x2, v2) = standard.state();
            assert!((xm - (1.0 - x2)).abs() < 1e-9 && (vm + v2).abs() < 1e-12, "step {t} from {x},{v}");
            assert_eq!((a.terminated, a.truncated), (b.terminated, b.truncated), "step {t}");
            if a.terminated {
                reached = true;
                break;
            }
        }
        assert!(reached);
    }

    #[test]
    fn mirrored_wall_is_on_the_right() {
        let mut env = MountainCar::new(MountainCarScenario::Mirrored.params(), MountainCarReward::V1, 0);
        env.reset_to(2.19, 0.05).unwrap();
        env.step(2);
        assert_eq!(env.state(), (2.2, 0.0));
        env.reset_to(0.51, -0.02).unwrap();
        assert!(env.step(0).terminated);
    }

    /// cos(3x) has period 2π/3, so the extended track is the standard one shifted left by
    /// one valley, until the car reaches the old wall's position.
    #[test]
    fn extended_track_repeats_the_valley() {
        let valley = 2.0 * PI / 3.0;
        let p = MountainCarScenario::Extended.params();
        assert_eq!(p.max_steps, 400);
        let mut extended = MountainCar::new(p, MountainCarReward::V1, 0);
        let mut standard = standard(MountainCarReward::V1);
        extended.reset_to(-0.5 - valley, 0.0).unwrap();
        standard.reset_to(-0.5, 0.0).unwrap();
        for _ in 0..30 {
            extended.step(0);
            standard.step(0);
            let (xe, ve) = extended.state();
            let (xs, vs) = standard.state();
            assert!((xe + valley - xs).abs() < 1e-9 && (ve - vs).abs() < 1e-9);
        }
        // The wall moved left with the track.
        extended.reset_to(-1.2 - valley + 0.01, -0.05).unwrap();
        extended.step(0);
        assert_eq!(extended.state(), (-1.2 - valley, 0.0));
    }

    #[test]
    fn mcv2_bonus_for_each_new_record() {
        let mut records = Mcv2Records::new(-0.5);
        // Faster and further: both bonuses.
        assert!((records.bonus(0.01, -0.49) - 0.2).abs() < 1e-15);
        // Same speed, further: only the position bonus (ties pay nothing).
        assert!((records.bonus(-0.01, -0.48) - 0.1).abs() < 1e-15);
        // Faster backwards, not further: only the speed bonus.
        assert!((records.bonus(-0.02, -0.6) - 0.1).abs() < 1e-15);
        // Neither.
        assert_eq!(records.bonus(0.0, -0.5), 0.0);
        assert_eq!(records, Mcv2Records { best_speed: 0.02, furthest: -0.48 });
    }

    /// Under the training-long reading, a second episode that repeats the first one's
    /// moves beats no record; under SPEC's it earns the same bonuses again.
    #[test]
    fn mcv2_records_over_training_carry_across_episodes() {
        let returns = |scope: RecordScope| {
            let reading = Reading { mcv2_records: scope, ..Reading::default() };
            let mut env = MountainCar::with_reading(
                MountainCarScenario::Standard.params(),
                MountainCarReward::V2,
                reading,
                0,
            );
            let mut episode = || {
                env.reset_to(-0.5, 0.0).unwrap();
                (0..20).map(|_| env.step(2).reward).sum::<f64>()
            };
            [episode(), episode()]
        };
        let [first, again] = returns(RecordScope::Episode);
        assert!(first > -20.0 + 3.0 && (again - first).abs() < 1e-12, "{first} {again}");
        let [first_training, second_training] = returns(RecordScope::Training);
        assert!((first_training - first).abs() < 1e-12, "{first_training}");
        assert_eq!(second_training, -20.0);
    }

    /// Under the first-step reading, the first step sets the records and earns nothing.
    #[test]
    fn mcv2_records_set_by_the_first_step_pay_from_the_second() {
        let reading = Reading { mcv2_record_start: RecordStart::FirstStep, ..Reading::default() };
        let mut env = MountainCar::with_reading(
            MountainCarScenario::Standard.params(),
            MountainCarReward::V2,
            reading,
            0,
        );
        env.reset_to(-0.5, 0.0).unwrap();
        assert_eq!(env.step(2).reward, -1.0);
        let second = env.step(2).reward;
        assert!((second - (-0.8)).abs() < 1e-12, "{second}");
        let mut spec = standard(MountainCarReward::V2);
        spec.reset_to(-0.5, 0.0).unwrap();
        assert!((spec.step(2).reward - (-0.8)).abs() < 1e-12);
    }

    #[test]
    fn mcv2_rewards_in_the_env() {
        let mut env = standard(MountainCarReward::V2);
        env.reset_to(-0.5, 0.0).unwrap();
        // First push right: faster (0 -> v) and further (-0.5 -> -0.5 + v).
        let r = env.step(2).reward;
        assert!((r - (-0.8)).abs() < 1e-12, "{r}");
        // Coasting downhill to the left from the right side: choose a state that slows.
        env.reset_to(-0.5, 0.0).unwrap();
        let r = env.step(1).reward;
        // cos(-1.5) > 0 so the car accelerates left: new speed record, not further.
        assert!((r - (-0.9)).abs() < 1e-12, "{r}");
    }

    #[test]
    fn mirrored_mcv2_progress_is_towards_the_left_goal() {
        let mut env = MountainCar::new(MountainCarScenario::Mirrored.params(), MountainCarReward::V2, 0);
        env.reset_to(1.5, 0.0).unwrap();
        let r = env.step(0).reward;
        assert!((r - (-0.8)).abs() < 1e-12, "moving left is progress: {r}");
    }

    #[test]
    fn seeded_starts_are_uniform_in_the_start_range_and_reproducible() {
        for scenario in MountainCarScenario::ALL {
            let p = scenario.params();
            let mut a = MountainCar::new(p.clone(), MountainCarReward::V1, 11);
            let mut b = MountainCar::new(p.clone(), MountainCarReward::V1, 11);
            let mut sum = 0.0;
            for _ in 0..2000 {
                a.reset();
                b.reset();
                let (x, v) = a.state();
                assert_eq!((x, v), b.state());
                assert!(x >= p.start_low && x <= p.start_high && v == 0.0);
                sum += x;
            }
            let mean = sum / 2000.0;
            assert!((mean - (p.start_low + p.start_high) / 2.0).abs() < 0.005, "{}", scenario.name());
        }
    }

    #[test]
    fn out_of_range_start_is_refused() {
        let mut env = standard(MountainCarReward::V1);
        assert!(env.reset_to(-1.3, 0.0).unwrap_err().contains("off the track"));
        assert!(env.reset_to(0.0, 0.08).unwrap_err().contains("velocity"));
    }

    #[test]
    #[should_panic(expected = "not in 0..3")]
    fn invalid_action_panics() {
        standard(MountainCarReward::V1).step(3);
    }
}
