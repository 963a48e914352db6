//! The scene's physics chosen at run time, and the one enum that maps it onto
//! a monomorphized [`System`]: dispatch happens once per call, never per contact.

use crate::error::{CoreError, Result};
use crate::laws::{Abrupt, ConstantStiffness, Frictional, Frictionless, Harmonic, Hertz, Mindlin, Smooth};
use crate::state::State;
use crate::system::{Options, System};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalKind {
    Hertz,
    Harmonic,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentialKind {
    Smooth,
    Abrupt,
    None,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StiffnessKind {
    Mindlin,
    Constant,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelSpec {
    pub normal: NormalKind,
    pub tangential: TangentialKind,
    pub stiffness: StiffnessKind,
    pub mu: f64,
    pub kn: f64,
    pub kt: f64,
    pub truncate: bool,
}

impl ModelSpec {
    /// The paper's scene: Hertz + Mindlin, smooth law, mu, k_t = 2 k_n / 7.
    pub fn paper(mu: f64) -> Self {
        Self {
            normal: NormalKind::Hertz,
            tangential: TangentialKind::Smooth,
            stiffness: StiffnessKind::Mindlin,
            mu,
            kn: 1.0,
            kt: 2.0 / 7.0,
            truncate: true,
        }
    }

    pub fn validate(&self) -> Result<()> {
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(CoreError::invalid(
                "mu",
                format!("friction coefficient must be finite and >= 0, got {}", self.mu),
            ));
        }
        if !(self.kn.is_finite() && self.kn > 0.0) {
            return Err(CoreError::invalid(
                "kn",
                format!("must be positive and finite, got {}", self.kn),
            ));
        }
        if !(self.kt.is_finite() && self.kt > 0.0) {
            return Err(CoreError::invalid(
                "kt",
                format!("must be positive and finite, got {}", self.kt),
            ));
        }
        Ok(())
    }

    /// mu = 0 with any law is the frictionless scene.
    pub fn frictional(&self) -> bool {
        self.tangential != TangentialKind::None && self.mu > 0.0
    }
}

/// A [`System`] under any of the supported contact laws.
#[derive(Clone)]
pub enum AnySystem {
    HertzNone(System<Frictionless<Hertz>>),
    HarmonicNone(System<Frictionless<Harmonic>>),
    HertzMindlinSmooth(System<Frictional<Hertz, Mindlin, Smooth>>),
    HertzMindlinAbrupt(System<Frictional<Hertz, Mindlin, Abrupt>>),
    HertzConstantSmooth(System<Frictional<Hertz, ConstantStiffness, Smooth>>),
    HertzConstantAbrupt(System<Frictional<Hertz, ConstantStiffness, Abrupt>>),
    HarmonicMindlinSmooth(System<Frictional<Harmonic, Mindlin, Smooth>>),
    HarmonicMindlinAbrupt(System<Frictional<Harmonic, Mindlin, Abrupt>>),
    HarmonicConstantSmooth(System<Frictional<Harmonic, ConstantStiffness, Smooth>>),
    HarmonicConstantAbrupt(System<Frictional<Harmonic, ConstantStiffness, Abrupt>>),
}

/// Run `$body` with `$s` bound to the concrete `System` inside an [`AnySystem`].
#[macro_export]
macro_rules! with_system {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            $crate::model::AnySystem::HertzNone($s) => $body,
            $crate::model::AnySystem::HarmonicNone($s) => $body,
            $crate::model::AnySystem::HertzMindlinSmooth($s) => $body,
            $crate::model::AnySystem::HertzMindlinAbrupt($s) => $body,
            $crate::model::AnySystem::HertzConstantSmooth($s) => $body,
            $crate::model::AnySystem::HertzConstantAbrupt($s) => $body,
            $crate::model::AnySystem::HarmonicMindlinSmooth($s) => $body,
            $crate::model::AnySystem::HarmonicMindlinAbrupt($s) => $body,
            $crate::model::AnySystem::HarmonicConstantSmooth($s) => $body,
            $crate::model::AnySystem::HarmonicConstantAbrupt($s) => $body,
        }
    };
}

impl AnySystem {
    pub fn new(spec: &ModelSpec, state: State, options: Options) -> Result<Self> {
        use NormalKind as N;
        use StiffnessKind as S;
        use TangentialKind as T;
        spec.validate()?;
        let (mu, truncate) = (spec.mu, spec.truncate);
        macro_rules! frictional {
            ($variant:ident, $n:expr, $st:expr, $f:expr) => {
                AnySystem::$variant(System::new(
                    Frictional {
                        normal: $n,
                        stiffness: $st,
                        friction: $f,
                        mu,
                        truncate,
                    },
                    state,
                    options,
                )?)
            };
        }
        let (hz, hm) = (Hertz { kn: spec.kn }, Harmonic { kn: spec.kn });
        let (mi, co) = (Mindlin { kt: spec.kt }, ConstantStiffness { kt: spec.kt });
        Ok(
            match (spec.normal, spec.frictional(), spec.stiffness, spec.tangential) {
                (N::Hertz, false, _, _) => {
                    AnySystem::HertzNone(System::new(Frictionless { normal: hz }, state, options)?)
                }
                (N::Harmonic, false, _, _) => {
                    AnySystem::HarmonicNone(System::new(Frictionless { normal: hm }, state, options)?)
                }
                (N::Hertz, true, S::Mindlin, T::Smooth) => frictional!(HertzMindlinSmooth, hz, mi, Smooth),
                (N::Hertz, true, S::Mindlin, _) => frictional!(HertzMindlinAbrupt, hz, mi, Abrupt),
                (N::Hertz, true, S::Constant, T::Smooth) => frictional!(HertzConstantSmooth, hz, co, Smooth),
                (N::Hertz, true, S::Constant, _) => frictional!(HertzConstantAbrupt, hz, co, Abrupt),
                (N::Harmonic, true, S::Mindlin, T::Smooth) => frictional!(HarmonicMindlinSmooth, hm, mi, Smooth),
                (N::Harmonic, true, S::Mindlin, _) => frictional!(HarmonicMindlinAbrupt, hm, mi, Abrupt),
                (N::Harmonic, true, S::Constant, T::Smooth) => frictional!(HarmonicConstantSmooth, hm, co, Smooth),
                (N::Harmonic, true, S::Constant, _) => frictional!(HarmonicConstantAbrupt, hm, co, Abrupt),
            },
        )
    }

    pub fn frictional(&self) -> bool {
        with_system!(self, s => s.is_frictional())
    }
}

impl<L: crate::laws::ContactLaw> System<L> {
    pub fn is_frictional(&self) -> bool {
        L::FRICTIONAL
    }
}
