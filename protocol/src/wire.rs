//! The byte encoding of messages: a fixed header, then a body.
//!
//! ```text
//! offset  0  magic "RLSM"          4 bytes
//!         4  protocol version      u16, little-endian
//!         6  kind                  u8  (see `Kind`)
//!         7  reserved              u8, zero
//!         8  body length           u32, little-endian
//!        12  CRC-32 of the body    u32, little-endian
//!        16  body
//! ```
//!
//! Small bodies are postcard. Transition batches and weights put their numbers after a
//! short postcard part as raw little-endian arrays, because decoding `Vec<f32>` through
//! serde costs ten times a copy (measured with postcard 1.1). Decoding never panics:
//! every length is checked against the bytes that are there before anything is
//! allocated, and every failure is a [`DecodeError`].

use serde::{Deserialize, Serialize};

use crate::{
    ActorStats, Channel, Control, FinishedEpisode, LearnerStatus, NetworkLayout, TransitionBatch,
    WeightSnapshot,
};

/// First bytes of every message.
pub const MAGIC: [u8; 4] = *b"RLSM";
/// Version of this encoding; a peer with another one is refused. 2: batches carry each
/// transition's step count (n-step returns); 3: a layout carries its one-hot input.
pub const PROTOCOL_VERSION: u16 = 3;
/// Bytes before the body.
pub const HEADER_LEN: usize = 16;

/// Any message of the protocol.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// Actor → learner.
    Transitions(TransitionBatch),
    /// Learner → actors.
    Weights(WeightSnapshot),
    /// Learner → actors and launcher.
    Status(LearnerStatus),
    /// Actor → learner.
    Stats(ActorStats),
    /// Launcher → everyone.
    Control(Control),
}

/// The kind byte of the header.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// [`Message::Transitions`].
    Transitions = 1,
    /// [`Message::Weights`].
    Weights = 2,
    /// [`Message::Status`].
    Status = 3,
    /// [`Message::Stats`].
    Stats = 4,
    /// [`Message::Control`].
    Control = 5,
}

impl Kind {
    fn from_byte(byte: u8) -> Option<Self> {
        [Kind::Transitions, Kind::Weights, Kind::Status, Kind::Stats, Kind::Control]
            .into_iter()
            .find(|kind| *kind as u8 == byte)
    }
}

/// Why bytes were not a message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Fewer bytes than a header.
    #[error("message of {0} bytes is shorter than the {HEADER_LEN}-byte header")]
    TooShort(usize),
    /// The first bytes are not [`MAGIC`].
    #[error("message does not start with the protocol's magic bytes")]
    BadMagic,
    /// Another protocol version.
    #[error("message uses protocol version {theirs}, this program speaks version {ours}")]
    Version {
        /// Ours, [`PROTOCOL_VERSION`].
        ours: u16,
        /// The sender's.
        theirs: u16,
    },
    /// An unknown kind byte.
    #[error("message kind {0} is unknown")]
    UnknownKind(u8),
    /// The header's length disagrees with the bytes that came.
    #[error("message header declares a {declared}-byte body but {actual} bytes follow")]
    Length {
        /// From the header.
        declared: usize,
        /// Present.
        actual: usize,
    },
    /// The body's checksum does not match.
    #[error("message body fails its checksum")]
    Checksum,
    /// The body does not hold a message of its kind.
    #[error("malformed {kind:?} message: {reason}")]
    Body {
        /// From the header.
        kind: Kind,
        /// What was wrong.
        reason: String,
    },
}

impl DecodeError {
    /// A short, stable name of the failure, for counting.
    pub fn reason(&self) -> &'static str {
        match self {
            DecodeError::TooShort(_) => "too-short",
            DecodeError::BadMagic => "bad-magic",
            DecodeError::Version { .. } => "version",
            DecodeError::UnknownKind(_) => "unknown-kind",
            DecodeError::Length { .. } => "length",
            DecodeError::Checksum => "checksum",
            DecodeError::Body { .. } => "body",
        }
    }
}

impl Kind {
    /// The channel that carries messages of this kind.
    pub fn channel(self) -> Channel {
        match self {
            Kind::Transitions | Kind::Stats => Channel::ToLearner,
            Kind::Weights => Channel::Weights,
            Kind::Status => Channel::Status,
            Kind::Control => Channel::Control,
        }
    }
}

impl Message {
    /// The header's kind byte for this message.
    pub fn kind(&self) -> Kind {
        match self {
            Message::Transitions(_) => Kind::Transitions,
            Message::Weights(_) => Kind::Weights,
            Message::Status(_) => Kind::Status,
            Message::Stats(_) => Kind::Stats,
            Message::Control(_) => Kind::Control,
        }
    }

    /// Writes the message into `out`, replacing what it held (its allocation is reused).
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.clear();
        out.resize(HEADER_LEN, 0);
        let mut body = std::mem::take(out);
        match self {
            Message::Transitions(batch) => encode_transitions(batch, &mut body),
            Message::Weights(snapshot) => encode_weights(snapshot, &mut body),
            Message::Status(status) => body = postcard_extend(status, body),
            Message::Stats(stats) => body = postcard_extend(stats, body),
            Message::Control(control) => body = postcard_extend(control, body),
        }
        let body_len = u32::try_from(body.len() - HEADER_LEN).expect("a message body fits in 4 GiB");
        let checksum = crc32fast::hash(&body[HEADER_LEN..]);
        body[0..4].copy_from_slice(&MAGIC);
        body[4..6].copy_from_slice(&PROTOCOL_VERSION.to_le_bytes());
        body[6] = self.kind() as u8;
        body[7] = 0;
        body[8..12].copy_from_slice(&body_len.to_le_bytes());
        body[12..16].copy_from_slice(&checksum.to_le_bytes());
        *out = body;
    }

    /// The message in `bytes`.
    ///
    /// # Errors
    /// Whatever makes `bytes` not a complete, intact message of this protocol version.
    pub fn decode(bytes: &[u8]) -> Result<Message, DecodeError> {
        if bytes.len() < HEADER_LEN {
            return Err(DecodeError::TooShort(bytes.len()));
        }
        if bytes[0..4] != MAGIC {
            return Err(DecodeError::BadMagic);
        }
        let version = u16::from_le_bytes([bytes[4], bytes[5]]);
        if version != PROTOCOL_VERSION {
            return Err(DecodeError::Version { ours: PROTOCOL_VERSION, theirs: version });
        }
        let kind = Kind::from_byte(bytes[6]).ok_or(DecodeError::UnknownKind(bytes[6]))?;
        let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
        let body = &bytes[HEADER_LEN..];
        if declared != body.len() {
            return Err(DecodeError::Length { declared, actual: body.len() });
        }
        if crc32fast::hash(body) != u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) {
            return Err(DecodeError::Checksum);
        }
        let malformed = |reason: String| DecodeError::Body { kind, reason };
        match kind {
            Kind::Transitions => decode_transitions(body).map(Message::Transitions),
            Kind::Weights => decode_weights(body).map(Message::Weights),
            Kind::Status => postcard_whole(body).map(Message::Status),
            Kind::Stats => postcard_whole(body).map(Message::Stats),
            Kind::Control => postcard_whole(body).map(Message::Control),
        }
        .map_err(malformed)
    }
}

fn postcard_extend<T: Serialize>(value: &T, out: Vec<u8>) -> Vec<u8> {
    postcard::to_extend(value, out).expect("protocol types always serialise")
}

fn postcard_whole<T: for<'de> Deserialize<'de>>(body: &[u8]) -> Result<T, String> {
    let (value, rest) = postcard::take_from_bytes(body).map_err(|e| e.to_string())?;
    if !rest.is_empty() {
        return Err(format!("{} bytes after the end", rest.len()));
    }
    Ok(value)
}

/// The postcard part of a transition batch; the arrays follow it.
#[derive(Serialize, Deserialize)]
struct TransitionsHead<Episodes> {
    actor: u32,
    incarnation: u32,
    sequence: u64,
    actor_env_steps: u64,
    weights_version: u64,
    observation_len: u32,
    count: u32,
    finished_episodes: Episodes,
}

fn encode_transitions(batch: &TransitionBatch, out: &mut Vec<u8>) {
    let head = TransitionsHead {
        actor: batch.actor,
        incarnation: batch.incarnation,
        sequence: batch.sequence,
        actor_env_steps: batch.actor_env_steps,
        weights_version: batch.weights_version,
        observation_len: u32::try_from(batch.observation_len).expect("observations are short"),
        count: u32::try_from(batch.len()).expect("a batch holds fewer than 2^32 transitions"),
        finished_episodes: batch.finished_episodes.as_slice(),
    };
    *out = postcard_extend(&head, std::mem::take(out));
    out.reserve(4 * (batch.observations.len() * 2 + batch.len()) + 3 * batch.len());
    put_f32s(&batch.observations, out);
    put_f32s(&batch.next_observations, out);
    put_f32s(&batch.rewards, out);
    out.extend_from_slice(&batch.actions);
    out.extend(batch.terminated.iter().map(|&t| u8::from(t)));
    out.extend_from_slice(&batch.steps);
}

fn decode_transitions(body: &[u8]) -> Result<TransitionBatch, String> {
    let (head, mut rest): (TransitionsHead<Vec<FinishedEpisode>>, _) =
        postcard::take_from_bytes(body).map_err(|e| e.to_string())?;
    let count = head.count as usize;
    let values = count.checked_mul(head.observation_len as usize).ok_or("sizes overflow")?;
    let expected =
        values.checked_mul(8).and_then(|v| v.checked_add(count.checked_mul(7)?)).ok_or("sizes overflow")?;
    if rest.len() != expected {
        return Err(format!(
            "{count} transitions of {} values need {expected} bytes of arrays, found {}",
            head.observation_len,
            rest.len()
        ));
    }
    let observations = take_f32s(&mut rest, values);
    let next_observations = take_f32s(&mut rest, values);
    let rewards = take_f32s(&mut rest, count);
    let (actions, rest) = rest.split_at(count);
    let (flags, steps) = rest.split_at(count);
    if let Some(position) = steps.iter().position(|&k| k == 0) {
        return Err(format!("transition {position} spans 0 env steps"));
    }
    let terminated = flags
        .iter()
        .map(|&flag| match flag {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(format!("terminal flag {other} is neither 0 nor 1")),
        })
        .collect::<Result<Vec<bool>, String>>()?;
    Ok(TransitionBatch {
        actor: head.actor,
        incarnation: head.incarnation,
        sequence: head.sequence,
        actor_env_steps: head.actor_env_steps,
        weights_version: head.weights_version,
        observation_len: head.observation_len as usize,
        observations,
        actions: actions.to_vec(),
        rewards,
        next_observations,
        terminated,
        steps: steps.to_vec(),
        finished_episodes: head.finished_episodes,
    })
}

/// The postcard part of a weight snapshot; the parameters follow it.
#[derive(Serialize, Deserialize)]
struct WeightsHead<Layout> {
    version: u64,
    learner_updates: u64,
    env_steps: u64,
    layout: Layout,
}

fn encode_weights(snapshot: &WeightSnapshot, out: &mut Vec<u8>) {
    let head = WeightsHead {
        version: snapshot.version,
        learner_updates: snapshot.learner_updates,
        env_steps: snapshot.env_steps,
        layout: &snapshot.layout,
    };
    *out = postcard_extend(&head, std::mem::take(out));
    out.reserve(4 * snapshot.parameters.len());
    put_f32s(&snapshot.parameters, out);
}

fn decode_weights(body: &[u8]) -> Result<WeightSnapshot, String> {
    let (head, mut rest): (WeightsHead<NetworkLayout>, _) =
        postcard::take_from_bytes(body).map_err(|e| e.to_string())?;
    head.layout.check()?;
    let count = head.layout.parameter_count();
    if rest.len() != 4 * count {
        return Err(format!("the layout has {count} parameters but {} bytes follow", rest.len()));
    }
    Ok(WeightSnapshot {
        version: head.version,
        learner_updates: head.learner_updates,
        env_steps: head.env_steps,
        layout: head.layout,
        parameters: take_f32s(&mut rest, count),
    })
}

fn put_f32s(values: &[f32], out: &mut Vec<u8>) {
    out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
}

/// Reads `count` floats off the front of `bytes`, which the caller checked is long enough.
fn take_f32s(bytes: &mut &[u8], count: usize) -> Vec<f32> {
    let (values, rest) = bytes.split_at(4 * count);
    *bytes = rest;
    values.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ActorCredit;

    fn batch() -> TransitionBatch {
        let mut batch = TransitionBatch::new(1, 2);
        batch.incarnation = 2;
        batch.sequence = 7;
        batch.actor_env_steps = 99;
        batch.weights_version = 4;
        batch.push(&[0.5, -1.0], 2, -1.0, &[0.25, 3.0], false, 3);
        batch.push(&[0.25, 3.0], 0, 10.0, &[f32::MIN_POSITIVE, -0.0], true, 1);
        batch.finished_episodes.push(FinishedEpisode { steps: 57, total_reward: -56.5 });
        batch
    }

    fn layout() -> NetworkLayout {
        let one_hot = Some(crate::OneHot { input: 1, count: 2, keep_value: true });
        NetworkLayout { one_hot, ..NetworkLayout::scaled(&[(-1.0, 1.0), (0.0, 2.0)], vec![3], 2, false) }
    }

    fn weights(layout: NetworkLayout) -> Message {
        let parameters = (0..layout.parameter_count()).map(|i| i as f32 * 0.5 - 3.0).collect();
        Message::Weights(WeightSnapshot {
            version: 3,
            learner_updates: 300,
            env_steps: 900,
            layout,
            parameters,
        })
    }

    fn one_of_each() -> Vec<Message> {
        vec![
            Message::Transitions(batch()),
            Message::Transitions(TransitionBatch::new(0, 9)),
            weights(layout()),
            weights(NetworkLayout { one_hot: None, ..layout() }),
            Message::Status(LearnerStatus {
                episodes: 12,
                env_steps: 3_000,
                updates: 2_900,
                weights_version: 3,
                consumed: vec![ActorCredit { incarnation: 0, transitions: 1_500 }; 2],
                last_validation: Some(-140.5),
                finished: false,
            }),
            Message::Stats(ActorStats {
                actor: 1,
                incarnation: 0,
                env_steps: 10,
                episodes: 0,
                weights_version: 2,
                waiting_seconds: 0.25,
            }),
            Message::Control(Control::Stop),
            Message::Control(Control::Heartbeat),
        ]
    }

    #[test]
    fn every_message_comes_back_as_it_went() {
        let mut bytes = Vec::new();
        for message in one_of_each() {
            message.encode(&mut bytes);
            assert_eq!(Message::decode(&bytes), Ok(message));
        }
    }

    #[test]
    fn another_version_is_refused_naming_both() {
        let mut bytes = Vec::new();
        Message::Control(Control::Stop).encode(&mut bytes);
        bytes[4..6].copy_from_slice(&7u16.to_le_bytes());
        let error = Message::decode(&bytes).unwrap_err();
        assert_eq!(error, DecodeError::Version { ours: PROTOCOL_VERSION, theirs: 7 });
        assert_eq!(error.to_string(), "message uses protocol version 7, this program speaks version 3");
        // The version before n-step transitions, whose batches carry no step counts.
        bytes[4..6].copy_from_slice(&1u16.to_le_bytes());
        let error = Message::decode(&bytes).unwrap_err().to_string();
        assert_eq!(error, "message uses protocol version 1, this program speaks version 3");
    }

    #[test]
    fn damage_is_named() {
        let mut bytes = Vec::new();
        Message::Transitions(batch()).encode(&mut bytes);
        assert_eq!(Message::decode(&bytes[..10]), Err(DecodeError::TooShort(10)));
        let declared = bytes.len() - HEADER_LEN;
        assert_eq!(
            Message::decode(&bytes[..bytes.len() - 1]),
            Err(DecodeError::Length { declared, actual: declared - 1 })
        );
        let mut flipped = bytes.clone();
        *flipped.last_mut().unwrap() ^= 0x10;
        assert_eq!(Message::decode(&flipped), Err(DecodeError::Checksum));
        let mut unknown = bytes.clone();
        unknown[6] = 42;
        assert_eq!(Message::decode(&unknown), Err(DecodeError::UnknownKind(42)));
        let mut magic = bytes;
        magic[0] = b'X';
        assert_eq!(Message::decode(&magic), Err(DecodeError::BadMagic));
    }

    /// A body that passes the checksum but lies about its sizes is still refused.
    #[test]
    fn inconsistent_bodies_are_refused() {
        let reseal = |bytes: &mut Vec<u8>| {
            let body_len = (bytes.len() - HEADER_LEN) as u32;
            let checksum = crc32fast::hash(&bytes[HEADER_LEN..]);
            bytes[8..12].copy_from_slice(&body_len.to_le_bytes());
            bytes[12..16].copy_from_slice(&checksum.to_le_bytes());
        };
        let mut bytes = Vec::new();
        Message::Transitions(batch()).encode(&mut bytes);
        bytes.pop();
        reseal(&mut bytes);
        assert!(matches!(Message::decode(&bytes), Err(DecodeError::Body { kind: Kind::Transitions, .. })));

        // The body ends with the two transitions' terminal flags, then their step counts.
        Message::Transitions(batch()).encode(&mut bytes);
        let last_flag = bytes.len() - 3;
        bytes[last_flag] = 2;
        reseal(&mut bytes);
        let error = Message::decode(&bytes).unwrap_err().to_string();
        assert!(error.contains("terminal flag 2"), "{error}");

        Message::Transitions(batch()).encode(&mut bytes);
        *bytes.last_mut().unwrap() = 0;
        reseal(&mut bytes);
        let error = Message::decode(&bytes).unwrap_err().to_string();
        assert!(error.contains("transition 1 spans 0 env steps"), "{error}");

        let mut bad_layout = layout();
        bad_layout.hidden.clear();
        let snapshot = WeightSnapshot {
            version: 0,
            learner_updates: 0,
            env_steps: 0,
            layout: bad_layout,
            parameters: vec![],
        };
        Message::Weights(snapshot).encode(&mut bytes);
        let error = Message::decode(&bytes).unwrap_err().to_string();
        assert!(error.contains("hidden layers is 0"), "{error}");
    }
}
