//! The exact stability matrix K = -df/dq and D = M^-1 K (docs/physics.md §4).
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
//!
//! `Linearization::Paper` is the Appendix's matrix: its tangential
//! displacement is a vector t whose change is the projection
//! dt = (1 - n n^T) dd + (rotations), so an existing t does not turn with
//! the contact and the -(ft/r) n e^T term is absent; every other block is
//! the exact one above (the Appendix's sign rules for the torque blocks are
//! not followed: a uniform translation gives no torque and the two angles
//! enter only through sigma_i theta_i + sigma_j theta_j), with the scene's own
//! masses and I0 in D. At tau = 0 both linearizations are the same matrix.
//!
//! At the cap (s = 1) K is one-sided: a contact flagged sliding (truncated
//! to |tau| = t*) takes the derivative of the saturated force, ft_tau = 0
//! and ft_delta = -sign(tau) mu |F_n|'. For the smooth law both sides agree
//! (its slope vanishes at s = 1); for the abrupt law the elastic side's
//! slope -h is not used. A history handed in within 4 ulps of t* counts as
//! sliding (laws::SLIDING_ULPS).
//!
//! K is the derivative on the branch the contact is on: it holds for
//! perturbations that keep the contact there, |d tau| (and the change of
//! t* with delta) below the distance t* - |tau| to the cap. As mu -> 0+ at
//! tau = 0 that range shrinks with t* = mu |F_n| / h, yet K keeps the full
//! elastic stiffness h: it is the exact derivative at that state, and a
//! perturbation larger than t* slides, with a secant slope below t* h / step
//! (tests/jacobian_extremes.rs checks both sides).

use nalgebra::{Matrix2, RowVector2, Vector2};

use crate::error::{CoreError, Result};
use crate::laws::{ContactLaw, TangentialResponse};
use crate::system::{ContactGeometry, GeometryBlock, System, BLOCK};

/// The derivative of one contact's forces with respect to its pair vector
/// and the two reduced angles.
#[derive(Clone, Copy, Debug)]
pub struct PairDerivative {
    pub a: Matrix2<f64>,
    pub b: Vector2<f64>,
    pub c: RowVector2<f64>,
    pub d: f64,
}

/// Which derivative K is: the exact one of the code's force and history
/// update (default), or the paper's Appendix, where an existing tangential
/// displacement does not turn with the contact (module text).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Linearization {
    #[default]
    Exact,
    Paper,
}

impl std::str::FromStr for Linearization {
    type Err = CoreError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "exact" => Ok(Linearization::Exact),
            "paper" => Ok(Linearization::Paper),
            o => Err(CoreError::invalid(
                "linearization",
                format!("unknown {o:?} (use 'exact' or 'paper')"),
            )),
        }
    }
}

impl PairDerivative {
    /// The exact derivative (TURNS = true) or the paper's, without the
    /// turning of an existing tangential displacement (TURNS = false).
    pub fn new<const TURNS: bool>(g: &ContactGeometry, fnorm: f64, dfn: f64, t: &TangentialResponse) -> Self {
        let n = Vector2::new(g.n[0], g.n[1]);
        let e = Vector2::new(-g.n[1], g.n[0]);
        let mut a = -dfn * n * n.transpose() + (fnorm / g.r + t.dft_dtau) * e * e.transpose()
            - t.dft_ddelta * e * n.transpose();
        if TURNS {
            a -= (t.ft / g.r) * n * e.transpose();
        }
        PairDerivative {
            a,
            b: -t.dft_dtau * e,
            c: (t.dft_ddelta * n - t.dft_dtau * e).transpose(),
            d: t.dft_dtau,
        }
    }

    /// -[[sa A, sb b], [sc c, d]]: every block of K has this shape.
    #[inline(always)]
    fn block(&self, sa: f64, sb: f64, sc: f64) -> Block {
        let (a, b, c, d) = (&self.a, &self.b, &self.c, self.d);
        [
            [-sa * a[(0, 0)], -sa * a[(0, 1)], -sb * b[0]],
            [-sa * a[(1, 0)], -sa * a[(1, 1)], -sb * b[1]],
            [-sc * c[0], -sc * c[1], -d],
        ]
    }

    // The four 3x3 blocks of K (rows/cols x, y, thetatilde).
    pub fn k_ii(&self) -> Block {
        self.block(1.0, 1.0, 1.0)
    }
    pub fn k_ij(&self) -> Block {
        self.block(-1.0, 1.0, -1.0)
    }
    pub fn k_ji(&self) -> Block {
        self.block(-1.0, -1.0, 1.0)
    }
    pub fn k_jj(&self) -> Block {
        self.block(1.0, -1.0, -1.0)
    }
}

/// An empty Vec with room for `len` elements. Large matrices are written
/// once into fresh memory, so first-touch page faults cost as much as the
/// assembly itself: ask Linux for transparent huge pages (512x fewer faults).
fn large_vec<T>(len: usize) -> Vec<T> {
    let v: Vec<T> = Vec::with_capacity(len);
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let bytes = len * std::mem::size_of::<T>();
        if bytes >= 4 << 20 {
            // madvise wants a page-aligned start: advise the whole pages inside
            let start = (v.as_ptr() as usize).next_multiple_of(PAGE);
            let end = (v.as_ptr() as usize + bytes) & !(PAGE - 1);
            // SAFETY: advice on memory this Vec owns; madvise never changes its contents.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    v
}

/// A 3x3 block of K, row-major.
pub type Block = [[f64; 3]; 3];

fn add_block(acc: &mut Block, m: &Block) {
    for (ra, rm) in acc.iter_mut().zip(m) {
        for (x, y) in ra.iter_mut().zip(rm) {
            *x += y;
        }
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
        for (r, row) in m.iter_mut().enumerate() {
            for k in self.indptr[r] as usize..self.indptr[r + 1] as usize {
                row[self.indices[k] as usize] += self.data[k];
            }
        }
        m
    }
}

impl<L: ContactLaw> System<L> {
    /// The derivative of every overlapping pair, and for each candidate pair
    /// its index in that list (u32::MAX when apart). Geometry comes in blocks,
    /// as in the force kernel.
    fn pair_derivatives<const TURNS: bool>(&self) -> (Vec<u32>, Vec<PairDerivative>) {
        let npairs = self.pairs.len();
        let metric = self.state.bx.metric();
        let mut index = large_vec(npairs);
        index.resize(npairs, u32::MAX);
        let mut derivs = large_vec(npairs);
        let mut b = GeometryBlock::default();
        for start in (0..npairs).step_by(BLOCK) {
            let len = BLOCK.min(npairs - start);
            self.geometry_block(&metric, start, len, &mut b);
            for t in 0..len {
                let k = start + t;
                let Some(g) = b.contact(t, self.reach[k]) else { continue };
                let (fnorm, dfn) = self.law.normal(g.delta);
                let tg = if L::FRICTIONAL {
                    self.law.response(g.delta, fnorm, dfn, &self.hist[k])
                } else {
                    TangentialResponse::default()
                };
                index[k] = derivs.len() as u32;
                derivs.push(PairDerivative::new::<TURNS>(&g, fnorm, dfn, &tg));
            }
        }
        (index, derivs)
    }

    /// The 3x3 blocks of particle p's block row, sorted by column particle.
    fn block_row(&self, p: usize, index: &[u32], derivs: &[PairDerivative], row: &mut Vec<(usize, Block)>) {
        row.clear();
        let mut diag: Block = [[0.0; 3]; 3];
        let mut diag_at = None;
        for &a in &self.adj[self.adj_ptr[p] as usize..self.adj_ptr[p + 1] as usize] {
            let k = (a >> 1) as usize;
            let c = index[k];
            if c == u32::MAX {
                continue;
            }
            let dv = &derivs[c as usize];
            let [i, j] = self.pairs[k];
            let (partner, own, cross) = if a & 1 == 0 {
                (j as usize, dv.k_ii(), dv.k_ij())
            } else {
                (i as usize, dv.k_jj(), dv.k_ji())
            };
            add_block(&mut diag, &own);
            if partner > p && diag_at.is_none() {
                diag_at = Some(row.len());
                row.push((p, [[0.0; 3]; 3]));
            }
            row.push((partner, cross));
        }
        let at = diag_at.unwrap_or_else(|| {
            row.push((p, [[0.0; 3]; 3]));
            row.len() - 1
        });
        row[at].1 = diag;
    }

    /// The exact K (or D = M^-1 K with `dynamical`) as CSR in the given order.
    pub fn stiffness_matrix(&self, order: Order, dynamical: bool) -> Result<Csr> {
        self.stiffness_matrix_with(order, dynamical, Linearization::Exact)
    }

    /// K (or D with `dynamical`) of the given linearization as CSR in the given order.
    pub fn stiffness_matrix_with(&self, order: Order, dynamical: bool, linearization: Linearization) -> Result<Csr> {
        match linearization {
            Linearization::Exact => self.assemble::<true>(order, dynamical),
            Linearization::Paper => self.assemble::<false>(order, dynamical),
        }
    }

    /// Assemble K or D in O(contacts), writing the arrays front to back (no
    /// zero-fill pass). Frictionless scenes store no rotational entries
    /// (those rows are empty).
    fn assemble<const TURNS: bool>(&self, order: Order, dynamical: bool) -> Result<Csr> {
        let n = self.n();
        let (index, derivs) = self.pair_derivatives::<TURNS>();
        let dofs: &[usize] = if L::FRICTIONAL { &[0, 1, 2] } else { &[0, 1] };
        let nd = dofs.len();
        let nnz = (n + 2 * derivs.len()) * nd * nd;
        if nnz > i32::MAX as usize {
            return Err(CoreError::invalid("matrix", "more than 2^31 non-zeros"));
        }
        let mut indptr = Vec::with_capacity(3 * n + 1);
        let mut indices = large_vec(nnz);
        let mut data = large_vec(nnz);
        indptr.push(0i32);
        let mut row = Vec::new();
        // one row (particle p, dof a), weighted by 1/M for D
        let emit = |p: usize, a: usize, row: &[(usize, Block)], indices: &mut Vec<i32>, data: &mut Vec<f64>| {
            let w = if dynamical { self.state.inverse_mass(p)[a] } else { 1.0 };
            match order {
                Order::Particle => {
                    for (k, m) in row {
                        let (k, r) = (3 * *k as i32, &m[a]);
                        if L::FRICTIONAL {
                            indices.extend_from_slice(&[k, k + 1, k + 2]);
                            data.extend_from_slice(&[r[0] * w, r[1] * w, r[2] * w]);
                        } else {
                            indices.extend_from_slice(&[k, k + 1]);
                            data.extend_from_slice(&[r[0] * w, r[1] * w]);
                        }
                    }
                }
                Order::Paper => {
                    for b in 0..nd {
                        for (k, m) in row {
                            indices.push((b * n + k) as i32);
                            data.push(m[a][b] * w);
                        }
                    }
                }
            }
        };
        match order {
            Order::Particle => {
                for p in 0..n {
                    self.block_row(p, &index, &derivs, &mut row);
                    for a in 0..3 {
                        if dofs.contains(&a) {
                            emit(p, a, &row, &mut indices, &mut data);
                        }
                        indptr.push(indices.len() as i32);
                    }
                }
            }
            // rows of one particle lie in three places: rebuild its block
            // row once per dof rather than hold all blocks in memory
            Order::Paper => {
                for a in 0..3 {
                    for p in 0..n {
                        if dofs.contains(&a) {
                            self.block_row(p, &index, &derivs, &mut row);
                            emit(p, a, &row, &mut indices, &mut data);
                        }
                        indptr.push(indices.len() as i32);
                    }
                }
            }
        }
        debug_assert_eq!(indices.len(), nnz);
        Ok(Csr {
            nrows: 3 * n,
            indptr,
            indices,
            data,
        })
    }

    /// Upper bound on the largest |eigenvalue| of D (Gershgorin row sums):
    /// omega_max^2 <= this, for choosing stable time steps.
    pub fn omega_max_squared_bound(&self) -> f64 {
        let (index, derivs) = self.pair_derivatives::<true>();
        let mut buf = Vec::new();
        let mut bound: f64 = 0.0;
        for p in 0..self.n() {
            self.block_row(p, &index, &derivs, &mut buf);
            let w = self.state.inverse_mass(p);
            for a in 0..3 {
                let s: f64 = buf.iter().map(|(_, m)| m[a].iter().map(|x| x.abs()).sum::<f64>()).sum();
                bound = bound.max(s * w[a]);
            }
        }
        bound
    }
}
