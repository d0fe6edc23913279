//! Moves [`protocol::Message`]s between the launcher, the learner and the actors.
//!
//! Each process (or thread) holds one [`Link`] for its [`Role`]. The role fixes what it
//! may send and what it hears:
//!
//! | role | sends | hears |
//! |---|---|---|
//! | actor | transitions, actor stats | weights, learner status, control |
//! | learner | weights, learner status | transitions, actor stats, control |
//! | supervisor | control | learner status |
//! | gateway | transitions, actor stats (of remote actors) | weights, learner status, control |
//!
//! Three implementations: [`local`] over crossbeam channels, for the single-process mode
//! and tests, [`shm`] over iceoryx2 shared memory, one service per
//! [`protocol::Channel`], named by the run, and [`network`] over Zenoh, for actors on
//! other hosts, whose gateway on the learner's host joins the shared memory as one more
//! role. Bytes that are not a message are dropped
//! and counted in [`Rejected`], never passed on and never a panic.

use std::collections::BTreeMap;
use std::time::Duration;

use protocol::{Channel, DecodeError, Message};

pub mod local;
pub mod network;
pub mod shm;

/// Which end of the run a link serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Actor slot `n`.
    Actor(u32),
    /// The learner.
    Learner,
    /// The launcher watching the run.
    Supervisor,
    /// The learner host's bridge to actors on other hosts ([`network::Gateway`]): on
    /// shared memory it speaks for them as an actor does.
    Gateway,
}

impl Role {
    /// Channels this role publishes on.
    pub fn sends(self) -> &'static [Channel] {
        match self {
            Role::Actor(_) | Role::Gateway => &[Channel::ToLearner],
            Role::Learner => &[Channel::Weights, Channel::Status],
            Role::Supervisor => &[Channel::Control],
        }
    }

    /// Channels this role subscribes to, the most urgent first.
    pub fn hears(self) -> &'static [Channel] {
        match self {
            Role::Actor(_) | Role::Gateway => &[Channel::Control, Channel::Status, Channel::Weights],
            Role::Learner => &[Channel::Control, Channel::ToLearner],
            Role::Supervisor => &[Channel::Status],
        }
    }
}

/// A transport failure: a link could not be made or a message not sent.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The role may not send on that channel.
    #[error("a {role:?} does not send on the {channel:?} channel")]
    NotSender {
        /// Who tried.
        role: Role,
        /// Where.
        channel: Channel,
    },
    /// The other end is gone (in-process channels only).
    #[error("the {0:?} channel has no receiver left")]
    Disconnected(Channel),
    /// Nobody subscribes to a channel whose messages must not be lost.
    #[error("nobody receives on the {0:?} channel (is the learner running?)")]
    NoReceiver(Channel),
    /// The shared-memory layer failed.
    #[error("shared memory: {0}")]
    Shm(String),
    /// The network layer (Zenoh) failed, or a learner refused to let a host join.
    #[error("network: {0}")]
    Network(String),
}

/// Bytes dropped because they were not a valid message, by reason.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Rejected {
    /// All rejections.
    pub total: u64,
    /// Per [`DecodeError::reason`].
    pub by_reason: BTreeMap<&'static str, u64>,
    /// The newest rejection, for the error message.
    pub last: Option<DecodeError>,
}

impl Rejected {
    /// Counts one rejection.
    pub fn count(&mut self, error: DecodeError) {
        self.count_reason(error.reason());
        self.last = Some(error);
    }

    /// Counts one rejection of a message that decoded but may not pass (for example
    /// from an actor slot nobody was given).
    pub fn count_reason(&mut self, reason: &'static str) {
        self.total += 1;
        *self.by_reason.entry(reason).or_default() += 1;
    }
}

/// A link that sends encoded bytes: [`Link::send`] is [`send_encoded`] for it.
trait SendsBytes {
    /// The buffer messages are encoded into, kept between sends.
    fn buffer(&mut self) -> &mut Vec<u8>;
    /// Sends bytes on `channel` as they are.
    fn send_bytes(&mut self, channel: Channel, bytes: &[u8]) -> Result<(), TransportError>;
}

/// Encodes `message` into the link's buffer (its allocation reused) and sends it on its
/// channel.
fn send_encoded(link: &mut impl SendsBytes, message: &Message) -> Result<(), TransportError> {
    let mut encoded = std::mem::take(link.buffer());
    message.encode(&mut encoded);
    let sent = link.send_bytes(message.kind().channel(), &encoded);
    *link.buffer() = encoded;
    sent
}

/// One participant's connection to the run.
pub trait Link {
    /// Sends `message` on its channel to everyone who hears that channel.
    ///
    /// # Errors
    /// If this role does not send such messages, or the transport failed.
    fn send(&mut self, message: &Message) -> Result<(), TransportError>;

    /// The next message waiting for this role, most urgent channel first, or `None`.
    ///
    /// # Errors
    /// If the transport failed (not for invalid bytes: those are counted and skipped).
    fn receive(&mut self) -> Result<Option<Message>, TransportError>;

    /// Blocks until a message may have arrived for this role, or `timeout` passed.
    ///
    /// # Errors
    /// If the transport failed.
    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError>;

    /// True once the process was asked to terminate (SIGINT or SIGTERM).
    fn termination_requested(&self) -> bool;

    /// What was dropped as invalid so far.
    fn rejected(&self) -> &Rejected;
}
