//! The algorithms of the dissertation's chapter 2, each a named combination of the
//! learner's independent axes: a target rule, a network shape and a replay memory (the
//! loss and n-step returns are axes of their own, and combine with all of them).

use serde::{Deserialize, Serialize};

use crate::network::Network;
use crate::replay::ReplayKind;
use crate::target::TargetRule;

/// A named combination of the axes. Duelling and PER are built on DDQN, as in the
/// dissertation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Q-learning targets, a plain network, uniform replay.
    Dqn,
    /// Double targets, a plain network, uniform replay.
    Ddqn,
    /// Double targets, the duelling network, uniform replay.
    Dueling,
    /// Double targets, a plain network, proportional prioritised replay.
    Per,
}

impl Algorithm {
    /// Every named combination, in the order the command line lists them.
    pub const ALL: [Self; 4] = [Self::Dqn, Self::Ddqn, Self::Dueling, Self::Per];

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dqn => "dqn",
            Self::Ddqn => "ddqn",
            Self::Dueling => "dueling",
            Self::Per => "per",
        }
    }

    /// The algorithm called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|algorithm| algorithm.name() == name)
    }

    /// Its target rule, network and replay memory.
    pub fn axes(self) -> (TargetRule, Network, ReplayKind) {
        match self {
            Self::Dqn => (TargetRule::QLearning, Network::Plain, ReplayKind::Uniform),
            Self::Ddqn => (TargetRule::Double, Network::Plain, ReplayKind::Uniform),
            Self::Dueling => (TargetRule::Double, Network::Dueling, ReplayKind::Uniform),
            Self::Per => (TargetRule::Double, Network::Plain, ReplayKind::Prioritized),
        }
    }

    /// The algorithm that combines these axes, if one does.
    pub fn of(axes: (TargetRule, Network, ReplayKind)) -> Option<Self> {
        Self::ALL.into_iter().find(|algorithm| algorithm.axes() == axes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_algorithm_is_its_own_combination_and_names_round_trip() {
        for algorithm in Algorithm::ALL {
            assert_eq!(Algorithm::of(algorithm.axes()), Some(algorithm));
            assert_eq!(Algorithm::from_name(algorithm.name()), Some(algorithm));
        }
        assert_eq!(Algorithm::of((TargetRule::QLearning, Network::Dueling, ReplayKind::Prioritized)), None);
        assert_eq!(Algorithm::from_name("rainbow"), None);
    }
}
