//! `launcher join TICKET --actors N`: actors for a learner on another host.

use protocol::LearnerStatus;
use runtime::{JoinOrders, Observer};

use crate::cli::JoinArgs;

/// Prints the joiner's lines on stderr; the learner's host shows the progress.
struct Lines;

impl Observer for Lines {
    fn status(&mut self, _status: &LearnerStatus) {}

    fn note(&mut self, line: &str) {
        eprintln!("{line}");
    }

    fn finish(&mut self) {}
}

/// Runs the joined actors until the run ends.
///
/// # Errors
/// A refused join, a config this build cannot run, or a failing actor.
pub fn run(args: &JoinArgs) -> anyhow::Result<()> {
    let orders =
        JoinOrders { ticket: args.ticket.clone(), actors: args.actors, envs_per_actor: args.envs_per_actor };
    for end in runtime::join(&orders, &mut Lines)? {
        eprintln!("actor of slot {} (incarnation {}): {}", end.slot.slot, end.slot.incarnation, end.reason);
    }
    Ok(())
}
