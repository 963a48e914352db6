//! The history of listed contacts, as users hand it in and read it back.

use crate::error::{CoreError, Result};
use crate::laws::{ContactLaw, TangentialResponse};
use crate::system::{contact_geometry, ContactGeometry, System};

/// Contacts (i, j, tau) from index arrays, refused unless the three have
/// the same length and every index names one of the n particles.
pub fn contacts_from_indices(i: &[i64], j: &[i64], tau: &[f64], n: usize) -> Result<Vec<(u32, u32, f64)>> {
    if i.len() != j.len() || i.len() != tau.len() {
        return Err(CoreError::invalid(
            "contacts",
            format!(
                "i, j and tau must have the same length, got {}, {}, {}",
                i.len(),
                j.len(),
                tau.len()
            ),
        ));
    }
    let index = |k: i64| u32::try_from(k).ok().filter(|&p| (p as usize) < n);
    i.iter()
        .zip(j)
        .zip(tau)
        .map(|((&a, &b), &t)| match (index(a), index(b)) {
            (Some(a), Some(b)) => Ok((a, b, t)),
            _ => Err(CoreError::invalid(
                "contacts",
                format!("pair ({a}, {b}) names a particle outside 0..{n}"),
            )),
        })
        .collect()
}

impl<L: ContactLaw> System<L> {
    /// Set the history of listed contacts (i < j); each pair must overlap.
    /// The sliding flags follow from |tau| / t* (see [`System::restore_history`]).
    pub fn set_history(&mut self, contacts: &[(u32, u32, f64)]) -> Result<()> {
        self.restore_history(contacts, None)
    }

    /// Set the history of listed contacts with their sliding flags as they
    /// were read (`sliding[k]` for `contacts[k]`): a contact a few ulps below
    /// its threshold stays elastic and one truncated to it stays sliding, as
    /// in the run the history was taken from. None: flags from |tau| / t*.
    pub fn restore_history(&mut self, contacts: &[(u32, u32, f64)], sliding: Option<&[bool]>) -> Result<()> {
        if let Some(flags) = sliding {
            if flags.len() != contacts.len() {
                return Err(CoreError::invalid(
                    "contacts",
                    format!("{} sliding flags for {} contacts", flags.len(), contacts.len()),
                ));
            }
        }
        let metric = self.state.bx.metric();
        let mut keys: Vec<(u32, u32)> = contacts.iter().map(|&(i, j, _)| (i, j)).collect();
        keys.sort_unstable();
        if let Some(w) = keys.windows(2).find(|w| w[0] == w[1]) {
            return Err(CoreError::invalid(
                "contacts",
                format!("pair ({}, {}) is listed twice", w[0].0, w[0].1),
            ));
        }
        for (c, &(i, j, tau)) in contacts.iter().enumerate() {
            let n = self.n() as u32;
            if i >= n || j >= n {
                return Err(CoreError::invalid(
                    "contacts",
                    format!("pair ({i}, {j}) names a particle outside 0..{n}"),
                ));
            }
            if i >= j {
                return Err(CoreError::invalid(
                    "contacts",
                    format!("pair ({i}, {j}) must have i < j"),
                ));
            }
            if !tau.is_finite() {
                return Err(CoreError::invalid(
                    "contacts",
                    format!("tau of pair ({i}, {j}) is not finite"),
                ));
            }
            let (iu, ju) = (i as usize, j as usize);
            let q = &self.state.q;
            let overlap = contact_geometry(&metric, &q[iu], &q[ju], self.state.radius[iu] + self.state.radius[ju]);
            let Some(g) = overlap else {
                return Err(CoreError::invalid(
                    "contacts",
                    format!("pair ({i}, {j}) is listed but the disks do not overlap"),
                ));
            };
            if !L::FRICTIONAL && tau != 0.0 {
                return Err(CoreError::invalid(
                    "contacts",
                    format!("pair ({i}, {j}) has tau = {tau}, but the model is frictionless (it keeps no history)"),
                ));
            }
            if L::FRICTIONAL {
                let k = self
                    .pairs
                    .binary_search(&[i, j])
                    .expect("an overlapping pair is always a candidate");
                let law = self.law;
                law.set_tau(&mut self.hist[k], tau, g.delta, sliding.map(|f| f[c]));
            }
        }
        self.evaluate(None)
    }

    /// Visit every overlapping pair with its geometry and tangential response.
    pub fn for_each_contact(
        &self,
        mut f: impl FnMut(usize, usize, &ContactGeometry, f64, f64, &L::History, TangentialResponse),
    ) {
        let metric = self.state.bx.metric();
        let q = &self.state.q;
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            if let Some(g) = contact_geometry(&metric, &q[i], &q[j], self.reach[k]) {
                let (fnorm, dfn) = self.law.normal(g.delta);
                let t = if L::FRICTIONAL {
                    self.law.response(g.delta, fnorm, dfn, &self.hist[k])
                } else {
                    TangentialResponse::default()
                };
                f(i, j, &g, fnorm, dfn, &self.hist[k], t);
            }
        }
    }
}
