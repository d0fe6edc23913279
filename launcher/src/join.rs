//! `launcher join TICKET --actors N`: actors for a learner on another host; `launcher
//! relay TICKET --listen ENDPOINT --ticket-out FILE`: a relay for such joiners.

use protocol::LearnerStatus;
use runtime::{JoinOrders, Observer};

use crate::cli::{JoinArgs, RelayArgs};

/// Prints the joiner's or relay's lines on stderr; the learner's host shows the progress.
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
    let orders = JoinOrders {
        ticket: args.ticket.clone(),
        actors: args.actors,
        envs_per_actor: args.envs_per_actor,
        patience: args.patience,
    };
    for end in runtime::join(&orders, &mut Lines)? {
        eprintln!("actor of slot {} (incarnation {}): {}", end.slot.slot, end.slot.incarnation, end.reason);
    }
    Ok(())
}

/// Relays the run until it ends.
///
/// # Errors
/// A bad endpoint or ticket, or a relay the learner does not let in.
pub fn relay(args: &RelayArgs) -> anyhow::Result<()> {
    let orders = runtime::RelayOrders {
        ticket: args.ticket.clone(),
        listen: args.listen.clone(),
        beyond_loopback: args.listen_beyond_loopback,
        ticket_out: args.ticket_out.clone(),
    };
    runtime::relay(&orders, &mut Lines)
}
