//! The Lees-Edwards box: a square periodic cell of side `l` whose second
//! lattice vector is tilted by the shear strain, a1 = (L, 0), a2 = (gamma L, L).

/// Square periodic box with Lees-Edwards shear strain `gamma` (any real).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeBox {
    pub l: f64,
    pub gamma: f64,
}

impl LeBox {
    pub fn new(l: f64, gamma: f64) -> Self {
        Self { l, gamma }
    }

    /// Image offset of the row above, gamma L reduced modulo L into [-L/2, L/2]:
    /// the lattice is the same for gamma and gamma +- 1, and the reduced offset
    /// keeps the minimum image exact (and precise) at any strain.
    #[inline]
    pub fn reduced_gamma(&self) -> f64 {
        self.gamma - self.gamma.round()
    }

    /// Precomputed constants for the hot loops.
    #[inline]
    pub fn metric(&self) -> Metric {
        let g = self.reduced_gamma();
        Metric {
            l: self.l,
            inv_l: 1.0 / self.l,
            shift: g * self.l,
            gamma_reduced: g,
        }
    }
}

/// Nearest integer (ties either way). `f64::round` is a libm call on the
/// x86-64 baseline (no SSE4.1); adding and removing 1.5 * 2^52 rounds in the
/// FPU instead, exactly for |x| < 2^51, the only range that occurs in practice.
#[inline(always)]
pub fn round_nearest(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    if x.abs() < 2_251_799_813_685_248.0 {
        (x + MAGIC) - MAGIC
    } else {
        x.round()
    }
}

/// What the minimum-image computation needs, precomputed once per pass.
#[derive(Clone, Copy, Debug)]
pub struct Metric {
    pub l: f64,
    pub inv_l: f64,
    /// gamma L reduced into [-L/2, L/2].
    pub shift: f64,
    pub gamma_reduced: f64,
}

impl Metric {
    /// Minimum image of the raw difference (dx, dy) = r_i - r_j (docs/physics.md §2):
    /// returns the image vector and the row index `ny` of the image used
    /// (needed to turn a change of strain into a relative displacement).
    #[inline(always)]
    pub fn min_image(&self, mut dx: f64, mut dy: f64) -> (f64, f64, f64) {
        let ny = round_nearest(dy * self.inv_l);
        dy -= ny * self.l;
        dx -= ny * self.shift;
        dx -= self.l * round_nearest(dx * self.inv_l);
        (dx, dy, ny)
    }

    /// Lattice (fractional) coordinates of a point, wrapped into [0, 1).
    #[inline]
    pub fn fractional(&self, x: f64, y: f64) -> (f64, f64) {
        let sy = y * self.inv_l;
        let sx = (x - self.gamma_reduced * y) * self.inv_l;
        (sx - sx.floor(), sy - sy.floor())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the nearest of all images (n1 a1 + n2 a2), |n| <= 12.
    fn nearest_image(b: &LeBox, dx: f64, dy: f64) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for n2 in -12..=12 {
            for n1 in -12..=12 {
                let x = dx - n1 as f64 * b.l - n2 as f64 * b.gamma * b.l;
                let y = dy - n2 as f64 * b.l;
                let r2 = x * x + y * y;
                if r2 < best.0 {
                    best = (r2, x, y);
                }
            }
        }
        (best.1, best.2)
    }

    #[test]
    fn round_nearest_matches_round_away_from_ties() {
        for &x in &[
            0.0,
            0.49,
            0.51,
            -0.49,
            -0.51,
            1.7,
            -2.3,
            1e10 + 0.3,
            -4e14 - 0.7,
            3e15,
            -1e300,
            7.25,
        ] {
            assert_eq!(round_nearest(x), x.round(), "{x}");
        }
    }

    #[test]
    fn minimum_image_finds_close_images_at_any_strain() {
        // Any image closer than L/2 is unique and must be found, for every strain.
        let l = 10.0;
        for &gamma in &[0.0, 0.3, -0.49, 0.5, 0.51, 1.0, 7.25, -3.7] {
            let b = LeBox::new(l, gamma);
            let m = b.metric();
            let mut s = 12345u64;
            let mut rnd = || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            for _ in 0..2000 {
                // a close pair (|d| < L/2) placed at random lattice images
                let ang = rnd() * std::f64::consts::TAU;
                let r = rnd() * 0.49 * l;
                let (cx, cy) = (r * ang.cos(), r * ang.sin());
                let n1 = (rnd() * 9.0).floor() - 4.0;
                let n2 = (rnd() * 9.0).floor() - 4.0;
                let dx = cx + n1 * l + n2 * gamma * l;
                let dy = cy + n2 * l;
                let (x, y, _) = m.min_image(dx, dy);
                let (bx, by) = nearest_image(&b, dx, dy);
                assert!(
                    (x - cx).abs() < 1e-9 && (y - cy).abs() < 1e-9,
                    "gamma {gamma}: {x},{y} vs {cx},{cy}"
                );
                assert!((x - bx).abs() < 1e-9 && (y - by).abs() < 1e-9);
            }
        }
    }
}
