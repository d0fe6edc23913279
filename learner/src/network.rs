//! The Q-networks in burn: the dissertation's MLPs (docs/choices.md) and their duelling variant, with the
//! fixed input scaling inside the network.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::store::{ModuleRecord, RecordError};
use burn::tensor::Bytes;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Int, Tensor, TensorData};
use envs::EnvRng;
use protocol::NetworkLayout;
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// The network shape: how the last hidden layer turns into Q-values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Network {
    /// One linear layer to the Q-values.
    Plain,
    /// Value and advantage streams after the first hidden layer, each with its own copy
    /// of the further hidden layers, combined as `Q = V + A − mean(A)` (Wang et al., 2016,
    /// their equation 9). As in the paper but for the convolutional trunk.
    Dueling,
}

impl Network {
    /// Every shape, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::Plain, Self::Dueling];

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Plain => "plain",
            Self::Dueling => "dueling",
        }
    }
}

/// PyTorch's default initialisation (weights and biases uniform in ±1/√fan_in), flat in
/// the order of [`NetworkLayout`], drawn from `rng` so a seed fixes it whatever else runs.
pub fn initial_parameters(layout: &NetworkLayout, rng: &mut EnvRng) -> Vec<f32> {
    let mut parameters = Vec::with_capacity(layout.parameter_count());
    for (inputs, outputs) in layout.linear_layers() {
        let bound = 1.0 / (inputs as f32).sqrt();
        parameters.extend((0..inputs * outputs + outputs).map(|_| rng.random_range(-bound..bound)));
    }
    parameters
}

/// A Q-network: `layers` in the parameter order of [`NetworkLayout`], applied to
/// `(x - offset) * scale` (and a one-hot value's indicators, where the layout has one).
#[derive(Module, Debug)]
pub struct QNetwork {
    layers: Vec<Linear>,
    /// Fixed, not trained and not saved: rebuilt from the layout.
    input_offset: Tensor<2>,
    /// See `input_offset`.
    input_scale: Tensor<2>,
    #[module(skip)]
    one_hot: Option<Encoding>,
    #[module(skip)]
    layout: NetworkLayout,
}

/// The layout's [`protocol::InputColumn`]s as rows, for a layout with a one-hot value.
#[derive(Clone, Debug)]
struct Encoding {
    sources: Vec<i64>,
    low: Vec<f32>,
    high: Vec<f32>,
    offset: Vec<f32>,
    scale: Vec<f32>,
    indicator: Vec<f32>,
}

impl Encoding {
    fn new(layout: &NetworkLayout) -> Self {
        let columns = layout.encoding();
        let field = |f: fn(&protocol::InputColumn) -> f32| columns.iter().map(f).collect();
        Self {
            sources: columns.iter().map(|c| c.source as i64).collect(),
            low: field(|c| c.low),
            high: field(|c| c.high),
            offset: field(|c| c.offset),
            scale: field(|c| c.scale),
            indicator: field(|c| if c.indicator { 1.0 } else { 0.0 }),
        }
    }

    /// `InputColumn::read` of every column, as tensor operations: `v` for a scaled
    /// column (times 1, plus the indicator's 0) and `max(0, 1 - |v|)` for an indicator.
    fn read(&self, observations: Tensor<2>) -> Tensor<2> {
        let (device, rows, width) = (observations.device(), observations.dims()[0], self.sources.len());
        let row = |values: &[f32]| {
            Tensor::<2>::from_data(TensorData::new(values.to_vec(), [1, width]), &device)
                .expand([rows, width])
        };
        let sources = Tensor::<1, Int>::from_data(TensorData::new(self.sources.clone(), [width]), &device);
        let x = observations.select(1, sources).max_pair(row(&self.low)).min_pair(row(&self.high));
        let v = (x - row(&self.offset)) * row(&self.scale);
        let indicator = row(&self.indicator);
        let hot = (v.clone().abs().neg() + 1.0).clamp_min(0.0);
        v * (indicator.clone().neg() + 1.0) + hot * indicator
    }
}

impl QNetwork {
    /// A network with [`initial_parameters`].
    pub fn init(layout: &NetworkLayout, rng: &mut EnvRng, device: &Device) -> Self {
        Self::from_parameters(layout, &initial_parameters(layout, rng), device)
    }

    /// The network whose flat parameters (in the order of [`NetworkLayout`]) are `parameters`.
    ///
    /// # Panics
    /// If `parameters` does not have the layout's length.
    pub fn from_parameters(layout: &NetworkLayout, parameters: &[f32], device: &Device) -> Self {
        assert_eq!(parameters.len(), layout.parameter_count(), "parameter count of {layout:?}");
        let mut rest = parameters;
        let mut take = |n: usize| {
            let (head, tail) = rest.split_at(n);
            rest = tail;
            head.to_vec()
        };
        let layers = layout
            .linear_layers()
            .into_iter()
            .map(|(inputs, outputs)| {
                let weight = Tensor::<2>::from_data(
                    TensorData::new(take(inputs * outputs), [inputs, outputs]),
                    device,
                );
                let bias = Tensor::<1>::from_data(TensorData::new(take(outputs), [outputs]), device);
                Linear { weight: Param::from_tensor(weight), bias: Some(Param::from_tensor(bias)) }
            })
            .collect();
        let row = |values: &[f32]| {
            Tensor::<2>::from_data(TensorData::new(values.to_vec(), [1, layout.inputs]), device)
        };
        Self {
            layers,
            input_offset: row(&layout.input_offset),
            input_scale: row(&layout.input_scale),
            one_hot: layout.one_hot.map(|_| Encoding::new(layout)),
            layout: layout.clone(),
        }
    }

    /// The layout the network was built with.
    pub fn layout(&self) -> &NetworkLayout {
        &self.layout
    }

    /// Q-values `[batch, actions]` of observations `[batch, inputs]`.
    pub fn forward(&self, observations: Tensor<2>) -> Tensor<2> {
        let x = match &self.one_hot {
            None => (observations - self.input_offset.clone()) * self.input_scale.clone(),
            Some(encoding) => encoding.read(observations),
        };
        // Every layer but a stream's last is followed by a ReLU.
        let stream = |x: Tensor<2>, layers: &[Linear]| {
            let (last, hidden) = layers.split_last().expect("a stream has an output layer");
            last.forward(hidden.iter().fold(x, |x, layer| relu(layer.forward(x))))
        };
        if !self.layout.dueling {
            return stream(x, &self.layers);
        }
        let shared = relu(self.layers[0].forward(x));
        let stream_len = self.layout.hidden.len();
        let value = stream(shared.clone(), &self.layers[1..1 + stream_len]); // [batch, 1]
        let advantage = stream(shared, &self.layers[1 + stream_len..]); // [batch, actions]
        value + advantage.clone() - advantage.mean_dim(1)
    }

    /// Q-values of observations given row-major, returned row-major: the batch forward
    /// pass without tensors in the caller's hands.
    pub fn q_values(&self, observations: &[f32]) -> Vec<f32> {
        let inputs = self.layout.inputs;
        let device = self.input_offset.device();
        let x = Tensor::<2>::from_data(
            TensorData::new(observations.to_vec(), [observations.len() / inputs, inputs]),
            &device,
        );
        self.forward(x).into_data().iter::<f32>().collect()
    }

    /// The network as a burn record (burnpack bytes), for checkpoints and the final model.
    ///
    /// # Errors
    /// If burn cannot serialise it.
    pub fn to_bytes(&self) -> Result<Vec<u8>, RecordError> {
        Ok(self.clone().into_record().into_bytes()?.to_vec())
    }

    /// A network of `layout` loaded from the bytes of [`QNetwork::to_bytes`].
    ///
    /// # Errors
    /// If the bytes are not a burn record of a network of that layout.
    pub fn from_bytes(layout: &NetworkLayout, bytes: Vec<u8>, device: &Device) -> Result<Self, RecordError> {
        let blank = Self::from_parameters(layout, &vec![0.0; layout.parameter_count()], device);
        let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes))?;
        blank.try_load_record(record)
    }

    /// All parameters as one flat vector, in the order of [`NetworkLayout`].
    pub fn parameters(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.layout.parameter_count());
        for layer in &self.layers {
            out.extend(layer.weight.val().into_data().iter::<f32>());
            let bias = layer.bias.as_ref().expect("layers are built with a bias");
            out.extend(bias.val().into_data().iter::<f32>());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use envs::rng_from_seed;

    fn duelling_layout() -> NetworkLayout {
        NetworkLayout {
            inputs: 1,
            hidden: vec![1],
            actions: 2,
            dueling: true,
            input_offset: vec![1.0],
            input_scale: vec![0.5],
            one_hot: None,
        }
    }

    /// Q = V + A - mean(A) on a network small enough to compute by hand.
    #[test]
    fn duelling_combines_value_and_advantage() {
        // Shared h = relu(x'), V = 2h + 1, A = (h, 3 - h), where x' = (x - 1) * 0.5.
        let parameters = [1.0, 0.0, 2.0, 1.0, 1.0, -1.0, 0.0, 3.0];
        let device = Device::flex();
        let network = QNetwork::from_parameters(&duelling_layout(), &parameters, &device);
        let x = Tensor::<2>::from_data(TensorData::new(vec![5.0f32, -3.0], [2, 1]), &device);
        let q: Vec<f32> = network.forward(x).into_data().iter::<f32>().collect();
        // x = 5: h = 2, V = 5, A = (2, 1), mean 1.5. x = -3: h = 0, V = 1, A = (0, 3).
        assert_eq!(q, [5.0 + 2.0 - 1.5, 5.0 + 1.0 - 1.5, 1.0 + 0.0 - 1.5, 1.0 + 3.0 - 1.5]);
        assert_eq!(network.parameters(), parameters);
    }

    #[test]
    fn initialisation_is_seeded_and_bounded() {
        let layout = NetworkLayout { hidden: vec![16, 4], dueling: false, ..duelling_layout() };
        let device = Device::flex();
        let a = QNetwork::init(&layout, &mut rng_from_seed(1), &device).parameters();
        assert_eq!(a, QNetwork::init(&layout, &mut rng_from_seed(1), &device).parameters());
        assert_ne!(a, QNetwork::init(&layout, &mut rng_from_seed(2), &device).parameters());
        // The 16 -> 4 layer's values lie within 1/sqrt(16).
        let second = &a[32..32 + 16 * 4 + 4];
        assert!(second.iter().all(|w| w.abs() <= 0.25) && second.iter().any(|w| w.abs() > 0.1));
    }

    /// A one-hot network gives the Q-values of a plain one with the same parameters fed
    /// the inputs `InputColumn::read` writes by hand.
    #[test]
    fn a_one_hot_network_reads_its_indicators_as_the_layout_says() {
        let one_hot = NetworkLayout {
            inputs: 2,
            hidden: vec![5],
            actions: 3,
            dueling: false,
            input_offset: vec![1.0, 0.0],
            input_scale: vec![0.5, 1.0],
            one_hot: Some(protocol::OneHot { input: 1, count: 4, keep_value: false }),
        };
        let columns = one_hot.encoding();
        let plain = NetworkLayout {
            inputs: columns.len(),
            input_offset: vec![0.0; columns.len()],
            input_scale: vec![1.0; columns.len()],
            one_hot: None,
            ..one_hot.clone()
        };
        let device = Device::flex();
        let network = QNetwork::init(&one_hot, &mut rng_from_seed(4), &device);
        let by_hand = QNetwork::from_parameters(&plain, &network.parameters(), &device);
        let observations = [3.0f32, 1.0, -2.0, 4.0, 0.5, 9.0, 7.0, 0.0, 1.0, 3.0];
        let encoded: Vec<f32> = observations
            .chunks_exact(2)
            .flat_map(|row| columns.iter().map(|c| c.read(row[c.source])).collect::<Vec<_>>())
            .collect();
        assert_eq!(&encoded[..5], [1.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(network.q_values(&observations), by_hand.q_values(&encoded));
    }

    #[test]
    fn records_round_trip_to_identical_q_values() {
        let layout = NetworkLayout { hidden: vec![32, 32], dueling: true, ..duelling_layout() };
        let device = Device::flex();
        let network = QNetwork::init(&layout, &mut rng_from_seed(3), &device);
        let loaded = QNetwork::from_bytes(&layout, network.to_bytes().unwrap(), &device).unwrap();
        let x = || Tensor::<2>::from_data(TensorData::new(vec![0.3f32, -2.0, 7.0], [3, 1]), &device);
        assert_eq!(network.forward(x()).into_data(), loaded.forward(x()).into_data());
        let other = NetworkLayout { hidden: vec![8], ..layout.clone() };
        assert!(QNetwork::from_bytes(&other, network.to_bytes().unwrap(), &device).is_err());
        assert!(QNetwork::from_bytes(&layout, vec![1, 2, 3], &device).is_err());
    }
}
