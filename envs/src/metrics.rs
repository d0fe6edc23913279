//! The dissertation's evaluation metrics (chapters 3 and 4; docs/choices.md), computed
//! from episode summaries (what happened), never from the training reward (what the agent
//! was paid).

use serde::Serialize;

use crate::mountain_car::{MountainCarEpisode, MountainCarParams};
use crate::spec::{AnyEnv, EpisodeSummary};
use crate::tempreg::TempRegEpisode;

/// Running mean and variance (Welford).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeanStat {
    n: u64,
    mean: f64,
    m2: f64,
}

impl MeanStat {
    /// Adds one value.
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let delta = x - self.mean;
        self.mean += delta / self.n as f64;
        self.m2 += delta * (x - self.mean);
    }

    /// Number of values.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Mean, `None` without values.
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// Standard error of the mean (sample standard deviation / √n), `None` below 2 values.
    pub fn std_error(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt() / (self.n as f64).sqrt())
    }
}

/// MCV1 score (minus the steps) and success of a set of episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ScoreStat {
    score: MeanStat,
    successes: u64,
}

impl ScoreStat {
    fn push(&mut self, e: &MountainCarEpisode) {
        self.score.push(-f64::from(e.steps));
        self.successes += u64::from(e.reached_goal);
    }

    fn success_rate(&self) -> Option<f64> {
        let n = self.score.count();
        (n > 0).then(|| self.successes as f64 / n as f64)
    }
}

/// Number of start-position buckets.
pub const START_BUCKETS: usize = 4;

/// MountainCar metrics: MCV1 score and success rate overall and per start bucket.
#[derive(Clone, Debug, PartialEq)]
pub struct MountainCarMetrics {
    bounds: [f64; START_BUCKETS + 1],
    all: ScoreStat,
    buckets: [ScoreStat; START_BUCKETS],
}

impl MountainCarMetrics {
    /// Metrics whose buckets split the scenario's start range into four equal parts (the
    /// standard [-0.6,-0.55), [-0.55,-0.5), [-0.5,-0.45), [-0.45,-0.4], shifted with it).
    pub fn new(params: &MountainCarParams) -> Self {
        let width = params.start_high - params.start_low;
        let bounds = std::array::from_fn(|k| {
            if k == START_BUCKETS {
                params.start_high
            } else {
                params.start_low + width * k as f64 / START_BUCKETS as f64
            }
        });
        Self { bounds, all: ScoreStat::default(), buckets: [ScoreStat::default(); START_BUCKETS] }
    }

    /// Index of the bucket holding `start`; the last bucket is closed on the right.
    pub fn bucket(&self, start: f64) -> usize {
        self.bounds[1..START_BUCKETS].iter().take_while(|&&edge| start >= edge).count()
    }

    /// Adds one finished episode.
    pub fn record(&mut self, episode: &MountainCarEpisode) {
        self.all.push(episode);
        self.buckets[self.bucket(episode.start_position)].push(episode);
    }

    /// The numbers to print.
    pub fn report(&self) -> MountainCarReport {
        MountainCarReport {
            mean_reward: self.all.score.mean(),
            mean_reward_stderr: self.all.score.std_error(),
            success_rate: self.all.success_rate(),
            buckets: self
                .buckets
                .iter()
                .enumerate()
                .map(|(k, b)| BucketReport {
                    start_low: self.bounds[k],
                    start_high: self.bounds[k + 1],
                    episodes: b.score.count(),
                    mean_reward: b.score.mean(),
                    mean_reward_stderr: b.score.std_error(),
                    success_rate: b.success_rate(),
                })
                .collect(),
        }
    }
}

/// MountainCar results, scored with the MCV1 reward whatever the training reward.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MountainCarReport {
    /// Mean MCV1 return: minus the mean number of steps.
    pub mean_reward: Option<f64>,
    /// Standard error of `mean_reward`.
    pub mean_reward_stderr: Option<f64>,
    /// Share of episodes that reached the goal, in [0, 1].
    pub success_rate: Option<f64>,
    /// The same per start-position bucket, left to right.
    pub buckets: Vec<BucketReport>,
}

/// MountainCar results of the episodes that started in one bucket.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BucketReport {
    /// Left edge (inclusive).
    pub start_low: f64,
    /// Right edge (exclusive, but inclusive for the last bucket).
    pub start_high: f64,
    /// Episodes that started here.
    pub episodes: u64,
    /// Mean MCV1 return.
    pub mean_reward: Option<f64>,
    /// Its standard error.
    pub mean_reward_stderr: Option<f64>,
    /// Share that reached the goal.
    pub success_rate: Option<f64>,
}

/// Temperature metrics, each a per-episode share averaged over episodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TempRegMetrics {
    control: MeanStat,
    control_shown_target: MeanStat,
    preheat: MeanStat,
    preheat_1deg: MeanStat,
    heater: MeanStat,
    cooler: MeanStat,
    window: MeanStat,
    energy: MeanStat,
}

impl TempRegMetrics {
    /// Adds one finished episode. An episode without a switch has no preheating share
    /// and is left out of that average only.
    pub fn record(&mut self, e: &TempRegEpisode) {
        let steps = f64::from(e.steps.max(1));
        self.control.push(f64::from(e.in_target_steps) / steps);
        self.control_shown_target.push(f64::from(e.in_shown_target_steps) / steps);
        if e.switches > 0 {
            self.preheat.push(f64::from(e.preheated_switches) / f64::from(e.switches));
            self.preheat_1deg.push(f64::from(e.preheated_switches_1deg) / f64::from(e.switches));
        }
        self.heater.push(f64::from(e.heater_steps) / steps);
        self.cooler.push(f64::from(e.cooler_steps) / steps);
        self.window.push(f64::from(e.window_steps) / steps);
        self.energy.push(0.5 * f64::from(e.heater_steps + e.cooler_steps) / steps);
    }

    /// The numbers to print.
    pub fn report(&self) -> TempRegReport {
        TempRegReport {
            control_score: self.control.mean(),
            control_score_stderr: self.control.std_error(),
            control_score_shown_target: self.control_shown_target.mean(),
            preheat_score: self.preheat.mean(),
            preheat_score_stderr: self.preheat.std_error(),
            preheat_score_1deg: self.preheat_1deg.mean(),
            heater: self.heater.mean(),
            cooler: self.cooler.mean(),
            window: self.window.mean(),
            energy_per_step: self.energy.mean(),
        }
    }
}

/// Temperature results; shares are fractions in [0, 1].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TempRegReport {
    /// Share of steps ending within 0.5 of the target in force.
    pub control_score: Option<f64>,
    /// Standard error of `control_score` across episodes.
    pub control_score_stderr: Option<f64>,
    /// Share of steps ending within 0.5 of the target the next observation shows (on a
    /// switch step the new one, where `control_score` reads the one in force).
    pub control_score_shown_target: Option<f64>,
    /// Share of switches after which the inside was within 0.5 of the new target.
    pub preheat_score: Option<f64>,
    /// Standard error of `preheat_score` across episodes.
    pub preheat_score_stderr: Option<f64>,
    /// Share of switches after which the inside was within 1.0 of the new target.
    pub preheat_score_1deg: Option<f64>,
    /// Share of steps with the heater on.
    pub heater: Option<f64>,
    /// Share of steps with the cooler on.
    pub cooler: Option<f64>,
    /// Share of steps with the window open.
    pub window: Option<f64>,
    /// 0.5 * (heater + cooler) per step.
    pub energy_per_step: Option<f64>,
}

/// The metrics of either env family.
#[derive(Clone, Debug, PartialEq)]
pub enum Metrics {
    /// For MountainCar episodes.
    MountainCar(MountainCarMetrics),
    /// For temperature episodes.
    TempReg(TempRegMetrics),
}

impl Metrics {
    /// Empty metrics fitting `env`'s family and scenario.
    pub fn for_env(env: &AnyEnv) -> Self {
        match env {
            AnyEnv::MountainCar(e) => Self::MountainCar(MountainCarMetrics::new(e.params())),
            AnyEnv::TempReg(_) => Self::TempReg(TempRegMetrics::default()),
        }
    }

    /// Adds one finished episode.
    ///
    /// # Panics
    /// If the summary comes from the other family.
    pub fn record(&mut self, summary: &EpisodeSummary) {
        match (self, summary) {
            (Self::MountainCar(m), EpisodeSummary::MountainCar(e)) => m.record(e),
            (Self::TempReg(m), EpisodeSummary::TempReg(e)) => m.record(e),
            _ => panic!("an episode of one env family was recorded in the metrics of the other"),
        }
    }

    /// The numbers to print.
    pub fn report(&self) -> MetricsReport {
        match self {
            Self::MountainCar(m) => MetricsReport::MountainCar(m.report()),
            Self::TempReg(m) => MetricsReport::TempReg(m.report()),
        }
    }
}

/// The report of either family; serialises as the family's own fields.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MetricsReport {
    /// MountainCar numbers.
    MountainCar(MountainCarReport),
    /// Temperature numbers.
    TempReg(TempRegReport),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mountain_car::MountainCarScenario;

    fn close(a: Option<f64>, b: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() < 1e-12)
    }

    #[test]
    fn mean_and_standard_error() {
        let mut s = MeanStat::default();
        assert_eq!((s.mean(), s.std_error()), (None, None));
        for x in [1.0, 2.0, 3.0, 4.0] {
            s.push(x);
        }
        assert!(close(s.mean(), 2.5));
        // Sample variance 5/3, so the standard error is sqrt(5/3) / 2.
        assert!(close(s.std_error(), (5.0f64 / 3.0).sqrt() / 2.0));
    }

    fn episode(start_position: f64, steps: u32, reached_goal: bool) -> MountainCarEpisode {
        MountainCarEpisode { start_position, steps, reached_goal }
    }

    #[test]
    fn mountain_car_scores_steps_and_successes_per_bucket() {
        let mut m = MountainCarMetrics::new(&MountainCarScenario::Standard.params());
        m.record(&episode(-0.58, 120, true));
        m.record(&episode(-0.57, 200, false));
        m.record(&episode(-0.52, 100, true));
        m.record(&episode(-0.41, 90, true));
        m.record(&episode(-0.4, 110, true));
        let r = m.report();
        assert!(close(r.mean_reward, -124.0));
        assert!(close(r.success_rate, 0.8));
        let counts: Vec<u64> = r.buckets.iter().map(|b| b.episodes).collect();
        assert_eq!(counts, [2, 1, 0, 2]);
        assert!(close(r.buckets[0].mean_reward, -160.0) && close(r.buckets[0].success_rate, 0.5));
        assert!(close(r.buckets[3].mean_reward, -100.0));
        assert_eq!((r.buckets[2].mean_reward, r.buckets[2].success_rate), (None, None));
        assert!(
            (r.buckets[1].start_low + 0.55).abs() < 1e-12 && (r.buckets[1].start_high + 0.5).abs() < 1e-12
        );
    }

    #[test]
    fn buckets_shift_with_the_scenario() {
        let m = MountainCarMetrics::new(&MountainCarScenario::Mirrored.params());
        assert_eq!([m.bucket(1.41), m.bucket(1.47), m.bucket(1.52), m.bucket(1.6)], [0, 1, 2, 3]);
        let m = MountainCarMetrics::new(&MountainCarScenario::Extended.params());
        let shift = -2.0 * std::f64::consts::PI / 3.0;
        assert_eq!([m.bucket(-0.59 + shift), m.bucket(-0.46 + shift)], [0, 2]);
    }

    #[test]
    fn temperature_shares_of_a_hand_built_episode() {
        let mut m = TempRegMetrics::default();
        m.record(&TempRegEpisode {
            steps: 288,
            in_target_steps: 144,
            in_shown_target_steps: 153,
            switches: 12,
            preheated_switches: 9,
            preheated_switches_1deg: 12,
            heater_steps: 72,
            cooler_steps: 36,
            window_steps: 288,
        });
        m.record(&TempRegEpisode {
            steps: 288,
            in_target_steps: 0,
            in_shown_target_steps: 3,
            switches: 12,
            preheated_switches: 3,
            preheated_switches_1deg: 6,
            heater_steps: 0,
            cooler_steps: 0,
            window_steps: 0,
        });
        let r = m.report();
        assert!(close(r.control_score, 0.25));
        assert!(close(r.control_score_shown_target, (153.0 + 3.0) / 288.0 / 2.0));
        assert!(close(r.preheat_score, 0.5) && close(r.preheat_score_1deg, 0.75));
        assert!(close(r.heater, 0.125) && close(r.cooler, 0.0625) && close(r.window, 0.5));
        assert!(close(r.energy_per_step, 0.5 * (72.0 + 36.0) / 288.0 / 2.0));
        assert!(close(r.control_score_stderr, 0.25));
    }
}
