//! The normal slot: |F_n|(delta) on a contact of overlap delta > 0.

use std::str::FromStr;

use super::{parse_law, NormalLaw};
use crate::error::CoreError;

/// Hertz: |F_n| = k_n delta^(3/2).
#[derive(Clone, Copy, Debug)]
pub struct Hertz {
    pub kn: f64,
}

impl NormalLaw for Hertz {
    const NAME: &'static str = "hertz";
    const HALF_POWER: i32 = 3;
    fn kn(&self) -> f64 {
        self.kn
    }
    #[inline(always)]
    fn force(&self, delta: f64) -> (f64, f64) {
        let s = delta.sqrt();
        (self.kn * delta * s, 1.5 * self.kn * s)
    }
    fn energy(&self, delta: f64) -> f64 {
        0.4 * self.kn * delta * delta * delta.sqrt()
    }
}

/// Harmonic: |F_n| = k_n delta.
#[derive(Clone, Copy, Debug)]
pub struct Harmonic {
    pub kn: f64,
}

impl NormalLaw for Harmonic {
    const NAME: &'static str = "harmonic";
    const HALF_POWER: i32 = 2;
    fn kn(&self) -> f64 {
        self.kn
    }
    #[inline(always)]
    fn force(&self, delta: f64) -> (f64, f64) {
        (self.kn * delta, self.kn)
    }
    fn energy(&self, delta: f64) -> f64 {
        0.5 * self.kn * delta * delta
    }
}

/// A normal law chosen by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalKind {
    Hertz,
    Harmonic,
}

/// Receives the concrete normal law (the builder's next slot).
pub trait NormalVisitor {
    type Output;
    fn visit<N: NormalLaw>(self, law: N) -> Self::Output;
}

impl NormalKind {
    pub const ALL: [NormalKind; 2] = [NormalKind::Hertz, NormalKind::Harmonic];

    pub fn name(self) -> &'static str {
        match self {
            NormalKind::Hertz => Hertz::NAME,
            NormalKind::Harmonic => Harmonic::NAME,
        }
    }

    /// The law with constant kn, handed to `v`.
    pub fn visit<V: NormalVisitor>(self, kn: f64, v: V) -> V::Output {
        match self {
            NormalKind::Hertz => v.visit(Hertz { kn }),
            NormalKind::Harmonic => v.visit(Harmonic { kn }),
        }
    }
}

impl FromStr for NormalKind {
    type Err = CoreError;
    fn from_str(s: &str) -> Result<Self, CoreError> {
        parse_law("normal", s, &Self::ALL, Self::name)
    }
}
