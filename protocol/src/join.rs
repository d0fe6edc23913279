//! The handshake of a host that joins a learner's run with actors over the network: it
//! asks for actor slots ([`JoinRequest`]), the learner grants them with what the actors
//! need to run, or refuses saying why ([`JoinReply`]).
//!
//! Both are postcard behind the wire's magic and protocol version, so a joiner of another
//! build is refused by version, and bytes that are not a handshake are an error, never a
//! panic.

use serde::{Deserialize, Serialize};

use crate::wire::{MAGIC, PROTOCOL_VERSION};

/// Largest handshake accepted: a run's config is a few kilobytes.
pub const MAX_HANDSHAKE_BYTES: usize = 1 << 20;

/// A joining host asks for actor slots.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinRequest {
    /// The joining host's name, for the run's summary.
    pub host: String,
    /// Actor slots it asks for.
    pub actors: u32,
}

/// One actor slot given to a joining host.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SlotGrant {
    /// The slot: the actor's number in the run, which picks its seed stream.
    pub slot: u32,
    /// How many actors held the slot before (its incarnation).
    pub incarnation: u32,
}

/// The learner's answer to a [`JoinRequest`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum JoinReply {
    /// Slots given out, with the run's `config.toml`, which the actors run by.
    Granted {
        /// The slots, as many as asked or fewer when fewer are free.
        slots: Vec<SlotGrant>,
        /// The run's config, as its `config.toml` holds it.
        config: String,
    },
    /// No slot given, and why.
    Refused(String),
}

/// Encodes a handshake message behind the magic and the protocol version.
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    postcard::to_extend(message, out).expect("handshake types always serialise")
}

/// Decodes a handshake message of this protocol version.
///
/// # Errors
/// Naming what makes `bytes` not one: size, magic, version or body.
pub fn decode<T: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<T, String> {
    if bytes.len() > MAX_HANDSHAKE_BYTES {
        return Err(format!("{} bytes, more than a handshake's {MAX_HANDSHAKE_BYTES}", bytes.len()));
    }
    let (head, body) =
        bytes.split_at_checked(6).ok_or_else(|| format!("{} bytes, too short", bytes.len()))?;
    if head[..4] != MAGIC {
        return Err("not a message of this protocol (bad magic)".to_owned());
    }
    let version = u16::from_le_bytes([head[4], head[5]]);
    if version != PROTOCOL_VERSION {
        return Err(format!("protocol version {version}, this build speaks {PROTOCOL_VERSION}"));
    }
    let (value, rest) = postcard::take_from_bytes(body).map_err(|e| format!("malformed: {e}"))?;
    if !rest.is_empty() {
        return Err(format!("malformed: {} bytes after the end", rest.len()));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handshakes_round_trip() {
        let request = JoinRequest { host: "box-2".into(), actors: 3 };
        assert_eq!(decode::<JoinRequest>(&encode(&request)).unwrap(), request);
        let reply = JoinReply::Granted {
            slots: vec![SlotGrant { slot: 2, incarnation: 1 }],
            config: "seed = 1\n".into(),
        };
        assert_eq!(decode::<JoinReply>(&encode(&reply)).unwrap(), reply);
    }

    #[test]
    fn what_is_not_a_handshake_is_named() {
        let mut other_version = encode(&JoinRequest { host: "h".into(), actors: 1 });
        other_version[4] ^= 0xff;
        let mut trailing = encode(&JoinRequest { host: "h".into(), actors: 1 });
        trailing.push(0);
        for (bytes, expected) in [
            (b"RL".to_vec(), "too short"),
            (b"XXXXXXXXXX".to_vec(), "bad magic"),
            (other_version, "protocol version"),
            (trailing, "after the end"),
            (vec![0; MAX_HANDSHAKE_BYTES + 1], "more than"),
        ] {
            let error = decode::<JoinRequest>(&bytes).unwrap_err();
            assert!(error.contains(expected), "{error}");
        }
    }
}
