//! The actor's plain-Rust Q-function and the learner's burn network give the same
//! Q-values from the same weights, one observation at a time and in batches (row by row
//! below `GEMM_ROWS` observations, gemm's products from there on), a one-hot countdown
//! included (in the countdown's place, and after it).

use actor::QFunction;
use envs::{Family, rng_from_seed};
use learner::{Backend, QNetwork};
use protocol::{NetworkLayout, OneHot, WeightSnapshot};
use rand::RngExt;

fn layout(family: Family, hidden: Vec<usize>, dueling: bool) -> NetworkLayout {
    let actions = if family == Family::MountainCar { 3 } else { 8 };
    NetworkLayout::scaled(&family.observation_ranges(), hidden, actions, dueling)
}

#[test]
fn plain_rust_inference_matches_burn() {
    let cases = [
        layout(Family::MountainCar, vec![256], false),
        layout(Family::MountainCar, vec![256], true),
        layout(Family::TempReg, vec![128, 128], false),
        layout(Family::TempReg, vec![128, 128], true),
        layout(Family::TempReg, vec![16, 8, 4], true),
        NetworkLayout {
            one_hot: Some(OneHot { input: envs::tempreg::OBS_COUNTDOWN, count: 24, keep_value: false }),
            ..layout(Family::TempReg, vec![128, 128], false)
        },
        NetworkLayout {
            one_hot: Some(OneHot { input: envs::tempreg::OBS_COUNTDOWN, count: 24, keep_value: true }),
            ..layout(Family::TempReg, vec![16, 8], true)
        },
    ];
    for (k, layout) in cases.into_iter().enumerate() {
        for backend in [Backend::Flex, Backend::Ndarray] {
            let device = backend.device();
            let mut rng = rng_from_seed(k as u64);
            let network = QNetwork::init(&layout, &mut rng, &device);
            let snapshot = WeightSnapshot {
                version: 1,
                learner_updates: 0,
                env_steps: 0,
                layout: layout.clone(),
                parameters: network.parameters(),
            };
            let mut q = QFunction::new(&snapshot).unwrap();
            let rows = 64;
            let observations: Vec<f32> = (0..rows * layout.inputs)
                .map(|i| {
                    let (lo, hi) =
                        (layout.input_offset[i % layout.inputs], layout.input_scale[i % layout.inputs]);
                    let x = lo + rng.random_range(-1.5f32..1.5) / hi;
                    // A one-hot countdown counts whole steps, from below 1 to past 24.
                    let counted = layout.one_hot.is_some_and(|one_hot| one_hot.input == i % layout.inputs);
                    if counted { x.round() } else { x }
                })
                .collect();
            let expected = network.q_values(&observations);
            let close = |got: &[f32], from_row: usize, what: &str| {
                for (i, (g, e)) in got.iter().zip(&expected[from_row * layout.actions..]).enumerate() {
                    let (r, a) = (from_row + i / layout.actions, i % layout.actions);
                    assert!(
                        (g - e).abs() <= 1e-4 * (1.0 + e.abs()),
                        "case {k} {backend:?} {what} row {r} action {a}: {g} vs {e}"
                    );
                }
            };
            let mut got = vec![0.0; layout.actions];
            for r in 0..rows {
                q.q_values(&observations[r * layout.inputs..(r + 1) * layout.inputs], &mut got);
                close(&got, r, "one at a time");
            }
            // Batches of 3 (row by row) and of 61 (gemm), the second after the first so
            // the buffers grow between calls.
            let split = 3 * layout.inputs;
            close(q.q_values_batch(&observations[..split]), 0, "batch of 3");
            close(q.q_values_batch(&observations[split..]), 3, "batch of 61");
            let all = q.q_values_batch(&observations).to_vec();
            let mut actions = vec![usize::MAX; rows];
            q.greedy_rows(&observations, &mut actions);
            for (r, (action, values)) in actions.iter().zip(all.chunks_exact(layout.actions)).enumerate() {
                let best = values.iter().copied().fold(f32::MIN, f32::max);
                assert_eq!(values[*action], best, "case {k} {backend:?} row {r}: greedy is not the argmax");
                assert_eq!(values.iter().position(|&v| v == best), Some(*action), "the first of equals");
            }
        }
    }
}
