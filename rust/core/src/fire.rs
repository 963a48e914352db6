//! FIRE 2.0 (Guenole et al. 2020) as an explicit state with `step()`: the
//! parameters ([`FireParams`], defaults from `Default`, which the binding
//! exports to Python) and the state between steps ([`FireState`]).

use crate::error::Result;
use crate::integrate::{check_positive, RelaxReport, FIRE_DT_FRACTION};
use crate::laws::ContactLaw;
use crate::system::System;

/// FIRE 2.0 parameters (Guenole et al. 2020, Table 1 defaults).
#[derive(Clone, Copy, Debug)]
pub struct FireParams {
    /// Initial time step; None = FIRE_DT_FRACTION * 2 / omega_max.
    pub dt: Option<f64>,
    pub dt_max_factor: f64,
    pub dt_min_factor: f64,
    pub n_delay: u64,
    pub f_inc: f64,
    pub f_dec: f64,
    pub alpha0: f64,
    pub f_alpha: f64,
    /// Largest displacement of a particle in one step (length units).
    pub max_step: f64,
    /// abc-FIRE correction (Echeverri Restrepo & Andric 2023): v /= 1 - (1 - alpha)^k.
    pub abc: bool,
    /// Converged when max_i |f_i| < tol.
    pub tol: f64,
    pub max_iter: u64,
}

impl Default for FireParams {
    fn default() -> Self {
        Self {
            dt: None,
            dt_max_factor: 10.0,
            dt_min_factor: 0.02,
            n_delay: 20,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha0: 0.25,
            f_alpha: 0.99,
            max_step: 0.05,
            abc: false,
            tol: 1e-13,
            max_iter: 1_000_000,
        }
    }
}

/// The evolving state of a FIRE minimization (velocities live in the system).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FireState {
    pub dt: f64,
    pub dt_max: f64,
    pub dt_min: f64,
    pub alpha: f64,
    /// Steps since the power was last non-positive.
    pub since_negative: u64,
    /// Steps taken.
    pub iterations: u64,
}

impl FireState {
    /// The state at the start, for a first step dt0.
    pub fn new(params: &FireParams, dt0: f64) -> Self {
        FireState {
            dt: dt0,
            dt_max: params.dt_max_factor * dt0,
            dt_min: params.dt_min_factor * dt0,
            alpha: params.alpha0,
            since_negative: 0,
            iterations: 0,
        }
    }

    /// One step: adapt dt and alpha to the power P = F.v (on P <= 0: half a
    /// step back, carrying the history along, and v = 0), then kick, mix and
    /// drift. `inverse_mass` and the scratch `dq` are per particle.
    pub fn step<L: ContactLaw>(
        &mut self,
        sys: &mut System<L>,
        params: &FireParams,
        inverse_mass: &[[f64; 3]],
        dq: &mut [[f64; 3]],
    ) -> Result<()> {
        self.iterations += 1;
        let it = self.iterations;
        // Fixed-order reductions: runs are reproducible.
        let mut power = 0.0;
        for (v, f) in sys.state.v.iter().zip(&sys.forces) {
            power += v[0] * f[0] + v[1] * f[1] + v[2] * f[2];
        }
        if power > 0.0 {
            self.since_negative += 1;
            if self.since_negative > params.n_delay {
                self.dt = (self.dt * params.f_inc).min(self.dt_max);
                self.alpha *= params.f_alpha;
            }
        } else {
            self.since_negative = 0;
            if it > params.n_delay {
                self.dt = (self.dt * params.f_dec).max(self.dt_min);
                self.alpha = params.alpha0;
            }
            let dt = self.dt;
            for (d, v) in dq.iter_mut().zip(&sys.state.v) {
                *d = [-0.5 * dt * v[0], -0.5 * dt * v[1], -0.5 * dt * v[2]];
            }
            System::<L>::with_step(it, sys.displace(dq, 0.0))?;
            for v in sys.state.v.iter_mut() {
                *v = [0.0; 3];
            }
        }
        self.kick_mix_drift(sys, params, inverse_mass, dq)
    }

    /// Semi-implicit Euler: kick, mix (abc-corrected if asked), drift.
    fn kick_mix_drift<L: ContactLaw>(
        &self,
        sys: &mut System<L>,
        params: &FireParams,
        inverse_mass: &[[f64; 3]],
        dq: &mut [[f64; 3]],
    ) -> Result<()> {
        let (dt, alpha) = (self.dt, self.alpha);
        for ((v, f), w) in sys.state.v.iter_mut().zip(&sys.forces).zip(inverse_mass) {
            for a in 0..3 {
                v[a] += dt * f[a] * w[a];
            }
        }
        let (mut vv, mut ff) = (0.0, 0.0);
        for (v, f) in sys.state.v.iter().zip(&sys.forces) {
            vv += v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            ff += f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
        }
        let mut c_v = 1.0 - alpha;
        let mut c_f = if ff > 0.0 { alpha * (vv / ff).sqrt() } else { 0.0 };
        if params.abc {
            // k = steps since the last restart, counting this one
            let k = (self.since_negative + 1).min(i32::MAX as u64) as i32;
            let abc = 1.0 - (1.0 - alpha).powi(k);
            c_v /= abc;
            c_f /= abc;
        }
        let mut vmax2: f64 = 0.0;
        for (v, f) in sys.state.v.iter_mut().zip(&sys.forces) {
            for a in 0..3 {
                v[a] = c_v * v[a] + c_f * f[a];
            }
            vmax2 = vmax2.max(v[0] * v[0] + v[1] * v[1]);
        }
        let step_dt = if dt * vmax2.sqrt() > params.max_step {
            params.max_step / vmax2.sqrt()
        } else {
            dt
        };
        for (d, v) in dq.iter_mut().zip(&sys.state.v) {
            *d = [step_dt * v[0], step_dt * v[1], step_dt * v[2]];
        }
        System::<L>::with_step(self.iterations, sys.displace(dq, 0.0))
    }
}

impl<L: ContactLaw> System<L> {
    /// FIRE 2.0 with semi-implicit Euler steps, to max_i |f_i| < tol, from
    /// rest and back to rest. Converges on forces (frictional packings have
    /// no energy). The history follows the real displacements, including the
    /// half step back.
    pub fn fire(&mut self, params: &FireParams) -> Result<RelaxReport> {
        for v in self.state.v.iter_mut() {
            *v = [0.0; 3];
        }
        let (report, _) = self.fire_resume(params, None)?;
        for v in self.state.v.iter_mut() {
            *v = [0.0; 3];
        }
        Ok(report)
    }

    /// FIRE from `resume` (the state a previous call returned, the
    /// velocities left as it left them) or, with None, from the start (the
    /// velocities as they are), for at most params.max_iter steps. The
    /// velocities are left as they are at the end, so that a run cut into
    /// pieces takes the same steps as one run.
    pub fn fire_resume(&mut self, params: &FireParams, resume: Option<FireState>) -> Result<(RelaxReport, FireState)> {
        check_positive("tol", params.tol)?;
        check_positive("max_step", params.max_step)?;
        let mut fire = match resume {
            Some(state) => {
                check_positive("dt", state.dt)?;
                state
            }
            None => {
                let dt0 = match params.dt {
                    Some(dt) => {
                        check_positive("dt", dt)?;
                        dt
                    }
                    None => self.default_dt(FIRE_DT_FRACTION),
                };
                FireState::new(params, dt0)
            }
        };
        let inverse_mass: Vec<[f64; 3]> = (0..self.n()).map(|p| self.state.inverse_mass(p)).collect();
        let mut dq = vec![[0.0; 3]; self.n()];
        let start = fire.iterations;
        while self.max_force() >= params.tol {
            if fire.iterations - start >= params.max_iter {
                let report = RelaxReport {
                    converged: false,
                    iterations: fire.iterations - start,
                    max_force: self.max_force(),
                    dt: fire.dt,
                };
                return Ok((report, fire));
            }
            fire.step(self, params, &inverse_mass, &mut dq)?;
        }
        let report = RelaxReport {
            converged: true,
            iterations: fire.iterations - start,
            max_force: self.max_force(),
            dt: fire.dt,
        };
        Ok((report, fire))
    }
}
