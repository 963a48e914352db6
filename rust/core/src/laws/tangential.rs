//! The `tangential` slot, the friction law: g(s) below the Coulomb cap
//! (F_t = -h tau g(s), s = |tau| / t*), or "none" (frictionless: no history,
//! no torque). Above the cap every law saturates at mu |F_n| (laws/mod.rs).

use std::str::FromStr;

use super::{parse_law, TangentialLaw};
use crate::error::CoreError;

/// The paper's smooth law, g(s) = 1 + s - s^2: F_t and dF_t/dtau are
/// continuous at s = 1 where dF_t/dtau = 0.
#[derive(Clone, Copy, Debug)]
pub struct Smooth;

impl TangentialLaw for Smooth {
    const NAME: &'static str = "smooth";
    #[inline(always)]
    fn elastic(&self, tau: f64, s: f64, h: f64, dh: f64, ds_ddelta: f64) -> (f64, f64, f64) {
        let g = 1.0 + s - s * s;
        let ft = -h * tau * g;
        let dft_dtau = -h * (1.0 + 2.0 * s - 3.0 * s * s);
        // d ft/d delta = -h' tau g - h tau g'(s) ds/d delta
        let dft_ddelta = -dh * tau * g - h * tau * (1.0 - 2.0 * s) * ds_ddelta;
        (ft, dft_dtau, dft_ddelta)
    }
}

/// Cundall-Strack: a linear spring capped at mu |F_n| (g = 1 below the cap).
#[derive(Clone, Copy, Debug)]
pub struct Abrupt;

impl TangentialLaw for Abrupt {
    const NAME: &'static str = "abrupt";
    #[inline(always)]
    fn elastic(&self, tau: f64, _s: f64, h: f64, dh: f64, _ds: f64) -> (f64, f64, f64) {
        (-h * tau, -h, -dh * tau)
    }
}

/// A friction law chosen by name; `None` is the frictionless scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentialKind {
    Smooth,
    Abrupt,
    None,
}

/// Receives the concrete friction law, or its absence.
pub trait TangentialVisitor {
    type Output;
    fn visit<F: TangentialLaw>(self, law: F) -> Self::Output;
    fn frictionless(self) -> Self::Output;
}

impl TangentialKind {
    pub const ALL: [TangentialKind; 3] = [TangentialKind::Smooth, TangentialKind::Abrupt, TangentialKind::None];
    pub const NONE_NAME: &'static str = "none";

    pub fn name(self) -> &'static str {
        match self {
            TangentialKind::Smooth => Smooth::NAME,
            TangentialKind::Abrupt => Abrupt::NAME,
            TangentialKind::None => Self::NONE_NAME,
        }
    }

    /// The tangential slope jumps at the cap (to 0 above it), so K there is a
    /// one-sided derivative (tests step around it; see jacobian.rs).
    pub fn jumps_at_cap(self) -> bool {
        self.slope_at_cap() != 0.0
    }

    /// d g(s) s / ds at s = 1 below the cap, per unit h: 0 for a law whose
    /// slope is continuous there.
    fn slope_at_cap(self) -> f64 {
        struct Slope;
        impl TangentialVisitor for Slope {
            type Output = f64;
            fn visit<F: TangentialLaw>(self, law: F) -> f64 {
                // (ft, dft/dtau, ..) at tau = s = 1 with h = 1
                law.elastic(1.0, 1.0, 1.0, 0.0, 0.0).1
            }
            fn frictionless(self) -> f64 {
                0.0
            }
        }
        self.visit(Slope)
    }

    /// The law handed to `v` (`frictionless` for "none").
    pub fn visit<V: TangentialVisitor>(self, v: V) -> V::Output {
        match self {
            TangentialKind::Smooth => v.visit(Smooth),
            TangentialKind::Abrupt => v.visit(Abrupt),
            TangentialKind::None => v.frictionless(),
        }
    }
}

impl FromStr for TangentialKind {
    type Err = CoreError;
    fn from_str(s: &str) -> Result<Self, CoreError> {
        parse_law("tangential", s, &Self::ALL, Self::name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_the_cap_property_follows_the_law() {
        for k in TangentialKind::ALL {
            assert_eq!(k.name().parse::<TangentialKind>().unwrap(), k);
        }
        assert!("cundal".parse::<TangentialKind>().is_err());
        assert!(TangentialKind::Abrupt.jumps_at_cap());
        assert!(!TangentialKind::Smooth.jumps_at_cap() && !TangentialKind::None.jumps_at_cap());
    }
}
