//! Candidate pairs: an O(N) cell list in lattice coordinates of the sheared
//! box, and the Verlet-skin test that decides when to rebuild it.
//!
//! Cells live in fractional coordinates (s_x, s_y) of the lattice
//! a1 = (L, 0), a2 = (gamma L, L), so the periodic wrap is the plain one at any
//! strain. Two points closer than rc differ by at most rc / L in s_y and by at
//! most sqrt(1 + g^2) rc / L in s_x (g the reduced strain), so cells that wide
//! make the 3 x 3 stencil complete.

use crate::geometry::Metric;

/// Candidate pairs (i < j), sorted by (i, j), with centre distance below
/// sigma_i + sigma_j + skin. Falls back to all pairs when the box holds fewer
/// than 3 cells per direction (a stencil would then visit a cell twice).
pub fn candidate_pairs(q: &[[f64; 3]], radius: &[f64], metric: &Metric, skin: f64) -> Vec<[u32; 2]> {
    let n = q.len();
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let rc = 2.0 * rmax + skin;
    let stretch = (1.0 + metric.gamma_reduced * metric.gamma_reduced).sqrt();
    // Cells at least rc wide, and no more cells than ~2 per particle (a dilute
    // gas in a huge box must not allocate a huge grid; wider cells stay correct).
    let cap = ((2 * n) as f64).sqrt().ceil().max(3.0);
    let ncx = (metric.l / (rc * stretch)).floor().min(cap) as usize;
    let ncy = (metric.l / rc).floor().min(cap) as usize;
    let within = |i: usize, j: usize| -> bool {
        let (dx, dy, _) = metric.min_image(q[i][0] - q[j][0], q[i][1] - q[j][1]);
        let cut = radius[i] + radius[j] + skin;
        dx * dx + dy * dy < cut * cut
    };
    let mut pairs = Vec::new();
    if ncx < 3 || ncy < 3 {
        for i in 0..n {
            for j in i + 1..n {
                if within(i, j) {
                    pairs.push([i as u32, j as u32]);
                }
            }
        }
        return pairs;
    }
    // Counting sort of particles into cells.
    let cell_of = |p: usize| -> (usize, usize) {
        let (sx, sy) = metric.fractional(q[p][0], q[p][1]);
        (
            ((sx * ncx as f64) as usize).min(ncx - 1),
            ((sy * ncy as f64) as usize).min(ncy - 1),
        )
    };
    let ncell = ncx * ncy;
    let mut cell = vec![0u32; n];
    let mut start = vec![0u32; ncell + 1];
    for (p, cell_p) in cell.iter_mut().enumerate() {
        let (cx, cy) = cell_of(p);
        let c = cy * ncx + cx;
        *cell_p = c as u32;
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (p, &cell_p) in cell.iter().enumerate() {
        let c = cell_p as usize;
        members[fill[c] as usize] = p as u32;
        fill[c] += 1;
    }
    pairs.reserve(3 * n);
    let mut partners: Vec<u32> = Vec::with_capacity(32);
    for (i, &cell_i) in cell.iter().enumerate() {
        let c = cell_i as usize;
        let (cx, cy) = (c % ncx, c / ncx);
        partners.clear();
        for oy in [ncy - 1, 0, 1] {
            let y = (cy + oy) % ncy;
            for ox in [ncx - 1, 0, 1] {
                let x = (cx + ox) % ncx;
                let cc = y * ncx + x;
                for &j in &members[start[cc] as usize..start[cc + 1] as usize] {
                    if (j as usize) > i && within(i, j as usize) {
                        partners.push(j);
                    }
                }
            }
        }
        partners.sort_unstable();
        pairs.extend(partners.iter().map(|&j| [i as u32, j]));
    }
    pairs
}

/// Where the list was built: positions and strain, for the skin test.
#[derive(Clone, Debug, Default)]
pub struct BuildReference {
    pub xy: Vec<[f64; 2]>,
    pub gamma: f64,
}

impl BuildReference {
    pub fn new(q: &[[f64; 3]], gamma: f64) -> Self {
        Self {
            xy: q.iter().map(|p| [p[0], p[1]]).collect(),
            gamma,
        }
    }

    /// The list stays complete while no pair distance can have dropped by
    /// `skin`: a pair vector changes by the non-affine displacements
    /// u_i - u_j plus the affine part dgamma * d_y (|d_y| < rc + skin), where
    /// u = r - r_ref - dgamma y_ref e_x and dgamma is the strain since the build.
    /// A NaN displacement is never valid.
    pub fn still_valid(&self, umax: f64, dgamma: f64, skin: f64, rc_max: f64) -> bool {
        2.0 * umax + dgamma.abs() * (rc_max + skin) < skin
    }
}
