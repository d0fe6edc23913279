//! The fused trainer's loops over narrow layers (a handful of inputs, or a handful of
//! outputs): the forward pass of both kinds and the gradient of a layer of few inputs,
//! written with pulp's vectors of the width the machine has, and fused multiply-adds.
//! gemm's packing wastes most of its work on a dimension of 2 or 3 (see `fused.rs`), and
//! loops left to the compiler here made a chain of dependent additions per dot product
//! (one accumulator) and a pass over the whole minibatch's activations per input, for the
//! ReLU and for its slope (docs/perf/README.md, "Narrow layers at the limit of memory").

use pulp::Simd;

/// The ReLU of a vector. Not `max`, which on x86 turns NaN into 0 and would hide a
/// diverged network: a lane below zero becomes zero, every other lane (NaN too) stays.
#[inline(always)]
fn relu<S: Simd>(simd: S, v: S::f32s) -> S::f32s {
    let zero = simd.splat_f32s(0.0);
    simd.select_f32s(simd.less_than_f32s(v, zero), zero, v)
}

#[inline(always)]
fn relu_scalar(v: f32) -> f32 {
    if v < 0.0 { 0.0 } else { v }
}

/// The most inputs [`few_inputs_forward`] takes.
pub(crate) const FEW_INPUTS: usize = 4;

/// A linear layer as the forward loops read it.
#[derive(Clone, Copy)]
pub(crate) struct Linear<'a> {
    /// `inputs × outputs` row-major for [`few_inputs_forward`]; output-major
    /// (`outputs × inputs`) for [`few_outputs_forward`].
    pub(crate) weights: &'a [f32],
    pub(crate) bias: &'a [f32],
    /// Whether a ReLU follows.
    pub(crate) relu: bool,
}

impl Linear<'_> {
    #[inline(always)]
    fn activate(&self, v: f32) -> f32 {
        if self.relu { relu_scalar(v) } else { v }
    }
}

/// `y = b + x · W` for each row of `x` (`inputs` values, at most [`FEW_INPUTS`]), and the
/// layer's ReLU: each output vector is built in a register from the row's few inputs and
/// written once.
#[inline(always)]
pub(crate) fn few_inputs_forward<S: Simd>(simd: S, layer: Linear<'_>, x: &[f32], y: &mut [f32]) {
    match layer.weights.len() / layer.bias.len() {
        1 => few_inputs_forward_of::<S, 1>(simd, layer, x, y),
        2 => few_inputs_forward_of::<S, 2>(simd, layer, x, y),
        3 => few_inputs_forward_of::<S, 3>(simd, layer, x, y),
        4 => few_inputs_forward_of::<S, 4>(simd, layer, x, y),
        inputs => panic!("a layer of {inputs} inputs is not one of few inputs"),
    }
}

/// [`few_inputs_forward`] for `N` inputs, its loop over them unrolled.
#[inline(always)]
fn few_inputs_forward_of<S: Simd, const N: usize>(simd: S, layer: Linear<'_>, x: &[f32], y: &mut [f32]) {
    let Linear { weights, bias, .. } = layer;
    let outputs = bias.len();
    assert_eq!(weights.len(), N * outputs, "a layer of {N} inputs");
    let (bias_vectors, _) = S::as_simd_f32s(bias);
    let rows: [&[S::f32s]; N] =
        std::array::from_fn(|k| S::as_simd_f32s(&weights[k * outputs..][..outputs]).0);
    for (y, x) in y.chunks_exact_mut(outputs).zip(x.chunks_exact(N)) {
        let splat: [S::f32s; N] = std::array::from_fn(|k| simd.splat_f32s(x[k]));
        let (y_vectors, y_tail) = S::as_mut_simd_f32s(y);
        for (c, out) in y_vectors.iter_mut().enumerate() {
            let mut sum = bias_vectors[c];
            for k in 0..N {
                sum = simd.mul_add_f32s(splat[k], rows[k][c], sum);
            }
            *out = if layer.relu { relu(simd, sum) } else { sum };
        }
        let start = outputs - y_tail.len();
        for (j, out) in (start..).zip(y_tail.iter_mut()) {
            *out = layer.activate((0..N).fold(bias[j], |sum, k| sum + x[k] * weights[k * outputs + j]));
        }
    }
}

/// Rows of a minibatch whose dot products [`few_outputs_forward`] runs together.
const ROWS: usize = 4;
/// Outputs whose dot products it runs together: with [`ROWS`], 16 independent sums.
const GROUP: usize = 4;

/// `y = b + x · W` for each row of `x`, with the layer's weights output-major, and its
/// ReLU: dot products, those of [`ROWS`] rows and up to [`GROUP`] outputs at once, so
/// their sums are independent chains of multiply-adds rather than one.
#[inline(always)]
pub(crate) fn few_outputs_forward<S: Simd>(simd: S, layer: Linear<'_>, x: &[f32], y: &mut [f32]) {
    let outputs = layer.bias.len();
    let dots = Dots { layer, inputs: layer.weights.len() / outputs };
    let inputs = dots.inputs;
    let mut blocks = y.chunks_exact_mut(ROWS * outputs).zip(x.chunks_exact(ROWS * inputs));
    for (y, x) in &mut blocks {
        dots.block::<S, ROWS>(simd, x, y);
    }
    let done = y.len() / outputs / ROWS * ROWS;
    for (y, x) in y[done * outputs..].chunks_exact_mut(outputs).zip(x[done * inputs..].chunks_exact(inputs)) {
        dots.block::<S, 1>(simd, x, y);
    }
}

/// A layer of few outputs, for [`few_outputs_forward`].
struct Dots<'a> {
    layer: Linear<'a>,
    inputs: usize,
}

impl Dots<'_> {
    /// The outputs of `R` rows.
    #[inline(always)]
    fn block<S: Simd, const R: usize>(&self, simd: S, x: &[f32], y: &mut [f32]) {
        let outputs = self.layer.bias.len();
        let mut first = 0;
        while first < outputs {
            match outputs - first {
                1 => self.group::<S, R, 1>(simd, x, first, y),
                2 => self.group::<S, R, 2>(simd, x, first, y),
                3 => self.group::<S, R, 3>(simd, x, first, y),
                _ => self.group::<S, R, GROUP>(simd, x, first, y),
            }
            first += GROUP;
        }
    }

    /// Outputs `first..first + G` of `R` rows.
    #[inline(always)]
    fn group<S: Simd, const R: usize, const G: usize>(
        &self,
        simd: S,
        x: &[f32],
        first: usize,
        y: &mut [f32],
    ) {
        let (inputs, outputs, Linear { weights: transposed, bias, .. }) =
            (self.inputs, self.layer.bias.len(), self.layer);
        let rows: [(&[S::f32s], &[f32]); R] =
            std::array::from_fn(|r| S::as_simd_f32s(&x[r * inputs..][..inputs]));
        let weights: [(&[S::f32s], &[f32]); G] =
            std::array::from_fn(|g| S::as_simd_f32s(&transposed[(first + g) * inputs..][..inputs]));
        let mut sums = [[simd.splat_f32s(0.0); G]; R];
        for c in 0..rows[0].0.len() {
            for g in 0..G {
                let w = weights[g].0[c];
                for r in 0..R {
                    sums[r][g] = simd.mul_add_f32s(rows[r].0[c], w, sums[r][g]);
                }
            }
        }
        for r in 0..R {
            for g in 0..G {
                let tail: f32 = rows[r].1.iter().zip(weights[g].1).map(|(x, w)| x * w).sum();
                let value = bias[first + g] + simd.reduce_sum_f32s(sums[r][g]) + tail;
                y[r * outputs + first + g] = self.layer.activate(value);
            }
        }
    }
}

/// The deltas of a layer's outputs, as [`few_inputs_backward`] reads them.
#[derive(Clone, Copy)]
pub(crate) enum Deltas<'a> {
    /// Row-major, as the backward pass wrote them.
    Stored(&'a [f32]),
    /// Those of the layer's one reader, a layer of few outputs whose weights `transposed`
    /// are output-major: the layer's own deltas are `reader · Wᵀ`, computed as they are
    /// read, so they are never written out and read back.
    OfReader { deltas: &'a [f32], transposed: &'a [f32] },
}

/// The gradient of a layer of few inputs (at most [`FEW_INPUTS`]) from its output
/// deltas: `weight_gradient` (`inputs × outputs`) `= xᵀ · delta`, `bias_gradient` the
/// deltas' column sums, for the first `rows` rows. With `relu_of` (the layer's outputs)
/// a delta counts only where its output is positive: the ReLU's slope, applied here
/// instead of in a pass of its own. Column by column of vectors, the sums of every row
/// in registers.
#[inline(always)]
pub(crate) fn few_inputs_backward<S: Simd>(
    simd: S,
    x: &[f32],
    deltas: Deltas<'_>,
    relu_of: Option<&[f32]>,
    rows: usize,
    weight_gradient: &mut [f32],
    bias_gradient: &mut [f32],
) {
    let outputs = bias_gradient.len();
    let inputs = weight_gradient.len() / outputs;
    assert!(inputs <= FEW_INPUTS && weight_gradient.len() == inputs * outputs, "a layer of few inputs");
    let gradient = FewInputsGradient { x, deltas, relu_of, inputs, outputs, rows };
    let vectors = S::as_simd_f32s(bias_gradient).0.len();
    let mut first = 0;
    while first + COLUMNS <= vectors {
        gradient.columns::<S, COLUMNS>(simd, first, weight_gradient, bias_gradient);
        first += COLUMNS;
    }
    for column in first..vectors {
        gradient.columns::<S, 1>(simd, column, weight_gradient, bias_gradient);
    }
    let start = outputs - S::as_simd_f32s(bias_gradient).1.len();
    for j in start..outputs {
        bias_gradient[j] = (0..rows).map(|r| gradient.slope(r, j)).sum();
        for k in 0..inputs {
            weight_gradient[k * outputs + j] =
                (0..rows).map(|r| x[r * inputs + k] * gradient.slope(r, j)).sum();
        }
    }
}

/// Vectors of outputs whose sums [`few_inputs_backward`] keeps in registers together:
/// four independent chains of additions per sum, and four cache lines read per row.
const COLUMNS: usize = 4;

/// What [`few_inputs_backward`] reads.
struct FewInputsGradient<'a> {
    x: &'a [f32],
    deltas: Deltas<'a>,
    relu_of: Option<&'a [f32]>,
    inputs: usize,
    outputs: usize,
    rows: usize,
}

impl FewInputsGradient<'_> {
    /// The delta of output `j` of row `r`, the ReLU's slope applied.
    fn slope(&self, r: usize, j: usize) -> f32 {
        let outputs = self.outputs;
        if !self.relu_of.is_none_or(|y| y[r * outputs + j] > 0.0) {
            return 0.0;
        }
        match self.deltas {
            Deltas::Stored(delta) => delta[r * outputs + j],
            Deltas::OfReader { deltas, transposed } => {
                let readers = deltas.len() / self.rows;
                (0..readers).map(|o| deltas[r * readers + o] * transposed[o * outputs + j]).sum()
            }
        }
    }

    /// The sums of vectors `first..first + C` of the outputs, over every row.
    #[inline(always)]
    fn columns<S: Simd, const C: usize>(
        &self,
        simd: S,
        first: usize,
        weight_gradient: &mut [f32],
        bias_gradient: &mut [f32],
    ) {
        let (inputs, outputs) = (self.inputs, self.outputs);
        let zero = simd.splat_f32s(0.0);
        let (mut bias_sums, mut sums) = ([zero; C], [[zero; C]; FEW_INPUTS]);
        for (r, x) in self.x.chunks_exact(inputs).take(self.rows).enumerate() {
            let mut d: [S::f32s; C] = match self.deltas {
                Deltas::Stored(delta) => {
                    let row = &S::as_simd_f32s(&delta[r * outputs..][..outputs]).0[first..first + C];
                    std::array::from_fn(|c| row[c])
                }
                Deltas::OfReader { deltas, transposed } => {
                    let readers = deltas.len() / self.rows;
                    let mut d = [zero; C];
                    for (o, &slope) in deltas[r * readers..][..readers].iter().enumerate() {
                        let w = &S::as_simd_f32s(&transposed[o * outputs..][..outputs]).0[first..first + C];
                        let slope = simd.splat_f32s(slope);
                        for c in 0..C {
                            d[c] = simd.mul_add_f32s(slope, w[c], d[c]);
                        }
                    }
                    d
                }
            };
            if let Some(y) = self.relu_of {
                let y = &S::as_simd_f32s(&y[r * outputs..][..outputs]).0[first..first + C];
                for c in 0..C {
                    d[c] = simd.select_f32s(simd.greater_than_f32s(y[c], zero), d[c], zero);
                }
            }
            for c in 0..C {
                bias_sums[c] = simd.add_f32s(bias_sums[c], d[c]);
            }
            for (sums, &xk) in sums.iter_mut().zip(x) {
                let xk = simd.splat_f32s(xk);
                for c in 0..C {
                    sums[c] = simd.mul_add_f32s(xk, d[c], sums[c]);
                }
            }
        }
        S::as_mut_simd_f32s(bias_gradient).0[first..first + C].copy_from_slice(&bias_sums);
        for (k, sums) in sums.iter().enumerate().take(inputs) {
            S::as_mut_simd_f32s(&mut weight_gradient[k * outputs..][..outputs]).0[first..first + C]
                .copy_from_slice(sums);
        }
    }
}
