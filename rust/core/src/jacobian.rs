//! The exact stability matrix K = -df/dq and D = M^-1 K (SPEC §4).
//!
//! For a contact with d = r_i - r_j, the force on i is F = |F_n| n + ft e and
//! the reduced torques are T~_i = T~_j = -ft. Under dq the history moves by
//! d tau = e.dd - (dthetatilde_i + dthetatilde_j) (then the slip truncation),
//! n turns by e (e.dd)/r and e by -n (e.dd)/r. Differentiating:
//!   dF/dd            = A = -|F_n|' n n^T + (|F_n|/r) e e^T - ft_delta e n^T
//!                          + ft_tau e e^T - (ft/r) n e^T
//!   dF/dthetatilde   = b = -ft_tau e          (for i and for j alike)
//!   dT~/dd           = c = ft_delta n^T - ft_tau e^T
//!   dT~/dthetatilde  = d =  ft_tau
//! and K_ii = -[[A, b], [c, d]], K_ij = -[[-A, b], [-c, d]],
//!     K_ji = -[[-A, -b], [c, d]], K_jj = -[[A, -b], [-c, d]].
//! The term -(ft/r) n e^T is the turning of the tangent that the paper's
//! Appendix drops; it is the only non-symmetric piece for a linear spring.

use nalgebra::{Matrix2, Matrix3, RowVector2, Vector2};

use crate::error::{CoreError, Result};
use crate::laws::{ContactLaw, Tangential};
use crate::system::{ContactGeometry, System};

/// The derivative of one contact's forces with respect to its pair vector
/// and the two reduced angles.
#[derive(Clone, Copy, Debug)]
pub struct PairDerivative {
    pub a: Matrix2<f64>,
    pub b: Vector2<f64>,
    pub c: RowVector2<f64>,
    pub d: f64,
}

impl PairDerivative {
    pub fn new(g: &ContactGeometry, fnorm: f64, dfn: f64, t: &Tangential) -> Self {
        let n = Vector2::new(g.n[0], g.n[1]);
        let e = Vector2::new(-g.n[1], g.n[0]);
        let a = -dfn * n * n.transpose() + (fnorm / g.r + t.dft_dtau) * e * e.transpose()
            - t.dft_ddelta * e * n.transpose()
            - (t.ft / g.r) * n * e.transpose();
        PairDerivative { a, b: -t.dft_dtau * e, c: (t.dft_ddelta * n - t.dft_dtau * e).transpose(), d: t.dft_dtau }
    }

    fn block(a: Matrix2<f64>, b: Vector2<f64>, c: RowVector2<f64>, d: f64) -> Matrix3<f64> {
        Matrix3::new(a[(0, 0)], a[(0, 1)], b[0], a[(1, 0)], a[(1, 1)], b[1], c[0], c[1], d)
    }

    /// [K_ii, K_ij, K_ji, K_jj] (3 x 3 each, rows/cols x, y, thetatilde).
    pub fn stiffness_blocks(&self) -> [Matrix3<f64>; 4] {
        let (a, b, c, d) = (self.a, self.b, self.c, self.d);
        [-Self::block(a, b, c, d), -Self::block(-a, b, -c, d), -Self::block(-a, -b, c, d), -Self::block(a, -b, -c, d)]
    }
}

/// Degree-of-freedom order of assembled matrices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// 3 i + a: (x_0, y_0, tt_0, x_1, ...).
    Particle,
    /// a N + i: all x, all y, all thetatilde (the paper's order).
    Paper,
}

/// A compressed sparse row matrix, ready for scipy.sparse.csr_matrix.
#[derive(Clone, Debug)]
pub struct Csr {
    pub nrows: usize,
    pub indptr: Vec<i32>,
    pub indices: Vec<i32>,
    pub data: Vec<f64>,
}

impl Csr {
    /// Dense copy (for tests and small systems).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let mut m = vec![vec![0.0; self.nrows]; self.nrows];
        for r in 0..self.nrows {
            for k in self.indptr[r] as usize..self.indptr[r + 1] as usize {
                m[r][self.indices[k] as usize] += self.data[k];
            }
        }
        m
    }
}

impl<L: ContactLaw> System<L> {
    /// Derivative of every overlapping pair (index-aligned with `pairs`).
    fn pair_derivatives(&self) -> Vec<Option<PairDerivative>> {
        let mut out = vec![None; self.pairs.len()];
        // contacts are visited in pair order, so a forward scan finds each one
        let mut k = 0;
        let pairs = &self.pairs;
        self.for_each_contact(|i, j, g, fnorm, dfn, _, t| {
            while pairs[k] != [i as u32, j as u32] {
                k += 1;
            }
            out[k] = Some(PairDerivative::new(g, fnorm, dfn, &t));
        });
        out
    }

    /// The 3x3 blocks of particle p's block row, sorted by column particle.
    fn block_row(&self, p: usize, derivs: &[Option<PairDerivative>], row: &mut Vec<(usize, Matrix3<f64>)>) {
        row.clear();
        let mut diag = Matrix3::zeros();
        let mut diag_at = None;
        for &a in &self.adj[self.adj_ptr[p] as usize..self.adj_ptr[p + 1] as usize] {
            let k = (a >> 1) as usize;
            let Some(dv) = &derivs[k] else { continue };
            let [i, j] = self.pairs[k];
            let blocks = dv.stiffness_blocks();
            let (partner, own, cross) = if a & 1 == 0 { (j as usize, blocks[0], blocks[1]) } else { (i as usize, blocks[3], blocks[2]) };
            diag += own;
            if partner > p && diag_at.is_none() {
                diag_at = Some(row.len());
                row.push((p, Matrix3::zeros()));
            }
            row.push((partner, cross));
        }
        let at = diag_at.unwrap_or_else(|| {
            row.push((p, Matrix3::zeros()));
            row.len() - 1
        });
        row[at].1 = diag;
    }

    /// Assemble K (or D = M^-1 K with `dynamical`) as CSR in the given order.
    /// Frictionless scenes store no rotational entries (those rows are empty).
    pub fn stiffness_matrix(&self, order: Order, dynamical: bool) -> Result<Csr> {
        let n = self.n();
        let derivs = self.pair_derivatives();
        let dofs: &[usize] = if L::FRICTIONAL { &[0, 1, 2] } else { &[0, 1] };
        let nd = dofs.len();
        let mut rows: Vec<Vec<(usize, Matrix3<f64>)>> = Vec::with_capacity(n);
        let mut buf = Vec::new();
        for p in 0..n {
            self.block_row(p, &derivs, &mut buf);
            if dynamical {
                let w = self.state.inverse_mass(p);
                for (_, m) in buf.iter_mut() {
                    for a in 0..3 {
                        for b in 0..3 {
                            m[(a, b)] *= w[a];
                        }
                    }
                }
            }
            rows.push(buf.clone());
        }
        let nnz: usize = rows.iter().map(|r| r.len() * nd * nd).sum();
        if nnz > i32::MAX as usize {
            return Err(CoreError::invalid("matrix", "more than 2^31 non-zeros"));
        }
        let mut indptr = Vec::with_capacity(3 * n + 1);
        let mut indices = Vec::with_capacity(nnz);
        let mut data = Vec::with_capacity(nnz);
        indptr.push(0i32);
        let emit_row = |p: usize, a: usize, indptr: &mut Vec<i32>, indices: &mut Vec<i32>, data: &mut Vec<f64>| {
            if dofs.contains(&a) {
                match order {
                    Order::Particle => {
                        for (k, m) in &rows[p] {
                            for &b in dofs {
                                indices.push((3 * k + b) as i32);
                                data.push(m[(a, b)]);
                            }
                        }
                    }
                    Order::Paper => {
                        for &b in dofs {
                            for (k, m) in &rows[p] {
                                indices.push((b * n + k) as i32);
                                data.push(m[(a, b)]);
                            }
                        }
                    }
                }
            }
            indptr.push(indices.len() as i32);
        };
        match order {
            Order::Particle => (0..n).for_each(|p| (0..3).for_each(|a| emit_row(p, a, &mut indptr, &mut indices, &mut data))),
            Order::Paper => (0..3).for_each(|a| (0..n).for_each(|p| emit_row(p, a, &mut indptr, &mut indices, &mut data))),
        }
        Ok(Csr { nrows: 3 * n, indptr, indices, data })
    }

    /// Upper bound on the largest |eigenvalue| of D (Gershgorin row sums):
    /// omega_max^2 <= this, for choosing stable time steps.
    pub fn omega_max_squared_bound(&self) -> f64 {
        let derivs = self.pair_derivatives();
        let mut buf = Vec::new();
        let mut bound: f64 = 0.0;
        for p in 0..self.n() {
            self.block_row(p, &derivs, &mut buf);
            let w = self.state.inverse_mass(p);
            for a in 0..3 {
                let s: f64 = buf.iter().map(|(_, m)| (0..3).map(|b| m[(a, b)].abs()).sum::<f64>()).sum();
                bound = bound.max(s * w[a]);
            }
        }
        bound
    }
}
