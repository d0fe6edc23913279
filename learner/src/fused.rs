//! The fused trainer: the Q-network's forward pass, its backward pass derived by hand,
//! and Adam, over one flat parameter vector and buffers allocated once. A gradient step
//! is a dozen matrix products and a few loops over contiguous memory, where burn's
//! autodiff issues a few hundred tensor operations, each with its own allocation and
//! dispatch. The tests check it against burn's autodiff, update for update.
//!
//! With two threads ([`FusedTrainer::new`]'s `threads`), the minibatch's rows go in two
//! halves, one on the calling thread and one on a [`Helper`]: each half's forward passes,
//! its backward pass into a gradient of its own, and the two gradients added before Adam.
//! A row's Q-values are the same to the bit either way (rows are independent); the
//! gradient is summed in another order, so its last bits, and so a run's, depend on the
//! thread count (runs with the same count are the same to the bit).

use std::ops::Range;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TryRecvError};
use kernels::{Matrix, multiply, transpose};
use protocol::NetworkLayout;
use serde::{Deserialize, Serialize};

use crate::replay::SampledBatch;
use crate::rows;
use crate::trainer::{Evaluation, TargetRows, Trainer, polyak_step};

/// A layer with at most this many inputs (observation values) is computed row by row:
/// gemm's packing and microkernels waste most of their work on a dimension of 2 or 3.
/// Measured here, the temperature task's 9 inputs go faster through gemm.
const NARROW_INPUTS: usize = rows::FEW_INPUTS;
/// gemm's AVX-512 microkernel makes six output columns at a time; a layer with fewer
/// outputs wastes half of it or more, so its forward pass takes dot products instead.
/// Measured here: 3 outputs (MountainCar) faster as dot products, 8 faster through gemm.
const GEMM_COLUMNS: usize = 6;

/// Rows of a minibatch that go through the network together when only their Q-values
/// are wanted: 128 rows of 256 activations are 128 KB, which stays in L2 with the weights.
const BLOCK: usize = 128;

/// The fewest rows a minibatch's half has on two threads: a smaller minibatch stays on
/// one, where handing half of it over would cost more than it saves.
const MIN_HALF: usize = 32;

/// How a layer's products are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Shape {
    /// Few outputs: the backward pass row by row; the forward pass through gemm or as
    /// dot products with output-major (transposed) weights.
    NarrowOutput { gemm_forward: bool },
    /// Few inputs: one scaled weight row added per input.
    NarrowInput,
    /// gemm.
    Wide,
}

/// The layout's inference graph ([`kernels::Graph`]), with how each of its layers' products
/// is computed here.
#[derive(Clone, Debug)]
struct Graph {
    net: kernels::Graph,
    shapes: Vec<Shape>,
    /// For a first layer of few inputs whose one reader has few outputs, that reader:
    /// the layer's deltas are computed from the reader's as its gradient reads them
    /// ([`rows::Deltas::OfReader`]), never stored.
    deltas_from_reader: Vec<Option<usize>>,
    arch: pulp::Arch,
}

/// The outputs of every layer for up to `capacity` rows, and Q when it is computed from two.
#[derive(Clone, Debug)]
struct Pass {
    outputs: Vec<Vec<f32>>,
    q: Vec<f32>,
    /// The weights of narrow-output layers, output-major.
    transposed: Vec<Vec<f32>>,
    /// Room for a row and its copy ([`Graph::forward_blocks`]).
    pair: Vec<f32>,
}

impl Graph {
    fn new(layout: &NetworkLayout) -> Self {
        let net = kernels::Graph::new(layout);
        let shapes = net
            .layers
            .iter()
            .map(|layer| {
                let (inputs, outputs) = (layer.inputs, layer.outputs);
                // Few outputs (actions): the backward pass row by row, skipping the zero
                // slopes of the actions not taken.
                if layer.narrow() {
                    Shape::NarrowOutput { gemm_forward: outputs >= GEMM_COLUMNS && inputs > NARROW_INPUTS }
                } else if inputs <= NARROW_INPUTS {
                    Shape::NarrowInput
                } else {
                    Shape::Wide
                }
            })
            .collect::<Vec<_>>();
        let deltas_from_reader = (0..net.layers.len())
            .map(|s| {
                let mut readers = (0..net.layers.len()).filter(|&l| net.layers[l].source == Some(s));
                let reader = readers.next().filter(|_| readers.next().is_none())?;
                let first_of_few_inputs = shapes[s] == Shape::NarrowInput && net.layers[s].source.is_none();
                (first_of_few_inputs && matches!(shapes[reader], Shape::NarrowOutput { .. }))
                    .then_some(reader)
            })
            .collect();
        Self { net, shapes, deltas_from_reader, arch: pulp::Arch::new() }
    }

    fn pass(&self, capacity: usize) -> Pass {
        Pass {
            outputs: self.net.layers.iter().map(|layer| vec![0.0; capacity * layer.outputs]).collect(),
            q: vec![0.0; if self.net.dueling.is_some() { capacity * self.net.actions } else { 0 }],
            transposed: self
                .net
                .layers
                .iter()
                .zip(&self.shapes)
                .map(|(layer, shape)| {
                    vec![
                        0.0;
                        if matches!(shape, Shape::NarrowOutput { .. }) {
                            layer.inputs * layer.outputs
                        } else {
                            0
                        }
                    ]
                })
                .collect(),
            pair: vec![0.0; 2 * self.net.inputs],
        }
    }

    /// Every layer's output for the first `rows` rows of `input` (scaled observations),
    /// kept in `pass` for the backward pass.
    fn forward(&self, parameters: &[f32], input: &[f32], rows: usize, pass: &mut Pass) {
        self.arch.dispatch(Forward { graph: self, parameters, input, rows, pass, q: None });
    }

    /// The Q-values alone of `rows` rows of `input`, into `q`: the rows go through the
    /// whole network [`BLOCK`] at a time in `block`, so their activations, which no
    /// backward pass reads, stay in cache instead of making a round trip to memory.
    fn forward_q(&self, parameters: &[f32], input: &[f32], rows: usize, block: &mut Pass, q: &mut [f32]) {
        self.arch.dispatch(Forward { graph: self, parameters, input, rows, pass: block, q: Some(q) });
    }

    #[inline(always)]
    fn forward_blocks<S: pulp::Simd>(
        &self,
        simd: S,
        parameters: &[f32],
        input: &[f32],
        rows: usize,
        block: &mut Pass,
        q: &mut [f32],
    ) {
        self.transpose_narrow(parameters, block);
        let (inputs, actions) = (self.net.inputs, self.net.actions);
        for first in (0..rows).step_by(BLOCK) {
            let n = BLOCK.min(rows - first);
            let x = &input[first * inputs..][..n * inputs];
            if n == 1 {
                // gemm takes a product of one row down its matrix–vector path, whose sums
                // round otherwise: the row goes with a copy of itself, so each row's Q is
                // the same to the bit whatever rows come with it, which lets the target
                // network's be kept (`a_row_has_the_same_q_whatever_rows_come_with_it`).
                let mut pair = std::mem::take(&mut block.pair);
                pair[..inputs].copy_from_slice(x);
                pair[inputs..].copy_from_slice(x);
                self.forward_body(simd, parameters, &pair, 2, block);
                block.pair = pair;
            } else {
                self.forward_body(simd, parameters, x, n, block);
            }
            q[first * actions..][..n * actions].copy_from_slice(self.q(block, n));
        }
    }

    /// Writes the weights of narrow-output layers output-major into `pass`, which the
    /// dot products of their forward pass and their backward pass read.
    #[inline(always)]
    fn transpose_narrow(&self, parameters: &[f32], pass: &mut Pass) {
        for (l, (layer, shape)) in self.net.layers.iter().zip(&self.shapes).enumerate() {
            if let Shape::NarrowOutput { .. } = shape {
                transpose(layer.weights(parameters), layer.inputs, layer.outputs, &mut pass.transposed[l]);
            }
        }
    }

    /// Every layer's output for the first `rows` rows of `input`, with `pass`'s narrow
    /// weights transposed already ([`Graph::transpose_narrow`]).
    #[inline(always)]
    fn forward_body<S: pulp::Simd>(
        &self,
        simd: S,
        parameters: &[f32],
        input: &[f32],
        rows: usize,
        pass: &mut Pass,
    ) {
        for (l, (layer, &shape)) in self.net.layers.iter().zip(&self.shapes).enumerate() {
            let (done, rest) = pass.outputs.split_at_mut(l);
            let y = &mut rest[0][..rows * layer.outputs];
            let x = self.net.input_of(layer, input, done, rows);
            let (weights, bias) = (layer.weights(parameters), layer.bias(parameters));
            let (outputs, inputs) = (layer.outputs, layer.inputs);
            match shape {
                Shape::NarrowOutput { gemm_forward: false } => {
                    let linear = rows::Linear { weights: &pass.transposed[l], bias, relu: layer.relu };
                    rows::few_outputs_forward(simd, linear, x, y);
                }
                Shape::NarrowInput => {
                    rows::few_inputs_forward(simd, rows::Linear { weights, bias, relu: layer.relu }, x, y);
                }
                Shape::Wide | Shape::NarrowOutput { gemm_forward: true } => {
                    for row in y.chunks_exact_mut(outputs) {
                        row.copy_from_slice(bias);
                    }
                    let weights = Matrix::rows(weights, inputs, outputs);
                    multiply(y, Matrix::rows(x, rows, inputs), weights, true);
                    if layer.relu {
                        // Not `max`, which turns NaN into 0 and would hide a diverged network.
                        y.iter_mut().for_each(|v| *v = if *v < 0.0 { 0.0 } else { *v });
                    }
                }
            }
        }
        if let Some((value, advantage)) = self.net.dueling {
            self.net.combine_streams(&pass.outputs[value], &pass.outputs[advantage], rows, &mut pass.q);
        }
    }

    /// Q-values `[rows × actions]` of the last forward pass.
    fn q<'a>(&self, pass: &'a Pass, rows: usize) -> &'a [f32] {
        let actions = self.net.actions;
        match self.net.dueling {
            Some(_) => &pass.q[..rows * actions],
            None => &pass.outputs[self.net.layers.len() - 1][..rows * actions],
        }
    }

    /// Writes into `deltas` the derivative of the loss with respect to the network's
    /// output layers, given `slopes[i]` = dL/dQ(s_i, a_i) (Q of other actions does not
    /// enter the loss).
    #[inline(always)]
    fn seed_output_deltas(&self, actions: &[i64], slopes: &[f32], deltas: &mut [Vec<f32>]) {
        let (a, n) = (self.net.actions, slopes.len());
        let taken = |i: usize| usize::try_from(actions[i]).expect("actions are indices");
        match self.net.dueling {
            None => {
                let out = &mut deltas[self.net.layers.len() - 1][..n * a];
                out.fill(0.0);
                for (i, &slope) in slopes.iter().enumerate() {
                    out[i * a + taken(i)] = slope;
                }
            }
            // Q = V + A - mean(A): dV = Σ_a dQ, dA = dQ - mean(dQ).
            Some((value, advantage)) => {
                deltas[value][..n].copy_from_slice(slopes);
                let out = &mut deltas[advantage][..n * a];
                for (i, (row, &slope)) in out.chunks_exact_mut(a).zip(slopes).enumerate() {
                    row.fill(-slope / a as f32);
                    row[taken(i)] += slope;
                }
            }
        }
    }

    /// The gradient of the loss with respect to every parameter, from the first `rows`
    /// rows of the last forward pass and the output deltas of [`Graph::seed_output_deltas`].
    #[inline(always)]
    fn backward<S: pulp::Simd>(&self, simd: S, backward: Backward<'_>, rows: usize, gradient: &mut [f32]) {
        let Backward { parameters, input, pass, deltas, written, scratch } = backward;
        written.fill(false);
        match self.net.dueling {
            Some((value, advantage)) => (written[value], written[advantage]) = (true, true),
            None => written[self.net.layers.len() - 1] = true,
        }
        for (l, (layer, &shape)) in self.net.layers.iter().zip(&self.shapes).enumerate().rev() {
            debug_assert!(written[l], "layer {l} feeds the output");
            let (before, rest) = deltas.split_at_mut(l);
            let (own, later) = rest.split_first_mut().expect("every layer has deltas");
            let delta = &mut own[..rows * layer.outputs];
            // A first layer of few inputs takes the ReLU's slope as it reads its deltas.
            let relu_in_gradient = shape == Shape::NarrowInput && layer.source.is_none();
            // Every reader of this layer has added its part: dL/dy becomes dL/d(pre-ReLU).
            if layer.relu && !relu_in_gradient {
                for (d, y) in delta.iter_mut().zip(&pass.outputs[l]) {
                    *d = if *y > 0.0 { *d } else { 0.0 };
                }
            }
            let x = self.net.input_of(layer, input, &pass.outputs, rows);
            let (inputs, outputs) = (layer.inputs, layer.outputs);
            let (weight_gradient, rest) = gradient[layer.offset..].split_at_mut(inputs * outputs);
            let deltas_by_row = delta.chunks_exact(outputs);
            match shape {
                Shape::NarrowOutput { .. } => {
                    // Output-major sums over rows; a zero delta (the actions not taken) adds nothing.
                    let sums = &mut scratch[..inputs * outputs];
                    sums.fill(0.0);
                    for (d, x) in deltas_by_row.clone().zip(x.chunks_exact(inputs)) {
                        for (&d, sum) in d.iter().zip(sums.chunks_exact_mut(inputs)) {
                            if d != 0.0 {
                                axpy(sum, d, x);
                            }
                        }
                    }
                    transpose(sums, outputs, inputs, weight_gradient);
                }
                Shape::NarrowInput => {
                    let relu_of = relu_in_gradient.then(|| &pass.outputs[l][..rows * outputs]);
                    let deltas = match self.deltas_from_reader[l] {
                        Some(reader) => rows::Deltas::OfReader {
                            deltas: &later[reader - l - 1][..rows * self.net.layers[reader].outputs],
                            transposed: &pass.transposed[reader],
                        },
                        None => rows::Deltas::Stored(delta),
                    };
                    let bias_gradient = &mut rest[..outputs];
                    rows::few_inputs_backward(simd, x, deltas, relu_of, rows, weight_gradient, bias_gradient);
                }
                Shape::Wide => {
                    let delta = Matrix::rows(delta, rows, outputs);
                    multiply(weight_gradient, Matrix::rows(x, rows, inputs).t(), delta, false);
                }
            }
            if shape != Shape::NarrowInput {
                let bias_gradient = &mut rest[..outputs];
                bias_gradient.fill(0.0);
                for d in deltas_by_row.clone() {
                    axpy(bias_gradient, 1.0, d);
                }
            }
            let Some(s) = layer.source else { continue };
            let input_delta = &mut before[s][..rows * inputs];
            if self.deltas_from_reader[s] == Some(l) {
                // Layer s computes them from this layer's as it reads them.
            } else if matches!(shape, Shape::NarrowOutput { .. }) {
                let transposed = &pass.transposed[l];
                for (dx, d) in input_delta.chunks_exact_mut(inputs).zip(deltas_by_row) {
                    // The first part a row gets is written, not added to zeros: one pass
                    // over the deltas instead of two.
                    let mut fresh = !written[s];
                    for (&d, w) in d.iter().zip(transposed.chunks_exact(inputs)) {
                        if d != 0.0 {
                            if std::mem::take(&mut fresh) {
                                dx.iter_mut().zip(w).for_each(|(dx, w)| *dx = d * w);
                            } else {
                                axpy(dx, d, w);
                            }
                        }
                    }
                    if fresh {
                        dx.fill(0.0);
                    }
                }
            } else {
                let weights = Matrix::rows(layer.weights(parameters), inputs, outputs);
                multiply(input_delta, Matrix::rows(delta, rows, outputs), weights.t(), written[s]);
            }
            written[s] = true;
        }
    }
}

/// A forward pass compiled for the machine's vector instructions (AVX2 and FMA where
/// present): pulp runs `with_simd` inside a function with those target features, and
/// everything it calls is `#[inline(always)]` so the loops are compiled there.
struct Forward<'a> {
    graph: &'a Graph,
    parameters: &'a [f32],
    input: &'a [f32],
    rows: usize,
    pass: &'a mut Pass,
    /// Where the Q-values alone go, the rows a block at a time; `None` keeps every
    /// layer's output in `pass`.
    q: Option<&'a mut [f32]>,
}

impl pulp::WithSimd for Forward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self { graph, parameters, input, rows, pass, q } = self;
        match q {
            Some(q) => graph.forward_blocks(simd, parameters, input, rows, pass, q),
            None => {
                graph.transpose_narrow(parameters, pass);
                graph.forward_body(simd, parameters, input, rows, pass);
            }
        }
    }
}

/// One lane's backward pass over its rows into its gradient, compiled as [`Forward`] is.
struct LaneBackward<'a> {
    graph: &'a Graph,
    parameters: &'a [f32],
    /// The lane's rows of scaled s.
    input: &'a [f32],
    actions: &'a [i64],
    slopes: &'a [f32],
    lane: &'a mut Lane,
}

impl pulp::WithSimd for LaneBackward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self { graph, parameters, input, actions, slopes, lane } = self;
        graph.seed_output_deltas(actions, slopes, &mut lane.deltas);
        let backward = Backward {
            parameters,
            input,
            pass: &lane.pass,
            deltas: &mut lane.deltas,
            written: &mut lane.written,
            scratch: &mut lane.scratch,
        };
        graph.backward(simd, backward, slopes.len(), &mut lane.gradient);
    }
}

/// Adam's step down a gradient, compiled as [`Forward`] is; on two threads the second
/// lane's gradient is added first ([`Staged`]).
struct Step<'a> {
    adam: &'a mut Adam,
    parameters: &'a mut [f32],
    gradient: &'a mut [f32],
    two_threads: Option<Staged<'a>>,
    learning_rate: f32,
    epsilon: f32,
}

/// What a step after two threads' passes takes besides: the second lane's gradient, and
/// room for the stepped parameters. The helper has just read the parameters, so their
/// cache lines are in its core's cache too, and a store into one waits for that copy to
/// be dropped: stepped in place (Adam's loop, a store between each square root and
/// division) those waits came one after another, and Adam took 126 µs per update of the
/// 9-128-128-8 network instead of 9 (perf, tempreg-base). Stepped in a buffer of this
/// thread's own and copied over in one go, they overlap (docs/perf, "The update on two
/// threads").
struct Staged<'a> {
    other: &'a [f32],
    parameters: &'a mut [f32],
}

impl pulp::WithSimd for Step<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self { adam, parameters, gradient, two_threads, learning_rate, epsilon } = self;
        match two_threads {
            Some(Staged { other, parameters: staged }) => {
                axpy(gradient, 1.0, other);
                staged.copy_from_slice(parameters);
                adam.step(staged, gradient, learning_rate, epsilon);
                parameters.copy_from_slice(staged);
            }
            None => adam.step(parameters, gradient, learning_rate, epsilon),
        }
    }
}

/// The buffers one thread of an update writes: every layer's output for its rows of s
/// (the backward pass reads them), a block for the Q-only passes, the deltas, and the
/// gradient of its rows.
#[derive(Debug)]
struct Lane {
    pass: Pass,
    block: Pass,
    deltas: Vec<Vec<f32>>,
    written: Vec<bool>,
    scratch: Vec<f32>,
    gradient: Vec<f32>,
}

impl Lane {
    fn new(graph: &Graph, rows: usize, parameters: usize) -> Self {
        let layers = &graph.net.layers;
        Self {
            pass: graph.pass(rows),
            block: graph.pass(BLOCK),
            deltas: layers.iter().map(|layer| vec![0.0; rows * layer.outputs]).collect(),
            written: vec![false; layers.len()],
            scratch: vec![0.0; layers.iter().map(|layer| layer.inputs * layer.outputs).max().unwrap_or(0)],
            gradient: vec![0.0; parameters],
        }
    }
}

/// One lane's share of [`Trainer::evaluate`]: its rows of s, of s' (DDQN's picker) and of
/// the target network's rows, each with where its Q-values go.
struct Rows<'a> {
    current: &'a [f32],
    current_q: &'a mut [f32],
    next: Option<(&'a [f32], &'a mut [f32])>,
    target_input: &'a [f32],
    target_q: &'a mut [f32],
}

impl Graph {
    /// The Q-values of one lane's [`Rows`], keeping every layer's output for its rows of s
    /// (the backward pass reads them).
    fn evaluate_rows(&self, online: &[f32], target: &[f32], lane: &mut Lane, rows: Rows<'_>) {
        let actions = self.net.actions;
        let n = rows.current_q.len() / actions;
        self.forward(online, rows.current, n, &mut lane.pass);
        rows.current_q.copy_from_slice(self.q(&lane.pass, n));
        if let Some((next, next_q)) = rows.next {
            self.forward_q(online, next, n, &mut lane.block, next_q);
        }
        let m = rows.target_q.len() / actions;
        self.forward_q(target, rows.target_input, m, &mut lane.block, rows.target_q);
    }

    /// One lane's backward pass over its rows of scaled s, `input`, into its gradient.
    fn lane_backward(
        &self,
        parameters: &[f32],
        input: &[f32],
        actions: &[i64],
        slopes: &[f32],
        lane: &mut Lane,
    ) {
        self.arch.dispatch(LaneBackward { graph: self, parameters, input, actions, slopes, lane });
    }
}

/// A buffer the calling thread shares with the helper only while a job is out, to write.
fn exclusive(buffer: &mut Arc<Vec<f32>>) -> &mut Vec<f32> {
    Arc::get_mut(buffer).expect("the update's second thread lets go of the buffers before its job is back")
}

/// How long the [`Helper`] spins for its next job before it sleeps: a sleeping thread took
/// 100–160 µs to wake on this project's two-core VM (an idle vCPU's wake-up), more than
/// half an update, where one that spins takes its job within 0.2–4 µs (a scratch
/// harness). Updates follow each other far within it; a validation or an episode's end
/// lets the thread sleep.
const SPIN: Duration = Duration::from_millis(2);

/// What the two threads hand back and forth: the second lane, the Q-values of its rows,
/// room for the actions and slopes of its rows, and the calling thread's room for the
/// stepped parameters.
struct Half {
    lane: Lane,
    /// Room for the parameters Adam steps ([`Staged`]); the calling thread's to write.
    staged: Vec<f32>,
    current_q: Vec<f32>,
    next_q: Vec<f32>,
    target_q: Vec<f32>,
    actions: Vec<i64>,
    slopes: Vec<f32>,
}

/// A half minibatch's work, with what it reads: the online parameters and the scaled s
/// and s' of the whole minibatch (`batch` rows of each), shared with the calling thread,
/// which writes neither until the job is back.
struct Job {
    online: Arc<Vec<f32>>,
    input: Arc<Vec<f32>>,
    batch: usize,
    rows: Range<usize>,
    task: Task,
    half: Half,
}

enum Task {
    /// [`Trainer::evaluate`]'s passes over `rows` (and `target_rows` of the target's).
    Evaluate { target: Arc<Vec<f32>>, target_input: Arc<Vec<f32>>, target_rows: Range<usize>, double: bool },
    /// The backward pass over `rows`, with the half's actions and slopes.
    Backward,
}

/// The second thread of a two-thread update. The calling thread and it share the
/// parameters and the inputs by reference count, and hand the [`Half`] back and forth,
/// so no job copies more than its rows' actions and slopes.
struct Helper {
    jobs: Option<Sender<Job>>,
    done: Receiver<Half>,
    thread: Option<JoinHandle<()>>,
    /// The half while this side holds it; `None` while a job is out.
    half: Option<Half>,
}

impl Helper {
    fn start(graph: Graph, batch_size: usize, parameters: usize) -> Self {
        let rows = batch_size.div_ceil(2);
        let actions = graph.net.actions;
        let half = Half {
            lane: Lane::new(&graph, rows, parameters),
            staged: vec![0.0; parameters],
            current_q: vec![0.0; rows * actions],
            next_q: vec![0.0; rows * actions],
            // The second lane takes up to half the target's rows, which are up to 2 × batch.
            target_q: vec![0.0; batch_size * actions],
            actions: Vec::with_capacity(rows),
            slopes: Vec::with_capacity(rows),
        };
        let (jobs, incoming) = crossbeam_channel::bounded(1);
        let (finished, done) = crossbeam_channel::bounded(1);
        let thread = std::thread::Builder::new()
            .name("update-helper".into())
            .spawn(move || serve(&graph, &incoming, &finished))
            .unwrap_or_else(|e| panic!("the update's second thread did not start: {e}"));
        Self { jobs: Some(jobs), done, thread: Some(thread), half: Some(half) }
    }

    fn send(
        &mut self,
        online: &Arc<Vec<f32>>,
        input: &Arc<Vec<f32>>,
        batch: usize,
        rows: Range<usize>,
        task: Task,
    ) {
        let half = self.half.take().expect("one job at a time");
        let job = Job { online: Arc::clone(online), input: Arc::clone(input), batch, rows, task, half };
        let jobs = self.jobs.as_ref().expect("the helper runs until dropped");
        jobs.send(job).unwrap_or_else(|_| panic!("the update's second thread stopped"));
    }

    /// The half back from its job, spun for: the calling thread has nothing else to do.
    fn wait(&mut self) -> &mut Half {
        let half = loop {
            match self.done.try_recv() {
                Ok(half) => break half,
                Err(TryRecvError::Empty) => std::hint::spin_loop(),
                Err(TryRecvError::Disconnected) => panic!("the update's second thread stopped"),
            }
        };
        self.half.insert(half)
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        // A closed channel ends the thread's loop.
        drop(self.jobs.take());
        if let Some(thread) = self.thread.take() {
            // A helper that panicked has said so on stderr already.
            let _ = thread.join();
        }
    }
}

/// The helper thread's loop: each job's passes, then its half back.
fn serve(graph: &Graph, incoming: &Receiver<Job>, finished: &Sender<Half>) {
    while let Some(Job { online, input, batch, rows, task, mut half }) = next_job(incoming) {
        let (inputs, actions) = (graph.net.inputs, graph.net.actions);
        let n = rows.len();
        let current = &input[rows.start * inputs..rows.end * inputs];
        match task {
            Task::Evaluate { target, target_input, target_rows, double } => {
                let next = &input[(batch + rows.start) * inputs..(batch + rows.end) * inputs];
                let part = Rows {
                    current,
                    current_q: &mut half.current_q[..n * actions],
                    next: double.then_some((next, &mut half.next_q[..n * actions])),
                    target_input: &target_input[target_rows.start * inputs..target_rows.end * inputs],
                    target_q: &mut half.target_q[..target_rows.len() * actions],
                };
                graph.evaluate_rows(&online, &target, &mut half.lane, part);
            }
            Task::Backward => {
                let Half { lane, actions, slopes, .. } = &mut half;
                graph.lane_backward(&online, current, actions, slopes, lane);
            }
        }
        // The shared buffers go before the half goes back: the calling thread then owns
        // them alone again, to write.
        drop((online, input));
        if finished.send(half).is_err() {
            return;
        }
    }
}

/// The next job, spun for [`SPIN`] before the thread sleeps; `None` once the trainer is gone.
fn next_job(incoming: &Receiver<Job>) -> Option<Job> {
    let start = Instant::now();
    loop {
        match incoming.try_recv() {
            Ok(job) => return Some(job),
            Err(TryRecvError::Disconnected) => return None,
            Err(TryRecvError::Empty) if start.elapsed() < SPIN => std::hint::spin_loop(),
            Err(TryRecvError::Empty) => return incoming.recv().ok(),
        }
    }
}

/// `y += a · x`.
#[inline(always)]
fn axpy(y: &mut [f32], a: f32, x: &[f32]) {
    y.iter_mut().zip(x).for_each(|(y, x)| *y += a * x);
}

/// What a backward pass reads, and the scratch it writes.
struct Backward<'a> {
    parameters: &'a [f32],
    input: &'a [f32],
    pass: &'a Pass,
    deltas: &'a mut [Vec<f32>],
    written: &'a mut [bool],
    /// Room for one layer's weights.
    scratch: &'a mut [f32],
}

/// burn's `AdamConfig` defaults, which its backends train with (ε is the config's
/// `adam_epsilon`, burn's 1e-5 unless chosen).
const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;

/// Adam's moments, updated with burn's arithmetic (its bias correction folded into the
/// step size, ε scaled by the second moment's correction).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Adam {
    time: i32,
    first_moment: Vec<f32>,
    second_moment: Vec<f32>,
}

impl Adam {
    fn new(parameters: usize) -> Self {
        Self { time: 0, first_moment: vec![0.0; parameters], second_moment: vec![0.0; parameters] }
    }

    #[inline(always)]
    fn step(&mut self, parameters: &mut [f32], gradient: &[f32], learning_rate: f32, epsilon: f32) {
        self.time += 1;
        let correction_2 = (1.0 - BETA_2.powi(self.time)).sqrt();
        let factor = correction_2 / (1.0 - BETA_1.powi(self.time));
        let epsilon = epsilon * correction_2;
        let n = parameters.len();
        let (m, v) = (&mut self.first_moment[..n], &mut self.second_moment[..n]);
        let g = &gradient[..n];
        // Indexing over slices of one length, which the compiler vectorises (square root
        // and division included); the four-way zip of iterators it left scalar.
        for i in 0..n {
            m[i] = flush_subnormal(m[i] * BETA_1 + g[i] * (1.0 - BETA_1));
            v[i] = flush_subnormal(v[i] * BETA_2 + g[i] * g[i] * (1.0 - BETA_2));
            // burn's order of operations, so the two trainers round alike.
            parameters[i] -= m[i] * factor / (v[i].sqrt() + epsilon) * learning_rate;
        }
    }
}

/// Zero for a value below f32's normal range. The moments of a parameter whose gradient
/// stays zero (a dead ReLU's weights) decay by β each step into subnormal numbers, and on
/// x86 every operation on one costs a microcode assist of about a hundred cycles: measured
/// here, they made Adam's step a third of the 9-128-128-8 update (about 250 µs of 750).
/// The step such a moment would make is below any weight's precision.
#[inline(always)]
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE { 0.0 } else { x }
}

/// Online and target parameters, Adam, and the buffers of one batch size.
pub(crate) struct FusedTrainer {
    graph: Graph,
    online: Arc<Vec<f32>>,
    target: Arc<Vec<f32>>,
    adam: Adam,
    adam_epsilon: f32,
    /// Scaled s, then scaled s', `2 × batch` rows.
    input: Arc<Vec<f32>>,
    /// The rows of scaled s and s' that the target network evaluates, those of s first.
    target_input: Arc<Vec<f32>>,
    /// The online network's Q of s, then of s'.
    online_q: Vec<f32>,
    /// The target network's Q of `target_input`'s rows.
    target_q: Vec<f32>,
    /// The calling thread's buffers; its gradient is the one Adam steps down.
    lane: Lane,
    /// The second thread, if there are two.
    helper: Option<Helper>,
    /// How many of the last `evaluate`'s rows the calling thread took (all of them on one
    /// thread), which `descend` splits alike; `None` until an evaluation and after its step.
    first_lane_rows: Option<usize>,
}

impl FusedTrainer {
    /// A trainer whose online and target networks both start at `parameters`, whose
    /// updates run on `threads` threads (1 or 2).
    pub(crate) fn new(
        layout: &NetworkLayout,
        parameters: Vec<f32>,
        batch_size: usize,
        adam_epsilon: f32,
        threads: usize,
    ) -> Self {
        let adam = Adam::new(parameters.len());
        Self::with_state(layout, parameters.clone(), parameters, adam, batch_size, adam_epsilon, threads)
    }

    /// A trainer resumed from its parameters and the bytes of [`Trainer::optimizer_state`].
    pub(crate) fn restore(
        layout: &NetworkLayout,
        online: Vec<f32>,
        target: Vec<f32>,
        optimizer: &[u8],
        batch_size: usize,
        adam_epsilon: f32,
        threads: usize,
    ) -> Result<Self, String> {
        let adam: Adam =
            postcard::from_bytes(optimizer).map_err(|e| format!("unreadable Adam state: {e}"))?;
        if adam.first_moment.len() != online.len() || adam.second_moment.len() != online.len() {
            return Err(format!(
                "Adam state for {} parameters, the network has {}",
                adam.first_moment.len(),
                online.len()
            ));
        }
        Ok(Self::with_state(layout, online, target, adam, batch_size, adam_epsilon, threads))
    }

    fn with_state(
        layout: &NetworkLayout,
        online: Vec<f32>,
        target: Vec<f32>,
        adam: Adam,
        batch_size: usize,
        adam_epsilon: f32,
        threads: usize,
    ) -> Self {
        assert!((1..=2).contains(&threads), "the fused trainer runs on 1 or 2 threads, not {threads}");
        let graph = Graph::new(layout);
        let helper = (threads == 2).then(|| Helper::start(graph.clone(), batch_size, online.len()));
        Self {
            input: Arc::new(vec![0.0; 2 * batch_size * graph.net.inputs]),
            target_input: Arc::new(vec![0.0; 2 * batch_size * graph.net.inputs]),
            online_q: vec![0.0; 2 * batch_size * graph.net.actions],
            target_q: vec![0.0; 2 * batch_size * graph.net.actions],
            lane: Lane::new(&graph, batch_size, online.len()),
            helper,
            first_lane_rows: None,
            graph,
            online: Arc::new(online),
            target: Arc::new(target),
            adam,
            adam_epsilon,
        }
    }

    /// The rows of `rows` the first lane takes: all on one thread or when too few to
    /// halve, else the first half.
    fn first_lane(&self, rows: usize) -> usize {
        if self.helper.is_some() && rows >= 2 * MIN_HALF { rows / 2 } else { rows }
    }
}

impl Trainer for FusedTrainer {
    fn evaluate(
        &mut self,
        batch: &SampledBatch,
        double: bool,
        target_rows: TargetRows<'_>,
    ) -> Evaluation<'_> {
        let (n, m, inputs, actions) =
            (batch.len(), target_rows.len(), self.graph.net.inputs, self.graph.net.actions);
        let h = self.first_lane(n);
        // The target's rows (up to 2n) are halved only when the minibatch is.
        let mh = if h < n { self.first_lane(m) } else { m };
        let Self { graph, online, target, input, target_input, online_q, target_q, lane, helper, .. } = self;
        {
            let input = exclusive(input);
            let (current, next) = input.split_at_mut(n * inputs);
            graph.net.scale(&batch.observations, current);
            graph.net.scale(&batch.next_observations, &mut next[..n * inputs]);
            target_rows.gather(
                current,
                &next[..n * inputs],
                inputs,
                &mut exclusive(target_input)[..m * inputs],
            );
        }
        let mut helper = helper.as_mut().filter(|_| h < n);
        if let Some(helper) = helper.as_deref_mut() {
            let task = Task::Evaluate {
                target: Arc::clone(target),
                target_input: Arc::clone(target_input),
                target_rows: mh..m,
                double,
            };
            helper.send(online, input, n, h..n, task);
        }
        let (current_q, next_q) = online_q.split_at_mut(n * actions);
        let rows = Rows {
            current: &input[..h * inputs],
            current_q: &mut current_q[..h * actions],
            // DDQN's picker: the online network's Q of s'.
            next: double.then_some((&input[n * inputs..(n + h) * inputs], &mut next_q[..h * actions])),
            target_input: &target_input[..mh * inputs],
            target_q: &mut target_q[..mh * actions],
        };
        graph.evaluate_rows(online, target, lane, rows);
        if let Some(helper) = helper {
            let half = helper.wait();
            let rest = (n - h) * actions;
            current_q[h * actions..].copy_from_slice(&half.current_q[..rest]);
            if double {
                next_q[h * actions..n * actions].copy_from_slice(&half.next_q[..rest]);
            }
            target_q[mh * actions..m * actions].copy_from_slice(&half.target_q[..(m - mh) * actions]);
        }
        self.first_lane_rows = Some(h);
        let rows = if double { 2 * n } else { n };
        let (current_target, next_target) =
            self.target_q[..m * actions].split_at(target_rows.current.len() * actions);
        Evaluation { online: &self.online_q[..rows * actions], current_target, next_target }
    }

    /// Every product of a row with the weights sums in the same order whatever rows share
    /// it (gemm's tiles, the row loops; a lone row in a block goes with a copy of itself).
    fn rows_independent(&self) -> bool {
        true
    }

    fn descend(&mut self, actions: &[i64], slopes: &[f32], learning_rate: f64) {
        let h = self.first_lane_rows.take().expect("descend follows evaluate");
        let (n, inputs) = (slopes.len(), self.graph.net.inputs);
        let Self { graph, online, input, lane, helper, adam, adam_epsilon, .. } = self;
        let mut helper = helper.as_mut().filter(|_| h < n);
        if let Some(helper) = helper.as_deref_mut() {
            let half = helper.half.as_mut().expect("no job is out between updates");
            half.actions.clear();
            half.actions.extend_from_slice(&actions[h..]);
            half.slopes.clear();
            half.slopes.extend_from_slice(&slopes[h..]);
            helper.send(online, input, n, h..n, Task::Backward);
        }
        graph.lane_backward(online, &input[..h * inputs], &actions[..h], &slopes[..h], lane);
        let two_threads = helper.map(|helper| {
            let half = helper.wait();
            Staged { other: &half.lane.gradient, parameters: &mut half.staged }
        });
        graph.arch.dispatch(Step {
            adam,
            parameters: exclusive(online),
            gradient: &mut lane.gradient,
            two_threads,
            learning_rate: learning_rate as f32,
            epsilon: *adam_epsilon,
        });
    }

    fn move_target(&mut self, tau: f32) {
        polyak_step(exclusive(&mut self.target), &self.online, tau);
    }

    fn write_online_parameters(&self, out: &mut Vec<f32>) {
        out.clone_from(&self.online);
    }

    fn target_parameters(&self) -> Vec<f32> {
        self.target.to_vec()
    }

    fn optimizer_state(&self) -> Result<Vec<u8>, String> {
        postcard::to_allocvec(&self.adam).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diverged weight shows in Q (and so in the loss, which stops training): the ReLU
    /// passes NaN on instead of clipping it to 0.
    #[test]
    fn a_nan_weight_reaches_the_q_values() {
        let layout = NetworkLayout::scaled(&[(-1.0, 1.0); 2], vec![4], 3, false);
        let graph = Graph::new(&layout);
        let mut parameters = vec![0.1; layout.parameter_count()];
        let mut pass = graph.pass(1);
        graph.forward(&parameters, &[0.5, 0.5], 1, &mut pass);
        assert!(graph.q(&pass, 1).iter().all(|q| q.is_finite()));
        parameters[0] = f32::NAN;
        graph.forward(&parameters, &[0.5, 0.5], 1, &mut pass);
        assert!(graph.q(&pass, 1).iter().all(|q| q.is_nan()));
    }

    /// A row's Q-values come out the same to the bit whatever rows are evaluated with it,
    /// the promise that lets the learner keep the target network's
    /// ([`Trainer::rows_independent`]): through gemm's tiles (the temperature network), the
    /// row loops (MountainCar's), both stream shapes, and the block sizes around gemm's
    /// paths: one row (its matrix–vector path, which rounds otherwise unless the row is
    /// paired), two, a block of 128 and one past it.
    #[test]
    fn a_row_has_the_same_q_whatever_rows_come_with_it() {
        let n = 300;
        for (inputs, hidden, actions, dueling) in [
            (9, vec![128, 128], 8, false),
            (9, vec![128, 128], 8, true),
            (2, vec![256], 3, false),
            (2, vec![256], 3, true),
        ] {
            let layout = NetworkLayout::scaled(&vec![(-1.0, 1.0); inputs], hidden, actions, dueling);
            let parameters = crate::network::initial_parameters(&layout, &mut envs::rng_from_seed(5));
            let mut trainer = FusedTrainer::new(&layout, parameters, n, 1e-5, 1);
            let value = |k: usize| ((k * 37) % 101) as f32 / 50.5 - 1.0;
            let mut batch = SampledBatch::default();
            batch.indices = (0..n).collect();
            batch.observations = (0..n * inputs).map(|k| value(k + 11)).collect();
            batch.next_observations = (0..n * inputs).map(value).collect();
            let all: Vec<usize> = (0..n).collect();
            fn of_next(rows: &[usize]) -> TargetRows<'_> {
                TargetRows { current: &[], next: rows }
            }
            let every_row = trainer.evaluate(&batch, false, of_next(&all)).next_target.to_vec();
            for m in [1, 2, 3, 127, 128, 129, 130, 256, 257, 299] {
                let rows: Vec<usize> = (0..m).map(|j| (j * n) / m + (n - 1) / m / 2).collect();
                let some_rows = trainer.evaluate(&batch, false, of_next(&rows)).next_target.to_vec();
                for (j, &row) in rows.iter().enumerate() {
                    let (alone, among_all) =
                        (&some_rows[j * actions..][..actions], &every_row[row * actions..][..actions]);
                    let bits = |q: &[f32]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(alone),
                        bits(among_all),
                        "{inputs} inputs, duelling {dueling}, row {row} of {m}"
                    );
                }
            }
        }
    }

    /// On two threads a row's Q-values are the one thread's to the bit (rows are
    /// independent), whatever rows each thread takes: the online network's of s and s' and
    /// the target network's of the rows of s and s' asked for, for both networks' shapes
    /// and row counts around the halving (63 stays on one thread, 64 and 129 halve).
    #[test]
    fn two_threads_give_every_row_the_q_values_of_one() {
        for (inputs, hidden, actions) in [(9, vec![128, 128], 8), (2, vec![256], 3)] {
            let layout = NetworkLayout::scaled(&vec![(-1.0, 1.0); inputs], hidden, actions, false);
            let parameters = crate::network::initial_parameters(&layout, &mut envs::rng_from_seed(3));
            let mut trainers =
                [1, 2].map(|threads| FusedTrainer::new(&layout, parameters.clone(), 200, 1e-5, threads));
            let value = |k: usize| ((k * 29) % 97) as f32 / 48.5 - 1.0;
            for n in [63, 64, 129, 200] {
                let mut batch = SampledBatch::default();
                batch.indices = (0..n).collect();
                batch.observations = (0..n * inputs).map(|k| value(k + 5)).collect();
                batch.next_observations = (0..n * inputs).map(value).collect();
                let next_rows: Vec<usize> = (0..n).filter(|i| i % 3 != 1).collect();
                let current_rows: Vec<usize> = (0..n).filter(|i| i % 2 == 0).collect();
                let target_rows = TargetRows { current: &current_rows, next: &next_rows };
                let [one, two] = trainers.each_mut().map(|trainer| {
                    let q = trainer.evaluate(&batch, true, target_rows);
                    let bits = |q: &[f32]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    (bits(q.online), bits(q.current_target), bits(q.next_target))
                });
                assert_eq!(one, two, "{inputs} inputs, {n} rows");
                for trainer in &mut trainers {
                    trainer.descend(&vec![0; n], &vec![0.0; n], 1e-3);
                }
            }
        }
    }

    /// A parameter whose gradient stays zero: its moments decay to exactly zero, never
    /// through subnormal numbers, and its weight stops moving; moments in f32's normal
    /// range decay by β as before.
    #[test]
    fn adam_moments_never_go_subnormal() {
        let mut adam = Adam::new(2);
        adam.first_moment = vec![1.05 * f32::MIN_POSITIVE, 1.0];
        adam.second_moment = vec![1.0001 * f32::MIN_POSITIVE, 1.0];
        let mut parameters = vec![0.5, 0.5];
        adam.step(&mut parameters, &[0.0, 0.0], 1e-3, 1e-5);
        assert_eq!(adam.first_moment, [0.0, BETA_1]);
        assert_eq!(adam.second_moment, [0.0, BETA_2]);
        assert_eq!(parameters[0], 0.5, "a zero moment makes no step");
        for _ in 0..10_000 {
            adam.step(&mut parameters, &[0.0, 0.0], 1e-3, 1e-5);
            let moments = adam.first_moment.iter().chain(&adam.second_moment);
            assert!(moments.clone().all(|m| !m.is_subnormal()), "{moments:?}");
        }
        assert_eq!(adam.first_moment[1], 0.0, "0.9^10001 is far below the normal range");
    }
}
