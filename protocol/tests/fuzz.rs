//! The decoder against a million hostile inputs: random bytes, damaged messages, and
//! damaged bodies re-sealed with a correct length and checksum (so the body parser
//! itself is attacked, not only the header checks). None may panic; every rejection
//! is a `DecodeError`, counted by reason.

use std::collections::BTreeMap;
use std::sync::Mutex;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use protocol::wire::HEADER_LEN;
use protocol::{
    ActorCredit, ActorStats, Control, FinishedEpisode, LearnerStatus, Message, NetworkLayout,
    TransitionBatch, WeightSnapshot,
};

fn valid_messages() -> Vec<Vec<u8>> {
    let mut batch = TransitionBatch::new(1, 2);
    for k in 0..5 {
        batch.push(&[k as f32, -1.0], (k % 3) as u8, -1.0, &[0.5, k as f32], k == 4, 1);
    }
    batch.finished_episodes.push(FinishedEpisode { steps: 5, total_reward: -5.0 });
    let layout = NetworkLayout::scaled(&[(-1.2, 0.6), (-0.07, 0.07)], vec![4], 3, true);
    let parameters = vec![0.25; layout.parameter_count()];
    let messages = [
        Message::Transitions(batch),
        Message::Weights(WeightSnapshot {
            version: 2,
            learner_updates: 9,
            env_steps: 10,
            layout,
            parameters,
        }),
        Message::Status(LearnerStatus {
            consumed: vec![ActorCredit { incarnation: 1, transitions: 7 }],
            last_validation: Some(-150.0),
            ..LearnerStatus::default()
        }),
        Message::Stats(ActorStats { actor: 1, env_steps: 3, ..ActorStats::default() }),
        Message::Control(Control::Stop),
    ];
    messages
        .iter()
        .map(|m| {
            let mut bytes = Vec::new();
            m.encode(&mut bytes);
            bytes
        })
        .collect()
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, u8),
    Remove(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1..=255u8).prop_map(|(at, bits)| Mutation::Flip(at, bits)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Insert(at, byte)),
        any::<usize>().prop_map(Mutation::Remove),
    ]
}

fn damage(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for mutation in mutations {
        let len = bytes.len().max(1);
        match *mutation {
            Mutation::Flip(at, bits) if !bytes.is_empty() => bytes[at % len] ^= bits,
            Mutation::Truncate(at) => bytes.truncate(at % len),
            Mutation::Insert(at, byte) => bytes.insert(at % (bytes.len() + 1), byte),
            Mutation::Remove(at) if !bytes.is_empty() => drop(bytes.remove(at % len)),
            _ => {}
        }
    }
    bytes
}

/// Gives damaged bytes a header whose length and checksum match the damaged body.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= HEADER_LEN {
        let body_len = (bytes.len() - HEADER_LEN) as u32;
        let checksum = crc32fast_hash(&bytes[HEADER_LEN..]);
        bytes[8..12].copy_from_slice(&body_len.to_le_bytes());
        bytes[12..16].copy_from_slice(&checksum.to_le_bytes());
    }
    bytes
}

/// CRC-32 (IEEE), bit by bit: the test does not borrow the implementation it checks.
fn crc32fast_hash(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in bytes {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

#[test]
fn a_million_hostile_inputs_are_rejected_without_a_panic() {
    let counts: Mutex<BTreeMap<&'static str, u64>> = Mutex::new(BTreeMap::new());
    let decoded = Mutex::new(0u64);
    let check = |bytes: &[u8]| {
        match Message::decode(bytes) {
            Ok(_) => *decoded.lock().unwrap() += 1,
            Err(error) => *counts.lock().unwrap().entry(error.reason()).or_default() += 1,
        }
        Ok(())
    };
    let valid = valid_messages();
    let cases = |n| TestRunner::new(Config { cases: n, failure_persistence: None, ..Config::default() });

    cases(300_000).run(&prop::collection::vec(any::<u8>(), 0..300), |bytes| check(&bytes)).unwrap();
    let damaged = (0..valid.len(), prop::collection::vec(mutation(), 1..6));
    cases(350_000).run(&damaged, |(k, m)| check(&damage(valid[k].clone(), &m))).unwrap();
    cases(350_000).run(&damaged, |(k, m)| check(&reseal(damage(valid[k].clone(), &m)))).unwrap();

    let counts = counts.into_inner().unwrap();
    let rejected: u64 = counts.values().sum();
    let decoded = decoded.into_inner().unwrap();
    println!("rejections by reason: {counts:?}; decoded anyway: {decoded}");
    assert_eq!(rejected + decoded, 1_000_000);
    // Re-sealed damage must reach the body parser and be refused there.
    assert!(counts["body"] > 10_000, "{counts:?}");
    for reason in ["too-short", "bad-magic", "version", "unknown-kind", "length", "checksum"] {
        assert!(counts.get(reason).copied().unwrap_or(0) > 0, "no {reason} rejections: {counts:?}");
    }
}

#[test]
fn the_test_crc_agrees_with_the_encoder() {
    for bytes in valid_messages() {
        assert_eq!(reseal(bytes.clone()), bytes);
    }
}
