//! Conservation laws and consistency of the dynamics and the contact list.

mod common;
use common::*;
use granstab_core::{Damping, DynSystem, FireParams, ModelSpec, Options, Order, TangentialKind};

fn relaxed_frictionless(n: usize, phi: f64, seed: u64) -> granstab_core::State {
    let mut rng = Rng::new(seed);
    let st = random_state(n, phi, 0.0, &mut rng);
    let spec = ModelSpec {
        tangential: TangentialKind::None,
        ..ModelSpec::paper(0.0)
    };
    let mut sys = build(&spec, st);
    {
        let s = &mut sys;
        {
            s.fire(&FireParams {
                tol: 1e-6,
                ..Default::default()
            })
            .unwrap();
            s.state().clone()
        }
    }
}

fn with_random_velocities(mut st: granstab_core::State, scale: f64, seed: u64) -> granstab_core::State {
    let mut rng = Rng::new(seed);
    for v in st.v.iter_mut() {
        *v = [
            scale * rng.range(-1.0, 1.0),
            scale * rng.range(-1.0, 1.0),
            scale * rng.range(-1.0, 1.0),
        ];
    }
    st
}

#[test]
fn newton_third_law_zero_net_force_and_equal_reduced_torques() {
    let mut rng = Rng::new(3);
    let st = random_state(200, 0.9, 0.3, &mut rng);
    let mut sys = build(&ModelSpec::paper(0.5), st);
    // put history on every contact so tangential forces and torques are present
    {
        let s = &mut sys;
        {
            let c: Vec<_> = s.contact_rows().iter().map(|r| (r.i, r.j, 0.6 * r.tstar)).collect();
            s.set_history(&c).unwrap();
            let f = s.forces();
            let scale = f.iter().map(|x| x[0].abs().max(x[1].abs())).fold(0.0, f64::max);
            let (mut fx, mut fy) = (0.0, 0.0);
            for x in f {
                fx += x[0];
                fy += x[1];
            }
            assert!(
                fx.abs() < 1e-13 * scale * 200.0 && fy.abs() < 1e-13 * scale * 200.0,
                "net force {fx:e} {fy:e}"
            );
            // per contact T_i / sigma_i = T_j / sigma_j = -ft: the reduced torques of
            // all particles sum to -2 sum_c ft
            let sum_t: f64 = f.iter().map(|x| x[2]).sum();
            let sum_ft: f64 = s.contact_rows().iter().map(|r| r.ft).sum();
            assert!((sum_t + 2.0 * sum_ft).abs() < 1e-12 * sum_ft.abs().max(1e-300) * 200.0);
        }
    };
    // an isolated pair: equal and opposite forces, equal reduced torques
    let st = state(vec![[1.1, 0.2, 0.0], [0.0, 0.0, 0.0]], vec![0.5, 0.7], 6.0, 0.0);
    let mut sys = build(&ModelSpec::paper(0.5), st);
    {
        let s = &mut sys;
        {
            s.set_history(&[(0, 1, 0.01)]).unwrap();
            let f = s.forces();
            assert_eq!(f[0][0], -f[1][0]);
            assert_eq!(f[0][1], -f[1][1]);
            assert_eq!(f[0][2], f[1][2]);
            assert!(f[0][2] != 0.0);
        }
    };
}

#[test]
fn translations_are_zero_modes_of_d() {
    for spec in all_specs(0.5, true) {
        let mut rng = Rng::new(8);
        let st = random_state(60, 0.9, 7.25, &mut rng);
        let mut sys = build(&spec, st);
        {
            let s = &mut sys;
            {
                let c: Vec<_> = s.contact_rows().iter().map(|r| (r.i, r.j, 0.4 * r.tstar)).collect();
                s.set_history(&c).unwrap();
                let d = s.stiffness_matrix(Order::Particle, true).unwrap();
                let dense = d.to_dense();
                let scale = max_abs(&dense);
                for a in 0..2 {
                    for row in &dense {
                        let v: f64 = (0..s.n()).map(|p| row[3 * p + a]).sum();
                        assert!(v.abs() < 1e-13 * scale, "{spec:?}: D u_{a} = {v:e}");
                    }
                }
            }
        };
    }
}

#[test]
fn paper_order_is_a_permutation_of_particle_order() {
    let mut rng = Rng::new(4);
    let mut sys = build(&ModelSpec::paper(0.5), random_state(30, 0.9, 0.3, &mut rng));
    {
        let s = &mut sys;
        {
            let c: Vec<_> = s.contact_rows().iter().map(|r| (r.i, r.j, 0.4 * r.tstar)).collect();
            s.set_history(&c).unwrap();
            let n = s.n();
            let kp = s.stiffness_matrix(Order::Particle, false).unwrap().to_dense();
            let kq = s.stiffness_matrix(Order::Paper, false).unwrap().to_dense();
            for r in 0..3 * n {
                for c in 0..3 * n {
                    assert_eq!(kp[r][c], kq[(r % 3) * n + r / 3][(c % 3) * n + c / 3]);
                }
            }
        }
    };
}

#[test]
fn newtonian_dynamics_conserves_momentum_to_rounding() {
    let st = with_random_velocities(relaxed_frictionless(300, 0.88, 1), 1e-2, 2);
    let mut sys = build(&ModelSpec::paper(0.5), st);
    {
        let s = &mut sys;
        {
            let p0 = s.momentum();
            let dt = s.default_dt(0.05);
            s.run_dynamics(2000, dt, None).unwrap();
            let p1 = s.momentum();
            assert!(
                (p1[0] - p0[0]).abs() < 1e-13 && (p1[1] - p0[1]).abs() < 1e-13,
                "{p0:?} -> {p1:?}"
            );
        }
    };
}

#[test]
fn frictionless_energy_drift_shrinks_as_dt_squared() {
    let st = with_random_velocities(relaxed_frictionless(200, 0.88, 5), 3e-3, 6);
    let spec = ModelSpec {
        tangential: TangentialKind::None,
        ..ModelSpec::paper(0.0)
    };
    let drift = |dt: f64, t_end: f64| -> f64 {
        let mut sys = build(&spec, st.clone());
        {
            let s = &mut sys;
            {
                let e0 = s.kinetic_energy() + s.normal_energy();
                let steps = (t_end / dt).round() as u64;
                let mut worst: f64 = 0.0;
                for _ in 0..20 {
                    s.run_dynamics(steps / 20, dt, None).unwrap();
                    worst = worst.max((s.kinetic_energy() + s.normal_energy() - e0).abs() / e0);
                }
                worst
            }
        }
    };
    let sys = build(&spec, st.clone());
    let dt0 = {
        let s = &sys;
        s.default_dt(0.1)
    };
    let (e1, e2, e3) = (drift(dt0, 200.0), drift(dt0 / 2.0, 200.0), drift(dt0 / 4.0, 200.0));
    assert!(e1 < 1e-3, "energy error {e1:e}");
    for (a, b) in [(e1, e2), (e2, e3)] {
        let ratio = a / b;
        assert!(
            ratio > 3.2 && ratio < 4.8,
            "energy error ratio {ratio} for dt halved ({a:e}, {b:e})"
        );
    }
}

#[test]
fn damped_dynamics_loses_energy_and_threads_do_not_change_results() {
    // large enough for the parallel path (PARALLEL_MIN_PAIRS candidate pairs)
    let st = with_random_velocities(relaxed_frictionless(8000, 0.88, 9), 1e-2, 10);
    let run = |threads: usize, damping: Option<Damping>| {
        let mut sys = granstab_core::build(
            &ModelSpec::paper(0.5),
            st.clone(),
            Options {
                threads,
                ..Default::default()
            },
        )
        .unwrap();
        {
            let s = &mut sys;
            {
                let dt = s.default_dt(0.05);
                assert!(s.pairs().len() >= granstab_core::system::PARALLEL_MIN_PAIRS);
                s.run_dynamics(200, dt, damping).unwrap();
                (s.state().q.clone(), s.forces().to_vec(), s.kinetic_energy())
            }
        }
    };
    let (q1, f1, _) = run(1, None);
    let (q2, f2, _) = run(2, None);
    assert_eq!(q1, q2, "positions must not depend on the thread count");
    assert_eq!(f1, f2);
    let (_, _, k_damped) = run(
        1,
        Some(Damping {
            translation: 2.2e-2,
            rotation: 2.2e-2,
        }),
    );
    let (_, _, k_free) = run(1, None);
    assert!(k_damped < k_free);
}

/// The history integrated by the dynamics equals the kinematic rule
/// tau = integral of e . v_ij - (sigma_i omega_i + sigma_j omega_j) dt,
/// computed here independently (trapezoid in time, e of each state), to
/// O(dt^2): the difference shrinks ~4x when dt halves.
#[test]
fn history_in_dynamics_follows_the_kinematic_rule() {
    let spec = ModelSpec {
        mu: 1e6,
        ..ModelSpec::paper(1e6)
    }; // never slides
    let run = |dt: f64| -> f64 {
        let st = state(vec![[4.15, 3.05, 0.0], [3.0, 3.0, 0.0]], vec![0.5, 0.7], 6.0, 0.0);
        let mut st = st;
        st.v = vec![[-0.002, 0.03, 0.05], [0.001, -0.02, -0.04]];
        let mut sys = build(&spec, st);
        {
            let s = &mut sys;
            {
                let rate = |s: &dyn DynSystem| {
                    let st = s.state();
                    let (d, v) = (&st.q, &st.v);
                    let (dx, dy) = (d[0][0] - d[1][0], d[0][1] - d[1][1]);
                    let r = (dx * dx + dy * dy).sqrt();
                    let e = [-dy / r, dx / r];
                    e[0] * (v[0][0] - v[1][0]) + e[1] * (v[0][1] - v[1][1]) - (v[0][2] + v[1][2])
                };
                let steps = (2.0 / dt).round() as u64;
                let mut integral = 0.0;
                let mut r0 = rate(&**s);
                for _ in 0..steps {
                    s.run_dynamics(1, dt, None).unwrap();
                    let r1 = rate(&**s);
                    integral += 0.5 * dt * (r0 + r1);
                    r0 = r1;
                }
                let tau = s.contact_rows()[0].tau;
                assert!(tau.abs() > 1e-3, "the contact must have loaded: tau = {tau}");
                (tau - integral).abs() / tau.abs()
            }
        }
    };
    let (a, b) = (run(0.01), run(0.005));
    assert!(a < 1e-3, "relative difference {a:e}");
    assert!(a / b > 3.0, "difference must shrink as dt^2: {a:e} -> {b:e}");
}

#[test]
fn history_survives_list_rebuilds_and_is_dropped_on_separation() {
    let st = relaxed_frictionless(100, 0.9, 12);
    let mut sys = build(&ModelSpec::paper(0.5), st);
    {
        let s = &mut sys;
        {
            let c: Vec<_> = s.contact_rows().iter().map(|r| (r.i, r.j, 0.3 * r.tstar)).collect();
            s.set_history(&c).unwrap();
            let before = s.contact_rows();
            let builds = s.rebuilds();
            // a rigid translation of everything: contacts and history unchanged, list rebuilt
            let n = s.n();
            for _ in 0..10 {
                s.displace(&vec![[0.05, -0.03, 0.0]; n], 0.0).unwrap();
            }
            assert!(s.rebuilds() > builds, "the translation must trigger rebuilds");
            let after = s.contact_rows();
            assert_eq!(before.len(), after.len());
            for (a, b) in before.iter().zip(&after) {
                assert_eq!((a.i, a.j), (b.i, b.j));
                assert!((a.tau - b.tau).abs() < 1e-15);
            }
        }
    };
    // a pair pulled apart loses its history; brought back, it is born again at 0
    let st = state(vec![[1.1, 0.0, 0.0], [0.0, 0.0, 0.0]], vec![0.5, 0.7], 6.0, 0.0);
    let mut sys = build(&ModelSpec::paper(0.5), st);
    {
        let s = &mut sys;
        {
            s.set_history(&[(0, 1, 0.01)]).unwrap();
            s.displace(&[[0.01, 0.0, 0.0], [0.0; 3]], 0.0).unwrap();
            assert_eq!(s.contact_rows()[0].tau, 0.01, "a normal motion leaves tau unchanged");
            s.displace(&[[0.2, 0.0, 0.0], [0.0; 3]], 0.0).unwrap();
            assert!(s.contact_rows().is_empty());
            s.displace(&[[-0.2, 0.05, 0.0], [0.0; 3]], 0.0).unwrap();
            let rows = s.contact_rows();
            assert_eq!(rows.len(), 1);
            assert_eq!(rows[0].tau, 0.0, "reborn with zero history");
        }
    };
}

#[test]
fn affine_shear_moves_the_history_by_the_relative_affine_displacement() {
    // a pair straddling the periodic boundary in y, so the image shift matters
    let l = 6.0;
    let st = state(vec![[1.0, 0.3, 0.0], [2.3, l - 0.8, 0.0]], vec![0.5, 0.7], l, 0.25);
    let mut sys = build(&ModelSpec::paper(1e6), st);
    {
        let s = &mut sys;
        {
            let r0 = s.contact_rows();
            assert_eq!(r0.len(), 1, "the pair meets across the boundary");
            let st = s.state();
            let m = st.bx.metric();
            let (dx, dy, _) = m.min_image(st.q[0][0] - st.q[1][0], st.q[0][1] - st.q[1][1]);
            let r = (dx * dx + dy * dy).sqrt();
            let dg = 1e-5;
            s.shear(dg).unwrap();
            // d tau = e . (dgamma d_y, 0) to first order in dgamma (without the
            // image shift it would be dgamma (d_y + L): off by a factor ~6)
            let expect = (-dy / r) * dg * dy;
            let got = s.contact_rows()[0].tau;
            assert!((got - expect).abs() < 10.0 * dg * expect.abs(), "{got:e} vs {expect:e}");
            assert!((s.state().bx.gamma - 0.25 - dg).abs() < 1e-15);
        }
    };
}

#[test]
fn fire_relaxes_frictional_packing_and_keeps_history() {
    let st = relaxed_frictionless(200, 0.88, 13);
    let mut sys = build(&ModelSpec::paper(0.5), st);
    {
        let s = &mut sys;
        {
            s.shear(1e-3).unwrap();
            for abc in [false, true] {
                let rep = s
                    .fire(&FireParams {
                        tol: 1e-12,
                        abc,
                        ..Default::default()
                    })
                    .unwrap();
                assert!(rep.converged && s.max_force() < 1e-12, "{rep:?}");
                s.shear(1e-4).unwrap();
            }
            assert!(s.contact_rows().iter().any(|r| r.tau != 0.0));
        }
    };
}
