//! K of small scenes against central quotients, entry by entry (common/fd.rs):
//! contacts across every periodic face (x, y and the corner, under shear),
//! N = 2 and N = 3 (a chain: two particles with one contact, one with two),
//! radii ratios down to 1/1024, for every law of every slot (`all_specs`);
//! and K at gamma + 10, 10^3, 10^6 equal to K at gamma (same positions).

mod common;
use common::fd::*;
use common::*;
use granstab_core::{DynSystem, ModelSpec};

const L: f64 = 5.0;
const GAMMA: f64 = 0.3;

/// Which periodic face the first contact crosses: the image offset added to j.
#[derive(Clone, Copy, Debug)]
enum Face {
    X,
    Y,
    Corner,
}

fn offset(face: Face, g: f64) -> [f64; 2] {
    match face {
        Face::X => [L, 0.0],
        Face::Y => [g * L, L],
        Face::Corner => [L + g * L, L],
    }
}

/// Disks placed along a chain: particle k+1 touches k at `angles[k]` with
/// overlap delta; the first link crosses `face`. Positions use the reduced
/// strain `g`; the box carries `gamma` (g or g plus an integer).
fn chain(
    spec: &ModelSpec,
    radii: &[f64],
    angles: &[f64],
    delta: f64,
    face: Face,
    g: f64,
    gamma: f64,
) -> Box<dyn DynSystem> {
    let mut q = vec![[0.15, 0.2, 0.0]];
    for (k, &a) in angles.iter().enumerate() {
        let dist = radii[k] + radii[k + 1] - delta;
        let shift = if k == 0 { offset(face, g) } else { [0.0; 2] };
        let p = q[k];
        q.push([p[0] - dist * a.cos() + shift[0], p[1] - dist * a.sin() + shift[1], 0.0]);
    }
    build(spec, state(q, radii.to_vec(), L, gamma))
}

/// Every contact at slip level s (alternating signs).
fn load(sys: &mut dyn DynSystem, s: f64) {
    let c: Vec<_> = sys
        .contact_rows()
        .iter()
        .enumerate()
        .map(|(k, r)| (r.i, r.j, if k % 2 == 0 { s } else { -s } * r.tstar))
        .collect();
    if sys.frictional() {
        sys.set_history(&c).unwrap();
    }
}

/// Worst error ratio over every column of K (central quotients).
fn check_scene(spec: &ModelSpec, sys: &dyn DynSystem, s: f64) -> f64 {
    let k = dense_k(sys);
    let rows = sys.contact_rows();
    let gap = if s == 0.0 { 1.0 } else { (1.0 - s).abs() / s.max(1.0) };
    let mut len = f64::INFINITY;
    let mut natural: f64 = 0.0;
    for r in &rows {
        len = len.min(r.delta * gap.min(1.0)).min(r.delta.sqrt());
        if spec.frictional() {
            len = len.min(r.tstar * gap.min(1.0));
            natural = natural.max(spec.mu * r.fn_ / r.tstar * (1.0 + r.tau.abs() / r.delta));
        }
    }
    let order = if s == 0.0 && spec.frictional() && !spec.tangential.jumps_at_cap() {
        1
    } else {
        2
    };
    let mut worst: f64 = 0.0;
    for dof in 0..3 * sys.n() {
        // image shifts add multiples of L to the coordinates
        let q = sys.state().q.iter().map(|p| p[dof % 3].abs()).fold(2.0 * L, f64::max);
        let h = rounded_step(len, q, order);
        let geometry_round = 4.0 * f64::EPSILON * q;
        let (err, _) = Column {
            k: &k,
            dof,
            h,
            side: Side::Central,
            order,
            len,
            natural,
            geometry_round,
        }
        .check(sys);
        worst = worst.max(err);
    }
    worst
}

/// (radii, angles): a pair (1 contact each) and a chain of three.
fn shapes() -> Vec<(Vec<f64>, Vec<f64>)> {
    vec![
        (vec![0.5, 0.75], vec![0.8]),
        (vec![1.0, 1.0 / 1024.0], vec![0.8]),
        (vec![1.0 / 1024.0, 1.0], vec![0.8]),
        (vec![0.5, 0.75, 0.6], vec![0.8, -0.34]),
        (vec![1.0, 1.0 / 1024.0, 1.0], vec![0.8, 0.8]),
    ]
}

#[test]
fn scenes_across_every_face_match_quotients() {
    let mut checked = 0;
    for &mu in &[0.5, 10.0] {
        for spec in all_specs(mu, true) {
            for face in [Face::X, Face::Y, Face::Corner] {
                for (radii, angles) in shapes() {
                    for &delta in &[1e-6, 1e-4] {
                        for &s in &[0.0, 0.5, 3.0] {
                            let mut sys = chain(&spec, &radii, &angles, delta, face, GAMMA, GAMMA);
                            assert_eq!(sys.contact_rows().len(), angles.len(), "{face:?} {radii:?}: contacts");
                            load(&mut *sys, s);
                            let err = check_scene(&spec, &*sys, s);
                            assert!(
                                err <= 1.0,
                                "{spec:?} {face:?} radii {radii:?} delta {delta:e} s {s}: error {err:.2} of tolerance"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert_eq!(checked, 2 * all_specs(1.0, true).len() * 3 * shapes().len() * 2 * 3);
}

#[test]
fn large_strain_gives_the_stiffness_of_its_reduced_strain() {
    for spec in all_specs(0.5, true) {
        for face in [Face::Y, Face::Corner] {
            let (radii, angles) = &shapes()[3];
            let mut base = chain(&spec, radii, angles, 1e-3, face, GAMMA, GAMMA);
            load(&mut *base, 0.5);
            let k0 = dense_k(&*base);
            let scale = k0.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for &turns in &[10.0, 1e3, 1e6] {
                let gamma = turns + GAMMA;
                // the reduced strain of that double, exactly (Sterbenz)
                let g = gamma - turns;
                let mut a = chain(&spec, radii, angles, 1e-3, face, g, g);
                let mut b = chain(&spec, radii, angles, 1e-3, face, g, gamma);
                load(&mut *a, 0.5);
                load(&mut *b, 0.5);
                let (ka, kb) = (dense_k(&*a), dense_k(&*b));
                let diff = ka
                    .iter()
                    .flatten()
                    .zip(kb.iter().flatten())
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(
                    diff <= 1e-10 * scale,
                    "{spec:?} {face:?} gamma {gamma}: K differs by {diff:e}"
                );
                assert_eq!(a.contact_rows().len(), b.contact_rows().len());
            }
        }
    }
}
