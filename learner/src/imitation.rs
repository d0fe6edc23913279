//! Imitation: fitting a Q-network's greedy policy to a teacher's actions by supervised
//! learning, which asks what policy the network, its inputs and its optimiser can be
//! fitted to hold, apart from what Q-learning finds (docs/results/README.md, "Can the
//! network hold the planner's policy").
//!
//! Four fits ([`Fit`]). By the teacher's actions: the network's outputs are read as the
//! logits of a softmax over actions and fitted by cross-entropy to the teacher's action,
//! so its greedy action is the classifier's choice, and the outputs are scores, not
//! Q-values of any return. By the teacher's values: every output is regressed, with the
//! config's Q-learning loss, on the teacher's value of that action, as Q-learning
//! regresses one output on its target; this asks whether a greedy policy read off fitted
//! values holds what the classifier holds, when the values' targets are given rather
//! than bootstrapped. By the teacher's advantages: the same regression on the values less
//! their mean in each state, which leaves the network only the differences between
//! actions to fit. By one value: the value regression on one action per demonstration,
//! drawn uniformly, as Q-learning regresses only the action a transition took.
//!
//! Under a config with advantage learning's α, the value regressions take the values
//! advantage learning converges to instead: the best action's value kept, every other
//! below it by its gap over 1 − α (`target.rs`), which asks whether a network fitted to
//! that fixed point holds what one fitted to the values does.
//!
//! Design decision: the step goes through the learner's own [`Trainer`], whose
//! `descend` takes the slope of one output per row; a demonstration therefore enters the
//! batch as one row per action, each carrying that output's slope. The cross-entropy's
//! slopes reach every output, and the fused and burn trainers serve unchanged. The
//! one-value fit has one slope per demonstration, so it enters as one row, as a
//! transition does in Q-learning: an eighth of the other fits' rows on eight actions.

use envs::{EnvRng, rng_from_seed};
use protocol::{NetworkLayout, WeightSnapshot};
use rand::RngExt;
use rand::seq::SliceRandom;

use crate::learner::{Learner, LearnerConfig, NumericalError, StepSize, start_trainer};
use crate::network::{QNetwork, initial_parameters};
use crate::replay::SampledBatch;
use crate::trainer::{TargetRows, Trainer};

/// What the network's outputs are fitted to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fit {
    /// The teacher's action, by cross-entropy with the outputs as logits.
    Actions,
    /// The teacher's value of every action, by the config's loss (MSE or Huber).
    Values,
    /// The teacher's advantage of every action, its value less the mean of its values in
    /// that state (Duelling's centring), by the config's loss: the value fit without the
    /// spread of values across states, which a greedy choice does not read.
    Advantages,
    /// The teacher's value of one action per demonstration, drawn uniformly at each
    /// pass, by the config's loss: the value fit with Q-learning's supervision of one
    /// output per sample, its target still given.
    OneValue,
}

impl Fit {
    /// Every fit, in the order users see them.
    pub const ALL: [Self; 4] = [Self::Actions, Self::Values, Self::Advantages, Self::OneValue];

    /// Its name, as users write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Actions => "actions",
            Self::Values => "values",
            Self::Advantages => "advantages",
            Self::OneValue => "one-value",
        }
    }

    /// Whether it reads the teacher's action values.
    pub fn needs_values(self) -> bool {
        self != Self::Actions
    }
}

/// What one pass over the demonstrations reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochStats {
    /// The fit's loss, each demonstration's as its step found it: the mean cross-entropy
    /// of the teacher's actions, the mean over actions of the loss on their values (or
    /// advantages), or the loss on the one value drawn.
    pub loss: f64,
    /// Share of the demonstrations whose greedy action, as its step found the network,
    /// was the teacher's.
    pub agreement: f64,
}

/// A network being fitted to demonstrations, with its optimiser and shuffling generator.
pub struct Imitation {
    layout: NetworkLayout,
    trainer: Box<dyn Trainer>,
    fit: Fit,
    loss: crate::Loss,
    /// Advantage learning's α, whose fixed point the value fits take.
    advantage_learning: f32,
    /// One demonstration's values as the fit takes them.
    targets: Vec<f32>,
    step_size: StepSize,
    batch_size: usize,
    rng: EnvRng,
    batch: SampledBatch,
    actions: Vec<i64>,
    slopes: Vec<f32>,
    /// The steps made, for the error that stops a diverged fit.
    updates: u64,
}

impl Imitation {
    /// A network shaped like `layout` with `config`'s hidden layers and shape, fitted by
    /// `fit` with its backend, Adam (learning rate and ε) and batch size,
    /// `config.batch_size` demonstrations per step; its weights and the shuffles are drawn
    /// from `seed`. The config's loss and advantage learning's α serve the value fits; its
    /// other Q-learning keys (target rule, replay, γ) play no part.
    pub fn new(config: &LearnerConfig, layout: &NetworkLayout, fit: Fit, seed: u64) -> Self {
        let layout = Learner::network_layout(config, layout);
        let mut rng = rng_from_seed(seed);
        let parameters = initial_parameters(&layout, &mut rng);
        let rows = config.batch_size * Self::rows_per_demonstration(fit, layout.actions);
        Self {
            trainer: start_trainer(config, &layout, parameters, rows),
            fit,
            loss: config.loss,
            advantage_learning: config.advantage_learning as f32,
            targets: vec![0.0; layout.actions],
            step_size: config.step_size(),
            batch_size: config.batch_size,
            rng,
            batch: SampledBatch::default(),
            actions: (0..rows).map(|row| (row % layout.actions) as i64).collect(),
            slopes: vec![0.0; rows],
            updates: 0,
            layout,
        }
    }

    /// The batch's rows that one demonstration takes: one per output whose slope it sets.
    fn rows_per_demonstration(fit: Fit, actions: usize) -> usize {
        if fit == Fit::OneValue { 1 } else { actions }
    }

    /// One pass over the demonstrations in a fresh random order, a step per batch (the
    /// last one may be smaller): `actions[i]` is the teacher's action on the `i`-th
    /// observation of `observations`, laid end to end, and, for the value and advantage
    /// fits, `values` holds its value of every action on each observation, laid end to end
    /// (else empty).
    ///
    /// # Errors
    /// If the loss is not finite; the network is left as the step before found it.
    ///
    /// # Panics
    /// If there are no demonstrations, or observations, actions and values do not pair up.
    pub fn epoch(
        &mut self,
        observations: &[f32],
        actions: &[usize],
        values: &[f32],
    ) -> Result<EpochStats, NumericalError> {
        let (inputs, width) = (self.layout.inputs, self.layout.actions);
        let count = actions.len();
        assert!(count > 0, "an epoch needs demonstrations");
        assert_eq!(observations.len(), count * inputs, "an observation per action");
        let valued = if self.fit.needs_values() { count * width } else { 0 };
        assert_eq!(values.len(), valued, "values for the value fits only, one per action");
        let mut order: Vec<usize> = (0..count).collect();
        order.shuffle(&mut self.rng);
        let (mut loss, mut agreed) = (0.0, 0usize);
        let per = Self::rows_per_demonstration(self.fit, width);
        for chunk in order.chunks(self.batch_size) {
            let rows = chunk.len() * per;
            let b = &mut self.batch;
            b.indices.clear();
            b.indices.extend(0..rows);
            b.observations.clear();
            for &i in chunk {
                let observation = &observations[i * inputs..(i + 1) * inputs];
                for _ in 0..per {
                    b.observations.extend_from_slice(observation);
                }
            }
            // The trainers scale s' beside s; imitation reads no s'.
            b.next_observations.clone_from(&b.observations);
            let q = self.trainer.evaluate(b, false, TargetRows::NONE).online;
            let mut batch_loss = 0.0;
            for (k, &i) in chunk.iter().enumerate() {
                // The demonstration's rows are alike; its first one's outputs are its scores.
                let scores = &q[k * per * width..][..width];
                let taught = actions[i];
                agreed += usize::from(kernels::argmax(scores) == taught);
                let slopes = &mut self.slopes[k * per..(k + 1) * per];
                if self.fit.needs_values() {
                    widen_gaps(&values[i * width..][..width], self.advantage_learning, &mut self.targets);
                }
                let targets = &self.targets;
                batch_loss += match self.fit {
                    Fit::Actions => cross_entropy(scores, taught, chunk.len(), slopes),
                    Fit::Values => regression(self.loss, scores, targets, 0.0, chunk.len(), slopes),
                    Fit::Advantages => {
                        let mean = targets.iter().sum::<f32>() / width as f32;
                        regression(self.loss, scores, targets, mean, chunk.len(), slopes)
                    }
                    Fit::OneValue => {
                        let action = self.rng.random_range(0..width);
                        self.actions[k] = action as i64;
                        let (loss, slope) =
                            regression_of_one(self.loss, scores, targets, action, chunk.len());
                        slopes[0] = slope;
                        loss
                    }
                };
            }
            if !batch_loss.is_finite() {
                return Err(NumericalError { loss: batch_loss as f32, update: self.updates });
            }
            loss += batch_loss;
            self.trainer.descend(
                &self.actions[..rows],
                &self.slopes[..rows],
                self.step_size.after(self.updates),
            );
            self.updates += 1;
        }
        Ok(EpochStats { loss: loss / count as f64, agreement: agreed as f64 / count as f64 })
    }

    /// The network as a burn module (for model files).
    pub fn model(&self) -> QNetwork {
        QNetwork::from_parameters(
            &self.layout,
            &self.trainer.online_parameters(),
            &burn::tensor::Device::flex(),
        )
    }

    /// The network's weights, for an actor to act greedily with.
    pub fn snapshot(&self) -> WeightSnapshot {
        WeightSnapshot {
            version: self.updates,
            learner_updates: self.updates,
            env_steps: 0,
            layout: self.layout.clone(),
            parameters: self.trainer.online_parameters(),
        }
    }
}

/// The cross-entropy of `taught` under `scores` as logits; writes its slopes, for a batch
/// of `batch` demonstrations, to `slopes`.
fn cross_entropy(scores: &[f32], taught: usize, batch: usize, slopes: &mut [f32]) -> f64 {
    let most = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let total: f32 = scores.iter().map(|s| (s - most).exp()).sum();
    // The slope on output a is softmax(a) − [a is taught].
    for (a, slope) in slopes.iter_mut().enumerate() {
        let taught_here = if a == taught { 1.0 } else { 0.0 };
        *slope = ((scores[a] - most).exp() / total - taught_here) / batch as f32;
    }
    f64::from(total.ln() + most - scores[taught])
}

/// `loss` of output `action` of `scores` against its value in `values`, and its slope
/// for a batch of `batch` demonstrations (every other output's is zero).
fn regression_of_one(
    loss: crate::Loss,
    scores: &[f32],
    values: &[f32],
    action: usize,
    batch: usize,
) -> (f64, f32) {
    let (value, d) = loss.value_and_slope(scores[action] - values[action]);
    (f64::from(value), d / batch as f32)
}

/// Advantage learning's fixed point for action values `values`, into `out`: the best
/// kept, every other below it by its gap over 1 − `alpha` (the values when `alpha` is 0).
fn widen_gaps(values: &[f32], alpha: f32, out: &mut [f32]) {
    if alpha == 0.0 {
        // Exactly the values: `best − (best − v)` may round.
        out.copy_from_slice(values);
        return;
    }
    let best = values[kernels::argmax(values)];
    for (out, &value) in out.iter_mut().zip(values) {
        *out = best - (best - value) / (1.0 - alpha);
    }
}

/// `loss` of the outputs `scores` against `values` less `centre`, the mean over actions;
/// writes its slopes, for a batch of `batch` demonstrations, to `slopes`.
fn regression(
    loss: crate::Loss,
    scores: &[f32],
    values: &[f32],
    centre: f32,
    batch: usize,
    slopes: &mut [f32],
) -> f64 {
    let rows = (batch * scores.len()) as f32;
    let mut total = 0.0;
    for ((slope, &score), &value) in slopes.iter_mut().zip(scores).zip(values) {
        let (loss, d) = loss.value_and_slope(score - (value - centre));
        *slope = d / rows;
        total += f64::from(loss);
    }
    total / scores.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::Backend;
    use crate::{Algorithm, Loss, Network, ReplayKind, TargetRule};

    fn config(backend: Backend) -> LearnerConfig {
        LearnerConfig {
            target: TargetRule::Double,
            network: Network::Plain,
            replay: ReplayKind::Uniform,
            loss: Loss::Mse,
            learning_rate: 1e-2,
            learning_rate_decay_updates: 0,
            learning_rate_final: 0.0,
            gamma: 0.99,
            gamma_rise_updates: 0,
            gamma_final: 0.0,
            batch_size: 16,
            memory_size: 1,
            target_update: 1,
            target_tau: 1.0,
            per_tau: 0.6,
            per_beta: 0.4,
            hidden: vec![32],
            backend,
            adam_epsilon: 1e-8,
            learning_starts: 0,
            advantage_learning: 0.0,
            update_threads: 1,
        }
        .with_algorithm(Algorithm::Ddqn)
    }

    /// A teacher that takes action 0 left of 0, 1 right of 0.5 and 2 between, on one
    /// input in [−1, 1].
    fn taught(count: usize) -> (Vec<f32>, Vec<usize>) {
        let observations: Vec<f32> = (0..count).map(|k| (k as f32 * 0.618_034).fract() * 2.0 - 1.0).collect();
        let actions = observations
            .iter()
            .map(|&x| {
                if x < 0.0 {
                    0
                } else if x > 0.5 {
                    1
                } else {
                    2
                }
            })
            .collect();
        (observations, actions)
    }

    /// Both trainers fit a teacher a small network can represent: the loss falls, the
    /// greedy actions come to agree with the teacher's, and the saved network acts so.
    #[test]
    fn the_fit_learns_a_representable_teacher_on_either_backend() {
        let layout = NetworkLayout::scaled(&[(-1.0, 1.0)], vec![32], 3, false);
        let (observations, actions) = taught(400);
        for backend in [Backend::Fused, Backend::Flex] {
            let mut imitation = Imitation::new(&config(backend), &layout, Fit::Actions, 3);
            let first = imitation.epoch(&observations, &actions, &[]).unwrap();
            let mut last = first;
            for _ in 0..40 {
                last = imitation.epoch(&observations, &actions, &[]).unwrap();
            }
            assert!(last.loss < first.loss / 3.0, "{backend:?}: loss {} then {}", first.loss, last.loss);
            assert!(last.agreement > 0.95, "{backend:?}: agreement {}", last.agreement);
            let mut q = actor_like_greedy(&imitation);
            let (probes, expected) = taught(50);
            let agreed = probes.iter().zip(&expected).filter(|&(&x, &a)| q(x) == a).count();
            assert!(agreed >= 46, "{backend:?}: the snapshot agrees on {agreed} of 50");
        }
    }

    /// The greedy action of the imitation's snapshot, by burn's forward pass of its model.
    fn actor_like_greedy(imitation: &Imitation) -> impl FnMut(f32) -> usize {
        let snapshot = imitation.snapshot();
        let model = imitation.model();
        assert_eq!(model.parameters(), snapshot.parameters, "the model file holds the snapshot's weights");
        move |x| kernels::argmax(&model.q_values(&[x]))
    }

    /// The slopes point down the cross-entropy: one step on a batch lowers that batch's
    /// loss (the second epoch of one batch reports the loss after the first's step).
    #[test]
    fn one_step_lowers_the_loss_of_its_batch() {
        let layout = NetworkLayout::scaled(&[(-1.0, 1.0)], vec![32], 3, false);
        let (observations, actions) = taught(16);
        let mut imitation = Imitation::new(&config(Backend::Fused), &layout, Fit::Actions, 9);
        let before = imitation.epoch(&observations, &actions, &[]).unwrap();
        let after = imitation.epoch(&observations, &actions, &[]).unwrap();
        assert!(after.loss < before.loss, "{} then {}", before.loss, after.loss);
    }

    /// The fit steps by the config's step size schedule: decayed to 0 after its first
    /// step, the network stops moving, where the constant rate goes on.
    #[test]
    fn the_fit_takes_the_step_size_schedule() {
        let layout = NetworkLayout::scaled(&[(-1.0, 1.0)], vec![32], 3, false);
        let (observations, actions) = taught(16);
        let stopped = LearnerConfig {
            learning_rate_decay_updates: 1,
            learning_rate_final: 0.0,
            ..config(Backend::Fused)
        };
        for (config, moves) in [(stopped, false), (config(Backend::Fused), true)] {
            let mut imitation = Imitation::new(&config, &layout, Fit::Actions, 9);
            let initial = imitation.snapshot().parameters;
            imitation.epoch(&observations, &actions, &[]).unwrap();
            let first = imitation.snapshot().parameters;
            imitation.epoch(&observations, &actions, &[]).unwrap();
            assert_ne!(first, initial);
            assert_eq!(imitation.snapshot().parameters != first, moves);
        }
    }

    /// The value fits on both trainers: regressed on values whose best action is the
    /// teacher's, on their advantages, or on advantage learning's fixed point of them, the
    /// outputs come near them and the greedy actions agree.
    #[test]
    fn the_value_fits_learn_representable_values_on_either_backend() {
        let layout = NetworkLayout::scaled(&[(-1.0, 1.0)], vec![32], 3, false);
        let (observations, _) = taught(400);
        // Each action's value falls with the distance from its own point; the nearest wins.
        let centres = [-0.6f32, 0.8, 0.2];
        let values: Vec<f32> =
            observations.iter().flat_map(|&x| centres.map(|c| 1.0 - 4.0 * (x - c).abs())).collect();
        let actions: Vec<usize> = values.chunks_exact(3).map(kernels::argmax).collect();
        let fits = [(Fit::Values, 0.0), (Fit::Advantages, 0.0), (Fit::Values, 0.5), (Fit::OneValue, 0.0)];
        for (backend, (fit, alpha)) in
            [Backend::Fused, Backend::Flex].into_iter().flat_map(|b| fits.map(|fit| (b, fit)))
        {
            let config = LearnerConfig { advantage_learning: alpha, ..config(backend) };
            let mut imitation = Imitation::new(&config, &layout, fit, 3);
            let first = imitation.epoch(&observations, &actions, &values).unwrap();
            let mut last = first;
            for _ in 0..60 {
                last = imitation.epoch(&observations, &actions, &values).unwrap();
            }
            assert!(
                last.loss < first.loss / 10.0,
                "{backend:?} {fit:?}: loss {} then {}",
                first.loss,
                last.loss
            );
            assert!(last.agreement > 0.9, "{backend:?} {fit:?}: agreement {}", last.agreement);
            // The advantage fit's outputs average to 0 over the actions; the value fit's
            // to the values' mean, which is well below 0 here, and with α 0.5 to the mean
            // of the values whose gaps to the best are doubled, lower still.
            let model = imitation.model();
            let mut widened = [0.0; 3];
            let [mean_gap, from_values] = [alpha as f32, 0.0].map(|alpha| {
                let off: f32 = observations
                    .iter()
                    .zip(values.chunks_exact(3))
                    .map(|(&x, v)| {
                        widen_gaps(v, alpha, &mut widened);
                        let mean = widened.iter().sum::<f32>() / 3.0;
                        let centre = if fit == Fit::Advantages { 0.0 } else { mean };
                        (model.q_values(&[x]).iter().sum::<f32>() / 3.0 - centre).abs()
                    })
                    .sum();
                off / observations.len() as f32
            });
            // The widened values span about twice the range; 60 passes fit them less closely.
            let tolerance = if alpha > 0.0 { 0.25 } else { 0.1 };
            assert!(
                mean_gap < tolerance,
                "{backend:?} {fit:?} α {alpha}: the outputs' mean is {mean_gap} off"
            );
            if alpha > 0.0 {
                assert!(
                    from_values > 1.0,
                    "{backend:?}: {from_values} off the values' mean, not far from it"
                );
            }
        }
    }

    /// The one-value fit's loss and slope are its drawn output's, the slope at the batch's share.
    #[test]
    fn one_value_regression_steps_on_one_output() {
        let step = regression_of_one(crate::Loss::Mse, &[1.0, 2.0, 4.0], &[0.0, 0.0, 1.0], 2, 4);
        // MSE of the error 3 is 9 with slope 2 · 3; a batch of 4 takes a quarter.
        assert_eq!(step, (9.0, 1.5));
    }

    #[test]
    fn widened_gaps_keep_the_best_and_divide_by_one_minus_alpha() {
        let mut out = [0.0; 3];
        widen_gaps(&[1.0, 3.0, 2.5], 0.5, &mut out);
        assert_eq!(out, [-1.0, 3.0, 2.0]);
        widen_gaps(&[0.1, 0.7, 0.3], 0.0, &mut out);
        assert_eq!(out, [0.1, 0.7, 0.3], "α 0 leaves the values exactly");
    }
}
