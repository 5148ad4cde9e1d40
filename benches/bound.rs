//! Issue 16: the cost of one unit of work, so that each sweep and map figure can stand beside its
//! lower bound (evaluations × cost of one evaluation): one residual with its Jacobian, one
//! dense Hill stability computation and one step of the continued exponents from the previous
//! branch point, first-order and AFT (H = 5, 9), at a contact solution of the paper's sweep.

use criterion::{criterion_group, criterion_main, Criterion};
use gearopt::config::load_problem;
use gearopt::hbm::{Form, Hbm};
use gearopt::response::sweep;
use gearopt::stability::{hill, tracking, StabilitySettings};
use nalgebra::DMatrix;
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let p = load_problem(&path, &[]).expect("paper.toml");
    let mut g = c.benchmark_group("unit_of_work");
    for (name, form) in [
        ("df", Form::Df),
        ("aft_h5", Form::aft(5)),
        ("aft_h9", Form::aft(9)),
    ] {
        let mut cfg = p.sweep.clone();
        cfg.form = form;
        let r = sweep(&p.model, &cfg).expect("sweep");
        // A point in the middle of the branch (impacting, near the mesh resonance).
        let q = &r.points[r.points.len() / 2].point;
        let (lam, omega) = (q.x().to_vec(), q.param());
        let mut sys = Hbm::new(&p.model, &form);
        let n = sys.len();
        let mut res = vec![0.0; n];
        let mut jac = DMatrix::zeros(n, n + 1);
        g.bench_function(format!("{name}_residual_jacobian"), |b| {
            b.iter(|| sys.residual(black_box(&lam), omega, &mut res, Some(&mut jac)))
        });
        let st = StabilitySettings::default();
        g.bench_function(format!("{name}_dense_hill"), |b| {
            b.iter(|| {
                let (s, dp) = sys.linearisation(&lam);
                hill(s, omega, dp, &st).unwrap()
            })
        });
        // The continued exponents: from the previous point's (prepared once) to this one.
        let before = &r.points[r.points.len() / 2 - 1].point;
        let (s, dp) = sys.linearisation(before.x());
        let prev = tracking::start(s, before.s, before.param(), dp, &st, None).unwrap();
        let (s, dp) = sys.linearisation(&lam);
        let (s, dp) = (s.clone(), dp.clone());
        assert!(tracking::step(&prev, &s, q.s, omega, &dp, &st).is_some());
        g.bench_function(format!("{name}_continued_step"), |b| {
            b.iter(|| tracking::step(&prev, &s, black_box(q.s), omega, &dp, &st))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
