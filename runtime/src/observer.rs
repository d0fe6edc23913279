//! What a driver tells whoever watches a run: the learner's status as it comes, lines
//! for the user, the end. The launcher's progress bar is the observer of its runs.

use protocol::LearnerStatus;

/// Watches a training run from its driver's thread.
pub trait Observer {
    /// The learner published its status (about every 100 ms while training).
    fn status(&mut self, status: &LearnerStatus);
    /// A line the user should read: an actor restarted, files of a crashed run removed.
    fn note(&mut self, line: &str);
    /// Training ended, well or not.
    fn finish(&mut self);
}
