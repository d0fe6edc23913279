//! A relay between joining hosts and a listening learner: `launcher relay TICKET
//! --listen ENDPOINT --ticket-out RELAY_TICKET`.
//!
//! ```text
//! joiner × N ──▶ relay (a Zenoh router, near the joiners) ──▶ learner's --listen endpoint
//!            ◀── weights fanned out here       ◀── each snapshot once per relay
//! ```
//!
//! The relay's ticket is the learner's with the relay's endpoint (and, on a `quic/`
//! endpoint, the relay's own TLS authority, made for this launch): joiners use it as they
//! would the learner's, and the learner sees their slot requests and messages as if they
//! had connected to it. docs/scaling.md says when one pays.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use protocol::{LearnerStatus, Message};
use transport::Link;
use transport::network::{self, Authority, ZenohLink};

use crate::observer::Observer;
use crate::remote::{Ticket, check_endpoint};
use crate::run_dir::private_file;

/// How long the relay stays up after the learner said the run is over, for the last
/// status to reach every joiner.
const LAST_WORDS: Duration = Duration::from_secs(1);
/// How long the relay waits for the learner's status between looks at signals.
const WATCH_INTERVAL: Duration = Duration::from_millis(100);

/// What `launcher relay` is asked to do.
#[derive(Clone, Debug)]
pub struct RelayOrders {
    /// The learner's ticket.
    pub ticket: PathBuf,
    /// Where joiners connect to the relay (`tcp/ADDR:PORT` or `quic/ADDR:PORT`).
    pub listen: String,
    /// Whether `listen` may be reachable from other hosts.
    pub beyond_loopback: bool,
    /// Where the relay's ticket goes (`rw-------`).
    pub ticket_out: PathBuf,
}

/// The users file beside the relay's ticket, for Zenoh.
fn users_file(ticket_out: &Path) -> PathBuf {
    let name = ticket_out.file_name().map_or_else(|| "ticket".into(), |name| name.to_string_lossy());
    ticket_out.with_file_name(format!(".{name}.users"))
}

/// Relays the learner of `orders.ticket` to joiners until the learner says the run is
/// over (then `Ok`) or a signal comes.
///
/// # Errors
/// A usage error for a bad endpoint or ticket; a relay that cannot listen, reach the
/// learner, or write its ticket.
pub fn relay(orders: &RelayOrders, observer: &mut dyn Observer) -> anyhow::Result<()> {
    check_endpoint(&orders.listen, orders.beyond_loopback)?;
    let upstream = Ticket::read(&orders.ticket)?;
    let run = upstream.run_id()?;
    network::termination_requested();
    if !crate::joiner::wait_for_listener(&upstream.endpoint, &mut |line| observer.note(line), None)? {
        return Ok(());
    }
    let authority = network::is_encrypted(&orders.listen).then(Authority::generate).transpose()?;
    let identity = match &authority {
        Some(authority) => Some(authority.server_identity(network::endpoint_host(&orders.listen)?)?),
        None => None,
    };
    let users = users_file(&orders.ticket_out);
    let session = network::relay(
        &upstream.endpoint,
        upstream.authority.as_deref(),
        &orders.listen,
        &upstream.credentials(),
        &users,
        identity.as_ref(),
    )
    .map_err(|e| {
        anyhow::anyhow!(
            "the relay could not listen on {} or was not let in by the learner at {} ({e})",
            orders.listen,
            upstream.endpoint
        )
    })?;
    let ticket = Ticket {
        endpoint: orders.listen.clone(),
        authority: authority.as_ref().map(Authority::certificate_pem).transpose()?,
        ..upstream.clone()
    };
    let text = toml::to_string(&ticket).context("writing the relay's ticket")?;
    // A file left by an earlier relay keeps its mode when opened: make a new one.
    drop(std::fs::remove_file(&orders.ticket_out));
    private_file()
        .truncate(true)
        .open(&orders.ticket_out)
        .and_then(|mut file| file.write_all(text.as_bytes()))
        .with_context(|| format!("writing {}", orders.ticket_out.display()))?;
    observer.note(&format!(
        "relaying {} for joiners on {} (ticket: {})",
        upstream.endpoint,
        orders.listen,
        orders.ticket_out.display()
    ));
    let mut status = ZenohLink::watcher(&session, &run)?;
    let over = 'watch: loop {
        status.wait(WATCH_INTERVAL)?;
        while let Some(message) = status.receive()? {
            if matches!(message, Message::Status(LearnerStatus { finished: true, .. })) {
                break 'watch true;
            }
        }
        if network::termination_requested() {
            break false;
        }
    };
    if over {
        std::thread::sleep(LAST_WORDS);
        observer.note("the run finished");
    }
    drop(std::fs::remove_file(users));
    Ok(())
}
