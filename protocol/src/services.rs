//! Names of a run's services. Every name carries the run id, so two runs on one host
//! never see each other's messages.

use std::fmt;

/// A run's identity on the host: lowercase letters, digits and dashes, at most 40.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    /// Longest accepted id; service names and shared-memory file names stay short.
    pub const MAX_LEN: usize = 40;

    /// Checks and wraps `id`.
    ///
    /// # Errors
    /// If it is empty, too long or holds other characters.
    pub fn new(id: &str) -> Result<Self, String> {
        let allowed = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-';
        if id.is_empty() || id.len() > Self::MAX_LEN || !id.chars().all(allowed) {
            return Err(format!(
                "run id {id:?} must be 1 to {} lowercase letters, digits or dashes",
                Self::MAX_LEN
            ));
        }
        Ok(Self(id.to_owned()))
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The service carrying `channel`'s messages in this run.
    pub fn service(&self, channel: Channel) -> String {
        format!("rlshape/{}/{}", self.0, channel.name())
    }

    /// Where actors on other hosts ask this run's learner for slots
    /// ([`crate::join`]).
    pub fn join_service(&self) -> String {
        format!("rlshape/{}/join", self.0)
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The streams of a run, each its own service.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Actors → learner: transition batches and actor statistics.
    ToLearner,
    /// Learner → actors: weight snapshots.
    Weights,
    /// Learner → actors and launcher: progress and credit.
    Status,
    /// Launcher → everyone: heartbeats and stop.
    Control,
    /// Event: something arrived for the learner.
    WakeLearner,
    /// Event: something arrived for the actors.
    WakeActors,
}

impl Channel {
    /// Every channel.
    pub const ALL: [Channel; 6] = [
        Channel::ToLearner,
        Channel::Weights,
        Channel::Status,
        Channel::Control,
        Channel::WakeLearner,
        Channel::WakeActors,
    ];

    /// The last part of the service name.
    pub fn name(self) -> &'static str {
        match self {
            Channel::ToLearner => "to-learner",
            Channel::Weights => "weights",
            Channel::Status => "status",
            Channel::Control => "control",
            Channel::WakeLearner => "wake-learner",
            Channel::WakeActors => "wake-actors",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_the_run() {
        let run = RunId::new("r12-ab").unwrap();
        assert_eq!(run.service(Channel::Weights), "rlshape/r12-ab/weights");
        let names: std::collections::HashSet<_> = Channel::ALL.iter().map(|c| run.service(*c)).collect();
        assert_eq!(names.len(), Channel::ALL.len());
        assert!(!names.contains(&run.join_service()));
    }

    #[test]
    fn odd_ids_are_refused() {
        for bad in ["", "Upper", "a/b", "a b", &"x".repeat(41)] {
            assert!(RunId::new(bad).is_err(), "{bad:?}");
        }
    }
}
