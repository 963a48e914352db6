//! Sparse LU of a square real matrix given in CSR (faer), for many solves of
//! (K - sigma M) x = b: Newton steps and shift-invert eigensolves.
//!
//! The CSR arrays of A are the CSC arrays of A^T, so faer factors A^T as it
//! comes and a transposed solve gives A x = b (no transposed copy of A).
//! Everything runs sequentially (Par::Seq): the same input gives the same
//! bits on any machine thread count.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::perm::{Perm, PermRef};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, simplicial, NumericLu, SymbolicLu};
use faer::sparse::linalg::{amd, qr, LuError};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

use crate::error::{CoreError, Result};

/// The fill-reducing column order of the factorization.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Ordering {
    /// faer's default: COLAMD on the columns of A^T, then faer picks a
    /// supernodal or simplicial kernel from its flop estimate.
    #[default]
    Colamd,
    /// AMD on the pattern of A + A^T (suits structurally symmetric
    /// matrices), with faer's simplicial (left-looking) kernel.
    Amd,
}

impl Ordering {
    /// Every ordering, the default first.
    pub const ALL: [Ordering; 2] = [Ordering::Colamd, Ordering::Amd];

    /// The name users choose it by.
    pub fn name(self) -> &'static str {
        match self {
            Ordering::Colamd => "colamd",
            Ordering::Amd => "amd",
        }
    }

    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|o| o.name() == name).ok_or_else(|| {
            let names = Self::ALL.map(Ordering::name);
            CoreError::invalid("ordering", format!("unknown {name:?} (use one of {names:?})"))
        })
    }
}

// one per factorization: the size of the larger variant does not matter
#[allow(clippy::large_enum_variant)]
enum Factors {
    Faer {
        symbolic: SymbolicLu<usize>,
        numeric: NumericLu<usize, f64>,
    },
    Simplicial {
        lu: simplicial::SimplicialLu<usize, f64>,
        row_perm: Perm<usize>,
        col_perm: Perm<usize>,
    },
}

/// LU factors of a square matrix A, ready for repeated solves of A x = b.
pub struct SparseLu {
    n: usize,
    ordering: Ordering,
    factors: Factors,
    nnz_factors: usize,
    nnz_exact: bool,
}

/// The CSR arrays, checked and converted to faer's index type.
pub(crate) struct Pattern {
    pub(crate) indptr: Vec<usize>,
    pub(crate) indices: Vec<usize>,
}

pub(crate) fn check_csr<J: Copy + TryInto<usize>>(
    n: usize,
    indptr: &[J],
    indices: &[J],
    data: &[f64],
) -> Result<Pattern> {
    if n == 0 {
        return Err(CoreError::invalid("n", "the matrix is empty (n = 0)"));
    }
    if indptr.len() != n + 1 {
        return Err(CoreError::invalid(
            "indptr",
            format!("expected n + 1 = {} entries, got {}", n + 1, indptr.len()),
        ));
    }
    let as_index = |field: &'static str, k: usize, v: J| -> Result<usize> {
        v.try_into()
            .map_err(|_| CoreError::invalid(field, format!("entry {k} is negative or too large")))
    };
    let indptr = indptr
        .iter()
        .enumerate()
        .map(|(k, &v)| as_index("indptr", k, v))
        .collect::<Result<Vec<_>>>()?;
    if indptr[0] != 0 {
        return Err(CoreError::invalid(
            "indptr",
            format!("must start at 0, starts at {}", indptr[0]),
        ));
    }
    if let Some(r) = (0..n).find(|&r| indptr[r + 1] < indptr[r]) {
        return Err(CoreError::invalid(
            "indptr",
            format!("decreases at row {r} ({} then {})", indptr[r], indptr[r + 1]),
        ));
    }
    let nnz = indptr[n];
    if indices.len() != nnz || data.len() != nnz {
        return Err(CoreError::invalid(
            "indices",
            format!(
                "indptr[n] = {nnz}, but indices has {} and data {} entries",
                indices.len(),
                data.len()
            ),
        ));
    }
    let indices = indices
        .iter()
        .enumerate()
        .map(|(k, &v)| as_index("indices", k, v))
        .collect::<Result<Vec<_>>>()?;
    for r in 0..n {
        let row = &indices[indptr[r]..indptr[r + 1]];
        if let Some(&c) = row.iter().find(|&&c| c >= n) {
            return Err(CoreError::invalid(
                "indices",
                format!("row {r} has column {c}, outside 0..{n}"),
            ));
        }
        if let Some(w) = row.windows(2).find(|w| w[1] <= w[0]) {
            let what = if w[0] == w[1] { "a duplicate" } else { "an unsorted" };
            return Err(CoreError::invalid(
                "indices",
                format!("row {r} has {what} column index {} after {}", w[1], w[0]),
            ));
        }
    }
    if let Some(k) = data.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::invalid(
            "data",
            format!("entry {k} is {} (values must be finite)", data[k]),
        ));
    }
    Ok(Pattern { indptr, indices })
}

/// `nrhs` finite right-hand sides of length n, one after the other.
pub(crate) fn check_rhs(n: usize, b: &[f64], nrhs: usize) -> Result<()> {
    if b.len() != n * nrhs {
        return Err(CoreError::invalid(
            "b",
            format!("expected {n} x {nrhs} = {} values, got {}", n * nrhs, b.len()),
        ));
    }
    if let Some(k) = b.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::invalid(
            "b",
            format!("entry {k} is {} (values must be finite)", b[k]),
        ));
    }
    Ok(())
}

fn lu_error(e: LuError) -> CoreError {
    match e {
        LuError::SymbolicSingular { index } => CoreError::singular(format!(
            "structurally singular: no pivot for column {index} of the ordering"
        )),
        LuError::Generic(e) => CoreError::invalid("matrix", format!("factorization failed: {e:?}")),
    }
}

/// nnz of the Cholesky factor of (B Q)^T (B Q), doubled less the diagonal:
/// the static structure that holds L and U of B Q under any row pivoting.
/// faer's supernodal kernel is laid out from it and keeps its exact storage
/// private, so this bound is what can be reported for it.
fn fill_bound(b: SymbolicSparseColMatRef<'_, usize>, col_perm: PermRef<'_, usize>) -> Result<usize> {
    let n = b.ncols();
    // B in row-major order is B^T in column-major order
    let b_rows = b.to_row_major().map_err(|e| lu_error(e.into()))?;
    let bt = b_rows.transpose();
    let (mut etree, mut post, mut counts, mut min_col) =
        (vec![0usize; n], vec![0usize; n], vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::new(StackReq::any_of(&[
        qr::col_etree_scratch::<usize>(n, n),
        qr::postorder_scratch::<usize>(n),
        qr::column_counts_aat_scratch::<usize>(n, n),
    ]));
    let stack = MemStack::new(&mut mem);
    let tree = qr::col_etree(b, Some(col_perm), &mut etree, stack);
    qr::postorder(&mut post, tree, stack);
    qr::column_counts_ata(&mut counts, &mut min_col, bt, Some(col_perm), tree, &post, stack);
    Ok(2 * counts.iter().sum::<usize>() - n)
}

impl SparseLu {
    /// Factor the n x n matrix whose CSR arrays are (indptr, indices, data);
    /// column indices must be sorted and unique within each row.
    pub fn from_csr<J: Copy + TryInto<usize>>(
        n: usize,
        indptr: &[J],
        indices: &[J],
        data: &[f64],
        ordering: Ordering,
    ) -> Result<Self> {
        let p = check_csr(n, indptr, indices, data)?;
        // the CSR of A read as CSC: this is A^T
        let at = SymbolicSparseColMatRef::new_checked(n, n, &p.indptr, None, &p.indices);
        let at_values = SparseColMatRef::new(at, data);
        let (factors, nnz_factors, nnz_exact) = match ordering {
            Ordering::Colamd => {
                let symbolic = factorize_symbolic_lu(at, Default::default()).map_err(|e| lu_error(e.into()))?;
                let mut numeric = NumericLu::new();
                let mut mem =
                    MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()));
                symbolic
                    .factorize_numeric_lu(
                        &mut numeric,
                        at_values,
                        Par::Seq,
                        MemStack::new(&mut mem),
                        Default::default(),
                    )
                    .map_err(lu_error)?;
                let bound = fill_bound(at, symbolic.col_perm())?;
                (Factors::Faer { symbolic, numeric }, bound, false)
            }
            Ordering::Amd => {
                let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
                let mut mem = MemBuffer::new(amd::order_scratch::<usize>(n, p.indices.len()));
                amd::order(&mut fwd, &mut inv, at, Default::default(), MemStack::new(&mut mem))
                    .map_err(|e| lu_error(e.into()))?;
                let col_perm = Perm::new_checked(fwd.into_boxed_slice(), inv.into_boxed_slice(), n);
                let (mut row_fwd, mut row_inv) = (vec![0usize; n], vec![0usize; n]);
                let mut lu = simplicial::SimplicialLu::new();
                let mut mem = MemBuffer::new(simplicial::factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n));
                simplicial::factorize_simplicial_numeric_lu(
                    &mut row_fwd,
                    &mut row_inv,
                    &mut lu,
                    at_values,
                    col_perm.as_ref(),
                    MemStack::new(&mut mem),
                )
                .map_err(lu_error)?;
                let row_perm = Perm::new_checked(row_fwd.into_boxed_slice(), row_inv.into_boxed_slice(), n);
                let nnz = lu.l_factor_unsorted().compute_nnz() + lu.u_factor_unsorted().compute_nnz();
                (Factors::Simplicial { lu, row_perm, col_perm }, nnz, true)
            }
        };
        let lu = SparseLu {
            n,
            ordering,
            factors,
            nnz_factors,
            nnz_exact,
        };
        lu.check_pivots(&p, data)?;
        Ok(lu)
    }

    /// A zero pivot does not stop faer: it leaves inf or NaN in the factors.
    /// Solve A x = A 1 once and refuse the factors if x is not finite.
    fn check_pivots(&self, p: &Pattern, data: &[f64]) -> Result<()> {
        let mut x: Vec<f64> = (0..self.n)
            .map(|r| data[p.indptr[r]..p.indptr[r + 1]].iter().sum())
            .collect();
        self.solve_unchecked(&mut x, 1);
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(CoreError::singular(
                "numerically singular: a pivot of the LU factorization is zero",
            ))
        }
    }

    fn solve_unchecked(&self, b: &mut [f64], nrhs: usize) {
        let rhs = MatMut::from_column_major_slice_mut(b, self.n, nrhs);
        match &self.factors {
            Factors::Faer { symbolic, numeric } => {
                let mut mem = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(nrhs, Par::Seq));
                // `numeric` came from `symbolic.factorize_numeric_lu`, as LuRef requires
                let lu = faer::sparse::linalg::lu::LuRef::new_unchecked(symbolic, numeric);
                lu.solve_transpose_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut mem));
            }
            Factors::Simplicial { lu, row_perm, col_perm } => {
                let mut mem = MemBuffer::new(simplicial::solve_in_place_scratch::<usize, f64>(self.n, nrhs, Par::Seq));
                lu.solve_transpose_in_place_with_conj(
                    row_perm.as_ref(),
                    col_perm.as_ref(),
                    Conj::No,
                    rhs,
                    Par::Seq,
                    MemStack::new(&mut mem),
                );
            }
        }
    }

    /// Overwrite b, holding `nrhs` right-hand sides of length n one after
    /// the other (column-major n x nrhs), with the solutions of A x = b.
    pub fn solve_in_place(&self, b: &mut [f64], nrhs: usize) -> Result<()> {
        check_rhs(self.n, b, nrhs)?;
        self.solve_unchecked(b, nrhs);
        // a tiny pivot can still overflow for some right-hand sides
        if b.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(CoreError::singular(
                "numerically singular: the solution overflowed to inf or NaN",
            ))
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    pub fn ordering(&self) -> Ordering {
        self.ordering
    }

    /// Nonzeros of L and U: exact for `Amd` (`nnz_exact`); for `Colamd` the
    /// static bound that faer's supernodal storage is laid out from (faer
    /// keeps the storage of its factors private).
    pub fn nnz_factors(&self) -> usize {
        self.nnz_factors
    }

    pub fn nnz_exact(&self) -> bool {
        self.nnz_exact
    }
}
