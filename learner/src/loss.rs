//! Losses: the regression loss on one TD error and its slope, which the update step
//! weights (PER's importance weights) and averages over the minibatch.

use serde::{Deserialize, Serialize};

/// The regression loss on the TD error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Loss {
    /// Mean squared error, as PyTorch's `mse_loss` (no factor ½), which the dissertation
    /// trains with; DQN's paper clips the error's slope to [−1, 1] instead, as Huber does.
    Mse,
    /// Huber loss with threshold 1, as PyTorch's `smooth_l1_loss`: DQN's clipped error.
    Huber,
}

impl Loss {
    /// The loss of one TD error `td` and its derivative with respect to `td`.
    pub fn value_and_slope(self, td: f32) -> (f32, f32) {
        match self {
            Self::Mse => (td * td, 2.0 * td),
            Self::Huber if td.abs() <= 1.0 => (0.5 * td * td, td),
            Self::Huber => (td.abs() - 0.5, td.signum()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn losses_and_slopes_on_hand_made_errors() {
        assert_eq!(Loss::Mse.value_and_slope(0.5), (0.25, 1.0));
        assert_eq!(Loss::Mse.value_and_slope(-2.0), (4.0, -4.0));
        // Huber: quadratic within 1, linear beyond, continuous at 1.
        assert_eq!(Loss::Huber.value_and_slope(0.5), (0.125, 0.5));
        assert_eq!(Loss::Huber.value_and_slope(-2.0), (1.5, -1.0));
        assert_eq!(Loss::Huber.value_and_slope(1.0), (0.5, 1.0));
        // Each slope is the loss's derivative.
        for loss in [Loss::Mse, Loss::Huber] {
            for td in [-3.0f32, -0.7, 0.2, 1.6] {
                let h = 1e-3;
                let numeric = (loss.value_and_slope(td + h).0 - loss.value_and_slope(td - h).0) / (2.0 * h);
                assert!((numeric - loss.value_and_slope(td).1).abs() < 1e-2, "{loss:?} at {td}");
            }
        }
    }
}
