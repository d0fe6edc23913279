//! The workspace's one unsafe call: gemm's matrix product, behind a signature that checks
//! every shape and bound first, so no caller can make it read or write out of bounds.
#![allow(unsafe_code)]

/// A `rows × cols` matrix in a slice, element `(i, j)` at `i * row_stride + j * col_stride`:
/// a row-major matrix and its transpose are views of the same slice.
#[derive(Clone, Copy, Debug)]
pub struct Matrix<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> Matrix<'a> {
    /// The first `rows × cols` elements of `data`, row by row.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, row_stride: cols, col_stride: 1 }
    }

    /// The transpose, without moving a number.
    pub fn t(self) -> Self {
        Self {
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
            ..self
        }
    }

    fn fits(&self) -> bool {
        if self.rows == 0 || self.cols == 0 {
            return true;
        }
        let last =
            (self.rows - 1).checked_mul(self.row_stride).zip((self.cols - 1).checked_mul(self.col_stride));
        last.and_then(|(a, b)| a.checked_add(b)).is_some_and(|last| last < self.data.len())
    }
}

/// `out = a · b`, or `out += a · b` when `accumulate`, with `out` row-major `a.rows × b.cols`,
/// on the calling thread.
///
/// # Panics
/// If the shapes do not match or a view reaches past its slice.
pub fn multiply(out: &mut [f32], a: Matrix<'_>, b: Matrix<'_>, accumulate: bool) {
    assert_eq!(a.cols, b.rows, "inner dimensions of a product");
    assert_eq!(Some(out.len()), a.rows.checked_mul(b.cols), "size of a product's output");
    assert!(a.fits() && b.fits(), "a matrix view reaches past its data");
    let stride = |s: usize| isize::try_from(s).expect("a stride fits isize");
    // SAFETY: the asserts above keep every element gemm reads (a, b) or writes (out,
    // `a.rows × b.cols`, row stride `b.cols`) inside its slice; the slices do not overlap
    // because `out` is borrowed mutably.
    unsafe {
        gemm::gemm(
            a.rows,
            b.cols,
            a.cols,
            out.as_mut_ptr(),
            1,
            stride(b.cols),
            accumulate,
            a.data.as_ptr(),
            stride(a.col_stride),
            stride(a.row_stride),
            b.data.as_ptr(),
            stride(b.col_stride),
            stride(b.row_stride),
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_of_views_and_transposes() {
        // a = [[1, 2, 3], [4, 5, 6]], b = [[1, 0], [0, 1], [1, 1]].
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut out = vec![0.0; 4];
        multiply(&mut out, Matrix::rows(&a, 2, 3), Matrix::rows(&b, 3, 2), false);
        assert_eq!(out, [4.0, 5.0, 10.0, 11.0]);
        multiply(&mut out, Matrix::rows(&a, 2, 3), Matrix::rows(&b, 3, 2), true);
        assert_eq!(out, [8.0, 10.0, 20.0, 22.0]);
        // aᵀ · a, 3 × 3.
        let mut gram = vec![0.0; 9];
        multiply(&mut gram, Matrix::rows(&a, 2, 3).t(), Matrix::rows(&a, 2, 3), false);
        assert_eq!(gram, [17.0, 22.0, 27.0, 22.0, 29.0, 36.0, 27.0, 36.0, 45.0]);
    }

    #[test]
    #[should_panic(expected = "reaches past")]
    fn a_view_past_its_slice_is_refused() {
        let mut out = vec![0.0; 4];
        multiply(&mut out, Matrix::rows(&[1.0; 3], 2, 2), Matrix::rows(&[1.0; 4], 2, 2), false);
    }
}
