//! The Lees-Edwards box: a square periodic cell of side `l` whose second
//! lattice vector is tilted by the shear strain, a1 = (L, 0), a2 = (gamma L, L).
//!
//! Rounding: the strain is reduced with `f64::round` (half away from zero:
//! gamma = k + 1/2 reduces to -1/2); image rows in [`Metric::min_image`] use
//! [`round_nearest`]. Python reads both through the binding (granstab.Box),
//! never re-implements them.

use crate::error::{CoreError, Result};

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

    /// The box refused unless its side is positive and finite and the strain finite.
    pub fn checked(l: f64, gamma: f64) -> Result<Self> {
        if !(l.is_finite() && l > 0.0) {
            return Err(CoreError::invalid(
                "box_side",
                format!("box side must be positive and finite, got {l}"),
            ));
        }
        if !gamma.is_finite() {
            return Err(CoreError::invalid(
                "gamma",
                format!("strain must be finite, got {gamma}"),
            ));
        }
        Ok(Self { l, gamma })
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

    /// The point (x, y) wrapped into the primary cell [0, L)^2 (Lees-Edwards:
    /// crossing the y face shifts x by the reduced offset), and its image
    /// counts (nx, ny): (x, y) = wrapped + nx a1 + ny a2' with a1 = (L, 0),
    /// a2' = (g L, L), g = gamma reduced (see [`LeBox::reduced_gamma`]).
    #[inline]
    pub fn wrap(&self, x: f64, y: f64) -> ([f64; 2], [f64; 2]) {
        let (wy, ny) = self.wrap_1d(y);
        let (wx, nx) = self.wrap_1d(x - ny * self.shift);
        ([wx, wy], [nx, ny])
    }

    /// The inverse of [`Metric::wrap`].
    #[inline]
    pub fn unwrap(&self, w: [f64; 2], images: [f64; 2]) -> [f64; 2] {
        [
            w[0] + images[0] * self.l + images[1] * self.shift,
            w[1] + images[1] * self.l,
        ]
    }

    /// u - k L in [0, L) with k an integer (rounding at the faces corrected).
    #[inline]
    fn wrap_1d(&self, u: f64) -> (f64, f64) {
        let mut k = (u * self.inv_l).floor();
        let mut w = u - k * self.l;
        if w < 0.0 {
            w += self.l;
            k -= 1.0;
        }
        if w >= self.l {
            w -= self.l;
            k += 1.0;
        }
        // -tiny + L rounds to L: the face belongs to the next cell
        if w >= self.l {
            w = 0.0;
            k += 1.0;
        }
        (w, k)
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
    fn wrap_lands_in_the_cell_and_unwraps_back() {
        let l = 7.0;
        for &gamma in &[0.0, 0.5, -0.5, 1.5, 0.3, 1e6 + 0.25] {
            let m = LeBox::new(l, gamma).metric();
            for &(x, y) in &[
                (0.0, 0.0),
                (-1e-17, -1e-17),
                (7.0, 7.0),
                (-30.2, 45.9),
                (1e5, -1e5),
                (3.5, 13.99),
            ] {
                let (w, img) = m.wrap(x, y);
                assert!((0.0..l).contains(&w[0]) && (0.0..l).contains(&w[1]), "{x},{y} -> {w:?}");
                assert!(img.iter().all(|k| k.fract() == 0.0));
                let back = m.unwrap(w, img);
                let tol = 4.0 * f64::EPSILON * (x.abs() + y.abs() + l);
                assert!(
                    (back[0] - x).abs() <= tol && (back[1] - y).abs() <= tol,
                    "{x},{y} -> {back:?}"
                );
                // the wrapped point is an image of the original: min_image of the difference is 0
                let (dx, dy, _) = m.min_image(x - w[0], y - w[1]);
                assert!(dx.abs() <= tol && dy.abs() <= tol, "{x},{y}: {dx},{dy}");
            }
        }
    }

    #[test]
    fn strain_reduction_rounds_half_away_from_zero() {
        assert_eq!(LeBox::new(1.0, 0.5).reduced_gamma(), -0.5);
        assert_eq!(LeBox::new(1.0, -0.5).reduced_gamma(), 0.5);
        assert_eq!(LeBox::new(1.0, 2.5).reduced_gamma(), -0.5);
        assert!(LeBox::checked(0.0, 0.0).is_err() && LeBox::checked(1.0, f64::NAN).is_err());
    }
}
