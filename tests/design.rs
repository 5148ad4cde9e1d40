//! The design layer (issues 6 and 12): decisions made by the multi-harmonic form and confirmed
//! by time integration that this test runs itself; one definition of "safe"; a backlash
//! recommendation that does not depend on the seed; tolerances and their binding scenario;
//! the search against a brute-force grid.

mod common;
use gearopt::design::safe_range::{Bound, End, RangeProblem};
use gearopt::design::safety::{judge, Constraint};
use gearopt::design::scenarios::{scenarios, Scenario};
use gearopt::design::search::Evaluator;
use gearopt::design::{decide, optimise, Band, Judge, Proposal, Status};
use gearopt::hbm::{Form, Hbm};
use gearopt::impact::Impact;
use gearopt::model::{Model, Param};
use gearopt::response::sweep;
use gearopt::timedomain::{state_from_hbm, static_state, steady_state, SteadySettings};
use rayon::prelude::*;

/// The paper problem without tolerances (one scenario) and with a quick search.
fn quick(extra: &[&str]) -> gearopt::config::Problem {
    let mut set = vec![
        "design.tolerances={}",
        "design.particles=6",
        "design.iterations=4",
        "design.candidates=1",
    ];
    set.extend_from_slice(extra);
    common::paper_with(&set)
}

/// Independent of the design code: from rest and from a strongly displaced start, time
/// integration at Ω reaches one period-1 orbit without impact.
fn td_single_impact_free(m: &Model, w: f64) -> Result<(), String> {
    let s = SteadySettings::default();
    let a = steady_state(m, w, &static_state(m), &s).map_err(|e| e.to_string())?;
    let mut x = static_state(m);
    x[6] += 0.5;
    x[13] -= 0.3;
    let b = steady_state(m, w, &x, &s).map_err(|e| e.to_string())?;
    if a.period != Some(1) || b.period != Some(1) {
        return Err(format!("Ω = {w}: periods {:?}, {:?}", a.period, b.period));
    }
    if a.impact != Impact::None || a.lambda_min <= m.b {
        return Err(format!(
            "Ω = {w}: impact {} (λmin {})",
            a.impact, a.lambda_min
        ));
    }
    if (a.lambda_max - b.lambda_max).abs() > 1e-6 || (a.lambda_min - b.lambda_min).abs() > 1e-6 {
        return Err(format!("Ω = {w}: two orbits"));
    }
    Ok(())
}

#[test]
fn recommended_design_is_safe_in_time_domain_and_no_grid_proposal_is_better() {
    let p = quick(&["design.particles=12", "design.iterations=12"]);
    let band = p.operating.unwrap();
    let d = p.design.clone().unwrap();
    let out = optimise(&p.model, &p.sweep, &band, &d, &|_| {}).unwrap();
    assert_eq!(out.status, Status::Recommended);
    let dec = out.decision.as_ref().unwrap();
    assert!(dec.verified);
    let m = d.model_at(&p.model, out.recommended.as_ref().unwrap());
    // A multi-harmonic sweep of the design with finer continuation steps reads the band as 1/0
    // and the margins as constrained.
    let mut fine = p.sweep.clone();
    fine.form = Form::aft(d.verify_harmonics);
    fine.continuation.max_dparam = 0.005;
    fine.continuation.ds_max = 0.02;
    let met = gearopt::design::metrics_of(&sweep(&m, &fine).unwrap(), &band);
    assert!(met.band_safe, "{:?}", met.band_states);
    assert!(
        met.contact_margin >= 0.05 - 1e-4 && met.fold_margin >= 0.01 - 1e-4,
        "{met:?}"
    );
    for w in band.points(9) {
        td_single_impact_free(&m, w).unwrap();
    }
    // Brute force over the bounds with the search form: no feasible grid design is better than
    // the search's proposal by more than 1e-3.
    let judge = Judge::new(&p.sweep, band, &d);
    let n = 25;
    let (v0, v1) = (&d.variables[0], &d.variables[1]);
    assert_eq!((v0.param, v1.param), (Param::B, Param::Fpm));
    let best_grid = (0..n * n)
        .into_par_iter()
        .filter_map(|k| {
            let b = v0.lower + (v0.upper - v0.lower) * (k / n) as f64 / (n - 1) as f64;
            let f = v1.lower + (v1.upper - v1.lower) * (k % n) as f64 / (n - 1) as f64;
            let j = judge
                .judge(&p.model.with(Param::B, b).with(Param::Fpm, f), d.form)
                .ok()?;
            j.verdict.safe.then_some(j.objective)
        })
        .reduce(|| f64::INFINITY, f64::min);
    assert!(best_grid.is_finite(), "the grid has feasible designs");
    let proposal = &out.candidates.last().unwrap().proposal;
    assert!(
        proposal.objective <= best_grid + 1e-3,
        "proposal {} vs grid {best_grid}",
        proposal.objective
    );
}

#[test]
fn paper_safe_range_agrees_with_time_integration_and_the_first_order_range_is_an_artefact() {
    let p = quick(&["model.fpm=0.30981"]);
    let band = p.operating.unwrap();
    let d = p.design.clone().unwrap();
    let dec = decide(
        &Proposal {
            model: &p.model,
            b_range: (0.1, 2.0),
            fixed_b: None,
        },
        &p.sweep,
        &band,
        &d,
    );
    assert!(!dec.ranges.safe.is_empty());
    // Every checked point inside every interval: one period-1 impact-free orbit, independently.
    let points: Vec<(f64, f64)> = dec
        .ranges
        .safe
        .iter()
        .flat_map(|s| [s.lo, 0.5 * (s.lo + s.hi), s.hi])
        .flat_map(|b| band.points(5).into_iter().map(move |w| (b, w)))
        .collect();
    let bad: Vec<String> = points
        .par_iter()
        .filter_map(|&(b, w)| td_single_impact_free(&p.model.with(Param::B, b), w).err())
        .collect();
    assert!(bad.is_empty(), "{bad:?}");
    assert!(
        dec.intervals.iter().all(|c| c.agrees),
        "{:?}",
        dec.intervals
    );
    // The first-order form's own range of band state 1/0 (the old safe-range's only criterion)
    // ends near b = 0.314 …
    let mut band_only = d.clone();
    band_only.constraints.contact_margin_min = None;
    band_only.constraints.fold_margin_min = None;
    let judge = Judge::new(&p.sweep, band, &band_only);
    let df = RangeProblem {
        judge: &judge,
        model: &p.model,
        form: Form::Df,
        scenarios: vec![Scenario::nominal()],
        range: (0.1, 2.0),
        bounds: (Bound::DesignVariable, Bound::DesignVariable),
        grid: 41,
        tol: 1e-4,
        b_tolerance: 0.0,
        refined: Default::default(),
    }
    .solve();
    let first = &df.safe[0];
    assert!(
        (first.hi - 0.3142).abs() < 5e-3,
        "first-order range {:?}",
        df.safe
    );
    assert!(matches!(&first.hi_end, End::Unsafe { constraints, .. }
        if constraints == &[Constraint::BandState]));
    // … an artefact: at b = 1, Ω = 0.55 the first-order form has several solutions, but time
    // integration from every one of them and from rest ends on the same impact-free orbit,
    // and the multi-harmonic form's band is 1/0 there.
    let m = p.model.with(Param::B, 1.0);
    let first_order = judge.judge(&m, Form::Df).unwrap();
    assert!(!first_order.metrics.band_safe);
    let aft = judge.judge(&m, Form::aft(9)).unwrap();
    assert!(aft.metrics.band_safe, "{:?}", aft.metrics.band_states);
    let r = sweep(&m, &p.sweep).unwrap();
    let mut sys = Hbm::new(&m, &Form::Df);
    let w = 0.55;
    let sols: Vec<_> = r.solutions_at(w).collect();
    assert!(
        sols.len() >= 3,
        "{} first-order solutions at Ω = 0.55",
        sols.len()
    );
    let s = SteadySettings::default();
    let rest = steady_state(&m, w, &static_state(&m), &s).unwrap();
    assert!(rest.period == Some(1) && rest.impact == Impact::None);
    for sol in &sols {
        let (lam, _) = r.solve(&mut sys, sol, w, &p.sweep.solver);
        let x = state_from_hbm(&sys.coordinates(&lam, w), w).unwrap();
        let t = steady_state(&m, w, &x, &s).unwrap();
        assert!(
            (t.lambda_max - rest.lambda_max).abs() < 1e-6 && t.impact == Impact::None,
            "from λa = {}: {t:?}",
            gearopt::hbm::basis::amplitude(&lam, 1)
        );
    }
}

#[test]
fn safe_range_and_optimise_give_the_same_verdict() {
    let p = quick(&[]);
    let band = p.operating.unwrap();
    let mut d = p.design.clone().unwrap();
    let out = optimise(&p.model, &p.sweep, &band, &d, &|_| {}).unwrap();
    let x = out.recommended.clone().unwrap();
    let m = d.model_at(&p.model, &x);
    // The safe-range path on the same design: the same ranges and recommendation.
    let dec = decide(
        &Proposal {
            model: &m,
            b_range: d.b_bounds().unwrap(),
            fixed_b: None,
        },
        &p.sweep,
        &band,
        &d,
    );
    let opt = out.decision.as_ref().unwrap();
    assert_eq!(dec.ranges.safe, opt.ranges.safe);
    assert_eq!(
        dec.recommendation.as_ref().map(|r| r.b),
        opt.recommendation.as_ref().map(|r| r.b)
    );
    // One definition: the search's feasibility (with the deciding form) and the safe-range
    // scan's verdict agree at every scanned b.
    d.form = d.deciding_form();
    let ev = Evaluator::new(&p.model, &p.sweep, band, &d);
    for sp in dec.ranges.scan.iter().step_by(4) {
        let mut y = x.clone();
        y[0] = sp.b;
        assert_eq!(ev.eval(&y).feasible(), sp.safe, "b = {}", sp.b);
        let j = Judge::new(&p.sweep, band, &d)
            .judge(&m.with(Param::B, sp.b), d.form)
            .unwrap();
        assert_eq!(judge(&j.metrics, &d.constraints, &band).safe, sp.safe);
    }
}

#[test]
fn seeds_recommend_the_same_backlash_by_the_rule() {
    let recs: Vec<(u64, f64, gearopt::design::Decision)> = [1u64, 2, 3, 7]
        .iter()
        .map(|&seed| {
            let p = common::paper_with(&[&format!("design.seed={seed}")]);
            let d = p.design.clone().unwrap();
            let out = optimise(&p.model, &p.sweep, &p.operating.unwrap(), &d, &|_| {}).unwrap();
            assert_eq!(out.status, Status::Recommended, "seed {seed}");
            let b = out.recommended.as_ref().unwrap()[0];
            (seed, b, out.decision.unwrap())
        })
        .collect();
    for (seed, b, _) in &recs {
        assert!(
            (b - recs[0].1).abs() < 1e-4,
            "seed {seed}: b = {b} vs {}",
            recs[0].1
        );
    }
    for (_, b, dec) in &recs {
        let r = dec.recommendation.as_ref().unwrap();
        // The centre of the widest robust interval …
        let widest = dec.ranges.widest_robust().unwrap();
        assert!((b - 0.5 * (widest.lo + widest.hi)).abs() < 1e-12);
        // … at least half the interval's width from both ends of its safe interval when both
        // are unsafe boundaries (and from the nearer one in any case).
        let half = 0.5 * (widest.hi - widest.lo);
        if !r.lo_end.is_design_bound() && !r.hi_end.is_design_bound() {
            assert!(r.clearance >= half, "{r:?}");
        }
        assert!(r.clearance >= half.min(r.clearance) && r.clearance >= dec.ranges.b_tolerance);
    }
}

#[test]
fn an_infeasible_tolerance_box_reports_the_binding_scenario_and_constraint() {
    // The load is not a design variable here; one load case is too light for any backlash.
    let p = common::paper_with(&[
        "model.fpm=0.5",
        "design.variables={ b = [0.1, 2.0] }",
        "design.tolerances={ load_cases = [0.5, 0.15] }",
    ]);
    let band = p.operating.unwrap();
    let d = p.design.clone().unwrap();
    let dec = decide(
        &Proposal {
            model: &p.model,
            b_range: (0.1, 2.0),
            fixed_b: None,
        },
        &p.sweep,
        &band,
        &d,
    );
    assert!(dec.recommendation.is_none());
    let b = dec.binding.as_ref().unwrap();
    assert_eq!(b.scenario.as_deref(), Some("fpm = 0.15000"), "{b:?}");
    assert!(b.constraints.contains(&Constraint::BandState), "{b:?}");
    assert!(b.explanation.contains("fpm = 0.15"), "{}", b.explanation);
}

#[test]
fn scenarios_are_the_nominal_and_every_corner() {
    let p =
        common::paper_with(&["design.tolerances={ b = 0.02, fe = [0.15, 0.25], alpha = 0.05 }"]);
    let d = p.design.unwrap();
    assert_eq!(d.tolerances.b, 0.02);
    let s = scenarios(&d.tolerances, &p.model);
    assert_eq!(s.len(), 5);
    assert_eq!(s[0], Scenario::nominal());
    let mut corners: Vec<(f64, f64)> = s[1..]
        .iter()
        .map(|c| {
            let m = c.apply(&p.model);
            (m.alpha, m.fe)
        })
        .collect();
    corners.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let expect = [(0.15, 0.15), (0.15, 0.25), (0.25, 0.15), (0.25, 0.25)];
    for (c, e) in corners.iter().zip(expect) {
        assert!(
            (c.0 - e.0).abs() < 1e-12 && (c.1 - e.1).abs() < 1e-12,
            "{corners:?}"
        );
    }
}

#[test]
fn the_definition_of_safe_names_every_violated_constraint() {
    let p = common::paper();
    let band = Band {
        omega_lo: 0.5,
        omega_hi: 0.58,
    };
    let mut d = p.design.unwrap();
    d.constraints.peak_amp_max = Some(0.1);
    let j = Judge::new(&p.sweep, band, &d)
        .judge(&p.model.with(Param::Fpm, 0.3), Form::Df)
        .unwrap();
    let v = judge(&j.metrics, &d.constraints, &band);
    assert!(!v.safe);
    let names = v.constraints();
    assert!(names.contains(&Constraint::PeakAmpMax), "{names:?}");
    for x in &v.violations {
        assert!(x.amount > 0.0);
        if let Some(l) = x.limit {
            match x.constraint {
                Constraint::PeakAmpMax => assert!((x.amount - (x.value - l)).abs() < 1e-12),
                _ => assert!((x.amount - (l - x.value)).abs() < 1e-12),
            }
        }
    }
}

#[test]
fn equal_seeds_give_equal_results_on_any_number_of_threads() {
    let p = quick(&[]);
    let band = p.operating.unwrap();
    let d = p.design.clone().unwrap();
    let a = optimise(&p.model, &p.sweep, &band, &d, &|_| {}).unwrap();
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| optimise(&p.model, &p.sweep, &band, &d, &|_| {}).unwrap());
    assert_eq!(a.best.x, b.best.x);
    assert_eq!(a.search_sweeps, b.search_sweeps);
    assert_eq!(a.recommended, b.recommended);
}

/// A design asked for by several threads at once (particles clamped to the same corner of the
/// box arrive together) is counted once, whichever thread's evaluation enters the cache: the
/// report's count of search sweeps does not depend on the threads' timing. Without the rule
/// the four threads below, released together, each count their sweep.
#[test]
fn a_design_evaluated_by_several_threads_at_once_is_counted_once() {
    let p = quick(&[]);
    let band = p.operating.unwrap();
    let d = p.design.clone().unwrap();
    let ev = Evaluator::new(&p.model, &p.sweep, band, &d);
    let x = [0.5, 0.6];
    let start = std::sync::Barrier::new(4);
    let all: Vec<f64> = std::thread::scope(|s| {
        let threads: Vec<_> = (0..4)
            .map(|_| {
                s.spawn(|| {
                    start.wait();
                    ev.eval(&x).objective
                })
            })
            .collect();
        threads.into_iter().map(|t| t.join().unwrap()).collect()
    });
    // One scenario (no tolerances): one sweep per design.
    assert_eq!(ev.sweeps(), 1);
    assert!(
        all.iter()
            .all(|o| o.to_bits() == all[0].to_bits() && o.is_finite()),
        "{all:?}"
    );
    ev.eval(&x);
    assert_eq!(ev.sweeps(), 1, "recalled from the cache");
    ev.eval(&[0.4, 0.6]);
    assert_eq!(ev.sweeps(), 2);
    assert_eq!(ev.ranked().len(), 2);
}
