//! The learner: replay memory, online and target networks, Adam, and the one update
//! step every combination of target rule, loss, network and replay shares.

use burn::tensor::Device;
use envs::{EnvRng, rng_from_seed};
use protocol::{NetworkLayout, TransitionBatch, WeightSnapshot};
use serde::{Deserialize, Serialize};

use crate::algorithm::Algorithm;
use crate::fused::FusedTrainer;
use crate::loss::Loss;
use crate::network::{Network, QNetwork, initial_parameters};
use crate::replay::{Replay, ReplayKind, SampledBatch};
use crate::target::{TargetRule, advantage_correction};
use crate::target_cache::TargetSide;
use crate::trainer::{BurnTrainer, TargetRows, Trainer};

/// What computes the networks' forward and backward passes and Adam's step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The learner's own passes (hand-derived gradients, one flat parameter vector,
    /// matrix products by gemm), checked against burn's autodiff in the tests.
    Fused,
    /// burn's autodiff on its Flex backend.
    Flex,
    /// burn's autodiff on its NdArray backend (deprecated in burn 0.22).
    Ndarray,
}

impl Backend {
    /// The burn device networks of this backend are read and evaluated on: the fused
    /// trainer keeps its model files in burn's format and reads them with Flex.
    pub fn device(self) -> Device {
        match self {
            Self::Fused | Self::Flex => Device::flex(),
            #[allow(deprecated)]
            Self::Ndarray => Device::ndarray(),
        }
    }
}

/// Everything the learner needs to know; every field has a preset value (docs/choices.md, Presets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerConfig {
    /// How the next state's value in the target is formed (Q-learning or double).
    pub target: TargetRule,
    /// Plain or duelling.
    pub network: Network,
    /// Uniform or prioritised.
    pub replay: ReplayKind,
    /// MSE or Huber.
    pub loss: Loss,
    /// Adam's learning rate: the step size of every update, or of the first when it decays.
    pub learning_rate: f64,
    /// Gradient steps over which the step size falls linearly from `learning_rate` to
    /// `learning_rate_final`, constant afterwards. 0, which configs written before the key
    /// get, keeps `learning_rate` throughout.
    #[serde(default)]
    pub learning_rate_decay_updates: u64,
    /// The step size the decay ends at; only with `learning_rate_decay_updates`.
    #[serde(default)]
    pub learning_rate_final: f64,
    /// Discount factor γ: throughout, or the first update's when it rises.
    pub gamma: f64,
    /// Gradient steps over which the discount rises from `gamma` to `gamma_final`, 1 − γ
    /// falling geometrically (the horizon 1/(1 − γ) grows by the same factor each step,
    /// François-Lavet et al. 2015's progressive discount), constant afterwards. 0, which
    /// configs written before the key get, keeps `gamma` throughout.
    #[serde(default)]
    pub gamma_rise_updates: u64,
    /// The discount the rise ends at; only with `gamma_rise_updates`.
    #[serde(default)]
    pub gamma_final: f64,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Replay capacity in transitions.
    pub memory_size: usize,
    /// Gradient steps between target updates: hard copies of the online network into the
    /// target network, or Polyak steps towards it when `target_tau` is below 1.
    pub target_update: u64,
    /// How far each target update moves the target network towards the online one:
    /// target ← τ·online + (1 − τ)·target. 1 is the hard copy, which the presets and configs
    /// written before the key get; below 1 is Polyak averaging (Stable-Baselines3's DQN
    /// `tau`, with its `target_update_interval` as `target_update`).
    #[serde(default = "hard_copy")]
    pub target_tau: f64,
    /// PER's sampling exponent τ.
    pub per_tau: f64,
    /// PER's importance-sampling exponent β at the start; it anneals to 1 over the run.
    pub per_beta: f64,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Tensor backend.
    pub backend: Backend,
    /// Adam's ε: burn's default 1e-5 (PyTorch's and Keras's are 1e-8 and 1e-7).
    #[serde(default = "burn_adam_epsilon")]
    pub adam_epsilon: f64,
    /// Transitions the memory holds before updates start; the batch size when smaller
    /// (SPEC: updates start once the memory holds a batch).
    #[serde(default)]
    pub learning_starts: usize,
    /// Advantage learning's α (Bellemare et al., 2016), which widens the gaps between
    /// actions: the target less α times how far the taken action's target-network value
    /// falls below the best action's in s. 0 is the plain target, which configs written
    /// before the key get.
    #[serde(default)]
    pub advantage_learning: f64,
    /// Threads of each gradient step, 1 or 2 (the fused backend's; burn's run on 1): two
    /// take the minibatch in halves and add their gradients, so a run's last bits depend
    /// on the count (see `learner/src/fused.rs`).
    #[serde(default = "one_thread")]
    pub update_threads: usize,
}

/// Adam's step size by gradient step: linear from `start` to `end` over `decay_updates`
/// steps, then `end`; `start` throughout when `decay_updates` is 0.
/// `actor::LinearSchedule` decays ε alike, but the learner does not link the actor crate,
/// and there a decay of 0 steps means `end` from the start, here no decay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSize {
    /// The first step's size.
    pub start: f64,
    /// The size from step `decay_updates` on.
    pub end: f64,
    /// Length of the decay; 0 for none.
    pub decay_updates: u64,
}

impl StepSize {
    /// The size of the gradient step that follows `updates` steps.
    pub fn after(self, updates: u64) -> f64 {
        match self.decay_updates {
            0 => self.start,
            decay if updates >= decay => self.end,
            decay => self.start + (self.end - self.start) * (updates as f64 / decay as f64),
        }
    }
}

/// The discount over the run: `start` rising to `end` over `rise_updates` gradient steps,
/// 1 − γ falling geometrically.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discount {
    /// The first update's γ.
    pub start: f64,
    /// The γ from update `rise_updates` on.
    pub end: f64,
    /// Length of the rise; 0 for none.
    pub rise_updates: u64,
}

impl Discount {
    /// The γ of the update that follows `updates` updates.
    pub fn after(self, updates: u64) -> f64 {
        match self.rise_updates {
            0 => self.start,
            rise if updates >= rise => self.end,
            rise => {
                let done = updates as f64 / rise as f64;
                1.0 - (1.0 - self.start).powf(1.0 - done) * (1.0 - self.end).powf(done)
            }
        }
    }
}

/// γ^k for every step count k a transition may span, into `powers`.
fn discount_powers(gamma: f64, powers: &mut Vec<f32>) {
    powers.clear();
    powers.extend((0..=u8::MAX).map(|k| gamma.powi(i32::from(k)) as f32));
}

/// The target update's τ that configs written before the key get: a hard copy.
fn hard_copy() -> f64 {
    1.0
}

/// The update's thread count that configs written before the key get.
fn one_thread() -> usize {
    1
}

/// burn's `AdamConfig` default ε, which configs written before the key get.
fn burn_adam_epsilon() -> f64 {
    1e-5
}

impl LearnerConfig {
    /// Adam's step size over the run.
    pub fn step_size(&self) -> StepSize {
        StepSize {
            start: self.learning_rate,
            end: self.learning_rate_final,
            decay_updates: self.learning_rate_decay_updates,
        }
    }

    /// The discount over the run.
    pub fn discount(&self) -> Discount {
        Discount { start: self.gamma, end: self.gamma_final, rise_updates: self.gamma_rise_updates }
    }

    /// The named algorithm these axes make, if they make one.
    pub fn algorithm(&self) -> Option<Algorithm> {
        Algorithm::of((self.target, self.network, self.replay))
    }

    /// The config with `algorithm`'s axes.
    pub fn with_algorithm(self, algorithm: Algorithm) -> Self {
        let (target, network, replay) = algorithm.axes();
        Self { target, network, replay, ..self }
    }

    /// The algorithm's name, or its axes' (`q-learning+dueling+prioritized`), with
    /// advantage learning's α when it is on (`ddqn+advantage-learning-0.9`).
    pub fn algorithm_name(&self) -> String {
        let axes = match self.algorithm() {
            Some(algorithm) => algorithm.name().to_owned(),
            None => format!("{}+{}+{}", self.target.name(), self.network.name(), self.replay.name()),
        };
        if self.advantage_learning > 0.0 {
            format!("{axes}+advantage-learning-{}", self.advantage_learning)
        } else {
            axes
        }
    }
}

/// The trainer `config.backend` names, with Adam's ε and the update threads of `config`,
/// both networks starting at `parameters`, for evaluations of up to `rows` rows.
pub(crate) fn start_trainer(
    config: &LearnerConfig,
    layout: &NetworkLayout,
    parameters: Vec<f32>,
    rows: usize,
) -> Box<dyn Trainer> {
    let adam_epsilon = config.adam_epsilon as f32;
    match config.backend {
        Backend::Fused => {
            Box::new(FusedTrainer::new(layout, parameters, rows, adam_epsilon, config.update_threads))
        }
        burn => Box::new(BurnTrainer::new(layout, &parameters, burn.device().autodiff(), adam_epsilon)),
    }
}

/// What one gradient step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateStats {
    /// The minibatch loss.
    pub loss: f32,
    /// The mean online Q-value of the minibatch's taken actions, before the step.
    pub q_taken: f32,
}

/// Training stopped because a number stopped being a number.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the loss became {loss} at gradient step {update}; training stopped")]
pub struct NumericalError {
    /// The offending loss.
    pub loss: f32,
    /// The gradient step it happened at.
    pub update: u64,
}

/// Everything a [`Learner`] needs to go on exactly where it stopped: both networks (burn
/// records), Adam's moments, the replay memory, the sampling generator and the counters.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LearnerState {
    online: Vec<u8>,
    target: Vec<u8>,
    /// In the trainer's encoding: burn's Adam record, or the fused trainer's moments.
    optimizer: Vec<u8>,
    replay: Replay,
    rng: EnvRng,
    updates: u64,
    env_steps: u64,
}

impl LearnerState {
    /// Gradient steps the state had made.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Env steps it had received.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }
}

/// A learner state that cannot be saved or restored, in words.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct StateError(String);

/// Replay, networks and optimiser; [`Learner::update`] is the whole algorithm.
pub struct Learner {
    config: LearnerConfig,
    layout: NetworkLayout,
    trainer: Box<dyn Trainer>,
    replay: Replay,
    batch: SampledBatch,
    errors: Vec<f32>,
    slopes: Vec<f32>,
    /// γ^k for every step count k a transition may span, γ that of the next update.
    discounts: Vec<f32>,
    /// The target network's Q of the minibatch's s', kept by slot where the trainer's
    /// rows are independent ([`Trainer::rows_independent`]).
    next_target: TargetSide,
    /// Its Q of the minibatch's s, likewise, for advantage learning's correction.
    current_target: Option<TargetSide>,
    rng: EnvRng,
    updates: u64,
    env_steps: u64,
}

impl Learner {
    /// A learner for networks shaped like `layout` (whose `hidden` and `dueling` the
    /// config overrides), with weights and sampling drawn from `seed`.
    pub fn new(config: LearnerConfig, layout: &NetworkLayout, seed: u64) -> Self {
        let layout = Self::network_layout(&config, layout);
        let mut rng = rng_from_seed(seed);
        let parameters = initial_parameters(&layout, &mut rng);
        let trainer = start_trainer(&config, &layout, parameters, config.batch_size);
        let replay = if config.replay == ReplayKind::Prioritized {
            Replay::prioritized(config.memory_size, layout.inputs, config.per_tau, config.per_beta)
        } else {
            Replay::uniform(config.memory_size, layout.inputs)
        };
        Self::assemble(config, layout, trainer, replay, rng, 0, 0)
    }

    fn assemble(
        config: LearnerConfig,
        layout: NetworkLayout,
        trainer: Box<dyn Trainer>,
        replay: Replay,
        rng: EnvRng,
        updates: u64,
        env_steps: u64,
    ) -> Self {
        // Kept values are a pure function of the target network and the stored rows, so
        // a learner restored with none kept makes the same updates to the bit.
        let side = || {
            TargetSide::new(trainer.rows_independent(), config.memory_size, config.batch_size, layout.actions)
        };
        let mut discounts = Vec::new();
        discount_powers(config.discount().after(updates), &mut discounts);
        Self {
            next_target: side(),
            current_target: (config.advantage_learning > 0.0).then(side),
            errors: vec![0.0; config.batch_size],
            slopes: vec![0.0; config.batch_size],
            discounts,
            config,
            layout,
            trainer,
            replay,
            batch: SampledBatch::default(),
            rng,
            updates,
            env_steps,
        }
    }

    /// The learner a [`Learner::state`] of the same config and layout saved: its next
    /// update is the one the saved learner would have made.
    ///
    /// # Errors
    /// If the state belongs to another network, memory or algorithm.
    pub fn restore(
        config: LearnerConfig,
        layout: &NetworkLayout,
        state: LearnerState,
    ) -> Result<Self, StateError> {
        let layout = Self::network_layout(&config, layout);
        let trainer: Box<dyn Trainer> = match config.backend {
            Backend::Fused => {
                let parameters = |bytes: Vec<u8>, which: &str| {
                    QNetwork::from_bytes(&layout, bytes, &Device::flex())
                        .map(|network| network.parameters())
                        .map_err(|e| StateError(format!("the {which} network does not fit the config: {e}")))
                };
                let online = parameters(state.online, "online")?;
                let target = parameters(state.target, "target")?;
                Box::new(
                    FusedTrainer::restore(
                        &layout,
                        online,
                        target,
                        &state.optimizer,
                        config.batch_size,
                        config.adam_epsilon as f32,
                        config.update_threads,
                    )
                    .map_err(StateError)?,
                )
            }
            burn => Box::new(
                BurnTrainer::restore(
                    &layout,
                    state.online,
                    state.target,
                    state.optimizer,
                    burn.device().autodiff(),
                    config.adam_epsilon as f32,
                )
                .map_err(StateError)?,
            ),
        };
        state
            .replay
            .check(config.memory_size, layout.inputs, config.replay == ReplayKind::Prioritized)
            .map_err(StateError)?;
        Ok(Self::assemble(config, layout, trainer, state.replay, state.rng, state.updates, state.env_steps))
    }

    /// Everything needed to [`Learner::restore`] this learner.
    ///
    /// # Errors
    /// If a network or the optimiser cannot be serialised.
    pub fn state(&self) -> Result<LearnerState, StateError> {
        let [online, target] = self.trainer.records(&self.layout).map_err(StateError)?;
        Ok(LearnerState {
            online,
            target,
            optimizer: self.trainer.optimizer_state().map_err(StateError)?,
            replay: self.replay.clone(),
            rng: self.rng.clone(),
            updates: self.updates,
            env_steps: self.env_steps,
        })
    }

    /// `layout` with the config's hidden layers and duelling.
    pub(crate) fn network_layout(config: &LearnerConfig, layout: &NetworkLayout) -> NetworkLayout {
        NetworkLayout {
            hidden: config.hidden.clone(),
            dueling: config.network == Network::Dueling,
            ..layout.clone()
        }
    }

    /// The online network as a burn module (for model files and evaluation).
    pub fn model(&self) -> QNetwork {
        QNetwork::from_parameters(
            &self.layout,
            &self.trainer.online_parameters(),
            &self.config.backend.device(),
        )
    }

    /// Gradient steps made.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Env steps received.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Stores an actor's transitions.
    pub fn observe(&mut self, batch: &TransitionBatch) {
        let (next, current) = (&mut self.next_target, &mut self.current_target);
        self.replay.insert_noting(batch, |slot| {
            next.overwritten(slot);
            if let Some(current) = current.as_mut() {
                current.overwritten(slot);
            }
        });
        self.env_steps += batch.len() as u64;
    }

    /// True once the memory holds a batch (and `learning_starts` transitions), the point
    /// where updates start.
    pub fn ready(&self) -> bool {
        self.replay.len() >= self.config.batch_size.max(self.config.learning_starts)
    }

    /// Moves PER's β along its schedule: `progress` 0 is the start of the run, 1 its end.
    pub fn set_progress(&mut self, progress: f64) {
        let start = self.config.per_beta;
        if let Some(per) = self.replay.prioritization() {
            per.beta = start + (1.0 - start) * progress.clamp(0.0, 1.0);
        }
    }

    /// One gradient step on a sampled minibatch, then the target update when due.
    ///
    /// # Errors
    /// If the loss is not finite; the networks are left as they were before the step.
    pub fn update(&mut self) -> Result<UpdateStats, NumericalError> {
        let (n, actions) = (self.config.batch_size, self.layout.actions);
        let rule = self.config.target;
        let alpha = self.config.advantage_learning as f32;
        self.replay.sample(n, &mut self.rng, &mut self.batch);
        let b = &self.batch;
        self.next_target.choose_rows(&b.indices);
        if let Some(current) = &mut self.current_target {
            current.choose_rows(&b.indices);
        }
        let target_rows = TargetRows {
            current: self.current_target.as_ref().map_or(&[], |current| &current.rows),
            next: &self.next_target.rows,
        };
        let q = self.trainer.evaluate(b, rule.uses_online_next(), target_rows);
        self.next_target.fill(&b.indices, q.next_target);
        if let Some(current) = &mut self.current_target {
            current.fill(&b.indices, q.current_target);
        }
        fn row(values: &[f32], width: usize, i: usize) -> &[f32] {
            &values[i * width..(i + 1) * width]
        }
        let (mut loss, mut q_taken) = (0.0, 0.0);
        for i in 0..n {
            // Q-learning's evaluation has no Q_online(s') rows, and its rule reads none.
            let next_online = if rule.uses_online_next() { row(q.online, actions, n + i) } else { &[] };
            let next_value = rule.next_state_value(row(&self.next_target.values, actions, i), next_online);
            // R + γ^k · bootstrap · V(s'): k is 1 for a 1-step transition, n for an n-step one.
            let mut target =
                b.rewards[i] + self.discounts[usize::from(b.steps[i])] * b.bootstrap[i] * next_value;
            let taken = usize::try_from(b.actions[i]).expect("actions are indices");
            if let Some(current) = &self.current_target {
                target -= advantage_correction(alpha, row(&current.values, actions, i), taken);
            }
            let q_online = row(q.online, actions, i)[taken];
            q_taken += q_online;
            let td = q_online - target;
            let (value, slope) = self.config.loss.value_and_slope(td);
            loss += b.weights[i] * value;
            self.errors[i] = td;
            self.slopes[i] = b.weights[i] * slope / n as f32;
        }
        let loss = loss / n as f32;
        if !loss.is_finite() {
            return Err(NumericalError { loss, update: self.updates });
        }
        if self.replay.prioritization().is_some() {
            self.replay.update_priorities(&self.batch.indices, &self.errors);
        }
        self.trainer.descend(&self.batch.actions, &self.slopes, self.config.step_size().after(self.updates));
        self.updates += 1;
        if self.updates <= self.config.gamma_rise_updates {
            discount_powers(self.config.discount().after(self.updates), &mut self.discounts);
        }
        if self.updates.is_multiple_of(self.config.target_update) {
            self.trainer.move_target(self.config.target_tau as f32);
            self.next_target.target_changed();
            if let Some(current) = &mut self.current_target {
                current.target_changed();
            }
        }
        Ok(UpdateStats { loss, q_taken: q_taken / n as f32 })
    }

    /// The online weights for the actors.
    pub fn snapshot(&self, version: u64) -> WeightSnapshot {
        let mut snapshot = WeightSnapshot {
            version,
            learner_updates: 0,
            env_steps: 0,
            layout: self.layout.clone(),
            parameters: Vec::new(),
        };
        self.refresh_snapshot(&mut snapshot, version);
        snapshot
    }

    /// Makes `snapshot`, one of [`Learner::snapshot`]'s, that of now as `version`,
    /// reusing its parameters' allocation.
    pub fn refresh_snapshot(&self, snapshot: &mut WeightSnapshot, version: u64) {
        (snapshot.version, snapshot.learner_updates, snapshot.env_steps) =
            (version, self.updates, self.env_steps);
        debug_assert_eq!(snapshot.layout, self.layout, "a snapshot of this learner's network");
        self.trainer.write_online_parameters(&mut snapshot.parameters);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(algorithm: Algorithm) -> LearnerConfig {
        let (target, network, replay) = algorithm.axes();
        LearnerConfig {
            target,
            network,
            replay,
            loss: Loss::Mse,
            learning_rate: 1e-2,
            learning_rate_decay_updates: 0,
            learning_rate_final: 0.0,
            gamma: 0.9,
            gamma_rise_updates: 0,
            gamma_final: 0.0,
            batch_size: 4,
            memory_size: 64,
            target_update: 3,
            target_tau: 1.0,
            per_tau: 0.7,
            per_beta: 0.5,
            hidden: vec![8],
            backend: Backend::Fused,
            adam_epsilon: 1e-5,
            learning_starts: 0,
            advantage_learning: 0.0,
            update_threads: 1,
        }
    }

    const BACKENDS: [Backend; 2] = [Backend::Fused, Backend::Flex];

    fn on(backend: Backend, algorithm: Algorithm) -> LearnerConfig {
        LearnerConfig { backend, ..config(algorithm) }
    }

    fn layout() -> NetworkLayout {
        NetworkLayout::scaled(&[(-1.0, 1.0); 2], vec![8], 3, false)
    }

    fn transitions() -> TransitionBatch {
        let mut batch = TransitionBatch::new(0, 2);
        for k in 0..16 {
            let x = k as f32 / 16.0;
            batch.push(&[x, -x], (k % 3) as u8, x, &[x + 0.1, -x], k % 5 == 0, 1);
        }
        batch
    }

    fn target_parameters(learner: &Learner) -> Vec<f32> {
        learner.trainer.target_parameters()
    }

    fn online_parameters(learner: &Learner) -> Vec<f32> {
        learner.trainer.online_parameters()
    }

    /// `count` transitions of `inputs` observation values spread over `actions` actions.
    fn spread_transitions(inputs: usize, actions: usize, count: usize) -> TransitionBatch {
        let mut batch = TransitionBatch::new(0, inputs);
        for k in 0..count {
            let x = |j: usize| ((k * 7 + j * 3) % 17) as f32 / 8.5 - 1.0;
            let observation: Vec<f32> = (0..inputs).map(x).collect();
            let next: Vec<f32> = (0..inputs).map(|j| x(j + 1)).collect();
            batch.push(&observation, (k % actions) as u8, x(0), &next, k % 5 == 0, 1);
        }
        batch
    }

    /// The target network's Q-values kept between updates ([`TargetSide`]) change no bit
    /// of any update: a learner that has the trainer compute every row makes the same ones,
    /// through target copies (every 20 updates) and overwritten slots (16 new transitions
    /// into a memory of 64 every 10 updates), for every algorithm with and without
    /// advantage learning (which keeps the values of s too), on a network of row loops and
    /// on the temperature task's, whose products are gemm's (a lone row among them included).
    #[test]
    fn kept_target_values_change_no_update() {
        let tempreg = NetworkLayout::scaled(&[(-1.0, 1.0); 9], vec![128, 128], 8, false);
        let algorithms = [Algorithm::Dqn, Algorithm::Ddqn, Algorithm::Dueling, Algorithm::Per];
        for (algorithm, advantage_learning) in algorithms.into_iter().flat_map(|a| [(a, 0.0), (a, 0.9)]) {
            for (layout, hidden) in [(layout(), vec![8]), (tempreg.clone(), vec![128, 128])] {
                let config = LearnerConfig {
                    hidden,
                    batch_size: 16,
                    target_update: 20,
                    advantage_learning,
                    ..config(algorithm)
                };
                let mut learners = [true, false].map(|keep| {
                    let mut learner = Learner::new(config.clone(), &layout, 3);
                    if !keep {
                        learner.next_target.keep_nothing();
                        learner.current_target.iter_mut().for_each(TargetSide::keep_nothing);
                    }
                    learner
                });
                assert!(learners[0].next_target.keeps(), "the fused trainer's rows are independent");
                assert_eq!(learners[0].current_target.is_some(), advantage_learning > 0.0);
                let all = spread_transitions(layout.inputs, layout.actions, 16 * 21);
                let (mut read_back, mut lone) = (0, 0);
                for update in 0..80 {
                    if update % 10 == 0 {
                        let mut chunk = TransitionBatch::new(0, layout.inputs);
                        for k in update / 10 * 16..(update / 10 + 1) * 16 {
                            let row = k * layout.inputs..(k + 1) * layout.inputs;
                            let (observation, next) =
                                (&all.observations[row.clone()], &all.next_observations[row]);
                            chunk.push(
                                observation,
                                all.actions[k],
                                all.rewards[k],
                                next,
                                all.terminated[k],
                                1,
                            );
                        }
                        learners.iter_mut().for_each(|learner| learner.observe(&chunk));
                    }
                    let [kept, fresh] = learners.each_mut().map(|learner| learner.update().unwrap().loss);
                    assert_eq!(kept.to_bits(), fresh.to_bits(), "{algorithm:?} update {update}");
                    let computed = &learners[0].next_target.rows;
                    read_back += config.batch_size - computed.len();
                    lone += usize::from(computed.len() == 1);
                }
                let [kept, fresh] = learners.each_ref().map(online_parameters);
                assert!(kept.iter().zip(&fresh).all(|(a, b)| a.to_bits() == b.to_bits()), "{algorithm:?}");
                assert!(read_back > 100, "{algorithm:?}: {read_back} rows read back");
                assert!(lone > 0, "{algorithm:?}: no lone row was computed");
            }
        }
    }

    /// Six updates by a fused and a burn learner from the same start: the same losses and
    /// parameters to rounding.
    fn assert_same_updates(config: LearnerConfig, layout: &NetworkLayout, batch: &TransitionBatch) {
        let case = format!(
            "{:?} {:?} {:?} batch {}",
            config.algorithm_name(),
            config.loss,
            config.hidden,
            config.batch_size
        );
        let mut learners = [Backend::Fused, Backend::Flex].map(|backend| {
            let mut learner = Learner::new(LearnerConfig { backend, ..config.clone() }, layout, 9);
            learner.observe(batch);
            learner
        });
        for update in 0..6 {
            let [fused, burn] = learners.each_mut().map(|l| l.update().unwrap().loss);
            assert!(
                (fused - burn).abs() <= 1e-5 * burn.abs().max(1.0),
                "{case} update {update}: {fused} vs {burn}"
            );
        }
        let [fused, burn] = learners.each_ref().map(online_parameters);
        let largest = fused.iter().zip(&burn).map(|(f, b)| (f - b).abs()).fold(0.0, f32::max);
        assert!(largest < 1e-5, "{case}: parameters differ by {largest}");
        assert_eq!(learners[0].model().parameters(), fused, "{case}: the model holds the trained parameters");
    }

    /// The fused trainer makes burn's updates: the same losses and, after six Adam steps,
    /// the same parameters to rounding, for every algorithm and loss (Duelling exercises
    /// the two-stream backward pass, PER the importance weights), through every path of
    /// the three layer shapes: few outputs, forward by gemm (8 → 6) and by dot products
    /// (18 → 3), few inputs first (2 → 20) and reading another layer (4 → 32), gemm inside
    /// (20 → 18), first (20 inputs) and last (18 actions), a duelling network of depth 1
    /// and 2, MountainCar's final preset (2 → 256 → 3, batch 512) and the temperature
    /// task's sizes (9 → 128 by gemm, 128 → 8 forward by gemm).
    /// The loss and its slopes are one piece of code for both trainers, checked on its own
    /// in `losses_and_slopes_on_hand_made_errors`.
    #[test]
    fn fused_and_burn_trainers_make_the_same_updates() {
        let algorithms = [Algorithm::Dqn, Algorithm::Ddqn, Algorithm::Dueling, Algorithm::Per];
        for algorithm in algorithms {
            for loss in [Loss::Mse, Loss::Huber] {
                for hidden in [vec![8, 6], vec![20, 18], vec![4, 32], vec![20]] {
                    assert_same_updates(
                        LearnerConfig { loss, hidden, ..config(algorithm) },
                        &layout(),
                        &transitions(),
                    );
                }
            }
            // Rows that leave a remainder after the row blocks of the narrow loops (7 and
            // 14 rows), and widths that leave a remainder after their vectors.
            let odd_batch = LearnerConfig { batch_size: 7, hidden: vec![20], ..config(algorithm) };
            assert_same_updates(odd_batch, &layout(), &transitions());
            let wide = NetworkLayout::scaled(&[(-1.0, 1.0); 20], vec![24], 18, false);
            let wide_config = LearnerConfig { hidden: vec![24], ..config(algorithm) };
            assert_same_updates(wide_config, &wide, &spread_transitions(20, 18, 32));
            let mountaincar = NetworkLayout::scaled(&[(-1.0, 1.0); 2], vec![256], 3, false);
            let final_preset = LearnerConfig { batch_size: 512, memory_size: 2048, ..config(algorithm) };
            assert_same_updates(
                LearnerConfig { hidden: vec![256], ..final_preset },
                &mountaincar,
                &spread_transitions(2, 3, 2048),
            );
            let tempreg = NetworkLayout::scaled(&[(-1.0, 1.0); 9], vec![128, 128], 8, false);
            let sizes = LearnerConfig { batch_size: 128, memory_size: 512, ..config(algorithm) };
            assert_same_updates(
                LearnerConfig { hidden: vec![128, 128], ..sizes },
                &tempreg,
                &spread_transitions(9, 8, 512),
            );
            for keep_value in [false, true] {
                let one_hot = LearnerConfig {
                    batch_size: 32,
                    memory_size: 256,
                    hidden: vec![32, 16],
                    ..config(algorithm)
                };
                assert_same_updates(one_hot, &one_hot_countdown(keep_value), &countdown_transitions(256));
            }
            // Advantage learning reads the target network's Q of s as well.
            let advantage_learning = LearnerConfig { advantage_learning: 0.9, ..config(algorithm) };
            assert_same_updates(advantage_learning.clone(), &layout(), &transitions());
            assert_same_updates(
                LearnerConfig {
                    hidden: vec![128, 128],
                    batch_size: 128,
                    memory_size: 512,
                    ..advantage_learning
                },
                &tempreg,
                &spread_transitions(9, 8, 512),
            );
        }
    }

    /// Advantage learning's fixed point on a one-state bandit whose three actions pay 1, 0
    /// and 0.5 and end the episode: the best action keeps its value, 1, and the others
    /// fall below it by their gaps over 1 − α, to (r − α) / (1 − α), on both trainers.
    /// Without it, the values are the rewards.
    #[test]
    fn advantage_learning_widens_the_gaps_by_one_over_one_minus_alpha() {
        let observation = [0.3, -0.3];
        let rewards = [1.0, 0.0, 0.5];
        let mut batch = TransitionBatch::new(0, 2);
        for k in 0..48 {
            batch.push(&observation, (k % 3) as u8, rewards[k % 3], &observation, true, 1);
        }
        for backend in BACKENDS {
            for alpha in [0.0, 0.5] {
                let config = LearnerConfig { advantage_learning: alpha, ..on(backend, Algorithm::Dqn) };
                let mut learner = Learner::new(config, &layout(), 4);
                learner.observe(&batch);
                for _ in 0..3000 {
                    learner.update().unwrap();
                }
                let q = learner.model().q_values(&observation);
                for (action, (&q, &reward)) in q.iter().zip(&rewards).enumerate() {
                    let fixed_point = (reward - alpha as f32) / (1.0 - alpha as f32);
                    assert!((q - fixed_point).abs() < 0.05, "{backend:?} α {alpha} action {action}: {q}");
                }
            }
        }
        let named = LearnerConfig { advantage_learning: 0.5, ..config(Algorithm::Ddqn) };
        assert_eq!(named.algorithm_name(), "ddqn+advantage-learning-0.5");
        assert_eq!(config(Algorithm::Ddqn).algorithm_name(), "ddqn");
    }

    /// The temperature task's layout with its countdown one-hot over 1..=24 (and its
    /// scaled value kept beside, with `keep_value`).
    fn one_hot_countdown(keep_value: bool) -> NetworkLayout {
        let one_hot = Some(protocol::OneHot { input: 5, count: 24, keep_value });
        NetworkLayout { one_hot, ..NetworkLayout::scaled(&[(-1.0, 1.0); 9], vec![32, 16], 8, false) }
    }

    /// [`spread_transitions`] of the temperature task's width whose countdowns count down
    /// from 30 (past the one-hot's 24) to 1.
    fn countdown_transitions(count: usize) -> TransitionBatch {
        let mut batch = spread_transitions(9, 8, count);
        for (k, (now, next)) in batch
            .observations
            .chunks_exact_mut(9)
            .zip(batch.next_observations.chunks_exact_mut(9))
            .enumerate()
        {
            now[5] = (30 - k % 30) as f32;
            next[5] = if now[5] == 1.0 { 30.0 } else { now[5] - 1.0 };
        }
        batch
    }

    /// Two update threads (the minibatch in halves, their gradients added) make burn's
    /// updates too, for every algorithm: MountainCar's final preset, the temperature
    /// task's sizes, a duelling network, and 65 rows (halves of 32 and 33, which leave
    /// remainders after the row blocks). Two such runs are the same to the bit; a batch
    /// too small to halve is the one-thread run's to the bit.
    #[test]
    fn two_update_threads_make_the_same_updates() {
        let two = |config: LearnerConfig| LearnerConfig { update_threads: 2, ..config };
        for algorithm in [Algorithm::Dqn, Algorithm::Ddqn, Algorithm::Dueling, Algorithm::Per] {
            let mountaincar = NetworkLayout::scaled(&[(-1.0, 1.0); 2], vec![256], 3, false);
            let final_preset = LearnerConfig { batch_size: 512, memory_size: 2048, ..config(algorithm) };
            let mountaincar_batch = spread_transitions(2, 3, 2048);
            assert_same_updates(
                two(LearnerConfig { hidden: vec![256], ..final_preset }),
                &mountaincar,
                &mountaincar_batch,
            );
            let tempreg = NetworkLayout::scaled(&[(-1.0, 1.0); 9], vec![128, 128], 8, false);
            let sizes = LearnerConfig { batch_size: 128, memory_size: 512, ..config(algorithm) };
            assert_same_updates(
                two(LearnerConfig { hidden: vec![128, 128], ..sizes }),
                &tempreg,
                &spread_transitions(9, 8, 512),
            );
            let odd =
                LearnerConfig { batch_size: 65, memory_size: 512, hidden: vec![20, 18], ..config(algorithm) };
            assert_same_updates(two(odd), &layout(), &spread_transitions(2, 3, 512));
        }
        let trained = |config: &LearnerConfig, layout: &NetworkLayout, batch: &TransitionBatch| {
            let mut learner = Learner::new(config.clone(), layout, 9);
            learner.observe(batch);
            let losses: Vec<u32> = (0..6).map(|_| learner.update().unwrap().loss.to_bits()).collect();
            (losses, online_parameters(&learner).iter().map(|p| p.to_bits()).collect::<Vec<_>>())
        };
        let tempreg = NetworkLayout::scaled(&[(-1.0, 1.0); 9], vec![32, 32], 8, false);
        let halved = two(LearnerConfig {
            batch_size: 128,
            memory_size: 512,
            hidden: vec![32, 32],
            ..config(Algorithm::Per)
        });
        let batch = spread_transitions(9, 8, 512);
        assert_eq!(
            trained(&halved, &tempreg, &batch),
            trained(&halved, &tempreg, &batch),
            "two runs on two threads"
        );
        let small = two(LearnerConfig { batch_size: 63, ..halved });
        let one_thread = LearnerConfig { update_threads: 1, ..small.clone() };
        assert_eq!(
            trained(&small, &tempreg, &batch),
            trained(&one_thread, &tempreg, &batch),
            "63 rows stay on one thread"
        );
    }

    /// Adam's ε reaches both trainers: at PyTorch's 1e-8 they still agree, and the
    /// parameters differ from those at burn's 1e-5.
    #[test]
    fn adam_epsilon_is_each_trainers_own() {
        let pytorch = LearnerConfig { adam_epsilon: 1e-8, hidden: vec![20], ..config(Algorithm::Ddqn) };
        assert_same_updates(pytorch, &layout(), &transitions());
        let trained = |adam_epsilon: f64, backend: Backend| {
            let config = LearnerConfig { adam_epsilon, backend, hidden: vec![20], ..config(Algorithm::Ddqn) };
            let mut learner = Learner::new(config, &layout(), 9);
            learner.observe(&transitions());
            for _ in 0..6 {
                learner.update().unwrap();
            }
            online_parameters(&learner)
        };
        for backend in BACKENDS {
            assert_ne!(trained(1e-8, backend), trained(1e-5, backend), "{backend:?}");
        }
    }

    #[test]
    fn the_step_size_falls_linearly_then_stays() {
        let decaying = StepSize { start: 1e-2, end: 2e-3, decay_updates: 4 };
        let sizes: Vec<f64> = (0..7).map(|k| decaying.after(k)).collect();
        for (size, expected) in sizes.iter().zip([1e-2, 8e-3, 6e-3, 4e-3, 2e-3, 2e-3, 2e-3]) {
            assert!((size - expected).abs() < 1e-15, "{sizes:?}");
        }
        let constant = StepSize { decay_updates: 0, ..decaying };
        assert!((0..7).all(|k| constant.after(k) == 1e-2));
        let config = LearnerConfig {
            learning_rate_final: 2e-3,
            learning_rate_decay_updates: 4,
            ..config(Algorithm::Ddqn)
        };
        assert_eq!(config.step_size(), decaying);
    }

    #[test]
    fn the_discount_rises_geometrically_in_its_horizon_then_stays() {
        let rising = Discount { start: 0.9, end: 0.99, rise_updates: 4 };
        let horizons: Vec<f64> = (0..6).map(|k| 1.0 / (1.0 - rising.after(k))).collect();
        let ten_to = |power: f64| 10f64.powf(power);
        for (horizon, expected) in
            horizons.iter().zip([10.0, ten_to(1.25), ten_to(1.5), ten_to(1.75), 100.0, 100.0])
        {
            assert!((horizon - expected).abs() < 1e-9, "{horizons:?}");
        }
        let constant = Discount { rise_updates: 0, ..rising };
        assert!((0..6).all(|k| constant.after(k) == 0.9));
        let config =
            LearnerConfig { gamma: 0.9, gamma_final: 0.99, gamma_rise_updates: 4, ..config(Algorithm::Ddqn) };
        assert_eq!(config.discount(), rising);
    }

    /// Each update bootstraps with the discount of its index: a rising learner makes the
    /// updates of a constant one whose γ is set to the schedule's before each, and not
    /// those of the first γ kept; restored mid-rise, it goes on from its count.
    #[test]
    fn the_discount_rises_with_the_updates() {
        let rising =
            LearnerConfig { gamma: 0.5, gamma_final: 0.99, gamma_rise_updates: 3, ..config(Algorithm::Ddqn) };
        let schedule = rising.discount();
        let constant = || LearnerConfig { gamma: 0.5, ..config(Algorithm::Ddqn) };
        let mut learners =
            [rising.clone(), constant(), constant()].map(|config| Learner::new(config, &layout(), 4));
        for learner in &mut learners {
            learner.observe(&transitions());
        }
        let mut restored = None;
        for update in 0..5 {
            discount_powers(schedule.after(update), &mut learners[1].discounts);
            if update == 2 {
                let state = learners[0].state().unwrap();
                restored = Some(Learner::restore(rising.clone(), &layout(), state).unwrap());
            }
            let stats = learners.each_mut().map(|learner| learner.update().unwrap());
            if let Some(restored) = &mut restored {
                assert_eq!(restored.update().unwrap(), stats[0], "update {update}");
            }
        }
        let [rose, set, kept] = learners.map(|learner| online_parameters(&learner));
        assert_eq!(rose, set);
        assert_ne!(rose, kept);
        assert_eq!(online_parameters(&restored.unwrap()), rose);
    }

    /// Each update takes the step size of its index on both trainers: a decaying learner
    /// makes the updates of a constant one whose rate is set to the schedule's before
    /// each, and not those of the first rate kept.
    #[test]
    fn the_step_size_decays_with_the_updates() {
        for backend in BACKENDS {
            let decaying = LearnerConfig {
                learning_rate_final: 1e-3,
                learning_rate_decay_updates: 3,
                ..on(backend, Algorithm::Ddqn)
            };
            let schedule = decaying.step_size();
            let mut learners = [decaying, on(backend, Algorithm::Ddqn), on(backend, Algorithm::Ddqn)]
                .map(|config| Learner::new(config, &layout(), 4));
            for learner in &mut learners {
                learner.observe(&transitions());
            }
            for update in 0..5 {
                learners[1].config.learning_rate = schedule.after(update);
                for learner in &mut learners {
                    learner.update().unwrap();
                }
            }
            let [decayed, set, kept] = learners.map(|learner| online_parameters(&learner));
            assert_eq!(decayed, set, "{backend:?}");
            assert_ne!(decayed, kept, "{backend:?}");
        }
    }

    #[test]
    fn updates_start_once_the_memory_holds_learning_starts() {
        let later = LearnerConfig { learning_starts: 10, ..config(Algorithm::Ddqn) };
        let mut learner = Learner::new(later, &layout(), 1);
        let mut one = TransitionBatch::new(0, 2);
        for i in 0..10 {
            assert!(!learner.ready(), "ready after {i} transitions");
            one.clear();
            one.push(&[0.1, 0.2], 1, -1.0, &[0.2, 0.3], false, 1);
            learner.observe(&one);
        }
        assert!(learner.ready());
        // Without the key, a batch (4) is enough.
        let mut spec = Learner::new(config(Algorithm::Ddqn), &layout(), 1);
        spec.observe(&transitions());
        assert!(spec.ready());
    }

    #[test]
    fn the_target_network_is_a_hard_copy_every_n_updates() {
        for (algorithm, backend) in [Algorithm::Dqn, Algorithm::Ddqn, Algorithm::Dueling, Algorithm::Per]
            .into_iter()
            .zip(BACKENDS.iter().cycle())
        {
            let mut learner = Learner::new(on(*backend, algorithm), &layout(), 1);
            learner.observe(&transitions());
            assert!(learner.ready());
            let initial = target_parameters(&learner);
            assert_eq!(initial, online_parameters(&learner));
            for update in 1..=3 {
                learner.update().unwrap();
                let online = online_parameters(&learner);
                assert_ne!(online, initial, "{algorithm:?} update {update} changed nothing");
                if update < 3 {
                    assert_eq!(target_parameters(&learner), initial, "{algorithm:?} copied early");
                } else {
                    assert_eq!(target_parameters(&learner), online, "{algorithm:?} did not copy");
                }
            }
        }
    }

    /// With τ below 1 each target update moves the target network τ of the way to the
    /// online one, on both trainers; the target values kept between updates follow it (a
    /// learner that keeps none makes the same updates).
    #[test]
    fn a_target_tau_below_one_moves_the_target_part_of_the_way() {
        let tau = 0.25_f32;
        for backend in BACKENDS {
            let config = LearnerConfig {
                target_update: 2,
                target_tau: f64::from(tau),
                ..on(backend, Algorithm::Ddqn)
            };
            let mut learners = [true, false].map(|keep| {
                let mut learner = Learner::new(config.clone(), &layout(), 1);
                if !keep {
                    learner.next_target.keep_nothing();
                }
                learner.observe(&transitions());
                learner
            });
            let mut expected = target_parameters(&learners[0]);
            for update in 1..=6 {
                for learner in &mut learners {
                    learner.update().unwrap();
                }
                let online = online_parameters(&learners[0]);
                if update % 2 == 0 {
                    for (t, o) in expected.iter_mut().zip(&online) {
                        *t = tau * o + (1.0 - tau) * *t;
                    }
                    assert_ne!(target_parameters(&learners[0]), online, "{backend:?} copied");
                }
                assert_eq!(target_parameters(&learners[0]), expected, "{backend:?} update {update}");
                assert_eq!(online_parameters(&learners[1]), online, "{backend:?} update {update}");
            }
        }
    }

    #[test]
    fn a_seed_fixes_the_updates() {
        let run = |seed| {
            let mut learner = Learner::new(config(Algorithm::Per), &layout(), seed);
            learner.observe(&transitions());
            (0..5).map(|_| learner.update().unwrap().loss).collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    /// A transition of k env steps is discounted by γ^k: with γ = 0.5, 2-step transitions
    /// train exactly as 1-step ones do with γ = 0.25 (both powers exact in f32).
    #[test]
    fn a_k_step_transition_bootstraps_with_gamma_to_the_k() {
        let run = |gamma: f64, steps: u8| {
            let mut batch = transitions();
            batch.steps.iter_mut().for_each(|k| *k = steps);
            let mut learner = Learner::new(LearnerConfig { gamma, ..config(Algorithm::Ddqn) }, &layout(), 5);
            learner.observe(&batch);
            (0..5).map(|_| learner.update().unwrap().loss).collect::<Vec<_>>()
        };
        assert_eq!(run(0.5, 2), run(0.25, 1));
        assert_ne!(run(0.5, 2), run(0.5, 1));
    }

    /// A restored learner makes the same updates the saved one goes on to make: the
    /// networks, Adam's moments, the memory (with its priorities), the generator and the
    /// step count a decaying step size reads all came back.
    #[test]
    fn a_restored_learner_continues_exactly() {
        for (algorithm, backend) in [Algorithm::Dqn, Algorithm::Dueling, Algorithm::Per]
            .into_iter()
            .flat_map(|a| BACKENDS.map(|b| (a, b)))
        {
            // Saved half-way through a decaying step size, which goes on from its count.
            let config = || LearnerConfig {
                learning_rate_final: 1e-3,
                learning_rate_decay_updates: 6,
                ..on(backend, algorithm)
            };
            let mut original = Learner::new(config(), &layout(), 6);
            original.observe(&transitions());
            for _ in 0..4 {
                original.update().unwrap();
            }
            let bytes = postcard::to_allocvec(&original.state().unwrap()).unwrap();
            let state: LearnerState = postcard::from_bytes(&bytes).unwrap();
            assert_eq!((state.updates(), state.env_steps()), (4, 16));
            let mut restored = Learner::restore(config(), &layout(), state).unwrap();
            for _ in 0..4 {
                assert_eq!(
                    restored.update().unwrap(),
                    original.update().unwrap(),
                    "{algorithm:?} {backend:?}"
                );
            }
            assert_eq!(online_parameters(&restored), online_parameters(&original));
            assert_eq!(target_parameters(&restored), target_parameters(&original));
        }
    }

    #[test]
    fn a_state_of_another_config_is_refused() {
        let state = || Learner::new(config(Algorithm::Ddqn), &layout(), 1).state().unwrap();
        let refusal = |c: LearnerConfig| Learner::restore(c, &layout(), state()).err().unwrap().to_string();
        let mut wider = config(Algorithm::Ddqn);
        wider.hidden = vec![9];
        assert!(refusal(wider).contains("online network does not fit"));
        let mut larger = config(Algorithm::Ddqn);
        larger.memory_size = 65;
        assert!(refusal(larger).contains("the config asks for 65"), "{}", refusal(config(Algorithm::Ddqn)));
        assert!(refusal(config(Algorithm::Per)).contains("asks for PER"));
        // One trainer's optimiser state is no other's.
        let burn_state = Learner::new(on(Backend::Flex, Algorithm::Ddqn), &layout(), 1).state().unwrap();
        let error = Learner::restore(config(Algorithm::Ddqn), &layout(), burn_state).err().unwrap();
        assert!(error.to_string().contains("Adam state"), "{error}");
        let error = Learner::restore(on(Backend::Flex, Algorithm::Ddqn), &layout(), state()).err().unwrap();
        assert!(error.to_string().contains("optimiser state is unreadable"), "{error}");
    }

    #[test]
    fn snapshots_carry_the_counters_and_all_parameters() {
        let mut learner = Learner::new(config(Algorithm::Dueling), &layout(), 2);
        learner.observe(&transitions());
        learner.update().unwrap();
        let snapshot = learner.snapshot(7);
        assert_eq!((snapshot.version, snapshot.learner_updates, snapshot.env_steps), (7, 1, 16));
        assert!(snapshot.layout.dueling);
        assert_eq!(snapshot.parameters.len(), snapshot.layout.parameter_count());
    }

    /// The loop publishes weights by refreshing one snapshot: it becomes the snapshot of
    /// now, in the allocation it had, with either trainer.
    #[test]
    fn a_refreshed_snapshot_is_a_new_one_in_the_old_buffer() {
        for backend in [Backend::Fused, Backend::Flex] {
            let mut learner = Learner::new(on(backend, Algorithm::Ddqn), &layout(), 2);
            let mut snapshot = learner.snapshot(0);
            let before = snapshot.clone();
            learner.observe(&transitions());
            learner.update().unwrap();
            let buffer = snapshot.parameters.as_ptr();
            learner.refresh_snapshot(&mut snapshot, 1);
            assert_eq!(snapshot, learner.snapshot(1), "{backend:?}");
            assert_ne!(snapshot.parameters, before.parameters, "{backend:?}: the update moved them");
            if backend == Backend::Fused {
                assert_eq!(snapshot.parameters.as_ptr(), buffer, "no new allocation");
            }
        }
    }

    #[test]
    fn a_diverging_loss_stops_training() {
        let mut c = config(Algorithm::Ddqn);
        c.learning_rate = 1e30;
        let mut learner = Learner::new(c, &layout(), 5);
        let mut batch = transitions();
        batch.rewards.iter_mut().for_each(|r| *r = 1e30);
        learner.observe(&batch);
        let error = (0..50).find_map(|_| learner.update().err()).expect("the loss diverges");
        assert!(!error.loss.is_finite());
        assert!(error.to_string().contains("training stopped"));
    }
}
