//! Integrators. Each one moves the state through `System::displace`, so the
//! history of every contact follows the integrator's own path. FIRE 2.0
//! lives in fire.rs.

use crate::error::{CoreError, Result};
use crate::laws::ContactLaw;
use crate::system::{MaxOrNan, Motion, System};

/// Fraction of the stability limit 2 / omega_max used by default.
pub const DYNAMICS_DT_FRACTION: f64 = 0.05;
pub const FIRE_DT_FRACTION: f64 = 0.1;

/// A step that moves a particle by more than this fraction of the smallest
/// radius means the time step is far too large: stop before NaNs appear.
const BLOWUP_DISPLACEMENT: f64 = 0.25;

/// Damping rates of the damped dynamics, -m eta v and -I eta_rot omega (docs/physics.md §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Damping {
    pub translation: f64,
    pub rotation: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelaxReport {
    pub converged: bool,
    pub iterations: u64,
    pub max_force: f64,
    pub dt: f64,
}

pub(crate) fn check_positive(field: &'static str, x: f64) -> Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(CoreError::invalid(
            field,
            format!("must be positive and finite, got {x}"),
        ))
    }
}

impl<L: ContactLaw> System<L> {
    /// Default time step: `fraction` of the stability limit 2 / omega_max,
    /// omega_max bounded from above by Gershgorin's theorem on D. Without any
    /// contact, the stiffness of a contact at 1% of the smallest radius.
    pub fn default_dt(&self, fraction: f64) -> f64 {
        let mut w2 = self.omega_max_squared_bound();
        if w2 <= 0.0 {
            let rmin = self.state.radius.iter().cloned().fold(f64::INFINITY, f64::min);
            let mmin = self.state.mass.iter().cloned().fold(f64::INFINITY, f64::min);
            w2 = 4.0 * self.law.normal(0.01 * rmin).1 / mmin;
        }
        fraction * 2.0 / w2.sqrt()
    }

    /// `moved`: the largest translation of this step (NaN counts as too large).
    fn step_guard(&self, step: u64, moved: f64, rmin: f64, dt: f64) -> Result<()> {
        if moved.is_nan() || moved > BLOWUP_DISPLACEMENT * rmin {
            return Err(CoreError::Unstable {
                step,
                message: format!(
                    "a particle moved {moved:.3e} (> {BLOWUP_DISPLACEMENT} x smallest radius) in one step of dt = {dt:.3e}; the time step is too large"
                ),
            });
        }
        Ok(())
    }

    pub(crate) fn with_step(step: u64, r: Result<()>) -> Result<()> {
        r.map_err(|e| match e {
            CoreError::Unstable { message, .. } => CoreError::Unstable { step, message },
            other => other,
        })
    }

    /// Velocity Verlet, Newtonian (damping None) or damped:
    /// v(t+dt/2) = v + dt/2 (f/m - eta v); q += dt v(t+dt/2);
    /// v(t+dt) = (v(t+dt/2) + dt/2 f(t+dt)/m) / (1 + eta dt / 2).
    /// Second order in dt; each linear mode obeys s^2 + eta s + lambda = 0.
    pub fn run_dynamics(&mut self, nsteps: u64, dt: f64, damping: Option<Damping>) -> Result<()> {
        check_positive("dt", dt)?;
        let (et, er) = match damping {
            None => (0.0, 0.0),
            Some(d) => {
                if !(d.translation.is_finite() && d.translation >= 0.0 && d.rotation.is_finite() && d.rotation >= 0.0) {
                    return Err(CoreError::invalid(
                        "eta",
                        "damping rates must be finite and non-negative",
                    ));
                }
                (d.translation, d.rotation)
            }
        };
        let eta = [et, et, er];
        let n = self.n();
        let inverse_mass: Vec<[f64; 3]> = (0..n).map(|p| self.state.inverse_mass(p)).collect();
        let damp = eta.map(|e| 1.0 / (1.0 + 0.5 * dt * e));
        let rmin = self.state.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let half = 0.5 * dt;
        let mut dq = vec![[0.0; 3]; n];
        // One pass per step: finish the previous step's velocity, kick, drift,
        // and measure the displacements (bit-identical to separate loops).
        for step in 1..=nsteps {
            let finish_previous = step > 1;
            let dg = self.state.bx.gamma - self.reference.gamma;
            let (mut moved2, mut umax2) = (MaxOrNan::default(), MaxOrNan::default());
            let particles = self.state.q.iter_mut().zip(&self.reference.xy).zip(dq.iter_mut());
            let dynamics = self.state.v.iter_mut().zip(&self.forces).zip(&inverse_mass);
            for (((q, r), d), ((v, f), w)) in particles.zip(dynamics) {
                // values kept in registers: re-reading d or q right after
                // storing them stalls on store forwarding
                let mut step_of = [0.0; 3];
                for a in 0..3 {
                    let mut va = v[a];
                    if finish_previous {
                        va = (va + half * f[a] * w[a]) * damp[a];
                    }
                    va += half * (f[a] * w[a] - eta[a] * va);
                    v[a] = va;
                    step_of[a] = dt * va;
                }
                *d = step_of;
                let (x, y) = (q[0] + step_of[0], q[1] + step_of[1]);
                *q = [x, y, q[2] + step_of[2]];
                moved2.add(step_of[0] * step_of[0] + step_of[1] * step_of[1]);
                let (ux, uy) = (x - r[0] - dg * r[1], y - r[1]);
                umax2.add(ux * ux + uy * uy);
            }
            self.step_guard(step, moved2.get().sqrt(), rmin, dt)?;
            Self::with_step(
                step,
                self.after_move(umax2.get().sqrt(), Motion { dq: &dq, dgamma: 0.0 }),
            )?;
        }
        if nsteps > 0 {
            for ((v, f), w) in self.state.v.iter_mut().zip(&self.forces).zip(&inverse_mass) {
                for a in 0..3 {
                    v[a] = (v[a] + half * f[a] * w[a]) * damp[a];
                }
            }
        }
        Ok(())
    }
}

impl<L: ContactLaw> System<L> {
    /// Relax by damped dynamics (the paper's protocol) to max_i |f_i| < tol.
    pub fn relax_damped(&mut self, tol: f64, max_steps: u64, dt: Option<f64>, damping: Damping) -> Result<RelaxReport> {
        check_positive("tol", tol)?;
        let dt = match dt {
            Some(dt) => dt,
            None => self.default_dt(DYNAMICS_DT_FRACTION),
        };
        for v in self.state.v.iter_mut() {
            *v = [0.0; 3];
        }
        let mut steps = 0;
        while self.max_force() >= tol {
            if steps >= max_steps {
                return Ok(RelaxReport {
                    converged: false,
                    iterations: steps,
                    max_force: self.max_force(),
                    dt,
                });
            }
            // a chunk of steps between checks keeps the loop tight
            let chunk = 16.min(max_steps - steps);
            self.run_dynamics(chunk, dt, Some(damping)).map_err(|e| match e {
                CoreError::Unstable { step, message } => CoreError::Unstable {
                    step: step + steps,
                    message,
                },
                other => other,
            })?;
            steps += chunk;
        }
        for v in self.state.v.iter_mut() {
            *v = [0.0; 3];
        }
        Ok(RelaxReport {
            converged: true,
            iterations: steps,
            max_force: self.max_force(),
            dt,
        })
    }
}
