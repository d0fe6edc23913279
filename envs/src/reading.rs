//! Readings of the env rules the dissertation leaves open. Each default is SPEC's
//! reading (`../shared/SPEC.md`); each other value is a variant to test whether a gap
//! to the published numbers hinges on it (`docs/choices.md`, Variants). One is no reading
//! but an ablation: V4.1 with one of its terms left out, to measure which term an agent's
//! shortfall comes with.

use serde::{Deserialize, Serialize};

/// The env rules a run reads one way or another; the default is SPEC's everywhere.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reading {
    /// When V4.1 pays its +20.
    pub bonus_step: BonusStep,
    /// Which of V4.1's terms it pays.
    pub v41_terms: V41Terms,
    /// How long MCV2's records last.
    pub mcv2_records: RecordScope,
    /// What MCV2's records start from.
    pub mcv2_record_start: RecordStart,
    /// Where the temperature envs' inside temperature starts an episode.
    pub inside_start: InsideStart,
}

/// The first inside temperature of a temperature episode. The seed does not say how V4
/// sets it; its hot test climate states one ("the inside temperature is 50 at the start
/// of every new episode"), which a rule drawing from the climate's range would not need.
/// Which it is moves the control score: an episode that starts far from its target
/// spends its first steps outside the band whatever the policy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InsideStart {
    /// SPEC: uniform in the season's [target min, target max], drawn apart from the target.
    #[default]
    Uniform,
    /// At the first target, inside its band from the first step. The uniform draw is still
    /// made, so every other draw of an episode is SPEC's.
    FirstTarget,
}

impl InsideStart {
    /// Every reading.
    pub const ALL: [Self; 2] = [Self::Uniform, Self::FirstTarget];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::FirstTarget => "first-target",
        }
    }
}

/// The step on which V4.1's +20 for being within 1° of the next target is paid. The
/// seed says "at time 1 before the switch", which fits both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BonusStep {
    /// SPEC: the step taken when the countdown shows 1, the one that causes the switch.
    #[default]
    #[serde(rename = "taken-at-1")]
    TakenAt1,
    /// The step before, whose new observation shows countdown 1.
    #[serde(rename = "shows-1")]
    Shows1,
}

impl BonusStep {
    /// Every reading.
    pub const ALL: [Self; 2] = [Self::TakenAt1, Self::Shows1];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::TakenAt1 => "taken-at-1",
            Self::Shows1 => "shows-1",
        }
    }

    /// The countdown, as it stood when the action was taken, of the step that is paid.
    pub fn countdown(self) -> u32 {
        match self {
            Self::TakenAt1 => 1,
            Self::Shows1 => 2,
        }
    }
}

/// Which of V4.1's two terms beyond V4.2's band penalty are paid: SPEC's V4.1 pays both.
/// Leaving one out is an ablation, not a reading of the seed: V4.2 leaves out both, and our
/// agents hold V4.2's band as the dissertation's do but not V4.1's (docs/results/README.md,
/// gap 2), so each term alone says which of them the band is given up for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum V41Terms {
    /// SPEC: the energy term on every step and the +20 at the switch.
    #[default]
    All,
    /// The +20 and the band penalty, no energy term.
    WithoutEnergy,
    /// The energy term and the band penalty, no +20.
    WithoutBonus,
}

impl V41Terms {
    /// Every choice.
    pub const ALL: [Self; 3] = [Self::All, Self::WithoutEnergy, Self::WithoutBonus];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::WithoutEnergy => "without-energy",
            Self::WithoutBonus => "without-bonus",
        }
    }

    /// Whether the energy term is paid.
    pub fn energy(self) -> bool {
        self != Self::WithoutEnergy
    }

    /// Whether the +20 is paid.
    pub fn bonus(self) -> bool {
        self != Self::WithoutBonus
    }
}

/// How long MCV2's best-speed and furthest-point records last. The seed's "a new highest
/// absolute velocity" and "a new furthest distance towards the goal" do not say over what.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RecordScope {
    /// SPEC: records start afresh with every episode.
    #[default]
    Episode,
    /// Records carry over from episode to episode of an env copy, so bonuses grow rare.
    Training,
}

impl RecordScope {
    /// Every reading.
    pub const ALL: [Self; 2] = [Self::Episode, Self::Training];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::Episode => "episode",
            Self::Training => "training",
        }
    }
}

/// What MCV2's records are before their first step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RecordStart {
    /// SPEC: best speed 0 and furthest point the start position, so the first step that
    /// moves earns the speed bonus.
    #[default]
    Start,
    /// The first step's speed and progress set the records and earn nothing.
    FirstStep,
}

impl RecordStart {
    /// Every reading.
    pub const ALL: [Self; 2] = [Self::Start, Self::FirstStep];

    /// The name in configs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::Start => "start",
            Self::FirstStep => "first-step",
        }
    }
}
