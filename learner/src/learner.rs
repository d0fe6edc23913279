//! The learner: replay memory, online and target networks, Adam, and the update step
//! that the four algorithms share.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, OptimizerRecord};
use burn::tensor::{Bytes, Device, Int, Tensor, TensorData};
use envs::{EnvRng, rng_from_seed};
use protocol::{NetworkLayout, TransitionBatch, WeightSnapshot};
use serde::{Deserialize, Serialize};

use crate::network::QNetwork;
use crate::replay::{Replay, SampledBatch};

/// The algorithms of chapter 2. Duelling and PER are built on DDQN, as in the dissertation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Target `r + γ max_a' Q_target(s', a')`.
    Dqn,
    /// Target `r + γ Q_target(s', argmax_a' Q_online(s', a'))`.
    Ddqn,
    /// DDQN with the duelling network.
    Dueling,
    /// DDQN with proportional prioritised replay.
    Per,
}

impl Algorithm {
    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dqn => "dqn",
            Self::Ddqn => "ddqn",
            Self::Dueling => "dueling",
            Self::Per => "per",
        }
    }

    fn double(self) -> bool {
        self != Self::Dqn
    }

    /// Whether the network has value and advantage streams.
    pub fn dueling(self) -> bool {
        self == Self::Dueling
    }

    fn prioritized(self) -> bool {
        self == Self::Per
    }
}

/// The regression loss on the TD error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Loss {
    /// Mean squared error, as PyTorch's `mse_loss` (no factor ½).
    Mse,
    /// Huber loss with threshold 1, as PyTorch's `smooth_l1_loss`.
    Huber,
}

/// The CPU backend the learner's tensors run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// burn's Flex backend.
    Flex,
    /// burn's NdArray backend (deprecated in burn 0.22).
    Ndarray,
}

impl Backend {
    /// The backend's device, for inference.
    pub fn device(self) -> Device {
        match self {
            Self::Flex => Device::flex(),
            #[allow(deprecated)]
            Self::Ndarray => Device::ndarray(),
        }
    }

    /// The backend's device with autodiff, for training.
    pub fn autodiff_device(self) -> Device {
        self.device().autodiff()
    }
}

/// Everything the learner needs to know; every field has a preset value (SPEC.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerConfig {
    /// DQN, DDQN, Duelling DDQN or PER DDQN.
    pub algorithm: Algorithm,
    /// MSE or Huber.
    pub loss: Loss,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// Discount factor γ.
    pub gamma: f64,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Replay capacity in transitions.
    pub memory_size: usize,
    /// Gradient steps between hard copies of the online network into the target network.
    pub target_update: u64,
    /// PER's sampling exponent τ.
    pub per_tau: f64,
    /// PER's importance-sampling exponent β at the start; it anneals to 1 over the run.
    pub per_beta: f64,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Tensor backend.
    pub backend: Backend,
}

/// What one gradient step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateStats {
    /// The minibatch loss.
    pub loss: f32,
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

/// The regression target `r + γ · bootstrap · V(s')`, where bootstrap is 0 after a
/// terminal transition, and the next state's value is where the algorithms differ:
pub fn bootstrap_target(
    algorithm: Algorithm,
    gamma: f64,
    rewards: Tensor<2>,
    bootstrap: Tensor<2>,
    next_q_target: Tensor<2>,
    next_q_online: Tensor<2>,
) -> Tensor<2> {
    let next_value = if algorithm.double() {
        next_q_target.gather(1, next_q_online.argmax(1)) // DDQN: online network picks, target rates
    } else {
        next_q_target.max_dim(1) // DQN: target network picks and rates
    };
    rewards + bootstrap * next_value * gamma
}

/// The per-transition loss of TD errors `td`.
pub fn elementwise_loss(loss: Loss, td: Tensor<2>) -> Tensor<2> {
    match loss {
        Loss::Mse => td.square(),
        Loss::Huber => {
            let quadratic = td.clone().abs().clamp_max(1.0);
            let linear = td.abs() - quadratic.clone();
            quadratic.square() * 0.5 + linear
        }
    }
}

/// Everything a [`Learner`] needs to go on exactly where it stopped: both networks (burn
/// records), Adam's moments, the replay memory, the sampling generator and the counters.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LearnerState {
    online: Vec<u8>,
    target: Vec<u8>,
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
    device: Device,
    online: Option<QNetwork>,
    target: QNetwork,
    optimizer: ModuleOptimizer,
    replay: Replay,
    batch: SampledBatch,
    rng: EnvRng,
    updates: u64,
    env_steps: u64,
}

impl Learner {
    /// A learner for networks shaped like `layout` (whose `hidden` and `dueling` the
    /// config overrides), with weights and sampling drawn from `seed`.
    pub fn new(config: LearnerConfig, layout: &NetworkLayout, seed: u64) -> Self {
        let layout = Self::network_layout(&config, layout);
        let device = config.backend.autodiff_device();
        let mut rng = rng_from_seed(seed);
        let online = QNetwork::init(&layout, &mut rng, &device);
        let target = online.valid();
        let replay = if config.algorithm.prioritized() {
            Replay::prioritized(config.memory_size, layout.inputs, config.per_tau, config.per_beta)
        } else {
            Replay::uniform(config.memory_size, layout.inputs)
        };
        Self {
            optimizer: AdamConfig::new().init(),
            config,
            device,
            online: Some(online),
            target,
            replay,
            batch: SampledBatch::default(),
            rng,
            updates: 0,
            env_steps: 0,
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
        let device = config.backend.autodiff_device();
        let network = |bytes: Vec<u8>, device: &Device, which: &str| {
            QNetwork::from_bytes(&layout, bytes, device)
                .map_err(|e| StateError(format!("the {which} network does not fit the config: {e}")))
        };
        let online = network(state.online, &device, "online")?;
        let target = network(state.target, &device.clone().inner(), "target")?;
        let record = OptimizerRecord::from_bytes(Bytes::from_bytes_vec(state.optimizer))
            .map_err(|e| StateError(format!("the optimiser state is unreadable: {e}")))?;
        state
            .replay
            .check(config.memory_size, layout.inputs, config.algorithm.prioritized())
            .map_err(StateError)?;
        Ok(Self {
            optimizer: AdamConfig::new().init().load_record(record),
            config,
            device,
            online: Some(online),
            target,
            replay: state.replay,
            batch: SampledBatch::default(),
            rng: state.rng,
            updates: state.updates,
            env_steps: state.env_steps,
        })
    }

    /// Everything needed to [`Learner::restore`] this learner.
    ///
    /// # Errors
    /// If burn cannot serialise a network or the optimiser.
    pub fn state(&self) -> Result<LearnerState, StateError> {
        let record = |network: &QNetwork| network.to_bytes().map_err(|e| StateError(e.to_string()));
        let optimizer = self.optimizer.to_record().into_bytes().map_err(|e| StateError(e.to_string()))?;
        Ok(LearnerState {
            online: record(self.online())?,
            target: record(&self.target)?,
            optimizer: optimizer.to_vec(),
            replay: self.replay.clone(),
            rng: self.rng.clone(),
            updates: self.updates,
            env_steps: self.env_steps,
        })
    }

    /// `layout` with the config's hidden layers and duelling.
    fn network_layout(config: &LearnerConfig, layout: &NetworkLayout) -> NetworkLayout {
        NetworkLayout { hidden: config.hidden.clone(), dueling: config.algorithm.dueling(), ..layout.clone() }
    }

    /// The online network.
    pub fn online(&self) -> &QNetwork {
        self.online.as_ref().expect("the online network is only taken during an update")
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
        self.replay.insert(batch);
        self.env_steps += batch.len() as u64;
    }

    /// True once the memory holds a batch, the point where updates start.
    pub fn ready(&self) -> bool {
        self.replay.len() >= self.config.batch_size
    }

    /// Moves PER's β along its schedule: `progress` 0 is the start of the run, 1 its end.
    pub fn set_progress(&mut self, progress: f64) {
        let start = self.config.per_beta;
        if let Some(per) = self.replay.prioritization() {
            per.beta = start + (1.0 - start) * progress.clamp(0.0, 1.0);
        }
    }

    /// One gradient step on a sampled minibatch, then the hard target copy when due.
    ///
    /// # Errors
    /// If the loss is not finite; the networks are left as they were before the step.
    pub fn update(&mut self) -> Result<UpdateStats, NumericalError> {
        let n = self.config.batch_size;
        self.replay.sample(n, &mut self.rng, &mut self.batch);
        let online = self.online.take().expect("the online network is present between updates");
        let b = &self.batch;
        let inputs = online.layout().inputs;
        let inner = self.device.clone().inner();
        let matrix = |v: &[f32], cols: usize, device: &Device| {
            Tensor::<2>::from_data(TensorData::new(v.to_vec(), [v.len() / cols, cols]), device)
        };
        let observations = matrix(&b.observations, inputs, &self.device);
        let next_observations = matrix(&b.next_observations, inputs, &inner);
        let actions = Tensor::<2, Int>::from_data(TensorData::new(b.actions.clone(), [n, 1]), &self.device);

        // One forward pass over s and s' together: the s half is trained, the s' half
        // only picks DDQN's next action (DQN ignores it).
        let q = online.forward(Tensor::cat(vec![observations, next_observations.clone().autodiff()], 0));
        let q_taken = q.clone().slice(0..n).gather(1, actions);
        let next_q_target = self.target.forward(next_observations);
        let next_q_online = q.slice(n..2 * n).inner();
        let target = bootstrap_target(
            self.config.algorithm,
            self.config.gamma,
            matrix(&b.rewards, 1, &inner),
            matrix(&b.bootstrap, 1, &inner),
            next_q_target,
            next_q_online,
        );
        let td = q_taken - target;
        let elementwise = elementwise_loss(self.config.loss, td.clone());
        let loss = (elementwise * matrix(&b.weights, 1, &inner)).mean();
        let loss_value = loss.clone().inner().into_scalar::<f32>();
        if !loss_value.is_finite() {
            self.online = Some(online);
            return Err(NumericalError { loss: loss_value, update: self.updates });
        }
        if self.replay.prioritization().is_some() {
            let errors: Vec<f32> = td.inner().into_data().iter::<f32>().collect();
            self.replay.update_priorities(&self.batch.indices, &errors);
        }
        let gradients = GradientsParams::from_grads(loss.backward(), &online);
        let online = self.optimizer.step(self.config.learning_rate, online, gradients);
        self.updates += 1;
        if self.updates.is_multiple_of(self.config.target_update) {
            self.target = online.valid();
        }
        self.online = Some(online);
        Ok(UpdateStats { loss: loss_value })
    }

    /// The online weights for the actors.
    pub fn snapshot(&self, version: u64) -> WeightSnapshot {
        let online = self.online();
        WeightSnapshot {
            version,
            learner_updates: self.updates,
            env_steps: self.env_steps,
            layout: online.layout().clone(),
            parameters: online.parameters(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tensor(rows: &[&[f32]]) -> Tensor<2> {
        let cols = rows[0].len();
        let values: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
        Tensor::from_data(TensorData::new(values, [rows.len(), cols]), &Device::flex())
    }

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().iter::<f32>().collect()
    }

    #[test]
    fn dqn_and_ddqn_targets_on_a_hand_made_batch() {
        let next_q_target = || tensor(&[&[1.0, 5.0, 2.0], &[4.0, 0.0, 3.0]]);
        let next_q_online = || tensor(&[&[0.0, 1.0, 9.0], &[7.0, 8.0, 6.0]]);
        let rewards = || tensor(&[&[1.0], &[2.0]]);
        // The second transition terminated: no bootstrap.
        let bootstrap = || tensor(&[&[1.0], &[0.0]]);
        let target =
            |a| values(bootstrap_target(a, 0.5, rewards(), bootstrap(), next_q_target(), next_q_online()));
        // DQN: the target network's max, 5.
        assert_eq!(target(Algorithm::Dqn), [1.0 + 0.5 * 5.0, 2.0]);
        // DDQN: the online network picks action 2, which the target network rates 2.
        for double in [Algorithm::Ddqn, Algorithm::Dueling, Algorithm::Per] {
            assert_eq!(target(double), [1.0 + 0.5 * 2.0, 2.0]);
        }
    }

    #[test]
    fn losses_on_hand_made_errors() {
        let td = || tensor(&[&[0.5], &[-2.0]]);
        assert_eq!(values(elementwise_loss(Loss::Mse, td())), [0.25, 4.0]);
        // Huber: quadratic within 1, linear beyond.
        assert_eq!(values(elementwise_loss(Loss::Huber, td())), [0.125, 1.5]);
    }

    fn config(algorithm: Algorithm) -> LearnerConfig {
        LearnerConfig {
            algorithm,
            loss: Loss::Mse,
            learning_rate: 1e-2,
            gamma: 0.9,
            batch_size: 4,
            memory_size: 64,
            target_update: 3,
            per_tau: 0.7,
            per_beta: 0.5,
            hidden: vec![8],
            backend: Backend::Flex,
        }
    }

    fn layout() -> NetworkLayout {
        NetworkLayout::scaled(&[(-1.0, 1.0); 2], vec![8], 3, false)
    }

    fn transitions() -> TransitionBatch {
        let mut batch = TransitionBatch::new(0, 2);
        for k in 0..16 {
            let x = k as f32 / 16.0;
            batch.push(&[x, -x], (k % 3) as u8, x, &[x + 0.1, -x], k % 5 == 0);
        }
        batch
    }

    fn target_parameters(learner: &Learner) -> Vec<f32> {
        learner.target.parameters()
    }

    #[test]
    fn the_target_network_is_a_hard_copy_every_n_updates() {
        for algorithm in [Algorithm::Dqn, Algorithm::Ddqn, Algorithm::Dueling, Algorithm::Per] {
            let mut learner = Learner::new(config(algorithm), &layout(), 1);
            learner.observe(&transitions());
            assert!(learner.ready());
            let initial = target_parameters(&learner);
            assert_eq!(initial, learner.online().parameters());
            for update in 1..=3 {
                learner.update().unwrap();
                let online = learner.online().parameters();
                assert_ne!(online, initial, "{algorithm:?} update {update} changed nothing");
                if update < 3 {
                    assert_eq!(target_parameters(&learner), initial, "{algorithm:?} copied early");
                } else {
                    assert_eq!(target_parameters(&learner), online, "{algorithm:?} did not copy");
                }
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

    /// A restored learner makes the same updates the saved one goes on to make: the
    /// networks, Adam's moments, the memory (with its priorities) and the generator all
    /// came back.
    #[test]
    fn a_restored_learner_continues_exactly() {
        for algorithm in [Algorithm::Dqn, Algorithm::Per] {
            let mut original = Learner::new(config(algorithm), &layout(), 6);
            original.observe(&transitions());
            for _ in 0..4 {
                original.update().unwrap();
            }
            let bytes = postcard::to_allocvec(&original.state().unwrap()).unwrap();
            let state: LearnerState = postcard::from_bytes(&bytes).unwrap();
            assert_eq!((state.updates(), state.env_steps()), (4, 16));
            let mut restored = Learner::restore(config(algorithm), &layout(), state).unwrap();
            for _ in 0..4 {
                assert_eq!(restored.update().unwrap(), original.update().unwrap(), "{algorithm:?}");
            }
            assert_eq!(restored.online().parameters(), original.online().parameters());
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
