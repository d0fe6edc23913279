//! What a gradient step needs from the networks, whoever computes them: Q-values of a
//! sampled batch, then one Adam step down given slopes. [`BurnTrainer`] does it with burn's
//! autodiff on Flex or NdArray; [`crate::fused::FusedTrainer`] by hand. The algorithm
//! itself (targets, loss, priorities, target updates) is [`crate::Learner::update`]'s,
//! shared by both.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, OptimizerRecord};
use burn::tensor::{Bytes, Device, Int, Tensor, TensorData};
use protocol::NetworkLayout;

use crate::network::QNetwork;
use crate::replay::SampledBatch;

/// Q-values of one sampled batch of `n` transitions, row-major `[rows × actions]`.
pub(crate) struct Evaluation<'a> {
    /// The online network's Q of s, followed (when asked for) by its Q of s'.
    pub(crate) online: &'a [f32],
    /// The target network's Q of s for [`TargetRows::current`], in their order.
    pub(crate) current_target: &'a [f32],
    /// The target network's Q of s' for [`TargetRows::next`], in their order.
    pub(crate) next_target: &'a [f32],
}

/// The minibatch rows whose target-network Q-values an evaluation computes.
#[derive(Clone, Copy)]
pub(crate) struct TargetRows<'a> {
    /// Rows whose Q of s is asked for (advantage learning's correction; none otherwise).
    pub(crate) current: &'a [usize],
    /// Rows whose Q of s' is asked for.
    pub(crate) next: &'a [usize],
}

impl TargetRows<'_> {
    /// No rows: an evaluation of the online network alone.
    pub(crate) const NONE: TargetRows<'static> = TargetRows { current: &[], next: &[] };

    /// The rows asked for of the minibatch's `current` and `next` observations, those of
    /// s then those of s', into `out` (`inputs` values a row).
    pub(crate) fn gather(&self, current: &[f32], next: &[f32], inputs: usize, out: &mut [f32]) {
        let sources = self.current.iter().map(|&i| (current, i));
        let sources = sources.chain(self.next.iter().map(|&i| (next, i)));
        for (row, (source, i)) in out.chunks_exact_mut(inputs).zip(sources) {
            row.copy_from_slice(&source[i * inputs..(i + 1) * inputs]);
        }
    }

    /// How many rows are asked for.
    pub(crate) fn len(&self) -> usize {
        self.current.len() + self.next.len()
    }
}

/// Moves `target` `tau` of the way to `online`: target ← τ·online + (1 − τ)·target, a
/// copy when τ is 1.
pub(crate) fn polyak_step(target: &mut [f32], online: &[f32], tau: f32) {
    if tau == 1.0 {
        target.copy_from_slice(online);
    } else {
        for (t, &o) in target.iter_mut().zip(online) {
            *t = tau * o + (1.0 - tau) * *t;
        }
    }
}

/// The networks and their optimiser.
pub(crate) trait Trainer: Send {
    /// Q-values for the batch; `double` adds the online network's Q of s' (DDQN's picker);
    /// the target network's only for `target_rows`.
    fn evaluate(&mut self, batch: &SampledBatch, double: bool, target_rows: TargetRows<'_>)
    -> Evaluation<'_>;
    /// Whether a row's Q-values come out the same to the bit whatever rows are evaluated
    /// with it, so the target network's may be kept and read back ([`crate::target_cache`]).
    fn rows_independent(&self) -> bool;
    /// One Adam step on the loss whose derivative with respect to `Q(s_i, actions[i])` of
    /// the last [`Trainer::evaluate`] is `slopes[i]`.
    fn descend(&mut self, actions: &[i64], slopes: &[f32], learning_rate: f64);
    /// Moves the target network `tau` of the way to the online network, parameter by
    /// parameter; 1 is the hard copy.
    fn move_target(&mut self, tau: f32);
    /// Flat parameters in the order of [`NetworkLayout`], into `out` (whose allocation
    /// the fused trainer reuses: weights go out every update).
    fn write_online_parameters(&self, out: &mut Vec<f32>);
    /// [`Trainer::write_online_parameters`] into a new vector.
    fn online_parameters(&self) -> Vec<f32> {
        let mut parameters = Vec::new();
        self.write_online_parameters(&mut parameters);
        parameters
    }
    /// See [`Trainer::online_parameters`].
    fn target_parameters(&self) -> Vec<f32>;
    /// The optimiser's state in the trainer's own encoding.
    fn optimizer_state(&self) -> Result<Vec<u8>, String>;
    /// Burn records of the online and the target network (a model file's format).
    fn records(&self, layout: &NetworkLayout) -> Result<[Vec<u8>; 2], String> {
        let bytes = |parameters: Vec<f32>| {
            QNetwork::from_parameters(layout, &parameters, &Device::flex())
                .to_bytes()
                .map_err(|e| e.to_string())
        };
        Ok([bytes(self.online_parameters())?, bytes(self.target_parameters())?])
    }
}

/// burn's modules, autodiff and Adam.
pub(crate) struct BurnTrainer {
    device: Device,
    online: Option<QNetwork>,
    target: QNetwork,
    optimizer: ModuleOptimizer,
    /// The online Q of the last evaluation, with its autodiff graph.
    pending: Option<Tensor<2>>,
    online_q: Vec<f32>,
    /// The target network's Q of the rows asked for, those of s first.
    target_q: Vec<f32>,
}

impl BurnTrainer {
    /// Both networks at `parameters`, on `device` (an autodiff device).
    pub(crate) fn new(layout: &NetworkLayout, parameters: &[f32], device: Device, adam_epsilon: f32) -> Self {
        let online = QNetwork::from_parameters(layout, parameters, &device);
        let target = online.valid();
        Self::with_state(device, online, target, AdamConfig::new().with_epsilon(adam_epsilon).init())
    }

    /// A trainer resumed from burn records of both networks and of Adam.
    pub(crate) fn restore(
        layout: &NetworkLayout,
        online: Vec<u8>,
        target: Vec<u8>,
        optimizer: Vec<u8>,
        device: Device,
        adam_epsilon: f32,
    ) -> Result<Self, String> {
        let network = |bytes: Vec<u8>, device: &Device, which: &str| {
            QNetwork::from_bytes(layout, bytes, device)
                .map_err(|e| format!("the {which} network does not fit the config: {e}"))
        };
        let online = network(online, &device, "online")?;
        let target = network(target, &device.clone().inner(), "target")?;
        let record = OptimizerRecord::from_bytes(Bytes::from_bytes_vec(optimizer))
            .map_err(|e| format!("the optimiser state is unreadable: {e}"))?;
        let adam = AdamConfig::new().with_epsilon(adam_epsilon).init().load_record(record);
        Ok(Self::with_state(device, online, target, adam))
    }

    fn with_state(device: Device, online: QNetwork, target: QNetwork, optimizer: ModuleOptimizer) -> Self {
        Self {
            device,
            online: Some(online),
            target,
            optimizer,
            pending: None,
            online_q: Vec::new(),
            target_q: Vec::new(),
        }
    }

    fn online(&self) -> &QNetwork {
        self.online.as_ref().expect("the online network is only taken during a step")
    }
}

impl Trainer for BurnTrainer {
    fn evaluate(
        &mut self,
        batch: &SampledBatch,
        double: bool,
        target_rows: TargetRows<'_>,
    ) -> Evaluation<'_> {
        let (inputs, actions) = (self.online().layout().inputs, self.online().layout().actions);
        let inner = self.device.clone().inner();
        let matrix = |v: &[f32], device: &Device| {
            Tensor::<2>::from_data(TensorData::new(v.to_vec(), [v.len() / inputs, inputs]), device)
        };
        let observations = matrix(&batch.observations, &self.device);
        let rows = if double {
            Tensor::cat(vec![observations, matrix(&batch.next_observations, &inner).autodiff()], 0)
        } else {
            observations
        };
        let q = self.online().forward(rows);
        self.online_q = q.clone().inner().into_data().iter::<f32>().collect();
        let mut target_input = vec![0.0; target_rows.len() * inputs];
        target_rows.gather(&batch.observations, &batch.next_observations, inputs, &mut target_input);
        self.target_q = if target_input.is_empty() {
            Vec::new()
        } else {
            self.target.forward(matrix(&target_input, &inner)).into_data().iter::<f32>().collect()
        };
        self.pending = Some(q);
        let (current_target, next_target) = self.target_q.split_at(target_rows.current.len() * actions);
        Evaluation { online: &self.online_q, current_target, next_target }
    }

    fn descend(&mut self, actions: &[i64], slopes: &[f32], learning_rate: f64) {
        let q = self.pending.take().expect("descend follows evaluate");
        let n = slopes.len();
        let actions = Tensor::<2, Int>::from_data(TensorData::new(actions.to_vec(), [n, 1]), &self.device);
        let slopes =
            Tensor::<2>::from_data(TensorData::new(slopes.to_vec(), [n, 1]), &self.device.clone().inner());
        // Σ slopes_i · Q(s_i, a_i) has the loss's gradient: autodiff only runs the network.
        let surrogate = (q.slice(0..n).gather(1, actions) * slopes.autodiff()).sum();
        let online = self.online.take().expect("the online network is present between steps");
        let gradients = GradientsParams::from_grads(surrogate.backward(), &online);
        self.online = Some(self.optimizer.step(learning_rate, online, gradients));
    }

    /// burn's products promise nothing of the kind: its trainers evaluate every row.
    fn rows_independent(&self) -> bool {
        false
    }

    fn move_target(&mut self, tau: f32) {
        // The hard copy stays a module copy: no round trip through flat parameters.
        if tau == 1.0 {
            self.target = self.online().valid();
        } else {
            let mut parameters = self.target.parameters();
            polyak_step(&mut parameters, &self.online().parameters(), tau);
            let layout = self.target.layout().clone();
            self.target = QNetwork::from_parameters(&layout, &parameters, &self.device.clone().inner());
        }
    }

    fn write_online_parameters(&self, out: &mut Vec<f32>) {
        *out = self.online().parameters();
    }

    fn target_parameters(&self) -> Vec<f32> {
        self.target.parameters()
    }

    fn optimizer_state(&self) -> Result<Vec<u8>, String> {
        Ok(self.optimizer.to_record().into_bytes().map_err(|e| e.to_string())?.to_vec())
    }

    /// The modules' own records, whose parameter ids Adam's record refers to.
    fn records(&self, _layout: &NetworkLayout) -> Result<[Vec<u8>; 2], String> {
        let bytes = |network: &QNetwork| network.to_bytes().map_err(|e| e.to_string());
        Ok([bytes(self.online())?, bytes(&self.target)?])
    }
}
