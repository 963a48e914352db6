//! The mechanical state of the disks, in generalized coordinates
//! q_i = (x_i, y_i, thetatilde_i = sigma_i theta_i) (docs/physics.md §4).

use crate::error::{CoreError, Result};
use crate::geometry::LeBox;
use crate::laws::ContactLaw;
use crate::system::System;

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

/// Particles as users give them: angles theta and angular velocities omega
/// (the state stores sigma theta and sigma omega).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub positions: Vec<[f64; 2]>,
    pub angles: Vec<f64>,
    pub velocities: Vec<[f64; 2]>,
    pub angular_velocities: Vec<f64>,
    pub radii: Vec<f64>,
    pub masses: Vec<f64>,
    /// I_i = inertia_factor * m_i * sigma_i^2.
    pub inertia_factor: f64,
}

/// Farther than this many box sides from the origin a coordinate has lost
/// the digits that place it in the box (and its image count is inexact).
pub const MAX_COORDINATE_IN_BOX_SIDES: f64 = 1e15;

fn same_length(field: &'static str, len: usize, n: usize) -> Result<()> {
    if len == n {
        Ok(())
    } else {
        Err(CoreError::invalid(field, format!("{len} values for {n} particles")))
    }
}

fn all_finite(v: &[[f64; 3]]) -> bool {
    v.iter().all(|p| p.iter().all(|x| x.is_finite()))
}

impl State {
    /// The state of `p` in the box `bx`, in generalized coordinates, validated.
    pub fn from_particles(p: Particles, bx: LeBox) -> Result<State> {
        let n = p.positions.len();
        same_length("angles", p.angles.len(), n)?;
        same_length("velocities", p.velocities.len(), n)?;
        same_length("angular_velocities", p.angular_velocities.len(), n)?;
        same_length("radii", p.radii.len(), n)?;
        same_length("masses", p.masses.len(), n)?;
        let q = (0..n)
            .map(|k| [p.positions[k][0], p.positions[k][1], p.radii[k] * p.angles[k]])
            .collect();
        let v = Self::generalized(&p.velocities, &p.angular_velocities, &p.radii);
        let state = State {
            q,
            v,
            radius: p.radii,
            mass: p.masses,
            inertia_factor: p.inertia_factor,
            bx,
        };
        state.validate()?;
        Ok(state)
    }

    /// (v_x, v_y, sigma omega) from velocities and angular velocities.
    pub fn generalized(v: &[[f64; 2]], omega: &[f64], radius: &[f64]) -> Vec<[f64; 3]> {
        v.iter()
            .zip(omega)
            .zip(radius)
            .map(|((v, w), r)| [v[0], v[1], r * w])
            .collect()
    }

    pub fn positions(&self) -> Vec<[f64; 2]> {
        self.q.iter().map(|q| [q[0], q[1]]).collect()
    }
    pub fn velocities(&self) -> Vec<[f64; 2]> {
        self.v.iter().map(|v| [v[0], v[1]]).collect()
    }
    /// theta = (sigma theta) / sigma.
    pub fn angles(&self) -> Vec<f64> {
        self.q.iter().zip(&self.radius).map(|(q, r)| q[2] / r).collect()
    }
    pub fn angular_velocities(&self) -> Vec<f64> {
        self.v.iter().zip(&self.radius).map(|(v, r)| v[2] / r).collect()
    }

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
        let far = MAX_COORDINATE_IN_BOX_SIDES * self.bx.l;
        if let Some(k) = self.q.iter().position(|q| q[0].abs() > far || q[1].abs() > far) {
            return Err(CoreError::invalid(
                "positions",
                format!(
                    "particle {k} at ({:e}, {:e}) is more than {MAX_COORDINATE_IN_BOX_SIDES:e} box sides from the origin, where no digit of its place in the box is left",
                    self.q[k][0], self.q[k][1]
                ),
            ));
        }
        if !self.bx.gamma.is_finite() {
            return Err(CoreError::invalid("gamma", "strain must be finite"));
        }
        let dmax = 2.0 * self.radius.iter().cloned().fold(0.0, f64::max);
        if !(self.bx.l.is_finite() && self.bx.l > 2.0 * dmax) {
            return Err(CoreError::invalid(
                "box_side",
                format!(
                    "box side {} must exceed twice the largest diameter ({}) so that a pair meets only one periodic image",
                    self.bx.l,
                    2.0 * dmax
                ),
            ));
        }
        Ok(())
    }
}

/// Wrapped positions and image counts (docs/physics.md §2): the state holds
/// positions in the primary cell, the system their image counts.
impl<L: ContactLaw> System<L> {
    /// Particles that left the primary cell [0, L)^2 are wrapped back and
    /// their image counts updated; the list reference moves with them so the
    /// skin test sees no jump. When the integer part of the strain changes,
    /// a2 = (g L, L) loses or gains a1: nx takes it over, so that the
    /// unwrapped positions stay continuous.
    pub(crate) fn wrap_into_cell(&mut self) {
        let round = self.state.bx.gamma.round();
        if round != self.image_round {
            let change = (round - self.image_round) as i64;
            for img in &mut self.images {
                img[0] += img[1] * change;
            }
            self.image_round = round;
        }
        let m = self.state.bx.metric();
        let dg = self.state.bx.gamma - self.reference.gamma;
        let cell = 0.0..m.l;
        let particles = self.state.q.iter_mut().zip(&mut self.images);
        for ((q, img), r) in particles.zip(&mut self.reference.xy) {
            if cell.contains(&q[0]) && cell.contains(&q[1]) {
                continue;
            }
            let (w, k) = m.wrap(q[0], q[1]);
            let (sx, sy) = (q[0] - w[0], q[1] - w[1]);
            (q[0], q[1]) = (w[0], w[1]);
            img[0] += k[0] as i64;
            img[1] += k[1] as i64;
            // u = q - r - dg r_y (BuildReference::still_valid) unchanged
            r[1] -= sy;
            r[0] -= sx - dg * sy;
        }
    }

    /// Image counts of the particles (see the field `images`).
    pub fn images(&self) -> &[[i64; 2]] {
        &self.images
    }

    /// Positions as the particles moved: wrapped + nx a1 + ny a2.
    pub fn unwrapped_positions(&self) -> Vec<[f64; 2]> {
        let m = self.state.bx.metric();
        let q = &self.state.q;
        q.iter()
            .zip(&self.images)
            .map(|(q, k)| m.unwrap([q[0], q[1]], [k[0] as f64, k[1] as f64]))
            .collect()
    }

    /// Add image counts to those found by the wrap: the state's positions
    /// were wrapped with these counts (a state read back bit for bit).
    pub fn add_images(&mut self, images: &[[i64; 2]]) -> Result<()> {
        if images.len() != self.n() {
            return Err(CoreError::invalid(
                "images",
                format!("{} image counts for {} particles", images.len(), self.n()),
            ));
        }
        for (k, (a, b)) in self.images.iter_mut().zip(images).enumerate() {
            match (a[0].checked_add(b[0]), a[1].checked_add(b[1])) {
                (Some(x), Some(y)) => *a = [x, y],
                _ => {
                    return Err(CoreError::invalid(
                        "images",
                        format!("image counts {b:?} of particle {k} overflow"),
                    ))
                }
            }
        }
        Ok(())
    }
}
