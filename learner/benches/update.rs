//! Gradient steps per second: one DDQN update (sample, two forwards, loss, backward,
//! Adam) for the dissertation's two networks, on each backend, on one learner thread;
//! and the fused update on 3-step transitions, which must cost what 1-step ones do.

use criterion::{Criterion, criterion_group, criterion_main};
use envs::{derive_seed, rng_from_seed};
use learner::{Backend, Learner, LearnerConfig, Loss, Network, ReplayKind, TargetRule};
use protocol::{NetworkLayout, TransitionBatch};
use rand::RngExt;

fn learner(
    inputs: usize,
    hidden: Vec<usize>,
    actions: usize,
    batch_size: usize,
    backend: Backend,
    steps: u8,
) -> Learner {
    let config = LearnerConfig {
        target: TargetRule::Double,
        network: Network::Plain,
        replay: ReplayKind::Uniform,
        loss: Loss::Mse,
        learning_rate: 5e-4,
        gamma: 0.99,
        batch_size,
        memory_size: 20_000,
        target_update: 1000,
        per_tau: 0.7,
        per_beta: 0.5,
        hidden: hidden.clone(),
        backend,
    };
    let layout = NetworkLayout::scaled(&vec![(-1.0, 1.0); inputs], hidden, actions, false);
    let mut learner = Learner::new(config, &layout, 1);
    let mut rng = rng_from_seed(derive_seed(1, 2));
    let mut batch = TransitionBatch::new(0, inputs);
    for _ in 0..20_000 {
        let obs: Vec<f32> = (0..inputs).map(|_| rng.random_range(-1.0..1.0)).collect();
        let next: Vec<f32> = (0..inputs).map(|_| rng.random_range(-1.0..1.0)).collect();
        batch.push(&obs, rng.random_range(0..actions) as u8, -1.0, &next, rng.random_bool(0.01), steps);
    }
    learner.observe(&batch);
    learner
}

fn updates(c: &mut Criterion) {
    let mut group = c.benchmark_group("ddqn_update");
    group.sample_size(30);
    for backend in [Backend::Fused, Backend::Flex, Backend::Ndarray] {
        for (name, inputs, hidden, actions, batch) in [
            ("2-256-3/batch-512", 2, vec![256], 3, 512),
            ("9-128-128-8/batch-256", 9, vec![128, 128], 8, 256),
        ] {
            let mut learner = learner(inputs, hidden.clone(), actions, batch, backend, 1);
            group.bench_function(format!("{backend:?}/{name}"), |b| b.iter(|| learner.update().unwrap()));
            if backend == Backend::Fused {
                let mut n_step = self::learner(inputs, hidden, actions, batch, backend, 3);
                let id = format!("{backend:?}/{name}/3-step");
                group.bench_function(id, |b| b.iter(|| n_step.update().unwrap()));
            }
        }
    }
    group.finish();
}

criterion_group!(benches, updates);
criterion_main!(benches);
