//! FIRE as an explicit state: stepping a FireState by hand is the relaxation.

mod common;
use common::*;
use granstab_core::{FireParams, FireState, Options, System};

#[test]
fn stepping_the_fire_state_by_hand_is_fire() {
    let law = paper_law();
    let mut rng = Rng::new(5);
    let mut a = System::new(law, random_state(40, 0.9, 0.1, &mut rng), Options::default()).unwrap();
    let mut b = a.clone();
    let params = FireParams {
        tol: 1e-9,
        dt: Some(0.05),
        ..Default::default()
    };
    let report = a.fire(&params).unwrap();
    assert!(report.converged && report.iterations > params.n_delay);
    let inverse_mass: Vec<[f64; 3]> = (0..b.n()).map(|p| b.state().inverse_mass(p)).collect();
    let mut dq = vec![[0.0; 3]; b.n()];
    let mut fire = FireState::new(&params, 0.05);
    assert_eq!((fire.alpha, fire.dt_max), (params.alpha0, params.dt_max_factor * 0.05));
    while b.max_force() >= params.tol {
        fire.step(&mut b, &params, &inverse_mass, &mut dq).unwrap();
    }
    assert_eq!(fire.iterations, report.iterations);
    assert_eq!(fire.dt, report.dt);
    assert_eq!(a.state().q, b.state().q, "the same path, bit for bit");
}

#[test]
fn fire_resumed_in_pieces_is_one_fire() {
    let law = paper_law();
    let mut rng = Rng::new(9);
    let mut whole = System::new(law, random_state(40, 0.9, 0.1, &mut rng), Options::default()).unwrap();
    let mut pieces = whole.clone();
    let params = FireParams {
        tol: 1e-10,
        ..Default::default()
    };
    let report = whole.fire(&params).unwrap();
    let piece = FireParams { max_iter: 37, ..params };
    let (mut state, mut iterations) = (None, 0);
    loop {
        let (r, s) = pieces.fire_resume(&piece, state).unwrap();
        iterations += r.iterations;
        state = Some(s);
        if r.converged {
            break;
        }
        assert_eq!(r.iterations, 37);
    }
    assert_eq!(iterations, report.iterations);
    assert_eq!(whole.state().q, pieces.state().q, "the same path, bit for bit");
}
