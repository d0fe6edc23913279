//! Counts the joiners a listening session refused at authentication, by reason.
//!
//! Zenoh refuses a session whose user or password is wrong while it opens the transport,
//! before anything reaches this crate, and tells only its `tracing` log (a `debug` event
//! of `zenoh_transport::unicast::establishment::accept` carrying the user/password
//! extension's error, zenoh-transport's `ext/auth/usrpwd.rs`). So the process's global
//! `tracing` subscriber is this counter, which listens to that one target and ignores
//! every other event. The messages it reads are Zenoh's; `tests/tests/remote.rs` checks
//! that a forged password is counted, so a Zenoh that words them otherwise fails there.

use std::collections::BTreeMap;
use std::sync::{Mutex, OnceLock};

use tracing_core::field::{Field, Visit};
use tracing_core::metadata::LevelFilter;
use tracing_core::span::{Attributes, Id, Record};
use tracing_core::subscriber::Interest;
use tracing_core::{Event, Metadata, Subscriber};

/// Where Zenoh logs why it refused a link while opening a session.
const ACCEPT_TARGET: &str = "zenoh_transport::unicast::establishment::accept";
/// What the user/password extension's errors start with.
const USRPWD_ERROR: &str = "UsrPwd extension - Recv";

/// The refusals counted so far in this process, by reason.
fn counts() -> &'static Mutex<BTreeMap<&'static str, u64>> {
    static COUNTS: OnceLock<Mutex<BTreeMap<&'static str, u64>>> = OnceLock::new();
    COUNTS.get_or_init(Mutex::default)
}

/// The reason of a refusal that Zenoh's `message` gives, if it is one of authentication.
fn reason(message: &str) -> Option<&'static str> {
    if !message.contains(USRPWD_ERROR) {
        return None;
    }
    Some(if message.contains("Invalid password") {
        "wrong-password"
    } else if message.contains("Invalid user") {
        "unknown-user"
    } else if message.contains("Expected extension") {
        "no-credentials"
    } else {
        "malformed-credentials"
    })
}

/// Starts counting, once per process; later calls do nothing.
///
/// # Errors
/// If the process already has another global `tracing` subscriber: refusals cannot be
/// counted then, and saying so beats reporting none.
pub fn start_counting() -> Result<(), String> {
    static STARTED: OnceLock<Result<(), String>> = OnceLock::new();
    STARTED
        .get_or_init(|| {
            tracing_core::dispatcher::set_global_default(tracing_core::Dispatch::new(RefusalCounter))
                .map_err(|e| format!("refused authentications cannot be counted: {e}"))
        })
        .clone()
}

/// The refusals counted so far in this process, by reason.
pub fn refused_authentications() -> BTreeMap<&'static str, u64> {
    counts().lock().unwrap_or_else(std::sync::PoisonError::into_inner).clone()
}

struct RefusalCounter;

fn is_accept(metadata: &Metadata<'_>) -> bool {
    metadata.is_event()
        && metadata.target() == ACCEPT_TARGET
        && *metadata.level() <= tracing_core::Level::DEBUG
}

/// The `message` field of an event.
#[derive(Default)]
struct MessageOf(String);

impl Visit for MessageOf {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl Subscriber for RefusalCounter {
    fn register_callsite(&self, metadata: &'static Metadata<'static>) -> Interest {
        if is_accept(metadata) { Interest::always() } else { Interest::never() }
    }

    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        is_accept(metadata)
    }

    fn max_level_hint(&self) -> Option<LevelFilter> {
        Some(LevelFilter::DEBUG)
    }

    fn new_span(&self, _: &Attributes<'_>) -> Id {
        // No span is ever enabled; a span needs an id all the same.
        Id::from_u64(1)
    }

    fn record(&self, _: &Id, _: &Record<'_>) {}

    fn record_follows_from(&self, _: &Id, _: &Id) {}

    fn event(&self, event: &Event<'_>) {
        let mut message = MessageOf::default();
        event.record(&mut message);
        if let Some(reason) = reason(&message.0) {
            *counts().lock().unwrap_or_else(std::sync::PoisonError::into_inner).entry(reason).or_default() +=
                1;
            eprintln!("network: refused a joining host's session ({reason})");
        }
    }

    fn enter(&self, _: &Id) {}

    fn exit(&self, _: &Id) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenohs_authentication_errors_are_read_by_reason() {
        for (message, expected) in [
            ("UsrPwd extension - Recv OpenSyn. Invalid password.", Some("wrong-password")),
            ("UsrPwd extension - Recv OpenSyn. Invalid user.", Some("unknown-user")),
            ("UsrPwd extension - Recv InitSyn. Expected extension.", Some("no-credentials")),
            ("UsrPwd extension - Recv OpenSyn. Decoding error.", Some("malformed-credentials")),
            ("Received a close message (reason MAX_LINKS)", None),
        ] {
            assert_eq!(reason(message), expected, "{message}");
        }
    }
}
