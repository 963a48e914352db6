//! Sparse Cholesky factorization A = L L^T of a symmetric positive definite
//! matrix given in CSR (faer), for Newton steps on an energy whose Hessian
//! is symmetric: the frictionless K on its rigid part (granstab.jamming).
//!
//! Both triangles are handed in (the layout the core's K comes in) and
//! checked to agree to rounding; the factorization reads the lower one. The
//! fill-reducing order is AMD, computed once per factorization. A matrix
//! that is not positive definite is reported as such (`Factorization::
//! NotPositiveDefinite`), not regularized: the caller decides what to do.
//! Everything runs sequentially (Par::Seq): the same input gives the same
//! bits on any machine and thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{CoreError, Result};
use crate::sparse_lu::{check_csr, check_rhs};

/// |a_ij - a_ji| above this fraction of max |a| is refused as non-symmetric.
pub const SYMMETRY_TOLERANCE: f64 = 1e-10;

/// The factors L of A = L L^T, ready for repeated solves of A x = b.
pub struct SparseCholesky {
    n: usize,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

/// The outcome of a factorization of a well-formed symmetric matrix.
// one per factorization: the size of the larger variant does not matter
#[allow(clippy::large_enum_variant)]
pub enum Factorization {
    Factors(SparseCholesky),
    /// A pivot was not positive: A is not positive definite (`pivot` is its
    /// index in the fill-reducing order).
    NotPositiveDefinite {
        pivot: usize,
    },
}

/// The lower triangle (row >= column) of a symmetric CSR matrix as CSC
/// arrays, after checking that the pattern and the values are symmetric.
struct Lower {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

fn lower_triangle(n: usize, indptr: &[usize], indices: &[usize], data: &[f64]) -> Result<Lower> {
    let scale = data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let find = |r: usize, c: usize| -> Option<f64> {
        let row = &indices[indptr[r]..indptr[r + 1]];
        row.binary_search(&c).ok().map(|k| data[indptr[r] + k])
    };
    // row r of A (columns c >= r) is column r of the lower triangle of A^T = A
    let (mut col_ptr, mut row_idx, mut values) = (vec![0usize], Vec::new(), Vec::new());
    for r in 0..n {
        for k in indptr[r]..indptr[r + 1] {
            let (c, v) = (indices[k], data[k]);
            let Some(w) = find(c, r) else {
                return Err(CoreError::invalid(
                    "matrix",
                    format!("not symmetric: entry ({r}, {c}) has no mirror ({c}, {r})"),
                ));
            };
            if (v - w).abs() > SYMMETRY_TOLERANCE * scale {
                return Err(CoreError::invalid(
                    "matrix",
                    format!("not symmetric: a[{r}, {c}] = {v:e} but a[{c}, {r}] = {w:e}"),
                ));
            }
            if c >= r {
                row_idx.push(c);
                values.push(v);
            }
        }
        col_ptr.push(row_idx.len());
    }
    Ok(Lower {
        col_ptr,
        row_idx,
        values,
    })
}

impl SparseCholesky {
    /// Factor the symmetric n x n matrix whose CSR arrays (both triangles,
    /// column indices sorted and unique within each row) are given.
    pub fn from_csr<J: Copy + TryInto<usize>>(
        n: usize,
        indptr: &[J],
        indices: &[J],
        data: &[f64],
    ) -> Result<Factorization> {
        let p = check_csr(n, indptr, indices, data)?;
        let lower = lower_triangle(n, &p.indptr, &p.indices, data)?;
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &lower.col_ptr, None, &lower.row_idx);
        let symbolic = factorize_symbolic_cholesky(pattern, Side::Lower, SymmetricOrdering::Amd, Default::default())
            .map_err(|e| CoreError::invalid("matrix", format!("symbolic Cholesky failed: {e:?}")))?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
        let outcome = symbolic.factorize_numeric_llt(
            &mut values,
            SparseColMatRef::new(pattern, &lower.values),
            Side::Lower,
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        );
        match outcome {
            Ok(_) => Ok(Factorization::Factors(SparseCholesky { n, symbolic, values })),
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                Ok(Factorization::NotPositiveDefinite { pivot: index })
            }
        }
    }

    /// Overwrite b, holding `nrhs` right-hand sides of length n one after
    /// the other (column-major n x nrhs), with the solutions of A x = b.
    pub fn solve_in_place(&self, b: &mut [f64], nrhs: usize) -> Result<()> {
        check_rhs(self.n, b, nrhs)?;
        let rhs = MatMut::from_column_major_slice_mut(b, self.n, nrhs);
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(nrhs, Par::Seq));
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut mem),
        );
        if b.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(CoreError::singular(
                "nearly singular: the solution overflowed to inf or NaN",
            ))
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Nonzeros of L (its lower triangle, diagonal included).
    pub fn nnz_factor(&self) -> usize {
        self.values.len()
    }
}
