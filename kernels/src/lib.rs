//! The dense f32 arithmetic that both sides of the system run on their own weights: the
//! learner's fused trainer (forward, backward, Adam) and the actors' Q-function (greedy
//! actions for one observation or for all of an actor's env copies at once).
//!
//! Its own crate so that the actor, which must not link burn, and the learner use one
//! inference [`Graph`] (layer walk, input scaling, duelling streams), one matrix
//! product and one argmax, and the workspace's only `unsafe` (the call into gemm, in
//! [`multiply`]) stays in one small file behind checked shapes. The [`dot`] product is the
//! actors' (a few observations at a time); the trainer's narrow layers, a minibatch at a
//! time, have their own loops (`learner/src/rows.rs`).

mod graph;
mod matmul;

pub use graph::{Graph, Layer, NARROW, transpose};
pub use matmul::{Matrix, multiply};

/// `a · b` over the shorter of the two, with eight partial sums, which the compiler turns
/// into vector instructions.
#[inline(always)]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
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

/// The index of the largest of `values`, the first of equals (0 for an empty slice): the
/// greedy action of a row of Q-values, for the actors and the learner's targets alike.
#[inline]
pub fn argmax(values: &[f32]) -> usize {
    (1..values.len()).fold(0, |best, a| if values[a] > values[best] { a } else { best })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_takes_the_first_of_equals() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, -1.0]), 1);
        assert_eq!(argmax(&[2.0]), 0);
        assert_eq!(argmax(&[]), 0);
        assert_eq!(argmax(&[-1.0, -0.5, -2.0]), 1);
    }

    #[test]
    fn dot_matches_the_plain_sum_at_every_length_around_the_lane_count() {
        for len in [0, 1, 7, 8, 9, 16, 23, 128] {
            let a: Vec<f32> = (0..len).map(|i| i as f32 * 0.5 - 3.0).collect();
            let b: Vec<f32> = (0..len).map(|i| 1.0 - i as f32 * 0.25).collect();
            let plain: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - plain).abs() <= 1e-4 * plain.abs().max(1.0), "length {len}");
        }
    }
}
