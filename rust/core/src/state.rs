//! The mechanical state of the disks, in generalized coordinates
//! q_i = (x_i, y_i, thetatilde_i = sigma_i theta_i) (docs/physics.md §4).

use crate::error::{CoreError, Result};
use crate::geometry::LeBox;

#[derive(Clone, Debug)]
pub struct State {
    /// (x, y, sigma * theta) per particle.
    pub q: Vec<[f64; 3]>,
    /// d q / dt: (v_x, v_y, sigma * omega).
    pub v: Vec<[f64; 3]>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// I_i = inertia_factor * m_i * sigma_i^2 (I0 of the paper).
    pub inertia_factor: f64,
    pub bx: LeBox,
}

fn all_finite(v: &[[f64; 3]]) -> bool {
    v.iter().all(|p| p.iter().all(|x| x.is_finite()))
}

impl State {
    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// Generalized mass of degree of freedom `k` of particle p: m, m, I0 m.
    #[inline(always)]
    pub fn inverse_mass(&self, p: usize) -> [f64; 3] {
        let w = 1.0 / self.mass[p];
        [w, w, w / self.inertia_factor]
    }

    /// Every check that makes the state usable; the message names the field.
    pub fn validate(&self) -> Result<()> {
        let n = self.n();
        if n == 0 {
            return Err(CoreError::invalid("positions", "at least one particle is needed"));
        }
        if self.radius.len() != n {
            return Err(CoreError::invalid(
                "radii",
                format!("{} radii for {} particles", self.radius.len(), n),
            ));
        }
        if self.mass.len() != n {
            return Err(CoreError::invalid(
                "masses",
                format!("{} masses for {} particles", self.mass.len(), n),
            ));
        }
        if self.v.len() != n {
            return Err(CoreError::invalid(
                "velocities",
                format!("{} velocities for {} particles", self.v.len(), n),
            ));
        }
        if n > u32::MAX as usize / 2 {
            return Err(CoreError::invalid("positions", "too many particles"));
        }
        if !all_finite(&self.q) {
            return Err(CoreError::invalid(
                "positions",
                "positions and angles must be finite (found NaN or inf)",
            ));
        }
        if !all_finite(&self.v) {
            return Err(CoreError::invalid(
                "velocities",
                "velocities must be finite (found NaN or inf)",
            ));
        }
        if let Some(k) = self.radius.iter().position(|&r| !(r.is_finite() && r > 0.0)) {
            return Err(CoreError::invalid(
                "radii",
                format!(
                    "radius {} of particle {k} is not a positive finite number",
                    self.radius[k]
                ),
            ));
        }
        if let Some(k) = self.mass.iter().position(|&m| !(m.is_finite() && m > 0.0)) {
            return Err(CoreError::invalid(
                "masses",
                format!("mass {} of particle {k} is not a positive finite number", self.mass[k]),
            ));
        }
        if !(self.inertia_factor.is_finite() && self.inertia_factor > 0.0) {
            return Err(CoreError::invalid(
                "I0",
                format!("inertia factor {} must be positive and finite", self.inertia_factor),
            ));
        }
        if !self.bx.gamma.is_finite() {
            return Err(CoreError::invalid("gamma", "strain must be finite"));
        }
        let dmax = 2.0 * self.radius.iter().cloned().fold(0.0, f64::max);
        if !(self.bx.l.is_finite() && self.bx.l > 2.0 * dmax) {
            return Err(CoreError::invalid(
                "box",
                format!(
                    "box side {} must exceed twice the largest diameter ({}) so that a pair meets one image",
                    self.bx.l,
                    2.0 * dmax
                ),
            ));
        }
        Ok(())
    }
}
