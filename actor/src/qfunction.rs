//! The actor's inference path: the learner's Q-network evaluated in plain Rust from a
//! weight snapshot, with no tensor library and no allocation per call (its buffers grow
//! only when more observations than ever before come at once).

use kernels::{Graph, Layer, Matrix, dot, multiply, transpose};
use protocol::{NetworkLayout, WeightSnapshot};

use crate::policy::Policy;

/// Observations at least this many are computed with gemm's matrix products, fewer row by
/// row: gemm packs its operands first, which a single observation does not repay.
const GEMM_ROWS: usize = 4;

/// A Q-network read from a [`WeightSnapshot`], evaluated for one observation or for many
/// at once (an actor's env copies), one layer of its [`Graph`] at a time over all of them.
#[derive(Clone, Debug)]
pub struct QFunction {
    layout: NetworkLayout,
    graph: Graph,
    /// The snapshot's parameters, with the weights of narrow layers output-major.
    parameters: Vec<f32>,
    /// Observations the buffers hold room for; they grow only when more come at once.
    capacity: usize,
    /// Scaled observations, `capacity × inputs`.
    scaled: Vec<f32>,
    /// Each layer's outputs, `capacity × outputs`.
    outputs: Vec<Vec<f32>>,
    /// A duelling network's Q-values, `capacity × actions`.
    q: Vec<f32>,
}

/// Writes `layer`'s output for the `rows` rows of `input` into `out`: gemm from
/// [`GEMM_ROWS`] rows on, otherwise dot products (narrow layers, output-major weights) or
/// scaled weight rows added per input.
fn apply(layer: &Layer, parameters: &[f32], input: &[f32], rows: usize, out: &mut [f32]) {
    let Layer { inputs, outputs, .. } = *layer;
    let (weights, bias) = (layer.weights(parameters), layer.bias(parameters));
    let out = &mut out[..rows * outputs];
    out.chunks_exact_mut(outputs).for_each(|row| row.copy_from_slice(bias));
    if rows >= GEMM_ROWS {
        let weights = if layer.narrow() {
            Matrix::rows(weights, outputs, inputs).t()
        } else {
            Matrix::rows(weights, inputs, outputs)
        };
        multiply(out, Matrix::rows(input, rows, inputs), weights, true);
    } else {
        for (input, out) in input.chunks_exact(inputs).zip(out.chunks_exact_mut(outputs)) {
            if layer.narrow() {
                for (o, row) in out.iter_mut().zip(weights.chunks_exact(inputs)) {
                    *o += dot(input, row);
                }
            } else {
                for (&xi, row) in input.iter().zip(weights.chunks_exact(outputs)) {
                    for (o, w) in out.iter_mut().zip(row) {
                        *o += xi * w;
                    }
                }
            }
        }
    }
    if layer.relu {
        out.iter_mut().for_each(|o| *o = o.max(0.0));
    }
}

impl QFunction {
    /// Reads the snapshot's weights.
    ///
    /// # Errors
    /// If the parameter count does not match the layout.
    pub fn new(snapshot: &WeightSnapshot) -> Result<Self, String> {
        let layout = snapshot.layout.clone();
        let expected = layout.parameter_count();
        if snapshot.parameters.len() != expected {
            return Err(format!(
                "weight snapshot {} has {} parameters, its layout needs {expected}",
                snapshot.version,
                snapshot.parameters.len()
            ));
        }
        let graph = Graph::new(&layout);
        let mut parameters = snapshot.parameters.clone();
        for layer in graph.layers.iter().filter(|layer| layer.narrow()) {
            let (start, len) = (layer.offset, layer.inputs * layer.outputs);
            transpose(
                &snapshot.parameters[start..start + len],
                layer.inputs,
                layer.outputs,
                &mut parameters[start..start + len],
            );
        }
        let outputs = vec![Vec::new(); graph.layers.len()];
        let mut q =
            Self { layout, graph, parameters, capacity: 0, scaled: Vec::new(), outputs, q: Vec::new() };
        q.reserve(1);
        Ok(q)
    }

    /// Number of actions.
    pub fn actions(&self) -> usize {
        self.layout.actions
    }

    /// Writes the Q-values of `observation` into `q[..actions]`.
    pub fn q_values(&mut self, observation: &[f32], q: &mut [f32]) {
        let actions = self.layout.actions;
        q[..actions].copy_from_slice(self.q_values_batch(&observation[..self.layout.inputs]));
    }

    /// The action with the highest Q-value (the first of equals).
    pub fn greedy(&mut self, observation: &[f32]) -> usize {
        let mut action = [0];
        self.greedy_rows(observation, &mut action);
        action[0]
    }

    /// The greedy action of each of `actions.len()` observations laid end to end in
    /// `observations`, computed together: one matrix product per layer for all of them.
    ///
    /// # Panics
    /// If `observations` does not hold `actions.len()` observations.
    pub fn greedy_rows(&mut self, observations: &[f32], actions: &mut [usize]) {
        let rows = actions.len();
        assert_eq!(observations.len(), rows * self.layout.inputs, "observations for {rows} greedy actions");
        let width = self.layout.actions;
        for (action, q) in actions.iter_mut().zip(self.q_values_batch(observations).chunks_exact(width)) {
            *action = kernels::argmax(q);
        }
    }

    /// Room for `rows` observations in every buffer.
    fn reserve(&mut self, rows: usize) {
        if rows <= self.capacity {
            return;
        }
        self.scaled.resize(rows * self.graph.inputs, 0.0);
        for (buffer, layer) in self.outputs.iter_mut().zip(&self.graph.layers) {
            buffer.resize(rows * layer.outputs, 0.0);
        }
        self.q.resize(rows * self.graph.actions, 0.0);
        self.capacity = rows;
    }

    /// The Q-values of the observations laid end to end in `observations`, row by row
    /// (`actions` per observation): one layer at a time over all of them, with gemm's
    /// matrix products from [`GEMM_ROWS`] observations on.
    ///
    /// # Panics
    /// If `observations` is not a whole number of observations.
    pub fn q_values_batch(&mut self, observations: &[f32]) -> &[f32] {
        let width = self.graph.observations;
        assert_eq!(observations.len() % width, 0, "observations of {width} values each");
        let rows = observations.len() / width;
        self.reserve(rows);
        let graph = &self.graph;
        graph.scale(observations, &mut self.scaled);
        for (l, layer) in graph.layers.iter().enumerate() {
            let (done, rest) = self.outputs.split_at_mut(l);
            let input = graph.input_of(layer, &self.scaled, done, rows);
            apply(layer, &self.parameters, input, rows, &mut rest[0]);
        }
        let actions = graph.actions;
        match graph.dueling {
            None => &self.outputs[graph.layers.len() - 1][..rows * actions],
            Some((value, advantage)) => {
                graph.combine_streams(&self.outputs[value], &self.outputs[advantage], rows, &mut self.q);
                &self.q[..rows * actions]
            }
        }
    }
}

impl Policy for QFunction {
    fn act(&mut self, observation: &[f32]) -> usize {
        self.greedy(observation)
    }
}
