//! Newton and Broyden converge to the same solutions, point by point and along the branch.

mod common;
use gearopt::continuation::solve_at;
use gearopt::hbm::{Form, Hbm};
use gearopt::response::sweep;
use gearopt::solver::{Method, SolveError, SolverSettings};

#[test]
fn newton_and_broyden_agree_at_fixed_omega() {
    let p = common::paper();
    for &w in &[0.3, 0.62, 0.9, 1.3, 1.8] {
        let mut sys = Hbm::new(&p.model, &Form::Df);
        let guess = sys.linear_guess(w);
        let mut a = guess.clone();
        let mut b = guess.clone();
        let n = SolverSettings {
            method: Method::Newton,
            tol: 1e-12,
            max_iter: 50,
        };
        let br = SolverSettings {
            method: Method::Broyden,
            ..n
        };
        solve_at(&mut sys, &mut a, w, &n).expect("newton");
        solve_at(&mut sys, &mut b, w, &br).expect("broyden");
        assert!(common::max_diff(&a, &b) < 1e-9, "Ω={w}: {a:?} vs {b:?}");
    }
}

#[test]
fn newton_and_broyden_sweeps_find_the_same_folds() {
    let mut p = common::paper();
    let newton = sweep(&p.model, &p.sweep).unwrap();
    p.sweep.solver.method = Method::Broyden;
    let broyden = sweep(&p.model, &p.sweep).unwrap();
    assert_eq!(newton.folds.len(), broyden.folds.len());
    for (a, b) in newton.folds.iter().zip(&broyden.folds) {
        assert!((a.omega - b.omega).abs() < 1e-7, "{a:?} vs {b:?}");
    }
}

#[test]
fn non_convergence_is_a_typed_error() {
    let p = common::paper();
    let mut sys = Hbm::new(&p.model, &Form::Df);
    let mut x = vec![50.0, -40.0, 30.0];
    let s = SolverSettings {
        method: Method::Newton,
        tol: 1e-14,
        max_iter: 1,
    };
    match solve_at(&mut sys, &mut x, 0.62, &s) {
        Err(SolveError::NotConverged { iterations, .. }) => assert_eq!(iterations, 1),
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

/// A continuation stopped by `max_steps` (and one stopped by `ds_min`) reports the points of
/// the branch it had: the observer saw each of them (the point stepped from is counted too,
/// though the tracer holds it apart from the branch while it attempts the step).
#[test]
fn a_stopped_continuation_counts_its_points() {
    use gearopt::continuation::{ContinuationError, Settings, Tracer};
    let p = common::paper();
    let mut sys = Hbm::new(&p.model, &Form::Df);
    let w0 = 0.3;
    let mut x = sys.linear_guess(w0);
    solve_at(&mut sys, &mut x, w0, &SolverSettings::default()).expect("solution at Ω = 0.3");
    for max_steps in [1, 4, 9] {
        let settings = Settings {
            max_steps,
            ..Settings::default()
        };
        let mut observed = 0;
        let r = Tracer::new(&mut sys, &settings, &SolverSettings::default(), (0.1, 2.5))
            .trace_observed(&x, w0, 1.0, |_| observed += 1);
        match r {
            Err(ContinuationError::TooManySteps { points, .. }) => {
                assert_eq!(points, observed, "max_steps = {max_steps}");
                assert!(
                    points > max_steps / 2,
                    "max_steps = {max_steps}: {points} points"
                );
            }
            other => panic!("max_steps = {max_steps}: expected TooManySteps, got {other:?}"),
        }
    }
    // No corrector can converge in one iteration from an arc-length step: the step halves
    // below ds_min after the start point only.
    let settings = Settings {
        ds_min: 1e-3,
        ..Settings::default()
    };
    let one = SolverSettings {
        max_iter: 1,
        tol: 1e-14,
        ..SolverSettings::default()
    };
    let mut observed = 0;
    let r = Tracer::new(&mut sys, &settings, &one, (0.1, 2.5))
        .trace_observed(&x, w0, 1.0, |_| observed += 1);
    match r {
        Err(ContinuationError::StepTooSmall { points, .. }) => assert_eq!(points, observed),
        other => panic!("expected StepTooSmall, got {other:?}"),
    }
}
