//! Columns of K against difference quotients, entry by entry, with a
//! tolerance from the error model of the quotient actually taken.
//!
//! A quotient with step h over a function whose smallest scale is `len`
//! errs by truncation, (h/len)^p times the stiffness scale of the 3x3 block
//! (p = 2 central, p = 1 one-sided or across a C1 kink), plus rounding,
//! ~8 u |f_row| / h for forces computed to a few ulps. Steps in the
//! generalized coordinates are exact when the coordinate is 0 or the step
//! is a power of two at least its ulp ([`exact_step`]), so no rounding
//! enters through the positions; otherwise the pair vectors' rounding
//! u |q| adds u |q| / h times the block scale.

use granstab_core::{DynSystem, Order};

const U: f64 = f64::EPSILON;

/// Largest power of two <= x.
pub fn pow2_floor(x: f64) -> f64 {
    assert!(x > 0.0 && x.is_finite(), "step scale {x:e}");
    x.log2().floor().exp2()
}

/// The step for a quotient over scale `len` of coordinate value `q`: a
/// power of two, small against `len`, and no smaller than the ulp of q (so
/// q + h is exact). Panics (never skips) when no such step exists.
pub fn exact_step(len: f64, q: f64, p: i32) -> f64 {
    // balance (h/len)^p against u len / h: h ~ len u^(1/(p+1)), kept below len/64
    let want = (len * U.powf(1.0 / (p as f64 + 1.0))).min(len / 64.0);
    let ulp = if q == 0.0 { 0.0 } else { pow2_floor(q.abs()) * U };
    let h = pow2_floor(want.max(ulp));
    assert!(
        h <= len / 16.0,
        "no exact step resolves scale {len:e} at coordinate {q:e}"
    );
    h
}

/// The step for generic positions, where the pair vector carries a rounding
/// error ~u q: h balances truncation (h/len)^p against u q / h.
pub fn rounded_step(len: f64, q: f64, p: i32) -> f64 {
    let want = (len.powi(p) * U * q).powf(1.0 / (p as f64 + 1.0)).min(len / 64.0);
    exact_step(len, q, p).max(pow2_floor(want))
}

/// Forces (and the sliding flags of the contacts) after moving dof by dx.
pub fn probe(sys: &dyn DynSystem, dof: usize, dx: f64) -> (Vec<f64>, Vec<bool>) {
    let mut p = sys.clone_box();
    let mut dq = vec![[0.0; 3]; sys.n()];
    dq[dof / 3][dof % 3] = dx;
    p.displace(&dq, 0.0).expect("finite trial step");
    let f = p.forces().iter().flat_map(|r| r.iter().copied()).collect();
    (f, p.contact_rows().iter().map(|r| r.sliding).collect())
}

/// Which way a quotient looks: both sides, or one (+1 / -1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Side {
    Central,
    OneSided(f64),
}

/// One column of K compared with its quotient.
pub struct Column<'a> {
    pub k: &'a [Vec<f64>],
    pub dof: usize,
    pub h: f64,
    pub side: Side,
    /// Truncation order: 2 for a central quotient of a C2 force, else 1.
    pub order: i32,
    /// Smallest scale the step must resolve (along this coordinate).
    pub len: f64,
    /// Stiffness floor of every block (e.g. the tangential stiffness).
    pub natural: f64,
    /// Absolute rounding of the pair vectors (u times the coordinates), 0
    /// when every step is exact.
    pub geometry_round: f64,
}

impl Column<'_> {
    /// Worst |K - K_fd| / tolerance over the column (<= 1 passes), and the
    /// quotient itself.
    pub fn check(&self, sys: &dyn DynSystem) -> (f64, Vec<f64>) {
        let (fp, fm, width) = match self.side {
            Side::Central => (
                probe(sys, self.dof, self.h).0,
                probe(sys, self.dof, -self.h).0,
                2.0 * self.h,
            ),
            Side::OneSided(dir) => (
                probe(sys, self.dof, dir * self.h).0,
                probe(sys, self.dof, 0.0).0,
                dir * self.h,
            ),
        };
        let mut worst: f64 = 0.0;
        let mut kfd = vec![0.0; fp.len()];
        for row in 0..fp.len() {
            kfd[row] = -(fp[row] - fm[row]) / width;
            let block = block_scale(self.k, row / 3, self.dof / 3).max(self.natural);
            let trunc = (self.h / self.len).powi(self.order) * block;
            let round = (8.0 * U * fp[row].abs().max(fm[row].abs()) + self.geometry_round * block) / self.h;
            let tol = 10.0 * (trunc + round) + 1e-12 * block;
            let err = (kfd[row] - self.k[row][self.dof]).abs();
            let ratio = if err == 0.0 { 0.0 } else { err / tol };
            if ratio > 1.0 {
                eprintln!(
                    "dof {} row {row}: K {:e} fd {:e} tol {tol:e} (h {:e}, len {:e})",
                    self.dof, self.k[row][self.dof], kfd[row], self.h, self.len
                );
            }
            worst = worst.max(ratio);
        }
        (worst, kfd)
    }
}

/// max |K| over the 3x3 block of particles (a, b).
pub fn block_scale(k: &[Vec<f64>], a: usize, b: usize) -> f64 {
    let mut m: f64 = 0.0;
    for row in &k[3 * a..3 * a + 3] {
        for v in &row[3 * b..3 * b + 3] {
            m = m.max(v.abs());
        }
    }
    m
}

pub fn dense_k(sys: &dyn DynSystem) -> Vec<Vec<f64>> {
    sys.stiffness_matrix(Order::Particle, false).unwrap().to_dense()
}
