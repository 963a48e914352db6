//! Each contact law's derivatives against central differences in delta and
//! tau directly (no positions, so no cancellation): this resolves every
//! scale, down to delta = 1e-12 and t* ~ delta^(3/2).
//!
//! Steps are relative (1e-6 of delta, 1e-6 of t*), so the truncation error
//! is ~1e-12 relative and rounding ~1e-10 relative: tolerance 1e-7 relative
//! to the natural scale of each derivative.

mod common;
use common::paper_law;
use granstab_core::laws::*;

fn check_law<L: ContactLaw<History = Slip>>(law: L, name: &str) {
    for &delta in &[1e-12, 1e-9, 1e-6, 1e-3, 0.1] {
        let (fnorm, dfn) = law.normal(delta);
        let hd = 1e-6 * delta;
        let fd_fn = (law.normal(delta + hd).0 - law.normal(delta - hd).0) / (2.0 * hd);
        assert!(
            (fd_fn - dfn).abs() <= 1e-7 * dfn.abs(),
            "{name}: dFn/ddelta at {delta:e}"
        );
        let tstar = law
            .response(
                delta,
                fnorm,
                dfn,
                &Slip {
                    tau: 0.0,
                    touching: true,
                    sliding: false,
                },
            )
            .tstar;
        assert!(tstar > 0.0 && tstar.is_finite());
        for &s in &[0.0, 0.3, 0.5, 0.999, 1.001, 3.0] {
            for sign in [1.0, -1.0] {
                let tau = sign * s * tstar;
                let at = |d: f64, t: f64| {
                    let (f, df) = law.normal(d);
                    law.response(
                        d,
                        f,
                        df,
                        &Slip {
                            tau: t,
                            touching: true,
                            sliding: false,
                        },
                    )
                };
                let t0 = at(delta, tau);
                assert!(t0.ft.is_finite() && t0.dft_dtau.is_finite() && t0.dft_ddelta.is_finite());
                // the force path (no derivatives) gives the same force
                let mut hist = Slip {
                    tau,
                    touching: true,
                    sliding: false,
                };
                assert_eq!(
                    law.advance(delta, fnorm, &mut hist, None),
                    t0.ft,
                    "{name}: advance vs response"
                );
                assert!(t0.ft.abs() <= law.mu() * fnorm * (1.0 + 1e-12), "{name}: Coulomb bound");
                // tau steps of 1e-6 t* stay on one side of s = 1 for every s
                // listed; at tau = 0 the smooth law's tau |tau| term makes the
                // central-difference error ht / t*, hence the smaller step
                let ht = if s == 0.0 { 1e-10 } else { 1e-6 } * tstar;
                let fd_tau = (at(delta, tau + ht).ft - at(delta, tau - ht).ft) / (2.0 * ht);
                let h_scale = (t0.ft.abs() / tstar).max(law.mu() * fnorm / tstar);
                assert!(
                    (fd_tau - t0.dft_dtau).abs() <= 1e-7 * h_scale,
                    "{name}: dft/dtau at delta {delta:e} s {s}: {fd_tau} vs {}",
                    t0.dft_dtau
                );
                let fd_delta = (at(delta + hd, tau).ft - at(delta - hd, tau).ft) / (2.0 * hd);
                let d_scale = h_scale * (tau.abs() + tstar) / delta;
                assert!(
                    (fd_delta - t0.dft_ddelta).abs() <= 1e-7 * d_scale,
                    "{name}: dft/ddelta at delta {delta:e} s {s}: {fd_delta} vs {}",
                    t0.dft_ddelta
                );
            }
        }
    }
}

fn with_mu<N: NormalLaw, S: TangentialStiffness, F: TangentialLaw>(normal: N, stiffness: S, friction: F, name: &str) {
    for &mu in &[0.5, 10.0, 1e6] {
        for truncate_history in [true, false] {
            check_law(
                Frictional {
                    normal,
                    tangential_stiffness: stiffness,
                    tangential: friction,
                    mu,
                    truncate_history,
                },
                &format!("{name} mu={mu}"),
            );
        }
    }
}

#[test]
fn every_law_matches_central_differences_in_delta_and_tau() {
    let (hz, hm) = (Hertz { kn: 1.0 }, Harmonic { kn: 1.0 });
    let (mi, co) = (Mindlin { kt: 2.0 / 7.0 }, ConstantStiffness { kt: 2.0 / 7.0 });
    with_mu(hz, mi, Smooth, "hertz/mindlin/smooth");
    with_mu(hz, mi, Abrupt, "hertz/mindlin/abrupt");
    with_mu(hz, co, Smooth, "hertz/constant/smooth");
    with_mu(hz, co, Abrupt, "hertz/constant/abrupt");
    with_mu(hm, mi, Smooth, "harmonic/mindlin/smooth");
    with_mu(hm, mi, Abrupt, "harmonic/mindlin/abrupt");
    with_mu(hm, co, Smooth, "harmonic/constant/smooth");
    with_mu(hm, co, Abrupt, "harmonic/constant/abrupt");
}

#[test]
fn smooth_law_is_continuous_with_zero_slope_at_the_cap() {
    let law = paper_law();
    let delta = 0.01;
    let (f, df) = law.normal(delta);
    let tstar = law
        .response(
            delta,
            f,
            df,
            &Slip {
                tau: 0.0,
                touching: true,
                sliding: false,
            },
        )
        .tstar;
    let below = law.response(
        delta,
        f,
        df,
        &Slip {
            tau: tstar * (1.0 - 1e-9),
            touching: true,
            sliding: false,
        },
    );
    let above = law.response(
        delta,
        f,
        df,
        &Slip {
            tau: tstar * (1.0 + 1e-9),
            touching: true,
            sliding: false,
        },
    );
    assert!(!below.sliding && above.sliding);
    assert!((below.ft - above.ft).abs() < 1e-12 * f);
    assert!((below.ft + law.mu * f).abs() < 1e-12 * f, "saturates at mu |F_n|");
    assert!(
        below.dft_dtau.abs() < 1e-6 * 2.0 / 7.0 * delta.sqrt(),
        "slope vanishes at s = 1"
    );
    assert!((below.dft_ddelta - above.dft_ddelta).abs() < 1e-6 * law.mu * df);
}

#[test]
fn history_is_born_at_zero_advanced_truncated_and_dropped() {
    let law = paper_law();
    let delta = 0.01;
    let (f, df) = law.normal(delta);
    let mut h = Slip::default();
    assert_eq!(law.advance(delta, f, &mut h, Some(0.123)), 0.0);
    assert_eq!(
        h,
        Slip {
            tau: 0.0,
            touching: true,
            sliding: false,
        },
        "born at 0, the birth step's increment ignored"
    );
    law.advance(delta, f, &mut h, Some(1e-4));
    assert_eq!(h.tau, 1e-4);
    let ft = law.advance(delta, f, &mut h, Some(1.0));
    let t = law.response(delta, f, df, &h);
    assert!(t.sliding && h.tau == t.tstar, "truncated to t* on slip");
    assert_eq!(ft, -0.5 * f, "saturated at mu |F_n|");
    let ft = law.advance(delta, f, &mut h, Some(-1e-6));
    let t = law.response(delta, f, df, &h);
    assert!(
        !t.sliding && ft == t.ft,
        "unloads at once after a reversal; advance and response agree"
    );
    <Frictional<Hertz, Mindlin, Smooth> as ContactLaw>::open(&mut h);
    assert_eq!(h, Slip::default());
    let keep = Frictional {
        truncate_history: false,
        ..law
    };
    let mut h = Slip {
        tau: 0.0,
        touching: true,
        sliding: false,
    };
    keep.advance(delta, f, &mut h, Some(1.0));
    assert_eq!(h.tau, 1.0, "untruncated history keeps growing");
}
