//! One branch for several backlash values (docs/model.md §7.1): the shifted branch against the
//! branch traced from scratch, and a b plane computed both ways, label by label.

use gearopt::config::{load_problem, Problem};
use gearopt::hbm::Form;
use gearopt::map::{domain_map, DomainMap, MapConfig};
use gearopt::model::Param;
use gearopt::response::{sweep, sweep_sharing, FrequencyResponse, SweepConfig};

fn plane_b(set: &[&str]) -> Problem {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_b.toml");
    load_problem(
        &path,
        &set.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap()
}

fn row_config(p: &Problem, form: Form) -> SweepConfig {
    let mut cfg = p.map.clone().unwrap();
    cfg.sweep.form = form;
    cfg.row_sweep()
}

/// Point by point: the same Ω, λ harmonics (the mean moved by `db`), extremes, verdicts,
/// impact indices and events.
fn assert_same_points(a: &FrequencyResponse, b: &FrequencyResponse, db: f64, tol: f64) {
    assert_eq!(a.points.len(), b.points.len());
    for (p, q) in a.points.iter().zip(&b.points) {
        let w = p.omega();
        assert!((w - q.omega()).abs() <= tol, "Ω {w} vs {}", q.omega());
        assert!(
            (p.lambda()[0] + db - q.lambda()[0]).abs() <= tol,
            "mean at Ω = {w}"
        );
        for (u, v) in p.lambda()[1..].iter().zip(&q.lambda()[1..]) {
            assert!((u - v).abs() <= tol, "harmonics at Ω = {w}");
        }
        assert!(
            (p.lambda_min + db - q.lambda_min).abs() <= tol,
            "λmin at Ω = {w}"
        );
        assert!(
            (p.lambda_max + db - q.lambda_max).abs() <= tol,
            "λmax at Ω = {w}"
        );
        assert_eq!((p.stable, p.event), (q.stable, q.event), "Ω = {w}");
        // A located grazing point sits on the classification's boundary.
        if p.event.is_none() {
            assert_eq!(p.impact, q.impact, "Ω = {w}");
        }
    }
}

/// A branch clear of the back flank is the branch of every larger b shifted: against the
/// branch traced from scratch (the AFT H = 5 and the first-order form, whose branch reaches
/// much deeper), and not offered where the branch reaches the other b's flank or another
/// parameter differs.
#[test]
fn a_branch_clear_of_the_back_flank_serves_every_b_it_stays_clear_of() {
    let p = plane_b(&[]);
    // (form, reference b, a b clear of its reach, a b whose flank it reaches)
    for (form, b_ref, b_clear, b_low) in [(Form::aft(5), 2.0, 1.0, 0.3), (Form::Df, 4.0, 3.0, 1.0)]
    {
        let cfg = row_config(&p, form);
        let reference = sweep(&p.model.with(Param::B, b_ref), &cfg).unwrap();
        let reach = reference.back_flank_reach();
        assert!(
            reach + 2.0 * b_clear > 0.3 && reach + 2.0 * b_low < 0.0,
            "{reach}"
        );
        let m = p.model.with(Param::B, b_clear);
        let shifted = reference.with_backlash(&m).expect("clear of the flank");
        let traced = sweep(&m, &cfg).unwrap();
        assert_same_points(&shifted, &traced, 0.0, 1e-8);
        assert_eq!(shifted.b(), b_clear);
        assert_eq!(reference.shared_points(&m), reference.points.len());

        let low = p.model.with(Param::B, b_low);
        assert!(reference.with_backlash(&low).is_none());
        let n = reference.shared_points(&low);
        assert!(n > 0 && n < reference.points.len(), "{n}");
        // Another parameter differs: nothing is shared.
        let other = p.model.with(Param::Alpha, 0.21).with(Param::B, b_clear);
        assert_eq!(reference.shared_points(&other), 0);
        // Nor with a reference on another AFT grid (as after a stall on the sampled residual).
        if let Form::Aft { harmonics, samples } = form {
            let finer = SweepConfig {
                form: Form::Aft {
                    harmonics,
                    samples: 2 * samples,
                },
                ..cfg.clone()
            };
            let (r, n) = sweep_sharing(&m, &finer, &reference).unwrap();
            assert_eq!((n, r.form), (0, finer.form));
        }
    }
}

/// A row that reaches its back flank takes the part of the branch before (AFT H = 5: up to
/// the primary resonance, more than half the points; first order: the branch reaches deeper,
/// a tenth) and traces the rest: the same folds, stability changes and impact intervals as
/// the row traced from scratch.
#[test]
fn a_row_reaching_its_back_flank_shares_the_branch_before() {
    let p = plane_b(&[]);
    for (form, bs, least_shared) in [
        (Form::aft(5), [0.4, 0.5], 0.5),
        (Form::Df, [0.3, 0.45], 0.1),
    ] {
        let cfg = row_config(&p, form);
        let reference = sweep(&p.model.with(Param::B, 2.0), &cfg).unwrap();
        for b in bs {
            let m = p.model.with(Param::B, b);
            let (shared, n) = sweep_sharing(&m, &cfg, &reference).unwrap();
            let traced = sweep(&m, &cfg).unwrap();
            assert!(
                n as f64 > least_shared * reference.points.len() as f64 && n < shared.points.len(),
                "b = {b}: {n} of {} shared",
                shared.points.len()
            );
            // Some of the row reaches the back flank, so something was traced.
            assert!(traced.impacts.iter().any(|i| i.index.label() == "2"));
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-7;
            assert_eq!(shared.folds.len(), traced.folds.len(), "b = {b}");
            for (f, g) in shared.folds.iter().zip(&traced.folds) {
                assert!(close(f.omega, g.omega), "fold {f:?} vs {g:?}");
            }
            assert_eq!(shared.bifurcations.len(), traced.bifurcations.len());
            for (f, g) in shared.bifurcations.iter().zip(&traced.bifurcations) {
                assert!(close(f.omega, g.omega), "{f:?} vs {g:?}");
            }
            assert_eq!(shared.impacts.len(), traced.impacts.len());
            for (f, g) in shared.impacts.iter().zip(&traced.impacts) {
                assert_eq!((f.index, f.stable), (g.index, g.stable));
                assert!(close(f.omega_lo, g.omega_lo) && close(f.omega_hi, g.omega_hi));
            }
            assert!(shared.coverage.complete());
        }
    }
}

fn map_both_ways(mut cfg: MapConfig, p: &Problem) -> (DomainMap, DomainMap) {
    cfg.shift_rows = true;
    let shared = domain_map(&p.model, &cfg, &|| {}).unwrap();
    cfg.shift_rows = false;
    let traced = domain_map(&p.model, &cfg, &|| {}).unwrap();
    (shared, traced)
}

/// The b plane with rows sharing the branch of the largest b, and with every row traced in
/// full: the same label at every grid point, the same boundaries (kind, states; Ω to 1e-8 but
/// for 1 % of them, which lie in clusters of stability changes closer together than the
/// row's steps: which one of a cluster bounds the region depends on the bracket, and the
/// row traced in full moves them as much when its first step changes by 1e-8 —
/// docs/performance-log.md, issue 16's seventh step).
#[test]
fn a_b_plane_with_shared_rows_equals_the_plane_traced_row_by_row() {
    // (grid, form, least fraction of rows sharing the whole branch)
    for (set, form, whole_rows) in [
        (["map.grid=\"401x96\""], Form::Df, 0.0),
        (["map.grid=\"201x24\""], Form::aft(5), 0.5),
    ] {
        let p = plane_b(&set);
        let mut cfg = p.map.clone().unwrap();
        cfg.sweep.form = form;
        let (shared, traced) = map_both_ways(cfg, &p);
        let whole = shared
            .rows
            .iter()
            .filter(|r| r.shared_from.is_some() && r.points < 20)
            .count();
        let partly = shared
            .rows
            .iter()
            .filter(|r| r.shared_from.is_some() && r.points >= 20)
            .count();
        // AFT H = 5: most rows take the whole branch, the low-b ones a part of it; first
        // order: the largest b reaches its own back flank, every row takes a part.
        let rows = shared.rows.len() as f64;
        assert!(
            whole as f64 >= whole_rows * rows && (whole + partly) as f64 > 0.75 * rows,
            "{whole} whole, {partly} partly of {} rows",
            shared.rows.len()
        );
        assert!(traced.rows.iter().all(|r| r.shared_points == 0));
        let (mut boundaries, mut moved) = (0, 0);
        for (a, b) in shared.rows.iter().zip(&traced.rows) {
            if let Some(i) = (0..a.states.len()).find(|&i| a.states[i] != b.states[i]) {
                panic!(
                    "b = {}, Ω = {}: {:?} shared, {:?} traced",
                    a.y, shared.xs[i], a.states[i], b.states[i]
                );
            }
            assert_eq!(a.boundaries.len(), b.boundaries.len(), "row b = {}", a.y);
            for (x, y) in a.boundaries.iter().zip(&b.boundaries) {
                assert_eq!((x.kind, &x.below, &x.above), (y.kind, &y.below, &y.above));
                let d = (x.omega - y.omega).abs();
                assert!(d <= 1e-3, "{x:?} vs {y:?}");
                boundaries += 1;
                moved += usize::from(d > 1e-8);
            }
            // The shared and the computed points make a branch as long as the traced one.
            let total = (a.points + a.shared_points) as f64;
            assert!((total - b.points as f64).abs() <= 0.02 * b.points as f64);
        }
        assert!(
            100 * moved <= boundaries,
            "{moved} of {boundaries} boundaries moved"
        );
    }
}
