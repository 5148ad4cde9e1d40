//! Shared helpers for the integration tests.
#![allow(dead_code)]

use gearopt::io::problem::{load_problem, Problem};
use std::path::Path;

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG), so tests are reproducible.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// The bundled paper problem.
pub fn paper() -> Problem {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    load_problem(&p, &[]).expect("problems/paper.toml loads")
}

/// The paper problem with overrides.
pub fn paper_with(set: &[&str]) -> Problem {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    load_problem(&p, &set).expect("problem with overrides loads")
}

/// Max-norm of a difference.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
