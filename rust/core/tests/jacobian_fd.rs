//! The stability matrix of random clusters against central differences of
//! the code's own forces + history update, for every model (docs/physics.md §4);
//! a single pair at the extremes (delta, mu, s = 1, radii) is in
//! jacobian_extremes.rs.
//!
//! Tolerance. A central difference with step eps errs by about
//! eps^2 |f'''| / 6 (truncation) + u |f| / eps (rounding, u = 1.1e-16).
//! Each case picks eps well inside the smallest scale that the step must not
//! cross (the overlap delta, and for the abrupt law the distance of |tau| to
//! t*), so that neither contact births nor Coulomb branches change:
//! at the moderate overlaps of a cluster eps ~ 1e-7, both errors ~1e-8 of
//! max |K|, asserted below 2e-6 of max |K|.

mod common;
use common::*;
use granstab_core::{DynSystem, Linearization, ModelSpec, Order, TangentialKind, TangentialStiffnessKind};

/// max |K - K_fd| over all 3N x 3N entries, relative to the stiffness scale
/// of the scene: max |K|, or the natural sizes of the tangential derivatives,
/// h and h |tau| / delta, if larger (at the cap dF_t/dtau vanishes and at
/// s = 1/2 the smooth law's dF_t/d delta does, yet the FD errors there scale
/// with them).
fn fd_error(spec: &ModelSpec, sys: &dyn DynSystem, eps: f64) -> f64 {
    let h_max = if spec.frictional() {
        {
            let s = sys;
            s.contact_rows()
                .iter()
                .map(|r| {
                    let h = spec.kt
                        * match spec.tangential_stiffness {
                            TangentialStiffnessKind::Mindlin => r.delta.sqrt(),
                            TangentialStiffnessKind::Constant => 1.0,
                        };
                    h * (1.0 + r.tau.abs() / r.delta)
                })
                .fold(0.0, f64::max)
        }
    } else {
        0.0
    };
    {
        let s = sys;
        {
            let k = s.stiffness_matrix(Order::Particle, false).unwrap().to_dense();
            let n = s.n();
            let mut err: f64 = 0.0;
            for col in 0..3 * n {
                let mut dq = vec![[0.0; 3]; n];
                dq[col / 3][col % 3] = eps;
                let fp = s.trial_forces(&dq, 0.0).unwrap();
                dq[col / 3][col % 3] = -eps;
                let fm = s.trial_forces(&dq, 0.0).unwrap();
                for row in 0..3 * n {
                    let kfd = -(fp[row / 3][row % 3] - fm[row / 3][row % 3]) / (2.0 * eps);
                    err = err.max((kfd - k[row][col]).abs());
                }
            }
            let scale = max_abs(&k).max(h_max);
            assert!(scale > 0.0);
            err / scale
        }
    }
}

/// Set every contact's tau to s_target * t* (random sign), s_target from `s_of(k)`.
fn set_slip(sys: &mut dyn DynSystem, mut s_of: impl FnMut(usize) -> f64, rng: &mut Rng) {
    {
        let s = sys;
        {
            let rows = s.contact_rows();
            let c: Vec<(u32, u32, f64)> = rows
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    (
                        r.i,
                        r.j,
                        s_of(k) * r.tstar * if rng.uniform() < 0.5 { -1.0 } else { 1.0 },
                    )
                })
                .collect();
            s.set_history(&c).unwrap();
        }
    }
}

/// A dense random cluster in a small box: many contacts, many images.
fn cluster(spec: &ModelSpec, gamma: f64, seed: u64) -> Box<dyn DynSystem> {
    let mut rng = Rng::new(seed);
    let mut st = random_state(16, 0.92, gamma, &mut rng);
    // keep overlaps moderate: resolve the worst ones by a few frictionless steps
    let mut relax = build(
        &ModelSpec {
            tangential: TangentialKind::None,
            ..*spec
        },
        st.clone(),
    );
    {
        let s = &mut relax;
        {
            let p = granstab_core::FireParams {
                tol: 1e-3,
                max_iter: 200,
                ..Default::default()
            };
            let _ = s.fire(&p);
            st.q = s.state().q.clone();
        }
    };
    // random angles again (FIRE moved them only slightly)
    for (k, q) in st.q.iter_mut().enumerate() {
        q[2] = st.radius[k] * rng.range(-3.0, 3.0);
    }
    build(spec, st)
}

#[test]
fn fd_random_clusters_every_model_mu_and_strain() {
    for &mu in &[0.0, 0.5, 10.0, 1e6] {
        for truncate in [true, false] {
            for spec in all_specs(mu, truncate) {
                for (g, &gamma) in [0.0, 0.3, 7.25].iter().enumerate() {
                    let mut sys = cluster(&spec, gamma, 7 + g as u64);
                    let mut rng = Rng::new(11 + g as u64);
                    // s = |tau|/t*: 0, inside, just below and above the cap,
                    // saturated, and (smooth law only, see `abrupt_at_cap`) exactly at it
                    let levels: &[f64] = if spec.tangential.jumps_at_cap() {
                        &[0.0, 0.37, 0.8, 0.995, 1.005, 2.5]
                    } else {
                        &[0.0, 0.37, 0.8, 0.995, 1.005, 1.0, 2.5]
                    };
                    set_slip(&mut *sys, |k| levels[k % levels.len()], &mut rng);
                    let kink = spec.frictional() && !spec.tangential.jumps_at_cap();
                    let Some((eps, tol)) = step_and_tolerance(resolved_scale(&*sys), kink) else {
                        panic!("cluster overlaps too small to test: {:e}", resolved_scale(&*sys));
                    };
                    let err = fd_error(&spec, &*sys, eps);
                    assert!(
                        err < tol,
                        "{spec:?} gamma {gamma}: relative FD error {err:.2e} (tol {tol:.1e})"
                    );
                }
            }
        }
    }
}

/// Step and tolerance of a central difference whose smallest resolved scale
/// is `scale` (the overlap delta, and t* for frictional contacts) at |d| ~ 1.
/// Rounding: positions carry ~u absolute error, so u / eps relative. Truncation:
/// (eps/scale)^2 / 24 for a smooth force (Hertz: f'''/f' = -1/(4 delta^2), over
/// 6), but eps/scale where the smooth law is only C1 (tau = 0, where its
/// tau |tau| term has a jump of the second derivative, and s = 1). eps balances the two; the tolerance is 30x the predicted
/// error, at least 2e-6. None when even that cannot resolve the scale.
fn step_and_tolerance(scale: f64, kink: bool) -> Option<(f64, f64)> {
    let u = f64::EPSILON;
    let (eps, predicted) = if kink {
        let eps = (u * scale).sqrt().min(1e-7);
        (eps, eps / scale + u / eps)
    } else {
        let eps = (12.0 * u * scale * scale).cbrt().min(1e-7);
        (eps, (eps / scale).powi(2) / 24.0 + u / eps)
    };
    let tol = (30.0 * predicted).max(2e-6);
    (tol < 0.05).then_some((eps, tol))
}

/// Smallest scale of a scene: min over contacts of delta (and t* if frictional).
fn resolved_scale(sys: &dyn DynSystem) -> f64 {
    let fr = sys.frictional();
    {
        let s = sys;
        s.contact_rows()
            .iter()
            .map(|r| if fr { r.delta.min(r.tstar) } else { r.delta })
            .fold(f64::INFINITY, f64::min)
    }
}

#[test]
fn frictionless_stiffness_is_symmetric_and_friction_breaks_symmetry() {
    let asym = |sys: &dyn DynSystem| -> f64 {
        {
            let s = sys;
            {
                let k = s.stiffness_matrix(Order::Particle, false).unwrap().to_dense();
                let mut a: f64 = 0.0;
                for (r, row) in k.iter().enumerate() {
                    for (c, value) in row.iter().enumerate() {
                        a = a.max((value - k[c][r]).abs());
                    }
                }
                a / max_abs(&k)
            }
        }
    };
    for spec in all_specs(0.0, true) {
        let sys = cluster(&spec, 0.3, 3);
        assert!(asym(&*sys) < 1e-14, "{spec:?}: mu = 0 must give a symmetric K");
    }
    let mut sys = cluster(&ModelSpec::paper(0.5), 0.3, 3);
    let mut rng = Rng::new(1);
    set_slip(&mut *sys, |_| 0.6, &mut rng);
    assert!(
        asym(&*sys) > 1e-3,
        "smooth law with history must give a non-symmetric K"
    );
}

/// Harmonic + constant stiffness + abrupt law below the cap: the only
/// non-symmetric piece is the turning of the tangent, -(ft/r) n e^T per
/// contact (docs/physics.md §4): K - K^T equals exactly that, and vanishes with tau.
#[test]
fn linear_spring_asymmetry_is_the_turning_of_the_tangent() {
    use granstab_core::NormalKind;
    let spec = ModelSpec {
        normal: NormalKind::Harmonic,
        tangential: TangentialKind::Abrupt,
        tangential_stiffness: TangentialStiffnessKind::Constant,
        mu: 0.5,
        kn: 1.0,
        kt: 2.0 / 7.0,
        truncate_history: true,
    };
    for &scale in &[0.0, 0.01, 0.1, 0.5] {
        let mut sys = cluster(&spec, 0.3, 21);
        let mut rng = Rng::new(2);
        set_slip(&mut *sys, |_| scale, &mut rng);
        {
            let s = &sys;
            {
                let n = s.n();
                let k = s.stiffness_matrix(Order::Particle, false).unwrap().to_dense();
                // the turning term of every contact, assembled independently
                let mut t = vec![vec![0.0; 3 * n]; 3 * n];
                for row in s.contact_rows() {
                    let st = s.state();
                    let (i, j) = (row.i as usize, row.j as usize);
                    let m = st.bx.metric();
                    let (dx, dy, _) = m.min_image(st.q[i][0] - st.q[j][0], st.q[i][1] - st.q[j][1]);
                    let r = (dx * dx + dy * dy).sqrt();
                    let (nx, ny) = (dx / r, dy / r);
                    let e = [-ny, nx];
                    let nn = [nx, ny];
                    // dF_i/dd gains -(ft/r) n e^T, so K_ii gains +(ft/r) n e^T
                    for a in 0..2 {
                        for b in 0..2 {
                            let v = row.ft / r * nn[a] * e[b];
                            t[3 * i + a][3 * i + b] += v;
                            t[3 * i + a][3 * j + b] -= v;
                            t[3 * j + a][3 * i + b] -= v;
                            t[3 * j + a][3 * j + b] += v;
                        }
                    }
                }
                let kmax = max_abs(&k);
                // the paper's linearization is K without the turning term, and symmetric
                let kp = s
                    .stiffness_matrix_with(Order::Particle, false, Linearization::Paper)
                    .unwrap()
                    .to_dense();
                let mut worst: f64 = 0.0;
                let mut asym: f64 = 0.0;
                let mut paper_off: f64 = 0.0;
                let mut paper_asym: f64 = 0.0;
                for r in 0..3 * n {
                    for c in 0..3 * n {
                        let want = t[r][c] - t[c][r];
                        worst = worst.max((k[r][c] - k[c][r] - want).abs());
                        asym = asym.max((k[r][c] - k[c][r]).abs());
                        paper_off = paper_off.max((k[r][c] - kp[r][c] - t[r][c]).abs());
                        paper_asym = paper_asym.max((kp[r][c] - kp[c][r]).abs());
                    }
                }
                assert!(
                    paper_off < 1e-14 * kmax,
                    "K_exact - K_paper differs from the turning term by {paper_off:e}"
                );
                assert!(
                    paper_asym < 1e-14 * kmax,
                    "the paper's K must be symmetric here, asymmetry {paper_asym:e}"
                );
                assert!(
                    worst < 1e-14 * kmax,
                    "K - K^T differs from the turning term by {worst:e}"
                );
                if scale == 0.0 {
                    assert!(asym < 1e-14 * kmax, "tau = 0 must give a symmetric K");
                } else {
                    assert!(asym > 1e-6 * scale * kmax, "turning term must show at scale {scale}");
                }
            }
        };
    }
}

/// Every model: at tau = 0 the paper's linearization is the exact K bit for
/// bit; with a history they differ only in the translation blocks, by a
/// rank-one term c n e^T per contact with c = -ft / r (the turning of the
/// tangent): trace 0, determinant 0 and M_xy - M_yx = c in each off-diagonal block.
#[test]
fn paper_linearization_drops_only_the_turning_of_the_tangent() {
    for spec in all_specs(0.5, true).into_iter().filter(|s| s.frictional()) {
        let mut sys = cluster(&spec, 0.3, 5);
        let mut rng = Rng::new(4);
        let paper = |s: &dyn DynSystem| {
            s.stiffness_matrix_with(Order::Particle, false, Linearization::Paper)
                .unwrap()
                .to_dense()
        };
        set_slip(&mut *sys, |_| 0.0, &mut rng);
        assert_eq!(
            common::fd::dense_k(&*sys),
            paper(&*sys),
            "{spec:?}: tau = 0 must give the same K"
        );
        set_slip(&mut *sys, |k| [0.3, 0.7, 0.95, 2.0][k % 4], &mut rng);
        let (k, kp) = (common::fd::dense_k(&*sys), paper(&*sys));
        let kmax = max_abs(&k);
        let n = sys.n();
        let rows = sys.contact_rows();
        let mut seen = 0;
        for row in &rows {
            let (i, j) = (row.i as usize, row.j as usize);
            let r = sys.state().radius[i] + sys.state().radius[j] - row.delta;
            let m = |a: usize, b: usize| k[3 * i + a][3 * j + b] - kp[3 * i + a][3 * j + b];
            // K_ij of the exact K has -(ft/r) n e^T more than the paper's: c = -ft/r
            let c = -row.ft / r;
            let tol = 1e-13 * kmax;
            assert!((m(0, 1) - m(1, 0) - c).abs() < tol, "{spec:?}: contact {i}-{j}");
            assert!((m(0, 0) + m(1, 1)).abs() < tol && (m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0)).abs() < tol * kmax);
            for a in 0..3 {
                assert_eq!(k[3 * i + a][3 * j + 2], kp[3 * i + a][3 * j + 2], "rotational column");
                assert_eq!(k[3 * i + 2][3 * j + a], kp[3 * i + 2][3 * j + a], "rotational row");
            }
            seen += usize::from(c.abs() > 1e-6 * kmax);
        }
        assert!(
            seen > rows.len() / 2,
            "{spec:?}: the histories must make the turning term show"
        );
        // nothing else differs: each diagonal block is minus the sum of its off-diagonal ones
        for p in 0..n {
            for a in 0..3 {
                let d: f64 = (0..3 * n).map(|c| k[3 * p + a][c] - kp[3 * p + a][c]).sum();
                assert!(d.abs() < 1e-13 * kmax, "translation invariance of the difference");
            }
        }
    }
}
