//! The minimum image and the cell list against brute force, at every strain
//! (docs/physics.md §2).

mod common;

use common::Rng;
use granstab_core::geometry::LeBox;
use granstab_core::neighbors::candidate_pairs;

/// Brute force: the nearest of all images (n1 a1 + n2 a2), |n| <= 12.
fn nearest_image(b: &LeBox, dx: f64, dy: f64) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for n2 in -12..=12 {
        for n1 in -12..=12 {
            let x = dx - n1 as f64 * b.l - n2 as f64 * b.gamma * b.l;
            let y = dy - n2 as f64 * b.l;
            let r2 = x * x + y * y;
            if r2 < best.0 {
                best = (r2, x, y);
            }
        }
    }
    (best.1, best.2)
}

#[test]
fn minimum_image_finds_close_images_at_any_strain() {
    // Any image closer than L/2 is unique and must be found, for every strain.
    let l = 10.0;
    let mut rng = Rng::new(12345);
    for &gamma in &[0.0, 0.3, -0.49, 0.5, 0.51, 1.0, 7.25, -3.7] {
        let b = LeBox::new(l, gamma);
        let m = b.metric();
        for _ in 0..2000 {
            // a close pair (|d| < L/2) placed at random lattice images
            let ang = rng.range(0.0, std::f64::consts::TAU);
            let r = rng.range(0.0, 0.49 * l);
            let (cx, cy) = (r * ang.cos(), r * ang.sin());
            let n1 = rng.range(-4.0, 5.0).floor();
            let n2 = rng.range(-4.0, 5.0).floor();
            let dx = cx + n1 * l + n2 * gamma * l;
            let dy = cy + n2 * l;
            let (x, y, _) = m.min_image(dx, dy);
            let (bx, by) = nearest_image(&b, dx, dy);
            assert!(
                (x - cx).abs() < 1e-9 && (y - cy).abs() < 1e-9,
                "gamma {gamma}: {x},{y} vs {cx},{cy}"
            );
            assert!((x - bx).abs() < 1e-9 && (y - by).abs() < 1e-9);
        }
    }
}

#[test]
fn cell_list_matches_all_pairs_at_every_strain() {
    let n = 400;
    let l = 20.0;
    let mut rng = Rng::new(99);
    // positions deliberately outside the primary cell too
    let q: Vec<[f64; 3]> = (0..n)
        .map(|_| [rng.range(-l, 2.0 * l), rng.range(-l, 2.0 * l), 0.0])
        .collect();
    let radius: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 0.5 } else { 0.7 }).collect();
    for &gamma in &[0.0, 0.3, 0.5, -0.45, 7.25, 1e3 + 0.37] {
        let m = LeBox::new(l, gamma).metric();
        let fast = candidate_pairs(&q, &radius, &m, 0.3);
        let mut slow = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let (dx, dy, _) = m.min_image(q[i][0] - q[j][0], q[i][1] - q[j][1]);
                let cut = radius[i] + radius[j] + 0.3;
                if dx * dx + dy * dy < cut * cut {
                    slow.push([i as u32, j as u32]);
                }
            }
        }
        assert!(!slow.is_empty());
        assert_eq!(fast, slow, "gamma = {gamma}");
    }
}
