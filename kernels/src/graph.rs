//! The inference graph of a [`NetworkLayout`]: its linear layers in parameter order,
//! which earlier layer each reads, where a ReLU follows, how a duelling network's
//! streams combine, and the fixed input scaling. The learner's fused trainer and the
//! actors' Q-function walk the same graph; each picks its own way to compute a layer's
//! product for its row counts (a minibatch, or a few env copies).

use protocol::{InputColumn, NetworkLayout};

/// Layers with at most this many outputs keep their weights output-major as well, for
/// dot products: accumulating into a handful of outputs does not vectorise, a long dot
/// product does.
pub const NARROW: usize = 16;

/// One linear layer of a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layer {
    /// Values it reads per row.
    pub inputs: usize,
    /// Values it writes per row.
    pub outputs: usize,
    /// Offset of its `inputs × outputs` weights (row-major: the weights from input 0
    /// first) in the flat parameters; its bias follows them.
    pub offset: usize,
    /// The layer whose output it reads; `None` for the scaled observation.
    pub source: Option<usize>,
    /// Whether a ReLU follows: every layer but a stream's last.
    pub relu: bool,
}

impl Layer {
    /// Its weights in `parameters`.
    pub fn weights<'a>(&self, parameters: &'a [f32]) -> &'a [f32] {
        &parameters[self.offset..self.offset + self.inputs * self.outputs]
    }

    /// Its bias in `parameters`.
    pub fn bias<'a>(&self, parameters: &'a [f32]) -> &'a [f32] {
        let start = self.offset + self.inputs * self.outputs;
        &parameters[start..start + self.outputs]
    }

    /// Whether its weights are also kept output-major ([`NARROW`]).
    pub fn narrow(&self) -> bool {
        self.outputs <= NARROW
    }
}

/// The network of a [`NetworkLayout`] as layers in parameter order, each reading an
/// earlier one, so a forward walk meets every layer after its source and a reverse walk
/// meets every layer after all its readers.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    /// The layers, in parameter order.
    pub layers: Vec<Layer>,
    /// Observation values.
    pub observations: usize,
    /// The first layer's inputs, as [`Graph::scale`] writes them: the observation values
    /// scaled, a one-hot value's indicators in its place.
    pub inputs: usize,
    /// Q-values out.
    pub actions: usize,
    /// The layers giving V and A of a duelling network; a plain network's Q is its last layer.
    pub dueling: Option<(usize, usize)>,
    input_offset: Vec<f32>,
    input_scale: Vec<f32>,
    /// Each first-layer input's formula, for a layout with a one-hot value; without one,
    /// every input is `(x - offset) * scale` and the loop of [`Graph::scale`] stays that.
    one_hot: Option<Vec<InputColumn>>,
}

impl Graph {
    /// The graph of `layout`.
    pub fn new(layout: &NetworkLayout) -> Self {
        let depth = layout.hidden.len();
        let shapes = layout.linear_layers();
        let last = shapes.len() - 1;
        let mut offset = 0;
        let layers = shapes
            .iter()
            .enumerate()
            .map(|(l, &(inputs, outputs))| {
                let source = match l {
                    0 => None,
                    // The advantage stream reads the shared layer, as the value stream does.
                    l if layout.dueling && l == 1 + depth => Some(0),
                    l => Some(l - 1),
                };
                let relu = l != last && !(layout.dueling && l == depth);
                let layer = Layer { inputs, outputs, offset, source, relu };
                offset += inputs * outputs + outputs;
                layer
            })
            .collect();
        Self {
            layers,
            observations: layout.inputs,
            inputs: layout.encoded_inputs(),
            actions: layout.actions,
            dueling: layout.dueling.then_some((depth, last)),
            input_offset: layout.input_offset.clone(),
            input_scale: layout.input_scale.clone(),
            one_hot: layout.one_hot.map(|_| layout.encoding()),
        }
    }

    /// Writes the first layer's inputs of each observation row (`(x - offset) * scale`,
    /// or a one-hot value's indicators: [`InputColumn`]) into `out`, row by row.
    #[inline]
    pub fn scale(&self, observations: &[f32], out: &mut [f32]) {
        let rows = observations.chunks_exact(self.observations).zip(out.chunks_exact_mut(self.inputs));
        match &self.one_hot {
            None => {
                for (row, scaled) in rows {
                    for (k, (x, s)) in row.iter().zip(scaled.iter_mut()).enumerate() {
                        *s = (x - self.input_offset[k]) * self.input_scale[k];
                    }
                }
            }
            Some(columns) => {
                for (row, scaled) in rows {
                    for (column, s) in columns.iter().zip(scaled.iter_mut()) {
                        *s = column.read(row[column.source]);
                    }
                }
            }
        }
    }

    /// The input rows of `layer` for the first `rows` rows: the scaled observations or
    /// its source's outputs.
    #[inline]
    pub fn input_of<'a>(
        &self,
        layer: &Layer,
        scaled: &'a [f32],
        outputs: &'a [Vec<f32>],
        rows: usize,
    ) -> &'a [f32] {
        match layer.source {
            None => &scaled[..rows * layer.inputs],
            Some(s) => &outputs[s][..rows * layer.inputs],
        }
    }

    /// `Q = V + A − mean(A)` for each of `rows` rows of a duelling network's stream
    /// outputs (`value` one per row, `advantage` `actions` per row), into `q`.
    #[inline]
    pub fn combine_streams(&self, value: &[f32], advantage: &[f32], rows: usize, q: &mut [f32]) {
        let a = self.actions;
        let streams = value[..rows].iter().zip(advantage[..rows * a].chunks_exact(a));
        for (q, (v, adv)) in q[..rows * a].chunks_exact_mut(a).zip(streams) {
            let mean = adv.iter().sum::<f32>() / a as f32;
            for (q, adv) in q.iter_mut().zip(adv) {
                *q = v + adv - mean;
            }
        }
    }
}

/// Writes `from` (`rows × cols`, row-major) transposed into `to` (`cols × rows`).
#[inline(always)]
pub fn transpose(from: &[f32], rows: usize, cols: usize, to: &mut [f32]) {
    for (i, row) in from[..rows * cols].chunks_exact(cols).enumerate() {
        for (j, &v) in row.iter().enumerate() {
            to[j * rows + i] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::OneHot;

    fn layout(hidden: Vec<usize>, dueling: bool) -> NetworkLayout {
        NetworkLayout::scaled(&[(0.0, 2.0), (-1.0, 1.0)], hidden, 3, dueling)
    }

    #[test]
    fn layers_read_their_sources_and_streams_end_without_relu() {
        let plain = Graph::new(&layout(vec![4, 5], false));
        let sources: Vec<_> = plain.layers.iter().map(|l| (l.source, l.relu)).collect();
        assert_eq!(sources, [(None, true), (Some(0), true), (Some(1), false)]);
        assert_eq!(plain.dueling, None);
        let dueling = Graph::new(&layout(vec![4, 5], true));
        let sources: Vec<_> = dueling.layers.iter().map(|l| (l.source, l.relu)).collect();
        // Shared 2→4; value 4→5→1; advantage 4→5→3 reading the shared layer again.
        assert_eq!(
            sources,
            [(None, true), (Some(0), true), (Some(1), false), (Some(0), true), (Some(3), false)]
        );
        assert_eq!(dueling.dueling, Some((2, 4)));
        let last = dueling.layers[4];
        assert_eq!(
            last.offset + last.inputs * last.outputs + last.outputs,
            layout(vec![4, 5], true).parameter_count()
        );
    }

    #[test]
    fn inputs_are_scaled_onto_minus_one_to_one_and_streams_combine() {
        let graph = Graph::new(&layout(vec![4], true));
        let mut scaled = [0.0; 4];
        graph.scale(&[0.0, 1.0, 2.0, -1.0], &mut scaled);
        assert_eq!(scaled, [-1.0, 1.0, 1.0, -1.0]);
        let mut q = [0.0; 3];
        graph.combine_streams(&[10.0], &[1.0, 2.0, 3.0], 1, &mut q);
        assert_eq!(q, [9.0, 10.0, 11.0]);
        let one_hot = NetworkLayout {
            one_hot: Some(OneHot { input: 0, count: 3, keep_value: false }),
            ..layout(vec![4], false)
        };
        let graph = Graph::new(&one_hot);
        assert_eq!((graph.observations, graph.inputs, graph.layers[0].inputs), (2, 4, 4));
        let mut read = [0.0; 8];
        graph.scale(&[2.0, 0.0, 5.0, 1.0], &mut read);
        assert_eq!(read, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0]);
        let mut t = [0.0; 6];
        transpose(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2, 3, &mut t);
        assert_eq!(t, [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
    }
}
