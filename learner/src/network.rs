//! The Q-networks in burn: the dissertation's MLPs (docs/choices.md) and their duelling variant, with the
//! fixed input scaling inside the network.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::store::{ModuleRecord, RecordError};
use burn::tensor::Bytes;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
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
/// `(x - offset) * scale`.
#[derive(Module, Debug)]
pub struct QNetwork {
    layers: Vec<Linear>,
    /// Fixed, not trained and not saved: rebuilt from the layout.
    input_offset: Tensor<2>,
    /// See `input_offset`.
    input_scale: Tensor<2>,
    #[module(skip)]
    layout: NetworkLayout,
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
            layout: layout.clone(),
        }
    }

    /// The layout the network was built with.
    pub fn layout(&self) -> &NetworkLayout {
        &self.layout
    }

    /// Q-values `[batch, actions]` of observations `[batch, inputs]`.
    pub fn forward(&self, observations: Tensor<2>) -> Tensor<2> {
        let x = (observations - self.input_offset.clone()) * self.input_scale.clone();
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
