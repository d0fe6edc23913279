//! The actor's inference path: the learner's Q-network evaluated in plain Rust from a
//! weight snapshot, with no tensor library and no allocation per call (its buffers grow
//! only when more observations than ever before come at once).

use kernels::{Matrix, dot, multiply};
use protocol::{NetworkLayout, WeightSnapshot};

use crate::policy::Policy;

/// Layers narrower than this are stored output-major and computed as dot products:
/// accumulating into a handful of outputs does not vectorise, a long dot product does.
const NARROW: usize = 16;

/// Where one linear layer's weights are in `QFunction::parameters`, and how they lie.
#[derive(Clone, Copy, Debug)]
struct Layer {
    inputs: usize,
    outputs: usize,
    offset: usize,
    /// Weights stored `outputs × inputs` (the snapshot's are `inputs × outputs`).
    output_major: bool,
}

/// Observations at least this many are computed with gemm's matrix products, fewer row by
/// row: gemm packs its operands first, which a single observation does not repay.
const GEMM_ROWS: usize = 4;

/// A Q-network read from a [`WeightSnapshot`], evaluated for one observation or for many
/// at once (an actor's env copies), one layer at a time over all of them.
#[derive(Clone, Debug)]
pub struct QFunction {
    layout: NetworkLayout,
    layers: Vec<Layer>,
    parameters: Vec<f32>,
    /// Observations the buffers hold room for; they grow only when more come at once.
    capacity: usize,
    /// Scaled inputs, two hidden activations, a duelling stream's activations, and Q-values,
    /// each `capacity × widest layer`.
    scratch: [Vec<f32>; 4],
    /// The value stream's output, one per observation.
    value: Vec<f32>,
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
        let mut offset = 0;
        let mut parameters = snapshot.parameters.clone();
        let layers = layout
            .linear_layers()
            .into_iter()
            .map(|(inputs, outputs)| {
                let layer = Layer { inputs, outputs, offset, output_major: outputs < NARROW };
                if layer.output_major {
                    let weights = &snapshot.parameters[offset..offset + inputs * outputs];
                    for (o, row) in
                        parameters[offset..offset + inputs * outputs].chunks_exact_mut(inputs).enumerate()
                    {
                        for (i, w) in row.iter_mut().enumerate() {
                            *w = weights[i * outputs + o];
                        }
                    }
                }
                offset += inputs * outputs + outputs;
                layer
            })
            .collect();
        let mut q =
            Self { layers, parameters, capacity: 0, scratch: Default::default(), value: Vec::new(), layout };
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
        let layout = &self.layout;
        let widest = layout.hidden.iter().copied().chain([layout.inputs, layout.actions]).max().unwrap_or(1);
        self.scratch.iter_mut().for_each(|buffer| buffer.resize(rows * widest, 0.0));
        self.value.resize(rows, 0.0);
        self.capacity = rows;
    }

    /// The Q-values of the observations laid end to end in `observations`, row by row
    /// (`actions` per observation): one layer at a time over all of them, with gemm's
    /// matrix products from [`GEMM_ROWS`] observations on.
    ///
    /// # Panics
    /// If `observations` is not a whole number of observations.
    pub fn q_values_batch(&mut self, observations: &[f32]) -> &[f32] {
        let inputs = self.layout.inputs;
        assert_eq!(observations.len() % inputs, 0, "observations of {inputs} values each");
        let rows = observations.len() / inputs;
        self.reserve(rows);
        let [x, h, stream, q] = &mut self.scratch;
        for (scaled, observation) in x.chunks_exact_mut(inputs).zip(observations.chunks_exact(inputs)) {
            for (k, (x, value)) in scaled.iter_mut().zip(observation).enumerate() {
                *x = (value - self.layout.input_offset[k]) * self.layout.input_scale[k];
            }
        }
        let apply = |layer: Layer, input: &[f32], out: &mut [f32], relu: bool| {
            let Layer { inputs, outputs, offset, output_major } = layer;
            let (weights, bias) =
                self.parameters[offset..offset + inputs * outputs + outputs].split_at(inputs * outputs);
            let (input, out) = (&input[..rows * inputs], &mut out[..rows * outputs]);
            out.chunks_exact_mut(outputs).for_each(|row| row.copy_from_slice(bias));
            if rows >= GEMM_ROWS {
                let weights = if output_major {
                    Matrix::rows(weights, outputs, inputs).t()
                } else {
                    Matrix::rows(weights, inputs, outputs)
                };
                multiply(out, Matrix::rows(input, rows, inputs), weights, true);
            } else {
                for (input, out) in input.chunks_exact(inputs).zip(out.chunks_exact_mut(outputs)) {
                    if output_major {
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
            if relu {
                out.iter_mut().for_each(|o| *o = o.max(0.0));
            }
        };
        let depth = self.layout.hidden.len();
        if !self.layout.dueling {
            // Ping-pong between the two buffers; the last layer writes `q`.
            let (mut from, mut to) = (&mut *x, &mut *h);
            for &layer in &self.layers[..depth] {
                apply(layer, from, to, true);
                std::mem::swap(&mut from, &mut to);
            }
            apply(self.layers[depth], from, q, false);
            return &self.scratch[3][..rows * self.layout.actions];
        }
        apply(self.layers[0], x, h, true);
        let shared = rows * self.layout.hidden[0];
        let mut run_stream = |layers: &[Layer], out: &mut [f32]| {
            let (mut from, mut to) = (&mut *x, &mut *stream);
            from[..shared].copy_from_slice(&h[..shared]);
            let (last, hidden) = layers.split_last().expect("a stream has an output layer");
            for &layer in hidden {
                apply(layer, from, to, true);
                std::mem::swap(&mut from, &mut to);
            }
            apply(*last, from, out, false);
        };
        run_stream(&self.layers[1..1 + depth], &mut self.value);
        run_stream(&self.layers[1 + depth..], q);
        let actions = self.layout.actions;
        for (q, value) in q[..rows * actions].chunks_exact_mut(actions).zip(&self.value) {
            let mean = q.iter().sum::<f32>() / actions as f32;
            q.iter_mut().for_each(|a| *a = value + *a - mean);
        }
        &self.scratch[3][..rows * actions]
    }
}

impl Policy for QFunction {
    fn act(&mut self, observation: &[f32]) -> usize {
        self.greedy(observation)
    }
}
