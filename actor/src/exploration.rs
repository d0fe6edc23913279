//! Exploration: the ε an actor acts with, and the rate a run reports for all its actors.

use serde::{Deserialize, Serialize};

/// Linear decay from `start` to `end` over `steps` steps, constant afterwards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSchedule {
    /// Value at step 0.
    pub start: f64,
    /// Value from step `steps` on.
    pub end: f64,
    /// Length of the decay.
    pub steps: u64,
}

impl LinearSchedule {
    /// The value at `step`.
    pub fn value(&self, step: u64) -> f64 {
        if step >= self.steps {
            return self.end;
        }
        self.start + (self.end - self.start) * step as f64 / self.steps as f64
    }
}

/// How actors choose their exploration rate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Exploration {
    /// The dissertation's linear decay over the learner's env steps, the same for all.
    #[default]
    Linear,
    /// Ape-X's constant per-actor rates, ε_i = 0.4^(1 + 7 i / (N − 1)).
    Apex,
}

impl Exploration {
    /// Every kind, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::Linear, Self::Apex];

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Apex => "apex",
        }
    }

    /// The rate of actor `slot` among `actors` once the learner has `env_steps`.
    pub fn epsilon(self, schedule: &LinearSchedule, slot: u32, actors: u32, env_steps: u64) -> f64 {
        match self {
            Self::Linear => schedule.value(env_steps),
            Self::Apex => apex_epsilon(slot, actors),
        }
    }

    /// The mean rate over all `actors`, which a run reports.
    pub fn mean_epsilon(self, schedule: &LinearSchedule, actors: u32, env_steps: u64) -> f64 {
        match self {
            Self::Linear => schedule.value(env_steps),
            Self::Apex => {
                (0..actors).map(|slot| apex_epsilon(slot, actors)).sum::<f64>() / f64::from(actors.max(1))
            }
        }
    }
}

/// Ape-X's constant exploration rate of actor `slot` among `actors`: 0.4^(1 + 7 i/(N − 1)),
/// and 0.4 for a single actor.
pub fn apex_epsilon(slot: u32, actors: u32) -> f64 {
    let exponent = if actors <= 1 { 1.0 } else { 1.0 + 7.0 * f64::from(slot) / f64::from(actors - 1) };
    0.4f64.powf(exponent)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_schedule_decays_then_stays() {
        let s = LinearSchedule { start: 1.0, end: 0.05, steps: 100 };
        assert_eq!(s.value(0), 1.0);
        assert!((s.value(50) - 0.525).abs() < 1e-12);
        assert_eq!(s.value(100), 0.05);
        assert_eq!(s.value(10_000), 0.05);
    }

    #[test]
    fn apex_rates_span_0_4_to_0_4_to_the_8th() {
        assert_eq!(apex_epsilon(0, 1), 0.4);
        assert!((apex_epsilon(0, 8) - 0.4).abs() < 1e-12);
        assert!((apex_epsilon(7, 8) - 0.4f64.powi(8)).abs() < 1e-12);
        assert!(apex_epsilon(3, 8) < apex_epsilon(2, 8));
    }
}
