//! K of one pair against difference quotients of the code's own forces +
//! history update, at the extremes: overlaps delta from 1e-12 to 0.1, mu
//! from 1e-9 to 1e6, radii ratios down to 1/1024, every history level
//! including s = 1 exactly (the one-sided rule of jacobian.rs), for every
//! law of every slot (through the kinds' ALL lists, via `all_specs`).
//!
//! The pair lies on a coordinate axis with j at the origin and angles 0, so
//! every step (a power of two, see common/fd.rs) is exact and the pair
//! vector, the overlap and the history change by exactly the step: each
//! column's step is chosen from the scale of what it perturbs (delta along
//! the normal, t* along the tangent and the angles), down to t* ~ 1e-21.

mod common;
use common::fd::*;
use common::*;
use granstab_core::{DynSystem, ModelSpec};

const DELTAS: [f64; 4] = [1e-12, 1e-9, 1e-6, 0.1];
const MUS: [f64; 5] = [1e-9, 1e-3, 0.5, 10.0, 1e6];
/// s = |tau| / t*: unloaded, inside, exactly at the cap (flagged sliding), saturated.
const LEVELS: [f64; 4] = [0.0, 0.5, 1.0, 3.0];
/// (r_i, r_j): equal-ish, and ratios 1/1024 both ways.
const RADII: [(f64, f64); 3] = [(0.5, 0.75), (1.0 / 1024.0, 1.0), (1.0, 1.0 / 1024.0)];

/// A pair of overlap ~delta along x (or y), j at the origin, history s t* sign.
fn axis_pair(spec: &ModelSpec, radii: (f64, f64), delta: f64, s: f64, sign: f64, along_y: bool) -> Box<dyn DynSystem> {
    let dist = radii.0 + radii.1 - delta;
    let qi = if along_y { [0.0, dist, 0.0] } else { [dist, 0.0, 0.0] };
    let mut sys = build(spec, state(vec![qi, [0.0; 3]], vec![radii.0, radii.1], 8.0, 0.0));
    let rows = sys.contact_rows();
    assert_eq!(rows.len(), 1, "{spec:?} delta {delta:e}: the pair must touch");
    if spec.frictional() {
        // s t* is exact for s in LEVELS: s = 1 is tau = t* to the bit
        sys.set_history(&[(0, 1, sign * s * rows[0].tstar)]).unwrap();
        let r = sys.contact_rows()[0];
        assert_eq!(r.sliding, s >= 1.0, "{spec:?} s {s}: sliding flag");
    }
    sys
}

/// Scales along each dof of a pair on an axis: the normal coordinate moves
/// delta (and t*, so s moves by s h / delta), the tangential one and the
/// angles move tau by the step.
fn scale_of(sys: &dyn DynSystem, dof: usize, along_y: bool, s: f64) -> f64 {
    let r = sys.contact_rows()[0];
    let normal_dof = if along_y { 1 } else { 0 };
    let distance = sys.state().q[0][normal_dof];
    // distance to the cap in units of the perturbed quantity (s = 1: one-sided, any)
    let gap = if s == 1.0 || s == 0.0 {
        1.0
    } else {
        (1.0 - s).abs() / s.max(1.0)
    };
    match (dof % 3 == normal_dof, sys.frictional()) {
        (true, false) => r.delta,
        (true, true) => r.delta * gap.min(1.0),
        // a tangential step h also turns n (scale r) and shrinks the
        // overlap by h^2 / 2r (scale sqrt(r delta))
        (false, true) => (r.tstar * gap.min(1.0)).min((distance * r.delta).sqrt()),
        (false, false) => (distance * r.delta).sqrt(),
    }
}

/// Stiffness floor of every block: the tangential stiffness h = mu |F_n| / t*
/// and h |tau| / delta (at the cap dF_t/dtau vanishes, yet the quotients'
/// errors scale with them). 0 when frictionless.
fn natural_scale(spec: &ModelSpec, sys: &dyn DynSystem) -> f64 {
    let r = sys.contact_rows()[0];
    if spec.frictional() {
        spec.mu * r.fn_ / r.tstar * (1.0 + r.tau.abs() / r.delta)
    } else {
        0.0
    }
}

/// Check all six columns of K of one pair; returns the worst error ratio.
/// Away from the cap: central quotients (first order across the smooth
/// law's C1 kink at tau = 0). At s = 1: the one side on which the contact
/// stays sliding, which K must match (the other side is checked by
/// `elastic_side_at_the_cap_has_the_laws_slope`).
fn check_pair(spec: &ModelSpec, sys: &dyn DynSystem, along_y: bool, s: f64) -> f64 {
    let k = dense_k(sys);
    let natural = natural_scale(spec, sys);
    let kink = s == 0.0 && spec.frictional() && !spec.tangential.jumps_at_cap();
    let mut worst: f64 = 0.0;
    for dof in 0..6 {
        let len = scale_of(sys, dof, along_y, s);
        // the pair vector must move exactly: the step is at least the ulp of
        // the larger of the two coordinates it is the difference of
        let q = sys.state().q.iter().map(|p| p[dof % 3].abs()).fold(0.0, f64::max);
        let (side, order) = if s == 1.0 && spec.frictional() {
            (Side::OneSided(sliding_side(sys, dof, exact_step(len, q, 1))), 1)
        } else {
            (Side::Central, if kink { 1 } else { 2 })
        };
        let h = exact_step(len, q, order);
        let (err, _) = Column {
            k: &k,
            dof,
            h,
            side,
            order,
            len,
            natural,
            geometry_round: 0.0,
        }
        .check(sys);
        worst = worst.max(err);
    }
    worst
}

/// The direction of dof in which a contact at the cap stays sliding: exactly
/// one of the two (every dof of the pair moves s at first order).
fn sliding_side(sys: &dyn DynSystem, dof: usize, h: f64) -> f64 {
    let up = probe(sys, dof, h).1[0];
    let down = probe(sys, dof, -h).1[0];
    assert!(up != down, "dof {dof}: sliding on both or neither side ({up}, {down})");
    if up {
        1.0
    } else {
        -1.0
    }
}

#[test]
fn every_law_at_every_extreme_matches_quotients_entry_by_entry() {
    let mut checked = 0usize;
    let mut expected = 0usize;
    for &mu in &MUS {
        for truncate in [true, false] {
            for spec in all_specs(mu, truncate) {
                for &delta in &DELTAS {
                    for &s in &LEVELS {
                        for &radii in &RADII {
                            for along_y in [false, true] {
                                expected += 1;
                                let sign = if along_y { -1.0 } else { 1.0 };
                                let sys = axis_pair(&spec, radii, delta, s, sign, along_y);
                                let err = check_pair(&spec, &*sys, along_y, s);
                                assert!(
                                    err <= 1.0,
                                    "{spec:?} delta {delta:e} s {s} radii {radii:?} y {along_y}: \
                                     error {err:.2} of tolerance"
                                );
                                checked += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    // no case may be skipped: every one above reaches its assertion
    assert_eq!(checked, expected);
    assert_eq!(
        expected,
        MUS.len() * 2 * all_specs(1.0, true).len() * DELTAS.len() * LEVELS.len() * RADII.len() * 2
    );
}

/// At s = 1 the step into the elastic side sees the law's own slope below
/// the cap: the quotient on that side matches K of the same pair at
/// s = 1 - 2^-40 (not flagged, closer to the cap than any step), and for a law whose slope jumps at the cap
/// that K differs from the sliding one by the tangential stiffness (so the
/// one-sided rule of jacobian.rs is what makes K match the sliding side).
#[test]
fn elastic_side_at_the_cap_has_the_laws_slope() {
    let below = 1.0 - 2f64.powi(-40);
    let mut checked = 0;
    for &mu in &MUS {
        for spec in all_specs(mu, true).into_iter().filter(ModelSpec::frictional) {
            for &delta in &DELTAS {
                let at_cap = axis_pair(&spec, RADII[0], delta, 1.0, 1.0, false);
                let elastic = axis_pair(&spec, RADII[0], delta, below, 1.0, false);
                let (k_cap, k_el) = (dense_k(&*at_cap), dense_k(&*elastic));
                let natural = natural_scale(&spec, &*at_cap);
                for dof in 0..6 {
                    let len = scale_of(&*at_cap, dof, false, 1.0);
                    let q = at_cap.state().q.iter().map(|p| p[dof % 3].abs()).fold(0.0, f64::max);
                    let h = exact_step(len, q, 1);
                    let side = Side::OneSided(-sliding_side(&*at_cap, dof, h));
                    let (err, _) = Column {
                        k: &k_el,
                        dof,
                        h,
                        side,
                        order: 1,
                        len,
                        natural,
                        geometry_round: 0.0,
                    }
                    .check(&*at_cap);
                    assert!(
                        err <= 1.0,
                        "{spec:?} delta {delta:e} dof {dof}: elastic side, error {err:.2} of tolerance"
                    );
                }
                // the angle-angle entry is -dft/dtau: h below the cap, 0 sliding (for laws that jump)
                let r = at_cap.contact_rows()[0];
                let h_t = mu * r.fn_ / r.tstar;
                let jump = (k_el[2][2] - k_cap[2][2]).abs();
                assert!(
                    k_cap[2][2].abs() <= 1e-12 * h_t,
                    "{spec:?}: sliding K has a tangential slope"
                );
                if spec.tangential.jumps_at_cap() {
                    assert!(
                        jump > 0.5 * h_t,
                        "{spec:?} delta {delta:e}: no jump {jump:e} of K at the cap"
                    );
                } else {
                    assert!(
                        jump < 1e-5 * h_t,
                        "{spec:?} delta {delta:e}: smooth law jumps by {jump:e}"
                    );
                }
                checked += 1;
            }
        }
    }
    assert_eq!(
        checked,
        MUS.len() * DELTAS.len() * all_specs(1.0, true).iter().filter(|s| s.frictional()).count()
    );
}

/// mu -> 0+ at tau = 0: t* = mu |F_n| / h -> 0, yet K carries the full
/// tangential stiffness h (the rule in jacobian.rs): it is the exact
/// derivative for perturbations below t*, which quotients with steps below
/// t* confirm, while a step far above t* finds the contact sliding with a
/// secant slope of at most t* h / step.
#[test]
fn vanishing_friction_keeps_the_elastic_slope_below_t_star() {
    for spec in all_specs(1e-9, true).into_iter().filter(ModelSpec::frictional) {
        for &delta in &DELTAS {
            let sys = axis_pair(&spec, RADII[0], delta, 0.0, 1.0, false);
            let k = dense_k(&*sys);
            let r = sys.contact_rows()[0];
            let h_t = spec.mu * r.fn_ / r.tstar;
            // angle-angle entry of K is -dft/dtau = h at tau = 0 for every law (g(0) = 1)
            assert!(
                (k[2][2] - h_t).abs() <= 1e-12 * h_t,
                "{spec:?}: K_tt {:e} vs h {h_t:e}",
                k[2][2]
            );
            let fine = exact_step(r.tstar, 0.0, 1);
            let natural = natural_scale(&spec, &*sys);
            let col = Column {
                k: &k,
                dof: 2,
                h: fine,
                side: Side::Central,
                order: 1,
                len: r.tstar,
                natural,
                geometry_round: 0.0,
            };
            assert!(col.check(&*sys).0 <= 1.0, "{spec:?} delta {delta:e}: steps below t*");
            let coarse = pow2_floor(64.0 * r.tstar);
            for dir in [1.0, -1.0] {
                assert!(
                    probe(&*sys, 2, dir * coarse).1[0],
                    "{spec:?}: a step of 64 t* must slide"
                );
            }
            let secant = -(probe(&*sys, 2, coarse).0[2] - probe(&*sys, 2, -coarse).0[2]) / (2.0 * coarse);
            assert!(
                secant.abs() <= 2.0 * h_t * r.tstar / coarse,
                "{spec:?}: secant {secant:e} above t*"
            );
        }
    }
}
