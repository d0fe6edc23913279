//! The actor's inference path: the learner's Q-network evaluated in plain Rust from a
//! weight snapshot, with no tensor library and no allocation per call.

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

/// A Q-network read from a [`WeightSnapshot`], evaluated one observation at a time.
#[derive(Clone, Debug)]
pub struct QFunction {
    layout: NetworkLayout,
    layers: Vec<Layer>,
    parameters: Vec<f32>,
    scratch: [Vec<f32>; 3],
    q: Vec<f32>,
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
        let widest = layout.hidden.iter().copied().chain([layout.inputs, layout.actions]).max().unwrap_or(1);
        Ok(Self {
            layers,
            parameters,
            scratch: std::array::from_fn(|_| vec![0.0; widest]),
            q: vec![0.0; layout.actions],
            layout,
        })
    }

    /// Number of actions.
    pub fn actions(&self) -> usize {
        self.layout.actions
    }

    /// Writes the Q-values of `observation` into `q[..actions]`.
    pub fn q_values(&mut self, observation: &[f32], q: &mut [f32]) {
        let [x, h, stream] = &mut self.scratch;
        for (k, value) in observation.iter().enumerate() {
            x[k] = (value - self.layout.input_offset[k]) * self.layout.input_scale[k];
        }
        let apply = |layer: Layer, input: &[f32], out: &mut [f32], relu: bool| {
            let Layer { inputs, outputs, offset, output_major } = layer;
            let (weights, bias) =
                self.parameters[offset..offset + inputs * outputs + outputs].split_at(inputs * outputs);
            let (input, out) = (&input[..inputs], &mut out[..outputs]);
            if output_major {
                for ((o, row), b) in out.iter_mut().zip(weights.chunks_exact(inputs)).zip(bias) {
                    *o = b + dot(input, row);
                }
            } else {
                out.copy_from_slice(bias);
                for (&xi, row) in input.iter().zip(weights.chunks_exact(outputs)) {
                    for (o, w) in out.iter_mut().zip(row) {
                        *o += xi * w;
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
            return;
        }
        apply(self.layers[0], x, h, true);
        let mut run_stream = |layers: &[Layer], out: &mut [f32]| {
            let (mut from, mut to) = (&mut *x, &mut *stream);
            from[..self.layout.hidden[0]].copy_from_slice(&h[..self.layout.hidden[0]]);
            let (last, hidden) = layers.split_last().expect("a stream has an output layer");
            for &layer in hidden {
                apply(layer, from, to, true);
                std::mem::swap(&mut from, &mut to);
            }
            apply(*last, from, out, false);
        };
        let mut value = [0.0f32];
        run_stream(&self.layers[1..1 + depth], &mut value);
        run_stream(&self.layers[1 + depth..], q);
        let q = &mut q[..self.layout.actions];
        let mean = q.iter().sum::<f32>() / q.len() as f32;
        q.iter_mut().for_each(|a| *a = value[0] + *a - mean);
    }

    /// The action with the highest Q-value (the first of equals).
    pub fn greedy(&mut self, observation: &[f32]) -> usize {
        let mut q = std::mem::take(&mut self.q);
        self.q_values(observation, &mut q);
        let mut best = 0;
        for (a, &v) in q.iter().enumerate() {
            if v > q[best] {
                best = a;
            }
        }
        self.q = q;
        best
    }
}

/// `a · b` with eight partial sums, which the compiler turns into vector instructions.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    const LANES: usize = 8;
    let mut partial = [0.0f32; LANES];
    let (a_chunks, b_chunks) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f32 = a_chunks.remainder().iter().zip(b_chunks.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in a_chunks.zip(b_chunks) {
        for k in 0..LANES {
            partial[k] += x[k] * y[k];
        }
    }
    partial.iter().sum::<f32>() + tail
}

impl Policy for QFunction {
    fn act(&mut self, observation: &[f32]) -> usize {
        self.greedy(observation)
    }
}
