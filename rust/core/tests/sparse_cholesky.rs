//! The sparse Cholesky (faer) against dense solves, on random symmetric
//! positive definite matrices and on the frictionless K of a relaxed
//! packing, and its refusals: indefinite, non-symmetric and malformed input.

mod common;
use common::*;
use granstab_core::{CoreError, Csr, Factorization, FireParams, ModelSpec, Order, SparseCholesky};
use nalgebra::{DMatrix, DVector};

fn factor(a: &Csr) -> granstab_core::Result<Factorization> {
    SparseCholesky::from_csr(a.nrows, &a.indptr, &a.indices, &a.data)
}

fn factors(a: &Csr) -> SparseCholesky {
    match factor(a).expect("well-formed") {
        Factorization::Factors(f) => f,
        Factorization::NotPositiveDefinite { pivot } => panic!("not positive definite at pivot {pivot}"),
    }
}

fn dense(a: &Csr) -> DMatrix<f64> {
    let d = a.to_dense();
    DMatrix::from_fn(a.nrows, a.nrows, |r, c| d[r][c])
}

fn from_dense(m: &DMatrix<f64>) -> Csr {
    let mut c = Csr {
        nrows: m.nrows(),
        indptr: vec![0],
        indices: vec![],
        data: vec![],
    };
    for r in 0..m.nrows() {
        for j in 0..m.ncols() {
            if m[(r, j)] != 0.0 || r == j {
                c.indices.push(j as i32);
                c.data.push(m[(r, j)]);
            }
        }
        c.indptr.push(c.indices.len() as i32);
    }
    c
}

/// A sparse symmetric matrix with a positive dominant diagonal (+ `shift`).
fn random_symmetric(n: usize, per_row: usize, shift: f64, rng: &mut Rng) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(n, n);
    for r in 0..n {
        for _ in 0..per_row / 2 {
            let c = (rng.uniform() * n as f64) as usize % n;
            if c != r {
                let v = rng.range(-1.0, 1.0);
                m[(r, c)] = v;
                m[(c, r)] = v;
            }
        }
    }
    for r in 0..n {
        let off: f64 = (0..n).filter(|&c| c != r).map(|c| f64::abs(m[(r, c)])).sum();
        m[(r, r)] = off + rng.uniform() + shift;
    }
    m
}

fn solve_error(a: &Csr, f: &SparseCholesky, rng: &mut Rng) -> f64 {
    let n = a.nrows;
    let b: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
    let exact = dense(a).lu().solve(&DVector::from_vec(b.clone())).expect("regular");
    let mut x = b;
    f.solve_in_place(&mut x, 1).unwrap();
    let scale = exact.amax();
    x.iter()
        .zip(exact.iter())
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn random_positive_definite_matrices_match_a_dense_solve() {
    let mut rng = Rng::new(5);
    for (n, per_row) in [(1, 1), (2, 2), (9, 4), (80, 8), (300, 10)] {
        let a = from_dense(&random_symmetric(n, per_row, 0.5, &mut rng));
        let f = factors(&a);
        assert_eq!(f.n(), n);
        assert!(f.nnz_factor() >= n);
        let err = solve_error(&a, &f, &mut rng);
        assert!(err < 1e-12, "n = {n}: relative error {err:e}");
    }
}

#[test]
fn the_frictionless_hessian_of_a_relaxed_packing_is_factored() {
    // K + eps I at an energy minimum (eps lifts the translations, rattlers and spins)
    let mut rng = Rng::new(3);
    let mut sys = build(&ModelSpec::paper(0.0), random_state(120, 0.88, 0.0, &mut rng));
    sys.fire(&FireParams {
        tol: 1e-12,
        ..Default::default()
    })
    .unwrap();
    let k = sys.stiffness_matrix(Order::Particle, false).unwrap();
    let mut m = dense(&k);
    let asym = (&m - m.transpose()).amax() / m.amax();
    assert!(asym < 1e-14, "frictionless K is symmetric to rounding, got {asym:e}");
    let eps = 1e-6 * m.amax();
    for r in 0..m.nrows() {
        m[(r, r)] += eps;
    }
    let a = from_dense(&m);
    let f = factors(&a);
    assert!(solve_error(&a, &f, &mut rng) < 1e-8);
}

#[test]
fn an_indefinite_matrix_is_reported_not_factored() {
    let mut rng = Rng::new(8);
    let mut m = random_symmetric(40, 6, 0.5, &mut rng);
    m[(17, 17)] = -1.0;
    assert!(matches!(
        factor(&from_dense(&m)).unwrap(),
        Factorization::NotPositiveDefinite { .. }
    ));
    let zero = from_dense(&DMatrix::zeros(3, 3));
    assert!(matches!(
        factor(&zero).unwrap(),
        Factorization::NotPositiveDefinite { .. }
    ));
}

#[test]
fn the_same_input_gives_the_same_bits() {
    let mut rng = Rng::new(13);
    let a = from_dense(&random_symmetric(200, 8, 0.1, &mut rng));
    let b: Vec<f64> = (0..200).map(|_| rng.range(-1.0, 1.0)).collect();
    let solve = || {
        let mut x = b.clone();
        factors(&a).solve_in_place(&mut x, 1).unwrap();
        x
    };
    let (x1, x2) = (solve(), solve());
    assert!(x1.iter().zip(&x2).all(|(p, q)| p.to_bits() == q.to_bits()));
}

fn invalid(a: &Csr, field: &str, words: &str) {
    match factor(a) {
        Err(CoreError::InvalidInput { field: f, message }) => {
            assert_eq!(f, field, "{message}");
            assert!(message.contains(words), "{message:?} lacks {words:?}");
        }
        Err(e) => panic!("expected InvalidInput, got {e:?}"),
        Ok(_) => panic!("expected InvalidInput for {field}"),
    }
}

#[test]
fn malformed_or_non_symmetric_input_is_refused() {
    let mut rng = Rng::new(2);
    let good = from_dense(&random_symmetric(6, 4, 0.5, &mut rng));
    let mut m = dense(&good);
    m[(0, 3)] += 1e-3;
    m[(3, 0)] = 0.0;
    invalid(&from_dense(&m), "matrix", "no mirror");
    let mut m = dense(&good);
    m[(0, 3)] = 1.0;
    m[(3, 0)] = 2.0;
    invalid(&from_dense(&m), "matrix", "not symmetric");
    let mut bad = good.clone();
    bad.data[1] = f64::NAN;
    invalid(&bad, "data", "finite");
    let mut bad = good.clone();
    bad.indptr.pop();
    invalid(&bad, "indptr", "n + 1");
    let empty = Csr {
        nrows: 0,
        indptr: vec![0],
        indices: vec![],
        data: vec![],
    };
    invalid(&empty, "n", "empty");
    let f = factors(&good);
    let mut short = vec![1.0; 5];
    assert!(matches!(
        f.solve_in_place(&mut short, 1),
        Err(CoreError::InvalidInput { field: "b", .. })
    ));
    let mut nan = vec![f64::NAN; 6];
    assert!(matches!(
        f.solve_in_place(&mut nan, 1),
        Err(CoreError::InvalidInput { field: "b", .. })
    ));
}
