//! Measurements on the current state (docs/physics.md §6).

use crate::laws::ContactLaw;
use crate::system::System;

/// One overlapping pair, as a row of a LAMMPS `dump local`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRow {
    pub i: u32,
    pub j: u32,
    pub tau: f64,
    /// |F_n| and the signed tangential force ft (F_t = ft e on particle i).
    pub fn_: f64,
    pub ft: f64,
    pub delta: f64,
    /// Coulomb threshold t* = mu |F_n| / h (0 when frictionless).
    pub tstar: f64,
    /// At the Coulomb threshold |tau| >= t*.
    pub sliding: bool,
}

impl<L: ContactLaw> System<L> {
    pub fn contact_rows(&self) -> Vec<ContactRow> {
        let mut rows = Vec::new();
        self.for_each_contact(|i, j, g, fnorm, _, h, t| {
            rows.push(ContactRow {
                i: i as u32,
                j: j as u32,
                tau: L::tau(h),
                fn_: fnorm,
                ft: t.ft,
                delta: g.delta,
                tstar: t.tstar,
                sliding: t.sliding,
            });
        });
        rows
    }

    /// Contact stress sum_c d_a F_b over contacts (d = r_i - r_j, F on i).
    fn virial(&self) -> [[f64; 2]; 2] {
        let mut w = [[0.0; 2]; 2];
        self.for_each_contact(|_, _, g, fnorm, _, _, t| {
            let (e0, e1) = (-g.n[1], g.n[0]);
            let f = [fnorm * g.n[0] + t.ft * e0, fnorm * g.n[1] + t.ft * e1];
            for (wa, da) in w.iter_mut().zip(g.d) {
                for (wab, fb) in wa.iter_mut().zip(f) {
                    *wab += da * fb;
                }
            }
        });
        w
    }

    /// Cauchy stress (tension positive) from the contact forces,
    /// sigma_ab = -(1/L^2) sum_c d_a F_b; positive shear stress resists
    /// positive shear. The kinetic part is not included (quasi-static).
    pub fn stress(&self) -> [[f64; 2]; 2] {
        let area = self.state.bx.l * self.state.bx.l;
        let w = self.virial();
        [[-w[0][0] / area, -w[0][1] / area], [-w[1][0] / area, -w[1][1] / area]]
    }

    /// P = (1 / (2 L^2)) sum_c d . F = -tr(sigma) / 2 = sum_i P_i.
    pub fn pressure(&self) -> f64 {
        let s = self.stress();
        -0.5 * (s[0][0] + s[1][1])
    }

    /// P_i = (1 / (4 L^2)) sum_j r_ij . F_ij: each contact shared equally.
    pub fn particle_pressure(&self) -> Vec<f64> {
        let area = self.state.bx.l * self.state.bx.l;
        let mut p = vec![0.0; self.n()];
        self.for_each_contact(|i, j, g, fnorm, _, _, _| {
            // the tangential force is orthogonal to d: only |F_n| r contributes
            let share = fnorm * g.r / (4.0 * area);
            p[i] += share;
            p[j] += share;
        });
        p
    }

    /// Number of contacts of each particle.
    pub fn contact_numbers(&self) -> Vec<u32> {
        let mut z = vec![0u32; self.n()];
        self.for_each_contact(|i, j, _, _, _, _, _| {
            z[i] += 1;
            z[j] += 1;
        });
        z
    }

    /// Number of contacts at the Coulomb threshold.
    pub fn sliding_contacts(&self) -> usize {
        let mut s = 0;
        self.for_each_contact(|_, _, _, _, _, _, t| s += t.sliding as usize);
        s
    }

    /// Elastic energy of the normal springs (the full potential energy when mu = 0).
    pub fn normal_energy(&self) -> f64 {
        let mut u = 0.0;
        self.for_each_contact(|_, _, g, _, _, _, _| u += self.law.normal_energy(g.delta));
        u
    }

    pub fn kinetic_energy(&self) -> f64 {
        let mut k = 0.0;
        for p in 0..self.n() {
            let w = self.state.inverse_mass(p);
            let v = &self.state.v[p];
            k += 0.5 * (v[0] * v[0] / w[0] + v[1] * v[1] / w[1] + v[2] * v[2] / w[2]);
        }
        k
    }

    /// Total linear momentum.
    pub fn momentum(&self) -> [f64; 2] {
        let mut m = [0.0; 2];
        for (v, mass) in self.state.v.iter().zip(&self.state.mass) {
            m[0] += mass * v[0];
            m[1] += mass * v[1];
        }
        m
    }
}
