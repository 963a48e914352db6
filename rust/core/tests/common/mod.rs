//! Builders shared by the physics tests.
#![allow(dead_code)]

pub mod fd;

use granstab_core::laws::{Frictional, Hertz, Mindlin, Smooth};
use granstab_core::{DynSystem, LeBox, ModelSpec, NormalKind, Options, State, TangentialKind, TangentialStiffnessKind};

/// The paper's law as a generic kernel: Hertz, Mindlin, the smooth law, mu = 0.5.
pub fn paper_law() -> Frictional<Hertz, Mindlin, Smooth> {
    Frictional {
        normal: Hertz { kn: 1.0 },
        tangential_stiffness: Mindlin { kt: 2.0 / 7.0 },
        tangential: Smooth,
        mu: 0.5,
        truncate_history: true,
    }
}

/// Small deterministic generator (xorshift64*), so tests need no crates.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E3779B97F4A7C15) | 1)
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

/// Every model combination the core supports, with a given mu.
pub fn all_specs(mu: f64, truncate_history: bool) -> Vec<ModelSpec> {
    let mut v = Vec::new();
    for normal in NormalKind::ALL {
        for tangential in TangentialKind::ALL {
            for stiffness in TangentialStiffnessKind::ALL {
                // without friction the stiffness slot is ignored: one of them is enough
                if tangential == TangentialKind::None && stiffness != TangentialStiffnessKind::ALL[0] {
                    continue;
                }
                v.push(ModelSpec {
                    normal,
                    tangential,
                    tangential_stiffness: stiffness,
                    mu,
                    kn: 1.0,
                    kt: 2.0 / 7.0,
                    truncate_history,
                });
            }
        }
    }
    v
}

pub fn state(q: Vec<[f64; 3]>, radius: Vec<f64>, l: f64, gamma: f64) -> State {
    let n = q.len();
    State {
        q,
        v: vec![[0.0; 3]; n],
        radius,
        mass: vec![1.0; n],
        inertia_factor: 0.5,
        bx: LeBox::new(l, gamma),
    }
}

/// Random binary (0.5 / 0.7) disks at packing fraction phi, random angles.
pub fn random_state(n: usize, phi: f64, gamma: f64, rng: &mut Rng) -> State {
    let radius: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 0.5 } else { 0.7 }).collect();
    let area: f64 = radius.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let l = (area / phi).sqrt();
    let q = (0..n)
        .map(|k| [rng.range(0.0, l), rng.range(0.0, l), radius[k] * rng.range(-3.0, 3.0)])
        .collect();
    let mut s = state(q, radius, l, gamma);
    s.mass = (0..n).map(|_| rng.range(0.5, 2.0)).collect();
    s
}

pub fn build(spec: &ModelSpec, st: State) -> Box<dyn DynSystem> {
    granstab_core::build(spec, st, Options::default()).expect("valid test scene")
}

/// Max |a_ij| of a dense matrix.
pub fn max_abs(m: &[Vec<f64>]) -> f64 {
    m.iter().flat_map(|r| r.iter()).fold(0.0, |a, &b| a.max(b.abs()))
}
