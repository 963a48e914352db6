//! The scene's physics chosen at run time, built into a monomorphized
//! [`System`] behind the object-safe [`DynSystem`]: dispatch happens once per
//! call, never per contact (the hot loops are generic over the law).
//!
//! The builder fills one slot after the other, each slot's file turning a
//! name into a law: normal (laws/normal.rs) -> tangential_stiffness
//! (laws/tangential_stiffness.rs) -> tangential, the friction law
//! (laws/tangential.rs). Combinations:
//! * tangential "none", or mu = 0 with any friction law, is the frictionless
//!   scene ([`frictional`]); the tangential_stiffness slot is then ignored
//!   (any stiffness name is accepted, none is used) and so are kt and
//!   truncate_history;
//! * every other combination of the slots is a valid model; unknown names
//!   are refused with the slot's names.

use crate::error::{CoreError, Result};
use crate::fire::{FireParams, FireState};
use crate::integrate::{Damping, RelaxReport};
use crate::jacobian::{Csr, Linearization, Order};
use crate::laws::normal::NormalVisitor;
use crate::laws::tangential::TangentialVisitor;
use crate::laws::tangential_stiffness::TangentialStiffnessVisitor;
use crate::laws::{
    ContactLaw, Frictional, Frictionless, NormalKind, NormalLaw, TangentialKind, TangentialLaw, TangentialStiffness,
    TangentialStiffnessKind,
};
use crate::observables::ContactRow;
use crate::state::State;
use crate::system::{Motion, Options, System};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelSpec {
    pub normal: NormalKind,
    pub tangential: TangentialKind,
    pub tangential_stiffness: TangentialStiffnessKind,
    pub mu: f64,
    pub kn: f64,
    pub kt: f64,
    pub truncate_history: bool,
}

/// The names of every law, per slot, in the builder's order.
pub fn law_names() -> [(&'static str, Vec<&'static str>); 3] {
    [
        ("normal", NormalKind::ALL.map(NormalKind::name).to_vec()),
        (
            "tangential_stiffness",
            TangentialStiffnessKind::ALL.map(TangentialStiffnessKind::name).to_vec(),
        ),
        ("tangential", TangentialKind::ALL.map(TangentialKind::name).to_vec()),
    ]
}

impl ModelSpec {
    /// The paper's scene: Hertz + Mindlin, smooth law, mu, k_t = 2 k_n / 7.
    pub fn paper(mu: f64) -> Self {
        Self {
            normal: NormalKind::Hertz,
            tangential: TangentialKind::Smooth,
            tangential_stiffness: TangentialStiffnessKind::Mindlin,
            mu,
            kn: 1.0,
            kt: 2.0 / 7.0,
            truncate_history: true,
        }
    }

    /// A model from the laws' names (validated).
    pub fn from_names(
        normal: &str,
        tangential_stiffness: &str,
        tangential: &str,
        mu: f64,
        kn: f64,
        kt: f64,
        truncate_history: bool,
    ) -> Result<Self> {
        let spec = Self {
            normal: normal.parse()?,
            tangential_stiffness: tangential_stiffness.parse()?,
            tangential: tangential.parse()?,
            mu,
            kn,
            kt,
            truncate_history,
        };
        spec.validate()?;
        Ok(spec)
    }

    pub fn validate(&self) -> Result<()> {
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(CoreError::invalid(
                "mu",
                format!("friction coefficient must be finite and >= 0, got {}", self.mu),
            ));
        }
        for (field, k) in [("kn", self.kn), ("kt", self.kt)] {
            if !(k.is_finite() && k > 0.0) {
                return Err(CoreError::invalid(
                    field,
                    format!("must be positive and finite, got {k}"),
                ));
            }
        }
        Ok(())
    }

    pub fn frictional(&self) -> bool {
        frictional(self.tangential, self.mu)
    }
}

/// Whether a scene has friction: not with tangential "none", nor with
/// mu = 0 under any law (then no history is stored, no torque computed).
pub fn frictional(tangential: TangentialKind, mu: f64) -> bool {
    tangential != TangentialKind::None && mu > 0.0
}

/// A [`System`] under any contact law: every call the binding and the tests make.
pub trait DynSystem: Send + Sync {
    fn clone_box(&self) -> Box<dyn DynSystem>;
    fn frictional(&self) -> bool;
    fn n(&self) -> usize;
    fn state(&self) -> &State;
    fn options(&self) -> Options;
    fn rebuilds(&self) -> u64;
    fn pairs(&self) -> &[[u32; 2]];
    fn forces(&self) -> &[[f64; 3]];
    fn max_force(&self) -> f64;
    fn contact_rows(&self) -> Vec<ContactRow>;
    fn evaluate(&mut self, motion: Option<Motion>) -> Result<()>;
    fn images(&self) -> &[[i64; 2]];
    fn unwrapped_positions(&self) -> Vec<[f64; 2]>;
    fn add_images(&mut self, images: &[[i64; 2]]) -> Result<()>;
    fn displace(&mut self, dq: &[[f64; 3]], dgamma: f64) -> Result<()>;
    fn shear(&mut self, dgamma: f64) -> Result<()>;
    fn trial_forces(&self, dq: &[[f64; 3]], dgamma: f64) -> Result<Vec<[f64; 3]>>;
    fn set_velocities(&mut self, v: Vec<[f64; 3]>) -> Result<()>;
    fn set_history(&mut self, contacts: &[(u32, u32, f64)]) -> Result<()>;
    fn restore_history(&mut self, contacts: &[(u32, u32, f64)], sliding: Option<&[bool]>) -> Result<()>;
    fn run_dynamics(&mut self, nsteps: u64, dt: f64, damping: Option<Damping>) -> Result<()>;
    fn fire(&mut self, params: &FireParams) -> Result<RelaxReport>;
    fn fire_resume(&mut self, params: &FireParams, resume: Option<FireState>) -> Result<(RelaxReport, FireState)>;
    fn relax_damped(&mut self, tol: f64, max_steps: u64, dt: Option<f64>, damping: Damping) -> Result<RelaxReport>;
    fn stiffness_matrix(&self, order: Order, dynamical: bool) -> Result<Csr>;
    fn stiffness_matrix_with(&self, order: Order, dynamical: bool, linearization: Linearization) -> Result<Csr>;
    fn default_dt(&self, fraction: f64) -> f64;
    fn stress(&self) -> [[f64; 2]; 2];
    fn pressure(&self) -> f64;
    fn particle_pressure(&self) -> Vec<f64>;
    fn contact_numbers(&self) -> Vec<u32>;
    fn sliding_contacts(&self) -> usize;
    fn kinetic_energy(&self) -> f64;
    fn normal_energy(&self) -> f64;
    fn momentum(&self) -> [f64; 2];
}

impl Clone for Box<dyn DynSystem> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// A displacement from outside (the integrators' own are finite by construction).
fn check_motion(dq: &[[f64; 3]], dgamma: f64) -> Result<()> {
    if let Some(k) = dq.iter().position(|r| !r.iter().all(|x| x.is_finite())) {
        return Err(CoreError::invalid(
            "dq",
            format!("displacement {:?} of particle {k} is not finite", dq[k]),
        ));
    }
    if !dgamma.is_finite() {
        return Err(CoreError::invalid("dgamma", format!("must be finite, got {dgamma}")));
    }
    Ok(())
}

impl<L: ContactLaw> DynSystem for System<L> {
    fn clone_box(&self) -> Box<dyn DynSystem> {
        Box::new(self.clone())
    }
    fn frictional(&self) -> bool {
        L::FRICTIONAL
    }
    fn n(&self) -> usize {
        System::n(self)
    }
    fn state(&self) -> &State {
        System::state(self)
    }
    fn options(&self) -> Options {
        System::options(self)
    }
    fn rebuilds(&self) -> u64 {
        self.rebuilds
    }
    fn pairs(&self) -> &[[u32; 2]] {
        System::pairs(self)
    }
    fn forces(&self) -> &[[f64; 3]] {
        System::forces(self)
    }
    fn max_force(&self) -> f64 {
        System::max_force(self)
    }
    fn contact_rows(&self) -> Vec<ContactRow> {
        System::contact_rows(self)
    }
    fn evaluate(&mut self, motion: Option<Motion>) -> Result<()> {
        System::evaluate(self, motion)
    }
    fn images(&self) -> &[[i64; 2]] {
        System::images(self)
    }
    fn unwrapped_positions(&self) -> Vec<[f64; 2]> {
        System::unwrapped_positions(self)
    }
    fn add_images(&mut self, images: &[[i64; 2]]) -> Result<()> {
        System::add_images(self, images)
    }
    fn displace(&mut self, dq: &[[f64; 3]], dgamma: f64) -> Result<()> {
        check_motion(dq, dgamma)?;
        System::displace(self, dq, dgamma)
    }
    fn shear(&mut self, dgamma: f64) -> Result<()> {
        System::shear(self, dgamma)
    }
    fn trial_forces(&self, dq: &[[f64; 3]], dgamma: f64) -> Result<Vec<[f64; 3]>> {
        check_motion(dq, dgamma)?;
        System::trial_forces(self, dq, dgamma)
    }
    fn set_velocities(&mut self, v: Vec<[f64; 3]>) -> Result<()> {
        System::set_velocities(self, v)
    }
    fn set_history(&mut self, contacts: &[(u32, u32, f64)]) -> Result<()> {
        System::set_history(self, contacts)
    }
    fn restore_history(&mut self, contacts: &[(u32, u32, f64)], sliding: Option<&[bool]>) -> Result<()> {
        System::restore_history(self, contacts, sliding)
    }
    fn run_dynamics(&mut self, nsteps: u64, dt: f64, damping: Option<Damping>) -> Result<()> {
        System::run_dynamics(self, nsteps, dt, damping)
    }
    fn fire(&mut self, params: &FireParams) -> Result<RelaxReport> {
        System::fire(self, params)
    }
    fn fire_resume(&mut self, params: &FireParams, resume: Option<FireState>) -> Result<(RelaxReport, FireState)> {
        System::fire_resume(self, params, resume)
    }
    fn relax_damped(&mut self, tol: f64, max_steps: u64, dt: Option<f64>, damping: Damping) -> Result<RelaxReport> {
        System::relax_damped(self, tol, max_steps, dt, damping)
    }
    fn stiffness_matrix(&self, order: Order, dynamical: bool) -> Result<Csr> {
        System::stiffness_matrix(self, order, dynamical)
    }
    fn stiffness_matrix_with(&self, order: Order, dynamical: bool, linearization: Linearization) -> Result<Csr> {
        System::stiffness_matrix_with(self, order, dynamical, linearization)
    }
    fn default_dt(&self, fraction: f64) -> f64 {
        System::default_dt(self, fraction)
    }
    fn stress(&self) -> [[f64; 2]; 2] {
        System::stress(self)
    }
    fn pressure(&self) -> f64 {
        System::pressure(self)
    }
    fn particle_pressure(&self) -> Vec<f64> {
        System::particle_pressure(self)
    }
    fn contact_numbers(&self) -> Vec<u32> {
        System::contact_numbers(self)
    }
    fn sliding_contacts(&self) -> usize {
        System::sliding_contacts(self)
    }
    fn kinetic_energy(&self) -> f64 {
        System::kinetic_energy(self)
    }
    fn normal_energy(&self) -> f64 {
        System::normal_energy(self)
    }
    fn momentum(&self) -> [f64; 2] {
        System::momentum(self)
    }
}

/// The system of `spec` (validated) over `state`: slot by slot, one generic
/// visitor per slot, ending in one boxed `System<L>`.
pub fn build(spec: &ModelSpec, state: State, options: Options) -> Result<Box<dyn DynSystem>> {
    spec.validate()?;
    spec.normal.visit(spec.kn, NormalSlot { spec, state, options })
}

fn boxed<L: ContactLaw>(law: L, state: State, options: Options) -> Result<Box<dyn DynSystem>> {
    Ok(Box::new(System::new(law, state, options)?))
}

struct NormalSlot<'a> {
    spec: &'a ModelSpec,
    state: State,
    options: Options,
}

impl NormalVisitor for NormalSlot<'_> {
    type Output = Result<Box<dyn DynSystem>>;
    fn visit<N: NormalLaw>(self, normal: N) -> Self::Output {
        if !self.spec.frictional() {
            return boxed(Frictionless { normal }, self.state, self.options);
        }
        let kt = self.spec.kt;
        self.spec
            .tangential_stiffness
            .visit(kt, TangentialStiffnessSlot { normal, up: self })
    }
}

struct TangentialStiffnessSlot<'a, N> {
    normal: N,
    up: NormalSlot<'a>,
}

impl<N: NormalLaw> TangentialStiffnessVisitor for TangentialStiffnessSlot<'_, N> {
    type Output = Result<Box<dyn DynSystem>>;
    fn visit<S: TangentialStiffness>(self, stiffness: S) -> Self::Output {
        let friction = self.up.spec.tangential;
        friction.visit(TangentialSlot {
            normal: self.normal,
            stiffness,
            up: self.up,
        })
    }
}

struct TangentialSlot<'a, N, S> {
    normal: N,
    stiffness: S,
    up: NormalSlot<'a>,
}

impl<N: NormalLaw, S: TangentialStiffness> TangentialVisitor for TangentialSlot<'_, N, S> {
    type Output = Result<Box<dyn DynSystem>>;
    fn visit<F: TangentialLaw>(self, friction: F) -> Self::Output {
        let law = Frictional {
            normal: self.normal,
            tangential_stiffness: self.stiffness,
            tangential: friction,
            mu: self.up.spec.mu,
            truncate_history: self.up.spec.truncate_history,
        };
        boxed(law, self.up.state, self.up.options)
    }
    fn frictionless(self) -> Self::Output {
        // unreachable through `build` (NormalSlot handles "none"), kept total
        boxed(Frictionless { normal: self.normal }, self.up.state, self.up.options)
    }
}
