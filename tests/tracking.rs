//! Floquet exponents continued along a branch (stability::tracking, docs/model.md §5) against the
//! dense Hill computation: the condensed characteristic matrix at s = 0 is the harmonic-balance
//! Jacobian, its roots are the Hill eigenvalues, and a sweep with continued exponents gives the
//! dense exponents and verdicts at every point. The buffers the continuation of the exponents
//! reuses from point to point leave every result as on fresh threads.

mod common;
use gearopt::hbm::{Form, Hbm};
use gearopt::model::Model;
use gearopt::response::{sweep, SweepConfig};
use gearopt::stability::tracking::{same_exponents, Characteristic};
use gearopt::stability::{hill, StabilitySettings};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64 as C;

fn aft(h: usize) -> Form {
    Form::Aft {
        harmonics: h,
        samples: Form::default_samples(h),
    }
}

/// T(0) = A(0) + B(0)·∂P/∂λ is the Jacobian of the condensed harmonic-balance residual, an
/// independent assembly (real harmonic-by-harmonic condensation at hΩ).
#[test]
fn characteristic_matrix_at_zero_is_the_hbm_jacobian() {
    let p = common::paper();
    for form in [Form::Df, aft(5)] {
        let mut cfg = p.sweep.clone();
        cfg.form = form;
        let r = sweep(&p.model, &cfg).unwrap();
        let mut sys = Hbm::new(&p.model, &form);
        let s = p.model.structure_reduced();
        let n = sys.len();
        for q in r.points.iter().step_by(23) {
            let (_, dp) = sys.mesh_force(q.lambda());
            let dp = dp.clone();
            let mut jac = DMatrix::zeros(n, n + 1);
            let mut res = vec![0.0; n];
            sys.residual(q.lambda(), q.omega(), &mut res, Some(&mut jac));
            let ch = Characteristic::new(&s, q.omega(), &dp);
            let mut t = DMatrix::zeros(n, n);
            let mut dt = DMatrix::zeros(n, n);
            ch.eval(C::new(0.0, 0.0), &mut t, &mut dt);
            let scale = jac.columns(0, n).amax();
            for i in 0..n {
                for j in 0..n {
                    let d = (t[(i, j)] - C::new(jac[(i, j)], 0.0)).norm();
                    assert!(
                        d <= 1e-12 * scale,
                        "{form:?} Ω = {}: ({i},{j}) {d:e}",
                        q.omega()
                    );
                }
            }
            // dT/ds against a central difference.
            let s0 = C::new(-0.02, 0.3 * q.omega());
            let hstep = 1e-6;
            let (mut tp, mut tm, mut dd) = (t.clone(), t.clone(), t.clone());
            ch.eval(s0 + hstep, &mut tp, &mut dd);
            ch.eval(s0 - hstep, &mut tm, &mut dd);
            ch.eval(s0, &mut t, &mut dt);
            let fd = (tp - tm) / C::new(2.0 * hstep, 0.0);
            let err = (fd - &dt).iter().map(|z| z.norm()).fold(0.0, f64::max)
                / dt.iter().map(|z| z.norm()).fold(0.0, f64::max);
            assert!(
                err < 1e-7,
                "{form:?} Ω = {}: dT/ds error {err:e}",
                q.omega()
            );
        }
    }
}

/// Every selected Hill exponent is a root of det T: Newton on T(s)·v = 0 from a perturbed guess
/// converges back to it.
#[test]
fn selected_hill_exponents_are_roots_of_the_characteristic_matrix() {
    let p = common::paper();
    let form = aft(9);
    let mut cfg = p.sweep.clone();
    cfg.form = form;
    let r = sweep(&p.model, &cfg).unwrap();
    let mut sys = Hbm::new(&p.model, &form);
    let s = p.model.structure_reduced();
    let st = StabilitySettings::default();
    let mut checked = 0;
    for q in r.points.iter().step_by(17) {
        let (_, dp) = sys.mesh_force(q.lambda());
        let dp = dp.clone();
        let dense = hill(&s, q.omega(), &dp, &st).unwrap();
        let ch = Characteristic::new(&s, q.omega(), &dp);
        let n = dp.nrows();
        for &z in &dense.exponents {
            // A guess 1e-4 off and a generic vector: the root found must be z.
            let guess = z + C::new(1e-4, -1e-4);
            let v0 = DVector::from_fn(n, |i, _| C::new(1.0 / (1.0 + i as f64), 0.3));
            if let Some((root, _)) = ch.refine(guess, &v0) {
                // Another root may be closer to a poor guess; only count z's own.
                if (root - z).norm() < 1e-5 {
                    assert!(
                        (root - z).norm() <= 1e-9 * (1.0 + z.norm()),
                        "Ω = {}: {z} vs root {root}",
                        q.omega()
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 60, "only {checked} exponents confirmed");
}

/// Compares at every regular point of paper.toml's sweep; returns how many of them had
/// continued exponents.
fn compare_with_dense(form: Form) -> usize {
    let p = common::paper();
    let mut cfg: SweepConfig = p.sweep.clone();
    cfg.form = form;
    compare_sweeps(&p.model, cfg)
}

/// The sweep with continued exponents against the dense one, at every regular point.
fn compare_sweeps(model: &Model, mut cfg: SweepConfig) -> usize {
    let form = cfg.form;
    cfg.stability.track = true;
    let fast = sweep(model, &cfg).unwrap();
    cfg.stability.track = false;
    let dense = sweep(model, &cfg).unwrap();
    assert_eq!(fast.points.len(), dense.points.len());
    let mut continued = 0;
    let mut inconsistent = 0;
    for (a, b) in fast.points.iter().zip(&dense.points) {
        // Located events are solved separately; where the dense selection fails its own
        // consistency check the continued set (consistent by construction) is reported.
        if a.event.is_some() || b.event.is_some() || !b.stability.consistent {
            inconsistent += !b.stability.consistent as usize;
            continue;
        }
        assert_eq!(a.omega(), b.omega(), "the same branch");
        assert_eq!(a.stable, b.stable, "{form:?} Ω = {}", a.omega());
        assert!(
            same_exponents(&a.stability.exponents, &b.stability.exponents, 1e-7),
            "{form:?} Ω = {}: {:?} vs {:?}",
            a.omega(),
            a.stability.exponents,
            b.stability.exponents
        );
        continued += a.stability.skipped_copies.is_none() as usize;
    }
    // The located events (stability changes are located on the continued exponents).
    assert_eq!(fast.bifurcations.len(), dense.bifurcations.len());
    for (a, b) in fast.bifurcations.iter().zip(&dense.bifurcations) {
        assert_eq!(a.kind, b.kind);
        assert!((a.omega - b.omega).abs() < 1e-7, "{a:?} vs {b:?}");
    }
    assert_eq!(fast.folds.len(), dense.folds.len());
    eprintln!(
        "{form:?}: {continued} of {} points continued ({} in the runs), {} runs redone, \
         {inconsistent} dense selections inconsistent",
        fast.points.len(),
        fast.stats.hill_continued,
        fast.stats.hill_runs_redone,
    );
    assert!(fast.stats.hill_continued >= continued);
    continued
}

#[test]
fn continued_exponents_equal_the_dense_ones_aft9() {
    let p = common::paper();
    let continued = compare_with_dense(aft(9));
    // The fast path carries the sweep: most points are continued, not computed densely.
    let mut cfg = p.sweep.clone();
    cfg.form = aft(9);
    let n = sweep(&p.model, &cfg).unwrap().points.len();
    assert!(continued * 10 >= n * 9, "{continued} of {n}");
}

/// The pyHarm comparison model at H = 5 (tests/aft.rs): near Ω ≈ 0.684 a complex pair reaches
/// the band edge and splits into two real negative multipliers between two branch points,
/// the case where a root arriving at the edge alone would leave its partner out.
#[test]
fn continued_exponents_equal_the_dense_ones_through_band_edge_splits() {
    let model = Model {
        alpha: 0.0,
        mu1: 0.25,
        mu2: 0.25,
        ..Model::default()
    };
    let cfg = SweepConfig {
        form: Form::Aft {
            harmonics: 5,
            samples: 256,
        },
        ..SweepConfig::default()
    };
    compare_sweeps(&model, cfg);
}

/// A root of the first-order form's whole set (12 Hill eigenvalues; the mirror conj(s) + iΩ of a
/// root near the band edge is not among them) passing the band edge alone, as it does on the
/// b plane's rows near Ω ≈ 0.6 and 1.2: continued through (docs/model.md §5.3) instead of
/// being rejected as a strip root arriving at the edge alone, with the dense exponents at
/// every point. The b = 2 row of `problems/plane_b.toml`, with the map's row steps.
#[test]
fn a_whole_set_root_passes_the_band_edge_alone() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_b.toml");
    let p = gearopt::config::load_problem(&path, &[]).unwrap();
    let cfg = p.map.as_ref().expect("a map plane").row_sweep();
    let model = p.model.with(gearopt::model::Param::B, 2.0);
    let continued = compare_sweeps(&model, cfg);
    // Of the 188 points, 173 compared points continued (165 while the strip's band-edge rule
    // was applied to the whole set too: each root at the edge cost a dense restart).
    assert!(continued >= 171, "{continued} points continued");
}

/// A Hill matrix of fewer harmonics than the solution (`stability.hill_harmonics`), whose
/// poorer copies put band-edge roots further from the edge.
#[test]
fn continued_exponents_equal_the_dense_ones_with_a_truncated_hill_matrix() {
    let p = common::paper();
    let mut cfg = p.sweep.clone();
    cfg.form = aft(9);
    cfg.stability.hill_harmonics = Some(4);
    compare_sweeps(&p.model, cfg);
}

#[test]
fn continued_exponents_equal_the_dense_ones_aft5_and_df() {
    compare_with_dense(aft(5));
    // The first-order form's 12 Hill eigenvalues are continued whole, also at low Ω where the
    // selection reaches far outside the strip: most points are continued (issue 16).
    let p = common::paper();
    let n = sweep(&p.model, &p.sweep).unwrap().points.len();
    let continued = compare_with_dense(Form::Df);
    assert!(continued * 10 >= n * 7, "{continued} of {n}");
}

/// The analysis streamed while the branch is traced (runs analysed chunk by chunk as points
/// arrive, events located as their segments are analysed) gives the same response, to the
/// last bit, as tracing first and analysing after: for run lengths shorter than a chunk,
/// longer than the branch and in between, in both forms, and with an analysis window.
#[test]
fn streamed_analysis_equals_the_analysis_after_the_trace() {
    let p = common::paper();
    let window = Some((0.6, 1.1));
    let cases = [
        (Form::Df, StabilitySettings::default().anchor_every, None),
        (Form::Df, 7, None),
        (Form::Df, 1000, None),
        (Form::Df, 40, window),
        (aft(5), StabilitySettings::default().anchor_every, None),
    ];
    for (form, anchor_every, window) in cases {
        let mut cfg = p.sweep.clone();
        cfg.form = form;
        cfg.stability.anchor_every = anchor_every;
        cfg.window = window;
        cfg.parallel = true;
        let streamed = sweep(&p.model, &cfg).unwrap();
        cfg.parallel = false;
        let after = sweep(&p.model, &cfg).unwrap();
        assert!(streamed.points.len() > 200);
        // Debug prints every float exactly (shortest round trip), so equal text is equal bits.
        assert_eq!(
            format!("{streamed:?}"),
            format!("{after:?}"),
            "{form:?}, anchor_every = {anchor_every}, window {window:?}"
        );
    }
}

/// A row of the b-plane map at AFT H = 5 (the map's coarser steps): below Ω ≈ 0.26 the
/// selection reaches outside the strip and the whole set of 44 eigenvalues is continued, its
/// copies s0 + ikΩ moving by k·ΔΩ (up to 5× the step) in one step, and where the selection fits
/// the strip again the set narrows to the strip. Continued = dense at every point, and the
/// low-Ω points are continued, not recomputed densely (the copy-index predictor).
#[test]
fn continued_exponents_equal_the_dense_ones_on_an_aft_map_row() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_b.toml");
    let b = gearopt::config::load_problem(&path, &[]).expect("plane_b.toml");
    let mut cfg = b.map.as_ref().expect("map plane").row_sweep();
    cfg.form = aft(5);
    cfg.omega_max = 0.5;
    compare_sweeps(&b.model, cfg.clone());
    let r = sweep(&b.model, &cfg).unwrap();
    let low: Vec<_> = r.points.iter().filter(|q| q.omega() < 0.26).collect();
    let continued = low
        .iter()
        .filter(|q| q.stability.skipped_copies.is_none())
        .count();
    // The first point is the run's dense anchor; measured: 69 of 70 continued (without the
    // copy-index predictor 64: a dense restart after each of the low-Ω steps).
    eprintln!(
        "{continued} of {} points below Ω = 0.26 continued",
        low.len()
    );
    assert!(low.len() - continued <= 2, "{continued} of {}", low.len());
}

/// A row of the α-plane map (α = 0.174, the map's coarser steps, first order): a fold at
/// Ω ≈ 0.5534 whose next point (the first of the stable half) needs a cluster solve (Aberth). Continued = dense at every point. (An Aberth
/// iteration stopped on the quadratic error estimate, tried and dropped, accepted a wrong
/// cluster there: max Re s = +0.0039 against −0.0210, and the map lost that fold's boundary.)
#[test]
fn continued_exponents_equal_the_dense_ones_on_an_alpha_map_row() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_alpha.toml");
    let a = gearopt::config::load_problem(&path, &["model.alpha=0.174".to_string()])
        .expect("plane_alpha.toml");
    let cfg = a.map.as_ref().expect("map plane").row_sweep();
    let continued = compare_sweeps(&a.model, cfg.clone());
    let r = sweep(&a.model, &cfg).unwrap();
    let fold = r
        .folds
        .iter()
        .find(|f| (f.omega - 0.5534).abs() < 1e-3)
        .expect("the fold at Ω ≈ 0.5534");
    // The stable half of the branch past the fold: its first regular point is stable.
    let k = r
        .points
        .iter()
        .position(|q| q.event.is_some() && (q.omega() - fold.omega).abs() < 1e-9)
        .expect("the fold is a branch point");
    assert!(r.points[k + 1].stable, "Ω = {}", r.points[k + 1].omega());
    assert!(continued >= 100, "{continued} points continued");
}

/// The exponents reported at a located stability change are those of the located point: the
/// location's last iterates keep their exponents, and the located point (one of them) is not
/// computed again. Each must equal the dense computation at that point's own solution (an
/// exponent of another iterate, a bracket width away, would differ by far more than 1e-7).
#[test]
fn exponents_at_located_stability_changes_are_the_located_points_own() {
    let p = common::paper();
    let mut checked = 0;
    for form in [Form::Df, aft(5), aft(9)] {
        let mut cfg = p.sweep.clone();
        cfg.form = form;
        let r = sweep(&p.model, &cfg).unwrap();
        let mut sys = Hbm::new(&p.model, &form);
        for q in &r.points {
            if !matches!(q.event, Some(gearopt::response::Event::Bifurcation(_))) {
                continue;
            }
            let (s, dp) = sys.linearisation(q.lambda());
            let dense = hill(s, q.omega(), dp, &cfg.stability).unwrap();
            if !dense.consistent {
                continue;
            }
            assert!(
                same_exponents(&q.stability.exponents, &dense.exponents, 1e-7),
                "{form:?} Ω = {}: {:?} vs {:?}",
                q.omega(),
                q.stability.exponents,
                dense.exponents
            );
            checked += 1;
        }
    }
    eprintln!("{checked} located stability changes checked");
    assert!(
        checked >= 4,
        "only {checked} located stability changes checked"
    );
}

/// The last of `sweeps`, run in order on one new thread (`pool = false`: serial sweeps), or
/// on a new pool of two threads (streamed ones), as text: every field of the response.
fn last_of(sweeps: Vec<(Model, SweepConfig)>, pool: bool) -> String {
    let run = move || {
        let mut last = String::new();
        for (m, c) in &sweeps {
            last = format!("{:?}", sweep(m, c).unwrap());
        }
        last
    };
    if pool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(run)
    } else {
        std::thread::spawn(run).join().unwrap()
    }
}

/// The per-thread buffers the continued exponents reuse (the Newton workspace, the guesses,
/// the band-edge lists, the roots and null vectors of released tracks) cannot change a result:
/// the paper's sweep on fresh threads equals, to the bit (every field of the response), the
/// same sweep on threads whose buffers an AFT H = 5 sweep (another order) and a first-order
/// sweep at half the backlash left behind — serially on one thread, and analysed while
/// traced on a pool of two.
#[test]
fn reused_buffers_do_not_change_a_result() {
    let p = common::paper();
    let mut half_b = p.model.clone();
    half_b.b *= 0.5;
    let mut texts = Vec::new();
    for parallel in [false, true] {
        let mut cfg = p.sweep.clone();
        cfg.parallel = parallel;
        let mut other = cfg.clone();
        other.form = aft(5);
        let fresh = last_of(vec![(p.model.clone(), cfg.clone())], parallel);
        let before = vec![(p.model.clone(), other), (half_b.clone(), cfg.clone())];
        let reused = last_of([before, vec![(p.model.clone(), cfg)]].concat(), parallel);
        assert!(
            fresh == reused,
            "parallel = {parallel}: the responses differ"
        );
        texts.push(fresh);
    }
    assert!(
        texts[0] == texts[1],
        "the streamed analysis differs from the serial one"
    );
    // The sweep locates events (stability changes and grazing points, each from the
    // exponents at its segment's start) and continues most points (the buffers in use).
    let r = sweep(&p.model, &p.sweep).unwrap();
    let located = r.points.iter().filter(|q| q.event.is_some()).count();
    assert!(
        !r.bifurcations.is_empty() && located > r.folds.len(),
        "{located} events"
    );
    let continued = r
        .points
        .iter()
        .filter(|q| q.stability.skipped_copies.is_none());
    assert!(continued.count() * 2 > r.points.len());
}
