//! Gradient steps per second: one DDQN update (sample, two forwards, loss, backward,
//! Adam) for the dissertation's two networks, on each backend, on one learner thread;
//! the fused update on two threads (`update_threads = 2`), on 3-step transitions, which
//! must cost what 1-step ones do, with advantage learning (its target network's Q of
//! s kept by slot as that of s' is), and while the discount rises (its powers recomputed
//! after every update); and the
//! rate gemm reaches on the temperature network's widest product, the peak the updates'
//! arithmetic is set against. Criterion's throughput of an update is its floating-point
//! operations per second ([`update_flops`]; "elem/s" reads as FLOP/s).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use envs::{derive_seed, rng_from_seed};
use kernels::{Matrix, multiply};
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
    variant: fn(&mut LearnerConfig),
) -> Learner {
    let mut config = LearnerConfig {
        target: TargetRule::Double,
        network: Network::Plain,
        replay: ReplayKind::Uniform,
        loss: Loss::Mse,
        learning_rate: 5e-4,
        learning_rate_decay_updates: 0,
        learning_rate_final: 0.0,
        gamma: 0.99,
        gamma_rise_updates: 0,
        gamma_final: 0.0,
        batch_size,
        memory_size: 20_000,
        target_update: 1000,
        target_tau: 1.0,
        per_tau: 0.7,
        per_beta: 0.5,
        hidden: hidden.clone(),
        backend,
        adam_epsilon: 1e-5,
        learning_starts: 0,
        advantage_learning: 0.0,
        update_threads: 1,
    };
    variant(&mut config);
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

/// The multiply-adds (two operations each) of one DDQN update of a plain network,
/// counted as dense products: three forward passes over the batch (online over s and s',
/// target over s'), the weight gradients, and the input deltas of every layer but the
/// first. Biases, ReLUs, the loss and Adam are left out (a few per cent here).
fn update_flops(widths: &[usize], batch: usize) -> u64 {
    let products: Vec<usize> = widths.windows(2).map(|w| w[0] * w[1]).collect();
    let all: usize = products.iter().sum();
    (2 * batch * (5 * all - products[0])) as u64
}

fn updates(c: &mut Criterion) {
    let mut group = c.benchmark_group("ddqn_update");
    group.sample_size(30);
    for backend in [Backend::Fused, Backend::Flex, Backend::Ndarray] {
        for (name, inputs, hidden, actions, batch) in [
            ("2-256-3/batch-512", 2, vec![256], 3, 512),
            ("9-128-128-8/batch-256", 9, vec![128, 128], 8, 256),
            ("9-128-128-8/batch-128", 9, vec![128, 128], 8, 128),
        ] {
            let widths = [&[inputs][..], &hidden, &[actions]].concat();
            group.throughput(Throughput::Elements(update_flops(&widths, batch)));
            let mut learner = learner(inputs, hidden.clone(), actions, batch, backend, 1, |_| {});
            group.bench_function(format!("{backend:?}/{name}"), |b| b.iter(|| learner.update().unwrap()));
            if backend == Backend::Fused {
                let two = |config: &mut LearnerConfig| config.update_threads = 2;
                let mut two_threads = self::learner(inputs, hidden.clone(), actions, batch, backend, 1, two);
                let id = format!("{backend:?}/{name}/2-threads");
                group.bench_function(id, |b| b.iter(|| two_threads.update().unwrap()));
                let mut n_step = self::learner(inputs, hidden.clone(), actions, batch, backend, 3, |_| {});
                let id = format!("{backend:?}/{name}/3-step");
                group.bench_function(id, |b| b.iter(|| n_step.update().unwrap()));
                let widen = |config: &mut LearnerConfig| config.advantage_learning = 0.9;
                let mut advantage = self::learner(inputs, hidden.clone(), actions, batch, backend, 1, widen);
                let id = format!("{backend:?}/{name}/advantage-learning");
                group.bench_function(id, |b| b.iter(|| advantage.update().unwrap()));
                // A rise longer than any bench, so that every update recomputes the powers,
                // from 0.99 to 0.99, so that the values, and with them the arithmetic, are
                // the constant case's.
                let rise = |config: &mut LearnerConfig| {
                    (config.gamma_final, config.gamma_rise_updates) = (config.gamma, 1 << 40);
                };
                let mut rising = self::learner(inputs, hidden, actions, batch, backend, 1, rise);
                let id = format!("{backend:?}/{name}/rising-discount");
                group.bench_function(id, |b| b.iter(|| rising.update().unwrap()));
            }
        }
    }
    group.finish();
}

/// gemm on one thread, as the fused trainer calls it, for the 128 × 128 layer of the
/// temperature network over a batch of s and s' (512 rows) and over 128 rows (a block
/// of the Q-only pass).
fn gemm_peak(c: &mut Criterion) {
    let mut group = c.benchmark_group("gemm");
    group.sample_size(30);
    for rows in [512, 128] {
        let (inner, columns) = (128, 128);
        let a: Vec<f32> = (0..rows * inner).map(|i| (i % 7) as f32 * 0.1).collect();
        let b: Vec<f32> = (0..inner * columns).map(|i| (i % 5) as f32 * 0.1).collect();
        let mut out = vec![0.0; rows * columns];
        group.throughput(Throughput::Elements((2 * rows * inner * columns) as u64));
        group.bench_function(format!("{rows}x{inner}x{columns}"), |bench| {
            bench.iter(|| {
                multiply(&mut out, Matrix::rows(&a, rows, inner), Matrix::rows(&b, inner, columns), true)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, updates, gemm_peak);
criterion_main!(benches);
