//! Analytic Jacobians `[∂R/∂x | ∂R/∂Ω]` of every harmonic-balance system against central finite
//! differences at random points.

mod common;
use common::Lcg;
use gearopt::continuation::Residual;
use gearopt::hbm::{Form, FullHbm, Hbm};
use gearopt::model::{Harmonic, Model};
use nalgebra::DMatrix;

fn check<S: Residual>(sys: &mut S, y: &[f64], what: &str) {
    let n = sys.dim();
    let mut r = vec![0.0; n];
    let mut j = DMatrix::zeros(n, n + 1);
    sys.eval(y, &mut r, Some(&mut j));
    let h = 1e-6;
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    let mut worst: f64 = 0.0;
    for c in 0..=n {
        let mut yp = y.to_vec();
        let mut ym = y.to_vec();
        yp[c] += h;
        ym[c] -= h;
        sys.eval(&yp, &mut rp, None);
        sys.eval(&ym, &mut rm, None);
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            worst = worst.max((fd - j[(i, c)]).abs() / (1.0 + j[(i, c)].abs()));
        }
    }
    assert!(worst < 1e-6, "{what}: worst relative deviation {worst:e}");
}

fn random_model(r: &mut Lcg) -> Model {
    Model {
        b: r.range(0.2, 1.5),
        alpha: r.range(0.0, 0.4),
        fe: r.range(0.05, 0.4),
        fpm: r.range(0.1, 1.0),
        fpv: r.range(0.0, 0.2),
        stiffness_phase_deg: r.range(0.0, 360.0),
        error_phase_deg: r.range(0.0, 360.0),
        support_k: [
            [r.range(0.5, 2.0), 1.0, r.range(0.5, 2.0)],
            [1.0, r.range(0.5, 2.0), 1.2],
        ],
        stiffness_harmonics: vec![Harmonic {
            amplitude: r.range(0.0, 0.1),
            phase_deg: r.range(0.0, 360.0),
        }],
        error_harmonics: vec![Harmonic {
            amplitude: r.range(0.0, 0.05),
            phase_deg: 10.0,
        }],
        ..Model::default()
    }
}

#[test]
fn condensed_and_full_jacobians_match_finite_differences() {
    let mut r = Lcg(21);
    for trial in 0..20 {
        let m = random_model(&mut r);
        for form in [
            Form::Df,
            Form::Aft {
                harmonics: 4,
                samples: 256,
            },
        ] {
            let mut sys = Hbm::new(&m, &form);
            let n = sys.dim();
            // λ around the contact mean with an amplitude that reaches into the gap.
            let mut y: Vec<f64> = (0..n).map(|_| r.range(-0.8, 0.8)).collect();
            y[0] = m.b + r.range(-0.5, 1.0);
            y.push(r.range(0.2, 1.8));
            check(&mut sys, &y, &format!("condensed {form:?} trial {trial}"));
            let mut full = FullHbm::new(&m, &form);
            let mut q: Vec<f64> = (0..full.dim()).map(|_| r.range(-0.5, 0.5)).collect();
            q[..n].copy_from_slice(&y[..n]);
            q.push(y[n]);
            check(&mut full, &q, &format!("full {form:?} trial {trial}"));
        }
    }
}
