//! The multi-harmonic AFT form (docs/model.md §3.2) against independent truths: the exact
//! describing functions (α = 0), the first-order form as α → 0, convergence in the number of
//! time samples and of harmonics, and an independent harmonic-balance code (pyHarm).

mod common;
use gearopt::continuation::{solve_at, Branch, PointKind, Residual};
use gearopt::hbm::{basis, Form, Hbm};
use gearopt::model::Model;
use gearopt::response::{sweep, trace_branch, SweepConfig};
use gearopt::solver::SolverSettings;

/// Trace a branch (no stability) for `model` with `form`.
fn trace(model: &Model, form: Form) -> Branch {
    let cfg = SweepConfig {
        form,
        ..SweepConfig::default()
    };
    trace_branch(model, &cfg).unwrap().1
}

fn folds(b: &Branch) -> Vec<f64> {
    b.points
        .iter()
        .filter(|p| p.kind == PointKind::Fold)
        .map(|p| p.param())
        .collect()
}

/// First-harmonic AFT solution at Ω started from `lam`.
fn aft_h1(model: &Model, samples: usize, lam: &[f64], w: f64) -> Vec<f64> {
    let mut sys = Hbm::new(
        model,
        &Form::Aft {
            harmonics: 1,
            samples,
        },
    );
    let mut x = lam.to_vec();
    solve_at(
        &mut sys,
        &mut x,
        w,
        &SolverSettings {
            tol: 1e-13,
            max_iter: 50,
            ..Default::default()
        },
    )
    .unwrap();
    x
}

#[test]
fn aft_h1_equals_describing_functions_when_alpha_is_zero() {
    // With α = 0 the describing functions are the exact first-harmonic projection of f. The AFT
    // projection converges to it as N grows: the kinks of f make the sampled quadrature O(N⁻²).
    // So the first-order solution satisfies the AFT equations to the quadrature error, and the
    // solutions agree to 1e-8 wherever ∂R/∂λ is not nearly singular (next to folds the same
    // residual error is amplified by the conditioning).
    let mut p = common::paper();
    p.model.alpha = 0.0;
    let df = sweep(&p.model, &p.sweep).unwrap();
    let mut residual = [0.0f64; 2];
    for (k, n) in [1usize << 14, 1 << 16].into_iter().enumerate() {
        let mut sys = Hbm::new(
            &p.model,
            &Form::Aft {
                harmonics: 1,
                samples: n,
            },
        );
        for q in df.points.iter() {
            let mut r = vec![0.0; 3];
            sys.eval(&q.point.y, &mut r, None);
            residual[k] = residual[k].max(r.iter().fold(0.0, |m, v| m.max(v.abs())));
        }
    }
    assert!(
        residual[1] < 1e-9,
        "AFT residual of the first-order solution {:e}",
        residual[1]
    );
    assert!(
        residual[0] / residual[1] > 10.0,
        "not second order in N: {residual:?}"
    );
    let mut worst: f64 = 0.0;
    let mut n = 0;
    let mut dfsys = Hbm::new(&p.model, &Form::Df);
    for q in df.points.iter().filter(|q| q.event.is_none()).step_by(3) {
        let mut j = nalgebra::DMatrix::zeros(3, 4);
        let mut r = vec![0.0; 3];
        dfsys.eval(&q.point.y, &mut r, Some(&mut j));
        let sv = j.columns(0, 3).into_owned().singular_values();
        if sv.min() < 1e-2 * sv.max() {
            continue;
        }
        let x = aft_h1(&p.model, 1 << 18, q.lambda(), q.omega());
        worst = worst.max(common::max_diff(&x, q.lambda()));
        n += 1;
    }
    assert!(n > 50, "{n} well-conditioned points");
    assert!(worst < 1e-8, "largest difference {worst:e}");
}

#[test]
fn aft_h1_and_first_order_differ_in_proportion_to_alpha() {
    // The first-order form drops the products of α with the higher harmonics of f, so at
    // impacting points the difference vanishes linearly as α → 0.
    let mut d = Vec::new();
    for alpha in [0.08, 0.04, 0.02, 0.01] {
        let mut p = common::paper();
        p.model.alpha = alpha;
        let df = sweep(&p.model, &p.sweep).unwrap();
        let mut worst: f64 = 0.0;
        for target in [0.70, 1.55] {
            // The DF branch point nearest to the target on the single-valued impacting stretch.
            let q = df
                .points
                .iter()
                .min_by(|a, b| {
                    (a.omega() - target)
                        .abs()
                        .total_cmp(&(b.omega() - target).abs())
                })
                .unwrap();
            assert!(
                q.impact.impacts(),
                "α = {alpha}: Ω = {} should impact",
                q.omega()
            );
            let x = aft_h1(&p.model, 1 << 16, q.lambda(), q.omega());
            worst = worst.max(common::max_diff(&x, q.lambda()));
        }
        d.push(worst);
    }
    for w in d.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (1.7..2.3).contains(&ratio),
            "halving α divided the difference by {ratio} ({d:?})"
        );
    }
}

#[test]
fn folds_converge_in_the_number_of_samples() {
    let p = common::paper();
    for h in [1, 5, 9] {
        let n0 = Form::default_samples(h);
        let a = folds(&trace(
            &p.model,
            Form::Aft {
                harmonics: h,
                samples: n0,
            },
        ));
        let b = folds(&trace(
            &p.model,
            Form::Aft {
                harmonics: h,
                samples: 4096,
            },
        ));
        assert_eq!(a.len(), b.len(), "H = {h}: {a:?} vs {b:?}");
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() < 2e-5,
                "H = {h}: fold {x} (N = {n0}) vs {y} (N = 4096)"
            );
        }
    }
}

#[test]
fn folds_and_peak_converge_in_the_number_of_harmonics() {
    let p = common::paper();
    let hs = [1usize, 3, 5, 9, 15];
    let mut first = Vec::new();
    let mut shaft = Vec::new();
    let mut peak = Vec::new();
    for &h in &hs {
        let b = trace(
            &p.model,
            Form::Aft {
                harmonics: h,
                samples: Form::default_samples(h),
            },
        );
        let f = folds(&b);
        first.push(f[0]);
        shaft.push(*f.last().unwrap());
        peak.push(
            b.points
                .iter()
                .map(|q| basis::amplitude(q.x(), 1))
                .fold(0.0, f64::max),
        );
    }
    for series in [&first, &shaft] {
        let diffs: Vec<f64> = series.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        for w in diffs.windows(2) {
            assert!(w[1] < w[0], "not converging: {series:?}");
        }
        assert!(diffs[diffs.len() - 1] < 1e-5, "{series:?}");
    }
    // The first-order peak (≈ 2.8) is a truncation artefact (docs/model.md §9); from H = 3 on the peak
    // is ≈ 1.355 to the branch resolution.
    assert!(peak[0] > 2.0);
    for &v in &peak[1..] {
        assert!((v - peak[4]).abs() < 5e-4, "{peak:?}");
    }
}

/// A row of pyHarm's reference branch.
struct Ref {
    omega: f64,
    lmax: f64,
    lmin: f64,
    stable: bool,
    pd: bool,
}

fn reference(h: usize) -> Vec<Ref> {
    let path = format!(
        "{}/tests/data/pyharm-alpha0/branch_H{h}.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (o, mx, mn, st, ins) = (
        col("Omega"),
        col("lambda_max"),
        col("lambda_min"),
        col("stable"),
        col("instability"),
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Ref {
                omega: f[o].parse().unwrap(),
                lmax: f[mx].parse().unwrap(),
                lmin: f[mn].parse().unwrap(),
                stable: f[st] == "1",
                pd: f[ins].starts_with("PD"),
            }
        })
        .collect()
}

/// The pyHarm parameters (tests/data/pyharm-alpha0/params.json): α = 0, μ = 0.25, 256 samples.
fn pyharm_model() -> Model {
    Model {
        alpha: 0.0,
        mu1: 0.25,
        mu2: 0.25,
        ..Model::default()
    }
}

/// Ω-intervals (in branch order) where a predicate holds on consecutive rows.
fn stretches(omegas: &[f64], flags: &[bool]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for i in 0..=flags.len() {
        let on = i < flags.len() && flags[i];
        match (on, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                let seg = &omegas[s..i];
                out.push((
                    seg.iter().copied().fold(f64::INFINITY, f64::min),
                    seg.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                ));
                start = None;
            }
            _ => {}
        }
    }
    out
}

#[test]
fn reproduces_pyharm_folds_extremes_and_period_doubling() {
    let model = pyharm_model();
    for h in [1usize, 5] {
        let rows = reference(h);
        let ro: Vec<f64> = rows.iter().map(|r| r.omega).collect();
        // Reference folds: sign changes of ΔΩ along the branch.
        let mut rfolds = Vec::new();
        for i in 1..ro.len() - 1 {
            if (ro[i] - ro[i - 1]) * (ro[i + 1] - ro[i]) < 0.0 {
                rfolds.push(ro[i]);
            }
        }
        let cfg = SweepConfig {
            form: Form::Aft {
                harmonics: h,
                samples: 256,
            },
            ..SweepConfig::default()
        };
        let r = sweep(&model, &cfg).unwrap();
        let ours: Vec<f64> = r.folds.iter().map(|f| f.omega).collect();
        // pyHarm's 256-sample H = 1 branch has micro fold pairs (≈1e-4 wide, sampling artefacts)
        // near Ω ≈ 0.5984, and so may ours: compare every fold of each set with the nearest of
        // the other.
        for set in [(&rfolds, &ours), (&ours, &rfolds)] {
            for &f in set.0.iter() {
                let d = set
                    .1
                    .iter()
                    .map(|g| (g - f).abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    d < 1e-3,
                    "H = {h}: fold {f} has no counterpart within 1e-3 ({rfolds:?} vs {ours:?})"
                );
            }
        }
        // λ max/min to 1% on single-valued stretches (outside every jump interval, away from
        // the grazing kinks): solve at the reference Ω from the nearest branch point.
        let jumps: Vec<(f64, f64)> = r
            .jumps
            .iter()
            .map(|j| (j.omega_lo - 0.01, j.omega_hi + 0.01))
            .collect();
        let mut sys = Hbm::new(&model, &cfg.form);
        let mut worst: f64 = 0.0;
        let mut compared = 0;
        for row in rows
            .iter()
            .filter(|row| !jumps.iter().any(|(a, b)| row.omega > *a && row.omega < *b))
        {
            let q = r
                .points
                .iter()
                .min_by(|a, b| {
                    (a.omega() - row.omega)
                        .abs()
                        .total_cmp(&(b.omega() - row.omega).abs())
                })
                .unwrap();
            let mut x = q.lambda().to_vec();
            solve_at(&mut sys, &mut x, row.omega, &SolverSettings::default()).unwrap();
            let (lmin, lmax) = sys.lambda_extremes(&x);
            worst = worst
                .max((lmax - row.lmax).abs() / row.lmax.abs())
                .max((lmin - row.lmin).abs() / row.lmax.abs());
            compared += 1;
        }
        assert!(compared > 200);
        assert!(
            worst < 0.01,
            "H = {h}: largest relative difference of λ extremes {worst}"
        );
        // Period-doubling stretches: where pyHarm reports PD instability, gearopt's branch is
        // unstable with a period-doubling bifurcation at the stable end.
        let rpd = stretches(&ro, &rows.iter().map(|r| r.pd).collect::<Vec<_>>());
        let unstable = stretches(
            &r.points.iter().map(|p| p.omega()).collect::<Vec<_>>(),
            &r.points.iter().map(|p| !p.stable).collect::<Vec<_>>(),
        );
        for (lo, hi) in rpd {
            if hi - lo < 1e-3 {
                continue;
            }
            assert!(
                unstable
                    .iter()
                    .any(|(a, b)| *a <= lo + 5e-3 && *b >= hi - 5e-3),
                "H = {h}: PD stretch [{lo}, {hi}] not unstable in gearopt ({unstable:?})"
            );
            assert!(
                r.bifurcations.iter().any(|b| (b.omega - hi).abs() < 5e-3),
                "H = {h}: no period doubling located near Ω = {hi} ({:?})",
                r.bifurcations
            );
        }
        // Stability agrees elsewhere: on the single-valued stretches compared above, a reference
        // row more than 5e-3 in Ω from any stability change of ours has our stability.
        let changes: Vec<f64> = r
            .points
            .windows(2)
            .filter(|w| w[0].stable != w[1].stable)
            .map(|w| w[1].omega())
            .collect();
        for row in rows
            .iter()
            .filter(|row| !jumps.iter().any(|(a, b)| row.omega > *a && row.omega < *b))
        {
            if changes.iter().any(|c| (c - row.omega).abs() < 5e-3) {
                continue;
            }
            let q = r
                .points
                .iter()
                .min_by(|a, b| {
                    (a.omega() - row.omega)
                        .abs()
                        .total_cmp(&(b.omega() - row.omega).abs())
                })
                .unwrap();
            assert_eq!(
                q.stable, row.stable,
                "H = {h}: stability differs at Ω = {}",
                row.omega
            );
        }
    }
}

#[test]
fn truncated_hill_matrix_agrees_with_the_full_one() {
    // Hill's matrix of order 4 on the H = 9 solution gives the same stability as the full one.
    let mut p = common::paper();
    p.sweep.form = Form::Aft {
        harmonics: 9,
        samples: Form::default_samples(9),
    };
    let full = sweep(&p.model, &p.sweep).unwrap();
    let mut cut = p.sweep.clone();
    cut.stability.hill_harmonics = Some(4);
    let fast = sweep(&p.model, &cut).unwrap();
    let regular = |r: &gearopt::response::FrequencyResponse| -> Vec<(f64, bool)> {
        r.points
            .iter()
            .filter(|q| q.event.is_none())
            .map(|q| (q.omega(), q.stable))
            .collect()
    };
    let (a, b) = (regular(&full), regular(&fast));
    assert_eq!(
        a.len(),
        b.len(),
        "the continuation does not depend on the stability settings"
    );
    let agree = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.0 == y.0 && x.1 == y.1)
        .count();
    assert!(
        agree as f64 >= 0.99 * a.len() as f64,
        "{agree} of {} agree",
        a.len()
    );
    assert_eq!(full.bifurcations.len(), fast.bifurcations.len());
    for (x, y) in full.bifurcations.iter().zip(&fast.bifurcations) {
        assert!(
            (x.omega - y.omega).abs() < 1e-3 && x.kind == y.kind,
            "{x:?} vs {y:?}"
        );
    }
}

/// A crease of the sampled AFT residual can stall the continuation (docs/model.md §4.5): for
/// this pair the branch at N = 512 reaches a corner near Ω = 0.6704 where the tangent turns 79°
/// however short the step. The sweep then traces the branch on a grid twice as fine and says
/// so; the answer is the N = 1024 sweep's, and its jumps are those of N = 2048 (the converged
/// ones) up to the sampling ripples narrower than 1e-4.
#[test]
fn a_stall_at_a_crease_is_traced_on_a_finer_time_grid() {
    let p = common::paper_with(&[
        "model.b=0.48",
        "model.alpha=0.3",
        "model.fe=0.2",
        "model.fpm=0.8",
    ]);
    let cfg = |samples| SweepConfig {
        form: Form::Aft {
            harmonics: 9,
            samples,
        },
        ..p.sweep.clone()
    };
    // The premise: on 512 samples the continuation alone stalls there.
    let err = trace_branch(&p.model, &cfg(512)).expect_err("a stall");
    assert!(
        err.to_string().contains("stalled at parameter 0.670"),
        "{err}"
    );
    let r = sweep(&p.model, &cfg(512)).expect("traced on a finer grid");
    let f = r.stats.refined_samples.expect("reported");
    assert_eq!(f.samples, 512);
    assert!((f.stalled_at - 0.6704).abs() < 1e-3, "{}", f.stalled_at);
    assert_eq!(
        r.form,
        Form::Aft {
            harmonics: 9,
            samples: 1024
        }
    );
    let direct = sweep(&p.model, &cfg(1024)).unwrap();
    assert_eq!(direct.stats.refined_samples, None);
    assert_eq!(r.jumps, direct.jumps);
    let wide = |r: &gearopt::response::FrequencyResponse| -> Vec<(f64, f64)> {
        r.jumps
            .iter()
            .filter(|j| j.omega_hi - j.omega_lo > 1e-4)
            .map(|j| (j.omega_lo, j.omega_hi))
            .collect()
    };
    let fine = sweep(&p.model, &cfg(2048)).unwrap();
    let (a, b) = (wide(&r), wide(&fine));
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x.0 - y.0).abs() < 1e-4 && (x.1 - y.1).abs() < 1e-4,
            "{a:?} vs {b:?}"
        );
    }
}

/// Folds on creases (docs/model.md §4.3): where the tangent's Ω-component jumps sign at a
/// sample's crossing of ±b, the fold is located at that crease. The location without the
/// creases — the Illinois iteration bisecting the jump, as gearopt located every fold before —
/// finds the same Ω to 1e-10 on the paper's H = 5 and H = 9 branches (a crease search started at
/// the first slow iterate fails this at H = 9, Ω ≈ 0.6421, by 1.3e-5), and at least half of their
/// folds lie on a crease (a sample's |λ| − b zero to 1e-7 there: the crease location ran;
/// measured 12 of 12).
#[test]
fn folds_on_creases_are_where_bisecting_the_jump_puts_them() {
    let p = common::paper();
    let mut on_crease = 0;
    for h in [5, 9] {
        let cfg = SweepConfig {
            form: Form::aft(h),
            ..p.sweep.clone()
        };
        let (mut sys, branch) = trace_branch(&p.model, &cfg).unwrap();
        let n = sys.dim();
        let pts = &branch.points;
        for k in 1..pts.len() - 1 {
            if pts[k].kind != PointKind::Fold {
                continue;
            }
            let (a, b) = (&pts[k - 1], &pts[k + 1]);
            let mut at = Vec::new();
            sys.creases(pts[k].x(), &mut at);
            on_crease += at.iter().any(|c| c.abs() <= 1e-7) as usize;
            let bisected = gearopt::continuation::locate_event(
                &mut sys,
                a,
                b,
                |_, q| q.tangent[n],
                None,
                &cfg.solver,
                cfg.continuation.locate_tol,
            )
            .expect("the tangent component changes sign between the fold's neighbours");
            assert!(
                (bisected.param() - pts[k].param()).abs() <= 1e-10,
                "H = {h}: fold at Ω = {} against {} by bisection",
                pts[k].param(),
                bisected.param()
            );
        }
    }
    assert!(on_crease >= 6, "only {on_crease} folds on a crease");
}
