//! Hill's method (docs/model.md §5): the exactly reduced structure gives the same Floquet exponents
//! as the full 7-DOF structure, and in the linear case the exponents are the eigenvalues of the
//! linear system (modulo iΩ).

mod common;
use gearopt::hbm::{Form, Hbm};
use gearopt::model::Model;
use gearopt::response::sweep;
use gearopt::stability::{hill, StabilitySettings};
use nalgebra::DMatrix;
use num_complex::Complex64 as C;
use std::f64::consts::PI;

/// Distance between two exponents as Floquet multipliers' logarithms (modulo iΩ).
fn mod_distance(a: C, b: C, omega: f64) -> f64 {
    let d = a - b;
    let m = (d.im / omega).round();
    C::new(d.re, d.im - m * omega).norm()
}

fn assert_same_sets(a: &[C], b: &[C], omega: f64, tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for z in a {
        let d = b
            .iter()
            .map(|w| mod_distance(*z, *w, omega))
            .fold(f64::INFINITY, f64::min);
        assert!(d < tol, "{what}: {z} not found (distance {d:e}) in {b:?}");
    }
}

#[test]
fn reduced_structure_gives_the_full_structure_exponents() {
    let p = common::paper();
    let r = sweep(&p.model, &p.sweep).unwrap();
    let mut sys = Hbm::new(&p.model, &Form::Df);
    let full = p.model.structure_full();
    let reduced = p.model.structure_reduced();
    assert_eq!(
        reduced.dofs(),
        2,
        "isotropic supports reduce to one modal coordinate"
    );
    let st = StabilitySettings::default();
    for q in r.points.iter().step_by(9) {
        let w = q.omega();
        let (_, dp) = sys.mesh_force(q.lambda());
        let dp = dp.clone();
        let a = hill(&reduced, w, &dp, &st).unwrap();
        let b = hill(&full, w, &dp, &st).unwrap();
        let mut ra = a.exponents.clone();
        ra.extend(a.decoupled.iter());
        let mut rb = b.exponents.clone();
        rb.extend(b.decoupled.iter());
        assert_eq!(ra.len(), 14);
        assert_same_sets(&ra, &rb, w, 1e-7, &format!("Ω = {w}"));
        assert_eq!(a.stable, b.stable);
    }
}

/// Eigenvalues of the linear 7-DOF system (f(λ) = λ − b, kh = 1) as a 14×14 first-order system.
fn linear_eigenvalues(m: &Model) -> Vec<C> {
    let s = m.structure_full();
    let nd = s.dofs();
    let mut a = DMatrix::<f64>::zeros(2 * nd, 2 * nd);
    let (d1, _) = s.dynamic_stiffness(1.0);
    let (d0, _) = s.dynamic_stiffness(0.0);
    // Stiffness K = Re D(0) plus the linear mesh stiffness on the λ column; damping C = Im D(1).
    let w = gearopt::hbm::mesh_weights(&s);
    let mut k = DMatrix::<f64>::zeros(nd, nd);
    let mut c = DMatrix::<f64>::zeros(nd, nd);
    k[(0, 0)] = d0.ll.re;
    c[(0, 0)] = d1.ll.im;
    for o in 0..nd - 1 {
        k[(0, o + 1)] = d0.lo[o].re;
        k[(o + 1, o + 1)] = d0.oo[o].re;
        c[(0, o + 1)] = d1.lo[o].im;
        c[(o + 1, 0)] = d1.ol[o].im;
        c[(o + 1, o + 1)] = d1.oo[o].im;
    }
    for (i, wi) in w.iter().enumerate() {
        k[(i, 0)] += wi;
    }
    for i in 0..nd {
        a[(i, nd + i)] = 1.0;
        for j in 0..nd {
            a[(nd + i, j)] = -k[(i, j)];
            a[(nd + i, nd + j)] = -c[(i, j)];
        }
    }
    a.complex_eigenvalues().iter().copied().collect()
}

#[test]
fn linear_exponents_equal_linear_eigenvalues() {
    let m = Model {
        alpha: 0.0,
        fpm: 5.0,
        fe: 0.02,
        support_k: [[0.8, 1.3, 2.1], [1.1, 0.6, 1.7]],
        support_xi: [[0.02, 0.01, 0.03], [0.015, 0.01, 0.025]],
        ..Model::default()
    };
    let eig = linear_eigenvalues(&m);
    let st = StabilitySettings::default();
    for &w in &[0.3, 0.77, 1.2, 1.9] {
        for form in [
            Form::Df,
            Form::Aft {
                harmonics: 4,
                samples: 64,
            },
        ] {
            let mut sys = Hbm::new(&m, &form);
            let mut lam = sys.linear_guess(w);
            gearopt::continuation::solve_at(&mut sys, &mut lam, w, &Default::default()).unwrap();
            let (_, dp) = sys.mesh_force(&lam);
            let dp = dp.clone();
            let s = hill(&m.structure_full(), w, &dp, &st).unwrap();
            assert!(s.consistent);
            assert_same_sets(&s.exponents, &eig, w, 1e-8, &format!("Ω = {w}, {form:?}"));
            // Floquet multipliers of a time-invariant system: exp(T·s).
            let t = 2.0 * PI / w;
            for (mu, z) in s.multipliers(w).iter().zip(&s.exponents) {
                assert!((mu - (z * t).exp()).norm() < 1e-12);
            }
        }
    }
}
