//! Sliding is a flag set when a contact is truncated to the Coulomb
//! threshold, not a comparison of |tau| / t* with 1 (which rounds to 1 - ulp
//! for a good share of truncated contacts).

mod common;
use common::*;
use granstab_core::{FireParams, ModelSpec, Order, TangentialKind};

#[test]
fn every_contact_at_the_threshold_is_flagged_sliding() {
    for tangential in [TangentialKind::Smooth, TangentialKind::Abrupt] {
        let spec = ModelSpec {
            tangential,
            ..ModelSpec::paper(0.05)
        };
        let mut rng = Rng::new(17);
        let mut sys = build(&spec, random_state(64, 0.9, 0.0, &mut rng));
        let (mut at_threshold, mut sliding) = (0, 0);
        for _ in 0..10 {
            sys.shear(1e-3).unwrap();
            let _ = sys.fire(&FireParams {
                tol: 1e-10,
                max_iter: 2000,
                ..Default::default()
            });
            for r in sys.contact_rows() {
                if r.tau.abs() == r.tstar {
                    at_threshold += 1;
                    assert!(
                        r.sliding,
                        "{tangential:?}: |tau| = t* = {:e} not flagged sliding",
                        r.tstar
                    );
                }
                sliding += r.sliding as usize;
            }
            let counted = sys.sliding_contacts();
            assert_eq!(counted, sys.contact_rows().iter().filter(|r| r.sliding).count());
        }
        assert!(
            at_threshold > 20,
            "{tangential:?}: only {at_threshold} truncated contacts seen"
        );
        assert!(sliding >= at_threshold);
    }
}

#[test]
fn abrupt_law_gives_sliding_contacts_no_tangential_slope() {
    // one pair truncated by a large tangential motion: K is that of the
    // saturated force, whose tau-derivative is 0, whatever |tau| / t* rounds to
    let spec = ModelSpec {
        tangential: TangentialKind::Abrupt,
        ..ModelSpec::paper(0.5)
    };
    let st = state(vec![[1.1, 0.2, 0.0], [0.0, 0.0, 0.0]], vec![0.5, 0.7], 6.0, 0.0);
    let mut sys = build(&spec, st);
    sys.displace(&[[0.0, 0.0, 0.3], [0.0, 0.0, 0.0]], 0.0).unwrap();
    let row = sys.contact_rows()[0];
    assert!(row.sliding && row.tau.abs() == row.tstar);
    // a rotation of particle 0 (theta~ column) moves tau only: no force change
    let k = sys.stiffness_matrix(Order::Particle, false).unwrap().to_dense();
    for (r, row) in k.iter().enumerate() {
        assert_eq!(
            row[2], 0.0,
            "K[{r}][2] = {:e}: sliding contact with a tangential slope",
            row[2]
        );
    }
    // the flag survives a round trip through (i, j, tau)
    let contacts: Vec<_> = sys.contact_rows().iter().map(|r| (r.i, r.j, r.tau)).collect();
    let mut copy = build(&spec, sys.state().clone());
    copy.set_history(&contacts).unwrap();
    assert!(copy.contact_rows()[0].sliding);
    assert_eq!(copy.forces(), sys.forces());
}

#[test]
fn stored_sliding_flags_are_restored_as_they_were() {
    // a contact a few ulps below its threshold is elastic; the 4-ulp rule of
    // a bare (i, j, tau) would call it sliding, the stored flag keeps it so
    let spec = ModelSpec::paper(0.5);
    let st = state(vec![[1.1, 0.2, 0.0], [0.0, 0.0, 0.0]], vec![0.5, 0.7], 6.0, 0.0);
    let mut sys = build(&spec, st);
    sys.set_history(&[(0, 1, 0.0)]).unwrap();
    let tstar = sys.contact_rows()[0].tstar;
    let below = tstar * (1.0 - 2.0 * f64::EPSILON);
    let mut bare = build(&spec, sys.state().clone());
    bare.set_history(&[(0, 1, below)]).unwrap();
    assert!(
        bare.contact_rows()[0].sliding,
        "the 4-ulp rule no longer applies to bare histories"
    );
    let mut flagged = build(&spec, sys.state().clone());
    flagged.restore_history(&[(0, 1, below)], Some(&[false])).unwrap();
    assert!(!flagged.contact_rows()[0].sliding);
    assert_ne!(flagged.forces(), bare.forces());
    flagged.restore_history(&[(0, 1, below)], Some(&[true])).unwrap();
    assert!(flagged.contact_rows()[0].sliding);
    assert_eq!(flagged.forces(), bare.forces());
    let err = flagged
        .restore_history(&[(0, 1, below)], Some(&[true, false]))
        .unwrap_err();
    assert!(err.to_string().contains("2 sliding flags for 1 contacts"), "{err}");
}
