//! The sparse LU (faer) against dense solves, on K - sigma M of real
//! packings, and its refusals: singular matrices and malformed CSR.

mod common;
use common::*;
use granstab_core::{CoreError, Csr, FireParams, ModelSpec, Order, Ordering, SparseLu, TangentialKind};
use nalgebra::{DMatrix, DVector};

const ORDERINGS: [Ordering; 2] = Ordering::ALL;

fn factor(a: &Csr, ordering: Ordering) -> granstab_core::Result<SparseLu> {
    SparseLu::from_csr(a.nrows, &a.indptr, &a.indices, &a.data, ordering)
}

fn dense(a: &Csr) -> DMatrix<f64> {
    let d = a.to_dense();
    DMatrix::from_fn(a.nrows, a.nrows, |r, c| d[r][c])
}

fn csr_from_rows(rows: &[Vec<(usize, f64)>]) -> Csr {
    let mut c = Csr {
        nrows: rows.len(),
        indptr: vec![0],
        indices: vec![],
        data: vec![],
    };
    for row in rows {
        for &(j, v) in row {
            c.indices.push(j as i32);
            c.data.push(v);
        }
        c.indptr.push(c.indices.len() as i32);
    }
    c
}

/// A random structurally symmetric, non-symmetric sparse matrix made
/// well-conditioned by a dominant diagonal of random sign.
fn random_matrix(n: usize, per_row: usize, rng: &mut Rng) -> Csr {
    let mut rows: Vec<Vec<(usize, f64)>> = (0..n).map(|r| vec![(r, 0.0)]).collect();
    for r in 0..n {
        for _ in 0..per_row / 2 {
            let c = (rng.uniform() * n as f64) as usize % n;
            if c != r && !rows[r].iter().any(|&(j, _)| j == c) {
                rows[r].push((c, rng.range(-1.0, 1.0)));
                rows[c].push((r, rng.range(-1.0, 1.0)));
            }
        }
    }
    for (r, row) in rows.iter_mut().enumerate() {
        let off: f64 = row.iter().map(|&(_, v)| v.abs()).sum();
        let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        row[0] = (r, sign * (1.0 + off + rng.uniform()));
        row.sort_by_key(|&(j, _)| j);
    }
    csr_from_rows(&rows)
}

/// K - sigma M in CSR, the diagonal merged into each sorted row (rows of
/// K may be empty: frictionless scenes store no rotational entries).
fn shifted(k: &Csr, mass: &[f64], sigma: f64) -> Csr {
    let rows: Vec<Vec<(usize, f64)>> = (0..k.nrows)
        .map(|r| {
            let mut row: Vec<(usize, f64)> = (k.indptr[r] as usize..k.indptr[r + 1] as usize)
                .map(|e| (k.indices[e] as usize, k.data[e]))
                .collect();
            match row.binary_search_by_key(&r, |&(j, _)| j) {
                Ok(at) => row[at].1 -= sigma * mass[r],
                Err(at) => row.insert(at, (r, -sigma * mass[r])),
            }
            row
        })
        .collect();
    csr_from_rows(&rows)
}

fn matvec(a: &Csr, x: &[f64]) -> Vec<f64> {
    (0..a.nrows)
        .map(|r| {
            (a.indptr[r] as usize..a.indptr[r + 1] as usize)
                .map(|e| a.data[e] * x[a.indices[e] as usize])
                .sum()
        })
        .collect()
}

/// ||A x - b||_inf / (||A||_inf ||x||_inf): backward error of a solve.
fn backward_error(a: &Csr, x: &[f64], b: &[f64]) -> f64 {
    let ax = matvec(a, x);
    let r = ax.iter().zip(b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
    let norm_a = (0..a.nrows)
        .map(|r| {
            a.data[a.indptr[r] as usize..a.indptr[r + 1] as usize]
                .iter()
                .map(|v| v.abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    r / (norm_a * x.iter().fold(0.0, |m: f64, v| m.max(v.abs())))
}

/// K - sigma M of a relaxed, sheared packing, with its M diagonal.
fn packing_matrix(n: usize, spec: &ModelSpec, sigma: f64, seed: u64) -> Csr {
    let mut rng = Rng::new(seed);
    let st = random_state(n, 0.88, 0.0, &mut rng);
    let mut sys = build(spec, st);
    {
        let s = &mut sys;
        {
            s.fire(&FireParams {
                tol: 1e-10,
                ..Default::default()
            })
            .unwrap();
            s.shear(1e-3).unwrap();
            s.fire(&FireParams {
                tol: 1e-10,
                ..Default::default()
            })
            .unwrap();
            let k = s.stiffness_matrix(Order::Particle, false).unwrap();
            let mass: Vec<f64> = (0..s.n())
                .flat_map(|p| s.state().inverse_mass(p).map(|w| 1.0 / w))
                .collect();
            shifted(&k, &mass, sigma)
        }
    }
}

#[test]
fn random_matrices_match_a_dense_solve() {
    let mut rng = Rng::new(11);
    for (n, per_row) in [(1, 1), (2, 2), (7, 4), (60, 8), (400, 12)] {
        let a = random_matrix(n, per_row, &mut rng);
        let b: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let exact = dense(&a)
            .lu()
            .solve(&DVector::from_vec(b.clone()))
            .expect("well-conditioned");
        for ordering in ORDERINGS {
            let lu = factor(&a, ordering).unwrap();
            let mut x = b.clone();
            lu.solve_in_place(&mut x, 1).unwrap();
            let err = x
                .iter()
                .zip(exact.iter())
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(
                err < 1e-12 * exact.amax().max(1.0),
                "n = {n}, {ordering:?}: max error {err:e}"
            );
            assert!(
                lu.nnz_factors() >= a.indices.len(),
                "{ordering:?}: fewer factor nonzeros than A has"
            );
        }
    }
}

#[test]
fn packing_k_minus_sigma_m_solves_to_round_off() {
    let frictionless = ModelSpec {
        tangential: TangentialKind::None,
        ..ModelSpec::paper(0.0)
    };
    for (spec, sigma) in [
        (ModelSpec::paper(0.5), 1e-3),
        (ModelSpec::paper(0.5), -0.2),
        (frictionless, 1e-3),
    ] {
        let a = packing_matrix(300, &spec, sigma, 5);
        let mut rng = Rng::new(2);
        let b: Vec<f64> = (0..a.nrows).map(|_| rng.range(-1.0, 1.0)).collect();
        for ordering in ORDERINGS {
            let lu = factor(&a, ordering).unwrap();
            let mut x = b.clone();
            lu.solve_in_place(&mut x, 1).unwrap();
            let e = backward_error(&a, &x, &b);
            assert!(
                e < 1e-12,
                "{ordering:?}, sigma = {sigma}, frictional = {}: backward error {e:e}",
                spec.frictional()
            );
        }
    }
}

#[test]
fn many_right_hand_sides_equal_one_at_a_time() {
    let a = packing_matrix(200, &ModelSpec::paper(0.5), 1e-2, 8);
    let n = a.nrows;
    let mut rng = Rng::new(4);
    let b: Vec<f64> = (0..3 * n).map(|_| rng.range(-1.0, 1.0)).collect();
    for ordering in ORDERINGS {
        let lu = factor(&a, ordering).unwrap();
        let mut all = b.clone();
        lu.solve_in_place(&mut all, 3).unwrap();
        for k in 0..3 {
            let mut one = b[k * n..(k + 1) * n].to_vec();
            lu.solve_in_place(&mut one, 1).unwrap();
            let x = &all[k * n..(k + 1) * n];
            let diff = x.iter().zip(&one).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
            assert!(
                diff <= 1e-14 * one.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
                "{ordering:?}: rhs {k} differs by {diff:e}"
            );
            assert!(backward_error(&a, x, &b[k * n..(k + 1) * n]) < 1e-12);
        }
    }
}

#[test]
fn same_input_same_bits() {
    let a = packing_matrix(150, &ModelSpec::paper(0.5), 1e-3, 9);
    for ordering in ORDERINGS {
        let solve = || {
            let mut x = vec![1.0; a.nrows];
            factor(&a, ordering).unwrap().solve_in_place(&mut x, 1).unwrap();
            x
        };
        assert_eq!(solve(), solve());
    }
}

fn assert_invalid(r: granstab_core::Result<SparseLu>, field: &str, words: &str) {
    match r {
        Err(CoreError::InvalidInput { field: f, message }) => {
            assert_eq!(f, field, "message: {message}");
            assert!(message.contains(words), "{field}: {message:?} does not say {words:?}");
        }
        Err(e) => panic!("expected InvalidInput on {field}, got {e}"),
        Ok(_) => panic!("expected InvalidInput on {field}, got a factorization"),
    }
}

fn assert_singular(r: granstab_core::Result<SparseLu>) {
    match r {
        Err(CoreError::Singular { message }) => assert!(message.contains("singular"), "{message:?}"),
        Err(e) => panic!("expected Singular, got {e}"),
        Ok(_) => panic!("expected Singular, got a factorization"),
    }
}

#[test]
fn singular_matrices_are_refused() {
    // an empty row: no pivot can be found
    let empty_row = csr_from_rows(&[vec![(0, 1.0), (1, 2.0)], vec![], vec![(1, 1.0), (2, 3.0)]]);
    // row 1 = 2 row 0 exactly: the second pivot is an exact zero
    let dependent = csr_from_rows(&[vec![(0, 1.0), (1, 2.0)], vec![(0, 2.0), (1, 4.0)], vec![(2, 5.0)]]);
    // the pattern is full, the values of a column are all zero
    let zero_column = csr_from_rows(&[vec![(0, 1.0), (1, 0.0)], vec![(0, 3.0), (1, 0.0)]]);
    for ordering in ORDERINGS {
        assert_singular(factor(&empty_row, ordering));
        assert_singular(factor(&dependent, ordering));
        assert_singular(factor(&zero_column, ordering));
    }
}

#[test]
fn malformed_csr_is_refused() {
    let ok = |indptr: Vec<i64>, indices: Vec<i64>, data: Vec<f64>, n: usize, field: &str, words: &str| {
        for ordering in ORDERINGS {
            assert_invalid(SparseLu::from_csr(n, &indptr, &indices, &data, ordering), field, words);
        }
    };
    let (ip, ix, d) = (vec![0, 2, 3], vec![0, 1, 1], vec![2.0, 1.0, 3.0]);
    assert!(SparseLu::from_csr(2, &ip, &ix, &d, Ordering::Colamd).is_ok());
    ok(vec![0], vec![], vec![], 0, "n", "empty");
    ok(vec![0, 2], ix.clone(), d.clone(), 2, "indptr", "n + 1");
    ok(vec![1, 2, 3], ix.clone(), d.clone(), 2, "indptr", "start at 0");
    ok(vec![0, 2, 1], ix.clone(), d.clone(), 2, "indptr", "decreases");
    ok(vec![0, -1, 3], ix.clone(), d.clone(), 2, "indptr", "negative");
    ok(ip.clone(), vec![0, 1], d.clone(), 2, "indices", "indptr[n] = 3");
    ok(ip.clone(), ix.clone(), vec![2.0, 1.0], 2, "indices", "data 2");
    ok(ip.clone(), vec![0, 2, 1], d.clone(), 2, "indices", "outside 0..2");
    ok(ip.clone(), vec![0, -1, 1], d.clone(), 2, "indices", "negative");
    ok(ip.clone(), vec![1, 0, 1], d.clone(), 2, "indices", "unsorted");
    ok(ip.clone(), vec![1, 1, 1], d.clone(), 2, "indices", "duplicate");
    ok(ip.clone(), ix.clone(), vec![2.0, f64::NAN, 3.0], 2, "data", "finite");
    ok(
        ip.clone(),
        ix.clone(),
        vec![2.0, 1.0, f64::INFINITY],
        2,
        "data",
        "finite",
    );
}

#[test]
fn bad_right_hand_sides_are_refused() {
    let a = random_matrix(5, 2, &mut Rng::new(1));
    let lu = factor(&a, Ordering::Amd).unwrap();
    assert!(matches!(
        lu.solve_in_place(&mut [1.0; 4], 1),
        Err(CoreError::InvalidInput { field: "b", .. })
    ));
    assert!(matches!(
        lu.solve_in_place(&mut [1.0; 5], 2),
        Err(CoreError::InvalidInput { field: "b", .. })
    ));
    assert!(matches!(
        lu.solve_in_place(&mut [1.0, 1.0, f64::NAN, 1.0, 1.0], 1),
        Err(CoreError::InvalidInput { field: "b", .. })
    ));
    assert!(Ordering::parse("metis").is_err());
}
