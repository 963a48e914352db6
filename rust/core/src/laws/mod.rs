//! Contact laws (docs/physics.md §3), one trait per sub-model kind. The force kernel and
//! the Jacobian are generic over [`ContactLaw`], so every combination is
//! compiled into its own loop: a frictionless scene carries a zero-sized
//! history and never evaluates a tangential force or a torque.
//!
//! One file per slot, named as the slot (`ModelSpec`'s fields, Python's
//! `granstab.Model`), in the order the builder (`model.rs`) fills them:
//! [`normal`] (|F_n|(delta)) -> [`tangential_stiffness`] (h(delta)) ->
//! [`tangential`], the friction law (g(s) below the Coulomb cap, or "none").
//! Each file holds its laws, their
//! names (`NAME` constants), the slot's `Kind` enum (`FromStr`, `NAMES`) and
//! the one `match` that turns a kind into a law.
//!
//! Adding a law: implement the slot's trait in the slot's file, add a
//! variant to its `Kind` (name, `ALL`, `visit`), and give it a test (see
//! tests/laws_fd.rs). Nothing else changes: the builder, the binding and
//! Python read the names from the slot.

pub mod normal;
pub mod tangential;
pub mod tangential_stiffness;

pub use normal::{Harmonic, Hertz, NormalKind};
pub use tangential::{Abrupt, Smooth, TangentialKind};
pub use tangential_stiffness::{ConstantStiffness, Mindlin, TangentialStiffnessKind};

/// The kind in `all` whose name is `s`; an unknown name is refused under
/// `field` with the slot's names (every slot's `FromStr`).
pub(crate) fn parse_law<K: Copy>(
    field: &'static str,
    s: &str,
    all: &[K],
    name: fn(K) -> &'static str,
) -> Result<K, crate::error::CoreError> {
    all.iter().copied().find(|&k| name(k) == s).ok_or_else(|| {
        let names: Vec<&str> = all.iter().map(|&k| name(k)).collect();
        crate::error::CoreError::invalid(field, format!("unknown law {s:?} (use one of {names:?})"))
    })
}

/// Normal force magnitude |F_n|(delta) on a contact of overlap delta > 0.
pub trait NormalLaw: Copy + Send + Sync + 'static {
    /// The name users choose it by.
    const NAME: &'static str;
    /// |F_n| = kn delta^(HALF_POWER / 2).
    const HALF_POWER: i32;
    fn kn(&self) -> f64;
    /// (|F_n|, d|F_n|/d delta).
    fn force(&self, delta: f64) -> (f64, f64);
    /// Elastic energy stored at overlap delta (integral of |F_n|).
    fn energy(&self, delta: f64) -> f64;
}

/// Tangential stiffness h(delta) multiplying the history tau.
pub trait TangentialStiffness: Copy + Send + Sync + 'static {
    /// The name users choose it by.
    const NAME: &'static str;
    /// h = kt delta^(HALF_POWER / 2).
    const HALF_POWER: i32;
    fn kt(&self) -> f64;
    /// (h, dh/d delta).
    fn stiffness(&self, delta: f64) -> (f64, f64);
}

/// The tangential law below the Coulomb cap (|tau| < t*), as
/// F_t = ft e with ft = -h tau g(s), s = |tau| / t*.
/// Above the cap every law saturates at |F_t| = mu |F_n| (done in [`Frictional`]).
pub trait TangentialLaw: Copy + Send + Sync + 'static {
    /// The name users choose it by.
    const NAME: &'static str;
    /// (ft, d ft / d tau, d ft / d delta) for 0 <= s < 1, given the
    /// stiffness h, dh/d delta and ds/d delta at fixed tau.
    fn elastic(&self, tau: f64, s: f64, h: f64, dh: f64, ds_ddelta: f64) -> (f64, f64, f64);
}

/// The tangential response of one contact and its derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TangentialResponse {
    /// Signed tangential force along e on particle i (F_t = ft e).
    pub ft: f64,
    pub dft_dtau: f64,
    pub dft_ddelta: f64,
    /// Coulomb threshold t* = mu |F_n| / h.
    pub tstar: f64,
    /// |tau| >= t*: the contact is at the Coulomb threshold.
    pub sliding: bool,
}

/// Per-contact history of a frictional contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Slip {
    /// Tangential displacement of i relative to j at the contact point (docs/physics.md §3).
    pub tau: f64,
    /// The pair was in contact at the last evaluation (so tau is advanced,
    /// not created).
    pub touching: bool,
    /// The last advance found the contact at the Coulomb threshold (and
    /// truncated tau to t*): sliding by construction, whatever rounding
    /// makes of |tau| / t* afterwards (docs/physics.md §3).
    pub sliding: bool,
}

/// A history read back from a file or a caller within this many ulps of
/// the threshold is taken as sliding: t* written and read again comes back
/// as the truncated value, but |tau| / t* may round to 1 - ulp.
pub const SLIDING_ULPS: f64 = 4.0;

/// A complete contact model: the one type the kernels are generic over.
pub trait ContactLaw: Copy + Send + Sync + 'static {
    /// false: no history is stored, no torque is computed.
    const FRICTIONAL: bool;
    /// Per-pair history: [`Slip`] or `()` (zero-sized: frictionless scenes store nothing).
    type History: Copy + Default + Send + Sync + std::fmt::Debug + 'static;

    /// The normal law (every model has one).
    type Normal: NormalLaw;
    fn normal_law(&self) -> &Self::Normal;

    /// (|F_n|, d|F_n|/d delta) of the normal law.
    #[inline(always)]
    fn normal(&self, delta: f64) -> (f64, f64) {
        self.normal_law().force(delta)
    }
    fn normal_energy(&self, delta: f64) -> f64 {
        self.normal_law().energy(delta)
    }

    /// Advance the history of a contact of overlap delta by the kinematic
    /// increment `dtau` (a contact not touching before is born with tau = 0),
    /// truncate it on slip, and return the tangential force ft. `None`: no
    /// motion since the last evaluation (only births happen). The hot path:
    /// no derivative is computed.
    fn advance(&self, delta: f64, fnorm: f64, hist: &mut Self::History, dtau: Option<f64>) -> f64;
    /// The tangential response at the stored history (no update).
    fn response(&self, delta: f64, fnorm: f64, dfn: f64, hist: &Self::History) -> TangentialResponse;
    /// The pair separated: forget the history.
    fn open(hist: &mut Self::History);
    fn tau(hist: &Self::History) -> f64;
    fn touching(hist: &Self::History) -> bool;
    /// Set the history of a contact of overlap delta. `sliding`: the flag as
    /// stored with tau; None (histories that did not keep it): from |tau| / t*,
    /// within [`SLIDING_ULPS`] of the threshold.
    fn set_tau(&self, hist: &mut Self::History, tau: f64, delta: f64, sliding: Option<bool>);
    /// Friction coefficient (0 for frictionless scenes).
    fn mu(&self) -> f64;
}

/// Frictionless contacts with normal law `N`.
#[derive(Clone, Copy, Debug)]
pub struct Frictionless<N: NormalLaw> {
    pub normal: N,
}

impl<N: NormalLaw> ContactLaw for Frictionless<N> {
    const FRICTIONAL: bool = false;
    type History = ();
    type Normal = N;

    #[inline(always)]
    fn normal_law(&self) -> &N {
        &self.normal
    }
    #[inline(always)]
    fn advance(&self, _: f64, _: f64, _: &mut (), _: Option<f64>) -> f64 {
        0.0
    }
    #[inline(always)]
    fn response(&self, _: f64, _: f64, _: f64, _: &()) -> TangentialResponse {
        TangentialResponse::default()
    }
    #[inline(always)]
    fn open(_: &mut ()) {}
    fn tau(_: &()) -> f64 {
        0.0
    }
    fn touching(_: &()) -> bool {
        false
    }
    fn set_tau(&self, _: &mut (), _: f64, _: f64, _: Option<bool>) {}
    fn mu(&self) -> f64 {
        0.0
    }
}

/// Frictional contacts: normal law `N`, tangential stiffness `S`, tangential (friction) law `F`;
/// the fields are the slots of the model (`ModelSpec`, Python's `granstab.Model`).
#[derive(Clone, Copy, Debug)]
pub struct Frictional<N: NormalLaw, S: TangentialStiffness, F: TangentialLaw> {
    pub normal: N,
    pub tangential_stiffness: S,
    pub tangential: F,
    pub mu: f64,
    /// Truncate the history to |tau| = t* while sliding (docs/physics.md §3 default).
    pub truncate_history: bool,
}

/// delta^(k/2) for the small k that power laws produce. Built from 1/delta
/// and sqrt(delta), which depend on delta alone: the division starts as soon
/// as the overlap is known, in parallel with the normal law's square root.
#[inline(always)]
fn half_power(delta: f64, k: i32) -> f64 {
    match k {
        0 => 1.0,
        -1 => delta.sqrt() / delta,
        -2 => 1.0 / delta,
        -3 => delta.sqrt() / (delta * delta),
        _ => delta.powf(0.5 * k as f64),
    }
}

impl<N: NormalLaw, S: TangentialStiffness, F: TangentialLaw> Frictional<N, S, F> {
    /// s = |tau| / t* = |tau| h / (mu |F_n|), with h / |F_n| = (kt/kn) delta^((b-a)/2)
    /// written from delta alone: no 0/0 as delta -> 0, and no division that
    /// waits for the forces. (t* itself is only formed when needed.)
    #[inline(always)]
    fn slip_per_tau(&self, delta: f64) -> f64 {
        self.tangential_stiffness.kt() / (self.mu * self.normal.kn()) * half_power(delta, S::HALF_POWER - N::HALF_POWER)
    }

    /// The response with derivatives; `flagged`: the history says sliding.
    #[inline(always)]
    fn evaluate(&self, delta: f64, fnorm: f64, dfn: f64, tau: f64, flagged: bool) -> TangentialResponse {
        let (h, dh) = self.tangential_stiffness.stiffness(delta);
        let per_tau = self.slip_per_tau(delta);
        let tstar = 1.0 / per_tau;
        let s = if tau == 0.0 { 0.0 } else { tau.abs() * per_tau };
        if flagged || s >= 1.0 {
            // Saturated: F_t = -mu |F_n| sign(tau) e, independent of tau.
            let sgn = tau.signum();
            TangentialResponse {
                ft: -sgn * self.mu * fnorm,
                dft_dtau: 0.0,
                dft_ddelta: -sgn * self.mu * dfn,
                tstar,
                sliding: true,
            }
        } else {
            // ds/d delta = -s t*'/t* = -s (a - b) / (2 delta)
            let ds = -s * 0.5 * (N::HALF_POWER - S::HALF_POWER) as f64 / delta;
            let (ft, dft_dtau, dft_ddelta) = self.tangential.elastic(tau, s, h, dh, ds);
            TangentialResponse {
                ft,
                dft_dtau,
                dft_ddelta,
                tstar,
                sliding: false,
            }
        }
    }
}

impl<N: NormalLaw, S: TangentialStiffness, F: TangentialLaw> ContactLaw for Frictional<N, S, F> {
    const FRICTIONAL: bool = true;
    type History = Slip;
    type Normal = N;

    #[inline(always)]
    fn normal_law(&self) -> &N {
        &self.normal
    }
    #[inline(always)]
    fn advance(&self, delta: f64, fnorm: f64, hist: &mut Slip, dtau: Option<f64>) -> f64 {
        if !hist.touching {
            *hist = Slip {
                tau: 0.0,
                touching: true,
                sliding: false,
            };
            return 0.0;
        }
        let moved = dtau.is_some();
        hist.tau += dtau.unwrap_or(0.0);
        let tau = hist.tau;
        let per_tau = self.slip_per_tau(delta);
        let s = if tau == 0.0 { 0.0 } else { tau.abs() * per_tau };
        // a motion decides afresh; without one the flag stands (only births happen)
        hist.sliding = s >= 1.0 || (!moved && hist.sliding);
        if hist.sliding {
            if self.truncate_history && moved {
                // Coulomb slip: keep |tau| = t*, so that a reversal unloads at once.
                hist.tau = (1.0 / per_tau).copysign(tau);
            }
            -(self.mu * fnorm).copysign(tau)
        } else {
            let h = self.tangential_stiffness.stiffness(delta).0;
            self.tangential.elastic(tau, s, h, 0.0, 0.0).0
        }
    }
    #[inline(always)]
    fn response(&self, delta: f64, fnorm: f64, dfn: f64, hist: &Slip) -> TangentialResponse {
        if hist.touching {
            self.evaluate(delta, fnorm, dfn, hist.tau, hist.sliding)
        } else {
            self.evaluate(delta, fnorm, dfn, 0.0, false)
        }
    }
    #[inline(always)]
    fn open(hist: &mut Slip) {
        // most candidates were apart already: skip the store
        if hist.touching {
            *hist = Slip::default();
        }
    }
    fn tau(hist: &Slip) -> f64 {
        hist.tau
    }
    fn touching(hist: &Slip) -> bool {
        hist.touching
    }
    fn set_tau(&self, hist: &mut Slip, tau: f64, delta: f64, sliding: Option<bool>) {
        let near_threshold = || tau.abs() * self.slip_per_tau(delta) >= 1.0 - SLIDING_ULPS * f64::EPSILON;
        *hist = Slip {
            tau,
            touching: true,
            sliding: sliding.unwrap_or_else(near_threshold),
        };
    }
    fn mu(&self) -> f64 {
        self.mu
    }
}
