//! The frequency response of problems/paper.toml: one branch over the whole range through every
//! fold, folds located to 1e-7 in Ω (checked against an independently solved extended system),
//! stability changing exactly at folds and located bifurcations, narrow fold pairs caught.

mod common;
use gearopt::continuation::{PointKind, Residual};
use gearopt::hbm::{Form, Hbm};
use gearopt::response::{sweep, Event, FrequencyResponse};
use gearopt::stability::Crossing;
use nalgebra::{DMatrix, DVector};

#[test]
fn branch_covers_the_range_through_every_fold() {
    let p = common::paper();
    let r = sweep(&p.model, &p.sweep).unwrap();
    let first = r.points.first().unwrap();
    let last = r.points.last().unwrap();
    assert_eq!(first.point.kind, PointKind::Start);
    assert_eq!(last.point.kind, PointKind::End);
    assert_eq!(first.omega(), 0.05);
    assert!((last.omega() - 2.0).abs() < 1e-12);
    assert!(r
        .points
        .iter()
        .all(|q| q.omega() >= 0.05 && q.omega() <= 2.0 + 1e-12));
    assert!(r.coverage.complete(), "{:?}", r.coverage);
    // Started just below the upper fold of the mesh resonance, the branch turns there and
    // leaves through Ω_min: the coverage says which part of the range has no answer.
    let mut cfg = p.sweep.clone();
    cfg.omega_min = 0.6;
    let part = sweep(&p.model, &cfg).unwrap();
    let c = &part.coverage;
    assert!(!c.complete());
    assert_eq!(c.covered.0, 0.6);
    assert!((c.covered.1 - r.jumps[0].omega_hi).abs() < 1e-6, "{c:?}");
    assert_eq!(c.missing, vec![(c.covered.1, 2.0)]);
    // Branch continuity: no gap between consecutive points larger than the step cap allows.
    for w in r.points.windows(2) {
        let d: f64 = w[0]
            .point
            .y
            .iter()
            .zip(&w[1].point.y)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d < 0.2, "gap {d} at Ω = {}", w[0].omega());
    }
    // Folds come in pairs here, and the mesh-resonance jump is where docs/model.md §2 puts it.
    assert!(r.folds.len() >= 2 && r.folds.len().is_multiple_of(2));
    let mesh = r.jumps[0];
    assert!(
        (mesh.omega_lo - 0.5515).abs() < 5e-4 && (mesh.omega_hi - 0.6338).abs() < 5e-4,
        "{mesh:?}"
    );
    // Ω really turns back at every fold: the neighbours lie on the same side.
    for (i, q) in r.points.iter().enumerate() {
        if q.event == Some(Event::Fold) {
            let (a, b) = (r.points[i - 1].omega(), r.points[i + 1].omega());
            assert!(
                (a - q.omega()) * (b - q.omega()) > 0.0,
                "no turn at fold {}",
                q.omega()
            );
        }
    }
}

/// Indices of the points that are not located events.
fn regular(r: &FrequencyResponse) -> Vec<usize> {
    (0..r.points.len())
        .filter(|&i| r.points[i].event.is_none())
        .collect()
}

#[test]
fn stability_changes_exactly_at_folds_and_located_bifurcations() {
    let p = common::paper();
    let r = sweep(&p.model, &p.sweep).unwrap();
    let reg = regular(&r);
    let mut fold_changes = 0;
    for w in reg.windows(2) {
        let (a, b) = (&r.points[w[0]], &r.points[w[1]]);
        let between: Vec<Event> = r.points[w[0] + 1..w[1]]
            .iter()
            .filter_map(|q| q.event)
            .collect();
        let explained = between
            .iter()
            .any(|e| matches!(e, Event::Fold | Event::Bifurcation(_)));
        if a.stable != b.stable {
            assert!(
                explained,
                "stability changes between Ω = {} and {} without a fold or bifurcation",
                a.omega(),
                b.omega()
            );
            if between.contains(&Event::Fold) {
                fold_changes += 1;
            }
        }
        // Across a fold exactly one real exponent changes sign.
        if between.contains(&Event::Fold) {
            let ua = a.stability.exponents.iter().filter(|z| z.re > 0.0).count();
            let ub = b.stability.exponents.iter().filter(|z| z.re > 0.0).count();
            assert_eq!(
                (ua as i64 - ub as i64).abs(),
                1,
                "unstable count {ua} → {ub} across a fold at Ω ≈ {}",
                a.omega()
            );
        }
    }
    assert!(
        fold_changes >= 2,
        "the mesh-resonance jump's folds bound stable branches"
    );
    // At a located fold a real exponent is (nearly) zero.
    for q in r.points.iter().filter(|q| q.event == Some(Event::Fold)) {
        let z = q
            .stability
            .exponents
            .iter()
            .min_by(|x, y| x.norm().total_cmp(&y.norm()))
            .unwrap();
        assert!(
            z.norm() < 1e-6,
            "smallest exponent {z} at fold Ω = {}",
            q.omega()
        );
    }
    // Period doubling near Ω ≈ 1.4 (docs/model.md §5): multiplier −1 at the located point.
    let pd: Vec<_> = r
        .bifurcations
        .iter()
        .filter(|b| b.kind == Crossing::PeriodDoubling)
        .collect();
    assert!(
        pd.iter().any(|b| b.omega > 1.3 && b.omega < 1.45),
        "{:?}",
        r.bifurcations
    );
    for q in r
        .points
        .iter()
        .filter(|q| matches!(q.event, Some(Event::Bifurcation(_))))
    {
        assert!(
            q.stability.max_re.abs() < 1e-7,
            "max Re {} at bifurcation",
            q.stability.max_re
        );
    }
}

/// Solve the extended system {R(λ, Ω) = 0, det ∂R/∂λ = 0} by Newton with a finite-difference
/// Jacobian: an independent fold locator.
fn fold_by_extended_system(sys: &mut Hbm, y0: &[f64]) -> f64 {
    let n = sys.dim();
    let f = |sys: &mut Hbm, y: &[f64]| -> DVector<f64> {
        let mut r = vec![0.0; n];
        let mut j = DMatrix::zeros(n, n + 1);
        sys.eval(y, &mut r, Some(&mut j));
        let mut out = DVector::zeros(n + 1);
        for i in 0..n {
            out[i] = r[i];
        }
        out[n] = j.view((0, 0), (n, n)).determinant();
        out
    };
    let mut y = DVector::from_column_slice(y0);
    for _ in 0..30 {
        let fy = f(sys, y.as_slice());
        if fy.amax() < 1e-13 {
            break;
        }
        let mut jac = DMatrix::zeros(n + 1, n + 1);
        for c in 0..=n {
            let h = 1e-7 * (1.0 + y[c].abs());
            let mut yp = y.clone();
            let mut ym = y.clone();
            yp[c] += h;
            ym[c] -= h;
            let d = (f(sys, yp.as_slice()) - f(sys, ym.as_slice())) / (2.0 * h);
            jac.set_column(c, &d);
        }
        y -= jac.lu().solve(&fy).unwrap();
    }
    y[n]
}

#[test]
fn folds_are_located_to_1e_minus_7() {
    for b in ["model.b=1.0", "model.b=0.1"] {
        let p = common::paper_with(&[b]);
        let r = sweep(&p.model, &p.sweep).unwrap();
        let mut sys = Hbm::new(&p.model, &Form::Df);
        for q in r.points.iter().filter(|q| q.event == Some(Event::Fold)) {
            let w = fold_by_extended_system(&mut sys, &q.point.y);
            assert!(
                (w - q.omega()).abs() <= 1e-7,
                "{b}: fold at {} vs extended system {w}",
                q.omega()
            );
        }
    }
}

#[test]
fn narrow_fold_pairs_are_not_stepped_over() {
    // At b = 0.1 both jumps are only ≈ 1.2e-3 wide in Ω.
    let coarse = common::paper_with(&["model.b=0.1"]);
    let r = sweep(&coarse.model, &coarse.sweep).unwrap();
    assert!(
        r.jumps.iter().any(|j| j.omega_hi - j.omega_lo < 2e-3),
        "{:?}",
        r.jumps
    );
    // An independent, very fine continuation finds the same folds.
    let fine = common::paper_with(&[
        "model.b=0.1",
        "continuation.ds_max=0.002",
        "continuation.max_domega=0.0005",
        "continuation.max_angle_deg=2",
    ]);
    let rf = sweep(&fine.model, &fine.sweep).unwrap();
    assert!(rf.stats.points > 3 * r.stats.points);
    assert_eq!(
        r.folds.len(),
        rf.folds.len(),
        "{:?} vs {:?}",
        r.folds,
        rf.folds
    );
    for (a, b) in r.folds.iter().zip(&rf.folds) {
        assert!((a.omega - b.omega).abs() < 1e-7, "{a:?} vs {b:?}");
    }
    // A coarser step cap still catches them: the turning-angle control is what protects.
    let loose = common::paper_with(&[
        "model.b=0.1",
        "continuation.max_domega=0.05",
        "continuation.ds_max=0.3",
    ]);
    let rl = sweep(&loose.model, &loose.sweep).unwrap();
    assert_eq!(rl.folds.len(), r.folds.len());
}

/// Undamped supports (support_xi = 0) make the condensed supports singular where hΩ = √k
/// (docs/model.md §3.1.3): a sweep steps across that Ω, and one started exactly there fails with
/// the reason and the Ω (issue 15, item 7).
#[test]
fn undamped_support_resonance_is_crossed_or_named() {
    use gearopt::response::SweepError;
    let p = common::paper();
    let mut m = p.model.clone();
    m.support_xi = [[0.0; 3]; 2];
    let r = sweep(&m, &p.sweep).unwrap();
    assert!(r.coverage.complete(), "{:?}", r.coverage);
    // Every k is 1 here: the branch passes Ω = 1 with finite values on both sides.
    assert!(r.points.iter().any(|q| q.omega() < 1.0) && r.points.iter().any(|q| q.omega() > 1.0));
    assert!(r
        .points
        .iter()
        .all(|q| q.point.y.iter().all(|v| v.is_finite())));
    for (form, omega, harmonic) in [(Form::Df, 1.0, 1), (Form::aft(5), 0.5, 2)] {
        let mut cfg = p.sweep.clone();
        cfg.form = form;
        cfg.omega_min = omega;
        match sweep(&m, &cfg) {
            Err(e @ SweepError::UndampedResonance { .. }) => {
                let SweepError::UndampedResonance {
                    omega: w,
                    harmonic: h,
                    support_omega,
                    ..
                } = e
                else {
                    unreachable!()
                };
                assert_eq!((w, h, support_omega), (omega, harmonic, 1.0));
                let text = e.to_string();
                assert!(
                    text.contains("support_xi") && text.contains("Ω = "),
                    "{text}"
                );
            }
            other => panic!(
                "{form:?} at Ω = {omega}: {:?}",
                other.map(|r| r.points.len())
            ),
        }
    }
}
