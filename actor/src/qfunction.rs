//! The actor's inference path: the learner's Q-network evaluated in plain Rust from a
//! weight snapshot, with no tensor library and no allocation per call.

use protocol::{NetworkLayout, WeightSnapshot};

use crate::policy::Policy;

/// A Q-network read from a [`WeightSnapshot`], evaluated one observation at a time.
#[derive(Clone, Debug)]
pub struct QFunction {
    layout: NetworkLayout,
    layers: Vec<(usize, usize, usize)>,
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
        let layers = layout
            .linear_layers()
            .into_iter()
            .map(|(i, o)| {
                let layer = (i, o, offset);
                offset += i * o + o;
                layer
            })
            .collect();
        let widest = layout.hidden.iter().copied().chain([layout.inputs, layout.actions]).max().unwrap_or(1);
        Ok(Self {
            layers,
            parameters: snapshot.parameters.clone(),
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
        let apply =
            |(inputs, outputs, offset): (usize, usize, usize), input: &[f32], out: &mut [f32], relu: bool| {
                let (weights, bias) =
                    self.parameters[offset..offset + inputs * outputs + outputs].split_at(inputs * outputs);
                let out = &mut out[..outputs];
                out.copy_from_slice(bias);
                for (i, &xi) in input[..inputs].iter().enumerate() {
                    for (o, w) in out.iter_mut().zip(&weights[i * outputs..(i + 1) * outputs]) {
                        *o += xi * w;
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
        let mut run_stream = |layers: &[(usize, usize, usize)], out: &mut [f32]| {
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

impl Policy for QFunction {
    fn act(&mut self, observation: &[f32]) -> usize {
        self.greedy(observation)
    }
}
