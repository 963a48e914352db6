//! Wrapped positions with image counts (docs/physics.md §2).

mod common;

use common::{all_specs, build, random_state, Rng};

/// Shear and random displacements push particles across every face and
/// the strain past half-integers: the stored positions stay in the primary
/// cell, and the unwrapped ones equal the start plus every displacement.
#[test]
fn wrapped_positions_stay_in_the_cell_and_unwrap_to_the_motion() {
    let mut rng = Rng::new(7);
    let st = random_state(40, 0.8, 0.3, &mut rng);
    let l = st.bx.l;
    let spec = all_specs(0.5, true).remove(0);
    let mut sys = build(&spec, st);
    let mut expected = sys.unwrapped_positions();
    for step in 0..60 {
        let dq: Vec<[f64; 3]> = (0..sys.n())
            .map(|_| [rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), 0.0])
            .collect();
        for (e, d) in expected.iter_mut().zip(&dq) {
            e[0] += d[0];
            e[1] += d[1];
        }
        sys.displace(&dq, 0.0).unwrap();
        let dgamma = 0.037;
        for e in expected.iter_mut() {
            e[0] += dgamma * e[1];
        }
        sys.shear(dgamma).unwrap();
        for q in &sys.state().q {
            assert!(
                (0.0..l).contains(&q[0]) && (0.0..l).contains(&q[1]),
                "step {step}: {q:?}"
            );
        }
    }
    assert!(sys.state().bx.gamma > 2.0);
    assert!(sys.images().iter().any(|k| k[1] != 0) && sys.images().iter().any(|k| k[0] != 0));
    for (u, e) in sys.unwrapped_positions().iter().zip(&expected) {
        let scale = 1e-12 * (l + e[0].abs());
        assert!(
            (u[0] - e[0]).abs() < scale && (u[1] - e[1]).abs() < scale,
            "{u:?} vs {e:?}"
        );
    }
}

/// The same wrapped scene at gamma and gamma + 2^20 (both exact): the same
/// AQS-like path gives bit-identical forces and histories.
#[test]
fn forces_and_history_do_not_depend_on_the_integer_part_of_the_strain() {
    let mut rng = Rng::new(11);
    let st = random_state(50, 0.85, 0.25, &mut rng);
    let mut far = st.clone();
    far.bx.gamma += (1u64 << 20) as f64;
    let spec = all_specs(0.5, true).remove(0);
    let (mut a, mut b) = (build(&spec, st), build(&spec, far));
    for _ in 0..20 {
        a.shear(1.0 / 64.0).unwrap();
        b.shear(1.0 / 64.0).unwrap();
        let dq: Vec<[f64; 3]> = a
            .forces()
            .iter()
            .map(|f| [1e-3 * f[0], 1e-3 * f[1], 1e-3 * f[2]])
            .collect();
        a.displace(&dq, 0.0).unwrap();
        b.displace(&dq, 0.0).unwrap();
    }
    assert_eq!(a.forces(), b.forces());
    assert_eq!(a.state().q, b.state().q);
    let (ra, rb) = (a.contact_rows(), b.contact_rows());
    assert!(!ra.is_empty());
    assert_eq!(ra, rb);
}
