//! A packing under one contact law: state, persistent contact list with
//! history, and the force kernel.
//!
//! The candidate list (pairs within sigma_i + sigma_j + skin) is the contact
//! list: each entry carries the history of its pair, which survives list
//! rebuilds (merged by pair key), is created at 0 when the pair starts to
//! overlap and is dropped when the overlap vanishes.
//!
//! With threads, forces are evaluated in two passes: (1) per pair, geometry +
//! history update + pair force; (2) per particle, a sum over its pairs in
//! pair order. Serially, one fused pass adds each pair force to both
//! particles at once, which sums in the same order: results are
//! bit-identical for any thread count.

use std::sync::Arc;

use rayon::prelude::*;

use crate::error::{CoreError, Result};
use crate::geometry::Metric;
use crate::laws::ContactLaw;
use crate::neighbors::{candidate_pairs, BuildReference};
use crate::state::State;

/// Force on particle i of one pair (the force on j is its opposite) and the
/// signed tangential force ft: the reduced torques are T~_i = T~_j = -ft.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairForce {
    pub fx: f64,
    pub fy: f64,
    pub ft: f64,
}

/// Geometry of an overlapping pair.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// Minimum-image r_i - r_j.
    pub d: [f64; 2],
    pub r: f64,
    /// n = d / r; the tangent is e = (-n_y, n_x).
    pub n: [f64; 2],
    pub delta: f64,
    /// Lattice row of the image used (d = r_i - r_j - ny a2 - nx a1).
    pub ny: f64,
}

/// The geometry of a pair if it overlaps; `reach` = sigma_i + sigma_j.
#[inline(always)]
pub fn contact_geometry(metric: &Metric, qi: &[f64; 3], qj: &[f64; 3], reach: f64) -> Option<ContactGeometry> {
    let (dx, dy, ny) = metric.min_image(qi[0] - qj[0], qi[1] - qj[1]);
    let r2 = dx * dx + dy * dy;
    if r2 >= reach * reach {
        return None;
    }
    let r = r2.sqrt();
    let inv = 1.0 / r;
    Some(ContactGeometry {
        d: [dx, dy],
        r,
        n: [dx * inv, dy * inv],
        delta: reach - r,
        ny,
    })
}

/// Motion since the last evaluation: increments of q per particle and of the strain.
#[derive(Clone, Copy)]
pub struct Motion<'a> {
    pub dq: &'a [[f64; 3]],
    pub dgamma: f64,
}

/// Pairs whose geometry is computed together (see `System::geometry_block`).
pub(crate) const BLOCK: usize = 32;

/// Minimum images, distances and inverse distances of a block of pairs.
pub(crate) struct GeometryBlock {
    dx: [f64; BLOCK],
    dy: [f64; BLOCK],
    ny: [f64; BLOCK],
    r2: [f64; BLOCK],
    r: [f64; BLOCK],
    inv_r: [f64; BLOCK],
}

impl Default for GeometryBlock {
    fn default() -> Self {
        let z = [0.0; BLOCK];
        GeometryBlock {
            dx: z,
            dy: z,
            ny: z,
            r2: z,
            r: z,
            inv_r: z,
        }
    }
}

impl GeometryBlock {
    /// Pair t of the block as `contact_geometry` gives it (None: apart).
    #[inline(always)]
    pub(crate) fn contact(&self, t: usize, reach: f64) -> Option<ContactGeometry> {
        if self.r2[t] >= reach * reach {
            return None;
        }
        let (r, inv) = (self.r[t], self.inv_r[t]);
        Some(ContactGeometry {
            d: [self.dx[t], self.dy[t]],
            r,
            n: [self.dx[t] * inv, self.dy[t] * inv],
            delta: reach - r,
            ny: self.ny[t],
        })
    }
}

/// Chunk size of the parallel passes (large enough to amortize scheduling).
const CHUNK: usize = 128 * BLOCK;
/// Fewer candidate pairs than this run serially even with a thread pool.
pub const PARALLEL_MIN_PAIRS: usize = 4 * CHUNK;

/// max of two squared norms where a NaN wins, so that it is reported.
#[inline]
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Running max of non-negative values that reports any NaN. Plain compares
/// plus a sum (NaN propagates through it) keep hot loops free of per-element
/// NaN logic, whose dependency chain costs more than the loop body.
#[derive(Clone, Copy, Default)]
pub(crate) struct MaxOrNan {
    max: f64,
    sum: f64,
}

impl MaxOrNan {
    #[inline(always)]
    pub(crate) fn add(&mut self, v: f64) {
        if v > self.max {
            self.max = v;
        }
        self.sum += v;
    }
    pub(crate) fn get(self) -> f64 {
        if self.sum.is_nan() {
            f64::NAN
        } else {
            self.max
        }
    }
}

fn max_norm2(f: &[[f64; 3]]) -> f64 {
    let mut m = MaxOrNan::default();
    for x in f {
        m.add(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    }
    m.get()
}

/// More worker threads than this are refused (a pool of 1e5 threads takes
/// minutes to start and buys nothing: the force passes are memory bound).
pub const MAX_THREADS: usize = 256;

/// Options that trade speed for accuracy or resources (not physics).
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Verlet skin of the candidate list, in length units.
    pub skin: f64,
    /// Worker threads for the force passes (1 = serial).
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self { skin: 0.2, threads: 1 }
    }
}

#[derive(Clone)]
pub struct System<L: ContactLaw> {
    pub law: L,
    pub(crate) state: State,
    pub(crate) pairs: Vec<[u32; 2]>,
    /// sigma_i + sigma_j of each pair: read in sequence, not gathered per particle.
    pub(crate) reach: Vec<f64>,
    pub(crate) hist: Vec<L::History>,
    /// Per particle p, adj[adj_ptr[p]..adj_ptr[p+1]] = 2 * pair + (p is the pair's j).
    pub(crate) adj_ptr: Vec<u32>,
    pub(crate) adj: Vec<u32>,
    pub(crate) reference: BuildReference,
    options: Options,
    rc_max: f64,
    /// Image counts (nx, ny) of each particle: unwrapped = q + nx a1 + ny a2,
    /// a2 = (g L, L) with g = gamma - `image_round` (docs/physics.md §2).
    pub(crate) images: Vec<[i64; 2]>,
    /// The integer part of the strain the image counts refer to.
    pub(crate) image_round: f64,
    pub(crate) forces: Vec<[f64; 3]>,
    pub(crate) pair_force: Vec<PairForce>,
    max_force: f64,
    pool: Option<Arc<rayon::ThreadPool>>,
    /// Number of candidate-list builds so far.
    pub rebuilds: u64,
}

impl<L: ContactLaw> System<L> {
    pub fn new(law: L, state: State, options: Options) -> Result<Self> {
        state.validate()?;
        if !(options.skin.is_finite() && options.skin >= 0.0) {
            return Err(CoreError::invalid("skin", "must be a finite non-negative length"));
        }
        if options.threads == 0 || options.threads > MAX_THREADS {
            return Err(CoreError::invalid(
                "threads",
                format!("must be between 1 and {MAX_THREADS}, got {}", options.threads),
            ));
        }
        let rc_max = 2.0 * state.radius.iter().cloned().fold(0.0, f64::max);
        let mut options = options;
        // Candidates must stay within half a box so each has one image.
        options.skin = options.skin.min(0.5 * (0.5 * state.bx.l - rc_max)).max(0.0);
        let pool = if options.threads > 1 {
            let p = rayon::ThreadPoolBuilder::new()
                .num_threads(options.threads)
                .build()
                .map_err(|e| CoreError::invalid("threads", e.to_string()))?;
            Some(Arc::new(p))
        } else {
            None
        };
        let n = state.n();
        let image_round = state.bx.gamma.round();
        let reference = BuildReference::new(&state.q, state.bx.gamma);
        let mut sys = System {
            law,
            state,
            pairs: Vec::new(),
            reach: Vec::new(),
            hist: Vec::new(),
            adj_ptr: vec![0; n + 1],
            adj: Vec::new(),
            reference,
            options,
            rc_max,
            images: vec![[0; 2]; n],
            image_round,
            forces: vec![[0.0; 3]; n],
            pair_force: Vec::new(),
            max_force: 0.0,
            pool,
            rebuilds: 0,
        };
        sys.wrap_into_cell();
        sys.rebuild();
        sys.evaluate(None).map_err(|_| {
            CoreError::invalid(
                "positions",
                "two particles sit on top of each other (their contact normal is undefined)",
            )
        })?;
        Ok(sys)
    }

    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn n(&self) -> usize {
        self.state.n()
    }
    pub fn options(&self) -> Options {
        self.options
    }
    /// Generalized forces (F_x, F_y, T / sigma) at the current state.
    pub fn forces(&self) -> &[[f64; 3]] {
        &self.forces
    }
    /// max_i |f_i| (Euclidean norm of the generalized force of each particle).
    pub fn max_force(&self) -> f64 {
        self.max_force
    }
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }
    pub fn history(&self) -> &[L::History] {
        &self.hist
    }

    /// Rebuild the candidate list, carrying every pair's history over.
    fn rebuild(&mut self) {
        let metric = self.state.bx.metric();
        let new_pairs = candidate_pairs(&self.state.q, &self.state.radius, &metric, self.options.skin);
        let mut new_hist = vec![L::History::default(); new_pairs.len()];
        if L::FRICTIONAL {
            // Both lists are sorted by (i, j): merge.
            let mut k = 0;
            for (p, key) in new_pairs.iter().enumerate() {
                while k < self.pairs.len() && self.pairs[k] < *key {
                    k += 1;
                }
                if k < self.pairs.len() && self.pairs[k] == *key {
                    new_hist[p] = self.hist[k];
                }
            }
        }
        self.reach = new_pairs
            .iter()
            .map(|&[i, j]| self.state.radius[i as usize] + self.state.radius[j as usize])
            .collect();
        self.pairs = new_pairs;
        self.hist = new_hist;
        // per-pair forces are only needed by the parallel path (sized lazily)
        self.pair_force.clear();
        // Per-particle adjacency in pair order: rows come out sorted by partner.
        let n = self.n();
        let mut count = vec![0u32; n + 1];
        for &[i, j] in &self.pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for p in 0..n {
            count[p + 1] += count[p];
        }
        let mut fill = count.clone();
        let mut adj = vec![0u32; 2 * self.pairs.len()];
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            adj[fill[i as usize] as usize] = 2 * k as u32;
            fill[i as usize] += 1;
            adj[fill[j as usize] as usize] = 2 * k as u32 + 1;
            fill[j as usize] += 1;
        }
        self.adj_ptr = count;
        self.adj = adj;
        self.reference = BuildReference::new(&self.state.q, self.state.bx.gamma);
        self.rebuilds += 1;
    }

    /// Geometry of the candidate pairs start..start+len (len <= BLOCK), in two
    /// loops: the minimum images, then the square roots and divisions over
    /// the whole block, a branch-free loop the compiler turns into packed
    /// (two-wide) sqrt and div. The values are those of `contact_geometry`.
    #[inline(always)]
    pub(crate) fn geometry_block(&self, metric: &Metric, start: usize, len: usize, b: &mut GeometryBlock) {
        let q = &self.state.q;
        for t in 0..len {
            let [i, j] = self.pairs[start + t];
            let (qi, qj) = (&q[i as usize], &q[j as usize]);
            let (dx, dy, ny) = metric.min_image(qi[0] - qj[0], qi[1] - qj[1]);
            b.dx[t] = dx;
            b.dy[t] = dy;
            b.ny[t] = ny;
            b.r2[t] = dx * dx + dy * dy;
        }
        for t in 0..len {
            let r = b.r2[t].sqrt();
            b.r[t] = r;
            b.inv_r[t] = 1.0 / r;
        }
    }

    /// History update and force of candidate pair k from its geometry
    /// (None: apart, and its history is dropped).
    #[inline(always)]
    fn pair_force(
        &self,
        metric: &Metric,
        k: usize,
        b: &GeometryBlock,
        t: usize,
        h: &mut L::History,
        motion: Option<Motion>,
    ) -> Option<PairForce> {
        let Some(g) = b.contact(t, self.reach[k]) else {
            L::open(h);
            return None;
        };
        let inv = b.inv_r[t];
        let [i, j] = self.pairs[k];
        let (i, j) = (i as usize, j as usize);
        let fnorm = self.law.normal(g.delta).0;
        let [nx, ny] = g.n;
        if !L::FRICTIONAL {
            return Some(PairForce {
                fx: fnorm * nx,
                fy: fnorm * ny,
                ft: 0.0,
            });
        }
        let (ex, ey) = (-ny, nx);
        let dtau = motion.map(|m| {
            let (a, b) = (&m.dq[i], &m.dq[j]);
            // relative displacement of the image vector: dr_i - dr_j - ny dgamma L e_x
            let ddx = a[0] - b[0] - g.ny * m.dgamma * metric.l;
            let ddy = a[1] - b[1];
            // Tangent at the middle of the step, d_mid = d - dd/2, which makes
            // the history second-order accurate in time. 1/|d_mid| is expanded
            // to first order in dd: its error, O(|dd|^2 / r^2), changes tau by
            // O(dt^3) per step, below the time-discretization error.
            let (mx, my) = (g.d[0] - 0.5 * ddx, g.d[1] - 0.5 * ddy);
            let inv_mid = inv * (1.0 + 0.5 * (g.d[0] * ddx + g.d[1] * ddy) * inv * inv);
            (-my * ddx + mx * ddy) * inv_mid - (a[2] + b[2])
        });
        let ft = self.law.advance(g.delta, fnorm, h, dtau);
        Some(PairForce {
            fx: fnorm * nx + ft * ex,
            fy: fnorm * ny + ft * ey,
            ft,
        })
    }

    /// Pass 1 (parallel path) over a range of pairs starting at `offset`.
    #[inline(never)]
    fn pair_pass(&self, motion: Option<Motion>, offset: usize, hist: &mut [L::History], out: &mut [PairForce]) {
        let metric = self.state.bx.metric();
        let mut b = GeometryBlock::default();
        for (c, (hb, ob)) in hist.chunks_mut(BLOCK).zip(out.chunks_mut(BLOCK)).enumerate() {
            let start = offset + c * BLOCK;
            self.geometry_block(&metric, start, hb.len(), &mut b);
            for (t, (h, pf)) in hb.iter_mut().zip(ob.iter_mut()).enumerate() {
                *pf = self
                    .pair_force(&metric, start + t, &b, t, h, motion)
                    .unwrap_or_default();
            }
        }
    }

    /// The serial path: one pass over the pairs that adds each pair force to
    /// both particles at once. Every particle receives its pair forces in
    /// pair order, exactly as the parallel pass 2 sums them, so the results
    /// are bit-identical to the parallel path's.
    #[inline(never)]
    fn fused_pass(&self, motion: Option<Motion>, hist: &mut [L::History], forces: &mut [[f64; 3]]) -> f64 {
        let metric = self.state.bx.metric();
        forces.fill([0.0; 3]);
        let mut b = GeometryBlock::default();
        for (c, hb) in hist.chunks_mut(BLOCK).enumerate() {
            let start = c * BLOCK;
            self.geometry_block(&metric, start, hb.len(), &mut b);
            for (t, h) in hb.iter_mut().enumerate() {
                let k = start + t;
                let Some(pf) = self.pair_force(&metric, k, &b, t, h, motion) else {
                    continue;
                };
                let [i, j] = self.pairs[k];
                let (fi, fj) = (i as usize, j as usize);
                forces[fi][0] += pf.fx;
                forces[fi][1] += pf.fy;
                forces[fj][0] -= pf.fx;
                forces[fj][1] -= pf.fy;
                if L::FRICTIONAL {
                    forces[fi][2] -= pf.ft;
                    forces[fj][2] -= pf.ft;
                }
            }
        }
        max_norm2(forces)
    }

    /// Pass 2 over a range of particles: sum the pair forces; returns max |f|^2.
    #[inline(never)]
    fn particle_pass(&self, pair_force: &[PairForce], offset: usize, out: &mut [[f64; 3]]) -> f64 {
        for (k, f) in out.iter_mut().enumerate() {
            let p = offset + k;
            let mut acc = [0.0; 3];
            for &a in &self.adj[self.adj_ptr[p] as usize..self.adj_ptr[p + 1] as usize] {
                let pf = &pair_force[(a >> 1) as usize];
                let sign = if a & 1 == 0 { 1.0 } else { -1.0 };
                acc[0] += sign * pf.fx;
                acc[1] += sign * pf.fy;
                if L::FRICTIONAL {
                    acc[2] -= pf.ft;
                }
            }
            *f = acc;
        }
        max_norm2(out)
    }

    /// Evaluate forces at the current positions, advancing every history by
    /// `motion` (None: no motion since the last evaluation). The candidate
    /// list must be current (`displace` sees to it).
    pub fn evaluate(&mut self, motion: Option<Motion>) -> Result<()> {
        let mut hist = std::mem::take(&mut self.hist);
        let mut pf = std::mem::take(&mut self.pair_force);
        let mut forces = std::mem::take(&mut self.forces);
        let fmax2 = {
            let this = &*self;
            match &this.pool {
                // small scenes: threads cost more than they bring
                Some(pool) if hist.len() >= PARALLEL_MIN_PAIRS => pool.install(|| {
                    if pf.len() != hist.len() {
                        pf.resize(hist.len(), PairForce::default());
                    }
                    hist.par_chunks_mut(CHUNK)
                        .zip(pf.par_chunks_mut(CHUNK))
                        .enumerate()
                        .for_each(|(c, (h, o))| {
                            this.pair_pass(motion, c * CHUNK, h, o);
                        });
                    forces
                        .par_chunks_mut(CHUNK)
                        .enumerate()
                        .map(|(c, o)| this.particle_pass(&pf, c * CHUNK, o))
                        .reduce(|| 0.0, nan_max)
                }),
                _ => this.fused_pass(motion, &mut hist, &mut forces),
            }
        };
        self.hist = hist;
        self.pair_force = pf;
        self.forces = forces;
        self.max_force = fmax2.sqrt();
        if !self.max_force.is_finite() {
            return Err(CoreError::Unstable {
                step: 0,
                message: "forces are not finite (particles on top of each other?)".into(),
            });
        }
        Ok(())
    }

    /// Move by dq (x, y, sigma theta per particle) and change the strain by
    /// dgamma; every contact's history is advanced by the kinematic rule.
    pub fn displace(&mut self, dq: &[[f64; 3]], dgamma: f64) -> Result<()> {
        if dq.len() != self.n() {
            return Err(CoreError::invalid(
                "dq",
                format!("{} increments for {} particles", dq.len(), self.n()),
            ));
        }
        self.state.bx.gamma += dgamma;
        // move, and measure the non-affine displacement since the last list
        // build in the same pass (see BuildReference::still_valid)
        let reference = &self.reference;
        let dg = self.state.bx.gamma - reference.gamma;
        let mut umax2 = MaxOrNan::default();
        for ((q, d), r) in self.state.q.iter_mut().zip(dq).zip(&reference.xy) {
            q[0] += d[0];
            q[1] += d[1];
            q[2] += d[2];
            let (ux, uy) = (q[0] - r[0] - dg * r[1], q[1] - r[1]);
            umax2.add(ux * ux + uy * uy);
        }
        self.after_move(umax2.get().sqrt(), Motion { dq, dgamma })
    }

    /// After positions moved by `motion` (largest non-affine displacement
    /// since the list was built: `umax`): rebuild the list if the skin no
    /// longer covers it, then evaluate forces and advance histories.
    pub(crate) fn after_move(&mut self, umax: f64, motion: Motion) -> Result<()> {
        let dg = self.state.bx.gamma - self.reference.gamma;
        if !self.reference.still_valid(umax, dg, self.options.skin, self.rc_max) {
            self.rebuild();
        }
        // wrapped after the evaluation: the image rows the history rule
        // reads must be those the motion was measured in
        let evaluated = self.evaluate(Some(motion));
        self.wrap_into_cell();
        evaluated
    }

    /// Affine shear step: x_i += dgamma * y_i, gamma += dgamma (docs/physics.md §6).
    pub fn shear(&mut self, dgamma: f64) -> Result<()> {
        if !dgamma.is_finite() {
            return Err(CoreError::invalid("dgamma", "must be finite"));
        }
        let dq: Vec<[f64; 3]> = self.state.q.iter().map(|q| [dgamma * q[1], 0.0, 0.0]).collect();
        self.displace(&dq, dgamma)
    }

    /// Forces after a trial displacement, the state left untouched.
    pub fn trial_forces(&self, dq: &[[f64; 3]], dgamma: f64) -> Result<Vec<[f64; 3]>> {
        let mut probe = self.clone();
        probe.pool = None;
        probe.displace(dq, dgamma)?;
        Ok(probe.forces)
    }

    /// Replace the state's velocities (generalized).
    pub fn set_velocities(&mut self, v: Vec<[f64; 3]>) -> Result<()> {
        if v.len() != self.n() {
            return Err(CoreError::invalid(
                "velocities",
                format!("{} velocities for {} particles", v.len(), self.n()),
            ));
        }
        if !v.iter().all(|p| p.iter().all(|x| x.is_finite())) {
            return Err(CoreError::invalid(
                "velocities",
                "velocities must be finite (found NaN or inf)",
            ));
        }
        self.state.v = v;
        Ok(())
    }
}
