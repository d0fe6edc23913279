//! Prioritised replay's cost as the memory grows: inserting an actor's batch, and one
//! update's sample of 512 transitions with the priority update that follows it.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use envs::{derive_seed, rng_from_seed};
use learner::{Replay, SampledBatch};
use protocol::TransitionBatch;
use rand::RngExt;

/// MountainCar's observation size; the sum-tree's work does not depend on it.
const INPUTS: usize = 2;
const SAMPLE: usize = 512;

/// An actor batch of `len` random transitions.
fn transitions(len: usize, seed: u64) -> TransitionBatch {
    let mut rng = rng_from_seed(derive_seed(seed, 3));
    let mut batch = TransitionBatch::new(0, INPUTS);
    for _ in 0..len {
        let obs = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let next = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        batch.push(&obs, rng.random_range(0..3), -1.0, &next, false, 1);
    }
    batch
}

/// A full prioritised memory whose priorities have been spread by earlier updates.
fn full_memory(capacity: usize) -> Replay {
    let mut replay = Replay::prioritized(capacity, INPUTS, 0.7, 0.5);
    let chunk = transitions(10_000, 1);
    for _ in 0..capacity.div_ceil(chunk.len()) {
        replay.insert(&chunk);
    }
    let mut rng = rng_from_seed(derive_seed(1, 4));
    let indices: Vec<usize> = (0..capacity).collect();
    let errors: Vec<f32> = (0..capacity).map(|_| rng.random_range(0.0..2.0)).collect();
    replay.update_priorities(&indices, &errors);
    replay
}

fn prioritized_replay(c: &mut Criterion) {
    let mut group = c.benchmark_group("per");
    let errors: Vec<f32> = (0..SAMPLE).map(|i| (i % 17) as f32 * 0.1).collect();
    let actor_batch = transitions(64, 2);
    for capacity in [10_000, 100_000, 1_000_000] {
        let mut replay = full_memory(capacity);
        let mut rng = rng_from_seed(derive_seed(1, 5));
        let mut sampled = SampledBatch::default();
        group.bench_function(BenchmarkId::new("sample-512-and-update", capacity), |b| {
            b.iter(|| {
                replay.sample(SAMPLE, &mut rng, &mut sampled);
                replay.update_priorities(&sampled.indices, &errors);
            });
        });
        group.bench_function(BenchmarkId::new("insert-64", capacity), |b| {
            b.iter(|| replay.insert(&actor_batch));
        });
    }
    group.finish();
}

criterion_group!(benches, prioritized_replay);
criterion_main!(benches);
