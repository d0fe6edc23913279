//! Target rules: how the value `V(s')` of the next state in the regression target
//! `R + γ^k · bootstrap · V(s')` is formed, which is all that separates DQN from DDQN;
//! and advantage learning's correction, which either rule's target may take.

use serde::{Deserialize, Serialize};

/// A target rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetRule {
    /// Q-learning's target as DQN (Mnih et al., 2015) forms it: the target network picks
    /// and rates the next action, `max_a' Q_target(s', a')`. As in the paper but for the
    /// loss, which is the config's (the paper clips the TD error, our Huber).
    QLearning,
    /// Double Q-learning's target as DDQN (van Hasselt et al., 2016) forms it: the online
    /// network picks, the target network rates, `Q_target(s', argmax_a' Q_online(s', a'))`.
    /// As in the paper.
    Double,
}

impl TargetRule {
    /// Every rule, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::QLearning, Self::Double];

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::QLearning => "q-learning",
            Self::Double => "double",
        }
    }

    /// Whether the rule reads the online network's Q-values of the next states.
    pub fn uses_online_next(self) -> bool {
        self == Self::Double
    }

    /// `V(s')` from the target network's Q-values of the next state and, for the rules
    /// that read them, the online network's (ignored otherwise).
    pub fn next_state_value(self, next_q_target: &[f32], next_q_online: &[f32]) -> f32 {
        match self {
            Self::QLearning => next_q_target[kernels::argmax(next_q_target)],
            Self::Double => next_q_target[kernels::argmax(next_q_online)],
        }
    }
}

/// Advantage learning's correction (Bellemare et al., 2016, "Increasing the action gap"),
/// subtracted from the target of `Q(s, taken)`: `α · (max_b Q_target(s, b) − Q_target(s,
/// taken))`, all by the target network as in the paper's DQN. At the fixed point the best
/// action keeps its value and every other falls below it by its gap over 1 − α, so a
/// regression whose errors are larger than the gaps still ranks the actions (the planner's
/// gaps are a median 0.39 against states whose values spread with sd 22.5:
/// `actor/examples/action_gaps.rs`).
pub(crate) fn advantage_correction(alpha: f32, current_q_target: &[f32], taken: usize) -> f32 {
    alpha * (current_q_target[kernels::argmax(current_q_target)] - current_q_target[taken])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_values_on_hand_made_q() {
        let next_q_target = [1.0, 5.0, 2.0];
        let next_q_online = [0.0, 1.0, 9.0];
        // Q-learning: the target network's max, 5.
        assert_eq!(TargetRule::QLearning.next_state_value(&next_q_target, &next_q_online), 5.0);
        assert_eq!(TargetRule::QLearning.next_state_value(&next_q_target, &[]), 5.0);
        // Double: the online network picks action 2, which the target network rates 2.
        assert_eq!(TargetRule::Double.next_state_value(&next_q_target, &next_q_online), 2.0);
        // Ties go to the first action.
        assert_eq!(TargetRule::Double.next_state_value(&next_q_target, &[3.0, 3.0, 1.0]), 1.0);
    }

    #[test]
    fn advantage_corrections_on_hand_made_q() {
        let q = [1.0, 5.0, 2.0];
        // The best action is not corrected; the others by α times their gap to it.
        assert_eq!(advantage_correction(0.5, &q, 1), 0.0);
        assert_eq!(advantage_correction(0.5, &q, 0), 2.0);
        assert_eq!(advantage_correction(0.9, &q, 2), 0.9 * 3.0);
        assert_eq!(advantage_correction(0.0, &q, 0), 0.0);
    }
}
