//! Linear limit (MODEL.md §2): with α = 0 and the teeth never separating, the harmonic-balance
//! solution must equal the complex frequency response of the linear 7-DOF system, computed here
//! independently from the equations of motion.

mod common;
use gearopt::hbm::{basis, Form, Hbm};
use gearopt::model::Model;
use gearopt::sweep::{sweep, SweepConfig};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64 as C;

/// Complex amplitudes [x1, y1, z1, x2, y2, z2, λ] of the first harmonic and the means, from the
/// linear equations with f(λ) = λ − b, kh = 1.
fn linear_response(m: &Model, w: f64) -> (Vec<f64>, Vec<C>) {
    let an = m.pressure_angle_deg.to_radians();
    let d1 = m.pitch_cone_angle_deg.to_radians();
    let a = [an.sin() * d1.cos(), an.sin() * d1.sin(), an.cos()];
    let mu = [m.mu1, m.mu2];
    let s = [1.0, -1.0];
    let i = C::i();
    let mut k = DMatrix::<C>::zeros(7, 7);
    let mut rhs = DVector::<C>::zeros(7);
    // p = λ·(1 + 2ξh·iω) (harmonic part; the −b only shifts the mean).
    let pcoef = C::new(1.0, 2.0 * m.xi_h * w);
    for j in 0..2 {
        for d in 0..3 {
            let r = 3 * j + d;
            let kk = m.support_k[j][d];
            let c = 2.0 * m.support_xi[j][d] * kk.sqrt();
            k[(r, r)] = C::new(kk - w * w, w * c);
            k[(r, 6)] = s[j] * a[d] * mu[j] * pcoef;
            k[(6, r)] = s[j] * a[d] * C::new(kk, w * c);
        }
    }
    k[(6, 6)] = C::new(-w * w, 0.0) + (1.0 + m.mu1 + m.mu2) * pcoef;
    rhs[6] = C::new(m.fpv, 0.0) + w * w * m.fe * (i * m.error_phase_deg.to_radians()).exp();
    let x = k.lu().solve(&rhs).expect("linear system is regular");
    // Means: p0 = fpm, x0 = −s·a·μ·fpm/k, λ0 = fpm + b.
    let mut mean = vec![0.0; 7];
    for j in 0..2 {
        for d in 0..3 {
            mean[3 * j + d] = -s[j] * a[d] * mu[j] * m.fpm / m.support_k[j][d];
        }
    }
    mean[6] = m.fpm + m.b;
    (mean, x.iter().copied().collect())
}

fn check(model: &Model) {
    let cfg = SweepConfig::default();
    let r = sweep(model, &cfg).expect("sweep");
    let mut sys = Hbm::new(model, &Form::Df);
    let mut worst: f64 = 0.0;
    for p in &r.points {
        assert!(p.lambda_min > model.b, "test assumes permanent contact");
        let (mean, amp) = linear_response(model, p.omega());
        let coords = sys.coordinates(p.lambda(), p.omega());
        for c in 0..7 {
            let scale = 1.0 + amp[c].norm() + mean[c].abs();
            worst = worst.max((coords[c][0] - mean[c]).abs() / scale);
            let z = basis::complex(&coords[c], 1);
            worst = worst.max((z - amp[c]).norm() / scale);
        }
    }
    assert!(worst < 1e-9, "largest relative deviation {worst:e}");
    assert!(r.folds.is_empty() && r.jumps.is_empty());
    assert!(
        r.points.iter().all(|p| p.stable),
        "the linear response is stable"
    );
}

#[test]
fn isotropic_supports_match_linear_frf() {
    let m = Model {
        alpha: 0.0,
        fpm: 5.0,
        fe: 0.02,
        fpv: 0.05,
        error_phase_deg: 30.0,
        ..Model::default()
    };
    check(&m);
}

#[test]
fn anisotropic_supports_match_linear_frf() {
    let m = Model {
        alpha: 0.0,
        fpm: 5.0,
        fe: 0.02,
        mu1: 0.3,
        mu2: 0.2,
        support_k: [[0.8, 1.3, 2.1], [1.1, 0.6, 1.7]],
        support_xi: [[0.02, 0.01, 0.03], [0.015, 0.01, 0.025]],
        ..Model::default()
    };
    check(&m);
}
