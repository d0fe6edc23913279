//! The stepping interface every environment implements.

/// What one call to [`Env::step`] reports besides the new observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Reward of the env's reward structure for the transition just made.
    pub reward: f64,
    /// The episode reached a terminal state: its value has no bootstrap.
    pub terminated: bool,
    /// The episode hit its step limit: a learner still bootstraps from the next state.
    pub truncated: bool,
}

impl Step {
    /// True when the episode is over for either reason and the env must be reset.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// An episodic environment with discrete actions, stepped in place.
///
/// The env owns its random number generator, so a batch of copies seeded apart steps
/// independently and reproducibly. Neither `reset` nor `step` allocates; observations
/// are copied into a buffer the caller owns, such as one row of a batch matrix.
pub trait Env {
    /// Number of values in an observation.
    fn observation_len(&self) -> usize;
    /// Number of discrete actions; valid actions are `0..action_count()`.
    fn action_count(&self) -> usize;
    /// Restarts the env's random stream from `seed`; the next `reset` draws from it.
    fn reseed(&mut self, seed: u64);
    /// Starts a new episode, drawing its initial state from the env's own generator.
    fn reset(&mut self);
    /// Applies `action` and advances one step.
    ///
    /// # Panics
    /// If `action >= action_count()`.
    fn step(&mut self, action: usize) -> Step;
    /// Writes the observation the policy sees, as `f32`, into `out[..observation_len()]`.
    fn observe(&self, out: &mut [f32]);
    /// Writes the same observation at the env's full `f64` precision, for checking the
    /// dynamics against other implementations.
    fn observe_exact(&self, out: &mut [f64]);
}
