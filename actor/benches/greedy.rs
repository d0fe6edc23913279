//! Greedy actions from a weight snapshot: the actor's per-step inference cost, for one
//! observation and for the 64 an actor with `--envs-per-actor 64` acts on each step (in one
//! batched call, as the actor makes it, and one observation after another for comparison).

use actor::QFunction;
use criterion::{Criterion, criterion_group, criterion_main};
use protocol::{NetworkLayout, WeightSnapshot};
use std::hint::black_box;

fn q_function(inputs: usize, hidden: Vec<usize>, actions: usize) -> QFunction {
    let layout = NetworkLayout::scaled(&vec![(-1.0, 1.0); inputs], hidden, actions, false);
    let parameters =
        (0..layout.parameter_count()).map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5).collect();
    QFunction::new(&WeightSnapshot { version: 0, learner_updates: 0, env_steps: 0, layout, parameters })
        .unwrap()
}

fn greedy(c: &mut Criterion) {
    let mut group = c.benchmark_group("greedy_action");
    for (name, inputs, hidden, actions) in
        [("2-256-3", 2, vec![256], 3), ("9-128-128-8", 9, vec![128, 128], 8)]
    {
        let mut q = q_function(inputs, hidden, actions);
        let observation: Vec<f32> = (0..inputs).map(|i| i as f32 * 0.1 - 0.3).collect();
        group.bench_function(format!("{name}/batch-1"), |b| b.iter(|| q.greedy(black_box(&observation))));
        let observations: Vec<f32> = (0..64 * inputs).map(|i| i as f32 * 0.01 - 0.3).collect();
        let mut actions = vec![0; 64];
        group.bench_function(format!("{name}/batch-64"), |b| {
            b.iter(|| q.greedy_rows(black_box(&observations), &mut actions))
        });
        group.bench_function(format!("{name}/64-one-by-one"), |b| {
            b.iter(|| observations.chunks_exact(inputs).map(|o| q.greedy(black_box(o))).sum::<usize>())
        });
    }
    group.finish();
}

criterion_group!(benches, greedy);
criterion_main!(benches);
