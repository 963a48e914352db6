//! The `tangential_stiffness` slot: h(delta), the spring constant multiplying
//! the history tau. Without friction (tangential "none") the slot is
//! ignored: any stiffness name is accepted and none is used.

use std::str::FromStr;

use super::{parse_law, TangentialStiffness};
use crate::error::CoreError;

/// Mindlin: h = k_t delta^(1/2).
#[derive(Clone, Copy, Debug)]
pub struct Mindlin {
    pub kt: f64,
}

impl TangentialStiffness for Mindlin {
    const NAME: &'static str = "mindlin";
    const HALF_POWER: i32 = 1;
    fn kt(&self) -> f64 {
        self.kt
    }
    #[inline(always)]
    fn stiffness(&self, delta: f64) -> (f64, f64) {
        let s = delta.sqrt();
        (self.kt * s, 0.5 * self.kt / s)
    }
}

/// Constant tangential stiffness h = k_t (harmonic tangential spring, paper §VIII).
#[derive(Clone, Copy, Debug)]
pub struct ConstantStiffness {
    pub kt: f64,
}

impl TangentialStiffness for ConstantStiffness {
    const NAME: &'static str = "constant";
    const HALF_POWER: i32 = 0;
    fn kt(&self) -> f64 {
        self.kt
    }
    #[inline(always)]
    fn stiffness(&self, _delta: f64) -> (f64, f64) {
        (self.kt, 0.0)
    }
}

/// A tangential stiffness chosen by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentialStiffnessKind {
    Mindlin,
    Constant,
}

/// Receives the concrete stiffness (the builder's next slot).
pub trait TangentialStiffnessVisitor {
    type Output;
    fn visit<S: TangentialStiffness>(self, law: S) -> Self::Output;
}

impl TangentialStiffnessKind {
    pub const ALL: [TangentialStiffnessKind; 2] = [TangentialStiffnessKind::Mindlin, TangentialStiffnessKind::Constant];

    pub fn name(self) -> &'static str {
        match self {
            TangentialStiffnessKind::Mindlin => Mindlin::NAME,
            TangentialStiffnessKind::Constant => ConstantStiffness::NAME,
        }
    }

    /// The stiffness with constant kt, handed to `v`.
    pub fn visit<V: TangentialStiffnessVisitor>(self, kt: f64, v: V) -> V::Output {
        match self {
            TangentialStiffnessKind::Mindlin => v.visit(Mindlin { kt }),
            TangentialStiffnessKind::Constant => v.visit(ConstantStiffness { kt }),
        }
    }
}

impl FromStr for TangentialStiffnessKind {
    type Err = CoreError;
    fn from_str(s: &str) -> Result<Self, CoreError> {
        parse_law("tangential_stiffness", s, &Self::ALL, Self::name)
    }
}
