//! Env steps per second on one core, resets included: one env alone, and a batch of
//! copies stepped in turn as an actor steps them.
//!
//! One env alone is latency-bound (each MountainCar step waits for the `cos` of the
//! previous position); a batch lets the CPU overlap independent envs. The
//! `mountaincar-dynamics-chain` case measures that bound: Gymnasium's update of velocity
//! and position alone, without the clips, the step count or the episode's end.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use envs::{AnyEnv, Env, EnvId, EnvSpec, MountainCarScenario};
use std::hint::black_box;

const STEPS: usize = 100_000;
const BATCH: usize = 16;

/// Steps every env of `batch` in turn until `STEPS` steps are done.
fn run(batch: &mut [AnyEnv]) -> f64 {
    let actions = batch[0].action_count();
    let mut reward = 0.0;
    for i in 0..STEPS / batch.len() {
        // A cheap, varied action pattern: the policy's cost is not part of this.
        let action = (i ^ (i >> 3)) % actions;
        for env in batch.iter_mut() {
            let step = env.step(action);
            reward += step.reward;
            if step.done() {
                env.reset();
            }
        }
    }
    reward
}

/// `STEPS` of MountainCar's chain of dependent operations, from one position to the
/// next, in Gymnasium's order; a car past the goal or the left end starts again at rest.
fn dynamics_chain(position: f64) -> f64 {
    let params = MountainCarScenario::Standard.params();
    let (mut position, mut velocity) = (position, 0.0);
    for i in 0..STEPS {
        let push = (((i ^ (i >> 3)) % 3) as f64 - 1.0) * params.force;
        velocity += push - (3.0 * position).cos() * params.gravity;
        position += velocity;
        if !(params.min_position..=params.goal_position).contains(&position) {
            (position, velocity) = (params.start_low, 0.0);
        }
    }
    position + velocity
}

fn env_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_step");
    group.throughput(Throughput::Elements(STEPS as u64));
    for id in EnvId::ALL {
        for size in [1, BATCH] {
            let mut batch: Vec<AnyEnv> = (0..size as u64).map(|s| EnvSpec::standard(id).build(s)).collect();
            group.bench_function(format!("{id}/batch-{size}"), |b| b.iter(|| black_box(run(&mut batch))));
        }
    }
    group.bench_function("mountaincar-dynamics-chain", |b| b.iter(|| dynamics_chain(black_box(-0.5))));
    group.finish();
}

criterion_group!(benches, env_steps);
criterion_main!(benches);
